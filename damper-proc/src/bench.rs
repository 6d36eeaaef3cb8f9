//! The EN 13802-style damper bench of the reference study, usable on a recorded trace.
//!
//! A [`BenchFile`] lists test points: a damper model (with optional parameter overrides), a
//! sinusoidal stroke `x = A sin(2π f t)` from `t = 0`, settle cycles (discarded) and measured
//! cycles. [`run_in_process`] drives the model directly at a coupling step; the orchestrator's
//! `bench` command drives it through the co-simulation against the `vehicle-proc` bench rig
//! and records the same [`Trace`]. [`analyze`] reduces the measured (steady-state) cycles of a
//! trace to a [`PointResult`]. Pure: nothing here writes a file; `results.csv`, the loop CSVs
//! and the plots are the orchestrator's (`orchestrator::studies::bench::output`).
//!
//! Analysis. The measured cycles are resampled (linear interpolation) onto a uniform grid of
//! [`SAMPLES_PER_CYCLE`] points per cycle, so that results do not depend on the coupling step
//! and whole cycles are integrated exactly.
//! * Peak forces: the largest tension (rebound) and the largest compression, both reported as
//!   magnitudes, N.
//! * Dynamic stiffness and damping from the first harmonic of the force over whole cycles:
//!   `F₁ = a sin ωt + b cos ωt` with `a = (2/T)∫F sin ωt`, `b = (2/T)∫F cos ωt`;
//!   `K' = a/A`, `c = b/(A ω)`.
//! * DVR from the valve state: `η_r = x_fr / x_a` with `x_a = 2A` and `x_fr` the stroke
//!   travelled in rebound (`v > 0`) while the rebound auxiliary piston is beyond its boss height
//!   `h_c`; `η_c` the same in compression; `η = (η_r + η_c)/2`, as a fraction 0–1, averaged over
//!   the measured cycles.
//! * DVR from the loop (as a test bench would, without seeing the valves): the travel in each
//!   stroke over which the force magnitude is below `low_force_ratio` × the force of the
//!   conventional damper at the same phase, divided by `2A`. The conventional reference of an
//!   `fsd` point is the `hydraulic` point with the same amplitude and frequency (see
//!   [`pair_conventional`]); [`run_bench`] simulates one with the point's own parameters when
//!   the file has none.

use crate::{DamperConfig, DamperSignals, ModelError, StrokeInput};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Largest number of coupling steps one bench point may take (settle + measured cycles over
/// the coupling step). A point's trace keeps every step (and the co-simulated bench logs each),
/// so memory grows with this count (≈ 0.15 KB per step in the trace, more with the MCAP log):
/// 2 000 000 steps (≈ 0.3 GB of trace) is 2000 s at 1 ms, 32 times the slowest default point
/// (0.064 Hz, 2 cycles at 1 ms: 31 250 steps). Beyond it a bench file is refused at
/// validation (exit 2) instead of trying to reserve the memory (1e-6 s at 0.001 Hz once
/// asked for 1.66 TB).
pub const MAX_STEPS_PER_POINT: f64 = 2e6;

/// Checks a point's step count against [`MAX_STEPS_PER_POINT`], naming the coupling step.
fn check_step_count(
    path: &str,
    point: &BenchPoint,
    coupling_step_s: f64,
) -> Result<(), ConfigError> {
    let n = point.duration_s() / coupling_step_s;
    if n > MAX_STEPS_PER_POINT {
        return Err(ConfigError::new(
            validate::join(path, "coupling_step_s"),
            coupling_step_s,
            format!(
                "gives {n:.3e} steps for point `{}` ({} + {} cycles at {} Hz); at most {MAX_STEPS_PER_POINT:.0} steps per point: raise coupling_step_s or frequency_hz, or run fewer cycles",
                point.label, point.settle_cycles, point.measure_cycles, point.frequency_hz
            ),
        ));
    }
    Ok(())
}

/// Resampling density of the analysis, points per cycle.
pub const SAMPLES_PER_CYCLE: usize = 2000;

/// The embedded default bench: the static and dynamic example points of the reference study's bench
/// tests (EN 13802 style) for the `fsd` and the `hydraulic` damper.
pub const DEFAULT_BENCH_TOML: &str = include_str!("../bench/default.toml");
/// The bench parameter study of the reference study (h_c, d_c1, d_c3, K_d, F_pre at 25 mm,
/// 0.637 Hz).
pub const PARAMETER_STUDY_TOML: &str = include_str!("../bench/parameter_study.toml");

/// Errors of the bench.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("cannot parse bench file: {0}")]
    Parse(#[from] toml::de::Error),
    #[error("point `{0}`: the model returned a non-finite force at t = {1} s")]
    NonFinite(String, f64),
}

/// A bench file: a list of test points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchFile {
    /// Coupling step at which the bench drives the damper, s (default 1 ms).
    #[serde(default = "default_coupling_step")]
    pub coupling_step_s: f64,
    pub points: Vec<BenchPoint>,
}

fn default_coupling_step() -> f64 {
    1e-3
}
fn default_settle() -> u32 {
    1
}
fn default_measure() -> u32 {
    1
}
fn default_ratio() -> f64 {
    0.8
}

/// One test point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchPoint {
    /// Unique name, also the file name of its loop CSV (letters, digits, `.`, `-`, `_`).
    pub label: String,
    /// Test group for the plots (`static`, `dynamic`, `study`, …).
    #[serde(default)]
    pub group: String,
    /// The damper model with its parameters (`model = "fsd"` and overrides).
    pub model: DamperConfig,
    /// Stroke amplitude A, m.
    pub amplitude_m: f64,
    /// Frequency f, Hz.
    pub frequency_hz: f64,
    /// Cycles run before measuring (discarded). One is enough for steady state (the FSD valves
    /// reset every half cycle; see the test `one_settle_cycle_reaches_steady_state`).
    #[serde(default = "default_settle")]
    pub settle_cycles: u32,
    /// Cycles measured and averaged.
    #[serde(default = "default_measure")]
    pub measure_cycles: u32,
    /// Loop DVR threshold: force "low" below this fraction of the conventional force.
    #[serde(default = "default_ratio")]
    pub low_force_ratio: f64,
    /// Oil temperature of the point, °C, held constant (a temperature-controlled bench): for
    /// the `fsd` and `hydraulic` models it sets `thermal.initial_temperature_c` and turns
    /// `thermal.heating` off ([`BenchPoint::bench_model`]); the other models have no
    /// temperature. Default 40 °C, the reference temperature of the calibration.
    #[serde(default = "default_temperature")]
    pub temperature_c: f64,
}

fn default_temperature() -> f64 {
    40.0
}

impl BenchPoint {
    /// A point with default cycles and threshold.
    pub fn new(
        label: impl Into<String>,
        group: impl Into<String>,
        model: DamperConfig,
        amplitude_m: f64,
        frequency_hz: f64,
    ) -> Self {
        Self {
            label: label.into(),
            group: group.into(),
            model,
            amplitude_m,
            frequency_hz,
            settle_cycles: default_settle(),
            measure_cycles: default_measure(),
            low_force_ratio: default_ratio(),
            temperature_c: default_temperature(),
        }
    }

    /// The model as the bench runs it: a hydraulic model at the point's `temperature_c` with
    /// heating off; any other model unchanged.
    pub fn bench_model(&self) -> DamperConfig {
        match &self.model {
            DamperConfig::Fsd(p) | DamperConfig::Hydraulic(p) => {
                let mut q = p.clone();
                q.thermal.initial_temperature_c = self.temperature_c;
                q.thermal.heating = false;
                if matches!(self.model, DamperConfig::Fsd(_)) {
                    DamperConfig::Fsd(q)
                } else {
                    DamperConfig::Hydraulic(q)
                }
            }
            other => other.clone(),
        }
    }

    /// Settle plus measured duration, s.
    pub fn duration_s(&self) -> f64 {
        f64::from(self.settle_cycles + self.measure_cycles) / self.frequency_hz
    }

    /// The conventional reference of this point: the `hydraulic` damper with the same
    /// parameters (for an `fsd` point), same stroke and cycles.
    pub fn conventional_reference(&self) -> Option<BenchPoint> {
        match &self.model {
            DamperConfig::Fsd(p) => Some(BenchPoint {
                label: format!("{}-conventional", self.label),
                model: DamperConfig::Hydraulic(p.clone()),
                ..self.clone()
            }),
            _ => None,
        }
    }
}

impl Validate for BenchPoint {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        if self.label.is_empty()
            || !self
                .label
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_'))
        {
            return Err(ConfigError::new(
                validate::join(path, "label"),
                &self.label,
                "must be non-empty letters, digits, '.', '-', '_'",
            ));
        }
        self.model.validate(&validate::join(path, "model"))?;
        validate::in_range(path, "amplitude_m", self.amplitude_m, 1e-6, 0.1)?;
        validate::in_range(path, "frequency_hz", self.frequency_hz, 1e-3, 200.0)?;
        validate::in_range(
            path,
            "settle_cycles",
            f64::from(self.settle_cycles),
            0.0,
            1000.0,
        )?;
        validate::in_range(
            path,
            "measure_cycles",
            f64::from(self.measure_cycles),
            1.0,
            1000.0,
        )?;
        validate::in_range(path, "low_force_ratio", self.low_force_ratio, 0.01, 0.99)?;
        validate::in_range(path, "temperature_c", self.temperature_c, -40.0, 120.0)
    }
}

impl Validate for BenchFile {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(path, "coupling_step_s", self.coupling_step_s, 1e-6, 1e-2)?;
        if self.points.is_empty() {
            return Err(ConfigError::new(
                validate::join(path, "points"),
                "[]",
                "needs at least one point",
            ));
        }
        for (i, p) in self.points.iter().enumerate() {
            p.validate(&format!("{}[{i}]", validate::join(path, "points")))?;
            check_step_count(path, p, self.coupling_step_s)?;
            if self.points[..i].iter().any(|q| q.label == p.label) {
                return Err(ConfigError::new(
                    format!("{}[{i}].label", validate::join(path, "points")),
                    &p.label,
                    "is not unique",
                ));
            }
        }
        Ok(())
    }
}

impl BenchFile {
    /// Parses and validates a bench file.
    /// Each point's `temperature_c` is folded into its model ([`BenchPoint::bench_model`]), so
    /// that every runner (in process or co-simulated) drives the same configuration.
    pub fn from_toml(text: &str) -> Result<Self, BenchError> {
        let mut f: BenchFile = toml::from_str(text)?;
        f.validate("")?;
        for p in &mut f.points {
            p.model = p.bench_model();
        }
        Ok(f)
    }
}

/// The embedded default bench (the reference study's bench tests, EN 13802 style: static and
/// dynamic example points, `fsd` and `hydraulic`).
pub fn default_bench() -> BenchFile {
    BenchFile::from_toml(DEFAULT_BENCH_TOML).expect("the embedded default bench is valid (tested)")
}

/// The embedded parameter study (after the reference study's bench parameter study).
pub fn parameter_study() -> BenchFile {
    BenchFile::from_toml(PARAMETER_STUDY_TOML)
        .expect("the embedded parameter study is valid (tested)")
}

/// A recorded bench run: one sample at t = 0 and one at the end of every coupling step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    pub t_s: Vec<f64>,
    pub stroke_m: Vec<f64>,
    pub velocity_m_per_s: Vec<f64>,
    pub signals: Vec<DamperSignals>,
}

impl Trace {
    pub fn push(&mut self, t_s: f64, stroke_m: f64, velocity_m_per_s: f64, s: DamperSignals) {
        self.t_s.push(t_s);
        self.stroke_m.push(stroke_m);
        self.velocity_m_per_s.push(velocity_m_per_s);
        self.signals.push(s);
    }
    pub fn len(&self) -> usize {
        self.t_s.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }
}

/// Bench stroke and velocity at time t.
pub fn bench_stroke(point: &BenchPoint, t_s: f64) -> (f64, f64) {
    let w = 2.0 * PI * point.frequency_hz;
    (
        point.amplitude_m * (w * t_s).sin(),
        point.amplitude_m * w * (w * t_s).cos(),
    )
}

/// The stroke input of coupling step `k` of `dt_s` at a bench point: the exact sinusoid's
/// stroke and velocity at the step's two ends (Hermite interpolation inside the step, as the
/// Gauss-Seidel coupling gives it).
pub fn bench_step_input(point: &BenchPoint, k: u64, dt_s: f64) -> StrokeInput {
    let (xa, va) = bench_stroke(point, k as f64 * dt_s);
    let (xb, vb) = bench_stroke(point, (k + 1) as f64 * dt_s);
    StrokeInput {
        stroke_start_m: xa,
        stroke_end_m: xb,
        velocity_start_m_per_s: va,
        velocity_end_m_per_s: vb,
    }
}

/// Runs a point with the damper driven directly (no co-simulation), at `coupling_step_s`.
/// The stroke over each step is the exact sinusoid's end values (Hermite interpolation inside
/// the step, as the Gauss-Seidel coupling gives it).
pub fn run_in_process(point: &BenchPoint, coupling_step_s: f64) -> Result<Trace, BenchError> {
    point.validate("")?;
    validate::in_range("", "coupling_step_s", coupling_step_s, 1e-6, 1e-2)?;
    check_step_count("", point, coupling_step_s)?;
    let mut d = point.bench_model().build()?;
    let n = (point.duration_s() / coupling_step_s).round() as u64;
    let mut tr = Trace::default();
    let (x0, v0) = bench_stroke(point, 0.0);
    tr.push(0.0, x0, v0, d.initialize(x0, v0));
    for k in 0..n {
        let t1 = (k + 1) as f64 * coupling_step_s;
        let inp = bench_step_input(point, k, coupling_step_s);
        let s = d.step(&inp, coupling_step_s);
        if !s.force_n.is_finite() {
            return Err(BenchError::NonFinite(point.label.clone(), t1));
        }
        tr.push(t1, inp.stroke_end_m, inp.velocity_end_m_per_s, s);
    }
    Ok(tr)
}

/// Bench results of one point. DVRs are fractions 0–1; peak forces are magnitudes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PointResult {
    pub dvr_rebound: f64,
    pub dvr_compression: f64,
    pub dvr: f64,
    /// DVR from the force loop against the conventional loop (NaN without a reference).
    pub dvr_from_loop: f64,
    pub dvr_from_loop_rebound: f64,
    pub dvr_from_loop_compression: f64,
    pub peak_force_rebound_n: f64,
    pub peak_force_compression_n: f64,
    pub dynamic_stiffness_n_per_m: f64,
    pub dynamic_damping_ns_per_m: f64,
    /// Peak stroke velocity A ω, m/s.
    pub peak_velocity_m_per_s: f64,
    /// Largest auxiliary-piston travels over the measured cycles, m.
    pub max_aux_travel_rebound_m: f64,
    pub max_aux_travel_compression_m: f64,
    /// Energy dissipated per cycle, J (loop area).
    pub energy_per_cycle_j: f64,
    /// Open-phase force: the median force magnitude over the samples of the measured cycles
    /// at which the stroke moves in rebound (compression) and that direction's FSD auxiliary
    /// piston is beyond its boss height, N (NaN when the valve never opens or without FSD).
    pub open_force_rebound_n: f64,
    pub open_force_compression_n: f64,
}

/// Measured cycles resampled on a uniform phase grid.
#[derive(Debug, Clone)]
pub struct Resampled {
    /// Time from the start of the measured window, s.
    pub t_s: Vec<f64>,
    pub stroke_m: Vec<f64>,
    pub velocity_m_per_s: Vec<f64>,
    pub force_n: Vec<f64>,
    pub aux_r_m: Vec<f64>,
    pub aux_c_m: Vec<f64>,
    pub fsd_flow_r: Vec<f64>,
    pub fsd_flow_c: Vec<f64>,
}

/// Resamples the measured cycles of `trace` (after `settle_cycles`) onto
/// `SAMPLES_PER_CYCLE` points per cycle (linear interpolation; the stroke from the bench law).
pub fn resample(point: &BenchPoint, trace: &Trace) -> Resampled {
    let f = point.frequency_hz;
    let t0 = f64::from(point.settle_cycles) / f;
    let n = SAMPLES_PER_CYCLE * point.measure_cycles as usize;
    let dt = 1.0 / (f * SAMPLES_PER_CYCLE as f64);
    let mut r = Resampled {
        t_s: Vec::with_capacity(n),
        stroke_m: Vec::with_capacity(n),
        velocity_m_per_s: Vec::with_capacity(n),
        force_n: Vec::with_capacity(n),
        aux_r_m: Vec::with_capacity(n),
        aux_c_m: Vec::with_capacity(n),
        fsd_flow_r: Vec::with_capacity(n),
        fsd_flow_c: Vec::with_capacity(n),
    };
    if trace.len() < 2 {
        return r;
    }
    let mut j = 0usize;
    for i in 0..n {
        // Samples at the end of each grid cell, so that the window is (t0, t0 + N/f].
        let t = t0 + (i + 1) as f64 * dt;
        while j + 2 < trace.len() && trace.t_s[j + 1] < t {
            j += 1;
        }
        let (ta, tb) = (trace.t_s[j], trace.t_s[j + 1]);
        let s = if tb > ta {
            ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let lerp = |a: f64, b: f64| a + s * (b - a);
        let (sa, sb) = (&trace.signals[j], &trace.signals[j + 1]);
        let (x, v) = bench_stroke(point, t);
        r.t_s.push(t - t0);
        r.stroke_m.push(x);
        r.velocity_m_per_s.push(v);
        r.force_n.push(lerp(sa.force_n, sb.force_n));
        r.aux_r_m
            .push(lerp(sa.aux_travel_rebound_m, sb.aux_travel_rebound_m));
        r.aux_c_m.push(lerp(
            sa.aux_travel_compression_m,
            sb.aux_travel_compression_m,
        ));
        r.fsd_flow_r.push(lerp(
            sa.fsd_flow_rebound_m3_per_s,
            sb.fsd_flow_rebound_m3_per_s,
        ));
        r.fsd_flow_c.push(lerp(
            sa.fsd_flow_compression_m3_per_s,
            sb.fsd_flow_compression_m3_per_s,
        ));
    }
    r
}

/// Boss heights of the point's FSD valves (rebound, compression), if it has them.
fn boss_heights(point: &BenchPoint) -> Option<(f64, f64)> {
    match &point.model {
        DamperConfig::Fsd(p) => {
            Some((p.fsd_rebound.boss_height_m, p.fsd_compression.boss_height_m))
        }
        _ => None,
    }
}

/// Reduces one point's trace to its results; `conventional` is the trace of its conventional
/// reference (same amplitude and frequency), needed for `dvr_from_loop`.
pub fn analyze(point: &BenchPoint, trace: &Trace, conventional: Option<&Trace>) -> PointResult {
    let r = resample(point, trace);
    let n = r.t_s.len();
    let a = point.amplitude_m;
    let w = 2.0 * PI * point.frequency_hz;
    let mut out = PointResult {
        peak_velocity_m_per_s: a * w,
        dvr_from_loop: f64::NAN,
        dvr_from_loop_rebound: f64::NAN,
        dvr_from_loop_compression: f64::NAN,
        open_force_rebound_n: f64::NAN,
        open_force_compression_n: f64::NAN,
        ..Default::default()
    };
    if n == 0 {
        return out;
    }
    let cycles = f64::from(point.measure_cycles);
    let x_a = 2.0 * a * cycles;
    let (mut fs, mut fc) = (0.0, 0.0);
    let mut energy = 0.0;
    for i in 0..n {
        let f = r.force_n[i];
        let t = r.t_s[i] + f64::from(point.settle_cycles) / point.frequency_hz;
        fs += f * (w * t).sin();
        fc += f * (w * t).cos();
        out.peak_force_rebound_n = out.peak_force_rebound_n.max(f);
        out.peak_force_compression_n = out.peak_force_compression_n.max(-f);
        let ip = if i == 0 { n - 1 } else { i - 1 };
        let dx = r.stroke_m[i] - r.stroke_m[ip];
        energy += 0.5 * (f + r.force_n[ip]) * dx;
        out.max_aux_travel_rebound_m = out.max_aux_travel_rebound_m.max(r.aux_r_m[i]);
        out.max_aux_travel_compression_m = out.max_aux_travel_compression_m.max(r.aux_c_m[i]);
    }
    let (b1, a1) = (2.0 * fc / n as f64, 2.0 * fs / n as f64);
    out.dynamic_stiffness_n_per_m = a1 / a;
    out.dynamic_damping_ns_per_m = b1 / (a * w);
    out.energy_per_cycle_j = energy / cycles;

    // Travel increments, attributed to the stroke direction of the increment.
    let travel = |i: usize| -> f64 {
        let ip = if i == 0 { n - 1 } else { i - 1 };
        r.stroke_m[i] - r.stroke_m[ip]
    };
    if let Some((hr, hc)) = boss_heights(point) {
        let (mut xr, mut xc) = (0.0, 0.0);
        let (mut open_r, mut open_c) = (Vec::new(), Vec::new());
        for i in 0..n {
            let dx = travel(i);
            if dx > 0.0 && r.aux_r_m[i] > hr {
                xr += dx;
                open_r.push(r.force_n[i].abs());
            } else if dx < 0.0 && r.aux_c_m[i] > hc {
                xc -= dx;
                open_c.push(r.force_n[i].abs());
            }
        }
        out.open_force_rebound_n = median(&mut open_r);
        out.open_force_compression_n = median(&mut open_c);
        out.dvr_rebound = xr / x_a;
        out.dvr_compression = xc / x_a;
        out.dvr = 0.5 * (out.dvr_rebound + out.dvr_compression);
    }
    if let Some(conv) = conventional {
        let c = resample(point, conv);
        if c.t_s.len() == n {
            let (mut xr, mut xc) = (0.0, 0.0);
            for i in 0..n {
                let dx = travel(i);
                let (f, fc) = (r.force_n[i], c.force_n[i]);
                if dx > 0.0 && fc > 0.0 && f < point.low_force_ratio * fc {
                    xr += dx;
                } else if dx < 0.0 && fc < 0.0 && f > point.low_force_ratio * fc {
                    xc -= dx;
                }
            }
            out.dvr_from_loop_rebound = xr / x_a;
            out.dvr_from_loop_compression = xc / x_a;
            out.dvr_from_loop = 0.5 * (out.dvr_from_loop_rebound + out.dvr_from_loop_compression);
        }
    }
    out
}

/// Median of the values (NaN when empty).
fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Whether two points have the same stroke (amplitude and frequency within 1e-9 relative) and
/// the same oil temperature.
fn same_stroke(a: &BenchPoint, b: &BenchPoint) -> bool {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(y.abs());
    close(a.amplitude_m, b.amplitude_m)
        && close(a.frequency_hz, b.frequency_hz)
        && a.temperature_c == b.temperature_c
}

/// The pairing rule for `dvr_from_loop`: for an `fsd` point, the index of the first
/// `hydraulic` point with the same amplitude and frequency; `None` otherwise.
pub fn pair_conventional(points: &[BenchPoint], i: usize) -> Option<usize> {
    if !matches!(points[i].model, DamperConfig::Fsd(_)) {
        return None;
    }
    points
        .iter()
        .position(|q| matches!(q.model, DamperConfig::Hydraulic(_)) && same_stroke(q, &points[i]))
}

/// Analyses recorded traces (one per point, in the same order), pairing each `fsd` point with
/// its conventional reference by [`pair_conventional`]. For an `fsd` point without a partner,
/// `reference` is asked for one (for example [`run_in_process`] of
/// [`BenchPoint::conventional_reference`]); return `None` to leave `dvr_from_loop` NaN.
pub fn analyze_all(
    points: Vec<BenchPoint>,
    traces: Vec<Trace>,
    mut reference: impl FnMut(&BenchPoint) -> Option<Trace>,
) -> Vec<(BenchPoint, PointResult, Trace)> {
    let mut extra: Vec<Option<Trace>> = vec![None; points.len()];
    for i in 0..points.len() {
        if matches!(points[i].model, DamperConfig::Fsd(_))
            && pair_conventional(&points, i).is_none()
        {
            extra[i] = reference(&points[i]);
        }
    }
    let results: Vec<PointResult> = (0..points.len())
        .map(|i| {
            let conv = pair_conventional(&points, i)
                .map(|j| &traces[j])
                .or(extra[i].as_ref());
            analyze(&points[i], &traces[i], conv)
        })
        .collect();
    points
        .into_iter()
        .zip(results)
        .zip(traces)
        .map(|((p, r), t)| (p, r, t))
        .collect()
}

/// Runs and analyses a whole bench file in process.
pub fn run_bench(file: &BenchFile) -> Result<Vec<(BenchPoint, PointResult, Trace)>, BenchError> {
    file.validate("")?;
    let traces = file
        .points
        .iter()
        .map(|p| run_in_process(p, file.coupling_step_s))
        .collect::<Result<Vec<_>, _>>()?;
    let dt = file.coupling_step_s;
    Ok(analyze_all(file.points.clone(), traces, |p| {
        p.conventional_reference()
            .and_then(|c| run_in_process(&c, dt).ok())
    }))
}

#[cfg(test)]
#[allow(clippy::approx_constant)] // 0.318 Hz is a test frequency of the reference bench
mod tests {
    use super::*;
    use crate::maxwell::{LinearParams, MaxwellParams};
    use approx::assert_relative_eq;

    /// The loop-measured DVR against a constructed loop: a "conventional" trace F = c·v and an
    /// "FSD" trace equal to it but at 0.3 of it where the stroke is in [−0.2 A, 0.6 A] moving in
    /// rebound and in [−0.7 A, −0.1 A] moving in compression, the low-force stroke fractions of
    /// the definition (x_fr, x_fc over twice the amplitude, per cycle) are 0.4 and 0.3 by
    /// construction; `analyze` measures them from the force traces alone (no valve state in
    /// them) within the resampling grid's resolution, 2π/2000 per boundary, and their mean. A
    /// reduction to 0.9 of the conventional force, above the low-force ratio of 0.8, counts
    /// nothing.
    #[test]
    fn the_loop_dvr_measures_a_constructed_loop() {
        let point = BenchPoint::new(
            "t",
            "dynamic",
            DamperConfig::from_name("fsd").unwrap(),
            0.025,
            1.0,
        );
        let c = 1.0e6;
        let trace = |low: f64| {
            let mut t = Trace::default();
            let h = 1e-4;
            let n = (point.duration_s() / h).round() as usize;
            for k in 0..=n {
                let ts = k as f64 * h;
                let (x, v) = bench_stroke(&point, ts);
                let xa = x / point.amplitude_m;
                let reduced = (v > 0.0 && (-0.2..=0.6).contains(&xa))
                    || (v < 0.0 && (-0.7..=-0.1).contains(&xa));
                let f = c * v * if reduced { low } else { 1.0 };
                t.push(
                    ts,
                    x,
                    v,
                    DamperSignals {
                        force_n: f,
                        ..Default::default()
                    },
                );
            }
            t
        };
        let conventional = trace(1.0);
        let r = analyze(&point, &trace(0.3), Some(&conventional));
        let tol = 2.0 * PI / SAMPLES_PER_CYCLE as f64;
        println!(
            "constructed loop: x_fr/2A {:.5} (0.4), x_fc/2A {:.5} (0.3), DVR {:.5} (0.35); grid tolerance {tol:.4}",
            r.dvr_from_loop_rebound, r.dvr_from_loop_compression, r.dvr_from_loop
        );
        assert!(
            (r.dvr_from_loop_rebound - 0.4).abs() <= tol,
            "{}",
            r.dvr_from_loop_rebound
        );
        assert!(
            (r.dvr_from_loop_compression - 0.3).abs() <= tol,
            "{}",
            r.dvr_from_loop_compression
        );
        assert!((r.dvr_from_loop - 0.35).abs() <= tol);
        // A reduction to 0.9 of the conventional force is above the low-force ratio (0.8).
        let r = analyze(&point, &trace(0.9), Some(&conventional));
        assert_eq!(
            (r.dvr_from_loop_rebound, r.dvr_from_loop_compression),
            (0.0, 0.0)
        );
    }

    /// The embedded default bench holds the reference study's bench tests (EN 13802 style): static
    /// (25 mm; 0.064, 0.318, 0.637, 1.237, 1.274, 1.911 Hz) and dynamic (0.5,
    /// 1, 2, 4 mm × 0.5, 1, 2, 3, 5, 10, 15 Hz) example points for both `fsd` and `hydraulic`, and
    /// every fsd point has its conventional partner.
    #[test]
    fn default_bench_holds_the_spec_points_for_both_models() {
        let b = default_bench();
        assert_eq!(b.points.len(), 2 * (6 + 4 * 7) + 2 * 2 * 5);
        // The temperature series at 25 mm / 0.637 Hz and 2 mm / 2 Hz, both models.
        for (a, f) in [(0.025, 0.637), (0.002, 2.0)] {
            for m in ["fsd", "hydraulic"] {
                let t: Vec<f64> = b
                    .points
                    .iter()
                    .filter(|p| {
                        p.group == "temperature"
                            && p.model.model_name() == m
                            && p.amplitude_m == a
                            && p.frequency_hz == f
                    })
                    .map(|p| p.temperature_c)
                    .collect();
                assert_eq!(t, vec![-20.0, 0.0, 20.0, 40.0, 60.0]);
            }
        }
        for m in ["fsd", "hydraulic"] {
            let st: Vec<f64> = b
                .points
                .iter()
                .filter(|p| p.group == "static" && p.model.model_name() == m)
                .map(|p| p.frequency_hz)
                .collect();
            assert_eq!(st, vec![0.064, 0.318, 0.637, 1.237, 1.274, 1.911]);
            assert!(
                b.points
                    .iter()
                    .filter(|p| p.group == "static")
                    .all(|p| p.amplitude_m == 0.025)
            );
        }
        for i in 0..b.points.len() {
            if b.points[i].model.model_name() == "fsd" {
                let j = pair_conventional(&b.points, i).expect("partner");
                assert!(same_stroke(&b.points[i], &b.points[j]));
            }
        }
        let s = parameter_study();
        assert!(
            s.points
                .iter()
                .all(|p| p.amplitude_m == 0.025 && p.frequency_hz == 0.637)
        );
        let hc: Vec<f64> = s
            .points
            .iter()
            .filter_map(|p| match &p.model {
                DamperConfig::Fsd(h) if p.label.contains("hc") => Some(h.fsd_rebound.boss_height_m),
                _ => None,
            })
            .collect();
        assert_eq!(hc.first().copied(), Some(0.6e-3));
        assert_eq!(hc.last().copied(), Some(2.6e-3));
    }

    /// A point whose step count exceeds MAX_STEPS_PER_POINT (1e-6 s at
    /// 0.001 Hz: 2e9 steps) is refused at validation, naming the field, its value and the
    /// limit, before anything is allocated; the same point at 1 ms passes; `run_in_process`
    /// refuses it too.
    #[test]
    fn bench_refuses_points_with_too_many_steps() {
        let text = "coupling_step_s = 1e-6\n[[points]]\nlabel = \"slow\"\namplitude_m = 0.025\nfrequency_hz = 0.001\nmodel = { model = \"c800\" }\n";
        let e = BenchFile::from_toml(text).unwrap_err().to_string();
        assert!(
            e.contains("coupling_step_s = 0.000001")
                && e.contains("2.000e9 steps")
                && e.contains("at most 2000000"),
            "{e}"
        );
        assert!(BenchFile::from_toml(&text.replace("1e-6", "1e-3")).is_ok());
        let p = BenchPoint::new(
            "slow",
            "t",
            DamperConfig::from_name("c800").unwrap(),
            0.025,
            0.001,
        );
        assert!(
            run_in_process(&p, 1e-6)
                .unwrap_err()
                .to_string()
                .contains("at most 2000000")
        );
    }

    #[test]
    fn bench_files_refuse_unknown_fields_and_duplicate_labels() {
        let ok = "[[points]]\nlabel = \"a\"\namplitude_m = 0.025\nfrequency_hz = 1.0\nmodel = { model = \"c800\" }\n";
        assert!(BenchFile::from_toml(ok).is_ok());
        assert!(BenchFile::from_toml(&format!("{ok}foo = 1\n")).is_err());
        let e = BenchFile::from_toml(&format!("{ok}{ok}")).unwrap_err();
        assert!(e.to_string().contains("points[1].label"), "{e}");
        let e = BenchFile::from_toml(&ok.replace("0.025", "-1.0")).unwrap_err();
        assert!(e.to_string().contains("points[0].amplitude_m"), "{e}");
        let e = BenchFile::from_toml(&ok.replace("\"a\"", "\"a/b\"")).unwrap_err();
        assert!(e.to_string().contains("label"), "{e}");
    }

    /// Closed form for the analysis: a linear dashpot has K' = 0 and c = c exactly, peak force
    /// c A ω, dissipated energy π c ω A² per cycle; a Maxwell element below blow-off has
    /// K' = k (ωc)² / (k² + (ωc)²), c_eq = c k² / (k² + (ωc)²).
    #[test]
    fn analysis_recovers_closed_form_stiffness_and_damping() {
        let c = 3e5;
        let p = BenchPoint::new(
            "lin",
            "t",
            DamperConfig::Linear(LinearParams {
                damping_ns_per_m: c,
            }),
            0.002,
            2.0,
        );
        let r = analyze(&p, &run_in_process(&p, 1e-3).unwrap(), None);
        let w = 2.0 * PI * 2.0;
        // Linear resampling of the 1 ms trace bounds the error by (ω Δt)²/8 = 2e-5.
        assert_relative_eq!(r.dynamic_damping_ns_per_m, c, max_relative = 5e-5);
        assert!(r.dynamic_stiffness_n_per_m.abs() < 1e-6 * c * w);
        assert_relative_eq!(r.peak_force_rebound_n, c * 0.002 * w, max_relative = 5e-5);
        assert_relative_eq!(
            r.energy_per_cycle_j,
            PI * c * w * 0.002 * 0.002,
            max_relative = 5e-5
        );
        assert_eq!(r.dvr, 0.0);
        assert!(r.dvr_from_loop.is_nan());

        let mp = MaxwellParams::preset(400e3);
        let p = BenchPoint {
            settle_cycles: 3,
            ..BenchPoint::new("mx", "t", DamperConfig::Maxwell(mp), 0.0002, 10.0)
        };
        let r = analyze(&p, &run_in_process(&p, 1e-4).unwrap(), None);
        let (k, c, w) = (
            mp.series_stiffness_n_per_m,
            mp.damping_ns_per_m,
            2.0 * PI * 10.0,
        );
        assert_relative_eq!(
            r.dynamic_stiffness_n_per_m,
            k * (w * c).powi(2) / (k * k + (w * c).powi(2)),
            max_relative = 3e-3
        );
        assert_relative_eq!(
            r.dynamic_damping_ns_per_m,
            c * k * k / (k * k + (w * c).powi(2)),
            max_relative = 3e-3
        );
    }

    /// DVR bookkeeping on a synthetic trace: an FSD valve state that is beyond h_c exactly on
    /// the second half of each stroke gives η_r = η_c = 0.5; a loop whose force is halved there
    /// gives the same from the loop against the unchanged conventional loop.
    #[test]
    fn dvr_from_valve_state_and_from_loop_on_a_synthetic_trace() {
        let p = BenchPoint::new(
            "syn",
            "t",
            DamperConfig::from_name("fsd").unwrap(),
            0.025,
            1.0,
        );
        let hc = 1.4e-3;
        let dt = 1e-4;
        let n = (p.duration_s() / dt).round() as usize;
        let (mut fsd, mut conv) = (Trace::default(), Trace::default());
        for k in 0..=n {
            let t = k as f64 * dt;
            let (x, v) = bench_stroke(&p, t);
            let f = 1e4 * v.signum();
            // Second half of a stroke: the stroke moves away from 0 in the direction of v.
            let open = x * v > 0.0;
            let s = DamperSignals {
                force_n: if open { 0.5 * f } else { f },
                aux_travel_rebound_m: if open && v > 0.0 { 2.0 * hc } else { 0.0 },
                aux_travel_compression_m: if open && v < 0.0 { 2.0 * hc } else { 0.0 },
                ..Default::default()
            };
            fsd.push(t, x, v, s);
            conv.push(
                t,
                x,
                v,
                DamperSignals {
                    force_n: f,
                    ..Default::default()
                },
            );
        }
        let r = analyze(&p, &fsd, Some(&conv));
        assert_relative_eq!(r.dvr_rebound, 0.5, epsilon = 2e-3);
        assert_relative_eq!(r.dvr_compression, 0.5, epsilon = 2e-3);
        assert_relative_eq!(r.dvr_from_loop, 0.5, epsilon = 2e-3);
    }
}
