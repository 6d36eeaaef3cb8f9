//! Conventional comparison dampers: a linear dashpot, and a Maxwell element (a dashpot with
//! blow-off in series with a spring), with the presets C200 … C800 of the reference
//! study's comparison dampers.
//!
//! Maxwell element: the series spring of stiffness `k` (rubber joints plus oil column) carries
//! the force `F = k (x − x_d)`; the dashpot's velocity `v_d = g⁻¹(F)` follows its force–velocity
//! curve `g`: linear `F = c v` up to the blow-off force `F_b`, then `F = F_b + c₂ (v − F_b/c)`.
//! So `dF/dt = k (v − g⁻¹(F))`. Integrated with the trapezoidal rule (A-stable) on internal
//! sub-steps of at most [`MaxwellParams::max_substep_s`]; since `g⁻¹` is piecewise linear the
//! implicit equation is solved exactly, segment by segment.

use crate::{Damper, DamperSignals, StrokeInput};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Parameters of a Maxwell damper. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct MaxwellParams {
    /// Linear damping coefficient below blow-off, N·s/m.
    pub damping_ns_per_m: f64,
    /// Blow-off (unloading) force, N. Assumed 16 kN for every preset, the blow-off force measured
    /// on the reference hydraulic yaw damper.
    pub blowoff_force_n: f64,
    /// Damping coefficient past blow-off, N·s/m. Assumed 15 kN·s/m: the reference damper rises
    /// from 16 kN to ≈ 20 kN between blow-off and the fastest static test point (≈ 0.3 m/s).
    pub post_blowoff_damping_ns_per_m: f64,
    /// Series stiffness (end joints + oil column), N/m. The presets take the physical damper's:
    /// 13.8 MN/m, the equivalent series stiffness of the hydraulic damper (its 20 MN/m end joints
    /// in series with its oil column) measured on the bench at 1 mm and 10–15 Hz
    /// (`damper-proc/bench/dynamic_stiffness.toml`), because the reference study's comparison
    /// dampers share the physical damper's end joints and oil-column compliance, so that a
    /// comparison compares damping laws (it was an assumed 10 MN/m before, and that difference
    /// alone made the FSD damper look 7 % better in W at λe 0.70). Checked against the hydraulic
    /// damper by `preset_series_stiffness_is_the_hydraulic_dampers`.
    pub series_stiffness_n_per_m: f64,
    /// Largest internal integration step, s.
    pub max_substep_s: f64,
}

impl Default for MaxwellParams {
    fn default() -> Self {
        Self::preset(800e3)
    }
}

/// The presets' series stiffness, N/m: the hydraulic damper's measured equivalent series
/// stiffness (see [`MaxwellParams::series_stiffness_n_per_m`]).
pub const PRESET_SERIES_STIFFNESS_N_PER_M: f64 = 13.8e6;

impl MaxwellParams {
    /// The comparison damper "C<c/1000>": damping `c` N·s/m with the documented blow-off and
    /// series stiffness.
    pub fn preset(damping_ns_per_m: f64) -> Self {
        Self {
            damping_ns_per_m,
            blowoff_force_n: 16e3,
            post_blowoff_damping_ns_per_m: 15e3,
            series_stiffness_n_per_m: PRESET_SERIES_STIFFNESS_N_PER_M,
            max_substep_s: 1e-4,
        }
    }

    /// Dashpot velocity carrying force `f` (inverse of the force–velocity curve).
    pub fn dashpot_velocity(&self, f: f64) -> f64 {
        let c = self.damping_ns_per_m;
        let fb = self.blowoff_force_n;
        if f.abs() <= fb {
            f / c
        } else {
            f.signum() * (fb / c + (f.abs() - fb) / self.post_blowoff_damping_ns_per_m)
        }
    }

    /// Steady force at dashpot velocity `v` (the force–velocity curve of the bench's static test).
    pub fn force_at_velocity(&self, v: f64) -> f64 {
        let c = self.damping_ns_per_m;
        let vb = self.blowoff_force_n / c;
        if v.abs() <= vb {
            c * v
        } else {
            v.signum()
                * (self.blowoff_force_n + self.post_blowoff_damping_ns_per_m * (v.abs() - vb))
        }
    }
}

impl Validate for MaxwellParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        // Each > 0, with an upper bound that catches a unit slip (kN·s/m given as N·s/m) rather
        // than limits a design: 1e8 N·s/m of damping (the presets: 2e5–8e5), 1 MN of blow-off
        // force (16 kN), 1e10 N/m of series stiffness (13.8 MN/m; the hydraulic damper's joint
        // stiffness has the same bound).
        for (field, value, max) in [
            ("damping_ns_per_m", self.damping_ns_per_m, 1e8),
            ("blowoff_force_n", self.blowoff_force_n, 1e6),
            (
                "post_blowoff_damping_ns_per_m",
                self.post_blowoff_damping_ns_per_m,
                1e8,
            ),
            (
                "series_stiffness_n_per_m",
                self.series_stiffness_n_per_m,
                1e10,
            ),
        ] {
            validate::positive(path, field, value)?;
            validate::in_range(path, field, value, 0.0, max)?;
        }
        validate::in_range(path, "max_substep_s", self.max_substep_s, 1e-7, 1e-2)
    }
}

/// A Maxwell damper (see the module docs).
#[derive(Debug, Clone)]
pub struct Maxwell {
    p: MaxwellParams,
    name: String,
    force_n: f64,
    stroke_m: f64,
}

impl Maxwell {
    pub fn new(p: MaxwellParams, name: impl Into<String>) -> Self {
        Self {
            p,
            name: name.into(),
            force_n: 0.0,
            stroke_m: 0.0,
        }
    }

    fn signals(&self) -> DamperSignals {
        DamperSignals {
            force_n: self.force_n,
            piston_stroke_m: self.stroke_m - self.force_n / self.p.series_stiffness_n_per_m,
            ..DamperSignals::default()
        }
    }

    /// One trapezoidal sub-step: solves `F1 + (k h/2) g⁻¹(F1) = F0 + k Δx − (k h/2) g⁻¹(F0)`.
    fn substep(&mut self, dx: f64, h: f64) {
        let p = &self.p;
        let a = 0.5 * p.series_stiffness_n_per_m * h;
        let rhs =
            self.force_n + p.series_stiffness_n_per_m * dx - a * p.dashpot_velocity(self.force_n);
        // Linear segment first.
        let f_lin = rhs / (1.0 + a / p.damping_ns_per_m);
        self.force_n = if f_lin.abs() <= p.blowoff_force_n {
            f_lin
        } else {
            let s = rhs.signum();
            let fb = p.blowoff_force_n;
            let c2 = p.post_blowoff_damping_ns_per_m;
            // F + a s (fb/c + (|F| - fb)/c2) = rhs with |F| = s F
            (rhs - a * s * (fb / p.damping_ns_per_m - fb / c2)) / (1.0 + a / c2)
        };
    }
}

impl Damper for Maxwell {
    fn implementation(&self) -> &str {
        &self.name
    }

    fn initialize(&mut self, stroke_m: f64, velocity_m_per_s: f64) -> DamperSignals {
        self.stroke_m = stroke_m;
        // Steady state at constant velocity: the dashpot carries the whole velocity.
        self.force_n = self.p.force_at_velocity(velocity_m_per_s);
        self.signals()
    }

    fn step(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        let n = (dt_s / self.p.max_substep_s).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        // From the stroke the spring last saw, not the commanded start: under Jacobi coupling the
        // new start (the vehicle's actual stroke) differs from the previous step's extrapolated
        // end, and the spring must take that jump too or its extension drifts by it every step.
        let mut x_prev = self.stroke_m;
        for i in 1..=n {
            let (x, _) = input.at(i as f64 / n as f64, dt_s);
            self.substep(x - x_prev, h);
            x_prev = x;
        }
        self.stroke_m = x_prev;
        self.signals()
    }

    /// Analytic: over a step `h` the trapezoidal Maxwell update gives
    /// `∂F₁/∂Δx = k / (1 + k h / (2 c'))`, `c'` the slope of the force–velocity branch the force
    /// is on (c below blow-off, c₂ past it): the discrete-step stiffness. ∂F/∂v = 0 (the force is
    /// the spring's, a state).
    fn step_with_jacobian(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        let mut out = self.step(input, dt_s);
        let p = &self.p;
        let slope = if self.force_n.abs() <= p.blowoff_force_n {
            p.damping_ns_per_m
        } else {
            p.post_blowoff_damping_ns_per_m
        };
        let k = p.series_stiffness_n_per_m;
        out.dforce_dstroke_n_per_m = k / (1.0 + k * dt_s / (2.0 * slope));
        out
    }
}

/// A linear dashpot `F = c v` with no series stiffness (the ideal reference damper).
#[derive(Debug, Clone)]
pub struct LinearDashpot {
    damping_ns_per_m: f64,
    force_n: f64,
}

/// Parameters of the linear dashpot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LinearParams {
    /// Damping coefficient, N·s/m.
    pub damping_ns_per_m: f64,
}

impl Validate for LinearParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::positive(path, "damping_ns_per_m", self.damping_ns_per_m)
    }
}

impl LinearDashpot {
    pub fn new(p: LinearParams) -> Self {
        Self {
            damping_ns_per_m: p.damping_ns_per_m,
            force_n: 0.0,
        }
    }
}

impl Damper for LinearDashpot {
    fn implementation(&self) -> &str {
        "linear"
    }

    fn initialize(&mut self, stroke_m: f64, velocity_m_per_s: f64) -> DamperSignals {
        self.force_n = self.damping_ns_per_m * velocity_m_per_s;
        DamperSignals {
            force_n: self.force_n,
            piston_stroke_m: stroke_m,
            ..Default::default()
        }
    }

    fn step(&mut self, input: &StrokeInput, _dt_s: f64) -> DamperSignals {
        self.force_n = self.damping_ns_per_m * input.velocity_end_m_per_s;
        DamperSignals {
            force_n: self.force_n,
            piston_stroke_m: input.stroke_end_m,
            ..Default::default()
        }
    }

    /// Analytic: `F = c v`, so ∂F/∂s = 0 and ∂F/∂v = c (the vehicle then applies exactly c v).
    fn step_with_jacobian(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        let mut out = self.step(input, dt_s);
        out.dforce_dvelocity_ns_per_m = self.damping_ns_per_m;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// As in the reference study's comparison dampers, the presets share the physical damper's end
    /// joints and oil-column compliance. The hydraulic damper's equivalent series stiffness, k =
    /// |K*|²/K′ from its bench dynamic stiffness at 1 mm and 10 and 15 Hz (where it has converged
    /// with frequency), is the presets' within 2 %: a change of the hydraulic damper's joints or
    /// oil that leaves the presets behind fails here.
    #[test]
    fn preset_series_stiffness_is_the_hydraulic_dampers() {
        use crate::bench::{BenchPoint, analyze, run_in_process};
        for f in [10.0, 15.0] {
            let point = BenchPoint {
                settle_cycles: f as u32,
                measure_cycles: 2,
                ..BenchPoint::new(
                    "k",
                    "k",
                    crate::DamperConfig::from_name("hydraulic").unwrap(),
                    1e-3,
                    f,
                )
            };
            let r = analyze(&point, &run_in_process(&point, 1e-4).unwrap(), None);
            let w = 2.0 * std::f64::consts::PI * f;
            let (k1, c2) = (r.dynamic_stiffness_n_per_m, r.dynamic_damping_ns_per_m);
            let k = (k1 * k1 + (w * c2).powi(2)) / k1;
            assert!(
                (k / PRESET_SERIES_STIFFNESS_N_PER_M - 1.0).abs() < 0.02,
                "{f} Hz: hydraulic k = {k} N/m against the presets' {PRESET_SERIES_STIFFNESS_N_PER_M}"
            );
        }
    }
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    /// Drives a damper with x = A sin(ωt) for `cycles` periods at `steps` per period and returns
    /// the first-harmonic in-phase and quadrature force components over the last cycle.
    fn first_harmonic(
        d: &mut dyn Damper,
        amp: f64,
        f_hz: f64,
        cycles: usize,
        steps: usize,
    ) -> (f64, f64) {
        let w = 2.0 * PI * f_hz;
        let dt = 1.0 / (f_hz * steps as f64);
        let x = |t: f64| amp * (w * t).sin();
        let v = |t: f64| amp * w * (w * t).cos();
        d.initialize(0.0, v(0.0));
        let (mut a, mut b) = (0.0, 0.0);
        for n in 0..cycles * steps {
            let t0 = n as f64 * dt;
            let t1 = t0 + dt;
            let out = d.step(
                &StrokeInput {
                    stroke_start_m: x(t0),
                    stroke_end_m: x(t1),
                    velocity_start_m_per_s: v(t0),
                    velocity_end_m_per_s: v(t1),
                },
                dt,
            );
            if n >= (cycles - 1) * steps {
                a += out.force_n * (w * t1).sin() * dt;
                b += out.force_n * (w * t1).cos() * dt;
            }
        }
        let period = 1.0 / f_hz;
        (2.0 * a / period, 2.0 * b / period)
    }

    /// Closed form of the linear Maxwell element (below blow-off): complex stiffness
    /// K* = k·iωc / (k + iωc), so K' = k (ωc)² / (k² + (ωc)²) and c_eq = K''/ω = c k² / (k² + (ωc)²).
    #[test]
    fn maxwell_matches_closed_form_dynamic_stiffness_and_damping_over_frequency() {
        let p = MaxwellParams::preset(400e3);
        let k = p.series_stiffness_n_per_m;
        let c = p.damping_ns_per_m;
        for &f in &[0.5, 2.0, 5.0, 10.0, 15.0] {
            let w = 2.0 * PI * f;
            let amp = 0.2e-3; // stays below blow-off at every frequency here
            assert!(c * amp * w < p.blowoff_force_n);
            let mut d = Maxwell::new(p, "maxwell");
            let (fs, fc) = first_harmonic(&mut d, amp, f, 8, 2000);
            let k_dyn = fs / amp;
            let c_dyn = fc / (amp * w);
            let k_ref = k * (w * c).powi(2) / (k * k + (w * c).powi(2));
            let c_ref = c * k * k / (k * k + (w * c).powi(2));
            assert_relative_eq!(k_dyn, k_ref, max_relative = 2e-3);
            assert_relative_eq!(c_dyn, c_ref, max_relative = 2e-3);
        }
    }

    #[test]
    fn maxwell_steady_force_follows_the_blowoff_curve() {
        let p = MaxwellParams::preset(800e3);
        let mut d = Maxwell::new(p, "c800");
        // Constant velocity well past blow-off: force settles on the curve.
        let v = 0.1;
        d.initialize(0.0, 0.0);
        let dt = 1e-3;
        let mut out = DamperSignals::default();
        for n in 0..2000 {
            let x0 = v * n as f64 * dt;
            out = d.step(&StrokeInput::extrapolated(x0, v, dt), dt);
        }
        assert_relative_eq!(
            out.force_n,
            16e3 + 15e3 * (v - 16e3 / 800e3),
            max_relative = 1e-6
        );
        assert_relative_eq!(
            p.dashpot_velocity(p.force_at_velocity(-0.3)),
            -0.3,
            epsilon = 1e-12
        );
    }

    #[test]
    fn maxwell_result_does_not_depend_on_the_coupling_step() {
        let p = MaxwellParams::preset(200e3);
        let r1 = first_harmonic(&mut Maxwell::new(p, "m"), 4e-3, 3.0, 4, 3333);
        let r2 = first_harmonic(&mut Maxwell::new(p, "m"), 4e-3, 3.0, 4, 333);
        assert_relative_eq!(r1.0, r2.0, max_relative = 1e-2);
        assert_relative_eq!(r1.1, r2.1, max_relative = 1e-2);
    }

    #[test]
    fn linear_dashpot_force_is_c_times_velocity() {
        let mut d = LinearDashpot::new(LinearParams {
            damping_ns_per_m: 1e5,
        });
        let out = d.step(&StrokeInput::extrapolated(0.0, 0.02, 1e-3), 1e-3);
        assert_relative_eq!(out.force_n, 2e3);
    }
}
