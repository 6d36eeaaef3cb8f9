//! Parameters of the hydraulic damper and its FSD valves. SI units; the origin of every value
//! is in its doc comment (the reference study's damper data where given, otherwise the
//! assumption and why).

use super::fluid::{OilParams, OrificeLaw, ShortOrificeLaw};
use super::thermal::ThermalParams;
use schemas::validate::{self, ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// Largest number of stages per valve stack.
pub const MAX_STAGES: usize = 6;

/// One spring-loaded valve stage (a disc or poppet on a seat): closed until `Δp · A_seat`
/// exceeds the preload, then lifting `y = (Δp A_seat − F_pre)/k` up to `lift_max_m`, where the
/// disc meets its stop. A rigid stop (`stop_stiffness_n_per_m = 0`) holds it there; an elastic
/// stop (a backing shim) lets it lift further against `k + k_stop`:
/// `y = y_max + (Δp A_seat − F_pre − k y_max)/(k + k_stop)`. The flow area is the curtain
/// `perimeter × y`, hydraulic diameter `2y`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct ValveStage {
    /// Spring preload, N (reference damper).
    pub preload_n: f64,
    /// Spring stiffness, N/m (reference damper).
    pub stiffness_n_per_m: f64,
    /// Pressure-loaded seat area, m² (not disclosed: calibrated, see the module docs).
    pub seat_area_m2: f64,
    /// Wetted perimeter of the opening (curtain), m (not disclosed: calibrated).
    pub flow_perimeter_m: f64,
    /// Lift at which the disc meets its stop, m (not disclosed: calibrated).
    pub lift_max_m: f64,
    /// Stiffness of the stop beyond `lift_max_m`, N/m; 0 = rigid stop (the lift ends there).
    /// Not disclosed: calibrated (see [`default_rebound_valves`]).
    #[serde(default)]
    pub stop_stiffness_n_per_m: f64,
}

impl Default for ValveStage {
    fn default() -> Self {
        default_rebound_valves()[0]
    }
}

impl Validate for ValveStage {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        // Upper bounds that catch a unit slip (kN or N/mm given as N or N/m) rather than limit a
        // design: 10 kN of preload (the reference stacks: 60–300 N; on the largest seat area
        // accepted, 1e-3 m², still 10 MPa of cracking pressure) and 1e9 N/m of stiffness, the
        // bound of the stop stiffness below (the stacks: 90–280 N/mm).
        validate::in_range(path, "preload_n", self.preload_n, 0.0, 1e4)?;
        validate::positive(path, "stiffness_n_per_m", self.stiffness_n_per_m)?;
        validate::in_range(path, "stiffness_n_per_m", self.stiffness_n_per_m, 0.0, 1e9)?;
        validate::in_range(path, "seat_area_m2", self.seat_area_m2, 1e-8, 1e-3)?;
        validate::in_range(path, "flow_perimeter_m", self.flow_perimeter_m, 1e-4, 1.0)?;
        validate::in_range(path, "lift_max_m", self.lift_max_m, 1e-6, 1e-2)?;
        validate::in_range(
            path,
            "stop_stiffness_n_per_m",
            self.stop_stiffness_n_per_m,
            0.0,
            1e9,
        )
    }
}

/// The rebound stack of the reference damper (90 N/mm / 60 N, 100 N/mm / 180 N, 280 N/mm / 300 N)
/// with the calibrated geometry. Seat area 60 mm² (an estimate to start from, not a measured
/// value: a 300 N preload opening at ≈ 51 bar across the annulus implies ≈ 60 mm²), so the stages
/// open at 10, 30 and 50 bar.
///
/// Blended stages: with rigid stops a stage of these springs opens fully within
/// `k y_max / A_seat` ≈ 2.5 bar and then adds nothing until the next one opens, which made a
/// force–velocity staircase (a 9.6–10.7 kN plateau from 0.01 to 0.04 m/s, then a jump to
/// 15.4 kN at 0.045 m/s). Here stages 1 and 2 meet an elastic stop (a backing shim) and keep
/// lifting against `k + k_stop`, so the flow area grows continuously with Δp as in a real shim
/// stack. The geometry is **calibrated** (perimeters 1.0 / 20.6 / 37.1 mm, stops at 0.092 /
/// 0.001 / 1.03 mm, stop stiffnesses 0.30 / 5.3 MN/m; quasi-static force–velocity fit, perimeters
/// ≤ 30 / 40 mm) to a curve through the former model's low-speed forces (≈ 5.3 kN at 0.004 m/s
/// — stage 1 opens at 10 bar = 3.1 kN on the bleed — and 9.6 kN at 0.01 m/s, the 0.064 Hz
/// point: the line 2.5 kN + 710 kN·s/m · v), blowing off onto the reference damper's high-speed
/// line 15.6 kN + 14 kN·s/m · v (≈ 16 kN, ≈ 20 kN at 0.3 m/s), knee rounded (`(L⁻⁶ + H⁻⁶)^(−1/6)`
/// of the two lines). Test: `force_velocity_curve_is_monotone_and_smooth`.
pub fn default_rebound_valves() -> Vec<ValveStage> {
    vec![
        ValveStage {
            preload_n: 60.0,
            stiffness_n_per_m: 90e3,
            seat_area_m2: 60e-6,
            flow_perimeter_m: 1.0e-3,
            lift_max_m: 0.092e-3,
            stop_stiffness_n_per_m: 0.30e6,
        },
        ValveStage {
            preload_n: 180.0,
            stiffness_n_per_m: 100e3,
            seat_area_m2: 60e-6,
            flow_perimeter_m: 20.6e-3,
            lift_max_m: 0.001e-3,
            stop_stiffness_n_per_m: 5.3e6,
        },
        ValveStage {
            preload_n: 300.0,
            stiffness_n_per_m: 280e3,
            seat_area_m2: 60e-6,
            flow_perimeter_m: 37.1e-3,
            lift_max_m: 1.03e-3,
            stop_stiffness_n_per_m: 0.0,
        },
    ]
}

/// `A_piston / A_annulus` of the default 70 / 30 mm damper.
fn area_ratio() -> f64 {
    0.07f64.powi(2) / (0.07f64.powi(2) - 0.03f64.powi(2))
}

/// The compression stack: the same springs (the reference study's damper data give one table for
/// both directions), designed for the same force at the same rod speed as the rebound stack
/// ("essentially symmetric", as the reference damper was measured). In compression the stack works
/// across the full piston and carries its whole swept flow `A_p v` (all damping valves are on the
/// piston, the bottom has only the refill check valve: the reference's Fig. 6), against `A_a v` in
/// rebound. Same force means `Δp_c = Δp_r A_a/A_p`: seat areas larger by `r = A_p/A_a` (same lift
/// at the same force), and curtain perimeters larger so that `r` times the flow passes at `1/r` of
/// the pressure drop: `r²` for the small-lift stages 1 and 2 (laminar curtains, `Q ∝ A Δp`),
/// `r^{3/2}` for stage 3 (turbulent, `Q ∝ A √Δp`). Derived, not calibrated (rebound/compression
/// within 5 % from 0.01 m/s up; the bleed is common to both directions, so below ≈ 0.005 m/s
/// compression is stiffer).
pub fn default_compression_valves() -> Vec<ValveStage> {
    let r = area_ratio();
    let n = default_rebound_valves().len();
    default_rebound_valves()
        .into_iter()
        .enumerate()
        .map(|(i, s)| ValveStage {
            seat_area_m2: s.seat_area_m2 * r,
            flow_perimeter_m: s.flow_perimeter_m * if i + 1 < n { r * r } else { r.powf(1.5) },
            ..s
        })
        .collect()
}

/// One FSD valve (the reference damper's FSD valve).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct FsdParams {
    /// Auxiliary piston upper diameter d_c1 (drive face in the first chamber), m (reference damper:
    /// 12 mm).
    pub upper_diameter_m: f64,
    /// Auxiliary piston lower diameter d_c2, m (reference damper: 20 mm, fixed by the design
    /// space). The second chamber is swept by the step, area π(d_c2² − d_c1²)/4 (as in the rough
    /// fill-time estimate, an estimate to start from, not a measured value).
    pub lower_diameter_m: f64,
    /// Boss height h_c: travel after which the bypass starts to open, m (reference damper: 1.4 mm).
    pub boss_height_m: f64,
    /// Constant orifice diameter d_c3 (second chamber → downstream working chamber), m
    /// (reference damper: 0.2 mm).
    pub orifice_diameter_m: f64,
    /// Discharge law of the constant orifice: a short drilled bore (the former
    /// tanh law with Cq_max 1.0 / λ_crit 100 was a calibration at the physical upper bound).
    pub orifice_law: ShortOrificeLaw,
    /// Radial clearance of the auxiliary piston's lower land (d_c2) in its bore, m: an annular
    /// gap from the second chamber to the spring chamber (vented downstream), in parallel with
    /// the constant orifice, laminar `Q = π d_c2 c³ P / (12 μ L_land)`. Not disclosed:
    /// **calibrated** to the static DVR facts (the reference study's bench tests, EN 13802 style:
    /// η ≈ 0.90 at 0.064 Hz, ≈ 0.50 at 1.911 Hz). The 0.2 mm orifice alone, with the physical
    /// short-orifice law, empties the second chamber about half as fast as those facts need
    /// (η = 0.006 at 1.911 Hz), so some parallel path must exist; a sliding fit's clearance is the
    /// physical one. 0 = a sealed piston.
    pub clearance_m: f64,
    /// Length of the sealing land of the d_c2 diameter, m. Not disclosed: assumed 5 mm.
    pub land_length_m: f64,
    /// Spring stiffness K_d, N/m (reference damper: 60 N/mm).
    pub spring_stiffness_n_per_m: f64,
    /// Spring preload F_pre, N (reference damper: 60 N).
    pub spring_preload_n: f64,
    /// Auxiliary piston mass m_c, kg (reference damper: 30 g). Enters only the quasi-static check
    /// of the model (see the module docs): its inertia is < 0.1 % of the spring force at bench
    /// rates.
    pub mass_kg: f64,
    /// Bypass port width (circumferential length of the uncovered slot), m. Not disclosed:
    /// assumed 10 mm, so the port passes the static-test flow at ≈ 15 bar.
    pub port_width_m: f64,
    /// Bypass port height: the port is fully open at `boss_height_m + port_height_m`, m.
    /// Not disclosed: assumed 1.5 mm.
    pub port_height_m: f64,
    /// End stop of the auxiliary piston, m. Not disclosed: assumed 5 mm (above the largest
    /// boss height of the study, 2.6 mm, plus the port).
    pub travel_max_m: f64,
    /// Flow area of the refill check valve, m². Not disclosed: chosen 1 mm² (a 1.1 mm seat bore),
    /// which resets the piston from 0.8 mm in ≈ 7 ms. The former 3 mm² snapped it back within
    /// ≈ 1 ms at the force reversal, and the oil its drive face returns (A1 z ≈ 87 mm³) compressed
    /// the oil column: at 2 mm / 5 Hz the FSD loop then left the conventional one by 4.4 % at the
    /// reversal (1.8 % with 1 mm²) — so this value is set against the reference study's finding
    /// that the FSD damper behaves as the conventional one at high frequency (test
    /// `fsd_loop_coincides_with_conventional_at_high_frequency`): a calibration.
    pub check_valve_area_m2: f64,
    /// Cracking pressure of the refill check valve, Pa. Not disclosed: assumed 0.2 bar.
    pub check_valve_cracking_pa: f64,
}

impl Default for FsdParams {
    fn default() -> Self {
        Self {
            upper_diameter_m: 12e-3,
            lower_diameter_m: 20e-3,
            boss_height_m: 1.4e-3,
            orifice_diameter_m: 0.2e-3,
            orifice_law: ShortOrificeLaw::default(),
            clearance_m: 27e-6,
            land_length_m: 5e-3,
            spring_stiffness_n_per_m: 60e3,
            spring_preload_n: 60.0,
            mass_kg: 0.030,
            port_width_m: std::f64::consts::PI * 20e-3,
            port_height_m: 1.5e-3,
            travel_max_m: 5e-3,
            check_valve_area_m2: 1e-6,
            check_valve_cracking_pa: 0.2e5,
        }
    }
}

impl Validate for FsdParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        validate::in_range(path, "upper_diameter_m", self.upper_diameter_m, 1e-3, 0.05)?;
        // The absolute ranges of the two fields checked against others (what an FMU's model
        // description states), then the relations.
        validate::in_range(path, "lower_diameter_m", self.lower_diameter_m, 1e-3, 0.06)?;
        validate::in_range(path, "travel_max_m", self.travel_max_m, 0.0, 0.05)?;
        if !(self.lower_diameter_m.is_finite()
            && self.lower_diameter_m > self.upper_diameter_m
            && self.lower_diameter_m < 0.06)
        {
            return Err(ConfigError::new(
                validate::join(path, "lower_diameter_m"),
                self.lower_diameter_m,
                "must exceed upper_diameter_m and be < 0.06",
            ));
        }
        validate::in_range(path, "boss_height_m", self.boss_height_m, 0.0, 0.02)?;
        validate::in_range(
            path,
            "orifice_diameter_m",
            self.orifice_diameter_m,
            1e-5,
            5e-3,
        )?;
        self.orifice_law
            .validate(&validate::join(path, "orifice_law"))?;
        validate::in_range(path, "clearance_m", self.clearance_m, 0.0, 2e-4)?;
        validate::in_range(path, "land_length_m", self.land_length_m, 1e-4, 0.05)?;
        // Spring: > 0 and at most 1e8 N/m (the reference springs: 54–60 N/mm), preload at most
        // 10 kN (54–60 N) — bounds against a unit slip, as for the valve stacks.
        validate::positive(
            path,
            "spring_stiffness_n_per_m",
            self.spring_stiffness_n_per_m,
        )?;
        validate::in_range(
            path,
            "spring_stiffness_n_per_m",
            self.spring_stiffness_n_per_m,
            0.0,
            1e8,
        )?;
        validate::in_range(path, "spring_preload_n", self.spring_preload_n, 0.0, 1e4)?;
        validate::in_range(path, "mass_kg", self.mass_kg, 0.0, 1.0)?;
        validate::in_range(path, "port_width_m", self.port_width_m, 1e-4, 0.1)?;
        validate::in_range(path, "port_height_m", self.port_height_m, 1e-5, 0.02)?;
        if !(self.travel_max_m.is_finite()
            && self.travel_max_m > self.boss_height_m
            && self.travel_max_m < 0.05)
        {
            return Err(ConfigError::new(
                validate::join(path, "travel_max_m"),
                self.travel_max_m,
                "must exceed boss_height_m and be < 0.05",
            ));
        }
        validate::in_range(
            path,
            "check_valve_area_m2",
            self.check_valve_area_m2,
            1e-9,
            1e-4,
        )?;
        validate::in_range(
            path,
            "check_valve_cracking_pa",
            self.check_valve_cracking_pa,
            0.0,
            10e5,
        )
    }
}

/// The compression FSD valve. Open, an FSD valve regulates the piston pressure difference at
/// `(F_pre + K_d z)/A1` (≈ 13 bar), so two identical valves give an open-phase force larger in
/// compression by `r = A_p/A_a` = 1.225 (5.2 against 4.1 kN); the reference's static loops
/// are symmetric with the valve open. Equal regulated forces need `(F_pre + K_d z)/A1`
/// smaller by `1/r` in compression; here the factor is split evenly between the drive face
/// and the spring: d_c1 × r^{1/4} (12.63 mm) and K_d, F_pre × r^{−1/2} (54.2 N/mm, 54.2 N).
/// A **design assumption departing from the reference damper's symmetric default** (the reference
/// study allows different settings; a real sample had them), and the split is a **calibration**:
/// the whole factor on d_c1 (13.28 mm) opens the compression valve faster (η_c − η_r up to +0.15)
/// and its larger drive face moves the loop at 4 mm / 5 Hz 3.2 % off the conventional one; the
/// whole factor on the spring slows it (η_c − η_r down to −0.1) and puts the 2 mm switch at 1.9 Hz.
/// Split evenly, η_c and η_r agree within 0.06 and every fact of the reference study holds.
pub fn default_compression_fsd() -> FsdParams {
    let b = FsdParams::default();
    let r = area_ratio();
    FsdParams {
        upper_diameter_m: b.upper_diameter_m * r.powf(0.25),
        spring_stiffness_n_per_m: b.spring_stiffness_n_per_m / r.sqrt(),
        spring_preload_n: b.spring_preload_n / r.sqrt(),
        ..b
    }
}

/// Parameters of the hydraulic double-cycle damper (the reference damper), with its two FSD
/// valves (used by the `fsd` model; ignored by `hydraulic`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(default, deny_unknown_fields)]
pub struct HydraulicParams {
    pub oil: OilParams,
    /// Discharge law of every orifice and valve opening (estimates to start from, not measured
    /// values).
    pub orifice: OrificeLaw,
    /// Piston diameter, m (reference damper: 70 mm).
    pub piston_diameter_m: f64,
    /// Rod diameter, m (reference damper: 30 mm).
    pub rod_diameter_m: f64,
    /// Inner (pressure) tube length, m (reference damper: 340 mm).
    pub inner_tube_length_m: f64,
    /// Axial length of the piston, m. Not disclosed: assumed 40 mm (it carries the valve
    /// stacks and both FSD valves).
    pub piston_length_m: f64,
    /// Dead volume connected to the rebound chamber (passages, valve cavities), m³. Not
    /// disclosed: assumed 10 cm³.
    pub rebound_dead_volume_m3: f64,
    /// Dead volume connected to the compression chamber (foot-valve body), m³. Not disclosed:
    /// assumed 20 cm³.
    pub compression_dead_volume_m3: f64,
    /// Constant bleed orifice in the piston, m (reference damper: 0.45 mm).
    pub bleed_diameter_m: f64,
    /// Piston rebound valve stages (reference damper, geometry calibrated).
    pub rebound_valves: Vec<ValveStage>,
    /// Piston compression valve stages (reference damper, geometry calibrated).
    pub compression_valves: Vec<ValveStage>,
    /// Time constant of the valve discs' opening and closing (first-order lag of the lift
    /// behind its static value), s. Not disclosed: assumed 1 ms, the squeeze-film damped
    /// response of shim/disc valves of this size.
    pub valve_time_constant_s: f64,
    /// Flow area of the head valve, rebound chamber ↔ reservoir, fully open, m². All damping
    /// valves are on the piston and the bottom has only the refill check valve (the
    /// reference's Fig. 6); continuity then needs an outlet for the rod volume in
    /// compression that stays shut in rebound. The head valve is that outlet: a check valve
    /// piloted by the piston pressure difference: shut while `p_r ≥ p_c` (rebound), opening
    /// (smoothstep) to this area as `p_c − p_r` rises to `head_valve_pilot_pa` (compression), so
    /// the rebound chamber stays at reservoir pressure in compression and the rod volume leaves
    /// without a damping drop of its own. Not disclosed: assumed 50 mm², as the foot valve
    /// (0 seals the rebound chamber: closed-form tests only).
    pub head_valve_area_m2: f64,
    /// Piston pressure difference `p_c − p_r` at which the head valve is fully open, Pa. Not
    /// disclosed: assumed 10 bar, below the ≈ 13 bar an open FSD valve regulates, so the head
    /// valve is fully open whenever the compression FSD valve is. Measured: ranges of 1–5 bar
    /// make Newton cycle at the valve's switching (1–8 failed iterations per bench point),
    /// 10 bar none. (A range centred on zero, opening already at small rebound forces, drains
    /// the rebound chamber at low speed: the rebound force collapses. Tried and rejected.)
    pub head_valve_pilot_pa: f64,
    /// Flow area of the foot (refill) check valve, reservoir → compression chamber, m². Not
    /// disclosed: assumed 50 mm², large enough that refill does not cavitate at 0.3 m/s.
    pub foot_valve_area_m2: f64,
    /// Cracking pressure of the foot check valve, Pa. Not disclosed: assumed 0.1 bar.
    pub foot_valve_cracking_pa: f64,
    /// Gas volume of the reservoir at the mounted (mid) stroke, m³. Not disclosed: assumed
    /// 0.3 L (an outer tube of ≈ 90 mm bore partly filled).
    pub reservoir_gas_volume_m3: f64,
    /// Oil volume in the reservoir at the mounted stroke, m³. Not disclosed: assumed 0.2 L,
    /// ten times the rod volume of a full ±25 mm stroke, so the reservoir never runs dry.
    pub reservoir_oil_volume_m3: f64,
    /// Reservoir pressure at the mounted stroke, Pa absolute. Not disclosed: assumed 2 bar,
    /// a lightly pressurised reservoir (railway yaw dampers run from unpressurised to a few
    /// bar).
    pub reservoir_pressure_pa: f64,
    /// Series stiffness of the two rubber end joints together, N/m. Not disclosed: assumed
    /// 20 MN/m (two joints of ≈ 40 MN/m each, typical yaw-damper end bushes).
    pub joint_stiffness_n_per_m: f64,
    /// The rebound FSD valve (reference damper).
    pub fsd_rebound: FsdParams,
    /// The compression FSD valve (reference damper; the default is [`default_compression_fsd`]).
    pub fsd_compression: FsdParams,
    /// Oil temperature: initial and ambient temperatures, heating, convection.
    pub thermal: ThermalParams,
    /// Largest internal integration step, s (measured, see the module docs).
    pub max_substep_s: f64,
    /// Local-error tolerance of the adaptive sub-steps on the chamber pressures, Pa.
    pub error_tolerance_pa: f64,
    /// Local-error tolerance on the auxiliary-piston travels, m.
    pub error_tolerance_m: f64,
}

impl Default for HydraulicParams {
    fn default() -> Self {
        Self {
            oil: OilParams::default(),
            orifice: OrificeLaw::default(),
            piston_diameter_m: 0.070,
            rod_diameter_m: 0.030,
            inner_tube_length_m: 0.340,
            piston_length_m: 0.040,
            rebound_dead_volume_m3: 10e-6,
            compression_dead_volume_m3: 20e-6,
            bleed_diameter_m: 0.45e-3,
            rebound_valves: default_rebound_valves(),
            compression_valves: default_compression_valves(),
            valve_time_constant_s: 1e-3,
            head_valve_area_m2: 50e-6,
            head_valve_pilot_pa: 10e5,
            foot_valve_area_m2: 50e-6,
            foot_valve_cracking_pa: 0.1e5,
            reservoir_gas_volume_m3: 0.3e-3,
            reservoir_oil_volume_m3: 0.2e-3,
            reservoir_pressure_pa: 2e5,
            joint_stiffness_n_per_m: 20e6,
            fsd_rebound: FsdParams::default(),
            fsd_compression: default_compression_fsd(),
            thermal: ThermalParams::default(),
            max_substep_s: 1e-3,
            error_tolerance_pa: 0.5e5,
            error_tolerance_m: 1e-5,
        }
    }
}

impl HydraulicParams {
    /// Full piston area, m².
    pub fn piston_area_m2(&self) -> f64 {
        super::fluid::circle_area(self.piston_diameter_m)
    }
    /// Rod area, m².
    pub fn rod_area_m2(&self) -> f64 {
        super::fluid::circle_area(self.rod_diameter_m)
    }
    /// Rebound annulus area, m².
    pub fn annulus_area_m2(&self) -> f64 {
        self.piston_area_m2() - self.rod_area_m2()
    }
}

impl Validate for HydraulicParams {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        let j = |f: &str| validate::join(path, f);
        self.oil.validate(&j("oil"))?;
        self.orifice.validate(&j("orifice"))?;
        validate::in_range(path, "piston_diameter_m", self.piston_diameter_m, 0.01, 0.3)?;
        // The absolute ranges of the fields checked against others (what an FMU's model
        // description states), then the relations.
        validate::positive(path, "rod_diameter_m", self.rod_diameter_m)?;
        validate::in_range(path, "rod_diameter_m", self.rod_diameter_m, 0.0, 0.3)?;
        validate::positive(path, "piston_length_m", self.piston_length_m)?;
        validate::in_range(path, "piston_length_m", self.piston_length_m, 0.0, 1.0)?;
        if !(self.rod_diameter_m.is_finite()
            && self.rod_diameter_m > 0.0
            && self.rod_diameter_m < self.piston_diameter_m)
        {
            return Err(ConfigError::new(
                j("rod_diameter_m"),
                self.rod_diameter_m,
                "must be > 0 and < piston_diameter_m",
            ));
        }
        validate::in_range(
            path,
            "inner_tube_length_m",
            self.inner_tube_length_m,
            0.05,
            2.0,
        )?;
        if !(self.piston_length_m.is_finite()
            && self.piston_length_m > 0.0
            && self.piston_length_m < 0.5 * self.inner_tube_length_m)
        {
            return Err(ConfigError::new(
                j("piston_length_m"),
                self.piston_length_m,
                "must be > 0 and < inner_tube_length_m / 2",
            ));
        }
        validate::in_range(
            path,
            "rebound_dead_volume_m3",
            self.rebound_dead_volume_m3,
            0.0,
            1e-2,
        )?;
        validate::in_range(
            path,
            "compression_dead_volume_m3",
            self.compression_dead_volume_m3,
            0.0,
            1e-2,
        )?;
        validate::in_range(path, "bleed_diameter_m", self.bleed_diameter_m, 0.0, 5e-3)?;
        for (name, v) in [
            ("rebound_valves", &self.rebound_valves),
            ("compression_valves", &self.compression_valves),
        ] {
            if v.len() > MAX_STAGES {
                return Err(ConfigError::new(
                    j(name),
                    v.len(),
                    format!("at most {MAX_STAGES} stages"),
                ));
            }
            for (i, s) in v.iter().enumerate() {
                s.validate(&format!("{}[{i}]", j(name)))?;
            }
        }
        validate::in_range(
            path,
            "valve_time_constant_s",
            self.valve_time_constant_s,
            1e-5,
            0.1,
        )?;
        validate::in_range(
            path,
            "head_valve_area_m2",
            self.head_valve_area_m2,
            0.0,
            1e-2,
        )?;
        validate::in_range(
            path,
            "head_valve_pilot_pa",
            self.head_valve_pilot_pa,
            1e3,
            50e5,
        )?;
        validate::in_range(
            path,
            "foot_valve_area_m2",
            self.foot_valve_area_m2,
            1e-7,
            1e-2,
        )?;
        validate::in_range(
            path,
            "foot_valve_cracking_pa",
            self.foot_valve_cracking_pa,
            0.0,
            5e5,
        )?;
        validate::in_range(
            path,
            "reservoir_gas_volume_m3",
            self.reservoir_gas_volume_m3,
            1e-6,
            0.1,
        )?;
        validate::in_range(
            path,
            "reservoir_oil_volume_m3",
            self.reservoir_oil_volume_m3,
            1e-6,
            0.1,
        )?;
        validate::in_range(
            path,
            "reservoir_pressure_pa",
            self.reservoir_pressure_pa,
            0.5e5,
            50e5,
        )?;
        validate::in_range(
            path,
            "joint_stiffness_n_per_m",
            self.joint_stiffness_n_per_m,
            1e5,
            1e10,
        )?;
        self.fsd_rebound.validate(&j("fsd_rebound"))?;
        self.fsd_compression.validate(&j("fsd_compression"))?;
        self.thermal.validate(&j("thermal"))?;
        validate::in_range(path, "max_substep_s", self.max_substep_s, 1e-6, 1e-3)?;
        validate::in_range(
            path,
            "error_tolerance_pa",
            self.error_tolerance_pa,
            1.0,
            1e6,
        )?;
        validate::in_range(
            path,
            "error_tolerance_m",
            self.error_tolerance_m,
            1e-10,
            1e-4,
        )
    }
}
