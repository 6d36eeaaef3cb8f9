//! Observers see every completed step read-only: the MCAP logger is one, the in-memory
//! [`Recorder`] (metrics, bench analysis, tests) another.
//!
//! The observers of a run: [`mcap_log`] (the MCAP log), [`coupling`] (the coupling-error
//! monitor), [`progress`] (the progress bar) and [`Recorder`] here; the application adds its own
//! (the orchestrator's ride and safety metrics). [`mcap_recover`] rebuilds an interrupted log.

pub mod coupling;
pub mod mcap_log;
pub mod mcap_recover;
pub mod progress;

use schemas::Position;
use schemas::wire::{DamperSignals, VehicleSignals};
use serde::{Deserialize, Serialize};

/// Who a participant is, from its hello.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// `vehicle` or `damper front-left`, …
    pub role: String,
    /// Participant (service) name.
    pub participant: String,
    pub implementation: String,
    pub schema_version: u32,
    /// Parameter digest, hex.
    pub param_digest: String,
    /// `in-process`, `child process pid N` or `external process`.
    pub mode: String,
}

/// How a run's models run: the log's `mode` metadata, a study plan's `mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Every model inside the orchestrator process.
    InProcess,
    /// Four damper processes and one vehicle process over iceoryx2.
    #[default]
    MultiProcess,
}

impl Mode {
    pub fn in_process(self) -> bool {
        self == Mode::InProcess
    }
    /// serde's spelling (checked by a test).
    pub fn name(self) -> &'static str {
        match self {
            Mode::InProcess => "in-process",
            Mode::MultiProcess => "multi-process",
        }
    }
}

/// What observers learn at the start of a run.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    pub run_id: String,
    pub name: String,
    pub scenario_toml: String,
    pub algorithm: schemas::Algorithm,
    /// The coupling step and the number of steps.
    pub clock: schemas::time::StepClock,
    pub mode: Mode,
    pub participants: Vec<Identity>,
    /// The outputs at t = 0 after initialisation (`step` = 0, `t_ns` = 0).
    pub initial: Option<StepRecord>,
    /// Thresholds of the coupling-error monitor.
    pub coupling: crate::observers::coupling::CouplingLimits,
    /// The program that runs the co-simulation: its version and the git commit it was built
    /// from (the log's `orchestrator_version` and `git_commit` metadata).
    pub program_version: String,
    pub git_commit: String,
}

/// One damper's input and output in a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DamperSample {
    /// Stroke and velocity the damper was driven to at the end of the step, m and m/s.
    pub stroke_m: f64,
    pub velocity_m_per_s: f64,
    pub signals: DamperSignals,
}

/// One completed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRecord {
    pub step: u64,
    /// Simulation time at the end of the step, ns.
    pub t_ns: i64,
    pub vehicle: VehicleSignals,
    /// Damper forces the vehicle applied at the start of this step, N (Jacobi, Gauss-Seidel: F_n,
    /// held over the step).
    pub damper_force_applied_n: [f64; 4],
    /// Damper forces the vehicle applied at the end of this step, N (interface Jacobian: F_n
    /// corrected by the stroke's deviation; otherwise F_n again).
    pub damper_force_applied_end_n: [f64; 4],
    /// Damper outputs at the end of the step (by position; `None` where no damper is).
    pub dampers: [Option<DamperSample>; 4],
}

impl StepRecord {
    /// Simulation time at the end of the step, s.
    pub fn t_s(&self) -> f64 {
        schemas::time::SimTime::from_ns(self.t_ns).as_secs_f64()
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Completed {
        steps: u64,
    },
    Failed {
        steps: u64,
        message: String,
        participant: Option<String>,
    },
    Interrupted {
        steps: u64,
        message: String,
    },
}

impl Outcome {
    pub fn steps(&self) -> u64 {
        match self {
            Outcome::Completed { steps }
            | Outcome::Failed { steps, .. }
            | Outcome::Interrupted { steps, .. } => *steps,
        }
    }
    pub fn label(&self) -> &'static str {
        match self {
            Outcome::Completed { .. } => "completed",
            Outcome::Failed { .. } => "failed",
            Outcome::Interrupted { .. } => "interrupted",
        }
    }
}

/// A read-only watcher of the run.
pub trait Observer {
    fn start(&mut self, info: &RunInfo);
    fn step(&mut self, record: &StepRecord);
    /// Called exactly once, on every exit path.
    fn finish(&mut self, outcome: &Outcome);
}

/// Keeps every step in memory.
#[derive(Debug, Default, Clone)]
pub struct Recorder {
    pub info: RunInfo,
    pub steps: Vec<StepRecord>,
    pub outcome: Option<Outcome>,
}

impl Recorder {
    /// Time (s) of every recorded step end.
    pub fn t_s(&self) -> Vec<f64> {
        self.steps.iter().map(StepRecord::t_s).collect()
    }

    /// Damper force history at `p`, N.
    pub fn damper_force(&self, p: Position) -> Vec<f64> {
        self.steps
            .iter()
            .map(|r| r.dampers[p.index()].map_or(f64::NAN, |d| d.signals.force_n))
            .collect()
    }
}

impl Observer for Recorder {
    fn start(&mut self, info: &RunInfo) {
        self.info = info.clone();
        self.steps.reserve(info.clock.steps as usize);
    }
    fn step(&mut self, record: &StepRecord) {
        self.steps.push(*record);
    }
    fn finish(&mut self, outcome: &Outcome) {
        self.outcome = Some(outcome.clone());
    }
}
