//! One run's metrics and plots computed only from its MCAP log (`orchestrator report`): the
//! `/vehicle` and `/damper/*` records, the `run` metadata (step) and the attached
//! `scenario.toml` (metrics options). The computation is the [`crate::observers::metrics_obs`] one on the
//! same series, so a complete log reproduces the run's own metrics exactly.

use crate::observers::mcap_log::{DamperRecord, METRICS_TOPIC, STATUS_TOPIC, StatusRecord, VEHICLE_TOPIC, VehicleRecord};
use crate::scenario::Scenario;
use plot::{Figure, Series};
use schemas::Position;
use schemas::wire::{DamperSignals, VehicleSignals};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use vehicle_proc::metrics::{Metrics, MetricsError, MetricsStream, skipped_samples, welch_psd, yq_of};

/// Errors of reading a run log or writing its report; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{file}: {message}")]
    Log { file: String, message: String },
    #[error("{file}: cannot write: {message}")]
    Write { file: String, message: String },
}

/// Why the series of a run log give no metrics or spectrum ([`RunLog::metrics`], [`RunLog::psd`]).
#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    #[error("{}: metrics: {source}", file.display())]
    Metrics { file: PathBuf, source: MetricsError },
    #[error("{}: PSD: {source}", file.display())]
    Psd { file: PathBuf, source: MetricsError },
}

fn log_err(file: &Path, message: impl Into<String>) -> ReportError {
    ReportError::Log { file: file.display().to_string(), message: message.into() }
}

/// The series of one run, as its log holds them.
#[derive(Debug, Clone)]
pub struct RunLog {
    pub path: PathBuf,
    pub scenario: Scenario,
    /// Coupling step, s (from the `run` metadata `step_ns`).
    pub dt_s: f64,
    /// Simulation time at the end of every step, s.
    pub t_s: Vec<f64>,
    pub signals: Vec<VehicleSignals>,
    /// Damper force at the end of every step per position, N (0 where no damper is).
    pub damper_force_n: Vec<[f64; 4]>,
    /// Damper outputs at the end of every step per position (all zero where no damper is).
    pub damper_signals: Vec<[DamperSignals; 4]>,
    /// Stroke every damper was driven to at the end of every step per position, m (0 where no
    /// damper is).
    pub damper_stroke_m: Vec<[f64; 4]>,
    /// Largest FSD auxiliary-piston travel of any damper and valve over the whole run (start
    /// included), m (0 without FSD).
    pub aux_travel_max_m: f64,
    /// The metrics the run itself logged on `/metrics`, if any.
    pub logged_metrics: Option<Metrics>,
    pub status: Option<StatusRecord>,
}

/// Reads a run's MCAP (every CRC checked by the `mcap` crate).
pub fn read_run(path: &Path) -> Result<RunLog, ReportError> {
    let bytes = std::fs::read(path).map_err(|e| log_err(path, format!("cannot read: {e}")))?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| log_err(path, format!("invalid MCAP summary: {e}")))?
        .ok_or_else(|| log_err(path, "no summary section (the log was not finished)"))?;
    let mut run_md: Option<BTreeMap<String, String>> = None;
    for idx in &summary.metadata_indexes {
        if idx.name == "run" {
            let md = mcap::read::metadata(&bytes, idx).map_err(|e| log_err(path, format!("metadata `run`: {e}")))?;
            run_md = Some(md.metadata);
        }
    }
    let run_md = run_md.ok_or_else(|| log_err(path, "no `run` metadata"))?;
    let step_ns: i64 = run_md
        .get("step_ns")
        .ok_or_else(|| log_err(path, "metadata run.step_ns missing"))?
        .parse()
        .map_err(|_| log_err(path, format!("metadata run.step_ns = {:?}: not an integer", run_md.get("step_ns"))))?;
    let idx = summary
        .attachment_indexes
        .iter()
        .find(|a| a.name == "scenario.toml")
        .ok_or_else(|| log_err(path, "no `scenario.toml` attachment"))?;
    let att = mcap::read::attachment(&bytes, idx).map_err(|e| log_err(path, format!("attachment scenario.toml: {e}")))?;
    let text = std::str::from_utf8(&att.data).map_err(|_| log_err(path, "attachment scenario.toml is not UTF-8"))?;
    let scenario = Scenario::parse_attached(text).map_err(|e| log_err(path, format!("attached scenario.toml: {e}")))?;
    if !summary.channels.values().any(|c| c.topic == VEHICLE_TOPIC) {
        return Err(log_err(path, format!("no {VEHICLE_TOPIC} channel: not the log of a coupled run")));
    }

    let topic_pos: BTreeMap<String, Position> = Position::ALL.into_iter().map(|p| (crate::observers::mcap_log::damper_topic(p), p)).collect();
    let mut vehicle: Vec<VehicleRecord> = Vec::new();
    let mut dampers: BTreeMap<u64, [DamperSignals; 4]> = BTreeMap::new();
    let mut strokes: BTreeMap<u64, [f64; 4]> = BTreeMap::new();
    let mut logged_metrics = None;
    let mut aux_travel_max_m = 0.0f64;
    let mut status = None;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| log_err(path, format!("invalid MCAP: {e}")))?;
    for m in stream {
        let m = m.map_err(|e| log_err(path, format!("invalid MCAP: {e}")))?;
        let topic = m.channel.topic.as_str();
        let bad = |e: serde_json::Error| log_err(path, format!("topic {topic}: bad record: {e}"));
        if topic == VEHICLE_TOPIC {
            vehicle.push(serde_json::from_slice(&m.data).map_err(bad)?);
        } else if let Some(p) = topic_pos.get(topic) {
            let d: DamperRecord = serde_json::from_slice(&m.data).map_err(bad)?;
            dampers.entry(d.step).or_insert([DamperSignals::default(); 4])[p.index()] = d.signals;
            strokes.entry(d.step).or_insert([0.0; 4])[p.index()] = d.stroke_m;
            aux_travel_max_m = aux_travel_max_m.max(d.signals.aux_travel_rebound_m.abs()).max(d.signals.aux_travel_compression_m.abs());
        } else if topic == METRICS_TOPIC {
            logged_metrics = Some(serde_json::from_slice(&m.data).map_err(bad)?);
        } else if topic == STATUS_TOPIC {
            status = Some(serde_json::from_slice(&m.data).map_err(bad)?);
        }
    }
    vehicle.sort_by_key(|v| v.step);
    for w in vehicle.windows(2) {
        if w[1].step != w[0].step + 1 {
            return Err(log_err(path, format!("/vehicle: step {} follows step {} (records missing)", w[1].step, w[0].step)));
        }
    }
    let positions = scenario.positions();
    let mut damper_signals = Vec::with_capacity(vehicle.len());
    for v in &vehicle {
        let f = dampers.get(&v.step).copied();
        if f.is_none() && !positions.is_empty() {
            return Err(log_err(path, format!("no /damper/* record of step {}", v.step)));
        }
        damper_signals.push(f.unwrap_or([DamperSignals::default(); 4]));
    }
    let damper_force_n = damper_signals.iter().map(|d| d.map(|s| s.force_n)).collect();
    let damper_stroke_m = vehicle.iter().map(|v| strokes.get(&v.step).copied().unwrap_or([0.0; 4])).collect();
    Ok(RunLog {
        path: path.to_path_buf(),
        scenario,
        dt_s: schemas::time::SimDuration::from_ns(step_ns).as_secs_f64(),
        t_s: vehicle.iter().map(|v| v.t_s).collect(),
        signals: vehicle.iter().map(|v| v.signals).collect(),
        damper_force_n,
        damper_signals,
        damper_stroke_m,
        aux_travel_max_m,
        logged_metrics,
        status,
    })
}

impl RunLog {
    /// The metrics computed from the logged series (the `MetricsObserver`'s stream fed with the
    /// vehicle signals and the damper outputs, `damper_signals`, in step order).
    pub fn metrics(&self) -> Result<Metrics, SeriesError> {
        let err = |source| SeriesError::Metrics { file: self.path.clone(), source };
        let mut s = MetricsStream::with_length(&self.scenario.metrics, self.dt_s, Some(self.signals.len())).map_err(err)?;
        for (v, d) in self.signals.iter().zip(&self.damper_signals) {
            s.push(v, d);
        }
        s.finish().map_err(err)
    }

    /// A signal against time.
    pub fn series(&self, f: impl Fn(&VehicleSignals) -> f64) -> Vec<(f64, f64)> {
        self.t_s.iter().zip(&self.signals).map(|(t, s)| (*t, f(s))).collect()
    }

    /// Y/Q of wheelset `k` (0-based) against time; samples with both wheels unloaded are left out.
    pub fn yq_series(&self, k: usize) -> Vec<(f64, f64)> {
        self.t_s.iter().zip(&self.signals).map(|(t, s)| (*t, yq_of(s, k))).filter(|(_, v)| v.is_finite()).collect()
    }

    /// The Welch PSD (f > 0) of a signal after the metrics' initial skip, with the metrics'
    /// segment length: the spectrum the PSD peak of the metrics is taken from.
    pub fn psd(&self, f: impl Fn(&VehicleSignals) -> f64) -> Result<Vec<(f64, f64)>, SeriesError> {
        let skip = skipped_samples(&self.scenario.metrics, self.dt_s, self.signals.len());
        let x: Vec<f64> = self.signals[skip..].iter().map(f).collect();
        let (fr, p) = welch_psd(&x, self.dt_s, self.scenario.metrics.welch_segment_s).map_err(|source| SeriesError::Psd { file: self.path.clone(), source })?;
        Ok(fr.into_iter().zip(p).skip(1).collect())
    }
}

/// Reduces a time series to at most about `max` points for plotting, keeping each bucket's
/// smallest and largest sample (in time order), so the peaks the metrics report stay visible.
pub fn thin(pts: Vec<(f64, f64)>, max: usize) -> Vec<(f64, f64)> {
    let n = (2 * pts.len()).div_ceil(max.max(2)).max(1);
    if n <= 2 {
        return pts;
    }
    let mut out = Vec::with_capacity(2 * pts.len() / n + 2);
    for c in pts.chunks(n) {
        let lo = (0..c.len()).min_by(|a, b| c[*a].1.total_cmp(&c[*b].1)).unwrap_or(0);
        let hi = (0..c.len()).max_by(|a, b| c[*a].1.total_cmp(&c[*b].1)).unwrap_or(0);
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(c[a]);
        if b != a {
            out.push(c[b]);
        }
    }
    out
}

/// The y range of a set of series (finite points), 5 % margin on each side.
pub fn y_extent(series: &[Series]) -> Option<(f64, f64)> {
    let (lo, hi) = series.iter().flat_map(|s| s.points.iter()).filter(|p| p.0.is_finite() && p.1.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    (lo < hi).then_some((lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)))
}

/// PSD points up to `f_max_hz`.
pub fn up_to(pts: Vec<(f64, f64)>, f_max_hz: f64) -> Vec<(f64, f64)> {
    pts.into_iter().filter(|(f, _)| *f <= f_max_hz).collect()
}

fn draw(path: &Path, fig: Figure, series: &[Series]) -> Result<(), ReportError> {
    fig.draw(path, series).map_err(|e| ReportError::Write { file: path.display().to_string(), message: e.to_string() })
}

fn draw_grid(path: &Path, w: u32, h: u32, cols: usize, panels: &[(Figure, Vec<Series>)]) -> Result<(), ReportError> {
    plot::draw_grid(path, w, h, cols, panels).map_err(|e| ReportError::Write { file: path.display().to_string(), message: e.to_string() })
}

/// What [`write_report`] wrote.
#[derive(Debug)]
pub struct Report {
    /// The ride and safety metrics: `None` when the vehicle has none (bench rig, test bogie),
    /// an error when the logged record cannot give them (too short, e.g. a run that failed
    /// early); `metrics.json` is written only for `Some(Ok(_))`.
    pub metrics: Option<Result<Metrics, SeriesError>>,
    pub files: Vec<PathBuf>,
}

/// The files [`write_report`] may write into `out` (`metrics.json` through `.partial`, its
/// temporary name included).
pub fn report_outputs(out: &Path) -> Vec<(String, PathBuf)> {
    let m = out.join("metrics.json");
    let mut v = vec![("the report's metrics.json (its temporary name)".to_string(), crate::outfile::partial_path(&m)), ("the report's metrics.json".to_string(), m)];
    for f in ["carbody_lateral_accel.png", "frame_lateral_accel.png", "wheelset_forces.png", "yaw_damper_forces.png", "damper_force_stroke.png"] {
        v.push((format!("the report's {f}"), out.join(f)));
    }
    v
}

/// Writes `metrics.json` and the run's plots into `out`. The plots are written whatever the
/// metrics' fate: the vehicle plots for a locomotive run, the damper forces and force–stroke
/// loops for every run with dampers.
pub fn write_report(log: &RunLog, out: &Path) -> Result<Report, ReportError> {
    let werr = |f: &Path, e: &dyn std::fmt::Display| ReportError::Write { file: f.display().to_string(), message: e.to_string() };
    std::fs::create_dir_all(out).map_err(|e| werr(out, &e))?;
    let is_loco = log.scenario.vehicle.has_ride_metrics();
    let metrics = is_loco.then(|| log.metrics());
    let mut files = Vec::new();
    if let Some(Ok(m)) = &metrics {
        let mpath = out.join("metrics.json");
        let json = serde_json::to_string_pretty(m).map_err(|e| werr(&mpath, &e))?;
        crate::outfile::write_atomic(&mpath, (json + "\n").as_bytes()).map_err(|e| werr(&mpath, &e))?;
        files.push(mpath);
    }
    let name = &log.scenario.run.name;
    const N: usize = 4000;

    if is_loco && !log.signals.is_empty() {
        let p = out.join("carbody_lateral_accel.png");
        let mut panels = vec![(
            Figure::new(format!("{name}: carbody floor lateral acceleration"), "time (s)", "acceleration (m/s²)"),
            (0..2).map(|b| Series::line(format!("above bogie {}", b + 1), thin(log.series(|s| s.carbody_lateral_accel_m_per_s2[b]), N))).collect(),
        )];
        // The PSD needs one Welch segment of measured record; a shorter log gets the time panel only.
        if let Ok(psd) = (0..2).map(|b| Ok(Series::line(format!("above bogie {}", b + 1), up_to(log.psd(|s| s.carbody_lateral_accel_m_per_s2[b])?, 20.0)))).collect::<Result<Vec<_>, SeriesError>>() {
            panels.push((Figure::new(format!("{name}: its PSD (Welch)"), "frequency (Hz)", "PSD ((m/s²)²/Hz)").log_y(), psd));
        }
        draw_grid(&p, 1400, 500 * panels.len() as u32, 1, &panels)?;
        files.push(p);

        let p = out.join("frame_lateral_accel.png");
        draw(
            &p,
            Figure::new(format!("{name}: bogie frame lateral acceleration (raw; the metric takes its 0.5–10 Hz band)"), "time (s)", "acceleration (m/s²)").size(1400, 600),
            &(0..2).map(|b| Series::line(format!("frame {}", b + 1), thin(log.series(|s| s.frame_lateral_accel_m_per_s2[b]), N))).collect::<Vec<_>>(),
        )?;
        files.push(p);

        let p = out.join("wheelset_forces.png");
        draw_grid(
            &p,
            1400,
            1000,
            1,
            &[
                (
                    Figure::new(format!("{name}: wheelset lateral (axle-box H) force"), "time (s)", "force (kN)"),
                    (0..4).map(|k| Series::line(format!("wheelset {}", k + 1), thin(log.series(|s| s.wheelset_lateral_force_n[k] * 1e-3), N))).collect(),
                ),
                (
                    Figure::new(format!("{name}: derailment coefficient Y/Q (worse wheel)"), "time (s)", "Y/Q (-)"),
                    (0..4).map(|k| Series::line(format!("wheelset {}", k + 1), thin(log.yq_series(k), N))).collect(),
                ),
            ],
        )?;
        files.push(p);
    }

    let positions = log.scenario.positions();
    if !positions.is_empty() && !log.t_s.is_empty() {
        // One panel per position (four traces on one axis are a solid block).
        let p = out.join("yaw_damper_forces.png");
        let panels: Vec<(Figure, Vec<Series>)> = positions
            .iter()
            .enumerate()
            .map(|(i, pos)| {
                let pts = thin(log.t_s.iter().zip(&log.damper_force_n).map(|(t, f)| (*t, f[pos.index()] * 1e-3)).collect(), N);
                (Figure::new(format!("{name}: {pos} damper force"), "time (s)", "force (kN), tension +"), vec![Series::line(pos.name(), pts).with_color(i)])
            })
            .collect();
        draw_grid(&p, 1400, 330 * panels.len() as u32, 1, &panels)?;
        files.push(p);

        // One force–stroke panel per position (the measured record, every sample up to 20 000
        // points a panel, in time order so the loops are traced as the damper ran them).
        let p = out.join("damper_force_stroke.png");
        let skip = if is_loco { skipped_samples(&log.scenario.metrics, log.dt_s, log.t_s.len()) } else { 0 };
        let skip = if skip + 2 > log.t_s.len() { 0 } else { skip }; // a log shorter than the skip: all of it
        let every = (log.t_s.len() - skip).div_ceil(20_000).max(1);
        let panels: Vec<(Figure, Vec<Series>)> = positions
            .iter()
            .enumerate()
            .map(|(i, pos)| {
                let pts = log.damper_stroke_m[skip..].iter().zip(&log.damper_force_n[skip..]).step_by(every).map(|(x, f)| (x[pos.index()] * 1e3, f[pos.index()] * 1e-3)).collect();
                (Figure::new(format!("{name}: {pos}"), "stroke (mm), extension +", "force (kN), tension +"), vec![Series::line(pos.name(), pts).with_color(i)])
            })
            .collect();
        let cols = if panels.len() > 1 { 2 } else { 1 };
        draw_grid(&p, 700 * cols as u32, 550 * panels.len().div_ceil(cols) as u32, cols, &panels)?;
        files.push(p);
    }
    Ok(Report { metrics, files })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, ((i * 7919) % 1000) as f64 - if i == 4321 { 5000.0 } else { 0.0 })).collect();
        let t = thin(pts.clone(), 1000);
        assert!(t.len() <= 1002, "{}", t.len());
        assert!(t.windows(2).all(|w| w[0].0 < w[1].0));
        assert_eq!(t.iter().map(|p| p.1).fold(f64::INFINITY, f64::min), -5000.0 + ((4321 * 7919) % 1000) as f64);
        assert_eq!(t.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max), 999.0);
        assert_eq!(thin(pts[..100].to_vec(), 1000), pts[..100].to_vec());
    }
}
