//! The metrics observer: feeds the vehicle signals and damper outputs of every step to a
//! [`MetricsStream`] (memory bounded by the metric windows, not by the run's length) and, at the
//! end, gives the ride and safety metrics. `orchestrator report` feeds the same stream from a
//! run's MCAP, so the log alone reproduces them exactly. [`MetricsAndLog`] puts it in front of
//! the MCAP logger, which records the metrics in `/metrics` when it closes.

use crate::observers::metrics_file::MetricsFile;
use cosim::observers::coupling::CouplingSummary;
use cosim::observers::mcap_log::McapLogger;
use cosim::observers::{Observer, Outcome, RunInfo, StepRecord};
use cosim::outfile::{Reserved, partial_path};
use schemas::wire::DamperSignals;
use std::io::Write;
use std::path::PathBuf;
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
        Self {
            opts,
            stream: None,
            result: None,
        }
    }

    /// The metrics, once `finish` computed them (a completed run whose metrics could be
    /// computed).
    pub fn metrics(&self) -> Option<&Metrics> {
        self.result.as_ref().and_then(|r| r.as_ref().ok())
    }

    /// Writes the [`MetricsFile`] (these metrics and the coupling verdict `coupling`) into the
    /// reserved output `res` (`run --metrics`): written and synced under the temporary name, then
    /// renamed ([`Reserved::commit`]), so a full disk leaves no truncated metrics file. Returns
    /// the final path. Without metrics (the run did not complete, or they could not be computed)
    /// nothing is written and the `.partial` is removed; so it is when the write fails.
    pub fn write_file(
        self,
        res: Reserved,
        coupling: Option<CouplingSummary>,
    ) -> Result<PathBuf, MetricsFileError> {
        let path = res.path.clone();
        let shown = || path.display().to_string();
        let mt = match self.result {
            Some(Ok(mt)) => mt,
            Some(Err(source)) => {
                res.abandon();
                return Err(MetricsFileError::Metrics {
                    path: shown(),
                    source,
                });
            }
            None => {
                res.abandon();
                return Err(MetricsFileError::NotComputed { path: shown() });
            }
        };
        let json = match serde_json::to_string_pretty(&MetricsFile::new(mt, coupling)) {
            Ok(j) => j + "\n",
            Err(e) => {
                res.abandon();
                return Err(MetricsFileError::Json {
                    path: shown(),
                    source: e,
                });
            }
        };
        let write_err = |source| MetricsFileError::Write {
            partial: partial_path(&path).display().to_string(),
            path: shown(),
            source,
        };
        if let Err(e) = { res.file() }.write_all(json.as_bytes()) {
            res.abandon();
            return Err(write_err(e));
        }
        res.commit().map_err(write_err)?;
        Ok(path)
    }
}

/// Why `run --metrics FILE` wrote no file ([`MetricsObserver::write_file`]); each names the file,
/// and keeps its cause as `source()`. The run then fails (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum MetricsFileError {
    /// The metrics could not be computed from the run's series.
    #[error("{source}; {path} not written")]
    Metrics { path: String, source: MetricsError },
    /// No metrics: the run did not complete.
    #[error("not computed (the run did not complete); {path} not written")]
    NotComputed { path: String },
    /// The metrics did not serialise to JSON.
    #[error("serialising {path} failed: {source}; {path} not written")]
    Json {
        path: String,
        source: serde_json::Error,
    },
    /// Writing or renaming the temporary file failed (a full disk: the OS error).
    #[error("writing {partial} failed: {source}; {path} not written")]
    Write {
        partial: String,
        path: String,
        source: std::io::Error,
    },
}

/// Damper outputs of a step record (all zero where no damper is).
pub fn damper_signals_of(r: &StepRecord) -> [DamperSignals; 4] {
    std::array::from_fn(|i| r.dampers[i].map_or_else(DamperSignals::default, |d| d.signals))
}

impl Observer for MetricsObserver {
    fn start(&mut self, info: &RunInfo) {
        self.stream = Some(MetricsStream::with_length(
            &self.opts,
            info.clock.dt.as_secs_f64(),
            usize::try_from(info.clock.steps).ok(),
        ));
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
        let Some(stream) = self.stream.take() else {
            return;
        };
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
        let last = self
            .metrics
            .as_deref()
            .and_then(MetricsObserver::metrics)
            .map(|m| MetricsFile::final_record(*m));
        self.log.close(outcome, last);
    }
}
