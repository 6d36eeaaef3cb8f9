//! The metrics observer: feeds the vehicle signals and damper outputs of every step to a
//! [`MetricsStream`] (memory bounded by the metric windows, not by the run's length) and, at the
//! end, gives the ride and safety metrics. `orchestrator report` feeds the same stream from a
//! run's MCAP, so the log alone reproduces them exactly. [`MetricsAndLog`] puts it in front of
//! the MCAP logger, which records the metrics in `/metrics` when it closes.

use crate::observers::mcap_log::McapLogger;
use crate::observers::{Observer, Outcome, RunInfo, StepRecord};
use schemas::wire::DamperSignals;
use vehicle_proc::metrics::{Metrics, MetricsError, MetricsOptions, MetricsStream};

/// Streams the series and gives the metrics at `finish` (completed runs only).
#[derive(Debug)]
pub struct MetricsObserver {
    opts: MetricsOptions,
    stream: Option<Result<MetricsStream, MetricsError>>,
    pub result: Option<Result<Metrics, MetricsError>>,
}

impl MetricsObserver {
    pub fn new(opts: MetricsOptions) -> Self {
        Self { opts, stream: None, result: None }
    }

    /// The metrics, once `finish` computed them (a completed run whose metrics could be
    /// computed).
    pub fn metrics(&self) -> Option<&Metrics> {
        self.result.as_ref().and_then(|r| r.as_ref().ok())
    }
}

/// Damper outputs of a step record (all zero where no damper is).
pub fn damper_signals_of(r: &StepRecord) -> [DamperSignals; 4] {
    std::array::from_fn(|i| r.dampers[i].map_or_else(DamperSignals::default, |d| d.signals))
}

impl Observer for MetricsObserver {
    fn start(&mut self, info: &RunInfo) {
        self.stream = Some(MetricsStream::with_length(&self.opts, info.clock.dt.as_secs_f64(), usize::try_from(info.clock.steps).ok()));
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
        self.result = Some(stream.and_then(MetricsStream::finish));
    }
}

/// The MCAP logger with, when the run computes them, the metrics observer in front of it: one
/// observer whose order is fixed here. Each step goes to the metrics observer, then to the
/// logger; at the end the metrics observer finishes first (computing the metrics of a completed
/// run), then the logger closes with the outcome and those metrics
/// ([`McapLogger::close`], written to `/metrics`).
#[derive(Debug)]
pub struct MetricsAndLog<'a> {
    pub metrics: Option<&'a mut MetricsObserver>,
    pub log: &'a mut McapLogger,
}

impl Observer for MetricsAndLog<'_> {
    fn start(&mut self, info: &RunInfo) {
        if let Some(m) = self.metrics.as_deref_mut() {
            m.start(info);
        }
        self.log.start(info);
    }
    fn step(&mut self, r: &StepRecord) {
        if let Some(m) = self.metrics.as_deref_mut() {
            m.step(r);
        }
        self.log.step(r);
    }
    fn finish(&mut self, outcome: &Outcome) {
        if let Some(m) = self.metrics.as_deref_mut() {
            m.finish(outcome);
        }
        self.log.close(outcome, self.metrics.as_deref().and_then(MetricsObserver::metrics));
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
