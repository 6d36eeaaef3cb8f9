//! What runs many co-simulations and writes their results: [`study`] (study files, resolved
//! runs, one run with its log and metrics), [`plan`] (run plans, each entry runnable on its own),
//! [`jobs`] (the parallel job pool), [`collect`] (a study's tables, figures and `report.md` from
//! its finished runs), [`bench`] (the damper bench as co-simulation, with its files and plots in
//! [`bench::output`]), [`report`] (one run's metrics and plots from its MCAP log, its `/vehicle` records decoded by
//! [`vehicle_decode`]) and
//! [`wheelrail_report`] (the files of the wheel–rail tools).

pub mod bench;
pub mod collect;
pub mod jobs;
pub mod plan;
pub mod report;
pub mod study;
pub mod vehicle_decode;
pub mod wheelrail_report;
