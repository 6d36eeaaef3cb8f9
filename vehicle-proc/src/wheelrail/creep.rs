//! Creep forces: Kalker's linear theory with the Shen–Hedrick–Elkins saturation (spin included).
//!
//! Linear theory (Kalker 1967): `Fx = −G a b C11 ξx`, `Fy = −G a b C22 ξy − G (a b)^1.5 C23 φ`,
//! G the shear modulus, a the semi-axis in the rolling direction, b lateral. The coefficients
//! come from Kalker's table (Kalker, *On the rolling contact of two elastic bodies in the
//! presence of dry friction*, thesis, Delft 1967; reproduced in Kalker 1990, *Three-dimensional
//! elastic bodies in rolling contact*, Table E.3, and Johnson 1985, Table 8.1) for ν = 0, 0.25
//! and 0.5, interpolated linearly in ln(a/b) (or b/a beyond the circle) and quadratically in ν
//! through the three columns. The table is transcribed in [`KALKER_TABLE`].
//!
//! Saturation (Shen, Hedrick & Elkins 1983): with F the magnitude of the linear force and
//! β = μN, the magnitude is reduced to `β (u − u²/3 + u³/27)` with u = F/β for u < 3 and to β
//! beyond, keeping the direction. It is linear at small creepage and tends to μN.

use super::geometry::{CreepForce, CreepModel, Creepage};
use schemas::validate::{ConfigError, Validate, in_range, positive};
use serde::{Deserialize, Serialize};

/// A row of [`KALKER_TABLE`]: ratio, whether it is a/b, C11, C22, C23 at ν = 0, 0.25, 0.5.
pub type KalkerRow = (f64, bool, [f64; 3], [f64; 3], [f64; 3]);

/// Kalker's table: for each row the ellipse ratio (as `g` with the flag: `true` = a/b,
/// `false` = b/a), then C11, C22, C23 at ν = 0, 0.25, 0.5.
#[rustfmt::skip]
#[allow(clippy::approx_constant)] // 3.14 is Kalker's tabulated C22, not π
pub const KALKER_TABLE: [KalkerRow; 19] = [
    // g,  a/b?,  C11 (ν=0, .25, .5),    C22 (ν=0, .25, .5),    C23 (ν=0, .25, .5)
    (0.1, true,  [2.51, 3.31, 4.85],  [2.51, 2.52, 2.53],  [0.334, 0.473, 0.731]),
    (0.2, true,  [2.59, 3.37, 4.81],  [2.59, 2.63, 2.66],  [0.483, 0.603, 0.809]),
    (0.3, true,  [2.68, 3.44, 4.80],  [2.68, 2.75, 2.81],  [0.607, 0.715, 0.889]),
    (0.4, true,  [2.78, 3.53, 4.82],  [2.78, 2.88, 2.98],  [0.720, 0.823, 0.977]),
    (0.5, true,  [2.88, 3.62, 4.83],  [2.88, 3.01, 3.14],  [0.827, 0.929, 1.07]),
    (0.6, true,  [2.98, 3.72, 4.91],  [2.98, 3.14, 3.31],  [0.930, 1.03, 1.18]),
    (0.7, true,  [3.09, 3.81, 4.97],  [3.09, 3.28, 3.48],  [1.03, 1.14, 1.29]),
    (0.8, true,  [3.19, 3.91, 5.05],  [3.19, 3.41, 3.65],  [1.13, 1.25, 1.40]),
    (0.9, true,  [3.29, 4.01, 5.12],  [3.29, 3.54, 3.82],  [1.23, 1.36, 1.51]),
    (1.0, true,  [3.40, 4.12, 5.20],  [3.40, 3.67, 3.98],  [1.33, 1.47, 1.63]),
    (0.9, false, [3.51, 4.22, 5.30],  [3.51, 3.81, 4.16],  [1.44, 1.59, 1.77]),
    (0.8, false, [3.65, 4.36, 5.42],  [3.65, 3.99, 4.39],  [1.58, 1.75, 1.94]),
    (0.7, false, [3.82, 4.54, 5.58],  [3.82, 4.21, 4.67],  [1.76, 1.95, 2.18]),
    (0.6, false, [4.06, 4.78, 5.80],  [4.06, 4.50, 5.04],  [2.01, 2.23, 2.50]),
    (0.5, false, [4.37, 5.10, 6.11],  [4.37, 4.90, 5.56],  [2.35, 2.62, 2.96]),
    (0.4, false, [4.84, 5.57, 6.57],  [4.84, 5.48, 6.31],  [2.88, 3.24, 3.70]),
    (0.3, false, [5.57, 6.34, 7.34],  [5.57, 6.40, 7.51],  [3.79, 4.32, 5.01]),
    (0.2, false, [6.96, 7.78, 8.82],  [6.96, 8.14, 9.79],  [5.72, 6.63, 7.89]),
    (0.1, false, [10.7, 11.7, 12.9],  [10.7, 12.8, 16.0],  [12.2, 14.6, 18.0]),
];

/// Kalker's creepage coefficients (C11, C22, C23) for ellipse ratio `a_over_b` (a in the
/// rolling direction) and Poisson's ratio `nu` ∈ [0, 0.5]. The ratio is clamped to the table's
/// range [0.1, 10].
pub fn kalker_coefficients(a_over_b: f64, nu: f64) -> (f64, f64, f64) {
    static XS: std::sync::LazyLock<[f64; 19]> = std::sync::LazyLock::new(|| {
        std::array::from_fn(|i| {
            let (g, ab, ..) = KALKER_TABLE[i];
            if ab { g.ln() } else { -(g.ln()) }
        })
    });
    let xs = &*XS;
    let x = a_over_b.clamp(0.1, 10.0).ln();
    let i = xs.partition_point(|&v| v <= x).saturating_sub(1).min(17);
    let t = ((x - xs[i]) / (xs[i + 1] - xs[i])).clamp(0.0, 1.0);
    // quadratic Lagrange weights in ν through 0, 0.25, 0.5
    let nu = nu.clamp(0.0, 0.5);
    let w = [
        (nu - 0.25) * (nu - 0.5) / (0.25 * 0.5),
        nu * (nu - 0.5) / (0.25 * -0.25),
        nu * (nu - 0.25) / (0.5 * 0.25),
    ];
    let col = |c: &[f64; 3]| w[0] * c[0] + w[1] * c[1] + w[2] * c[2];
    let (r0, r1) = (&KALKER_TABLE[i], &KALKER_TABLE[i + 1]);
    let lerp = |a: f64, b: f64| a + t * (b - a);
    (
        lerp(col(&r0.2), col(&r1.2)),
        lerp(col(&r0.3), col(&r1.3)),
        lerp(col(&r0.4), col(&r1.4)),
    )
}

/// Parameters of the creep law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct CreepParams {
    /// Wheel–rail friction coefficient μ (ASSUMED: a typical value for 200 km/h Bo'-Bo'
    /// locomotives: 0.3).
    pub friction_coefficient: f64,
    /// Shear modulus of wheel and rail steel, Pa (E/(2(1+ν)) = 2.1e11/2.56 = 8.2e10).
    pub shear_modulus_pa: f64,
    /// Poisson's ratio (0.28, as in the issue).
    pub poisson_ratio: f64,
}

impl Default for CreepParams {
    fn default() -> Self {
        Self {
            friction_coefficient: 0.3,
            shear_modulus_pa: 2.1e11 / (2.0 * 1.28),
            poisson_ratio: 0.28,
        }
    }
}

impl Validate for CreepParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        in_range(
            path,
            "friction_coefficient",
            self.friction_coefficient,
            0.0,
            2.0,
        )?;
        positive(path, "shear_modulus_pa", self.shear_modulus_pa)?;
        in_range(path, "poisson_ratio", self.poisson_ratio, 0.0, 0.5)?;
        Ok(())
    }
}

/// Kalker linear creep with Shen–Hedrick–Elkins saturation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KalkerShe {
    pub params: CreepParams,
}

impl KalkerShe {
    pub fn new(params: CreepParams) -> Result<Self, ConfigError> {
        params.validate("creep")?;
        Ok(Self { params })
    }

    /// Linear (unsaturated) Kalker forces.
    pub fn linear(&self, a_m: f64, b_m: f64, c: &Creepage) -> CreepForce {
        if !(a_m > 0.0 && b_m > 0.0) {
            return CreepForce::default();
        }
        let (c11, c22, c23) = kalker_coefficients(a_m / b_m, self.params.poisson_ratio);
        let g = self.params.shear_modulus_pa;
        let ab = a_m * b_m;
        CreepForce {
            longitudinal_n: -g * ab * c11 * c.longitudinal,
            lateral_n: -g * ab * c22 * c.lateral - g * ab * ab.sqrt() * c23 * c.spin_1_per_m,
        }
    }
}

/// Shen–Hedrick–Elkins reduction factor for linear magnitude `f` and limit `beta`.
pub fn she_factor(f: f64, beta: f64) -> f64 {
    if f <= 0.0 || beta <= 0.0 {
        return if beta <= 0.0 { 0.0 } else { 1.0 };
    }
    let u = f / beta;
    let sat = if u < 3.0 {
        beta * (u - u * u / 3.0 + u * u * u / 27.0)
    } else {
        beta
    };
    sat / f
}

impl CreepModel for KalkerShe {
    fn forces(&self, normal_n: f64, a_m: f64, b_m: f64, creepage: &Creepage) -> CreepForce {
        if !(normal_n > 0.0) {
            return CreepForce::default();
        }
        let lin = self.linear(a_m, b_m, creepage);
        let f = lin.longitudinal_n.hypot(lin.lateral_n);
        let k = she_factor(f, self.params.friction_coefficient * normal_n);
        CreepForce {
            longitudinal_n: k * lin.longitudinal_n,
            lateral_n: k * lin.lateral_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// At the tabulated ellipse ratios the interpolation returns Kalker's ν = 0.25 values
    /// (rows a/b = 0.2, 0.5, 1, b/a = 0.5, 0.2), and at ν = 0.28 lies between the 0.25 and 0.5
    /// columns; interpolated values between rows lie between the neighbouring rows.
    #[test]
    fn coefficients_reproduce_kalker_table() {
        for (ab, c11, c22, c23) in [
            (0.2, 3.37, 2.63, 0.603),
            (0.5, 3.62, 3.01, 0.929),
            (1.0, 4.12, 3.67, 1.47),
            (2.0, 5.10, 4.90, 2.62),
            (5.0, 7.78, 8.14, 6.63),
        ] {
            let (a, b, c) = kalker_coefficients(ab, 0.25);
            assert!(
                (a - c11).abs() < 1e-9 && (b - c22).abs() < 1e-9 && (c - c23).abs() < 1e-9,
                "a/b {ab}: {a} {b} {c}"
            );
            let (a28, b28, c28) = kalker_coefficients(ab, 0.28);
            assert!(a28 > a && b28 > b && c28 > c);
        }
        let (m, _, _) = kalker_coefficients(0.75, 0.25);
        assert!(m > 3.81 && m < 3.91);
    }

    /// Kalker's closed-form limits for a thin ellipse (g = a/b → 0): C11 → π²/(4(1−ν)),
    /// C22 → π²/4 and, for ν = 0, C23 → π √g / 3 (Kalker 1967). At g = 0.1 the table row agrees
    /// with them within 3 % (ν = 0 and 0.25 for C11, C22; ν = 0 for C23, whose ν-correction term
    /// I could not verify), an independent check of the transcription; ν = 0 gives C11 = C22 at
    /// every ratio, as the theory requires.
    #[test]
    fn coefficients_approach_kalkers_asymptotics() {
        let g: f64 = 0.1;
        for nu in [0.0, 0.25] {
            let (c11, c22, c23) = kalker_coefficients(g, nu);
            let a11 = PI * PI / (4.0 * (1.0 - nu));
            let a22 = PI * PI / 4.0;
            assert!((c11 - a11).abs() / a11 < 0.03, "ν {nu}: C11 {c11} vs {a11}");
            assert!((c22 - a22).abs() / a22 < 0.03, "ν {nu}: C22 {c22} vs {a22}");
            if nu == 0.0 {
                let a23 = PI * g.sqrt() / 3.0;
                assert!((c23 - a23).abs() / a23 < 0.03, "ν {nu}: C23 {c23} vs {a23}");
            }
        }
        for row in KALKER_TABLE {
            assert_eq!(row.2[0], row.3[0]);
        }
    }

    /// Saturation limits: at small creepage the force equals Kalker's linear force (to 0.1 %
    /// at 1e-6 creepage); at large creepage its magnitude is μN, in the creepage's direction;
    /// spin adds a lateral force of the linear-theory sign.
    #[test]
    fn saturation_limits() {
        let m = KalkerShe::default();
        let n = 80e3;
        let (a, b) = (6e-3, 4e-3);
        let small = Creepage {
            longitudinal: 1e-6,
            lateral: -2e-6,
            spin_1_per_m: 0.0,
        };
        let f = m.forces(n, a, b, &small);
        let l = m.linear(a, b, &small);
        assert!((f.longitudinal_n - l.longitudinal_n).abs() < 1e-3 * l.longitudinal_n.abs());
        assert!((f.lateral_n - l.lateral_n).abs() < 1e-3 * l.lateral_n.abs());
        let g = m.params.shear_modulus_pa;
        let (c11, _, _) = kalker_coefficients(1.5, 0.28);
        assert!((l.longitudinal_n + g * a * b * c11 * 1e-6).abs() < 1e-9);
        let big = Creepage {
            longitudinal: 0.05,
            lateral: 0.05,
            spin_1_per_m: 0.0,
        };
        let f = m.forces(n, a, b, &big);
        assert!((f.longitudinal_n.hypot(f.lateral_n) - 0.3 * n).abs() < 1e-6 * n);
        assert!(f.longitudinal_n < 0.0 && f.lateral_n < 0.0);
        let spin = m.forces(
            n,
            a,
            b,
            &Creepage {
                spin_1_per_m: 0.1,
                ..Creepage::default()
            },
        );
        assert!(spin.lateral_n < 0.0 && spin.longitudinal_n == 0.0);
        assert_eq!(m.forces(0.0, a, b, &big), CreepForce::default());
        assert!(
            KalkerShe::new(CreepParams {
                friction_coefficient: -1.0,
                ..CreepParams::default()
            })
            .is_err()
        );
    }
}
