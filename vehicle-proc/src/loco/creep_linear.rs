//! **Test stand-in** creep law (not the project's wheel–rail creep model): Kalker's linear theory
//! with fixed coefficients f11, f22, f23 and a Johnson–Vermeulen cubic saturation of the
//! resultant to μN. It lets the locomotive be built and validated before the real
//! Kalker/Polach implementation of `wheelrail` lands; it ignores the ellipse size passed in.

use crate::wheelrail::{CreepForce, CreepModel, Creepage};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Coefficients of the stand-in creep law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinearCreepParams {
    /// Longitudinal creep coefficient f11, N. Default: Kalker f11 = G c² C11 with G = 82 GPa,
    /// c² = ab = 28 mm² (≈ 70 kN wheel load on a 0.625 m wheel), C11 = 4.12 → 9.5 MN.
    pub f11_n: f64,
    /// Lateral creep coefficient f22, N. Same basis, C22 = 3.67 → 8.4 MN.
    pub f22_n: f64,
    /// Lateral/spin coefficient f23, N·m. f23 = G c³ C23 with C23 = 1.47 → 18 kN·m.
    pub f23_n_m: f64,
    /// Friction coefficient μ of the saturation (ASSUMED: a typical value for 200 km/h Bo'-Bo'
    /// locomotives: 0.3).
    pub friction_coefficient: f64,
}

impl Default for LinearCreepParams {
    fn default() -> Self {
        Self {
            f11_n: 9.5e6,
            f22_n: 8.4e6,
            f23_n_m: 18e3,
            friction_coefficient: 0.3,
        }
    }
}

impl Validate for LinearCreepParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::positive(path, "f11_n", self.f11_n)?;
        validate::positive(path, "f22_n", self.f22_n)?;
        validate::non_negative(path, "f23_n_m", self.f23_n_m)?;
        validate::in_range(
            path,
            "friction_coefficient",
            self.friction_coefficient,
            0.01,
            1.0,
        )
    }
}

/// The stand-in creep law (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearCreep {
    pub p: LinearCreepParams,
}

impl LinearCreep {
    pub fn new(p: LinearCreepParams) -> Result<Self, ConfigError> {
        p.validate("creep")?;
        Ok(Self { p })
    }

    /// Default coefficients with the locomotive's friction coefficient.
    pub fn from_params(loco: &super::LocomotiveParams) -> Self {
        Self {
            p: LinearCreepParams {
                friction_coefficient: loco.friction_coefficient,
                ..Default::default()
            },
        }
    }

    /// Linear (unsaturated) law: `Fx = −f11 ξx`, `Fy = −f22 ξy − f23 φ`.
    pub fn linear(&self, c: &Creepage) -> CreepForce {
        CreepForce {
            longitudinal_n: -self.p.f11_n * c.longitudinal,
            lateral_n: -self.p.f22_n * c.lateral - self.p.f23_n_m * c.spin_1_per_m,
        }
    }
}

impl CreepModel for LinearCreep {
    fn forces(&self, normal_n: f64, _a_m: f64, _b_m: f64, creepage: &Creepage) -> CreepForce {
        let lin = self.linear(creepage);
        let f_lin = lin.longitudinal_n.hypot(lin.lateral_n);
        let limit = self.p.friction_coefficient * normal_n.max(0.0);
        if f_lin <= 0.0 || limit <= 0.0 {
            return CreepForce::default();
        }
        // Johnson–Vermeulen: F = μN (β − β²/3 + β³/27) for β = F_lin/(μN) < 3, else μN.
        let beta = f_lin / limit;
        let f = if beta < 3.0 {
            limit * (beta - beta * beta / 3.0 + beta * beta * beta / 27.0)
        } else {
            limit
        };
        let s = f / f_lin;
        CreepForce {
            longitudinal_n: s * lin.longitudinal_n,
            lateral_n: s * lin.lateral_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Small creepage: the linear law (slope 1 of the cubic at β = 0); large: exactly μN.
    #[test]
    fn saturation_is_linear_at_small_creep_and_caps_at_mu_n() {
        let c = LinearCreep::new(LinearCreepParams::default()).unwrap();
        let small = Creepage {
            longitudinal: 1e-7,
            lateral: -2e-7,
            spin_1_per_m: 0.0,
        };
        let f = c.forces(70e3, 0.0, 0.0, &small);
        assert_relative_eq!(f.longitudinal_n, -9.5e6 * 1e-7, max_relative = 1e-4);
        assert_relative_eq!(f.lateral_n, 8.4e6 * 2e-7, max_relative = 1e-4);
        let big = Creepage {
            longitudinal: 0.05,
            lateral: 0.05,
            spin_1_per_m: 0.0,
        };
        let f = c.forces(70e3, 0.0, 0.0, &big);
        assert_relative_eq!(
            f.longitudinal_n.hypot(f.lateral_n),
            0.3 * 70e3,
            max_relative = 1e-12
        );
        assert_eq!(c.forces(0.0, 0.0, 0.0, &big), CreepForce::default());
    }
}
