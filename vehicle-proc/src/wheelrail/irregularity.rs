//! Track irregularities: spectra (TB/T 3352 Chinese ballastless high-speed track, German
//! low/high disturbance), seeded reproducible synthesis over a wavelength band, reading a
//! user's measured file, and evaluation with slopes along the track.
//!
//! **Spectra and their units.** All spectra are handled internally as one-sided PSDs
//! `G(f)` in m²/(1/m) over the spatial frequency f (1/m), with variance `σ² = ∫₀^∞ G df`.
//! - TB/T 3352 is given as S(f) = A/fⁿ in mm²/(1/m) with f in 1/m: `G = 1e-6 S`.
//! - The German spectra (low/high disturbance) are given over the angular spatial frequency
//!   Ω (rad/m) in m²/(rad/m) (A in m·rad), one-sided in Ω: σ² = ∫₀^∞ S(Ω) dΩ. That is how the
//!   public implementations found with the search tool use them (harmonic amplitudes √(2 S(Ω) ΔΩ),
//!   and a conversion S_f = 2π S_Ω to cycles/m in Guo–Xia–De Roeck's Sesia-viaduct model); so
//!   `G(f) = 2π S(2π f)`. The German cross-level formula (A_v/b²…) is the PSD of the cross-level
//!   *angle* (1/(rad/m)); the height difference over the contact base 2b is `(2b)²` times it.
//!
//! **Synthesis.** Harmonic superposition on the FFT grid of the track length L (Δf = 1/L):
//! the harmonic at f_k has amplitude √(2 P_k), P_k = ∫ G df over its bin clipped to the band,
//! and a random phase from a ChaCha8 generator seeded with `seed` (one stream per component).
//! The realisation is periodic over L and its variance equals ∫_band G df exactly.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::{FftPlanner, num_complex::Complex};
use schemas::validate::{ConfigError, Validate, in_range, positive};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The irregularity spectra available.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "kebab-case")]
pub enum Spectrum {
    /// Chinese ballastless high-speed track, TB/T 3352.
    Tbt3352,
    /// German high-speed spectrum, low disturbance.
    GermanLow,
    /// German high-speed spectrum, high disturbance.
    GermanHigh,
}

impl std::str::FromStr for Spectrum {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "tbt3352" | "tb/t3352" | "chinese" => Ok(Self::Tbt3352),
            "german-low" => Ok(Self::GermanLow),
            "german-high" => Ok(Self::GermanHigh),
            _ => Err(format!(
                "unknown spectrum `{s}` (expected tbt3352, german-low or german-high)"
            )),
        }
    }
}

/// The four irregularity components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Component {
    Alignment,
    Vertical,
    CrossLevel,
    Gauge,
}

impl Component {
    pub const ALL: [Component; 4] = [
        Component::Alignment,
        Component::Vertical,
        Component::CrossLevel,
        Component::Gauge,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Component::Alignment => "alignment",
            Component::Vertical => "vertical",
            Component::CrossLevel => "cross_level",
            Component::Gauge => "gauge",
        }
    }
}

/// TB/T 3352 break points and (A, n) per segment.
fn tbt_table(c: Component) -> (&'static [f64], &'static [(f64, f64)]) {
    match c {
        Component::Vertical => (
            &[0.0187, 0.0474, 0.1533],
            &[
                (1.0544e-5, 3.3891),
                (3.5588e-3, 1.9271),
                (1.9784e-2, 1.3643),
                (3.9488e-4, 3.4516),
            ],
        ),
        Component::Alignment => (
            &[0.0450, 0.1234],
            &[
                (3.9513e-3, 1.8670),
                (1.1047e-2, 1.5354),
                (7.5633e-4, 2.8171),
            ],
        ),
        Component::CrossLevel => (
            &[0.0258, 0.1163],
            &[
                (3.6148e-3, 1.7278),
                (4.3685e-2, 1.0461),
                (4.5867e-3, 2.0939),
            ],
        ),
        Component::Gauge => (
            &[0.1090, 0.2938],
            &[
                (5.4978e-2, 0.8282),
                (5.0701e-3, 1.9037),
                (1.8778e-4, 4.5948),
            ],
        ),
    }
}

const OMEGA_C: f64 = 0.8246;
const OMEGA_R: f64 = 0.0206;
const OMEGA_S: f64 = 0.4380;

impl Spectrum {
    /// One-sided PSD G(f) in m²/(1/m) at spatial frequency `f` (1/m); cross-level as the
    /// left-minus-right height difference over the contact base `2 b` (`half_base_m` = b).
    pub fn psd_m2_per_inv_m(self, c: Component, f: f64, half_base_m: f64) -> f64 {
        if !(f > 0.0) {
            return 0.0;
        }
        match self {
            Spectrum::Tbt3352 => {
                let (breaks, seg) = tbt_table(c);
                let i = breaks.partition_point(|&b| b <= f);
                let (a, n) = seg[i];
                1e-6 * a / f.powf(n)
            }
            Spectrum::GermanLow | Spectrum::GermanHigh => {
                let (aa, av, ag) = if self == Spectrum::GermanLow {
                    (2.119e-7, 4.032e-7, 5.32e-8)
                } else {
                    (6.125e-7, 1.080e-6, 1.032e-7)
                };
                let w = 2.0 * PI * f;
                let w2 = w * w;
                let base =
                    OMEGA_C * OMEGA_C / ((w2 + OMEGA_R * OMEGA_R) * (w2 + OMEGA_C * OMEGA_C));
                let s_omega = match c {
                    Component::Vertical => av * base,
                    Component::Alignment => aa * base,
                    Component::CrossLevel => {
                        let angle =
                            av / (half_base_m * half_base_m) * base * w2 / (w2 + OMEGA_S * OMEGA_S);
                        angle * (2.0 * half_base_m).powi(2)
                    }
                    Component::Gauge => ag * base * w2 / (w2 + OMEGA_S * OMEGA_S),
                };
                2.0 * PI * s_omega
            }
        }
    }

    /// ∫ G df over [f0, f1] (Simpson on a logarithmic grid, 4000 intervals), m².
    pub fn band_variance_m2(self, c: Component, f0: f64, f1: f64, half_base_m: f64) -> f64 {
        self.band_variance_n(c, f0, f1, half_base_m, 4000)
    }

    /// ∫ G df over [f0, f1] by Simpson with `n` (even) log-spaced intervals, m².
    fn band_variance_n(self, c: Component, f0: f64, f1: f64, half_base_m: f64, n: usize) -> f64 {
        if !(f1 > f0 && f0 > 0.0) {
            return 0.0;
        }
        let (l0, l1) = (f0.ln(), f1.ln());
        let h = (l1 - l0) / n as f64;
        let g = |u: f64| {
            let f = u.exp();
            self.psd_m2_per_inv_m(c, f, half_base_m) * f
        };
        let mut s = g(l0) + g(l1);
        for i in 1..n {
            s += g(l0 + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }
}

/// Parameters of a synthesised irregularity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct IrregularityParams {
    pub spectrum: Spectrum,
    /// Length of the synthesised track, m (the reference study's straight scenarios: the 800 m
    /// tangent).
    pub length_m: f64,
    /// Seed of the random phases (fixed for reproducible runs).
    pub seed: u64,
    /// Shortest wavelength synthesised, m (the TB/T 3352 range is 2–200 m).
    pub min_wavelength_m: f64,
    /// Longest wavelength synthesised, m.
    pub max_wavelength_m: f64,
    /// Sampling step along the track, m (0.25 m: 8 samples per shortest wavelength).
    pub step_m: f64,
    /// Half the lateral contact base b, m (b = 0.75 m, as the German spectra's cross-level formula
    /// has it).
    pub half_base_m: f64,
    /// Excitation-level factor multiplying every component of the realisation, dimensionless
    /// (1: the spectrum's own level). The level of the reference study's measured section is the
    /// one unknown input of the vehicle study; the scenarios record its calibration.
    pub scale: f64,
}

impl Default for IrregularityParams {
    fn default() -> Self {
        Self {
            spectrum: Spectrum::Tbt3352,
            length_m: 800.0,
            seed: 1,
            min_wavelength_m: 2.0,
            max_wavelength_m: 200.0,
            step_m: 0.25,
            half_base_m: 0.75,
            scale: 1.0,
        }
    }
}

impl Validate for IrregularityParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        in_range(path, "length_m", self.length_m, 1.0, 1e6)?;
        positive(path, "step_m", self.step_m)?;
        in_range(
            path,
            "min_wavelength_m",
            self.min_wavelength_m,
            2.0 * self.step_m,
            1e5,
        )?;
        in_range(
            path,
            "max_wavelength_m",
            self.max_wavelength_m,
            self.min_wavelength_m * 1.0001,
            1e5,
        )?;
        positive(path, "half_base_m", self.half_base_m)?;
        in_range(path, "scale", self.scale, 0.0, 100.0)?;
        Ok(())
    }
}

/// Errors of irregularity input.
#[derive(Debug, thiserror::Error)]
pub enum IrregularityError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Csv(#[from] super::profile::ProfileError),
    #[error("{0}")]
    Invalid(String),
}

/// Irregularities sampled on a uniform grid from s = 0 (m). Evaluated by cubic Hermite
/// (Catmull–Rom) interpolation, so values and slopes are continuous; zero beyond the ends.
#[derive(Debug, Clone, PartialEq)]
pub struct Irregularity {
    pub step_m: f64,
    /// alignment, vertical, cross level, gauge (m), in [`Component::ALL`] order.
    pub values_m: [Vec<f64>; 4],
}

/// The most samples per component a measured irregularity file may resample to: 4 000 000, a
/// 1000 km record at the 0.25 m spacing of track recording cars (32 MB per component). A
/// file whose `s_m` column spans more, at its own mean spacing, is refused before any memory is
/// taken (a file of two points at 1e9 m and 1e9 + 0.001 m once asked for 8 TB).
pub const MAX_RESAMPLED_POINTS: usize = 4_000_000;

/// The largest irregularity a measured file may give, in any component, m: 0.1 m (100 mm).
/// EN 13848-5's immediate-action limits for isolated track-geometry defects are a few tens of
/// millimetres, and the wheel–rail contact tables span ±12 mm of lateral shift by default
/// (±30 mm at most, `y_range_m`), so a larger value is a unit or file error, not track: refused
/// before the run (a value of 1e308 once failed the run after its start, exit 1).
pub const MAX_IRREGULARITY_M: f64 = 0.1;

impl Irregularity {
    /// Synthesises the four components (see the module docs).
    pub fn synthesize(p: &IrregularityParams) -> Result<Self, IrregularityError> {
        p.validate("irregularity")?;
        let n = (p.length_m / p.step_m).ceil() as usize;
        let n = n.max(4);
        let period = n as f64 * p.step_m;
        let df = 1.0 / period;
        let (f_lo, f_hi) = (
            1.0 / p.max_wavelength_m,
            (1.0 / p.min_wavelength_m).min(0.5 / p.step_m),
        );
        let mut planner = FftPlanner::<f64>::new();
        let fft = planner.plan_fft_inverse(n);
        let mut values: [Vec<f64>; 4] = Default::default();
        for (ci, c) in Component::ALL.into_iter().enumerate() {
            let mut rng = ChaCha8Rng::seed_from_u64(
                p.seed
                    .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                    .wrapping_add(ci as u64),
            );
            let mut spec = vec![Complex::new(0.0, 0.0); n];
            for k in 1..n.div_ceil(2) {
                let f = k as f64 * df;
                let phase: f64 = rng.random::<f64>() * 2.0 * PI;
                let (a, b) = ((f - 0.5 * df).max(f_lo), (f + 0.5 * df).min(f_hi));
                if b <= a {
                    continue;
                }
                let pk = p.spectrum.band_variance_n(c, a, b, p.half_base_m, 8);
                let amp = (2.0 * pk).sqrt();
                let z = Complex::from_polar(0.5 * amp, phase);
                spec[k] = z;
                spec[n - k] = z.conj();
            }
            fft.process(&mut spec);
            values[ci] = spec.iter().map(|z| z.re).collect();
        }
        Ok(Self {
            step_m: p.step_m,
            values_m: values,
        })
    }

    /// Reads a measured irregularity CSV (at most [`MAX_RESAMPLED_POINTS`] samples once
    /// resampled): column `s_m` (distance, increasing) and any of
    /// `alignment_mm`, `vertical_mm`, `cross_level_mm`, `gauge_mm` (or the same with `_m`);
    /// missing components are zero. Resampled linearly at the mean point spacing.
    pub fn parse_csv(name: &str, text: &str) -> Result<Self, IrregularityError> {
        let t = super::profile::read_csv_table(name, text)?;
        let sc = t
            .column("s_m")
            .ok_or_else(|| IrregularityError::Invalid(format!("{name}: no `s_m` column")))?;
        let s: Vec<f64> = t.rows.iter().map(|r| r[sc]).collect();
        if s.len() < 2 || s.windows(2).any(|w| w[1] <= w[0]) {
            return Err(IrregularityError::Invalid(format!(
                "{name}: `s_m` must have ≥ 2 strictly increasing values"
            )));
        }
        let cols: Vec<Option<(usize, f64)>> = Component::ALL
            .iter()
            .map(|c| {
                t.column_any(&[
                    (&format!("{}_mm", c.name()), 1e-3),
                    (&format!("{}_m", c.name()), 1.0),
                ])
            })
            .collect();
        if cols.iter().all(Option::is_none) {
            return Err(IrregularityError::Invalid(format!(
                "{name}: no irregularity column (alignment_mm, vertical_mm, cross_level_mm, gauge_mm)"
            )));
        }
        for (c, col) in Component::ALL.iter().zip(&cols) {
            let Some((ci, f)) = col else { continue };
            let name_c = t.columns.get(*ci).map_or(c.name(), String::as_str);
            if let Some((row, v)) = t
                .rows
                .iter()
                .enumerate()
                .map(|(i, r)| (i, r[*ci]))
                .find(|(_, v)| v.abs() * f > MAX_IRREGULARITY_M)
            {
                // As written in the file for a huge value (1e308, not 309 digits).
                let v = if v.abs() < 1e9 {
                    v.to_string()
                } else {
                    format!("{v:e}")
                };
                return Err(IrregularityError::Invalid(format!(
                    "{name}: `{name_c}` = {v} at s_m = {} (data row {}): beyond ±{} mm, the limit of a measured irregularity (a unit or file error?)",
                    s[row],
                    row + 1,
                    MAX_IRREGULARITY_M * 1e3
                )));
            }
        }
        let step = (s[s.len() - 1] - s[0]) / (s.len() - 1) as f64;
        // Distances that are each finite but span more than an f64 holds (−1e308 … 1e308, found
        // by the fuzz target): the mean spacing is infinite and every resampled value NaN.
        if !step.is_finite() {
            return Err(IrregularityError::Invalid(format!(
                "{name}: `s_m` from {:e} to {:e} m is not a distance this record can span (the mean spacing overflows); give the distances along the track in metres",
                s[0],
                s[s.len() - 1]
            )));
        }
        // Bounded before anything is allocated: the samples from s = 0 to the last
        // point at the mean spacing.
        let samples = s[s.len() - 1] / step + 1.0;
        if !(samples <= MAX_RESAMPLED_POINTS as f64) {
            return Err(IrregularityError::Invalid(format!(
                "{name}: `s_m` from 0 to {} m at its mean spacing of {step} m is {samples:.3e} samples, more than the limit of {MAX_RESAMPLED_POINTS} (a 1000 km record at 0.25 m); give the distances from the record's start, or a record with a coarser spacing",
                s[s.len() - 1]
            )));
        }
        let n = ((s[s.len() - 1]) / step).floor() as usize + 1;
        let mut values: [Vec<f64>; 4] = Default::default();
        for (ci, col) in cols.iter().enumerate() {
            values[ci] = (0..n)
                .map(|i| {
                    let x = i as f64 * step;
                    let Some((c, f)) = col else { return 0.0 };
                    if x < s[0] {
                        return 0.0;
                    }
                    let j = s
                        .partition_point(|&v| v <= x)
                        .saturating_sub(1)
                        .min(s.len() - 2);
                    let u = ((x - s[j]) / (s[j + 1] - s[j])).clamp(0.0, 1.0);
                    f * (t.rows[j][*c] + u * (t.rows[j + 1][*c] - t.rows[j][*c]))
                })
                .collect();
        }
        Ok(Self {
            step_m: step,
            values_m: values,
        })
    }

    /// Writes `s_m, alignment_mm, vertical_mm, cross_level_mm, gauge_mm`: one plain header line
    /// (units in the column names), no comment lines (the description is the report's
    /// `irregularity.meta.json`, see `orchestrator::reports::wheelrail::write_irregularity_of`).
    pub fn to_csv(&self) -> String {
        let mut out = String::from("s_m,alignment_mm,vertical_mm,cross_level_mm,gauge_mm\n");
        for i in 0..self.len() {
            out.push_str(&format!(
                "{:.3},{:.5},{:.5},{:.5},{:.5}\n",
                i as f64 * self.step_m,
                self.values_m[0][i] * 1e3,
                self.values_m[1][i] * 1e3,
                self.values_m[2][i] * 1e3,
                self.values_m[3][i] * 1e3
            ));
        }
        out
    }

    pub fn len(&self) -> usize {
        self.values_m[0].len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn length_m(&self) -> f64 {
        (self.len().max(1) - 1) as f64 * self.step_m
    }

    /// Value and slope d/ds of component `ci` at `s_m`.
    #[inline]
    pub fn value_slope(&self, ci: usize, s_m: f64) -> (f64, f64) {
        let v = &self.values_m[ci];
        let n = v.len();
        let u = s_m / self.step_m;
        if !(u >= 0.0) || u > (n - 1) as f64 || n < 2 {
            return (0.0, 0.0);
        }
        let i = (u as usize).min(n - 2);
        let t = u - i as f64;
        let p0 = v[i];
        let p1 = v[i + 1];
        let m0 = if i > 0 {
            0.5 * (v[i + 1] - v[i - 1])
        } else {
            v[1] - v[0]
        };
        let m1 = if i + 2 < n {
            0.5 * (v[i + 2] - v[i])
        } else {
            v[n - 1] - v[n - 2]
        };
        let (t2, t3) = (t * t, t * t * t);
        let val = (2.0 * t3 - 3.0 * t2 + 1.0) * p0
            + (t3 - 2.0 * t2 + t) * m0
            + (-2.0 * t3 + 3.0 * t2) * p1
            + (t3 - t2) * m1;
        let d = (6.0 * t2 - 6.0 * t) * p0
            + (3.0 * t2 - 4.0 * t + 1.0) * m0
            + (-6.0 * t2 + 6.0 * t) * p1
            + (3.0 * t2 - 2.0 * t) * m1;
        (val, d / self.step_m)
    }

    /// The realisation with every component multiplied by `factor`.
    pub fn scaled(mut self, factor: f64) -> Self {
        for c in &mut self.values_m {
            c.iter_mut().for_each(|x| *x *= factor);
        }
        self
    }

    /// Root mean square of each component, m.
    pub fn rms_m(&self) -> [f64; 4] {
        std::array::from_fn(|c| {
            let v = &self.values_m[c];
            (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
        })
    }
}

/// One-sided PSD estimate by Welch's method (Hann window, 50 % overlap, mean removed), as
/// (f in 1/m, G in m²/(1/m)); `segment_len` samples per segment.
pub fn welch_psd(x: &[f64], step_m: f64, segment_len: usize) -> Vec<(f64, f64)> {
    let m = segment_len.min(x.len()).max(8);
    let hop = m / 2;
    let w: Vec<f64> = (0..m)
        .map(|i| 0.5 - 0.5 * (2.0 * PI * i as f64 / m as f64).cos())
        .collect();
    let u: f64 = w.iter().map(|v| v * v).sum::<f64>();
    let mut planner = FftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(m);
    let mut acc = vec![0.0; m / 2 + 1];
    let mut count = 0;
    let mut start = 0;
    while start + m <= x.len() {
        let seg = &x[start..start + m];
        let mean = seg.iter().sum::<f64>() / m as f64;
        let mut buf: Vec<Complex<f64>> = seg
            .iter()
            .zip(&w)
            .map(|(v, wi)| Complex::new((v - mean) * wi, 0.0))
            .collect();
        fft.process(&mut buf);
        for (k, a) in acc.iter_mut().enumerate() {
            let scale = if k == 0 || (m.is_multiple_of(2) && k == m / 2) {
                1.0
            } else {
                2.0
            };
            *a += scale * buf[k].norm_sqr() * step_m / u;
        }
        count += 1;
        start += hop;
    }
    let df = 1.0 / (m as f64 * step_m);
    acc.iter()
        .enumerate()
        .skip(1)
        .map(|(k, a)| (k as f64 * df, a / count.max(1) as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(spectrum: Spectrum, length_m: f64, seed: u64) -> IrregularityParams {
        IrregularityParams {
            spectrum,
            length_m,
            seed,
            ..IrregularityParams::default()
        }
    }

    /// TB/T 3352 is continuous at its break points (the published fit), a check on the
    /// transcription of its table; the German formulas give the reference values at Ω = 1 rad/m.
    #[test]
    fn spectra_match_their_formulas() {
        for c in Component::ALL {
            let (breaks, _) = tbt_table(c);
            for &b in breaks {
                let lo = Spectrum::Tbt3352.psd_m2_per_inv_m(c, b * (1.0 - 1e-9), 0.75);
                let hi = Spectrum::Tbt3352.psd_m2_per_inv_m(c, b * (1.0 + 1e-9), 0.75);
                assert!((lo - hi).abs() / lo < 0.03, "{c:?} at {b}: {lo} vs {hi}");
            }
        }
        let f = 1.0 / (2.0 * PI);
        let sv = 4.032e-7 * OMEGA_C.powi(2) / ((1.0 + OMEGA_R.powi(2)) * (1.0 + OMEGA_C.powi(2)));
        assert!(
            (Spectrum::GermanLow.psd_m2_per_inv_m(Component::Vertical, f, 0.75) - 2.0 * PI * sv)
                .abs()
                < 1e-15
        );
    }

    /// For every spectrum and component the realisation's rms is within 5 % of √(∫ G df) over
    /// the 2–200 m band (the integral by Simpson on a fine log grid), and the same seed gives
    /// the same track while another seed gives a different one.
    #[test]
    fn rms_matches_band_integral_and_seed_is_reproducible() {
        for spectrum in [Spectrum::Tbt3352, Spectrum::GermanLow, Spectrum::GermanHigh] {
            let p = params(spectrum, 800.0, 7);
            let irr = Irregularity::synthesize(&p).unwrap();
            let rms = irr.rms_m();
            for (ci, c) in Component::ALL.into_iter().enumerate() {
                let target = spectrum
                    .band_variance_m2(c, 1.0 / 200.0, 1.0 / 2.0, 0.75)
                    .sqrt();
                println!(
                    "{spectrum:?} {c:?}: rms {:.4} mm, √∫G df {:.4} mm ({:+.3} %)",
                    rms[ci] * 1e3,
                    target * 1e3,
                    100.0 * (rms[ci] / target - 1.0)
                );
                assert!(
                    (rms[ci] - target).abs() < 0.05 * target,
                    "{spectrum:?} {c:?}: rms {} vs {target}",
                    rms[ci]
                );
            }
            assert_eq!(Irregularity::synthesize(&p).unwrap(), irr);
            assert_ne!(
                Irregularity::synthesize(&params(spectrum, 800.0, 8)).unwrap(),
                irr
            );
        }
    }

    /// The Welch PSD of a long realisation (8 km, 1 km Hann segments) matches the target in
    /// eight log-spaced bands inside the synthesis band: band power within 15 %.
    #[test]
    fn psd_of_realisation_matches_target() {
        let p = params(Spectrum::Tbt3352, 8000.0, 3);
        let irr = Irregularity::synthesize(&p).unwrap();
        for (ci, c) in Component::ALL.into_iter().enumerate() {
            let est = welch_psd(&irr.values_m[ci], p.step_m, 4000);
            let df = est[0].0;
            let mut worst: f64 = 0.0;
            let edges: Vec<f64> = (0..=8)
                .map(|i| 0.008 * (0.4f64 / 0.008).powf(i as f64 / 8.0))
                .collect();
            for w in edges.windows(2) {
                let got: f64 = est
                    .iter()
                    .filter(|(f, _)| *f >= w[0] && *f < w[1])
                    .map(|(_, g)| g * df)
                    .sum();
                let lo = est
                    .iter()
                    .filter(|(f, _)| *f >= w[0] && *f < w[1])
                    .map(|(f, _)| *f)
                    .fold(f64::MAX, f64::min)
                    - 0.5 * df;
                let hi = est
                    .iter()
                    .filter(|(f, _)| *f >= w[0] && *f < w[1])
                    .map(|(f, _)| *f)
                    .fold(0.0, f64::max)
                    + 0.5 * df;
                let want = Spectrum::Tbt3352.band_variance_m2(c, lo, hi, 0.75);
                worst = worst.max((got / want - 1.0).abs());
                assert!(
                    (got - want).abs() < 0.15 * want,
                    "{c:?} band {:.4}–{:.4}: {got:e} vs {want:e}",
                    w[0],
                    w[1]
                );
            }
            println!("{c:?}: worst band-power deviation {:.1} %", 100.0 * worst);
        }
    }

    /// Values and slopes interpolate continuously; the CSV round trip and the user-file reader
    /// work; bad files are errors.
    #[test]
    fn csv_and_interpolation() {
        let irr = Irregularity::synthesize(&params(Spectrum::GermanLow, 100.0, 1)).unwrap();
        let back = Irregularity::parse_csv("t", &irr.to_csv()).unwrap();
        assert!((back.step_m - irr.step_m).abs() < 1e-9);
        for i in 0..irr.len() {
            assert!((back.values_m[1][i] - irr.values_m[1][i]).abs() < 1e-8);
        }
        // slope equals the derivative of the interpolant
        let s = 37.3;
        let (v0, d0) = irr.value_slope(1, s);
        let (v1, _) = irr.value_slope(1, s + 1e-6);
        assert!(((v1 - v0) / 1e-6 - d0).abs() < 1e-6 * (1.0 + d0.abs()));
        let user = Irregularity::parse_csv("u", "s_m,vertical_mm\n0,0\n1,2\n2,0\n").unwrap();
        assert!((user.value_slope(1, 1.0).0 - 0.002).abs() < 1e-12);
        assert_eq!(user.value_slope(0, 1.0).0, 0.0);
        assert!(Irregularity::parse_csv("u", "s_m,foo\n0,0\n1,1\n").is_err());
        assert!(Irregularity::parse_csv("u", "s_m,vertical_mm\n1,0\n0,1\n").is_err());
        // Two points at 1e9 m and 1e9 + 0.001 m resample to 1e12 samples
        // (8 TB; on 8d33ade the process aborted asking for it): refused, naming the limit.
        let far = Irregularity::parse_csv("far", "s_m,vertical_mm\n1e9,0\n1000000000.001,1\n")
            .unwrap_err()
            .to_string();
        assert!(far.contains("far:") && far.contains("4000000"), "{far}");
        // Distances each finite but spanning more than an f64 (the fuzz target's case in
        // tests/corpus/fuzz/irregularity.txt): the spacing overflowed and the record resampled
        // to NaN, which was accepted; refused, naming the span.
        let span = Irregularity::parse_csv(
            "span",
            "s_m,alignment_mm,vertical_mm
-1e308,0,0
1,0.5,-0.2
2.5,1.0,0.1
1e308,0,0
",
        )
        .unwrap_err()
        .to_string();
        assert!(
            span.contains("span:") && span.contains("-1e308 to 1e308 m"),
            "{span}"
        );
        // A value of 1e308 (on 8d33ade the run failed after its start, exit
        // 1) is refused naming the column, the value and where, in mm or m columns; 100 mm is
        // accepted. (Non-finite values are refused by the CSV reader, naming the line.)
        for (text, expect) in [
            (
                "s_m,alignment_mm\n0,0\n1,1e308\n",
                "`alignment_mm` = 1e308 at s_m = 1",
            ),
            ("s_m,gauge_m\n0,0.2\n1,0\n", "`gauge_m` = 0.2 at s_m = 0"),
        ] {
            let e = Irregularity::parse_csv("big", text)
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("big:") && e.contains(expect), "{e}");
        }
        assert!(Irregularity::parse_csv("ok", "s_m,vertical_mm\n0,-100\n1,100\n").is_ok());
        assert!(
            Irregularity::synthesize(&IrregularityParams {
                min_wavelength_m: 0.1,
                ..IrregularityParams::default()
            })
            .is_err()
        );
    }
}
