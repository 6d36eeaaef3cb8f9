//! The metrics observer: keeps the vehicle signals and damper outputs of every step and, at the
//! end, computes the ride and safety metrics (`vehicle_proc::metrics`). The same computation
//! runs on a run's MCAP in `orchestrator report`, so the log alone reproduces them.

use crate::observer::{Observer, Outcome, RunInfo, StepRecord};
use schemas::wire::{DamperSignals, VehicleSignals};
use std::sync::{Arc, Mutex};
use vehicle_proc::metrics::{Metrics, MetricsOptions, compute_with_dampers};

/// Where the metrics go once computed (the MCAP logger reads it when it finishes).
pub type MetricsSlot = Arc<Mutex<Option<Metrics>>>;

/// Collects the series and computes the metrics at `finish` (completed runs only).
#[derive(Debug)]
pub struct MetricsObserver {
    opts: MetricsOptions,
    dt_s: f64,
    signals: Vec<VehicleSignals>,
    dampers: Vec<[DamperSignals; 4]>,
    pub result: Option<Result<Metrics, String>>,
    slot: Option<MetricsSlot>,
}

impl MetricsObserver {
    pub fn new(opts: MetricsOptions, slot: Option<MetricsSlot>) -> Self {
        Self { opts, dt_s: 0.0, signals: Vec::new(), dampers: Vec::new(), result: None, slot }
    }
}

/// Damper forces of a step record (0 where no damper is).
pub fn forces_of(r: &StepRecord) -> [f64; 4] {
    std::array::from_fn(|i| r.dampers[i].map_or(0.0, |d| d.signals.force_n))
}

/// Damper outputs of a step record (all zero where no damper is).
pub fn damper_signals_of(r: &StepRecord) -> [DamperSignals; 4] {
    std::array::from_fn(|i| r.dampers[i].map_or_else(DamperSignals::default, |d| d.signals))
}

impl Observer for MetricsObserver {
    fn start(&mut self, info: &RunInfo) {
        self.dt_s = info.dt_ns as f64 * 1e-9;
        self.signals.reserve(info.steps as usize);
        self.dampers.reserve(info.steps as usize);
    }
    fn step(&mut self, r: &StepRecord) {
        self.signals.push(r.vehicle);
        self.dampers.push(damper_signals_of(r));
    }
    fn finish(&mut self, outcome: &Outcome) {
        if !matches!(outcome, Outcome::Completed { .. }) {
            return;
        }
        let r = compute_with_dampers(&self.signals, &self.dampers, self.dt_s, &self.opts).map_err(|e| e.to_string());
        if let (Ok(m), Some(slot)) = (&r, &self.slot)
            && let Ok(mut s) = slot.lock()
        {
            *s = Some(*m);
        }
        self.result = Some(r);
    }
}

/// The metrics JSON a run writes (`run --metrics`, the study's `<name>.metrics.json`): the
/// vehicle metrics, and the coupling monitor's verdict as `coupling`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct MetricsFile {
    #[serde(flatten)]
    pub metrics: Metrics,
    pub coupling: Option<crate::coupling::CouplingSummary>,
}
