//! Linearisation of the locomotive about its static state and modal analysis of the coupled
//! vehicle–damper system (hunting stability).
//!
//! The state is `X = (q − q_static, q̇, F)`: the 78 coordinates, their rates and, when yaw dampers
//! are included, the four damper forces of linear Maxwell elements `Ḟ = k_s (ẋ_stroke − F / c)`
//! (the C-presets, the reference study's comparison dampers, below blow-off). The Jacobian
//! `A = ∂Ẋ/∂X` is taken by central differences of the full nonlinear equations of motion (so it
//! contains the contact geometry, creep law and suspension exactly as the time-domain model uses
//! them); its eigenvalues come from nalgebra's real Schur form, the eigenvectors by inverse
//! iteration in complex arithmetic.
//!
//! The linearisation is about the centred wheelset, so with a real profile's contact table it uses
//! the *local* slope of Δr(y) at y = 0, which can differ widely from the equivalent conicity at
//! 3 mm (EN 15302). For the hunting check of the reference study's straight scenarios use a
//! [`ConeContact`] of the equivalent conicity (the usual quasi-linear approach, as the tests do),
//! or the nonlinear run-down of the time-domain model.
//!
//! [`ConeContact`]: crate::wheelrail::ConeContact

use super::{Locomotive, NDOF, dof_map};
use crate::ModelError;
use nalgebra::{Complex, DMatrix, DVector};

/// A linear Maxwell yaw damper (dashpot `c` in series with spring `k_s`), as in all four positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearMaxwell {
    pub damping_ns_per_m: f64,
    pub series_stiffness_n_per_m: f64,
}

impl LinearMaxwell {
    /// The comparison damper C<c/1000> with the series stiffness of `damper-proc`'s presets
    /// (13.8 MN/m, the hydraulic damper's; this crate does not depend on `damper-proc`: the two
    /// are checked equal in `tests/tests/e2e/loco_dampers.rs`).
    pub fn preset(damping_ns_per_m: f64) -> Self {
        Self {
            damping_ns_per_m,
            series_stiffness_n_per_m: 13.8e6,
        }
    }
}

/// What a mode mostly moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModeKind {
    /// Lateral/yaw/roll motion, mostly of the bogies (frames and wheelsets): bogie hunting and
    /// wheelset modes.
    BogieLateral,
    /// Lateral/yaw/roll motion, mostly of the carbody (carbody hunting, lower sway, upper sway,
    /// carbody yaw).
    CarbodyLateral,
    /// Vertical, pitch or longitudinal motion.
    VerticalLongitudinal,
    /// Motion of the motors on their mounts or of the hollow shafts in their bearings: the
    /// lateral and vertical deflection across the motor mounts and hollow-shaft bearings exceeds
    /// half of the drive bodies' own lateral and vertical displacement (the drive-internal modes,
    /// ≈ 15–120 Hz with the default mounts; in hunting the drives move with the frames).
    Drive,
}

/// One oscillatory mode (eigenvalue with positive imaginary part).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    pub eigenvalue_re: f64,
    pub eigenvalue_im: f64,
    /// Damped natural frequency, Hz.
    pub frequency_hz: f64,
    /// Damping ratio ζ = −Re λ / |λ|.
    pub damping_ratio: f64,
    pub kind: ModeKind,
    /// Share of the lateral coordinates (y, roll × 1 m, yaw × half-length) in the mode's
    /// position vector of carbody, frames and wheelsets, 0..1.
    pub lateral_share: f64,
    /// Share of the bogies (frames and wheelsets) in the lateral part, 0..1.
    pub bogie_share: f64,
    /// Deflection across the motor mounts and hollow-shaft bearings (lateral and vertical)
    /// relative to the drive bodies' own displacement (see [`ModeKind::Drive`]).
    pub drive_deflection_ratio: f64,
}

/// Result of a modal analysis.
#[derive(Debug, Clone)]
pub struct ModalAnalysis {
    /// All eigenvalues (re, im).
    pub eigenvalues: Vec<(f64, f64)>,
    /// Oscillatory modes, sorted by damping ratio (lowest first).
    pub modes: Vec<Mode>,
}

impl ModalAnalysis {
    /// Largest |λ|, 1/s (sets the explicit integrator's stability limit).
    pub fn spectral_radius(&self) -> f64 {
        self.eigenvalues
            .iter()
            .map(|(re, im)| re.hypot(*im))
            .fold(0.0, f64::max)
    }

    /// The lowest-damped mode of a kind (with frequency ≥ `min_hz`).
    pub fn lowest_damped(&self, kind: ModeKind, min_hz: f64) -> Option<Mode> {
        self.modes
            .iter()
            .copied()
            .find(|m| m.kind == kind && m.frequency_hz >= min_hz)
    }

    /// The lowest-damped mode of a kind with a frequency in `[min_hz, max_hz]` (for hunting: the
    /// band up to a little above the free wheelset's kinematic frequency, which excludes the
    /// lightly damped wheelset and drive modes of 20–120 Hz).
    pub fn lowest_damped_between(&self, kind: ModeKind, min_hz: f64, max_hz: f64) -> Option<Mode> {
        self.modes
            .iter()
            .copied()
            .find(|m| m.kind == kind && m.frequency_hz >= min_hz && m.frequency_hz <= max_hz)
    }
}

/// State derivative of the augmented system.
fn derivative(
    loco: &Locomotive,
    x: &[f64],
    damper: Option<LinearMaxwell>,
    q0: &[f64; NDOF],
) -> Vec<f64> {
    let q: [f64; NDOF] = std::array::from_fn(|i| q0[i] + x[i]);
    let v: [f64; NDOF] = std::array::from_fn(|i| x[NDOF + i]);
    let f: [f64; 4] = if damper.is_some() {
        std::array::from_fn(|i| x[2 * NDOF + i])
    } else {
        [0.0; 4]
    };
    let e = loco.rhs(0.0, &q, &v, &f);
    let mut out = Vec::with_capacity(x.len());
    out.extend_from_slice(&v);
    out.extend_from_slice(&e.acc);
    if let Some(d) = damper {
        for (vs, fi) in e.stroke_vel.iter().zip(&f) {
            out.push(d.series_stiffness_n_per_m * (vs - fi / d.damping_ns_per_m));
        }
    }
    out
}

/// Jacobian of the augmented system about the static state (t = 0 position on the track).
pub fn jacobian(loco: &Locomotive, damper: Option<LinearMaxwell>) -> DMatrix<f64> {
    let n = 2 * NDOF + if damper.is_some() { 4 } else { 0 };
    let q0 = loco.static_state();
    let mut a = DMatrix::zeros(n, n);
    let mut x = vec![0.0; n];
    for j in 0..n {
        let eps = if j < NDOF {
            1e-7
        } else if j < 2 * NDOF {
            1e-6
        } else {
            1.0
        };
        x[j] = eps;
        let fp = derivative(loco, &x, damper, &q0);
        x[j] = -eps;
        let fm = derivative(loco, &x, damper, &q0);
        x[j] = 0.0;
        for i in 0..n {
            a[(i, j)] = (fp[i] - fm[i]) / (2.0 * eps);
        }
    }
    a
}

/// Scale of each coordinate for the mode shares: lengths as they are, rotations times a
/// representative lever (roll 1 m, yaw the body half-length; for the wheelsets b0, for motors and
/// hollow shafts their lateral mount / bearing half-spacing). Lateral: y, roll and yaw of the
/// carbody, frames and motors; y and yaw of wheelsets and hollow shafts (whose roll follows the
/// vertical motion of the axle). Only the carbody, frames and wheelsets are counted (the same
/// definition as the 34-DOF model's, so mode kinds compare before/after): the motors and hollow
/// shafts follow their frames and wheelsets in the vehicle modes, and counting their 8 extra
/// bodies' displacements would push carbody modes with some bogie motion into the bogie kind;
/// their own modes are found by [`drive_deflection_ratio`].
fn classify(loco: &Locomotive, vec: &DVector<Complex<f64>>) -> (f64, f64) {
    let p = loco.params();
    let mut lat_cb = 0.0;
    let mut lat_bogie = 0.0;
    let mut other = 0.0;
    let m2 = |i: usize, s: f64| (vec[i] * s).norm_sqr();
    for body in 0..7 {
        let (start, map) = dof_map(body);
        let (yaw_lever, roll_lateral, roll_lever) = match body {
            0 => (0.5 * p.bogie_centre_distance_m, true, 1.0),
            1 | 2 => (0.5 * p.wheelbase_m, true, 1.0),
            3..=6 => (p.half_contact_distance_m, false, p.half_contact_distance_m),
            7..=10 => (p.motor_mount_lateral_half_spacing_m, true, 1.0),
            _ => (
                p.hollow_shaft_bearing_half_spacing_m,
                false,
                p.hollow_shaft_bearing_half_spacing_m,
            ),
        };
        let mut lat = 0.0;
        for (k, &m) in map.iter().enumerate() {
            let i = start + k;
            match m {
                1 => lat += m2(i, 1.0),
                5 => lat += m2(i, yaw_lever),
                3 if roll_lateral => lat += m2(i, roll_lever),
                3 => other += m2(i, roll_lever),
                4 => other += m2(i, yaw_lever),
                _ => other += m2(i, 1.0),
            }
        }
        if body == 0 {
            lat_cb += lat;
        } else {
            lat_bogie += lat;
        }
    }
    let lat = lat_cb + lat_bogie;
    let total = lat + other;
    if total <= 0.0 {
        return (0.0, 0.0);
    }
    (lat / total, if lat > 0.0 { lat_bogie / lat } else { 0.0 })
}

/// Ratio of the deflection across the motor mounts (motor centre vs the frame point at it) and
/// the hollow-shaft bearings (hollow shaft vs the motor point at the axle), lateral and vertical,
/// to the drive bodies' own lateral and vertical displacement (root of the sums of squares).
fn drive_deflection_ratio(loco: &Locomotive, vec: &DVector<Complex<f64>>) -> f64 {
    // (y, z) of body `i` at a point `d` from its centre: y + ψ dx − φ dz, z + φ dy − θ dx.
    let point = |i: usize, d: [f64; 3]| -> (Complex<f64>, Complex<f64>) {
        let (start, map) = dof_map(i);
        let mut c = [Complex::new(0.0, 0.0); 6];
        for (k, &m) in map.iter().enumerate() {
            c[m] = vec[start + k];
        }
        (
            c[1] + c[5] * d[0] - c[3] * d[2],
            c[2] + c[3] * d[1] - c[4] * d[0],
        )
    };
    let (mut rel, mut abs) = (0.0, 0.0);
    for k in 0..4 {
        let (fr, mo, hs) = (1 + k / 2, 7 + k, 11 + k);
        let b = &loco.bodies;
        let at = |from: usize, to: usize| [b[to].x0 - b[from].x0, 0.0, b[to].z0 - b[from].z0];
        let (ym, zm) = point(mo, [0.0; 3]);
        let (yh, zh) = point(hs, [0.0; 3]);
        let (yf, zf) = point(fr, at(fr, mo));
        let (ya, za) = point(mo, at(mo, hs));
        rel += (ym - yf).norm_sqr()
            + (zm - zf).norm_sqr()
            + (yh - ya).norm_sqr()
            + (zh - za).norm_sqr();
        abs += ym.norm_sqr() + zm.norm_sqr() + yh.norm_sqr() + zh.norm_sqr();
    }
    if abs > 0.0 { (rel / abs).sqrt() } else { 0.0 }
}

/// Eigenvector of `a` for eigenvalue `lambda` by inverse iteration.
fn eigenvector(a: &DMatrix<f64>, lambda: Complex<f64>) -> DVector<Complex<f64>> {
    let n = a.nrows();
    let shift = lambda + Complex::new(1e-9 * lambda.norm().max(1.0), 1e-9 * lambda.norm().max(1.0));
    let m = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(a[(i, j)], 0.0)
            - if i == j {
                shift
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let lu = m.lu();
    let mut x = DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.01 * i as f64, 0.3));
    for _ in 0..4 {
        match lu.solve(&x) {
            Some(y) => {
                let norm = y.norm();
                if !(norm.is_finite() && norm > 0.0) {
                    break;
                }
                x = y.unscale(norm);
            }
            None => break,
        }
    }
    x
}

/// Modal analysis of the locomotive (at its static state, its speed and track) with the given
/// linear yaw dampers in all four positions (or none).
pub fn modal_analysis(
    loco: &Locomotive,
    damper: Option<LinearMaxwell>,
) -> Result<ModalAnalysis, ModelError> {
    let a = jacobian(loco, damper);
    if a.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::Build(
            "linearised model has non-finite entries".into(),
        ));
    }
    let ev = a.complex_eigenvalues();
    let eigenvalues: Vec<(f64, f64)> = ev.iter().map(|c| (c.re, c.im)).collect();
    let mut modes = Vec::new();
    for c in ev.iter() {
        if c.im <= 1e-6 {
            continue;
        }
        let vec = eigenvector(&a, *c);
        let (lateral_share, bogie_share) = classify(loco, &vec);
        let drive_deflection_ratio = drive_deflection_ratio(loco, &vec);
        let kind = if drive_deflection_ratio > 0.5 {
            ModeKind::Drive
        } else if lateral_share < 0.5 {
            ModeKind::VerticalLongitudinal
        } else if bogie_share >= 0.5 {
            ModeKind::BogieLateral
        } else {
            ModeKind::CarbodyLateral
        };
        modes.push(Mode {
            eigenvalue_re: c.re,
            eigenvalue_im: c.im,
            frequency_hz: c.im / (2.0 * std::f64::consts::PI),
            damping_ratio: -c.re / c.norm(),
            kind,
            lateral_share,
            bogie_share,
            drive_deflection_ratio,
        });
    }
    modes.sort_by(|a, b| a.damping_ratio.total_cmp(&b.damping_ratio));
    Ok(ModalAnalysis { eigenvalues, modes })
}
