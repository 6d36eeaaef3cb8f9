//! The yawdamp orchestrator library: scenarios, the lockstep execution with its coupling
//! algorithms, participants (in-process or child processes over iceoryx2), observers (MCAP,
//! in-memory recorder). The `orchestrator` binary is its CLI.

pub mod bench;
pub mod coupling;
pub mod execution;
pub mod fmu;
pub mod input;
pub mod jobs;
pub mod mcap_log;
pub mod metrics_obs;
pub mod observer;
pub mod outfile;
pub mod participant;
pub mod placement;
pub mod plan;
pub mod progress;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod study;
pub mod wheelrail_report;

pub use execution::RunError;
pub use scenario::Scenario;
