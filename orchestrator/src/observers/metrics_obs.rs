//! The metrics observer: feeds the vehicle signals and damper outputs of every step to a
//! [`MetricsStream`] (memory bounded by the metric windows, not by the run's length) and, at the
//! end, gives the ride and safety metrics. `orchestrator report` feeds the same stream from a
//! run's MCAP, so the log alone reproduces them exactly.

use crate::observers::{Observer, Outcome, RunInfo, StepRecord};
use schemas::wire::DamperSignals;
use std::sync::{Arc, Mutex};
use vehicle_proc::metrics::{Metrics, MetricsOptions, MetricsStream};

/// Where the metrics go once computed (the MCAP logger reads it when it finishes).
pub type MetricsSlot = Arc<Mutex<Option<Metrics>>>;

/// Streams the series and gives the metrics at `finish` (completed runs only).
#[derive(Debug)]
pub struct MetricsObserver {
    opts: MetricsOptions,
    stream: Option<Result<MetricsStream, String>>,
    pub result: Option<Result<Metrics, String>>,
    slot: Option<MetricsSlot>,
}

impl MetricsObserver {
    pub fn new(opts: MetricsOptions, slot: Option<MetricsSlot>) -> Self {
        Self { opts, stream: None, result: None, slot }
    }
}

/// Damper outputs of a step record (all zero where no damper is).
pub fn damper_signals_of(r: &StepRecord) -> [DamperSignals; 4] {
    std::array::from_fn(|i| r.dampers[i].map_or_else(DamperSignals::default, |d| d.signals))
}

impl Observer for MetricsObserver {
    fn start(&mut self, info: &RunInfo) {
        self.stream = Some(MetricsStream::with_length(&self.opts, info.dt_ns as f64 * 1e-9, usize::try_from(info.steps).ok()).map_err(|e| e.to_string()));
    }
    fn step(&mut self, r: &StepRecord) {
        if let Some(Ok(s)) = &mut self.stream {
            s.push(&r.vehicle, &damper_signals_of(r));
        }
    }
    fn finish(&mut self, outcome: &Outcome) {
        if !matches!(outcome, Outcome::Completed { .. }) {
            return;
        }
        let Some(stream) = self.stream.take() else { return };
        let r = stream.and_then(|s| s.finish().map_err(|e| e.to_string()));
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
    pub coupling: Option<crate::observers::coupling::CouplingSummary>,
}
