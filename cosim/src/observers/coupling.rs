//! The coupling-error monitor: judges every run's coupling without a reference solution.
//!
//! **Energy residual (power bonds, after libcosim's ECCO).** At each damper interface and step
//! the vehicle and the damper each account for the work of the damper force over the step, from
//! what they exchanged:
//! * the vehicle: the force it applied at the start and end of the step (held F_n, or the
//!   interface-Jacobian correction) over its own stroke change,
//!   `W_v = ½ (F_a(t_n) + F_a(t_{n+1})) (x_{n+1} − x_n)`;
//! * the damper: its force over the stroke it was driven along — from x_n to the end stroke
//!   s_{n+1} it was given — plus the jump to the vehicle's actual stroke that it takes at the
//!   start of the next step, `W_d = ½ (F_n + F_{n+1}) (s_{n+1} − x_n) + F_{n+1} (x_{n+1} − s_{n+1})`.
//!
//! Exactly coupled, both are the same work; their difference δE = W_v − W_d is the energy the
//! coupling created or destroyed in that step. The run's residual at a position is
//! `Σ |δE| / |Σ W_d|`: the coupling error as a fraction of the energy the damper dissipated. It
//! falls with the step at the algorithm's order (first order for held forces, `docs/validation.md`).
//!
//! **Spectral check.** A coupling instability shows as a damper-force oscillation above the
//! vehicle's physical band (the 26–27 Hz mode of the frame–damper–carbody chain at a 1 ms
//! Jacobi step). The monitor high-passes each damper force (4th-order Butterworth at
//! [`CouplingLimits::hf_cutoff_hz`], settled for 10 cutoff periods) and reports the fraction of
//! the force variance above the cutoff.
//!
//! A run is **converged** when at every position the residual is at most
//! [`CouplingLimits::max_energy_residual`] and the high-frequency fraction at most
//! [`CouplingLimits::max_hf_fraction`]; the thresholds are measured, not guessed
//! (`docs/validation.md`, convergence table).

use crate::observers::{Observer, Outcome, RunInfo, StepRecord};
use schemars::JsonSchema;
use schemas::Position;
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What a run does when its coupling is not converged.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(rename_all = "kebab-case")]
pub enum OnUnconverged {
    /// Print a warning naming the position, the residual and what to do; exit status unchanged.
    #[default]
    Warn,
    /// End with exit status 1 (the MCAP of the run stays valid and complete).
    Fail,
}

/// Thresholds of the monitor (`[run.coupling]` in a scenario).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CouplingLimits {
    /// Largest accepted energy residual Σ|δE| / |Σ W_d| at any position, dimensionless.
    /// Default 0.03, from the convergence matrix (`docs/validation.md`): runs within 1 % of the
    /// reference on every metric have 0.003–0.026, the oscillating ones (e.g. Jacobi or
    /// Gauss-Seidel at 1 ms with C800 or FSD, 14–270 % off) 0.09–1.1; between 1 and 2 % metric
    /// error both sides of the limit occur.
    pub max_energy_residual: f64,
    /// Largest accepted fraction of a damper force's variance above `hf_cutoff_hz`.
    /// Default 0.05: converged runs are at 0.005–0.01, coupling oscillations at 0.2–0.99.
    pub max_hf_fraction: f64,
    /// Cutoff of the spectral check, Hz. Default 20 Hz: above the bogie and carbody modes (≤ 11 Hz
    /// in these runs), below the 26–27 Hz coupling mode.
    pub hf_cutoff_hz: f64,
    /// Force scale below which a damper's coupling error does not matter, N: the energy residual
    /// is taken relative to at least the work this force does along the damper's stroke path
    /// (Σ|Δx|), and the high-frequency fraction relative to at least this force's square, so a
    /// damper that does almost no work (an external model returning ~1e-3 N) is not called
    /// unconverged for the round-off of nothing. Default 1 N (ASSUMED, a physical argument): 1 N
    /// on the locomotive's 41.9 t carbody is 2.4e-5 m/s², 1.1e-4 of its smallest reported
    /// lateral acceleration (0.22 m/s² rms, docs/validation.md); the yaw dampers' forces are 1–20 kN,
    /// where the floor never acts (the default study's verdicts are unchanged). 0 turns it off.
    pub force_floor_n: f64,
}

impl Default for CouplingLimits {
    fn default() -> Self {
        Self {
            max_energy_residual: 0.03,
            max_hf_fraction: 0.05,
            hf_cutoff_hz: 20.0,
            force_floor_n: 1.0,
        }
    }
}

impl Validate for CouplingLimits {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(
            path,
            "max_energy_residual",
            self.max_energy_residual,
            0.0,
            10.0,
        )?;
        validate::in_range(path, "max_hf_fraction", self.max_hf_fraction, 0.0, 1.0)?;
        validate::positive(path, "hf_cutoff_hz", self.hf_cutoff_hz)?;
        validate::in_range(path, "force_floor_n", self.force_floor_n, 0.0, 1.0e4)
    }
}

/// `/coupling`: the monitor's view of one step (one message per step).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CouplingSample {
    pub step: u64,
    /// Simulation time at the end of the step, s.
    pub t_s: f64,
    /// δE / h per position (front-left, front-right, rear-left, rear-right): the power the
    /// coupling created (+) or destroyed (−) over the step, W.
    pub power_residual_w: [f64; 4],
    /// The running residual Σ|δE| / |Σ W_d| per position, dimensionless.
    pub energy_residual: [f64; 4],
}

/// One position's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct InterfaceSummary {
    /// Σ|δE| / |Σ W_d|, dimensionless.
    pub energy_residual: f64,
    /// Σ δE / |Σ W_d|: > 0 the coupling fed energy into the vehicle.
    pub energy_residual_signed: f64,
    /// Fraction of the damper force variance above the cutoff.
    pub hf_fraction: f64,
    /// Σ W_d, the work the damper absorbed, J.
    pub dissipated_j: f64,
}

/// The monitor's verdict on a run (`coupling` in the metrics JSON, `/coupling/summary`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CouplingSummary {
    /// Every position within both limits.
    pub converged: bool,
    /// The coupling algorithm and step of the run.
    pub algorithm: schemas::Algorithm,
    pub step_s: f64,
    /// Per position (kebab-case name).
    pub energy_residual: BTreeMap<String, f64>,
    pub hf_fraction: BTreeMap<String, f64>,
    pub interfaces: BTreeMap<String, InterfaceSummary>,
    /// The limits used.
    pub limits: CouplingLimits,
}

impl CouplingSummary {
    /// The warning for an unconverged run: the worst position, its figures and what to do.
    pub fn warning(&self) -> Option<String> {
        if self.converged {
            return None;
        }
        let l = &self.limits;
        let bad: Vec<String> = self
            .interfaces
            .iter()
            .filter(|(_, s)| s.energy_residual > l.max_energy_residual || s.hf_fraction > l.max_hf_fraction)
            .map(|(p, s)| format!("{p}: energy residual {:.4} (limit {}), force variance above {} Hz {:.3} (limit {})", s.energy_residual, l.max_energy_residual, l.hf_cutoff_hz, s.hf_fraction, l.max_hf_fraction))
            .collect();
        let ij = schemas::Algorithm::InterfaceJacobian;
        let hint = if self.algorithm == ij {
            "a smaller run.step_s".to_string()
        } else {
            format!("algorithm = \"{ij}\" or a smaller run.step_s")
        };
        Some(format!(
            "the coupling is not converged ({} at {} s): {}; use {hint}",
            self.algorithm,
            self.step_s,
            bad.join("; ")
        ))
    }
}

/// What `orchestrator run` says about a completed run's coupling ([`CouplingSummary::verdict`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CouplingVerdict {
    /// `coupling: converged (…)` or `coupling: NOT converged (…)`: the largest energy residual
    /// and high-frequency fraction over the positions, with their limits.
    pub summary: String,
    /// For an unconverged run, the [`CouplingSummary::warning`] as a `warning: …` line
    /// ([`OnUnconverged::Warn`]) or an `error: …` line ([`OnUnconverged::Fail`]).
    pub note: Option<String>,
    /// The run fails for its coupling (not converged, and [`OnUnconverged::Fail`]).
    pub failed: bool,
}

impl CouplingSummary {
    /// The verdict lines of a completed run, and whether it fails under `on`.
    pub fn verdict(&self, on: OnUnconverged) -> CouplingVerdict {
        // A NaN figure is the largest (`f64::max` would drop it and print a finite one).
        let largest = |x: f64, y: f64| {
            if x.is_nan() || y.is_nan() {
                f64::NAN
            } else {
                x.max(y)
            }
        };
        let worst = self
            .interfaces
            .values()
            .map(|i| i.energy_residual)
            .fold(0.0, largest);
        let worst_hf = self
            .interfaces
            .values()
            .map(|i| i.hf_fraction)
            .fold(0.0, largest);
        let summary = format!(
            "coupling: {} (largest energy residual {worst:.2e}, limit {}; largest force variance above {} Hz {worst_hf:.3}, limit {})",
            if self.converged {
                "converged"
            } else {
                "NOT converged"
            },
            self.limits.max_energy_residual,
            self.limits.hf_cutoff_hz,
            self.limits.max_hf_fraction
        );
        let (note, failed) = match (self.warning(), on) {
            (None, _) => (None, false),
            (Some(w), OnUnconverged::Warn) => (Some(format!("warning: {w}")), false),
            (Some(w), OnUnconverged::Fail) => (
                Some(format!(
                    "error: {w} (run.on_unconverged_coupling = \"fail\")"
                )),
                true,
            ),
        };
        CouplingVerdict {
            summary,
            note,
            failed,
        }
    }
}

/// A biquad section (direct form II transposed).
#[derive(Debug, Clone, Copy, Default)]
struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
    z: [f64; 2],
}

impl Biquad {
    /// 2nd-order Butterworth high-pass at `fc` for sample interval `dt` (bilinear transform).
    fn highpass(fc: f64, dt: f64) -> Self {
        let k = (std::f64::consts::PI * fc * dt).tan();
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let norm = 1.0 / (1.0 + k / q + k * k);
        Self {
            b: [norm, -2.0 * norm, norm],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
            z: [0.0; 2],
        }
    }
    fn run(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z[0];
        self.z[0] = self.b[1] * x - self.a[0] * y + self.z[1];
        self.z[1] = self.b[2] * x - self.a[1] * y;
        y
    }
}

/// Running sums of one interface.
#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    dissipated_j: f64,
    /// Σ|x_{n+1} − x_n|, the stroke path, m.
    stroke_path_m: f64,
    residual_abs_j: f64,
    residual_signed_j: f64,
    hp: [Biquad; 2],
    hf_sq: f64,
    n: f64,
    mean: f64,
    m2: f64,
}

/// Shortest stroke path the force floor's work is taken over, m (ASSUMED: 1 µm, the resolution of
/// a bench displacement transducer; the yaw dampers travel metres over a run, 0.7–1.9 mm rms on
/// track). Without it a damper that hardly moves (the C800 in the default scenario's first 2 s of
/// run-in: 1e-20 m of stroke, 1e-13 N) has a work scale of round-off and its round-off residual
/// was called "NOT converged, 5.0".
const MIN_STROKE_PATH_M: f64 = 1e-6;

impl Acc {
    /// What the residual is relative to: |Σ W_d|, or the work of the floor force along the
    /// stroke path (at least [`MIN_STROKE_PATH_M`]) where that is larger, J.
    fn work_scale_j(&self, force_floor_n: f64) -> f64 {
        self.dissipated_j
            .abs()
            .max(force_floor_n * self.stroke_path_m.max(MIN_STROKE_PATH_M))
            .max(f64::MIN_POSITIVE)
    }
}

/// The monitor itself: pure, fed one [`StepRecord`] at a time (the MCAP logger runs one to
/// write `/coupling`, [`CouplingObserver`] one for the verdict).
#[derive(Debug, Clone)]
pub struct CouplingMonitor {
    limits: CouplingLimits,
    dt_s: f64,
    algorithm: schemas::Algorithm,
    settle_steps: u64,
    prev: Option<StepRecord>,
    acc: [Acc; 4],
    present: [bool; 4],
}

impl CouplingMonitor {
    pub fn new(limits: CouplingLimits, info: &RunInfo) -> Self {
        let dt_s = info.clock.dt.as_secs_f64();
        // The high-pass would alias above Nyquist: clamp the cutoff below it.
        let fc = limits.hf_cutoff_hz.min(0.45 / dt_s);
        let hp = Biquad::highpass(fc, dt_s);
        let acc = Acc {
            hp: [hp, hp],
            ..Acc::default()
        };
        let present = info.initial.as_ref().map_or([true; 4], |r| {
            std::array::from_fn(|i| r.dampers[i].is_some())
        });
        let settle_steps = (10.0 / fc / dt_s).ceil() as u64;
        Self {
            limits,
            dt_s,
            algorithm: info.algorithm,
            settle_steps,
            prev: info.initial,
            acc: [acc; 4],
            present,
        }
    }

    /// Accounts for one completed step.
    pub fn update(&mut self, r: &StepRecord) -> CouplingSample {
        let mut out = CouplingSample {
            step: r.step,
            t_s: r.t_s(),
            power_residual_w: [0.0; 4],
            energy_residual: [0.0; 4],
        };
        if let Some(prev) = self.prev {
            for k in 0..4 {
                let (Some(d1), Some(d0)) = (r.dampers[k], prev.dampers[k]) else {
                    continue;
                };
                let x0 = prev.vehicle.damper_stroke_m[k];
                let x1 = r.vehicle.damper_stroke_m[k];
                let (f0, f1) = (d0.signals.force_n, d1.signals.force_n);
                let w_v = 0.5
                    * (r.damper_force_applied_n[k] + r.damper_force_applied_end_n[k])
                    * (x1 - x0);
                let w_d = 0.5 * (f0 + f1) * (d1.stroke_m - x0) + f1 * (x1 - d1.stroke_m);
                let de = w_v - w_d;
                let floor = self.limits.force_floor_n;
                let a = &mut self.acc[k];
                a.dissipated_j += w_d;
                a.stroke_path_m += (x1 - x0).abs();
                a.residual_abs_j += de.abs();
                a.residual_signed_j += de;
                out.power_residual_w[k] = de / self.dt_s;
                out.energy_residual[k] = a.residual_abs_j / a.work_scale_j(floor);
                let y0 = a.hp[0].run(f1);
                let y = a.hp[1].run(y0);
                if r.step >= self.settle_steps {
                    a.hf_sq += y * y;
                    a.n += 1.0;
                    let delta = f1 - a.mean;
                    a.mean += delta / a.n;
                    a.m2 += delta * (f1 - a.mean);
                }
            }
        }
        self.prev = Some(*r);
        out
    }

    /// The verdict so far.
    pub fn summary(&self) -> CouplingSummary {
        let mut s = CouplingSummary {
            converged: true,
            algorithm: self.algorithm,
            step_s: self.dt_s,
            energy_residual: BTreeMap::new(),
            hf_fraction: BTreeMap::new(),
            interfaces: BTreeMap::new(),
            limits: self.limits,
        };
        for p in Position::ALL {
            if !self.present[p.index()] {
                continue;
            }
            let a = &self.acc[p.index()];
            let floor = self.limits.force_floor_n;
            let norm = a.work_scale_j(floor);
            // Σ(F − F̄)², at least n·floor²: the variance of a force that is all below the floor
            // is not a coupling oscillation.
            let var = a.m2.max(a.n * floor * floor);
            let hf = if var > 0.0 { a.hf_sq / var } else { 0.0 };
            let i = InterfaceSummary {
                energy_residual: a.residual_abs_j / norm,
                energy_residual_signed: a.residual_signed_j / norm,
                hf_fraction: hf,
                dissipated_j: a.dissipated_j,
            };
            s.converged &= i.energy_residual <= self.limits.max_energy_residual
                && i.hf_fraction <= self.limits.max_hf_fraction;
            s.energy_residual.insert(p.name().into(), i.energy_residual);
            s.hf_fraction.insert(p.name().into(), i.hf_fraction);
            s.interfaces.insert(p.name().into(), i);
        }
        s
    }
}

/// Runs a [`CouplingMonitor`] over the run; its verdict is in `summary` once the run finished.
#[derive(Debug)]
pub struct CouplingObserver {
    limits: CouplingLimits,
    monitor: Option<CouplingMonitor>,
    pub summary: Option<CouplingSummary>,
}

impl CouplingObserver {
    pub fn new(limits: CouplingLimits) -> Self {
        Self {
            limits,
            monitor: None,
            summary: None,
        }
    }
}

impl Observer for CouplingObserver {
    fn start(&mut self, info: &RunInfo) {
        self.monitor = Some(CouplingMonitor::new(self.limits, info));
    }
    fn step(&mut self, r: &StepRecord) {
        if let Some(m) = self.monitor.as_mut() {
            m.update(r);
        }
    }
    fn finish(&mut self, _: &Outcome) {
        self.summary = self.monitor.as_ref().map(CouplingMonitor::summary);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observers::DamperSample;
    use schemas::wire::{DamperSignals, VehicleSignals};

    fn rec(step: u64, x: f64, f_applied: [f64; 2], f_damper: f64, s_end: f64) -> StepRecord {
        let v = VehicleSignals {
            damper_stroke_m: [x; 4],
            ..Default::default()
        };
        let d = DamperSample {
            stroke_m: s_end,
            velocity_m_per_s: 0.0,
            signals: DamperSignals {
                force_n: f_damper,
                ..Default::default()
            },
        };
        StepRecord {
            step,
            t_ns: (step as i64 + 1) * 1_000_000,
            vehicle: v,
            damper_force_applied_n: [f_applied[0]; 4],
            damper_force_applied_end_n: [f_applied[1]; 4],
            dampers: [Some(d); 4],
        }
    }

    fn info(initial: StepRecord) -> RunInfo {
        let clock = schemas::time::StepClock {
            dt: schemas::time::SimDuration::from_ns(1_000_000),
            steps: 0,
        };
        RunInfo {
            clock,
            algorithm: schemas::Algorithm::Jacobi,
            initial: Some(initial),
            ..RunInfo::default()
        }
    }

    /// Exactly coupled (the vehicle applied the force the damper had, linear between the step
    /// ends, and the damper was driven to the vehicle's stroke): no residual.
    #[test]
    fn an_exact_exchange_has_no_residual() {
        let mut m = CouplingMonitor::new(
            CouplingLimits::default(),
            &info(rec(0, 0.0, [0.0, 0.0], 0.0, 0.0)),
        );
        let (mut x, mut f) = (0.0, 0.0);
        for n in 0..100 {
            let (x1, f1) = (x + 1e-5, 100.0 * (n + 1) as f64);
            m.update(&rec(n, x1, [f, f1], f1, x1));
            (x, f) = (x1, f1);
        }
        let s = m.summary();
        assert!(s.energy_residual["front-left"] < 1e-12, "{s:?}");
        assert!(s.interfaces["front-left"].dissipated_j > 0.0);
    }

    /// A held force over a steadily growing force (the Jacobi/Gauss-Seidel delay): the residual
    /// is the closed-form ½ ΔF Δx per step over Σ W_d.
    #[test]
    fn a_held_force_leaves_half_the_force_increment_times_the_stroke() {
        let mut m = CouplingMonitor::new(
            CouplingLimits::default(),
            &info(rec(0, 0.0, [0.0, 0.0], 0.0, 0.0)),
        );
        let (dx, df) = (1e-5, 50.0);
        let (mut x, mut f) = (0.0, 0.0);
        let (mut w_d, mut res) = (0.0, 0.0);
        for n in 0..200 {
            let (x1, f1) = (x + dx, f + df);
            m.update(&rec(n, x1, [f, f], f1, x1));
            w_d += 0.5 * (f + f1) * dx;
            res += 0.5 * df * dx;
            (x, f) = (x1, f1);
        }
        let s = m.summary();
        approx::assert_relative_eq!(
            s.energy_residual["rear-right"],
            res / w_d,
            max_relative = 1e-12
        );
        assert!(
            s.interfaces["rear-right"].energy_residual_signed < 0.0,
            "a held, rising force under-feeds the vehicle"
        );
    }

    /// A damper that does almost no work (an external model returning ~1e-3 N): held
    /// forces over a 1 Hz, 1 mm stroke with a 26 Hz ripple on the force. At 1e-3 N the run is
    /// converged under the default 1 N floor and flagged without the floor (its coupling error
    /// relative to nothing); the same exchange at 1 kN is flagged with the floor, which therefore
    /// hides no real coupling error.
    #[test]
    fn a_damper_doing_almost_no_work_is_converged_and_the_floor_hides_no_real_error() {
        let verdict = |scale_n: f64, force_floor_n: f64| {
            let limits = CouplingLimits {
                force_floor_n,
                ..CouplingLimits::default()
            };
            let mut m = CouplingMonitor::new(limits, &info(rec(0, 0.0, [0.0, 0.0], 0.0, 0.0)));
            let w = |hz: f64, t: f64| (2.0 * std::f64::consts::PI * hz * t).sin();
            let mut f_held = 0.0;
            for n in 0..5000u64 {
                let t = (n + 1) as f64 * 1e-3;
                let x = 1e-3 * w(1.0, t);
                let f = scale_n * ((2.0 * std::f64::consts::PI * t).cos() + 0.5 * w(26.0, t));
                m.update(&rec(n, x, [f_held, f_held], f, x));
                f_held = f;
            }
            m.summary()
        };
        let tiny = verdict(1e-3, 1.0);
        assert!(tiny.converged, "{tiny:?}");
        let unfloored = verdict(1e-3, 0.0);
        assert!(!unfloored.converged, "{unfloored:?}");
        let real = verdict(1e3, 1.0);
        assert!(!real.converged, "{real:?}");
        // Without the floor, the verdict does not depend on the force's scale.
        approx::assert_relative_eq!(
            unfloored.energy_residual["front-left"],
            verdict(1e3, 0.0).energy_residual["front-left"],
            max_relative = 1e-9
        );
    }

    /// A damper that does not move (the C800 in the default scenario's run-in: strokes of 1e-20 m,
    /// forces of 1e-13 N, residuals of round-off) is converged: the floor's work is taken over at
    /// least 1 µm of stroke. With the floor off the same exchange is flagged (its residual is
    /// relative to round-off).
    #[test]
    fn a_damper_that_does_not_move_is_converged() {
        let verdict = |force_floor_n: f64| {
            let limits = CouplingLimits {
                force_floor_n,
                ..CouplingLimits::default()
            };
            let mut m = CouplingMonitor::new(limits, &info(rec(0, 0.0, [0.0, 0.0], 0.0, 0.0)));
            let mut f_held = 0.0;
            for n in 0..8000u64 {
                let t = (n + 1) as f64 * 2.5e-4;
                let x = 1e-20 * (2.0 * std::f64::consts::PI * t).sin();
                let f = 1e-13 * (2.0 * std::f64::consts::PI * 3.0 * t).cos();
                m.update(&rec(n, x, [f_held, f_held], f, x));
                f_held = f;
            }
            m.summary()
        };
        let still = verdict(1.0);
        assert!(still.converged, "{still:?}");
        assert!(still.energy_residual["front-left"] < 1e-20, "{still:?}");
        assert!(!verdict(0.0).converged);
    }

    /// The spectral check: a 26 Hz force oscillation is flagged, a 1 Hz one is not.
    #[test]
    fn the_spectral_check_separates_a_26_hz_oscillation_from_the_vehicle_band() {
        for (f_hz, flagged) in [(1.0, false), (26.0, true)] {
            let mut m = CouplingMonitor::new(
                CouplingLimits::default(),
                &info(rec(0, 0.0, [0.0, 0.0], 0.0, 0.0)),
            );
            for n in 0..5000u64 {
                let t = (n + 1) as f64 * 1e-3;
                let force = 1e3 * (2.0 * std::f64::consts::PI * f_hz * t).sin();
                m.update(&rec(n, 0.0, [force, force], force, 0.0));
            }
            let hf = m.summary().hf_fraction["front-left"];
            assert_eq!(
                hf > CouplingLimits::default().max_hf_fraction,
                flagged,
                "{f_hz} Hz: fraction {hf}"
            );
        }
    }

    /// The verdict of a summary with one position over the residual limit: `NOT converged` with
    /// the largest figures over the positions (0.09, not the converged position's 0.01), the
    /// warning as `warning:` under `warn` and as a failing `error:` under `fail`; a converged
    /// summary has no note and does not fail. Validated against the hand-built figures and the
    /// default limits.
    #[test]
    fn the_verdict_names_the_largest_figures_and_fails_only_under_fail() {
        let i = |energy_residual, hf_fraction| InterfaceSummary {
            energy_residual,
            energy_residual_signed: 0.0,
            hf_fraction,
            dissipated_j: 1.0,
        };
        let mut c = CouplingSummary {
            converged: false,
            algorithm: schemas::Algorithm::Jacobi,
            step_s: 0.001,
            energy_residual: BTreeMap::new(),
            hf_fraction: BTreeMap::new(),
            interfaces: BTreeMap::from([
                ("front-left".to_string(), i(0.01, 0.2)),
                ("rear-right".to_string(), i(0.09, 0.01)),
            ]),
            limits: CouplingLimits::default(),
        };
        let w = c.verdict(OnUnconverged::Warn);
        assert!(
            w.summary.starts_with(
                "coupling: NOT converged (largest energy residual 9.00e-2, limit 0.03;"
            ),
            "{}",
            w.summary
        );
        assert!(
            w.summary.ends_with("Hz 0.200, limit 0.05)"),
            "{}",
            w.summary
        );
        assert_eq!(w.note, c.warning().map(|t| format!("warning: {t}")));
        assert!(!w.failed);
        let f = c.verdict(OnUnconverged::Fail);
        assert!(
            f.failed
                && f.note
                    .as_deref()
                    .is_some_and(|n| n.starts_with("error: the coupling is not converged")
                        && n.ends_with("(run.on_unconverged_coupling = \"fail\")")),
            "{f:?}"
        );
        c.converged = true;
        let ok = c.verdict(OnUnconverged::Fail);
        assert!(
            ok.summary.starts_with("coupling: converged (") && ok.note.is_none() && !ok.failed,
            "{ok:?}"
        );
        // A NaN residual at one position is printed as the largest, not hidden by the others.
        c.converged = false;
        c.interfaces
            .insert("front-right".to_string(), i(f64::NAN, 0.1));
        let nan = c.verdict(OnUnconverged::Warn);
        assert!(
            nan.summary.contains("largest energy residual NaN,"),
            "{}",
            nan.summary
        );
        assert!(
            nan.summary.ends_with("Hz 0.200, limit 0.05)"),
            "{}",
            nan.summary
        );
    }
}
