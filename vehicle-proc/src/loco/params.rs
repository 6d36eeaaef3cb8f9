//! Parameters of the Bo'-Bo' locomotive (the reference locomotive's data, starting assumptions
//! typical of 200 km/h Bo'-Bo' locomotives and the further assumptions this model needs). SI units
//! throughout; every field says where its value comes from.

use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Parameters of the locomotive model. `Default` holds the reference values.
///
/// Geometry: vehicle frame x forward (bogie 1 leads), y left, z up from the top of the rails;
/// bogie 1 centre at `x = +bogie_centre_distance_m / 2`, wheelset 1 at
/// `x = +bogie_centre_distance_m / 2 + wheelbase_m / 2`. Every longitudinal offset of an element
/// *within a bogie* is measured from the bogie centre and is positive toward the vehicle end
/// (mirrored for bogie 2), so the vehicle is symmetric fore–aft.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct LocomotiveParams {
    // ---- the reference locomotive's data ----
    /// Carbody mass, kg (reference locomotive).
    pub carbody_mass_kg: f64,
    /// Carbody inertia about its centre of mass, x / y / z, kg·m² (reference locomotive: 60 /
    /// 1 322 / 1 100 t·m²).
    pub carbody_inertia_kg_m2: [f64; 3],
    /// Bogie frame mass, kg (reference locomotive). The traction motors and hollow shafts are
    /// separate bodies (`motor_*`, `hollow_shaft_*` below), not included in it.
    pub frame_mass_kg: f64,
    /// Bogie frame inertia x / y / z, kg·m² (reference locomotive).
    pub frame_inertia_kg_m2: [f64; 3],
    /// Wheelset mass, kg (reference locomotive).
    pub wheelset_mass_kg: f64,
    /// Wheelset inertia x / y / z, kg·m² (reference locomotive; y is the spin axis).
    pub wheelset_inertia_kg_m2: [f64; 3],
    /// Primary suspension stiffness per axle box, longitudinal / lateral / vertical, N/m
    /// (reference locomotive: 15 / 3.5 / 1.4 kN/mm).
    pub primary_stiffness_n_per_m: [f64; 3],
    /// Primary vertical damping per axle box, N·s/m (reference locomotive: 60 kN·s/m).
    pub primary_vertical_damping_ns_per_m: f64,
    /// Secondary suspension stiffness per spring, longitudinal / lateral / vertical, N/m
    /// (reference locomotive: 0.242 / 0.242 / 0.746 kN/mm).
    pub secondary_stiffness_n_per_m: [f64; 3],
    /// Secondary lateral damping per lateral damper, N·s/m (reference locomotive: 25 kN·s/m).
    pub secondary_lateral_damping_ns_per_m: f64,
    /// Bogie wheel base, m (reference locomotive).
    pub wheelbase_m: f64,
    /// Distance between bogie centres, m (reference locomotive).
    pub bogie_centre_distance_m: f64,
    /// Nominal wheel rolling radius r0, m (reference locomotive). The wheel spin speed is `V / r_c`
    /// with `r_c` the rolling radius the contact geometry gives at the centred position.
    pub wheel_radius_m: f64,

    // ---- ASSUMED: typical values for 200 km/h Bo'-Bo' locomotives ----
    /// Half distance between the contact points b0, m (ASSUMED: a typical value for 200 km/h
    /// Bo'-Bo' locomotives). Used to convert the cross-level irregularity into wheelset roll; the
    /// contact lever arms come from the contact geometry.
    pub half_contact_distance_m: f64,
    /// Lateral half-spacing of the primary springs (axle boxes), m (ASSUMED: a typical value for
    /// 200 km/h Bo'-Bo' locomotives).
    pub primary_spring_half_spacing_m: f64,
    /// Lateral half-spacing of the secondary springs, m (ASSUMED: a typical value for 200 km/h
    /// Bo'-Bo' locomotives).
    pub secondary_spring_half_spacing_m: f64,
    /// Lateral half-spacing of the yaw dampers, m (ASSUMED: a typical value for 200 km/h Bo'-Bo'
    /// locomotives).
    pub yaw_damper_half_spacing_m: f64,
    /// Carbody centre-of-mass height above the rail top, m (ASSUMED: a typical value for 200 km/h
    /// Bo'-Bo' locomotives).
    pub carbody_cm_height_m: f64,
    /// Bogie frame centre-of-mass height above the rail top, m (ASSUMED: a typical value for
    /// 200 km/h Bo'-Bo' locomotives).
    pub frame_cm_height_m: f64,
    /// Secondary lateral bump-stop clearance (free play each side), m (ASSUMED: a typical value for
    /// 200 km/h Bo'-Bo' locomotives).
    pub bump_stop_clearance_m: f64,
    /// Traction-rod longitudinal stiffness, N/m (ASSUMED: a typical value for 200 km/h Bo'-Bo'
    /// locomotives: 10 MN/m), one rod per bogie.
    pub traction_rod_stiffness_n_per_m: f64,
    /// Wheel–rail friction coefficient μ (ASSUMED: a typical value for 200 km/h Bo'-Bo'
    /// locomotives). The locomotive does not use it itself: the creep model passed to
    /// [`super::Locomotive::new`] must be built with it (the stand-in
    /// [`super::creep_linear::LinearCreep::from_params`] does).
    pub friction_coefficient: f64,

    // ---- further assumptions of this model (not in the reference study) ----
    /// Secondary springs per bogie side, count. Assumed 2 (flexicoil pairs, typical of Bo'-Bo'
    /// locomotives); gives a carbody lateral frequency of ≈ 1.1 Hz.
    pub secondary_springs_per_side: u32,
    /// Longitudinal half-spacing of the two secondary springs of a bogie side about the bogie
    /// centre, m. Assumed 0.25 m.
    pub secondary_spring_longitudinal_half_spacing_m: f64,
    /// Height above rail at which the secondary springs, lateral dampers and bump stops connect
    /// frame and carbody, m. Assumed 1.0 m (frame top / carbody underframe).
    pub secondary_height_m: f64,
    /// Secondary lateral dampers per bogie, count. Assumed 2 (one each side); the reference
    /// locomotive's data give the coefficient of one damper.
    pub secondary_lateral_dampers_per_bogie: u32,
    /// Secondary vertical damping per bogie side, N·s/m. The reference locomotive's data give none;
    /// assumed 0 (the carbody bounce is damped only through the primary dampers in series). Set it
    /// if the real vehicle has secondary vertical dampers.
    pub secondary_vertical_damping_ns_per_m: f64,
    /// Lateral bump-stop stiffness past the clearance, N/m. Assumed 5 MN/m (rubber stop), one
    /// stop per bogie at the bogie centre.
    pub bump_stop_stiffness_n_per_m: f64,
    /// Traction-rod height above rail, m. Assumed 0.5 m (low-level traction rod).
    pub traction_rod_height_m: f64,
    /// Yaw-damper height above rail (both ends), m. Assumed 0.9 m.
    pub yaw_damper_height_m: f64,
    /// Longitudinal position of the yaw damper's frame end from the bogie centre, positive
    /// toward the vehicle end, m. Assumed 0.0 (damper eye on the frame side at the bogie centre).
    pub yaw_damper_frame_end_x_m: f64,
    /// Longitudinal position of the yaw damper's carbody end from the bogie centre, positive
    /// toward the vehicle end, m. Assumed −0.6 m: the damper runs 0.6 m inboard to a carbody
    /// bracket, axis horizontal and longitudinal.
    pub yaw_damper_carbody_end_x_m: f64,
    /// Carbody floor height above rail at which the floor accelerations are taken (above the
    /// bogie centres, on the centre line), m. Assumed 1.2 m.
    pub floor_height_m: f64,
    // ---- traction motors and hollow-shaft drives (ASSUMED, not in the reference data) ----
    // Drive type: frame-mounted (fully suspended) traction motor with the gear unit on its
    // housing, the large gear on a hollow shaft around the axle carried in the gear-unit
    // bearings, and an elastic link coupling (rubber-bushed links at both ends) from the hollow
    // shaft to the wheelset: the six-link hollow-shaft drive of the SS8 / SS9 family of Chinese
    // passenger locomotives (SS8: Bo'Bo', 170 km/h service, 240 km/h record). One motor and one
    // hollow shaft per wheelset, each motor on the inboard side of its axle, all on the vehicle
    // centre line (the gear-unit offset to one side is not modelled: left/right symmetric).
    /// Traction motor mass (stator, rotor, gear-unit housing and pinion), kg. ASSUMED 2 300 kg:
    /// the middle of the 2.0–2.6 t range of 1.2–1.6 MW frame-mounted asynchronous motors of
    /// 200 km/h Bo'-Bo' locomotives (no data sheet of the reference motor at hand).
    pub motor_mass_kg: f64,
    /// Traction motor inertia about its centre of mass, x / y / z, kg·m². ASSUMED from a uniform
    /// cylinder along y (the rotor axis) of the motor mass, radius 0.35 m, length 1.1 m:
    /// `I_x = I_z = m (3 r² + L²) / 12 ≈ 300`, `I_y = m r² / 2 ≈ 140`.
    pub motor_inertia_kg_m2: [f64; 3],
    /// Longitudinal distance from the axle to the motor's centre of mass, toward the bogie centre,
    /// m. ASSUMED 0.55 m (the gear centre distance of a 1:4-class single-stage gear, motor beside
    /// the axle on the inboard side).
    pub motor_axle_distance_m: f64,
    /// Motor centre-of-mass height above rail, m. ASSUMED 0.6 m (rotor axis about level with the
    /// axle, 0.625 m).
    pub motor_cm_height_m: f64,
    /// Longitudinal half-spacing of the motor mounts, m. Four mounts per motor, at
    /// `(±motor_mount_longitudinal_half_spacing_m, ±motor_mount_lateral_half_spacing_m)` about the
    /// motor's centre of mass, at its height; the two nearer the axle carry more (the hollow
    /// shaft's weight acts at the axle). ASSUMED 0.3 m.
    pub motor_mount_longitudinal_half_spacing_m: f64,
    /// Lateral half-spacing of the motor mounts, m. ASSUMED 0.5 m.
    pub motor_mount_lateral_half_spacing_m: f64,
    /// Stiffness of one motor mount (rubber element between motor and frame), longitudinal /
    /// lateral / vertical, N/m. ASSUMED 10 / 10 / 10 MN/m: stiff elastic mounts, putting the
    /// motor (with its hollow shaft) on the frame at ≈ 19 Hz laterally and vertically, above the
    /// bogie hunting frequencies (≤ 12 Hz), so the motor moves with the frame in hunting. A
    /// softer lateral mount (a "motor as dynamic absorber" design) would change the hunting
    /// results: set it explicitly if the real vehicle has one.
    pub motor_mount_stiffness_n_per_m: [f64; 3],
    /// Damping of one motor mount, longitudinal / lateral / vertical, N·s/m. ASSUMED 10 kN·s/m
    /// each: rubber loss factor ≈ 0.1 at the ≈ 19 Hz mount mode (`c = η k / ω`), ζ ≈ 0.06.
    pub motor_mount_damping_ns_per_m: [f64; 3],
    /// Hollow-shaft mass (tube, large gear wheel, coupling spiders), kg. ASSUMED 500 kg (the
    /// 0.3–0.6 t range of hollow shafts with their gear wheel).
    pub hollow_shaft_mass_kg: f64,
    /// Hollow-shaft inertia x / y / z, kg·m² (y is the spin axis; spin is not a DOF). ASSUMED from a
    /// slender tube of the hollow-shaft mass, 1.2 m long, plus the gear wheel:
    /// `I_x = I_z ≈ m L² / 12 + 10 ≈ 70`, `I_y ≈ 30`.
    pub hollow_shaft_inertia_kg_m2: [f64; 3],
    /// Lateral half-spacing of the two gear-unit bearings that carry the hollow shaft in the motor
    /// housing, on the axle line, m. ASSUMED 0.4 m.
    pub hollow_shaft_bearing_half_spacing_m: f64,
    /// Stiffness of one hollow-shaft bearing with its housing (motor to hollow shaft),
    /// longitudinal / lateral / vertical, N/m. ASSUMED 100 MN/m each (rolling bearings ≈ 1 GN/m
    /// in series with the gear-unit housing); it puts the hollow shaft on the motor at
    /// ≈ 100 Hz, far above the vehicle modes, so its exact value does not matter there.
    pub hollow_shaft_bearing_stiffness_n_per_m: [f64; 3],
    /// Damping of one hollow-shaft bearing, N·s/m, all three directions. ASSUMED 5 kN·s/m
    /// (ζ ≈ 0.02 of the ≈ 100 Hz hollow-shaft mode; keeps that mode from ringing).
    pub hollow_shaft_bearing_damping_ns_per_m: f64,
    /// Lateral half-spacing of the two ends of the elastic hollow-shaft coupling (the link
    /// couplings at the wheel discs), on the axle line, m. ASSUMED 0.55 m.
    pub coupling_half_spacing_m: f64,
    /// Stiffness of one end of the elastic coupling between hollow shaft and wheelset,
    /// longitudinal / lateral (axial) / vertical, N/m. ASSUMED 1.5 / 1.0 / 1.5 MN/m: rubber-bushed
    /// link couplings are soft radially and axially so that the wheelset can move on its primary
    /// suspension (±20–30 mm) under the frame-mounted drive; the torsional stiffness (the drive
    /// torque) is not modelled, spin not being a DOF.
    pub coupling_stiffness_n_per_m: [f64; 3],
    /// Damping of one coupling end, N·s/m, all three directions. ASSUMED 2 kN·s/m (rubber bushes).
    pub coupling_damping_ns_per_m: f64,

    /// Largest internal RK4 step, s. Default 0.5 ms (2 sub-steps per 1 ms coupling step). The
    /// largest |λ| of the linearised model at 43 km/h is 968 1/s (34-DOF model without the drives:
    /// 730 1/s, wheelset creep damping), h·|λ| = 0.48, far inside RK4's stability bound 2.78
    /// (`loco::tests::rk4_step_is_inside_the_stability_region`). Accuracy (measured on the 34-DOF
    /// model, before the motors and hollow shafts were added; not re-measured), against
    /// h = 31 µs: straight track at 200 km/h ≤ 2e-6 relative (wheel forces, damper strokes); the
    /// S-curve with flange contact ≈ 1.4 % on the flanging wheel's lateral force (0.25 ms: 1.0 %,
    /// 1 ms: 9 %). Lower it for the S-curve if that matters.
    pub max_substep_s: f64,
}

impl Default for LocomotiveParams {
    fn default() -> Self {
        Self {
            carbody_mass_kg: 41_900.0,
            carbody_inertia_kg_m2: [60e3, 1_322e3, 1_100e3],
            frame_mass_kg: 3_441.0,
            frame_inertia_kg_m2: [3_739.0, 8_098.0, 13_488.0],
            wheelset_mass_kg: 2_434.0,
            wheelset_inertia_kg_m2: [1_726.0, 471.0, 1_726.0],
            primary_stiffness_n_per_m: [15e6, 3.5e6, 1.4e6],
            primary_vertical_damping_ns_per_m: 60e3,
            secondary_stiffness_n_per_m: [0.242e6, 0.242e6, 0.746e6],
            secondary_lateral_damping_ns_per_m: 25e3,
            wheelbase_m: 2.9,
            bogie_centre_distance_m: 9.0,
            wheel_radius_m: 0.625,
            half_contact_distance_m: 0.7465,
            primary_spring_half_spacing_m: 1.0,
            secondary_spring_half_spacing_m: 1.0,
            yaw_damper_half_spacing_m: 1.3,
            carbody_cm_height_m: 1.7,
            frame_cm_height_m: 0.7,
            bump_stop_clearance_m: 0.030,
            traction_rod_stiffness_n_per_m: 10e6,
            friction_coefficient: 0.3,
            secondary_springs_per_side: 2,
            secondary_spring_longitudinal_half_spacing_m: 0.25,
            secondary_height_m: 1.0,
            secondary_lateral_dampers_per_bogie: 2,
            secondary_vertical_damping_ns_per_m: 0.0,
            bump_stop_stiffness_n_per_m: 5e6,
            traction_rod_height_m: 0.5,
            yaw_damper_height_m: 0.9,
            yaw_damper_frame_end_x_m: 0.0,
            yaw_damper_carbody_end_x_m: -0.6,
            floor_height_m: 1.2,
            motor_mass_kg: 2_300.0,
            motor_inertia_kg_m2: [300.0, 140.0, 300.0],
            motor_axle_distance_m: 0.55,
            motor_cm_height_m: 0.6,
            motor_mount_longitudinal_half_spacing_m: 0.3,
            motor_mount_lateral_half_spacing_m: 0.5,
            motor_mount_stiffness_n_per_m: [10e6, 10e6, 10e6],
            motor_mount_damping_ns_per_m: [10e3, 10e3, 10e3],
            hollow_shaft_mass_kg: 500.0,
            hollow_shaft_inertia_kg_m2: [70.0, 30.0, 70.0],
            hollow_shaft_bearing_half_spacing_m: 0.4,
            hollow_shaft_bearing_stiffness_n_per_m: [100e6, 100e6, 100e6],
            hollow_shaft_bearing_damping_ns_per_m: 5e3,
            coupling_half_spacing_m: 0.55,
            coupling_stiffness_n_per_m: [1.5e6, 1.0e6, 1.5e6],
            coupling_damping_ns_per_m: 2e3,
            max_substep_s: 5e-4,
        }
    }
}

impl LocomotiveParams {
    /// Total vehicle mass (carbody, frames, wheelsets, motors, hollow shafts), kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.carbody_mass_kg
            + 2.0 * self.frame_mass_kg
            + 4.0 * (self.wheelset_mass_kg + self.motor_mass_kg + self.hollow_shaft_mass_kg)
    }

    /// Mass carried by the primary suspension (everything above the wheelsets), kg.
    pub fn sprung_mass_kg(&self) -> f64 {
        self.total_mass_kg() - 4.0 * self.wheelset_mass_kg
    }
}

impl Validate for LocomotiveParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        use validate::{in_range, non_negative, positive};
        // Masses within physical bounds (a huge mass passed `positive` and ran).
        in_range(path, "carbody_mass_kg", self.carbody_mass_kg, 1e3, 1e6)?;
        in_range(path, "frame_mass_kg", self.frame_mass_kg, 10.0, 1e5)?;
        in_range(path, "wheelset_mass_kg", self.wheelset_mass_kg, 10.0, 1e5)?;
        for i in 0..3 {
            positive(
                path,
                &format!("carbody_inertia_kg_m2[{i}]"),
                self.carbody_inertia_kg_m2[i],
            )?;
            positive(
                path,
                &format!("frame_inertia_kg_m2[{i}]"),
                self.frame_inertia_kg_m2[i],
            )?;
            positive(
                path,
                &format!("wheelset_inertia_kg_m2[{i}]"),
                self.wheelset_inertia_kg_m2[i],
            )?;
            positive(
                path,
                &format!("primary_stiffness_n_per_m[{i}]"),
                self.primary_stiffness_n_per_m[i],
            )?;
            positive(
                path,
                &format!("secondary_stiffness_n_per_m[{i}]"),
                self.secondary_stiffness_n_per_m[i],
            )?;
        }
        non_negative(
            path,
            "primary_vertical_damping_ns_per_m",
            self.primary_vertical_damping_ns_per_m,
        )?;
        non_negative(
            path,
            "secondary_lateral_damping_ns_per_m",
            self.secondary_lateral_damping_ns_per_m,
        )?;
        non_negative(
            path,
            "secondary_vertical_damping_ns_per_m",
            self.secondary_vertical_damping_ns_per_m,
        )?;
        in_range(path, "wheelbase_m", self.wheelbase_m, 1.0, 5.0)?;
        in_range(
            path,
            "bogie_centre_distance_m",
            self.bogie_centre_distance_m,
            3.0,
            30.0,
        )?;
        if self.bogie_centre_distance_m <= self.wheelbase_m {
            return Err(ConfigError::new(
                validate::join(path, "bogie_centre_distance_m"),
                self.bogie_centre_distance_m,
                "must exceed wheelbase_m (the bogies would overlap)",
            ));
        }
        in_range(path, "wheel_radius_m", self.wheel_radius_m, 0.2, 1.0)?;
        in_range(
            path,
            "half_contact_distance_m",
            self.half_contact_distance_m,
            0.4,
            1.2,
        )?;
        in_range(
            path,
            "primary_spring_half_spacing_m",
            self.primary_spring_half_spacing_m,
            0.1,
            2.0,
        )?;
        in_range(
            path,
            "secondary_spring_half_spacing_m",
            self.secondary_spring_half_spacing_m,
            0.1,
            2.0,
        )?;
        in_range(
            path,
            "yaw_damper_half_spacing_m",
            self.yaw_damper_half_spacing_m,
            0.1,
            2.0,
        )?;
        in_range(
            path,
            "carbody_cm_height_m",
            self.carbody_cm_height_m,
            0.5,
            4.0,
        )?;
        in_range(path, "frame_cm_height_m", self.frame_cm_height_m, 0.2, 2.0)?;
        in_range(
            path,
            "bump_stop_clearance_m",
            self.bump_stop_clearance_m,
            0.0,
            0.2,
        )?;
        positive(
            path,
            "traction_rod_stiffness_n_per_m",
            self.traction_rod_stiffness_n_per_m,
        )?;
        in_range(
            path,
            "friction_coefficient",
            self.friction_coefficient,
            0.01,
            1.0,
        )?;
        if !(1..=4).contains(&self.secondary_springs_per_side) {
            return Err(ConfigError::new(
                validate::join(path, "secondary_springs_per_side"),
                self.secondary_springs_per_side,
                "must lie in [1, 4]",
            ));
        }
        in_range(
            path,
            "secondary_spring_longitudinal_half_spacing_m",
            self.secondary_spring_longitudinal_half_spacing_m,
            0.0,
            1.5,
        )?;
        in_range(
            path,
            "secondary_height_m",
            self.secondary_height_m,
            0.3,
            3.0,
        )?;
        if self.secondary_lateral_dampers_per_bogie > 4 {
            return Err(ConfigError::new(
                validate::join(path, "secondary_lateral_dampers_per_bogie"),
                self.secondary_lateral_dampers_per_bogie,
                "must lie in [0, 4]",
            ));
        }
        non_negative(
            path,
            "bump_stop_stiffness_n_per_m",
            self.bump_stop_stiffness_n_per_m,
        )?;
        in_range(
            path,
            "traction_rod_height_m",
            self.traction_rod_height_m,
            0.1,
            3.0,
        )?;
        in_range(
            path,
            "yaw_damper_height_m",
            self.yaw_damper_height_m,
            0.1,
            3.0,
        )?;
        in_range(
            path,
            "yaw_damper_frame_end_x_m",
            self.yaw_damper_frame_end_x_m,
            -2.0,
            2.0,
        )?;
        in_range(
            path,
            "yaw_damper_carbody_end_x_m",
            self.yaw_damper_carbody_end_x_m,
            -2.0,
            2.0,
        )?;
        if (self.yaw_damper_carbody_end_x_m - self.yaw_damper_frame_end_x_m).abs() < 0.1 {
            return Err(ConfigError::new(
                validate::join(path, "yaw_damper_carbody_end_x_m"),
                self.yaw_damper_carbody_end_x_m,
                "the yaw damper must be at least 0.1 m long (frame end and carbody end too close)",
            ));
        }
        in_range(path, "floor_height_m", self.floor_height_m, 0.3, 4.0)?;
        in_range(path, "motor_mass_kg", self.motor_mass_kg, 10.0, 1e4)?;
        in_range(
            path,
            "hollow_shaft_mass_kg",
            self.hollow_shaft_mass_kg,
            1.0,
            5e3,
        )?;
        for i in 0..3 {
            positive(
                path,
                &format!("motor_inertia_kg_m2[{i}]"),
                self.motor_inertia_kg_m2[i],
            )?;
            positive(
                path,
                &format!("hollow_shaft_inertia_kg_m2[{i}]"),
                self.hollow_shaft_inertia_kg_m2[i],
            )?;
            positive(
                path,
                &format!("motor_mount_stiffness_n_per_m[{i}]"),
                self.motor_mount_stiffness_n_per_m[i],
            )?;
            non_negative(
                path,
                &format!("motor_mount_damping_ns_per_m[{i}]"),
                self.motor_mount_damping_ns_per_m[i],
            )?;
            positive(
                path,
                &format!("hollow_shaft_bearing_stiffness_n_per_m[{i}]"),
                self.hollow_shaft_bearing_stiffness_n_per_m[i],
            )?;
            positive(
                path,
                &format!("coupling_stiffness_n_per_m[{i}]"),
                self.coupling_stiffness_n_per_m[i],
            )?;
        }
        in_range(
            path,
            "motor_axle_distance_m",
            self.motor_axle_distance_m,
            0.0,
            1.5,
        )?;
        if self.motor_axle_distance_m >= 0.5 * self.wheelbase_m {
            return Err(ConfigError::new(
                validate::join(path, "motor_axle_distance_m"),
                self.motor_axle_distance_m,
                "must be less than half the wheelbase (the motor would pass the bogie centre)",
            ));
        }
        in_range(path, "motor_cm_height_m", self.motor_cm_height_m, 0.2, 2.0)?;
        in_range(
            path,
            "motor_mount_longitudinal_half_spacing_m",
            self.motor_mount_longitudinal_half_spacing_m,
            0.05,
            1.0,
        )?;
        if self.hollow_shaft_mass_kg * self.motor_axle_distance_m
            >= (self.motor_mass_kg + self.hollow_shaft_mass_kg)
                * self.motor_mount_longitudinal_half_spacing_m
        {
            return Err(ConfigError::new(
                validate::join(path, "motor_mount_longitudinal_half_spacing_m"),
                self.motor_mount_longitudinal_half_spacing_m,
                "too small: the outer motor mounts would have to pull down to carry the hollow shaft's weight",
            ));
        }
        in_range(
            path,
            "motor_mount_lateral_half_spacing_m",
            self.motor_mount_lateral_half_spacing_m,
            0.05,
            1.5,
        )?;
        in_range(
            path,
            "hollow_shaft_bearing_half_spacing_m",
            self.hollow_shaft_bearing_half_spacing_m,
            0.05,
            1.0,
        )?;
        non_negative(
            path,
            "hollow_shaft_bearing_damping_ns_per_m",
            self.hollow_shaft_bearing_damping_ns_per_m,
        )?;
        in_range(
            path,
            "coupling_half_spacing_m",
            self.coupling_half_spacing_m,
            0.05,
            1.0,
        )?;
        non_negative(
            path,
            "coupling_damping_ns_per_m",
            self.coupling_damping_ns_per_m,
        )?;
        in_range(path, "max_substep_s", self.max_substep_s, 1e-6, 1e-3)
    }
}
