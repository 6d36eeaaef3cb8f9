//! The **linear test vehicle** (a test fixture, not a railway vehicle model): two bogie frames,
//! each with one degree of freedom, yaw ψ about its centre, held by a yaw stiffness (the
//! primary longitudinal springs with the wheelsets fixed) and by its two yaw dampers at
//! lateral offsets ±b to a fixed carbody. It exists to verify the coupling: with linear
//! dashpots of coefficient c each frame obeys
//!
//! `J ψ'' + 2 c b² ψ' + k ψ = 0`,
//!
//! whose free decay from `ψ(0) = ψ0, ψ'(0) = 0` is known in closed form ([`free_decay`]).
//!
//! Geometry: the damper of the left side runs from the frame at `(0, +b)` longitudinally to the
//! carbody, so a frame yaw ψ lengthens it by `b ψ` (the right one by `−b ψ`); a tension force
//! `F` acts on the frame along +x there, so the damper moment is `M = −b (F_left − F_right)`.
//! Positions 0, 1 act on frame 1 and 2, 3 on frame 2.

use crate::{ForceInput, Vehicle, VehicleSignals};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Parameters of the test bogie pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct TestBogieParams {
    /// Frame yaw inertia J, kg·m² (the reference locomotive's frame inertia about z).
    pub frame_yaw_inertia_kg_m2: f64,
    /// Yaw stiffness k, N·m/rad. Default: four primary longitudinal springs of 15 kN/mm at
    /// ±1.0 m lateral half-spacing (4 · 15e6 · 1.0²).
    pub yaw_stiffness_n_m_per_rad: f64,
    /// Lateral half-spacing b of the yaw dampers, m (ASSUMED: a typical value for 200 km/h Bo'-Bo'
    /// locomotives).
    pub damper_half_spacing_m: f64,
    /// Initial yaw of frame 1 and frame 2, rad (released from rest).
    pub initial_yaw_rad: [f64; 2],
    /// RK4 sub-steps per coupling step (the vehicle's own integration error must stay far below
    /// the coupling error being measured).
    pub substeps: u32,
}

impl Default for TestBogieParams {
    fn default() -> Self {
        Self {
            frame_yaw_inertia_kg_m2: 13_488.0,
            yaw_stiffness_n_m_per_rad: 4.0 * 15e6 * 1.0,
            damper_half_spacing_m: 1.3,
            initial_yaw_rad: [2e-3, -1e-3],
            substeps: 16,
        }
    }
}

impl Validate for TestBogieParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::positive(
            path,
            "frame_yaw_inertia_kg_m2",
            self.frame_yaw_inertia_kg_m2,
        )?;
        validate::positive(
            path,
            "yaw_stiffness_n_m_per_rad",
            self.yaw_stiffness_n_m_per_rad,
        )?;
        validate::positive(path, "damper_half_spacing_m", self.damper_half_spacing_m)?;
        for (i, y) in self.initial_yaw_rad.iter().enumerate() {
            validate::in_range(path, &format!("initial_yaw_rad[{i}]"), *y, -0.1, 0.1)?;
        }
        if self.substeps == 0 || self.substeps > 10_000 {
            return Err(ConfigError::new(
                validate::join(path, "substeps"),
                self.substeps,
                "must lie in [1, 10000]",
            ));
        }
        Ok(())
    }
}

/// The test bogie pair (see the module docs).
#[derive(Debug, Clone)]
pub struct TestBogie {
    p: TestBogieParams,
    /// (ψ, ψ') per frame.
    state: [[f64; 2]; 2],
    accel: [f64; 2],
}

impl TestBogie {
    pub fn new(p: TestBogieParams) -> Self {
        Self {
            p,
            state: [[0.0; 2]; 2],
            accel: [0.0; 2],
        }
    }

    fn derivative(&self, s: [f64; 2], f_left: f64, f_right: f64) -> [f64; 2] {
        let m = -self.p.damper_half_spacing_m * (f_left - f_right);
        [
            s[1],
            (m - self.p.yaw_stiffness_n_m_per_rad * s[0]) / self.p.frame_yaw_inertia_kg_m2,
        ]
    }

    /// The derivative of frame `j`'s state under the forces of `forces` at fraction `frac`,
    /// each damper's force evaluated at that state's own stroke (interface-Jacobian coupling).
    fn derivative_under(&self, j: usize, s: [f64; 2], forces: &ForceInput, frac: f64) -> [f64; 2] {
        let b = self.p.damper_half_spacing_m;
        let (l, r) = (2 * j, 2 * j + 1);
        let fl = forces.applied(l, frac, b * s[0], b * s[1]);
        let fr = forces.applied(r, frac, -b * s[0], -b * s[1]);
        self.derivative(s, fl, fr)
    }

    fn signals(&self) -> VehicleSignals {
        let b = self.p.damper_half_spacing_m;
        let mut out = VehicleSignals::default();
        for j in 0..2 {
            let [psi, dpsi] = self.state[j];
            out.damper_stroke_m[2 * j] = b * psi;
            out.damper_stroke_m[2 * j + 1] = -b * psi;
            out.damper_velocity_m_per_s[2 * j] = b * dpsi;
            out.damper_velocity_m_per_s[2 * j + 1] = -b * dpsi;
            out.frame_yaw_rad[j] = psi;
            out.frame_lateral_accel_m_per_s2[j] = 0.0;
        }
        out
    }

    /// Yaw angular accelerations of the two frames at the end of the last step, rad/s².
    pub fn yaw_accel(&self) -> [f64; 2] {
        self.accel
    }
}

impl Vehicle for TestBogie {
    fn implementation(&self) -> &str {
        "test-bogie"
    }

    fn initialize(&mut self) -> VehicleSignals {
        self.state = [
            [self.p.initial_yaw_rad[0], 0.0],
            [self.p.initial_yaw_rad[1], 0.0],
        ];
        self.signals()
    }

    fn step(&mut self, forces: &ForceInput, dt_s: f64) -> VehicleSignals {
        let n = self.p.substeps as usize;
        let h = dt_s / n as f64;
        for j in 0..2 {
            let mut s = self.state[j];
            for i in 0..n {
                let s0 = i as f64 / n as f64;
                let (sm, s1) = (s0 + 0.5 / n as f64, s0 + 1.0 / n as f64);
                let k1 = self.derivative_under(j, s, forces, s0);
                let k2 = self.derivative_under(
                    j,
                    [s[0] + 0.5 * h * k1[0], s[1] + 0.5 * h * k1[1]],
                    forces,
                    sm,
                );
                let k3 = self.derivative_under(
                    j,
                    [s[0] + 0.5 * h * k2[0], s[1] + 0.5 * h * k2[1]],
                    forces,
                    sm,
                );
                let k4 = self.derivative_under(j, [s[0] + h * k3[0], s[1] + h * k3[1]], forces, s1);
                s[0] += h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]);
                s[1] += h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]);
            }
            self.state[j] = s;
            self.accel[j] = self.derivative_under(j, s, forces, 1.0)[1];
        }
        self.signals()
    }
}

/// Closed-form free decay of `J ψ'' + C ψ' + K ψ = 0` from `ψ(0) = ψ0`, `ψ'(0) = 0`, with
/// `C = 2 c b²` for linear dashpots of coefficient `c` (any damping ratio).
pub fn free_decay(p: &TestBogieParams, damping_ns_per_m: f64, psi0: f64, t: f64) -> f64 {
    let j = p.frame_yaw_inertia_kg_m2;
    let k = p.yaw_stiffness_n_m_per_rad;
    let c = 2.0 * damping_ns_per_m * p.damper_half_spacing_m.powi(2);
    let wn = (k / j).sqrt();
    let zeta = c / (2.0 * (k * j).sqrt());
    if zeta < 1.0 {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        psi0 * (-zeta * wn * t).exp() * ((wd * t).cos() + zeta * wn / wd * (wd * t).sin())
    } else if zeta > 1.0 {
        let s = wn * (zeta * zeta - 1.0).sqrt();
        let r1 = -zeta * wn + s;
        let r2 = -zeta * wn - s;
        psi0 * (r2 * (r1 * t).exp() - r1 * (r2 * t).exp()) / (r2 - r1)
    } else {
        psi0 * (1.0 + wn * t) * (-wn * t).exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// With the exact dashpot forces fed back inside the model's own integrator (no coupling
    /// error), the test bogie must reproduce the closed-form decay: this validates the fixture
    /// itself before it is used to measure coupling error.
    #[test]
    fn monolithic_test_bogie_matches_closed_form_free_decay() {
        let p = TestBogieParams {
            substeps: 1,
            ..Default::default()
        };
        let c = 100e3;
        let mut v = TestBogie::new(p);
        let mut out = v.initialize();
        let dt = 1e-5;
        let b = p.damper_half_spacing_m;
        let mut max_err: f64 = 0.0;
        for n in 0..50_000 {
            // Dashpot force from the current velocity, held over a very short step.
            let f: [f64; 4] = std::array::from_fn(|i| c * out.damper_velocity_m_per_s[i]);
            out = v.step(&ForceInput::held(f), dt);
            let t = (n + 1) as f64 * dt;
            let reference = free_decay(&p, c, p.initial_yaw_rad[0], t);
            max_err = max_err.max((out.damper_stroke_m[0] / b - reference).abs());
        }
        assert!(
            max_err < 1e-3 * p.initial_yaw_rad[0],
            "max error {max_err:e}"
        );
    }

    #[test]
    fn closed_form_satisfies_its_initial_conditions_in_every_regime() {
        let p = TestBogieParams::default();
        for c in [1e4, 1e5, 1e6, 1e7] {
            assert_relative_eq!(free_decay(&p, c, 1e-3, 0.0), 1e-3, max_relative = 1e-12);
            let h = 1e-7;
            let slope = (free_decay(&p, c, 1e-3, h) - free_decay(&p, c, 1e-3, 0.0)) / h;
            assert!(slope.abs() < 1e-3 * 1e-3 / 1e-2, "c = {c}: slope {slope}");
        }
    }
}
