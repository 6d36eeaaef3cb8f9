//! Ride and safety metrics over the time series of a run (the outputs of the reference study's
//! scenarios).
//!
//! Every function takes uniformly sampled series (sample interval `dt_s`). The vehicle-side
//! series are [`VehicleSignals`]; the yaw-damper outputs come from the damper participants and are
//! passed separately (per sample, index = `schemas::Position`): [`compute_with_dampers`] takes
//! the dampers' whole [`DamperSignals`], [`compute`] only their forces (FSD metrics then 0).
//!
//! **Measured record.** Every metric uses the record after its first
//! [`MetricsOptions::skip_initial_s`] (default 2 s): the start transient of the vehicle (wheel
//! loads of 169–238 kN for t < 0.5 s, a Y/Q spike at t ≈ 0.02 s) and, in the straight scenarios,
//! the tangent run-in before the measured 800 m section are left out.
//!
//! Definitions:
//! * **Windows** ([`MetricsOptions::sperling_window_s`] = W; GB 5599's Sperling sum depends on the
//!   record length, so the window is fixed and stated). The Sperling index and the band-limited
//!   frame maxima are computed over windows: with W > 0 the measured record is cut into
//!   consecutive, non-overlapping windows of W from its start, each evaluated on its own, and the
//!   largest window value is reported. A trailing part shorter than W is left out of the Sperling
//!   index (a shorter window has another frequency resolution) and is its own, shorter window for
//!   the frame maxima (so that every sample's maximum counts). A measured record shorter than W is
//!   one window over the whole record (its length is then reported as
//!   [`Metrics::ride_index_window_s`], else W). With W = 0 the window is always the whole measured
//!   record: the metrics then depend on the run's length, and so does the memory of their streamed
//!   computation ([`MetricsStream`]: the decimated record and its end-of-run transforms grow with
//!   the run), while with W > 0 it is bounded by one window. The shipped scenarios set W to their
//!   measured section (14.4 s, the straight scenarios' 800 m at 200 km/h; 13.75 s for the S-curve),
//!   so that a run of the scenario's own duration is one window, its whole measured record.
//! * **Sperling ride index** (GB 5599 form), over the windows above (frequency
//!   resolution 1/window, 0.069 Hz for the 14.4 s of the straight scenarios' 800 m section at
//!   200 km/h). In a window of N samples the single-sided amplitude
//!   spectrum `A_i = 2 |X_i| / N` (rectangular window, mean kept) gives
//!   `W = 3.57 (Σ A_i³ F(f_i) / f_i)^0.1` over the lines 0.5 ≤ f_i ≤ 40 Hz, which equals
//!   `(Σ W_i¹⁰)^0.1` with `W_i = 3.57 (A_i³ F(f_i)/f_i)^0.1`. Weightings `F(f)` exactly as
//!   GB 5599 gives them ([`sperling_weighting`]).
//! * **Welch PSD**: Hann window, segments of [`MetricsOptions::welch_segment_s`] (default 8 s,
//!   0.125 Hz line spacing), 50 % overlap, the segment mean removed, one-sided density in
//!   (m/s²)²/Hz normalised so that `Σ P Δf` is the variance. (Two sines are separated with a Hann
//!   window only about 3 lines apart: 0.375 Hz with 8 s segments.)
//! * **Band-limited maximum** (frame accelerations), over the windows above: each window
//!   filtered on its own by an ideal (FFT brick-wall, zero-phase, the window taken as periodic)
//!   band-pass of [`MetricsOptions::band_low_hz`]–[`MetricsOptions::band_high_hz`]
//!   (default 0.5–10 Hz), then the largest absolute value over all windows.
//! * **FSD valve activity** per damper position: the largest auxiliary-piston travel of its two
//!   FSD valves (`DamperSignals::aux_travel_rebound_m`, `aux_travel_compression_m`), and the
//!   fraction of the measured samples in which a bypass is open, i.e. the bypass flow of either
//!   valve (`fsd_flow_rebound_m3_per_s`, `fsd_flow_compression_m3_per_s`) exceeds
//!   [`MetricsOptions::fsd_bypass_open_flow_m3_per_s`] in magnitude (the hydraulic model's bypass
//!   port has zero area, hence exactly zero flow, while the travel is below the boss height).

use crate::VehicleSignals;
use rustfft::FftPlanner;
use rustfft::num_complex::Complex;
use schemas::validate::{self, ConfigError, Validate};
use schemas::wire::DamperSignals;
use serde::{Deserialize, Serialize};

pub mod keyed;
mod stream;
pub use stream::MetricsStream;

/// Errors of a metrics computation.
#[derive(Debug, thiserror::Error)]
pub enum MetricsError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("{what}: the record has {samples} samples, needs at least {needed}")]
    TooShort {
        what: &'static str,
        samples: usize,
        needed: usize,
    },
    #[error("damper force series has {damper} samples but the vehicle series has {vehicle}")]
    LengthMismatch { vehicle: usize, damper: usize },
}

/// Direction of the Sperling frequency weighting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Lateral,
    Vertical,
}

/// Options of the metrics computation (the windows are part of the definitions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsOptions {
    /// Which carbody floor point the ride index, rms and PSD use: 1 = above the bogie 1 (leading)
    /// centre, 2 = above the bogie 2 centre. Default 1.
    pub carbody_point_bogie: u32,
    /// Window of the Sperling index and of the band-limited frame maxima, s. 0 (the default of
    /// the struct): one window over the whole measured record (after `skip_initial_s`), memory
    /// of the streamed metrics growing with the run; > 0: consecutive windows of this length,
    /// the largest value reported, a record shorter than it one window (see the module docs).
    /// The shipped scenarios set their measured section's length.
    pub sperling_window_s: f64,
    /// Welch segment length, s. Default 8 s (0.125 Hz line spacing).
    pub welch_segment_s: f64,
    /// Lower edge of the band-pass of the frame acceleration maximum, Hz. Default 0.5 Hz.
    pub band_low_hz: f64,
    /// Upper edge of that band-pass, Hz. Default 10 Hz.
    pub band_high_hz: f64,
    /// Initial part of the record left out of every metric (transient of the start, run-in), s.
    /// Default 2 s: the start transient of the locomotive (wheel loads off their static value)
    /// has died out well within it (measured: ≤ 0.5 s).
    pub skip_initial_s: f64,
    /// Bypass flow above which an FSD bypass counts as open, m³/s. Default 1e-9 m³/s (1 mm³/s,
    /// ASSUMED: a round-off guard only; the model's bypass flow is exactly 0 while the port is
    /// closed, and 1e-9 m³/s corresponds to a piston speed of 0.3 µm/s on a 3.1e-3 m² annulus).
    pub fsd_bypass_open_flow_m3_per_s: f64,
    /// Track length of the sliding mean applied to Y/Q before its maximum is taken, m. Default
    /// 2 m, the EN 14363 assessment window: a one-sample flange-impact spike (resolved by no
    /// coupling step) does not set the derailment coefficient, a flange climb lasting 2 m does.
    /// 0: the per-sample maximum.
    pub yq_window_m: f64,
}

impl Default for MetricsOptions {
    fn default() -> Self {
        Self {
            carbody_point_bogie: 1,
            sperling_window_s: 0.0,
            welch_segment_s: 8.0,
            band_low_hz: 0.5,
            band_high_hz: 10.0,
            skip_initial_s: 2.0,
            fsd_bypass_open_flow_m3_per_s: 1e-9,
            yq_window_m: 2.0,
        }
    }
}

impl Validate for MetricsOptions {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        if !(1..=2).contains(&self.carbody_point_bogie) {
            return Err(ConfigError::new(
                validate::join(path, "carbody_point_bogie"),
                self.carbody_point_bogie,
                "must be 1 or 2",
            ));
        }
        if self.sperling_window_s != 0.0 {
            validate::in_range(
                path,
                "sperling_window_s",
                self.sperling_window_s,
                0.5,
                600.0,
            )?;
        }
        validate::in_range(path, "welch_segment_s", self.welch_segment_s, 0.1, 600.0)?;
        validate::positive(path, "band_low_hz", self.band_low_hz)?;
        validate::positive(path, "band_high_hz", self.band_high_hz)?;
        if self.band_high_hz <= self.band_low_hz {
            return Err(ConfigError::new(
                validate::join(path, "band_high_hz"),
                self.band_high_hz,
                "must exceed band_low_hz",
            ));
        }
        validate::non_negative(path, "skip_initial_s", self.skip_initial_s)?;
        validate::in_range(path, "yq_window_m", self.yq_window_m, 0.0, 100.0)?;
        validate::positive(
            path,
            "fsd_bypass_open_flow_m3_per_s",
            self.fsd_bypass_open_flow_m3_per_s,
        )
    }
}

/// Metrics of a run. Wheelsets are numbered 1–4 from the front (index 0–3), frames 1–2, dampers by
/// `schemas::Position` index; in the JSON those are objects keyed by name (`wheelset-1` …,
/// `frame-1`, `frame-2`, `front-left` …: [`keyed`]). Every metric is over the measured record: the
/// run after its first `skip_initial_s` (the `[metrics]` options of the scenario; default 2 s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Metrics {
    /// Sperling lateral ride index (GB 5599 weighting) of the carbody floor lateral acceleration
    /// at the point chosen by [`MetricsOptions::carbody_point_bogie`] (floor height and signal as
    /// defined by the vehicle model: for the locomotive the accelerometer signal, gravity
    /// component of roll included). The largest value over the windows of `sperling_window_s`
    /// (one window, the whole measured record, when it is 0 or longer than the record; see the
    /// module docs).
    pub ride_index_lateral: f64,
    /// Length of the window the ride index is computed over, s: `sperling_window_s` when the
    /// measured record holds at least one such window, else (or when it is 0) the measured
    /// record's length.
    pub ride_index_window_s: f64,
    /// Root mean square of the same carbody lateral acceleration over the measured record (mean
    /// not removed), m/s².
    pub carbody_lateral_accel_rms_mps2: f64,
    /// Largest value of the Welch PSD of that acceleration (f > 0), (m/s²)²/Hz; segments of
    /// `welch_segment_s` (default 8 s), see the module docs.
    pub carbody_lateral_accel_psd_peak: f64,
    /// Frequency of that PSD peak, Hz (on the PSD's line grid, spacing [`Self::psd_resolution_hz`]).
    pub carbody_lateral_accel_psd_peak_hz: f64,
    /// Line spacing of that PSD, Hz: 1 / `welch_segment_s` (0.125 Hz by default).
    pub psd_resolution_hz: f64,
    /// Largest value of the Welch PSD (f > 0) of the frame lateral acceleration at the frame
    /// centre (not band-passed), (m/s²)²/Hz, frames 1 and 2; the carbody's segments and line grid
    /// (the bogie's hunting and ride in the frequency domain).
    #[serde(with = "keyed::per_frame")]
    #[schemars(with = "keyed::PerFrame")]
    pub frame_lateral_accel_psd_peak: [f64; 2],
    /// Frequency of that peak, Hz, frames 1 and 2.
    #[serde(with = "keyed::per_frame")]
    #[schemars(with = "keyed::PerFrame")]
    pub frame_lateral_accel_psd_peak_hz: [f64; 2],
    /// Largest absolute frame lateral acceleration (frame centre) after the 0.5–10 Hz band-pass,
    /// m/s², frames 1 and 2: the largest over the windows of `sperling_window_s`, each
    /// band-passed on its own (the trailing part shorter than a window included as its own
    /// window; the whole measured record when it is 0 or longer than the record).
    #[serde(with = "keyed::per_frame")]
    #[schemars(with = "keyed::PerFrame")]
    pub frame_lateral_accel_max_mps2: [f64; 2],
    /// Largest absolute wheelset lateral force (axle-box "H" force on the wheelset), N,
    /// wheelsets 1–4.
    #[serde(with = "keyed::per_wheelset")]
    #[schemars(with = "keyed::PerWheelset")]
    pub wheelset_lateral_force_max_n: [f64; 4],
    /// Largest derailment coefficient Y/Q per wheelset over both wheels: Y is the lateral force
    /// of the wheel on its rail counted positive outward (away from the track centre, the
    /// flange-climbing direction), Q the vertical wheel force; samples with Q < 1 kN (wheel
    /// unloaded) count as 0. Per wheel, Y/Q is averaged over a sliding window of
    /// [`MetricsOptions::yq_window_m`] of track (default 2 m, EN 14363) before the maximum is
    /// taken. Wheelsets 1–4.
    #[serde(with = "keyed::per_wheelset")]
    #[schemars(with = "keyed::PerWheelset")]
    pub yq_max: [f64; 4],
    /// Largest absolute yaw-damper force, N, per position (front-left, front-right, rear-left,
    /// rear-right), from the damper participants' force series.
    #[serde(with = "keyed::per_position")]
    #[schemars(with = "keyed::PerPosition")]
    pub yaw_damper_force_max_n: [f64; 4],
    /// Largest FSD auxiliary-piston travel of the two valves (rebound, compression) of the damper,
    /// m, per position (0 for dampers without FSD valves). Compare with the damper's boss height:
    /// the bypass opens only past it.
    #[serde(with = "keyed::per_position")]
    #[schemars(with = "keyed::PerPosition")]
    pub fsd_aux_travel_max_m: [f64; 4],
    /// Fraction (0–1) of the measured samples in which the damper's FSD bypass is open: the
    /// bypass flow of either valve exceeds `fsd_bypass_open_flow_m3_per_s` (default 1e-9 m³/s)
    /// in magnitude; per position (0 without FSD valves).
    #[serde(with = "keyed::per_position")]
    #[schemars(with = "keyed::PerPosition")]
    pub fsd_bypass_open_fraction: [f64; 4],
}

/// The Sperling weighting F(f) of GB 5599 (f in Hz; 0 below 0.5 Hz).
pub fn sperling_weighting(direction: Direction, f_hz: f64) -> f64 {
    let f = f_hz;
    if f < 0.5 {
        return 0.0;
    }
    match direction {
        Direction::Lateral => {
            if f <= 5.4 {
                0.8 * f * f
            } else if f <= 26.0 {
                650.0 / (f * f)
            } else {
                1.0
            }
        }
        Direction::Vertical => {
            if f <= 5.9 {
                0.325 * f * f
            } else if f <= 20.0 {
                400.0 / (f * f)
            } else {
                1.0
            }
        }
    }
}

fn fft(x: &[f64]) -> Vec<Complex<f64>> {
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
    let mut planner = FftPlanner::new();
    planner.plan_fft_forward(buf.len()).process(&mut buf);
    buf
}

/// Sperling index of one window of samples (the whole slice), the GB 5599 sum over 0.5–40 Hz.
pub fn sperling_window(accel_m_per_s2: &[f64], dt_s: f64, direction: Direction) -> f64 {
    let n = accel_m_per_s2.len();
    if n < 2 {
        return 0.0;
    }
    let x = fft(accel_m_per_s2);
    let df = 1.0 / (n as f64 * dt_s);
    let mut sum = 0.0;
    for (k, xk) in x.iter().enumerate().take(n / 2 + 1).skip(1) {
        let f = k as f64 * df;
        if !(0.5..=40.0).contains(&f) {
            continue;
        }
        let a = if 2 * k == n {
            xk.norm() / n as f64
        } else {
            2.0 * xk.norm() / n as f64
        };
        sum += a.powi(3) * sperling_weighting(direction, f) / f;
    }
    3.57 * sum.powf(0.1)
}

/// Samples per metrics window of `window_s` (0: the whole record) over a record of `len`
/// samples `dt_s` apart: `round(window_s / dt_s)`, or `len` when the record is shorter than one
/// window (a record shorter than the window is one window over the whole record).
pub fn window_samples(window_s: f64, dt_s: f64, len: usize) -> usize {
    if window_s == 0.0 {
        len
    } else {
        ((window_s / dt_s).round() as usize).min(len)
    }
}

/// Sperling ride index: the largest window value over consecutive windows of `window_s` from the
/// start of the slice (a trailing part shorter than a window is not used); with `window_s = 0`,
/// or a slice shorter than one window, one window over the whole slice.
pub fn sperling(
    accel_m_per_s2: &[f64],
    dt_s: f64,
    window_s: f64,
    direction: Direction,
) -> Result<f64, MetricsError> {
    let nw = window_samples(window_s, dt_s, accel_m_per_s2.len());
    if nw < 2 {
        return Err(MetricsError::TooShort {
            what: "Sperling window",
            samples: accel_m_per_s2.len(),
            needed: 2,
        });
    }
    Ok(accel_m_per_s2
        .chunks_exact(nw)
        .map(|w| sperling_window(w, dt_s, direction))
        .fold(0.0, max_or_nan))
}

/// The larger of two window values, NaN if either is (`f64::max` would drop a NaN window, so a
/// non-finite record would give a finite index).
pub(crate) fn max_or_nan(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Welch PSD estimate: (frequencies in Hz, one-sided density in unit²/Hz). See the module docs.
pub fn welch_psd(
    x: &[f64],
    dt_s: f64,
    segment_s: f64,
) -> Result<(Vec<f64>, Vec<f64>), MetricsError> {
    let ns = (segment_s / dt_s).round() as usize;
    if ns < 8 || x.len() < ns {
        return Err(MetricsError::TooShort {
            what: "Welch segment",
            samples: x.len(),
            needed: ns.max(8),
        });
    }
    let w: Vec<f64> = (0..ns)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / ns as f64).cos())
        .collect();
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let fs = 1.0 / dt_s;
    let hop = ns / 2;
    let nf = ns / 2 + 1;
    let mut psd = vec![0.0; nf];
    let mut count = 0usize;
    let mut planner = FftPlanner::new();
    let plan = planner.plan_fft_forward(ns);
    let mut start = 0;
    while start + ns <= x.len() {
        let seg = &x[start..start + ns];
        let mean = seg.iter().sum::<f64>() / ns as f64;
        let mut buf: Vec<Complex<f64>> = seg
            .iter()
            .zip(&w)
            .map(|(v, wi)| Complex::new((v - mean) * wi, 0.0))
            .collect();
        plan.process(&mut buf);
        for k in 0..nf {
            let scale = if k == 0 || 2 * k == ns { 1.0 } else { 2.0 };
            psd[k] += scale * buf[k].norm_sqr() / (fs * w2);
        }
        count += 1;
        start += hop.max(1);
    }
    for p in &mut psd {
        *p /= count as f64;
    }
    let freqs = (0..nf).map(|k| k as f64 * fs / ns as f64).collect();
    Ok((freqs, psd))
}

/// Root mean square.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Ideal (FFT brick-wall, zero-phase) band-pass of `low_hz`–`high_hz`.
pub fn band_pass(x: &[f64], dt_s: f64, low_hz: f64, high_hz: f64) -> Vec<f64> {
    let n = x.len();
    if n == 0 {
        return Vec::new();
    }
    let mut buf = fft(x);
    let df = 1.0 / (n as f64 * dt_s);
    for (k, b) in buf.iter_mut().enumerate() {
        let kk = k.min(n - k);
        let f = kk as f64 * df;
        if f < low_hz || f > high_hz {
            *b = Complex::new(0.0, 0.0);
        }
    }
    let mut planner = FftPlanner::new();
    planner.plan_fft_inverse(n).process(&mut buf);
    buf.iter().map(|c| c.re / n as f64).collect()
}

/// Largest absolute value after the band-pass.
pub fn band_pass_max(x: &[f64], dt_s: f64, low_hz: f64, high_hz: f64) -> f64 {
    band_pass(x, dt_s, low_hz, high_hz)
        .iter()
        .fold(0.0, |m, v| m.max(v.abs()))
}

/// The band-limited maximum over windows (definition in the module docs): the slice cut into
/// consecutive windows of `window_s` from its start, each band-passed on its own
/// ([`band_pass_max`]), the largest value; a trailing part shorter than a window is its own,
/// shorter window (so that every sample is in one window); with `window_s = 0`, or a slice
/// shorter than one window, one window over the whole slice.
pub fn band_pass_max_windowed(
    x: &[f64],
    dt_s: f64,
    window_s: f64,
    low_hz: f64,
    high_hz: f64,
) -> f64 {
    let nw = window_samples(window_s, dt_s, x.len()).max(1);
    x.chunks(nw)
        .map(|w| band_pass_max(w, dt_s, low_hz, high_hz))
        .fold(0.0, max_or_nan)
}

/// Largest over both wheels of wheelset `k` of Y/Q averaged over a sliding window of `window_m`
/// of track (definition in [`Metrics::yq_max`]); per sample where the speed is 0 or the window
/// shorter than one sample.
pub fn yq_max_of(sig: &[VehicleSignals], k: usize, dt_s: f64, window_m: f64) -> f64 {
    yq_windowed(sig, k, dt_s, window_m)
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The signal whose maximum is [`yq_max_of`]: at every sample from the end of the first window
/// on, the larger over both wheels of wheelset `k` of Y/Q averaged over the `window_m` of track
/// that end there (`sig.len() − w + 1` values for a window of `w` samples; none when the slice is
/// shorter than one window). What the report plots as the metric's signal.
pub fn yq_windowed(sig: &[VehicleSignals], k: usize, dt_s: f64, window_m: f64) -> Vec<f64> {
    let speed = sig.first().map_or(0.0, |s| s.speed_m_per_s);
    let w = if speed > 0.0 && window_m > 0.0 {
        ((window_m / (speed * dt_s)).round() as usize).clamp(1, sig.len().max(1))
    } else {
        1
    };
    let mut out = vec![f64::NEG_INFINITY; (sig.len() + 1).saturating_sub(w)];
    for side in 0..2 {
        let r: Vec<f64> = sig.iter().map(|s| yq_wheel(s, k, side)).collect();
        let mut sum: f64 = r.iter().take(w).sum();
        if r.len() >= w {
            out[0] = out[0].max(sum / w as f64);
        }
        for i in w..r.len() {
            sum += r[i] - r[i - w];
            out[i + 1 - w] = out[i + 1 - w].max(sum / w as f64);
        }
    }
    out
}

/// Y/Q of one wheel (`side` 0 left, 1 right) of wheelset `k`, outward positive; 0 when Q < 1 kN.
fn yq_wheel(s: &VehicleSignals, k: usize, side: usize) -> f64 {
    let q = s.wheel_vertical_force_n[2 * k + side];
    if q < 1e3 {
        return 0.0;
    }
    let y_on_wheel = s.wheel_lateral_force_n[2 * k + side];
    let y_out = if side == 0 { -y_on_wheel } else { y_on_wheel };
    y_out / q
}

/// Largest per-sample Y/Q over both wheels of wheelset `k` (samples with Q < 1 kN skipped).
pub fn yq_of(s: &VehicleSignals, k: usize) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for side in 0..2 {
        let q = s.wheel_vertical_force_n[2 * k + side];
        if q < 1e3 {
            continue;
        }
        // Rail-on-wheel lateral force (+y) → wheel-on-rail, outward positive.
        let y_on_wheel = s.wheel_lateral_force_n[2 * k + side];
        let y_out = if side == 0 { -y_on_wheel } else { y_on_wheel };
        best = best.max(y_out / q);
    }
    best
}

/// Number of leading samples the metrics leave out (`skip_initial_s` over `dt_s`, rounded, at
/// most `len`).
pub fn skipped_samples(opts: &MetricsOptions, dt_s: f64, len: usize) -> usize {
    ((opts.skip_initial_s / dt_s).round() as usize).min(len)
}

/// Largest FSD auxiliary-piston travel (both valves) and bypass-open fraction of one damper's
/// series (definitions in [`Metrics::fsd_aux_travel_max_m`], [`Metrics::fsd_bypass_open_fraction`]).
pub fn fsd_activity(
    series: impl ExactSizeIterator<Item = DamperSignals>,
    open_flow_m3_per_s: f64,
) -> (f64, f64) {
    let n = series.len();
    let (mut travel, mut open) = (0.0f64, 0usize);
    for d in series {
        travel = travel
            .max(d.aux_travel_rebound_m.abs())
            .max(d.aux_travel_compression_m.abs());
        open += fsd_open(&d, open_flow_m3_per_s) as usize;
    }
    (travel, if n == 0 { 0.0 } else { open as f64 / n as f64 })
}

/// Whether a damper's FSD bypass is open in a sample ([`Metrics::fsd_bypass_open_fraction`]).
fn fsd_open(d: &DamperSignals, open_flow_m3_per_s: f64) -> bool {
    d.fsd_flow_rebound_m3_per_s.abs() > open_flow_m3_per_s
        || d.fsd_flow_compression_m3_per_s.abs() > open_flow_m3_per_s
}

/// The length of the windows the ride index is computed over, s: `window_s` when the measured
/// record of `len` samples holds at least one window of it, else (and for `window_s = 0`) the
/// record's length.
pub fn ride_index_window_s(window_s: f64, dt_s: f64, len: usize) -> f64 {
    if window_s != 0.0 && window_samples(window_s, dt_s, usize::MAX) <= len {
        window_s
    } else {
        len as f64 * dt_s
    }
}

/// The largest PSD line above f = 0 and its frequency (the first of equal lines).
fn psd_peak(f: &[f64], psd: &[f64]) -> (f64, f64) {
    let (mut peak, mut peak_hz) = (0.0, 0.0);
    for (fi, pi) in f.iter().zip(psd).skip(1) {
        if *pi > peak {
            peak = *pi;
            peak_hz = *fi;
        }
    }
    (peak, peak_hz)
}

/// All metrics of a run from the vehicle signals and the damper forces only (FSD activity
/// metrics 0). `signals[i]` and `damper_forces_n[i]` are the samples at `t = i·dt_s`.
pub fn compute(
    signals: &[VehicleSignals],
    damper_forces_n: &[[f64; 4]],
    dt_s: f64,
    opts: &MetricsOptions,
) -> Result<Metrics, MetricsError> {
    let dampers: Vec<[DamperSignals; 4]> = damper_forces_n
        .iter()
        .map(|f| {
            std::array::from_fn(|i| DamperSignals {
                force_n: f[i],
                ..DamperSignals::default()
            })
        })
        .collect();
    compute_with_dampers(signals, &dampers, dt_s, opts)
}

/// All metrics of a run. `signals[i]` and `dampers[i]` (per position; all zero where no damper
/// is) are the samples at `t = i·dt_s`.
pub fn compute_with_dampers(
    signals: &[VehicleSignals],
    dampers: &[[DamperSignals; 4]],
    dt_s: f64,
    opts: &MetricsOptions,
) -> Result<Metrics, MetricsError> {
    opts.validate("metrics")?;
    validate::positive("metrics", "dt_s", dt_s)?;
    if dampers.len() != signals.len() {
        return Err(MetricsError::LengthMismatch {
            vehicle: signals.len(),
            damper: dampers.len(),
        });
    }
    let skip = skipped_samples(opts, dt_s, signals.len());
    let sig = &signals[skip..];
    let fd = &dampers[skip..];
    let p = (opts.carbody_point_bogie - 1) as usize;
    let acc: Vec<f64> = sig
        .iter()
        .map(|s| s.carbody_lateral_accel_m_per_s2[p])
        .collect();
    let ride = sperling(&acc, dt_s, opts.sperling_window_s, Direction::Lateral)?;
    let (f, psd) = welch_psd(&acc, dt_s, opts.welch_segment_s)?;
    let (peak, peak_hz) = psd_peak(&f, &psd);
    let mut frame_psd = [(0.0, 0.0); 2];
    for (j, fp) in frame_psd.iter_mut().enumerate() {
        let a: Vec<f64> = sig
            .iter()
            .map(|s| s.frame_lateral_accel_m_per_s2[j])
            .collect();
        let (f, psd) = welch_psd(&a, dt_s, opts.welch_segment_s)?;
        *fp = psd_peak(&f, &psd);
    }
    let frame: [f64; 2] = std::array::from_fn(|j| {
        let a: Vec<f64> = sig
            .iter()
            .map(|s| s.frame_lateral_accel_m_per_s2[j])
            .collect();
        band_pass_max_windowed(
            &a,
            dt_s,
            opts.sperling_window_s,
            opts.band_low_hz,
            opts.band_high_hz,
        )
    });
    let h: [f64; 4] = std::array::from_fn(|k| {
        sig.iter()
            .fold(0.0f64, |m, s| m.max(s.wheelset_lateral_force_n[k].abs()))
    });
    let yq: [f64; 4] = std::array::from_fn(|k| {
        let v = yq_max_of(sig, k, dt_s, opts.yq_window_m);
        if v.is_finite() { v } else { 0.0 }
    });
    let fmax: [f64; 4] =
        std::array::from_fn(|i| fd.iter().fold(0.0f64, |m, f| m.max(f[i].force_n.abs())));
    let fsd: [(f64, f64); 4] = std::array::from_fn(|i| {
        fsd_activity(fd.iter().map(|d| d[i]), opts.fsd_bypass_open_flow_m3_per_s)
    });
    Ok(Metrics {
        ride_index_lateral: ride,
        ride_index_window_s: ride_index_window_s(opts.sperling_window_s, dt_s, acc.len()),
        carbody_lateral_accel_rms_mps2: rms(&acc),
        carbody_lateral_accel_psd_peak: peak,
        carbody_lateral_accel_psd_peak_hz: peak_hz,
        psd_resolution_hz: f.get(1).copied().unwrap_or(0.0),
        frame_lateral_accel_psd_peak: frame_psd.map(|p| p.0),
        frame_lateral_accel_psd_peak_hz: frame_psd.map(|p| p.1),
        frame_lateral_accel_max_mps2: frame,
        wheelset_lateral_force_max_n: h,
        yq_max: yq,
        yaw_damper_force_max_n: fmax,
        fsd_aux_travel_max_m: fsd.map(|a| a.0),
        fsd_bypass_open_fraction: fsd.map(|a| a.1),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    fn sine(a: f64, f: f64, dt: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| a * (2.0 * PI * f * i as f64 * dt).sin())
            .collect()
    }

    /// Hand-computed Sperling values (GB 5599): a pure sine of amplitude A at f, integer cycles in
    /// the 5 s window, is one spectral line, so W = 3.57 (A³ F(f) / f)^0.1.
    /// Lateral 0.5 m/s² at 2 Hz: F = 0.8·4 = 3.2, W = 3.57 · 0.2^0.1 = 3.0393.
    /// Vertical 0.3 m/s² at 8 Hz: F = 400/64 = 6.25, W = 3.57 (0.027 · 6.25 / 8)^0.1 = 3.57 · 0.6799 = 2.4271.
    /// Two lines combine as (W1¹⁰ + W2¹⁰)^0.1; the cm/s² form 0.896 (a³F/f)^0.1 agrees.
    #[test]
    fn sperling_matches_hand_computed_sines() {
        let dt = 1e-3;
        let n = 5000;
        let w = sperling(&sine(0.5, 2.0, dt, n), dt, 5.0, Direction::Lateral).unwrap();
        assert_relative_eq!(w, 3.57 * 0.2f64.powf(0.1), max_relative = 1e-9);
        assert_relative_eq!(w, 3.0393, max_relative = 1e-4);
        assert_relative_eq!(
            w,
            0.896 * (50.0f64.powi(3) * 3.2 / 2.0).powf(0.1),
            max_relative = 2e-3
        );
        let wv = sperling(&sine(0.3, 8.0, dt, n), dt, 5.0, Direction::Vertical).unwrap();
        assert_relative_eq!(
            wv,
            3.57 * (0.027f64 * 6.25 / 8.0).powf(0.1),
            max_relative = 1e-9
        );
        assert_relative_eq!(wv, 2.4271, max_relative = 1e-4);
        // Two lines: 2 Hz lateral + 7 Hz lateral (650/49).
        let x: Vec<f64> = sine(0.5, 2.0, dt, n)
            .iter()
            .zip(sine(0.2, 7.0, dt, n))
            .map(|(a, b)| a + b)
            .collect();
        let w1 = 3.57 * (0.125f64 * 3.2 / 2.0).powf(0.1);
        let w2 = 3.57 * (0.008f64 * (650.0 / 49.0) / 7.0).powf(0.1);
        assert_relative_eq!(
            sperling(&x, dt, 5.0, Direction::Lateral).unwrap(),
            (w1.powi(10) + w2.powi(10)).powf(0.1),
            max_relative = 1e-9
        );
        // Lines outside 0.5–40 Hz do not count.
        let y: Vec<f64> = sine(0.5, 2.0, dt, n)
            .iter()
            .zip(sine(1.0, 0.2, dt, n))
            .zip(sine(1.0, 45.0, dt, n))
            .map(|((a, b), c)| a + b + c)
            .collect();
        assert_relative_eq!(
            sperling(&y, dt, 5.0, Direction::Lateral).unwrap(),
            w,
            max_relative = 1e-9
        );
        // A record shorter than the window is one window over the whole record (0.1 s of the
        // 2 Hz sine: its value is that of the whole record), and a record of fewer than two
        // samples is an error, not a number.
        let short = sine(0.5, 2.0, dt, 100);
        assert_eq!(
            sperling(&short, dt, 5.0, Direction::Lateral).unwrap(),
            sperling(&short, dt, 0.0, Direction::Lateral).unwrap()
        );
        assert!(sperling(&short, dt, 5.0, Direction::Lateral).unwrap() > 0.0);
        assert!(sperling(&short[..1], dt, 5.0, Direction::Lateral).is_err());
    }

    #[test]
    fn sperling_weighting_is_the_spec_table() {
        assert_eq!(sperling_weighting(Direction::Lateral, 0.3), 0.0);
        assert_relative_eq!(sperling_weighting(Direction::Lateral, 5.0), 20.0);
        assert_relative_eq!(sperling_weighting(Direction::Lateral, 10.0), 6.5);
        assert_relative_eq!(sperling_weighting(Direction::Lateral, 30.0), 1.0);
        assert_relative_eq!(sperling_weighting(Direction::Vertical, 5.0), 8.125);
        assert_relative_eq!(sperling_weighting(Direction::Vertical, 10.0), 4.0);
        assert_relative_eq!(sperling_weighting(Direction::Vertical, 25.0), 1.0);
    }

    /// Parseval: the Welch PSD of a sine (amplitude A, on a bin) integrates to its variance A²/2
    /// and peaks at its frequency; white noise of variance σ² has a flat density σ²/(fs/2).
    #[test]
    fn welch_psd_integrates_to_the_variance_and_peaks_at_the_sine() {
        let dt = 1e-3;
        let x = sine(0.7, 1.25, dt, 20_000);
        let (f, p) = welch_psd(&x, dt, 4.0).unwrap();
        let df = f[1] - f[0];
        assert_relative_eq!(df, 0.25, max_relative = 1e-12);
        let var: f64 = p.iter().sum::<f64>() * df;
        assert_relative_eq!(var, 0.49 / 2.0, max_relative = 1e-2);
        let (imax, _) = p
            .iter()
            .enumerate()
            .fold((0, 0.0), |b, (i, v)| if *v > b.1 { (i, *v) } else { b });
        assert_relative_eq!(f[imax], 1.25, max_relative = 1e-12);
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise: Vec<f64> = (0..200_000).map(|_| rng.random_range(-1.0..1.0)).collect();
        let (_, pn) = welch_psd(&noise, dt, 1.0).unwrap();
        let mid = pn[100..400].iter().sum::<f64>() / 300.0;
        assert_relative_eq!(mid, (1.0 / 3.0) / 500.0, max_relative = 0.03);
    }

    /// The 0.5–10 Hz band-pass keeps a 3 Hz line and removes 0.2 Hz and 30 Hz lines.
    #[test]
    fn band_pass_max_keeps_only_the_band() {
        let dt = 1e-3;
        let n = 10_000;
        let x: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                (2.0 * PI * 0.2 * t).sin()
                    + 0.5 * (2.0 * PI * 3.0 * t).sin()
                    + 2.0 * (2.0 * PI * 30.0 * t).sin()
            })
            .collect();
        assert_relative_eq!(band_pass_max(&x, dt, 0.5, 10.0), 0.5, max_relative = 1e-6);
        assert_relative_eq!(
            rms(&sine(2.0, 3.0, dt, n)),
            2.0 / 2f64.sqrt(),
            max_relative = 1e-9
        );
    }

    /// Y/Q sign: a left wheel pushed outward (rail-on-wheel force toward −y) gives positive Y/Q;
    /// the metrics collect maxima per wheelset and per damper, and the lengths must match.
    #[test]
    fn metrics_collect_maxima_with_the_documented_signs() {
        let dt = 1e-2;
        let n = 1000;
        let mut sig = vec![VehicleSignals::default(); n];
        for (i, s) in sig.iter_mut().enumerate() {
            let t = i as f64 * dt;
            s.carbody_lateral_accel_m_per_s2 = [0.5 * (2.0 * PI * 2.0 * t).sin(), 0.0];
            s.frame_lateral_accel_m_per_s2 =
                [2.0 * (2.0 * PI * 6.0 * t).sin(), (2.0 * PI * 1.5 * t).sin()];
            s.wheel_vertical_force_n = [70e3; 8];
            s.wheel_lateral_force_n[0] = -35e3 * (2.0 * PI * 0.5 * t).sin().max(0.0);
            s.wheelset_lateral_force_n[2] = -20e3;
        }
        let forces: Vec<[f64; 4]> = (0..n)
            .map(|i| [0.0, -5e3 * (i as f64 / n as f64), 0.0, 1e3])
            .collect();
        let m = compute(&sig, &forces, dt, &MetricsOptions::default()).unwrap();
        assert_relative_eq!(m.yq_max[0], 0.5, max_relative = 1e-6);
        assert_eq!(m.yq_max[1], 0.0);
        assert_eq!(m.wheelset_lateral_force_max_n, [0.0, 0.0, 20e3, 0.0]);
        assert_relative_eq!(
            m.yaw_damper_force_max_n[1],
            5e3 * 0.999,
            max_relative = 1e-12
        );
        assert_relative_eq!(
            m.ride_index_lateral,
            3.57 * 0.2f64.powf(0.1),
            max_relative = 1e-9
        );
        assert_relative_eq!(
            m.carbody_lateral_accel_psd_peak_hz,
            2.0,
            max_relative = 1e-12
        );
        // The frames' PSD peaks: a sine of amplitude A on a line of the 8 s record's single Hann
        // segment has the one-sided density A² T / 3 there (|X_k|² = A² N² / 16, Σw² = 3N/8).
        assert_eq!(m.frame_lateral_accel_psd_peak_hz, [6.0, 1.5]);
        assert_relative_eq!(
            m.frame_lateral_accel_psd_peak[0],
            4.0 * 8.0 / 3.0,
            max_relative = 1e-9
        );
        assert_relative_eq!(
            m.frame_lateral_accel_psd_peak[1],
            8.0 / 3.0,
            max_relative = 1e-9
        );
        assert!(compute(&sig, &forces[1..], dt, &MetricsOptions::default()).is_err());
        let bad = MetricsOptions {
            carbody_point_bogie: 3,
            ..Default::default()
        };
        assert!(
            compute(&sig, &forces, dt, &bad)
                .unwrap_err()
                .to_string()
                .contains("carbody_point_bogie")
        );
    }

    /// Default Sperling window = the whole measured record: a sine of 0.5 m/s² at 2.5 Hz has
    /// 36 whole cycles in 14.4 s (the straight scenarios' 800 m at 200 km/h), so it is one line
    /// and W = 3.57 (A³ · 0.8 f² / f)^0.1 = 3.57 · 0.25^0.1 (GB 5599 closed form); the window
    /// reported is 14.4 s. With the fixed-window option the largest window value is reported:
    /// a record whose second 5 s window carries the double amplitude gives the W of that
    /// amplitude, 3.57 (1³ · 2)^0.1, over 5 s windows.
    #[test]
    fn sperling_over_the_whole_measured_record_and_fixed_windows() {
        let dt = 1e-3;
        let n = 14_400;
        let skip = 2000;
        let mut sig = vec![VehicleSignals::default(); skip + n];
        for (i, s) in sig.iter_mut().enumerate() {
            s.carbody_lateral_accel_m_per_s2[0] = if i < skip {
                0.0
            } else {
                0.5 * (2.0 * PI * 2.5 * (i - skip) as f64 * dt).sin()
            };
        }
        let forces = vec![[0.0; 4]; sig.len()];
        let opts = MetricsOptions::default();
        assert_eq!((opts.sperling_window_s, opts.skip_initial_s), (0.0, 2.0));
        let m = compute(&sig, &forces, dt, &opts).unwrap();
        assert_relative_eq!(
            m.ride_index_lateral,
            3.57 * 0.25f64.powf(0.1),
            max_relative = 1e-9
        );
        assert_relative_eq!(m.ride_index_window_s, 14.4, max_relative = 1e-12);
        let x: Vec<f64> = (0..15_000).map(|i| if (5000..10_000).contains(&i) { 2.0 } else { 1.0 } * (2.0 * PI * 2.0 * i as f64 * dt).sin() * 0.5).collect();
        let w5 = sperling(&x, dt, 5.0, Direction::Lateral).unwrap();
        assert_relative_eq!(
            w5,
            3.57 * (1.0f64 * 3.2 / 2.0).powf(0.1),
            max_relative = 1e-9
        );
        // The whole record mixes the amplitudes: less than the largest 5 s window.
        assert!(sperling(&x, dt, 0.0, Direction::Lateral).unwrap() < w5);
        let fixed = MetricsOptions {
            sperling_window_s: 5.0,
            ..opts
        };
        assert_eq!(
            compute(&sig, &forces, dt, &fixed)
                .unwrap()
                .ride_index_window_s,
            5.0
        );
        assert!(
            MetricsOptions {
                sperling_window_s: 0.1,
                ..opts
            }
            .validate("m")
            .unwrap_err()
            .to_string()
            .contains("sperling_window_s")
        );
    }

    /// Welch line spacing and resolution with the default 8 s segments (Hann): the spacing is
    /// 1/8 s = 0.125 Hz; a single sine off the grid (1.30 Hz) peaks on the nearest line, within
    /// half a spacing; two equal sines 0.375 Hz apart (3 lines: 1.000 and 1.375 Hz) show as two
    /// peaks with a dip of more than a factor 2 between them, while with 4 s segments (0.25 Hz,
    /// 1.5 lines apart) they merge into one. Sines 0.1 Hz apart (less than one line) cannot be
    /// separated by any 8 s segment: the test checks that the two-sine PSD then has one peak.
    #[test]
    fn welch_resolution_with_8_s_segments() {
        let dt = 1e-3;
        let n = 14_400;
        let two = |f1: f64, f2: f64| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    (2.0 * PI * f1 * i as f64 * dt).sin()
                        + (2.0 * PI * f2 * i as f64 * dt + 1.0).sin()
                })
                .collect()
        };
        let seg = MetricsOptions::default().welch_segment_s;
        let (f, p) = welch_psd(&sine(1.0, 1.30, dt, n), dt, seg).unwrap();
        assert_relative_eq!(f[1], 0.125, max_relative = 1e-12);
        let argmax = |p: &[f64]| {
            p.iter()
                .enumerate()
                .skip(1)
                .fold((0, 0.0), |b, (i, v)| if *v > b.1 { (i, *v) } else { b })
                .0
        };
        assert!(
            (f[argmax(&p)] - 1.30).abs() <= 0.0625 + 1e-12,
            "{}",
            f[argmax(&p)]
        );
        // Local maxima above 10 % of the largest, between 0.5 and 3 Hz.
        let peaks = |f: &[f64], p: &[f64]| -> Vec<f64> {
            let top = p.iter().cloned().fold(0.0, f64::max);
            (1..p.len() - 1)
                .filter(|&i| {
                    f[i] > 0.5
                        && f[i] < 3.0
                        && p[i] > p[i - 1]
                        && p[i] >= p[i + 1]
                        && p[i] > 0.1 * top
                })
                .map(|i| f[i])
                .collect()
        };
        let x = two(1.0, 1.375);
        let (f8, p8) = welch_psd(&x, dt, seg).unwrap();
        assert_eq!(peaks(&f8, &p8), vec![1.0, 1.375]);
        let dip = p8[(1.1875 / 0.125) as usize];
        assert!(
            dip < 0.5 * p8[8].min(p8[11]),
            "dip {dip} vs {} {}",
            p8[8],
            p8[11]
        );
        let (f4, p4) = welch_psd(&x, dt, 4.0).unwrap();
        assert_eq!(peaks(&f4, &p4).len(), 1, "{:?}", peaks(&f4, &p4));
        let (fc, pc) = welch_psd(&two(1.0, 1.1), dt, seg).unwrap();
        assert_eq!(peaks(&fc, &pc).len(), 1);
    }

    /// FSD activity on a constructed series (independent count): 1000 samples, the rebound bypass
    /// flow 2e-6 m³/s on samples 100–299 and the compression one −3e-6 m³/s on 250–399 (overlap
    /// counted once: 300 open samples, fraction 0.3); a flow of 5e-10 m³/s, below the 1e-9 m³/s
    /// threshold, does not count; the travel maximum is the larger of both valves' largest
    /// travel (2.1 mm compression). With `compute_with_dampers` and a 2 s skip of a 10 ms
    /// series, only the samples after the skip count; `compute` (forces only) gives 0.
    #[test]
    fn fsd_activity_on_a_constructed_series() {
        let d: Vec<DamperSignals> = (0..1000)
            .map(|i| DamperSignals {
                aux_travel_rebound_m: if i == 500 { 1.8e-3 } else { 1e-4 },
                aux_travel_compression_m: if i == 700 { 2.1e-3 } else { 0.0 },
                fsd_flow_rebound_m3_per_s: if (100..300).contains(&i) {
                    2e-6
                } else if i > 900 {
                    5e-10
                } else {
                    0.0
                },
                fsd_flow_compression_m3_per_s: if (250..400).contains(&i) { -3e-6 } else { 0.0 },
                ..DamperSignals::default()
            })
            .collect();
        let (travel, frac) = fsd_activity(d.iter().copied(), 1e-9);
        assert_eq!(travel, 2.1e-3);
        assert_relative_eq!(frac, 0.3, max_relative = 1e-12);
        let dt = 1e-2;
        let sig = vec![
            VehicleSignals {
                carbody_lateral_accel_m_per_s2: [0.1, 0.0],
                ..VehicleSignals::default()
            };
            1000
        ];
        let dampers: Vec<[DamperSignals; 4]> = d
            .iter()
            .map(|x| [*x, DamperSignals::default(), *x, DamperSignals::default()])
            .collect();
        let m = compute_with_dampers(&sig, &dampers, dt, &MetricsOptions::default()).unwrap();
        // After the 200-sample skip: open on 200–399 (200 of 800 samples).
        assert_relative_eq!(m.fsd_bypass_open_fraction[0], 0.25, max_relative = 1e-12);
        assert_eq!(m.fsd_bypass_open_fraction[1], 0.0);
        assert_eq!(m.fsd_aux_travel_max_m, [2.1e-3, 0.0, 2.1e-3, 0.0]);
        let forces: Vec<[f64; 4]> = vec![[0.0; 4]; 1000];
        let m0 = compute(&sig, &forces, dt, &MetricsOptions::default()).unwrap();
        assert_eq!(
            (m0.fsd_aux_travel_max_m, m0.fsd_bypass_open_fraction),
            ([0.0; 4], [0.0; 4])
        );
    }

    /// `skip_initial_s` removes a start spike: a wheel-load and Y/Q spike (Q 230 kN with
    /// Y 30 kN outward on wheelset 1, and a 5 m/s² carbody and frame acceleration pulse) in the
    /// first 0.1 s enters every maximum with `skip_initial_s = 0` and none with the default 2 s,
    /// where the metrics equal those of the record cut by hand after 2 s.
    #[test]
    fn skip_initial_removes_a_start_spike() {
        let dt = 1e-3;
        let n = 12_000;
        let mut sig = vec![VehicleSignals::default(); n];
        for (i, s) in sig.iter_mut().enumerate() {
            let t = i as f64 * dt;
            s.wheel_vertical_force_n = [70e3; 8];
            s.carbody_lateral_accel_m_per_s2 = [0.2 * (2.0 * PI * 1.5 * t).sin(), 0.0];
            s.wheel_lateral_force_n[1] = 7e3;
            if i < 100 {
                s.wheel_vertical_force_n[1] = 230e3;
                s.wheel_lateral_force_n[1] = 30e3;
                s.carbody_lateral_accel_m_per_s2[0] += 5.0;
                s.frame_lateral_accel_m_per_s2[0] = 5.0 * (2.0 * PI * 5.0 * t).sin();
                s.wheelset_lateral_force_n[0] = 50e3;
            }
        }
        let forces = vec![[0.0; 4]; n];
        let with = compute(
            &sig,
            &forces,
            dt,
            &MetricsOptions {
                skip_initial_s: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        let m = compute(&sig, &forces, dt, &MetricsOptions::default()).unwrap();
        assert_relative_eq!(m.yq_max[0], 0.1, max_relative = 1e-12);
        assert!(
            with.yq_max[0] > 0.13 - 1e-9
                && with.wheelset_lateral_force_max_n[0] == 50e3
                && with.frame_lateral_accel_max_mps2[0] > 0.1
        );
        assert_eq!(
            (
                m.wheelset_lateral_force_max_n[0],
                m.frame_lateral_accel_max_mps2[0]
            ),
            (0.0, 0.0)
        );
        assert!(with.ride_index_lateral > m.ride_index_lateral);
        let cut = compute(
            &sig[2000..],
            &forces[2000..],
            dt,
            &MetricsOptions {
                skip_initial_s: 0.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(m, cut);
        assert_relative_eq!(m.ride_index_window_s, 10.0, max_relative = 1e-12);
    }

    /// Y/Q over a 2 m sliding mean (EN 14363): a one-sample spike of 0.9 between samples of 0.2
    /// moves the maximum only by (0.9 − 0.2)/w, a plateau of 0.6 lasting 2 m is reported as 0.6;
    /// with the window 0 the spike is the maximum.
    #[test]
    fn yq_is_the_maximum_of_a_two_metre_sliding_mean() {
        let (dt, v) = (1e-3, 12.0); // 2 m = 166.7 → 167 samples
        let n = 3000;
        let mut sig = vec![VehicleSignals::default(); n];
        for (i, s) in sig.iter_mut().enumerate() {
            s.speed_m_per_s = v;
            s.wheel_vertical_force_n = [100e3; 8];
            // left wheel of wheelset 1: outward is −y on the wheel
            let yq = if i == 500 {
                0.9
            } else if (2000..2167).contains(&i) {
                0.6
            } else {
                0.2
            };
            s.wheel_lateral_force_n[0] = -yq * 100e3;
        }
        let w = (2.0 / (v * dt)).round();
        assert_relative_eq!(yq_max_of(&sig, 0, dt, 2.0), 0.6, max_relative = 1e-9);
        assert_relative_eq!(
            yq_max_of(&sig[..1500], 0, dt, 2.0),
            0.2 + 0.7 / w,
            max_relative = 1e-9
        );
        assert_relative_eq!(
            yq_max_of(&sig[..1500], 0, dt, 0.0),
            0.9,
            max_relative = 1e-12
        );
    }
}
