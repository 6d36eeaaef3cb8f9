//! Reports read from files rather than from a running co-simulation: [`run`] (one run's metrics
//! and plots from its MCAP log alone, `orchestrator report`; its `/vehicle` records decoded by
//! [`vehicle_decode`]) and [`wheelrail`] (the files and plots of the wheel–rail tools,
//! `orchestrator conicity` and `orchestrator irregularity`).

pub mod diff;
pub mod export;
pub mod html;
pub mod run;
pub mod vehicle_decode;
pub mod wheelrail;
