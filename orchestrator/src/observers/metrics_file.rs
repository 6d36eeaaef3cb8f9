//! The record of a run's metrics: the `--metrics` JSON, the study's `<name>.metrics.json` and
//! the MCAP `/metrics` topic. Its own module, which both the metrics observer
//! ([`crate::observers::metrics_obs`]) and the MCAP log ([`crate::observers::mcap_log`]) import,
//! so that neither imports the other for it.

use cosim::observers::mcap_log::{FinalRecord, METRICS_TOPIC, schema_json};
use std::collections::BTreeMap;
use vehicle_proc::metrics::{Metrics, keyed};

/// The metrics JSON a run writes (`run --metrics`, the study's `<name>.metrics.json`): the
/// vehicle metrics (per-position, per-wheelset and per-frame values as objects keyed by name,
/// [`vehicle_proc::metrics::keyed`]), the coupling monitor's verdict as `coupling`, and `meta`:
/// every metric's unit, definition and keys. Readers skip `meta` (`diff`, `export`); reading a
/// file without it (written before it) gives the current definitions.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct MetricsFile {
    #[serde(flatten)]
    pub metrics: Metrics,
    pub coupling: Option<cosim::observers::coupling::CouplingSummary>,
    /// Unit, definition and keys of every metric, by name.
    #[serde(default = "keyed::meta")]
    pub meta: BTreeMap<String, keyed::MetricMeta>,
}

impl MetricsFile {
    /// The record of `metrics` with the coupling verdict `coupling` and the current `meta` block.
    pub fn new(
        metrics: Metrics,
        coupling: Option<cosim::observers::coupling::CouplingSummary>,
    ) -> Self {
        Self {
            metrics,
            coupling,
            meta: keyed::meta(),
        }
    }

    /// The run's `/metrics` message as the MCAP log's last record: these metrics with the log's
    /// coupling verdict, the same record as the run's metrics JSON.
    pub fn final_record(metrics: Metrics) -> FinalRecord {
        FinalRecord {
            topic: METRICS_TOPIC,
            schema_name: "yawdamp.Metrics",
            schema: schema_json::<MetricsFile>(),
            json: Box::new(move |coupling| {
                serde_json::to_vec(&MetricsFile::new(metrics, coupling))
            }),
        }
    }
}
