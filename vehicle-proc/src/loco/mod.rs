//! The Bo'-Bo' locomotive (the reference locomotive's data): carbody, two bogie frames, four
//! wheelsets, four traction motors and four hollow shafts as rigid bodies in a track-following
//! frame, with nonlinear wheel–rail contact taken through the `wheelrail` contract
//! ([`ContactGeometry`], [`CreepModel`], [`TrackGeometry`]) and the four yaw dampers as external
//! force elements whose forces come from the damper participants.
//!
//! # Degrees of freedom (78)
//! * **carbody** and **both bogie frames**: 6 each, x, y, z, roll φ, pitch θ, yaw ψ, each relative
//!   to the track frame at the body's own nominal position along the track (small rotations);
//! * **four wheelsets**: 4 each, lateral y, vertical z, roll φ and yaw ψ relative to the track
//!   frame at the wheelset. The wheelset is held on the rails by an elastic normal contact
//!   (see below), so z and φ follow the rigid contact geometry `ContactGeometry::eval(y)` with the
//!   small compliance of the track;
//! * **four traction motors** (frame-mounted, one per wheelset, beside its axle on the side of
//!   the bogie centre): 6 each, x, y, z, φ, θ, ψ. Each hangs in four elastic mounts on its frame
//!   (stiffness and damping in x, y, z per mount);
//! * **four hollow shafts** (around each axle, carrying the large gear): 5 each, x, y, z, roll φ and
//!   yaw ψ (the tilts of the shaft axis); the spin about the axle is not a DOF (the drive
//!   transmits torque only, and traction is not studied). Each is carried in the motor's
//!   gear-unit housing by two stiff bearings and drives its wheelset through an elastic coupling
//!   at both ends (the six-link hollow-shaft drive of the SS8/SS9 family, see
//!   [`LocomotiveParams::motor_mass_kg`]).
//!
//! With the default (ASSUMED) drive masses, 2 300 kg per motor and 500 kg per hollow shaft, the
//! total mass is 69 718 kg (58 518 kg of the reference locomotive's bodies plus 11 200 kg of
//! drives), the static axle load 17.43 t (170.9 kN): every motor and hollow shaft is sprung on the
//! primary suspension, the wheelset (2 434 kg) is the only unsprung mass.
//!
//! Lumped or omitted, and why:
//! * wheelset longitudinal translation and spin perturbation: the wheel angular speed is held at
//!   `V / r_c` (`r_c` = centred rolling radius) and the wheelset longitudinally at its nominal
//!   place. Longitudinal creep damping `2 f11 / V` (≈ 0.35 MN·s/m at 200 km/h) ties both to the
//!   rails with time constants of a few ms, far below the lateral dynamics of interest; their
//!   dynamics matter for traction/braking, which is not studied;
//! * motor rotor spin, hollow-shaft spin and the drive torque path (gear mesh, torsional
//!   stiffness of the coupling): not modelled, the drive transmits no torque at constant speed;
//!   the rotor's gyroscopic moments are neglected like the wheelsets';
//! * the gear-unit's offset to one side of the motor: motors and hollow shafts sit on the
//!   centre line (left/right symmetric);
//! * the 8 axle-box swing arms: replaced by the per-axle-box primary stiffnesses of the reference
//!   locomotive's data;
//! * the 2 traction rods: massless longitudinal springs between frame and carbody;
//! * gyroscopic wheelset terms `I_y Ω φ̇` (< 0.2 kN·m on the TB/T 3352 track) and the
//!   spin-creep moment (f33) are neglected.
//!
//! # Curves
//! Each body's coordinates are relative to the track frame at its own position `s_i = s + x_i`.
//! Between two connected bodies A (upper) and B (lower) the element kinematics use the heading
//! change `Ψ_AB = ∫ κ ds` and the lateral offset `Y_AB = ∫∫ κ` of the design line between them
//! (exact for the design line, from a table built once at construction), and their rates, so
//! the chord effects of the carbody over the bogies and the steady yaw-damper strokes in curves
//! come out exactly. The fictitious forces of the moving, turning frame (`−m V² κ`, gravity with
//! cant, `−I_z V² dκ/ds`) are applied to every body.
//!
//! # Wheel–rail contact
//! Per wheel, the rigid contact geometry at the wheel's displacement relative to its own rail
//! (alignment ± gauge/2) gives rolling radius, contact angle γ, lever arm and the rigid wheelset
//! pose. The normal force is an elastic, unilateral contact along the normal:
//! `N = max(0, k_n δ + c_n δ̇)`, with δ the penetration of the wheelset relative to its rigid pose.
//! `k_n` stands for the track and contact compliance in series ([`ContactParams`]). Creepages
//! (contact plane, spin included) go to the [`CreepModel`]; the forces on the wheel are
//! `N n + F_y t + F_x x̂` with `n_L = (0, −sin γ, cos γ)`, `t_L = (0, cos γ, sin γ)` (mirrored for
//! the right wheel).
//!
//! # Integrator
//! Classical RK4 on internal sub-steps of at most [`LocomotiveParams::max_substep_s`] (0.5 ms:
//! 2 sub-steps per 1 ms coupling step), the damper forces interpolated linearly over the
//! coupling step at every stage. RK4 is explicit (cheap per step, no Jacobian) and its
//! stability region reaches |hλ| = 2.78 on the negative real axis and ≈ 2.8 on the imaginary
//! axis. The stiffest eigenvalues of the linearised model are the wheelset creep modes
//! (real, |λ| ≈ 730 1/s at 43 km/h, scaling with 1/V), the wheelset-on-track vertical/roll
//! modes (|λ| ≈ 300 1/s) and the hollow shafts in their bearings (≈ 110–120 Hz, |λ| ≈ 760 1/s);
//! the spectral radius at 43 km/h, λ 0.70, is 968 1/s: h|λ| ≤ 0.48 at 0.5 ms, so the step is set
//! by accuracy, not
//! stability; `tests::rk4_step_is_inside_the_stability_region` checks it on the linearised
//! model, and the parameter's docs give the measured accuracy. An implicit method would only
//! pay off for much stiffer contact.
//!
//! # Yaw dampers
//! Position index per [`schemas::Position`]: 0 front-left, 1 front-right, 2 rear-left, 3
//! rear-right (front = bogie 1 = leading, left = +y). Each damper runs from its frame end to its
//! carbody end (see [`LocomotiveParams`]); its stroke is the change of the distance between the
//! two end points (exact in the small-rotation kinematics), its velocity the rate of that
//! distance; the force (tension positive) pulls the two end points toward each other along the
//! current damper axis.
//!
//! # Outputs ([`VehicleSignals`])
//! * `distance_m`: track coordinate of the carbody centre (the rear wheelset starts at s = 0,
//!   the carbody centre at [`Locomotive::start_distance_m`]; stop the run at
//!   [`Locomotive::end_distance_m`], when the leading wheelset reaches the end of the track);
//! * carbody floor accelerations at `floor_height_m` above the bogie centres, frame lateral
//!   acceleration at the frame centre: what an accelerometer fixed to the body measures
//!   (lateral: `ÿ + V²κ + g (cant + roll)`, so the uncompensated curving acceleration and the
//!   gravity component of roll are included); vertical: the dynamic part only (no 1 g);
//! * `wheel_vertical_force_n` / `wheel_lateral_force_n`: force of the rail on the wheel, vertical
//!   and lateral (+y, left) in the track frame, index 2k left and 2k+1 right of wheelset k;
//! * `wheelset_lateral_force_n`: lateral force of the suspension on the wheelset (+y): the two
//!   axle boxes plus the two ends of the hollow-shaft coupling (everything but the rails);
//! * displacements and yaw angles relative to the local track frame of each body.
//!
//! # Stand-ins
//! [`creep_linear`] (fixed-coefficient Kalker with saturation), [`flanged_cone`] (coned tread
//! with a flange on knife-edge rails) and [`track_curve`] (piecewise-constant curvature) exist
//! only to validate the model before the real `wheelrail` contact table, creep law and track are
//! used; the model itself only sees the contract traits.

// Test stand-ins (documented as such): until the real `wheelrail` parts are used.
pub mod creep_linear;
/// Shared test fixtures (stand-in contact, a plain Gauss-Seidel loop): for tests and benches only.
/// Always compiled (the binaries do not use it, so it costs them nothing): behind a feature that
/// the tests enabled, `cargo test` rebuilt this crate and every crate above it with the other
/// feature set (85 s of the CI machine's CPU).
pub mod fixture;
pub mod flanged_cone;
pub mod linear;
pub mod params;
#[cfg(test)]
mod tests;
pub mod track_curve;

pub use params::LocomotiveParams;

use crate::wheelrail::{
    ContactGeometry, CreepModel, Creepage, TrackGeometry, TrackPoint, WheelContact,
    WheelsetGeometry,
};
use crate::{ForceInput, ModelError, Vehicle, VehicleSignals};
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Standard gravity, m/s².
pub const GRAVITY_M_PER_S2: f64 = 9.80665;
/// Number of degrees of freedom.
pub const NDOF: usize = 78;
/// Bodies: 0 carbody, 1–2 frames, 3–6 wheelsets, 7–10 traction motors (motor k drives wheelset
/// k), 11–14 hollow shafts (hollow shaft k around wheelset k).
pub(crate) const NBODY: usize = 15;

/// The body whose track frame the element kinematics of body `i` are taken relative to (its
/// suspension's upper body): carbody for the frames, frame for wheelsets and motors, motor for
/// the hollow shafts.
fn parent(i: usize) -> usize {
    match i {
        0..=2 => 0,
        3..=6 => 1 + (i - 3) / 2,
        7..=10 => 1 + (i - 7) / 2,
        _ => 7 + (i - 11),
    }
}

/// Parameters of the elastic normal contact (track and contact compliance along the normal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ContactParams {
    /// Normal stiffness per wheel, N/m. Assumed 100 MN/m: the rail-pad/slab-track vertical
    /// stiffness under one wheel (≈ 100 kN/mm on ballastless track) in series with the linearised
    /// Hertz stiffness (≈ 1 GN/m); it puts the wheelset-on-track mode at ≈ 45 Hz.
    pub normal_stiffness_n_per_m: f64,
    /// Normal damping per wheel, N·s/m. Assumed 50 kN·s/m (track damping, ζ ≈ 0.15 of that mode).
    pub normal_damping_ns_per_m: f64,
}

impl Default for ContactParams {
    fn default() -> Self {
        Self {
            normal_stiffness_n_per_m: 100e6,
            normal_damping_ns_per_m: 50e3,
        }
    }
}

impl Validate for ContactParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(
            path,
            "normal_stiffness_n_per_m",
            self.normal_stiffness_n_per_m,
            1e6,
            1e10,
        )?;
        validate::non_negative(
            path,
            "normal_damping_ns_per_m",
            self.normal_damping_ns_per_m,
        )
    }
}

/// A rigid body's mass properties and nominal centre of mass (x along the vehicle, z above rail).
#[derive(Debug, Clone, Copy)]
struct Body {
    mass: f64,
    inertia: [f64; 3],
    x0: f64,
    z0: f64,
}

/// A linear spring–damper between an upper body `a` and a lower body `b` at one point, with a
/// vertical preload (the static force on `a`, upward) and an optional lateral bump stop.
#[derive(Debug, Clone, Copy)]
struct Element {
    a: usize,
    b: usize,
    /// Lever arms from each body's centre of mass to the point, m.
    da: [f64; 3],
    db: [f64; 3],
    k: [f64; 3],
    c: [f64; 3],
    preload_z: f64,
    /// (clearance, stiffness) of a lateral stop.
    bump: Option<(f64, f64)>,
}

/// A yaw damper: frame end on body `b` (frame), carbody end on body 0.
#[derive(Debug, Clone, Copy)]
struct YawDamper {
    b: usize,
    d_frame: [f64; 3],
    d_carbody: [f64; 3],
    /// End points in vehicle coordinates.
    p_frame: [f64; 3],
    p_carbody: [f64; 3],
    length0: f64,
}

/// Curvature table: piecewise-constant curvature on cells of `ds` with the integrals of the
/// design line, so `Ψ(s) = ∫κ` and `Φ(s) = ∫Ψ` are exact for it.
#[derive(Debug, Clone)]
struct CurveTable {
    s_min: f64,
    ds: f64,
    kappa: Vec<f64>,
    cant: Vec<f64>,
    psi: Vec<f64>,
    phi: Vec<f64>,
    /// No curvature and no cant anywhere (tangent track): every lookup is zero.
    flat: bool,
}

impl CurveTable {
    fn new(track: &dyn TrackGeometry, s_min: f64, s_max: f64, ds: f64) -> Self {
        let n = ((s_max - s_min) / ds).ceil() as usize + 2;
        let len = track.length_m();
        let mut t = CurveTable {
            s_min,
            ds,
            kappa: vec![0.0; n],
            cant: vec![0.0; n],
            psi: vec![0.0; n + 1],
            phi: vec![0.0; n + 1],
            flat: false,
        };
        for i in 0..n {
            let s = s_min + (i as f64 + 0.5) * ds;
            let tp = track.at(s.clamp(0.0, len));
            t.kappa[i] = tp.curvature_1_per_m;
            t.cant[i] = tp.cant_rad;
            t.psi[i + 1] = t.psi[i] + t.kappa[i] * ds;
            t.phi[i + 1] = t.phi[i] + t.psi[i] * ds + 0.5 * t.kappa[i] * ds * ds;
        }
        t.flat = t.kappa.iter().chain(&t.cant).all(|&v| v == 0.0);
        t
    }

    fn cell(&self, s: f64) -> (usize, f64) {
        let u = ((s - self.s_min) / self.ds).max(0.0);
        let i = (u.floor() as usize).min(self.kappa.len() - 1);
        (i, s - (self.s_min + i as f64 * self.ds))
    }

    /// (κ, cant, Ψ, Φ) at s.
    fn at(&self, s: f64) -> (f64, f64, f64, f64) {
        if self.flat {
            return (0.0, 0.0, 0.0, 0.0);
        }
        let (i, r) = self.cell(s);
        let k = self.kappa[i];
        (
            k,
            self.cant[i],
            self.psi[i] + k * r,
            self.phi[i] + self.psi[i] * r + 0.5 * k * r * r,
        )
    }

    /// dκ/ds, smoothed over ±ds (the step of a curvature jump becomes a pulse of the right area).
    fn kappa_rate(&self, s: f64) -> f64 {
        if self.flat {
            return 0.0;
        }
        let (i1, _) = self.cell(s + self.ds);
        let (i0, _) = self.cell(s - self.ds);
        (self.kappa[i1] - self.kappa[i0]) / (2.0 * self.ds)
    }
}

/// Everything one evaluation of the equations of motion produces.
#[derive(Debug, Clone, Copy)]
struct Eval {
    acc: [f64; NDOF],
    stroke: [f64; 4],
    stroke_vel: [f64; 4],
    /// Rail-on-wheel force, vertical and lateral (+y), per wheel (2k left, 2k+1 right).
    wheel_q: [f64; 8],
    wheel_y: [f64; 8],
    /// Lateral force of the axle boxes and the drive coupling on each wheelset (+y).
    h_force: [f64; 4],
}

impl Default for Eval {
    fn default() -> Self {
        Self {
            acc: [0.0; NDOF],
            stroke: [0.0; 4],
            stroke_vel: [0.0; 4],
            wheel_q: [0.0; 8],
            wheel_y: [0.0; 8],
            h_force: [0.0; 4],
        }
    }
}

/// Track-frame effective gravity (gravity minus the frame's centripetal acceleration), m/s²:
/// (lateral, vertical).
fn effective_gravity(v: f64, kappa: f64, cant: f64) -> (f64, f64) {
    let a = v * v * kappa;
    (
        -GRAVITY_M_PER_S2 * cant.sin() - a * cant.cos(),
        -GRAVITY_M_PER_S2 * cant.cos() - a * cant.sin(),
    )
}

/// Displacement of a body point with lever arm `d` for body displacement `q` = (x, y, z, φ, θ, ψ).
#[inline]
fn point_disp(q: &[f64; 6], d: &[f64; 3]) -> [f64; 3] {
    [
        q[0] + q[4] * d[2] - q[5] * d[1],
        q[1] + q[5] * d[0] - q[3] * d[2],
        q[2] + q[3] * d[1] - q[4] * d[0],
    ]
}

#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Adds force `f` at lever arm `d` (rotated with the body's current angles) to a body's
/// generalised forces.
#[inline]
fn apply(gf: &mut [f64; 6], q: &[f64; 6], d: &[f64; 3], f: &[f64; 3]) {
    let rot = point_disp(&[0.0, 0.0, 0.0, q[3], q[4], q[5]], d);
    let dc = [d[0] + rot[0], d[1] + rot[1], d[2] + rot[2]];
    let t = cross(&dc, f);
    for i in 0..3 {
        gf[i] += f[i];
        gf[3 + i] += t[i];
    }
}

/// Rotates a vector given in frame A into frame B, B turned by `psi_ab` relative to A.
#[inline]
fn to_frame_b(f: &[f64; 3], psi_ab: f64) -> [f64; 3] {
    [f[0] + psi_ab * f[1], f[1] - psi_ab * f[0], f[2]]
}

/// Contact kinematics and forces of one wheel.
#[derive(Debug, Clone, Copy, Default)]
struct WheelForce {
    /// Rail-on-wheel force in the track frame (x, y, z).
    f: [f64; 3],
    /// Lever arm of the contact point from the wheelset centre (x, y, z).
    arm: [f64; 3],
}

/// State of one wheelset as seen by the contact.
#[derive(Debug, Clone, Copy)]
pub struct WheelsetState {
    pub y_m: f64,
    pub z_m: f64,
    pub roll_rad: f64,
    pub yaw_rad: f64,
    pub y_rate: f64,
    pub z_rate: f64,
    pub roll_rate: f64,
    pub yaw_rate: f64,
}

/// The wheel–rail forces on one wheelset (shared by [`Locomotive`] and [`FreeWheelset`]).
#[derive(Clone)]
pub struct WheelRail {
    contact: Arc<dyn ContactGeometry>,
    creep: Arc<dyn CreepModel>,
    cp: ContactParams,
    speed: f64,
    /// Rolling radius at the centred position, m.
    r_c: f64,
    half_contact_distance_m: f64,
}

/// Forces of the rail on one wheelset: (left, right) wheel forces.
#[derive(Debug, Clone, Copy, Default)]
struct WheelsetForces {
    left: WheelForce,
    right: WheelForce,
}

impl WheelRail {
    pub fn new(
        contact: Arc<dyn ContactGeometry>,
        creep: Arc<dyn CreepModel>,
        cp: ContactParams,
        speed_m_per_s: f64,
        half_contact_distance_m: f64,
    ) -> Result<Self, ModelError> {
        cp.validate("contact")?;
        validate::in_range("", "speed_m_per_s", speed_m_per_s, 1.0, 150.0)?;
        let g0 = contact.eval(0.0);
        let r_c = 0.5 * (g0.left.rolling_radius_m + g0.right.rolling_radius_m);
        if !(r_c.is_finite() && r_c > 0.1) {
            return Err(ModelError::Build(format!(
                "contact geometry gives a centred rolling radius of {r_c} m"
            )));
        }
        Ok(Self {
            contact,
            creep,
            cp,
            speed: speed_m_per_s,
            r_c,
            half_contact_distance_m,
        })
    }

    /// Static penetration-free offset: the wheelset centre height (relative to the rigid pose)
    /// at which each wheel carries `q_n` vertically on the centred wheelset.
    fn static_sink(&self, q_n: f64) -> f64 {
        let g0 = self.contact.eval(0.0);
        let c = &g0.left;
        let (sg, cg) = c.contact_angle_rad.sin_cos();
        // The centred rolling wheel has spin creepage −sin γ / r_c (left wheel): its lateral creep
        // force has a vertical component, so solve Q = N cos γ + F_y(N) sin γ by fixed point.
        let creepage = Creepage {
            longitudinal: 0.0,
            lateral: 0.0,
            spin_1_per_m: -sg / self.r_c,
        };
        let mut n = q_n / cg;
        for _ in 0..50 {
            let n13 = n.cbrt();
            let fy = self
                .creep
                .forces(
                    n,
                    c.hertz_a_per_n13_m * n13,
                    c.hertz_b_per_n13_m * n13,
                    &creepage,
                )
                .lateral_n;
            n = (q_n - fy * sg) / cg;
        }
        -n / (self.cp.normal_stiffness_n_per_m * cg)
    }

    /// Wheel–rail forces on a wheelset with state `w` at a track point `tp` with design
    /// curvature `kappa`.
    fn forces(&self, w: &WheelsetState, tp: &TrackPoint, kappa: f64) -> WheelsetForces {
        let v = self.speed;
        let yl = w.y_m - (tp.alignment_m + 0.5 * tp.gauge_m);
        let yr = w.y_m - (tp.alignment_m - 0.5 * tp.gauge_m);
        let dyl = w.y_rate - v * (tp.alignment_slope + 0.5 * tp.gauge_slope);
        let dyr = w.y_rate - v * (tp.alignment_slope - 0.5 * tp.gauge_slope);
        const EPS: f64 = 1e-6;
        let gl = self.contact.eval(yl);
        let gl2 = self.contact.eval(yl + EPS);
        let (gr, gr2) = if yr == yl {
            (gl, gl2)
        } else {
            (self.contact.eval(yr), self.contact.eval(yr + EPS))
        };
        let roll_track = tp.cross_level_m / (2.0 * self.half_contact_distance_m);
        let roll_track_rate = v * tp.cross_level_slope / (2.0 * self.half_contact_distance_m);
        let yaw_abs_rate = w.yaw_rate + v * kappa;
        let wheel = |g: &WheelsetGeometry,
                     g2: &WheelsetGeometry,
                     c: &WheelContact,
                     y_rel: f64,
                     dy_rel: f64,
                     left: bool|
         -> WheelForce {
            let sign = if left { 1.0 } else { -1.0 };
            // Lever arm (positive outward) and rigid pose.
            let b = sign * (c.contact_y_m - y_rel);
            let z_r = tp.vertical_m + g.centre_rise_m;
            let phi_r = roll_track + g.roll_rad;
            let z_r_rate =
                v * tp.vertical_slope + (g2.centre_rise_m - g.centre_rise_m) / EPS * dy_rel;
            let phi_r_rate = roll_track_rate + (g2.roll_rad - g.roll_rad) / EPS * dy_rel;
            let gap = (w.z_m - z_r) + sign * b * (w.roll_rad - phi_r);
            let gap_rate = (w.z_rate - z_r_rate) + sign * b * (w.roll_rate - phi_r_rate);
            let (sg, cg) = c.contact_angle_rad.sin_cos();
            let delta = -gap * cg;
            let n = if delta > 0.0 {
                (self.cp.normal_stiffness_n_per_m * delta
                    - self.cp.normal_damping_ns_per_m * gap_rate * cg)
                    .max(0.0)
            } else {
                0.0
            };
            let r = c.rolling_radius_m;
            let mut f = [0.0, -sign * n * sg, n * cg];
            if n > 0.0 {
                let slip_y = w.y_rate + r * w.roll_rate - v * w.yaw_rad;
                let creepage = Creepage {
                    longitudinal: 1.0 - r / self.r_c - sign * b * yaw_abs_rate / v,
                    lateral: slip_y / (v * cg),
                    spin_1_per_m: yaw_abs_rate * cg / v - sign * sg / self.r_c,
                };
                let n13 = n.cbrt();
                let cf = self.creep.forces(
                    n,
                    c.hertz_a_per_n13_m * n13,
                    c.hertz_b_per_n13_m * n13,
                    &creepage,
                );
                // t = (0, cos γ, ±sin γ)
                f[0] = cf.longitudinal_n;
                f[1] += cf.lateral_n * cg;
                f[2] += sign * cf.lateral_n * sg;
            }
            WheelForce {
                f,
                arm: [0.0, sign * b, -r],
            }
        };
        WheelsetForces {
            left: wheel(&gl, &gl2, &gl.left, yl, dyl, true),
            right: wheel(&gr, &gr2, &gr.right, yr, dyr, false),
        }
    }
}

/// The Bo'-Bo' locomotive (see the module docs).
#[derive(Clone)]
pub struct Locomotive {
    p: LocomotiveParams,
    wr: WheelRail,
    track: Arc<dyn TrackGeometry>,
    table: CurveTable,
    bodies: [Body; NBODY],
    elements: Vec<Element>,
    yaw_dampers: [YawDamper; 4],
    speed: f64,
    /// Track coordinate of the carbody centre at t = 0, m.
    s_start: f64,
    t_s: f64,
    q: [f64; NDOF],
    v: [f64; NDOF],
    q_init: [f64; NDOF],
    /// State `initialize` starts from: the static state plus any disturbance.
    q_start: [f64; NDOF],
    last: Eval,
}

/// Index of the first DOF of body `i` and its DOF map onto (x, y, z, φ, θ, ψ).
#[inline(always)]
pub(crate) fn dof_map(i: usize) -> (usize, &'static [usize]) {
    match i {
        0 => (0, &[0, 1, 2, 3, 4, 5]),
        1 => (6, &[0, 1, 2, 3, 4, 5]),
        2 => (12, &[0, 1, 2, 3, 4, 5]),
        3..=6 => (18 + 4 * (i - 3), &[1, 2, 3, 5]),
        7..=10 => (34 + 6 * (i - 7), &[0, 1, 2, 3, 4, 5]),
        h => (58 + 5 * (h - 11), &[0, 1, 2, 3, 5]),
    }
}

impl Locomotive {
    /// Builds the locomotive running at constant `speed_m_per_s` over `track`, with the wheel–rail
    /// contact and creep law given. The normal-contact compliance takes its defaults
    /// ([`ContactParams`]); use [`Locomotive::with_contact_params`] to change it.
    pub fn new(
        params: LocomotiveParams,
        contact: Arc<dyn ContactGeometry>,
        creep: Arc<dyn CreepModel>,
        track: Arc<dyn TrackGeometry>,
        speed_m_per_s: f64,
    ) -> Result<Self, ModelError> {
        Self::with_contact_params(
            params,
            ContactParams::default(),
            contact,
            creep,
            track,
            speed_m_per_s,
        )
    }

    pub fn with_contact_params(
        p: LocomotiveParams,
        cp: ContactParams,
        contact: Arc<dyn ContactGeometry>,
        creep: Arc<dyn CreepModel>,
        track: Arc<dyn TrackGeometry>,
        speed_m_per_s: f64,
    ) -> Result<Self, ModelError> {
        p.validate("vehicle")?;
        let wr = WheelRail::new(contact, creep, cp, speed_m_per_s, p.half_contact_distance_m)?;
        let len = track.length_m();
        if !(len.is_finite() && len > 0.0) {
            return Err(ModelError::Build(format!(
                "track length {len} m: must be > 0"
            )));
        }
        let xb = 0.5 * p.bogie_centre_distance_m;
        let a = 0.5 * p.wheelbase_m;
        let r0 = p.wheel_radius_m;
        let cb = Body {
            mass: p.carbody_mass_kg,
            inertia: p.carbody_inertia_kg_m2,
            x0: 0.0,
            z0: p.carbody_cm_height_m,
        };
        let fr = |x0| Body {
            mass: p.frame_mass_kg,
            inertia: p.frame_inertia_kg_m2,
            x0,
            z0: p.frame_cm_height_m,
        };
        let ws = |x0| Body {
            mass: p.wheelset_mass_kg,
            inertia: p.wheelset_inertia_kg_m2,
            x0,
            z0: r0,
        };
        let x_ws = [xb + a, xb - a, -xb + a, -xb - a];
        // Motor k beside axle k on the side toward its bogie centre; hollow shaft k on axle k.
        let toward_centre = |k: usize| if k.is_multiple_of(2) { -1.0 } else { 1.0 };
        let mo = |k: usize| Body {
            mass: p.motor_mass_kg,
            inertia: p.motor_inertia_kg_m2,
            x0: x_ws[k] + toward_centre(k) * p.motor_axle_distance_m,
            z0: p.motor_cm_height_m,
        };
        let hs = |k: usize| Body {
            mass: p.hollow_shaft_mass_kg,
            inertia: p.hollow_shaft_inertia_kg_m2,
            x0: x_ws[k],
            z0: r0,
        };
        let bodies = [
            cb,
            fr(xb),
            fr(-xb),
            ws(x_ws[0]),
            ws(x_ws[1]),
            ws(x_ws[2]),
            ws(x_ws[3]),
            mo(0),
            mo(1),
            mo(2),
            mo(3),
            hs(0),
            hs(1),
            hs(2),
            hs(3),
        ];
        let arm = |i: usize, pt: [f64; 3]| [pt[0] - bodies[i].x0, pt[1], pt[2] - bodies[i].z0];
        let g = GRAVITY_M_PER_S2;
        let mut elements = Vec::new();
        let n_sec = p.secondary_springs_per_side as usize;
        let sec_preload = p.carbody_mass_kg * g / (4.0 * n_sec as f64);
        let prim_preload = p.sprung_mass_kg() * g / 8.0;
        for j in 0..2 {
            let fb = 1 + j;
            let xbj = bodies[fb].x0;
            for side in [1.0, -1.0] {
                for i in 0..n_sec {
                    let off = if n_sec == 1 {
                        0.0
                    } else {
                        p.secondary_spring_longitudinal_half_spacing_m
                            * (2.0 * i as f64 / (n_sec - 1) as f64 - 1.0)
                    };
                    let pt = [
                        xbj + off,
                        side * p.secondary_spring_half_spacing_m,
                        p.secondary_height_m,
                    ];
                    elements.push(Element {
                        a: 0,
                        b: fb,
                        da: arm(0, pt),
                        db: arm(fb, pt),
                        k: p.secondary_stiffness_n_per_m,
                        c: [
                            0.0,
                            0.0,
                            p.secondary_vertical_damping_ns_per_m / n_sec as f64,
                        ],
                        preload_z: sec_preload,
                        bump: None,
                    });
                }
            }
            // Lateral dampers and bump stop at the bogie centre, traction rod low.
            let pt = [xbj, 0.0, p.secondary_height_m];
            elements.push(Element {
                a: 0,
                b: fb,
                da: arm(0, pt),
                db: arm(fb, pt),
                k: [0.0; 3],
                c: [
                    0.0,
                    p.secondary_lateral_dampers_per_bogie as f64
                        * p.secondary_lateral_damping_ns_per_m,
                    0.0,
                ],
                preload_z: 0.0,
                bump: Some((p.bump_stop_clearance_m, p.bump_stop_stiffness_n_per_m)),
            });
            let pt = [xbj, 0.0, p.traction_rod_height_m];
            elements.push(Element {
                a: 0,
                b: fb,
                da: arm(0, pt),
                db: arm(fb, pt),
                k: [p.traction_rod_stiffness_n_per_m, 0.0, 0.0],
                c: [0.0; 3],
                preload_z: 0.0,
                bump: None,
            });
            // Primary suspension.
            for w in [3 + 2 * j, 4 + 2 * j] {
                for side in [1.0, -1.0] {
                    let pt = [bodies[w].x0, side * p.primary_spring_half_spacing_m, r0];
                    elements.push(Element {
                        a: fb,
                        b: w,
                        da: arm(fb, pt),
                        db: arm(w, pt),
                        k: p.primary_stiffness_n_per_m,
                        c: [0.0, 0.0, p.primary_vertical_damping_ns_per_m],
                        preload_z: prim_preload,
                        bump: None,
                    });
                }
            }
        }
        // Drives: motor mounts (frame → motor), hollow-shaft bearings (motor → hollow shaft) and
        // the elastic coupling (hollow shaft → wheelset). The mount preloads carry motor and
        // hollow shaft with zero moment about the motor's centre of mass (the hollow shaft hangs
        // at the axle, `motor_axle_distance_m` from it), the bearings carry the hollow shaft, the
        // coupling carries nothing statically.
        let (m_m, m_h) = (p.motor_mass_kg, p.hollow_shaft_mass_kg);
        let (lx, ly) = (
            p.motor_mount_longitudinal_half_spacing_m,
            p.motor_mount_lateral_half_spacing_m,
        );
        let near_pair = 0.5 * ((m_m + m_h) * g + m_h * g * p.motor_axle_distance_m / lx);
        let far_pair = (m_m + m_h) * g - near_pair;
        for (k, &x_axle) in x_ws.iter().enumerate() {
            let (fb, w, mo, hs) = (1 + k / 2, 3 + k, 7 + k, 11 + k);
            let xm = bodies[mo].x0;
            let to_axle = -toward_centre(k);
            for off in [1.0, -1.0] {
                // Negative: the frame carries the motor, the static force on the frame is downward.
                let preload = -0.5 * if off == to_axle { near_pair } else { far_pair };
                for side in [1.0, -1.0] {
                    let pt = [xm + off * lx, side * ly, p.motor_cm_height_m];
                    elements.push(Element {
                        a: fb,
                        b: mo,
                        da: arm(fb, pt),
                        db: arm(mo, pt),
                        k: p.motor_mount_stiffness_n_per_m,
                        c: p.motor_mount_damping_ns_per_m,
                        preload_z: preload,
                        bump: None,
                    });
                }
            }
            for side in [1.0, -1.0] {
                let pt = [x_axle, side * p.hollow_shaft_bearing_half_spacing_m, r0];
                elements.push(Element {
                    a: mo,
                    b: hs,
                    da: arm(mo, pt),
                    db: arm(hs, pt),
                    k: p.hollow_shaft_bearing_stiffness_n_per_m,
                    c: [p.hollow_shaft_bearing_damping_ns_per_m; 3],
                    preload_z: -0.5 * m_h * g,
                    bump: None,
                });
                let pt = [x_axle, side * p.coupling_half_spacing_m, r0];
                elements.push(Element {
                    a: hs,
                    b: w,
                    da: arm(hs, pt),
                    db: arm(w, pt),
                    k: p.coupling_stiffness_n_per_m,
                    c: [p.coupling_damping_ns_per_m; 3],
                    preload_z: 0.0,
                    bump: None,
                });
            }
        }
        let yaw_dampers: [YawDamper; 4] = std::array::from_fn(|pos| {
            let j = pos / 2;
            let fb = 1 + j;
            let side = if pos % 2 == 0 { 1.0 } else { -1.0 };
            let outward = if j == 0 { 1.0 } else { -1.0 };
            let xbj = bodies[fb].x0;
            let pf = [
                xbj + outward * p.yaw_damper_frame_end_x_m,
                side * p.yaw_damper_half_spacing_m,
                p.yaw_damper_height_m,
            ];
            let pc = [
                xbj + outward * p.yaw_damper_carbody_end_x_m,
                side * p.yaw_damper_half_spacing_m,
                p.yaw_damper_height_m,
            ];
            let l0 = ((pc[0] - pf[0]).powi(2) + (pc[1] - pf[1]).powi(2) + (pc[2] - pf[2]).powi(2))
                .sqrt();
            YawDamper {
                b: fb,
                d_frame: arm(fb, pf),
                d_carbody: arm(0, pc),
                p_frame: pf,
                p_carbody: pc,
                length0: l0,
            }
        });
        let half_len = xb + a;
        let s_start = half_len;
        let table = CurveTable::new(track.as_ref(), -half_len - 5.0, len + half_len + 5.0, 0.05);
        let mut loco = Self {
            p,
            wr,
            track,
            table,
            bodies,
            elements,
            yaw_dampers,
            speed: speed_m_per_s,
            s_start,
            t_s: 0.0,
            q: [0.0; NDOF],
            v: [0.0; NDOF],
            q_init: [0.0; NDOF],
            q_start: [0.0; NDOF],
            last: Eval::default(),
        };
        // Static state: every body sunk by the static contact compliance (the suspension
        // preloads balance gravity at zero relative deflection).
        let q_wheel = p.total_mass_kg() * g / 8.0;
        let sink = loco.wr.static_sink(q_wheel);
        let mut q0 = [0.0; NDOF];
        for i in 0..NBODY {
            let (start, map) = dof_map(i);
            let zi = map.iter().position(|&m| m == 2).unwrap_or(0);
            q0[start + zi] = sink;
        }
        loco.q_init = q0;
        loco.q_start = q0;
        loco.q = q0;
        Ok(loco)
    }

    pub fn params(&self) -> &LocomotiveParams {
        &self.p
    }

    /// Track coordinate of the carbody centre at t = 0 (the rear wheelset stands at s = 0), m.
    pub fn start_distance_m(&self) -> f64 {
        self.s_start
    }

    /// Track coordinate of the carbody centre at which the leading wheelset reaches the end of
    /// the track, m (a run should stop there).
    pub fn end_distance_m(&self) -> f64 {
        self.track.length_m() - (self.bodies[3].x0)
    }

    /// Simulated time, s.
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// Speed, m/s.
    pub fn speed_m_per_s(&self) -> f64 {
        self.speed
    }

    /// Adds a lateral displacement and yaw to wheelset `k` (0..4) of the initial state (and of
    /// the current state), for run-down tests; [`Vehicle::initialize`] starts from it.
    pub fn disturb_wheelset(&mut self, k: usize, lateral_m: f64, yaw_rad: f64) {
        if k < 4 {
            let (start, _) = dof_map(3 + k);
            for q in [&mut self.q, &mut self.q_start] {
                q[start] += lateral_m;
                q[start + 3] += yaw_rad;
            }
        }
    }

    /// Generalised coordinates and velocities (layout: carbody x y z φ θ ψ, frame 1, frame 2,
    /// then per wheelset y z φ ψ (18..34), per motor x y z φ θ ψ (34..58), per hollow shaft
    /// x y z φ ψ (58..78)).
    pub fn state(&self) -> ([f64; NDOF], [f64; NDOF]) {
        (self.q, self.v)
    }

    pub fn set_state(&mut self, q: [f64; NDOF], v: [f64; NDOF]) {
        self.q = q;
        self.v = v;
    }

    /// Static (initial) coordinates.
    pub fn static_state(&self) -> [f64; NDOF] {
        self.q_init
    }

    /// Body `i`'s (x, y, z, φ, θ, ψ) vector of the generalised coordinates `x` (0 where the body
    /// has no such DOF). Always inlined: with a constant `i` the gather folds to constant moves.
    #[inline(always)]
    fn body_vec(x: &[f64; NDOF], i: usize) -> [f64; 6] {
        let (start, map) = dof_map(i);
        let mut out = [0.0; 6];
        for (k, &m) in map.iter().enumerate() {
            out[m] = x[start + k];
        }
        out
    }

    /// Every body's [`Self::body_vec`], written out body by body so that each gather is a
    /// constant copy. (Built with `array::from_fn`, whether the compiler unrolled the 15 gathers
    /// depended on how it happened to split the crate into codegen units: one split cost `eval`
    /// 8 % more instructions, BENCHMARKS.md.)
    #[inline(always)]
    fn body_vecs(x: &[f64; NDOF]) -> [[f64; 6]; NBODY] {
        const _: () = assert!(NBODY == 15, "body_vecs lists the bodies one by one");
        [
            Self::body_vec(x, 0),
            Self::body_vec(x, 1),
            Self::body_vec(x, 2),
            Self::body_vec(x, 3),
            Self::body_vec(x, 4),
            Self::body_vec(x, 5),
            Self::body_vec(x, 6),
            Self::body_vec(x, 7),
            Self::body_vec(x, 8),
            Self::body_vec(x, 9),
            Self::body_vec(x, 10),
            Self::body_vec(x, 11),
            Self::body_vec(x, 12),
            Self::body_vec(x, 13),
            Self::body_vec(x, 14),
        ]
    }

    /// Heading change and lateral offset of the design line at `s_b` seen from the track frame
    /// at `s_a`, and their time rates.
    fn pair_offsets(&self, s_a: f64, s_b: f64) -> (f64, f64, f64, f64) {
        if self.table.flat {
            return (0.0, 0.0, 0.0, 0.0);
        }
        let (ka, _, psi_a, phi_a) = self.table.at(s_a);
        let (kb, _, psi_b, phi_b) = self.table.at(s_b);
        let psi_ab = psi_b - psi_a;
        let y_ab = phi_b - phi_a - psi_a * (s_b - s_a);
        let v = self.speed;
        (
            psi_ab,
            y_ab,
            v * (kb - ka),
            v * (psi_b - psi_a - ka * (s_b - s_a)),
        )
    }

    /// The equations of motion at carbody track coordinate `s`.
    /// The damper forces are `forces` at fraction `frac` of the coupling step, each evaluated at
    /// the damper's stroke and velocity in this state ([`ForceInput::applied`]).
    fn eval(
        &self,
        s: f64,
        q: &[f64; NDOF],
        v: &[f64; NDOF],
        forces: &ForceInput,
        frac: f64,
        out: &mut Eval,
    ) {
        let bq = Self::body_vecs(q);
        let bv = Self::body_vecs(v);
        let mut gf = [[0.0f64; 6]; NBODY];
        // Pair offsets of each body relative to its parent: carbody–frame j (1, 2),
        // frame–wheelset (3..6), frame–motor (7..10), motor–hollow shaft (11..14).
        let mut pair = [(0.0, 0.0, 0.0, 0.0); NBODY];
        for (i, slot) in pair.iter_mut().enumerate().skip(1) {
            *slot = self.pair_offsets(s + self.bodies[parent(i)].x0, s + self.bodies[i].x0);
        }
        for e in &self.elements {
            let (psi_ab, y_ab, dpsi_ab, dy_ab) = if parent(e.b) == e.a {
                pair[e.b]
            } else {
                self.pair_offsets(s + self.bodies[e.a].x0, s + self.bodies[e.b].x0)
            };
            let mut qb = bq[e.b];
            qb[1] += y_ab;
            qb[5] += psi_ab;
            let mut vb = bv[e.b];
            vb[1] += dy_ab;
            vb[5] += dpsi_ab;
            let ua = point_disp(&bq[e.a], &e.da);
            let ub = point_disp(&qb, &e.db);
            let va = point_disp(&bv[e.a], &e.da);
            let vbp = point_disp(&vb, &e.db);
            let mut f = [0.0; 3];
            for i in 0..3 {
                f[i] = e.k[i] * (ub[i] - ua[i]) + e.c[i] * (vbp[i] - va[i]);
            }
            f[2] += e.preload_z;
            if let Some((clear, k)) = e.bump {
                let dy = ub[1] - ua[1];
                if dy.abs() > clear {
                    f[1] += k * (dy - clear * dy.signum());
                }
            }
            apply(&mut gf[e.a], &bq[e.a], &e.da, &f);
            let fb = to_frame_b(&[-f[0], -f[1], -f[2]], psi_ab);
            apply(&mut gf[e.b], &bq[e.b], &e.db, &fb);
        }
        // Yaw dampers.
        for (pos, d) in self.yaw_dampers.iter().enumerate() {
            let (psi_ab, y_ab, dpsi_ab, dy_ab) = pair[d.b];
            let mut qb = bq[d.b];
            qb[1] += y_ab;
            qb[5] += psi_ab;
            let mut vb = bv[d.b];
            vb[1] += dy_ab;
            vb[5] += dpsi_ab;
            let uc = point_disp(&bq[0], &d.d_carbody);
            let uf = point_disp(&qb, &d.d_frame);
            let vc = point_disp(&bv[0], &d.d_carbody);
            let vf = point_disp(&vb, &d.d_frame);
            let r: [f64; 3] =
                std::array::from_fn(|i| (d.p_carbody[i] + uc[i]) - (d.p_frame[i] + uf[i]));
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            let e = [r[0] / len, r[1] / len, r[2] / len];
            out.stroke[pos] = len - d.length0;
            out.stroke_vel[pos] =
                e[0] * (vc[0] - vf[0]) + e[1] * (vc[1] - vf[1]) + e[2] * (vc[2] - vf[2]);
            let fm = forces.applied(pos, frac, out.stroke[pos], out.stroke_vel[pos]);
            let on_frame = [fm * e[0], fm * e[1], fm * e[2]];
            apply(
                &mut gf[d.b],
                &bq[d.b],
                &d.d_frame,
                &to_frame_b(&on_frame, psi_ab),
            );
            apply(
                &mut gf[0],
                &bq[0],
                &d.d_carbody,
                &[-on_frame[0], -on_frame[1], -on_frame[2]],
            );
        }
        // Primary lateral force on each wheelset (before contact forces are added).
        for k in 0..4 {
            out.h_force[k] = gf[3 + k][1];
        }
        // Wheel–rail contact.
        let len = self.track.length_m();
        for k in 0..4 {
            let i = 3 + k;
            let sw = s + self.bodies[i].x0;
            let tp = self.track.at(sw.clamp(0.0, len));
            let (kappa, _, _, _) = self.table.at(sw);
            let w = WheelsetState {
                y_m: bq[i][1],
                z_m: bq[i][2],
                roll_rad: bq[i][3],
                yaw_rad: bq[i][5],
                y_rate: bv[i][1],
                z_rate: bv[i][2],
                roll_rate: bv[i][3],
                yaw_rate: bv[i][5],
            };
            let wf = self.wr.forces(&w, &tp, kappa);
            for (side, c) in [wf.left, wf.right].iter().enumerate() {
                let t = cross(&c.arm, &c.f);
                for j in 0..3 {
                    gf[i][j] += c.f[j];
                    gf[i][3 + j] += t[j];
                }
                out.wheel_q[2 * k + side] = c.f[2];
                out.wheel_y[2 * k + side] = c.f[1];
            }
        }
        // Gravity, fictitious forces, accelerations.
        let vv = self.speed * self.speed;
        for (i, (b, g)) in self.bodies.iter().zip(gf.iter_mut()).enumerate() {
            let si = s + b.x0;
            let (kappa, cant, _, _) = self.table.at(si);
            let (gy, gz) = effective_gravity(self.speed, kappa, cant);
            g[1] += b.mass * gy;
            g[2] += b.mass * gz;
            g[5] -= b.inertia[2] * vv * self.table.kappa_rate(si);
            let (start, map) = dof_map(i);
            for (kk, &m) in map.iter().enumerate() {
                let inertia = if m < 3 { b.mass } else { b.inertia[m - 3] };
                out.acc[start + kk] = g[m] / inertia;
            }
        }
    }

    fn signals_from(&self, s: f64, e: &Eval) -> VehicleSignals {
        let mut out = VehicleSignals {
            damper_stroke_m: e.stroke,
            damper_velocity_m_per_s: e.stroke_vel,
            distance_m: s,
            speed_m_per_s: self.speed,
            ..Default::default()
        };
        let g = GRAVITY_M_PER_S2;
        let vv = self.speed * self.speed;
        let cq = Self::body_vec(&self.q, 0);
        let ca = Self::body_vec(&e.acc, 0);
        for j in 0..2 {
            let dx = self.bodies[1 + j].x0;
            let dz = self.p.floor_height_m - self.bodies[0].z0;
            let (kappa, cant, _, _) = self.table.at(s + dx);
            let a_lat = ca[1] + ca[5] * dx - ca[3] * dz;
            out.carbody_lateral_accel_m_per_s2[j] = a_lat + vv * kappa + g * (cant + cq[3]);
            out.carbody_vertical_accel_m_per_s2[j] = ca[2] - ca[4] * dx;
            let fq = Self::body_vec(&self.q, 1 + j);
            let fa = Self::body_vec(&e.acc, 1 + j);
            let (kf, cf, _, _) = self.table.at(s + dx);
            out.frame_lateral_accel_m_per_s2[j] = fa[1] + vv * kf + g * (cf + fq[3]);
            out.frame_lateral_m[j] = fq[1];
            out.frame_yaw_rad[j] = fq[5];
        }
        out.carbody_lateral_m = cq[1];
        out.carbody_yaw_rad = cq[5];
        for k in 0..4 {
            let w = Self::body_vec(&self.q, 3 + k);
            out.wheelset_lateral_m[k] = w[1];
            out.wheelset_yaw_rad[k] = w[5];
        }
        out.wheelset_lateral_force_n = e.h_force;
        out.wheel_vertical_force_n = e.wheel_q;
        out.wheel_lateral_force_n = e.wheel_y;
        out
    }

    fn s_at(&self, t: f64) -> f64 {
        self.s_start + self.speed * t
    }

    /// Accelerations and damper kinematics at a given state (for the linearisation).
    fn rhs(&self, t: f64, q: &[f64; NDOF], v: &[f64; NDOF], f: &[f64; 4]) -> Eval {
        let mut e = Eval::default();
        self.eval(self.s_at(t), q, v, &ForceInput::held(*f), 0.0, &mut e);
        e
    }
}

impl Vehicle for Locomotive {
    fn implementation(&self) -> &str {
        "locomotive"
    }

    fn initialize(&mut self) -> VehicleSignals {
        self.t_s = 0.0;
        self.q = self.q_start;
        self.v = [0.0; NDOF];
        let e = self.rhs(0.0, &self.q, &self.v, &[0.0; 4]);
        self.last = e;
        self.signals_from(self.s_at(0.0), &e)
    }

    fn step(&mut self, forces: &ForceInput, dt_s: f64) -> VehicleSignals {
        let n = (dt_s / self.p.max_substep_s).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        let t0 = self.t_s;
        let (mut q, mut v) = (self.q, self.v);
        let mut e = Eval::default();
        let add = |x: &[f64; NDOF], dx: &[f64; NDOF], c: f64| -> [f64; NDOF] {
            std::array::from_fn(|i| x[i] + c * dx[i])
        };
        for i in 0..n {
            let ta = t0 + i as f64 * h;
            let (fa, fm, fb) = (
                i as f64 / n as f64,
                (i as f64 + 0.5) / n as f64,
                (i as f64 + 1.0) / n as f64,
            );
            self.eval(self.s_at(ta), &q, &v, forces, fa, &mut e);
            let (k1q, k1v) = (v, e.acc);
            let (q2, v2) = (add(&q, &k1q, 0.5 * h), add(&v, &k1v, 0.5 * h));
            self.eval(self.s_at(ta + 0.5 * h), &q2, &v2, forces, fm, &mut e);
            let (k2q, k2v) = (v2, e.acc);
            let (q3, v3) = (add(&q, &k2q, 0.5 * h), add(&v, &k2v, 0.5 * h));
            self.eval(self.s_at(ta + 0.5 * h), &q3, &v3, forces, fm, &mut e);
            let (k3q, k3v) = (v3, e.acc);
            let (q4, v4) = (add(&q, &k3q, h), add(&v, &k3v, h));
            self.eval(self.s_at(ta + h), &q4, &v4, forces, fb, &mut e);
            let (k4q, k4v) = (v4, e.acc);
            for j in 0..NDOF {
                q[j] += h / 6.0 * (k1q[j] + 2.0 * k2q[j] + 2.0 * k3q[j] + k4q[j]);
                v[j] += h / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
            }
        }
        self.q = q;
        self.v = v;
        self.t_s = t0 + dt_s;
        let s = self.s_at(self.t_s);
        self.eval(s, &self.q, &self.v, forces, 1.0, &mut e);
        self.last = e;
        self.signals_from(s, &e)
    }
}

/// A single free wheelset (no suspension) on the same contact code as the locomotive: the
/// reference case of Klingel's kinematic oscillation. DOFs y, z, φ, ψ as for the locomotive's
/// wheelsets; integrated with the same RK4.
#[derive(Clone)]
pub struct FreeWheelset {
    wr: WheelRail,
    mass_kg: f64,
    inertia_kg_m2: [f64; 3],
    /// (y, z, φ, ψ) and rates.
    pub q: [f64; 4],
    pub v: [f64; 4],
    /// Distance travelled, m.
    pub s_m: f64,
    load_n: f64,
}

impl FreeWheelset {
    /// A wheelset of the locomotive's mass and inertia carrying its static axle load
    /// (`axle_load_n`, applied as a constant vertical force at the centre) on `contact`.
    pub fn new(
        p: &LocomotiveParams,
        contact: Arc<dyn ContactGeometry>,
        creep: Arc<dyn CreepModel>,
        speed_m_per_s: f64,
        axle_load_n: f64,
    ) -> Result<Self, ModelError> {
        p.validate("vehicle")?;
        validate::positive("", "axle_load_n", axle_load_n)?;
        let wr = WheelRail::new(
            contact,
            creep,
            ContactParams::default(),
            speed_m_per_s,
            p.half_contact_distance_m,
        )?;
        let sink = wr.static_sink(0.5 * axle_load_n);
        Ok(Self {
            wr,
            mass_kg: p.wheelset_mass_kg,
            inertia_kg_m2: p.wheelset_inertia_kg_m2,
            q: [0.0, sink, 0.0, 0.0],
            v: [0.0; 4],
            s_m: 0.0,
            load_n: axle_load_n - p.wheelset_mass_kg * GRAVITY_M_PER_S2,
        })
    }

    fn acc(&self, q: &[f64; 4], v: &[f64; 4]) -> [f64; 4] {
        let w = WheelsetState {
            y_m: q[0],
            z_m: q[1],
            roll_rad: q[2],
            yaw_rad: q[3],
            y_rate: v[0],
            z_rate: v[1],
            roll_rate: v[2],
            yaw_rate: v[3],
        };
        let f = self.wr.forces(&w, &TrackPoint::default(), 0.0);
        let mut gf = [0.0; 6];
        for c in [f.left, f.right] {
            let t = cross(&c.arm, &c.f);
            for j in 0..3 {
                gf[j] += c.f[j];
                gf[3 + j] += t[j];
            }
        }
        gf[2] -= self.mass_kg * GRAVITY_M_PER_S2 + self.load_n;
        [
            gf[1] / self.mass_kg,
            gf[2] / self.mass_kg,
            gf[3] / self.inertia_kg_m2[0],
            gf[5] / self.inertia_kg_m2[2],
        ]
    }

    /// Advances by `dt_s` with RK4.
    pub fn step(&mut self, dt_s: f64) {
        let h = dt_s;
        let (q, v) = (self.q, self.v);
        let add = |x: &[f64; 4], dx: &[f64; 4], c: f64| -> [f64; 4] {
            std::array::from_fn(|i| x[i] + c * dx[i])
        };
        let k1v = self.acc(&q, &v);
        let (q2, v2) = (add(&q, &v, 0.5 * h), add(&v, &k1v, 0.5 * h));
        let k2v = self.acc(&q2, &v2);
        let (q3, v3) = (add(&q, &v2, 0.5 * h), add(&v, &k2v, 0.5 * h));
        let k3v = self.acc(&q3, &v3);
        let (q4, v4) = (add(&q, &v3, h), add(&v, &k3v, h));
        let k4v = self.acc(&q4, &v4);
        for j in 0..4 {
            self.q[j] += h / 6.0 * (v[j] + 2.0 * v2[j] + 2.0 * v3[j] + v4[j]);
            self.v[j] += h / 6.0 * (k1v[j] + 2.0 * k2v[j] + 2.0 * k3v[j] + k4v[j]);
        }
        self.s_m += self.wr.speed * dt_s;
    }
}

impl std::fmt::Debug for WheelRail {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WheelRail")
            .field("cp", &self.cp)
            .field("speed", &self.speed)
            .field("r_c", &self.r_c)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for Locomotive {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Locomotive")
            .field("p", &self.p)
            .field("speed", &self.speed)
            .field("t_s", &self.t_s)
            .finish_non_exhaustive()
    }
}

impl std::fmt::Debug for FreeWheelset {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FreeWheelset")
            .field("q", &self.q)
            .field("v", &self.v)
            .field("s_m", &self.s_m)
            .finish_non_exhaustive()
    }
}
