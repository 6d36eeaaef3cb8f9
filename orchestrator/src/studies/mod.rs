//! What runs many co-simulations and writes their results: [`study`] (study files, resolved
//! runs, one run with its log and metrics), [`plan`] (run plans, each entry runnable on its own),
//! [`jobs`] (the parallel job pool), [`collect`] (a study's tables, figures and `report.md` from
//! its finished runs) and [`bench`] (the damper bench as co-simulation, with its files and plots
//! in [`bench::output`]). One run's report and the wheel–rail tools' files are
//! [`crate::reports`].

pub mod bench;
pub mod collect;
pub mod jobs;
pub mod plan;
pub mod study;
