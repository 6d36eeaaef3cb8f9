//! The hydraulic damper model and its stiff-safe integrator (see the module docs of
//! [`crate::hydraulic`] for the equations).

use super::fluid::{Orifice, ShortOrifice, circle_area, fast_tanh};
use super::params::MAX_STAGES;
use super::params::{FsdParams, HydraulicParams, ValveStage};
use crate::{Damper, DamperSignals, StrokeInput};
use nalgebra::{SMatrix, SVector};

type Vec5 = SVector<f64, 5>;
type Mat5 = SMatrix<f64, 5, 5>;
/// Sensitivities of the unknowns to the step's two end inputs (columns: end stroke, end
/// velocity).
type Sens5 = SMatrix<f64, 5, 2>;
type Sens3 = SMatrix<f64, 3, 2>;
type SensLifts = SMatrix<f64, MAX_STAGES, 2>;

/// Indices of the unknowns of the implicit step.
const PR: usize = 0;
const PC: usize = 1;
const PRES: usize = 2;
const ZR: usize = 3;
const ZC: usize = 4;

/// Flow of an opening whose area and hydraulic diameter vary: `Q = A Cq_max tanh(c d_h u) u`.
/// Returns `(Q, ∂Q/∂Δp, ∂Q/∂A, ∂Q/∂d_h)`.
#[inline]
fn variable_flow(
    cq_max: f64,
    c: f64,
    two_over_rho: f64,
    area: f64,
    d_h: f64,
    dp: f64,
) -> (f64, f64, f64, f64) {
    let a = dp.abs();
    let u = (two_over_rho * a).sqrt();
    let k = c * d_h;
    let ku = k * u;
    if ku < 1e-6 {
        let g = cq_max * k * two_over_rho; // Q/A per Pa
        return (
            area * g * dp,
            area * g,
            g * dp,
            area * cq_max * c * two_over_rho * dp,
        );
    }
    let t = fast_tanh(ku);
    let s2 = 1.0 - t * t;
    let qa = cq_max * t * u; // per unit area, magnitude
    let dq_du = cq_max * (t + ku * s2);
    let dq_ddp = area * dq_du * two_over_rho / (2.0 * u);
    let dq_ddh = area * cq_max * s2 * c * u * u;
    let sg = dp.signum();
    (area * qa * sg, dq_ddp, qa * sg, dq_ddh * sg)
}

/// Static lift of a valve stage at pressure difference `dp` (m), the closed form
/// `clamp((Δp A_seat − F_pre)/k, 0, y_max)` with a rigid stop, continued beyond `y_max` as
/// `y_max + (Δp A_seat − F_pre − k y_max)/(k + k_stop)` with an elastic one: it opens at
/// `Δp = F_pre / A_seat`.
pub fn static_lift_m(stage: &ValveStage, dp_pa: f64) -> f64 {
    Stage { p: *stage }.static_lift(dp_pa).0
}

/// Precomputed geometry of one valve stage.
#[derive(Debug, Clone, Copy)]
struct Stage {
    p: ValveStage,
}

impl Stage {
    /// Static lift at opening pressure difference `dp` and d(lift)/d(dp).
    #[inline]
    fn static_lift(&self, dp: f64) -> (f64, f64) {
        let f = dp * self.p.seat_area_m2 - self.p.preload_n;
        let k = self.p.stiffness_n_per_m;
        let y = f / k;
        if y <= 0.0 {
            (0.0, 0.0)
        } else if y < self.p.lift_max_m {
            (y, self.p.seat_area_m2 / k)
        } else if self.p.stop_stiffness_n_per_m > 0.0 {
            let ks = k + self.p.stop_stiffness_n_per_m;
            (
                self.p.lift_max_m + (f - k * self.p.lift_max_m) / ks,
                self.p.seat_area_m2 / ks,
            )
        } else {
            (self.p.lift_max_m, 0.0)
        }
    }

    /// Upper bound of the lift: the stop with a rigid stop, none with an elastic one.
    #[inline]
    fn lift_bound(&self) -> f64 {
        if self.p.stop_stiffness_n_per_m > 0.0 {
            f64::INFINITY
        } else {
            self.p.lift_max_m
        }
    }
}

/// One FSD valve's precomputed constants.
#[derive(Debug, Clone, Copy)]
struct Fsd {
    p: FsdParams,
    a1: f64,
    a_ann: f64,
    orifice_area: f64,
    orifice: ShortOrifice,
    /// Clearance-gap conductance `π d_c2 c³ / (12 μ L)`, m³/(s·Pa).
    leak: f64,
    check_d: f64,
}

impl Fsd {
    fn new(p: FsdParams, hp: &HydraulicParams) -> Self {
        let a1 = circle_area(p.upper_diameter_m);
        Self {
            p,
            a1,
            a_ann: circle_area(p.lower_diameter_m) - a1,
            orifice_area: circle_area(p.orifice_diameter_m),
            orifice: ShortOrifice::new(&p.orifice_law, &hp.oil, p.orifice_diameter_m),
            leak: std::f64::consts::PI * p.lower_diameter_m * p.clearance_m.powi(3)
                / (12.0 * hp.oil.viscosity_pa_s * p.land_length_m),
            check_d: (4.0 * p.check_valve_area_m2 / std::f64::consts::PI).sqrt(),
        }
    }

    /// Second-chamber pressure above the downstream chamber from the force balance of the
    /// (massless) auxiliary piston: `P = (Δp_drive A1 − F_pre − K_d z)/A_ann`.
    #[inline]
    fn second_chamber_dp(&self, drive: f64, z: f64) -> f64 {
        (drive * self.a1 - self.p.spring_preload_n - self.p.spring_stiffness_n_per_m * z)
            / self.a_ann
    }

    /// Travel rate `ż` and its derivatives with respect to the drive pressure and z:
    /// outflow through the constant orifice when P > 0, inflow through orifice and check
    /// valve when P < 0.
    #[inline]
    fn rate(&self, hp: &Consts, drive: f64, z: f64) -> (f64, f64, f64) {
        let pp = self.second_chamber_dp(drive, z);
        let (uq, duq) = self.orifice.unit_flow(pp);
        let mut q = self.orifice_area * uq + self.leak * pp;
        let mut dq = self.orifice_area * duq + self.leak;
        let s = -pp - self.p.check_valve_cracking_pa;
        if s > 0.0 {
            let (qc, dqc, _, _) = variable_flow(
                hp.cq_max,
                hp.c,
                hp.two_over_rho,
                self.p.check_valve_area_m2,
                self.check_d,
                s,
            );
            q -= qc;
            dq += dqc; // d(−qc)/dP = +dqc (s = −P − crack)
        }
        let g = q / self.a_ann;
        let dg_dp = dq / self.a_ann;
        (
            g,
            dg_dp * self.a1 / self.a_ann,
            -dg_dp * self.p.spring_stiffness_n_per_m / self.a_ann,
        )
    }

    /// Bypass port area and hydraulic diameter at travel z, with d/dz of both.
    #[inline]
    fn port(&self, z: f64) -> (f64, f64, f64, f64) {
        let w = self.p.port_width_m;
        let s = z - self.p.boss_height_m;
        if s <= 0.0 {
            return (0.0, 0.0, 0.0, 0.0);
        }
        let (s, ds) = if s >= self.p.port_height_m {
            (self.p.port_height_m, 0.0)
        } else {
            (s, 1.0)
        };
        let dh = 2.0 * w * s / (w + s);
        let ddh = 2.0 * w * w / ((w + s) * (w + s));
        (w * s, w * ds, dh, ddh * ds)
    }
}

/// Constants shared by every opening.
#[derive(Debug, Clone, Copy)]
struct Consts {
    cq_max: f64,
    /// `2/(ν λ_crit)`: `Cq = Cq_max tanh(c d_h u)`.
    c: f64,
    two_over_rho: f64,
}

/// Valve lifts of one stack (unused entries stay 0).
type Lifts = [f64; MAX_STAGES];

/// Integration state at one instant.
#[derive(Debug, Clone, Copy)]
struct State {
    m: [f64; 3],
    u: Vec5,
    y_reb: Lifts,
    y_comp: Lifts,
}

/// Forward sensitivities of one integration state to the coupling step's end stroke and end
/// velocity (the two inputs the interface Jacobian is taken over): the discrete BDF2 recursion
/// differentiated, every substep's Newton solution by the implicit function theorem.
#[derive(Debug, Clone, Copy)]
struct SensState {
    m: Sens3,
    u: Sens5,
    y_reb: SensLifts,
    y_comp: SensLifts,
}

impl SensState {
    fn zero() -> Self {
        Self {
            m: Sens3::zeros(),
            u: Sens5::zeros(),
            y_reb: SensLifts::zeros(),
            y_comp: SensLifts::zeros(),
        }
    }
}

/// A valve stage's terms of the sensitivities, where its lift is inside its bounds: ∂Q/∂y and
/// the static lift's slope d y_s / d(opening Δp).
#[derive(Debug, Clone, Copy)]
struct StageSens {
    dq_dy: f64,
    dys: f64,
}

/// The inputs of one substep's sensitivities besides the factorisation.
struct Lin<'a> {
    x: f64,
    dx: [f64; 2],
    cache: &'a SensCache,
    bh: f64,
    lag: f64,
    active: [bool; 2],
    /// The coupling step's last substep: only the unknowns' sensitivities are needed.
    last: bool,
}

/// What the sensitivities need from the last residual evaluation of a substep (at the iterate
/// whose factorisation they use): the equation of state's slopes and the valve stages' terms.
#[derive(Debug, Clone, Copy, Default)]
struct SensCache {
    sr: f64,
    dsr: f64,
    sc: f64,
    dsc: f64,
    dmres: f64,
    reb: [Option<StageSens>; MAX_STAGES],
    comp: [Option<StageSens>; MAX_STAGES],
}

/// The hydraulic double-cycle damper, with (`fsd`) or without (`hydraulic`) the two FSD
/// valves.
#[derive(Debug, Clone)]
pub struct HydraulicDamper {
    p: HydraulicParams,
    with_fsd: bool,
    name: &'static str,
    k: Consts,
    a_p: f64,
    a_r: f64,
    a_a: f64,
    v_r0: f64,
    v_c0: f64,
    p_atm: f64,
    bleed: Orifice,
    bleed_area: f64,
    foot: Orifice,
    head: Orifice,
    reb: Vec<Stage>,
    comp: Vec<Stage>,
    fsd_r: Fsd,
    fsd_c: Fsd,
    /// Reservoir: total volume (oil + gas) and the gas law constants.
    res_total_m3: f64,
    cur: State,
    prev: State,
    /// Sensitivities of `cur` and `prev` within the current coupling step, when
    /// [`Damper::step_with_jacobian`] asked for them (`None` in a plain step).
    sens: Option<(SensState, SensState)>,
    /// No substep of the current coupling step accepted yet: the sensitivities are still 0.
    sens_fresh: bool,
    /// Previous substep length (0 before the first step: backward Euler start).
    h_prev: f64,
    stroke_m: f64,
    piston_stroke_m: f64,
    fsd_flow: [f64; 2],
    /// Newton statistics: iterations and substeps since construction.
    pub newton_iterations: u64,
    pub substeps: u64,
    /// Substeps whose Newton iteration hit the iteration limit.
    pub newton_failures: u64,
    /// Substeps rejected by the error estimate and retried shorter.
    pub rejected_substeps: u64,
    /// Next substep length to try, s.
    h_next: f64,
    /// The oil at its reference temperature (the configured properties).
    oil_ref: super::fluid::OilParams,
    /// Oil (and damper) temperature, °C.
    temp_c: f64,
    /// Heat capacity of oil, tube and housing, J/K.
    heat_capacity_j_per_k: f64,
    /// Convective conductance h A_s, W/K.
    conductance_w_per_k: f64,
    /// Energy dissipated (work done on the damper), convected and radiated to ambient since the
    /// start, J.
    dissipated_j: f64,
    convected_j: f64,
    radiated_j: f64,
}

impl HydraulicDamper {
    /// Builds the damper; `with_fsd = false` gives the conventional damper (`hydraulic`).
    /// The parameters must have been validated.
    pub fn new(p: HydraulicParams, with_fsd: bool) -> Self {
        let a_p = p.piston_area_m2();
        let a_r = p.rod_area_m2();
        let a_a = a_p - a_r;
        let chamber_len = 0.5 * (p.inner_tube_length_m - p.piston_length_m);
        let nu = p.oil.kinematic_viscosity_m2_per_s();
        let k = Consts {
            cq_max: p.orifice.cq_max,
            c: 2.0 / (nu * p.orifice.critical_flow_number),
            two_over_rho: 2.0 / p.oil.density_kg_per_m3,
        };
        let foot_d = (4.0 * p.foot_valve_area_m2 / std::f64::consts::PI).sqrt();
        let head_d = (4.0 * p.head_valve_area_m2 / std::f64::consts::PI).sqrt();
        let mut d = Self {
            with_fsd,
            name: if with_fsd { "fsd" } else { "hydraulic" },
            k,
            a_p,
            a_r,
            a_a,
            v_r0: a_a * chamber_len + p.rebound_dead_volume_m3,
            v_c0: a_p * chamber_len + p.compression_dead_volume_m3,
            p_atm: p.oil.reference_pressure_pa,
            bleed: Orifice::new(&p.orifice, &p.oil, p.bleed_diameter_m),
            bleed_area: circle_area(p.bleed_diameter_m),
            foot: Orifice::new(&p.orifice, &p.oil, foot_d),
            head: Orifice::new(&p.orifice, &p.oil, head_d),
            reb: p.rebound_valves.iter().map(|&s| Stage { p: s }).collect(),
            comp: p
                .compression_valves
                .iter()
                .map(|&s| Stage { p: s })
                .collect(),
            fsd_r: Fsd::new(p.fsd_rebound, &p),
            fsd_c: Fsd::new(p.fsd_compression, &p),
            res_total_m3: 0.0,
            cur: State {
                m: [0.0; 3],
                u: Vec5::zeros(),
                y_reb: [0.0; MAX_STAGES],
                y_comp: [0.0; MAX_STAGES],
            },
            prev: State {
                m: [0.0; 3],
                u: Vec5::zeros(),
                y_reb: [0.0; MAX_STAGES],
                y_comp: [0.0; MAX_STAGES],
            },
            sens: None,
            sens_fresh: true,
            h_prev: 0.0,
            stroke_m: 0.0,
            piston_stroke_m: 0.0,
            fsd_flow: [0.0; 2],
            newton_iterations: 0,
            substeps: 0,
            newton_failures: 0,
            rejected_substeps: 0,
            h_next: 1e-5,
            oil_ref: p.oil,
            temp_c: p.oil.temperature.reference_temperature_c,
            heat_capacity_j_per_k: 0.0,
            conductance_w_per_k: p.thermal.convection_coefficient_w_per_m2_k()
                * p.thermal.surface_area_m2,
            dissipated_j: 0.0,
            convected_j: 0.0,
            radiated_j: 0.0,
            p,
        };
        d.initialize(0.0, 0.0);
        d
    }

    /// Sets the oil temperature, °C: the oil properties at that temperature and every constant
    /// derived from them (orifice laws, FSD orifices and clearance gaps).
    pub fn set_temperature(&mut self, t_c: f64) {
        self.temp_c = t_c;
        let oil = self.oil_ref.at_temperature(t_c);
        self.p.oil = oil;
        let p = &self.p;
        self.k = Consts {
            cq_max: p.orifice.cq_max,
            c: 2.0 / (oil.kinematic_viscosity_m2_per_s() * p.orifice.critical_flow_number),
            two_over_rho: 2.0 / oil.density_kg_per_m3,
        };
        self.bleed = Orifice::new(&p.orifice, &oil, p.bleed_diameter_m);
        let area_d = |a: f64| (4.0 * a / std::f64::consts::PI).sqrt();
        self.foot = Orifice::new(&p.orifice, &oil, area_d(p.foot_valve_area_m2));
        self.head = Orifice::new(&p.orifice, &oil, area_d(p.head_valve_area_m2));
        self.fsd_r = Fsd::new(p.fsd_rebound, p);
        self.fsd_c = Fsd::new(p.fsd_compression, p);
    }

    /// Oil temperature, °C.
    pub fn oil_temperature_c(&self) -> f64 {
        self.temp_c
    }

    /// Heat capacity of oil, pressure tube and housing, J/K.
    pub fn heat_capacity_j_per_k(&self) -> f64 {
        self.heat_capacity_j_per_k
    }

    /// Convective conductance to ambient `h(v_air) A_s`, W/K.
    pub fn convective_conductance_w_per_k(&self) -> f64 {
        self.conductance_w_per_k
    }

    /// Work done on the damper, heat convected and heat radiated to ambient since `initialize`, J.
    pub fn energy_balance_j(&self) -> (f64, f64, f64) {
        (self.dissipated_j, self.convected_j, self.radiated_j)
    }

    /// The parameters.
    pub fn params(&self) -> &HydraulicParams {
        &self.p
    }

    /// Hydraulic force on the rod, N, tension positive: `p_r A_a − p_c A_p + p_atm A_r`.
    #[inline]
    fn hydraulic_force(&self, u: &Vec5) -> f64 {
        u[PR] * self.a_a - u[PC] * self.a_p + self.p_atm * self.a_r
    }

    /// Chamber volumes (rebound, compression) at piston stroke `xp` and aux travels.
    #[inline]
    fn volumes(&self, xp: f64, zr: f64, zc: f64) -> (f64, f64) {
        let dz = self.fsd_r.a1 * zr - self.fsd_c.a1 * zc;
        (
            self.v_r0 - self.a_a * xp + dz,
            self.v_c0 + self.a_p * xp - dz,
        )
    }

    /// d(V_r)/du and d(V_c)/du of the two chambers' volumes with respect to the unknowns
    /// (p_r, p_c, p_res, z_r, z_c): the piston moves by −F/k_j with the force, the auxiliary
    /// pistons' travel changes the volumes by their areas.
    #[inline]
    fn volume_slopes(&self) -> ([f64; 5], [f64; 5]) {
        let kj = self.p.joint_stiffness_n_per_m;
        (
            [
                self.a_a * self.a_a / kj,
                -self.a_a * self.a_p / kj,
                0.0,
                self.fsd_r.a1,
                -self.fsd_c.a1,
            ],
            [
                -self.a_p * self.a_a / kj,
                self.a_p * self.a_p / kj,
                0.0,
                -self.fsd_r.a1,
                self.fsd_c.a1,
            ],
        )
    }

    /// Oil mass of the reservoir at pressure `p` and d/dp.
    #[inline]
    fn reservoir_mass(&self, p: f64) -> (f64, f64) {
        let n = self.p.oil.polytropic_index;
        let vg = self.p.reservoir_gas_volume_m3 * (self.p.reservoir_pressure_pa / p).powf(1.0 / n);
        let dvg = -vg / (n * p);
        let (v, dv) = self.p.oil.specific_volume(p);
        let m = (self.res_total_m3 - vg) / v;
        (m, (-dvg) / v - m * dv / v)
    }

    /// Total oil mass in the damper, kg (conserved by the integrator).
    pub fn oil_mass_kg(&self) -> f64 {
        self.cur.m.iter().sum()
    }

    /// Oil masses implied by the current pressures and volumes through the equation of state
    /// (equal to [`Self::chamber_masses_kg`] to the Newton tolerance), kg.
    pub fn masses_from_pressures_kg(&self) -> [f64; 3] {
        let u = &self.cur.u;
        let (vr, vc) = self.volumes(self.piston_stroke_m, u[ZR], u[ZC]);
        [
            vr / self.p.oil.specific_volume(u[PR]).0,
            vc / self.p.oil.specific_volume(u[PC]).0,
            self.reservoir_mass(u[PRES]).0,
        ]
    }

    /// Volumes of the rebound and compression chambers, m³.
    pub fn chamber_volumes_m3(&self) -> (f64, f64) {
        let u = &self.cur.u;
        self.volumes(self.piston_stroke_m, u[ZR], u[ZC])
    }

    /// Oil masses of the rebound, compression chambers and reservoir, kg.
    pub fn chamber_masses_kg(&self) -> [f64; 3] {
        self.cur.m
    }

    /// Flow r → reservoir through the piloted head valve and its derivatives with respect to
    /// `(p_r, p_c, p_res)`: area `A_h S((p_c − p_r)/p_pilot)` with the smoothstep
    /// `S(s) = s²(3 − 2s)` on 0…1 (shut for `p_c ≤ p_r`, fully open from
    /// `p_c − p_r = p_pilot`), orifice law on `p_r − p_res`.
    #[inline]
    fn head_flow(&self, pr: f64, pc: f64, pres: f64) -> (f64, f64, f64, f64) {
        let s = (pc - pr) / self.p.head_valve_pilot_pa;
        if s <= 0.0 {
            return (0.0, 0.0, 0.0, 0.0);
        }
        let (uq, duq) = self.head.unit_flow(pr - pres);
        let a_full = self.p.head_valve_area_m2;
        // Smoothstep opening (C¹: no kink for Newton at either end of the pilot range).
        let (a, da) = if s >= 1.0 {
            (a_full, 0.0)
        } else {
            (
                a_full * s * s * (3.0 - 2.0 * s),
                a_full * 6.0 * s * (1.0 - s) / self.p.head_valve_pilot_pa,
            )
        };
        let q = a * uq;
        (q, a * duq - da * uq, da * uq, -a * duq)
    }

    /// Lifted valve flow: lift from the lag law, then the curtain flow. Returns
    /// (Q, dQ/d(dp), the stage's sensitivity terms) with `dp` the pressure drop across the valve
    /// and `open_dp` the pressure difference that opens it (±dp).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn stage_flow(
        &self,
        s: &Stage,
        scale: f64,
        hist: f64,
        lag: f64,
        dp: f64,
        open_sign: f64,
    ) -> (f64, f64, Option<StageSens>) {
        let (ys, dys) = s.static_lift(open_sign * dp);
        let raw = (hist + lag * ys) / (1.0 + lag);
        let y = raw.clamp(0.0, s.lift_bound());
        if y <= 0.0 {
            return (0.0, 0.0, None);
        }
        let dy = lag / (1.0 + lag) * dys * open_sign;
        let per = s.p.flow_perimeter_m * scale;
        let (q, dq, dqa, dqd) = variable_flow(
            self.k.cq_max,
            self.k.c,
            self.k.two_over_rho,
            per * y,
            2.0 * y,
            dp,
        );
        let dq_dy = dqa * per + dqd * 2.0;
        let sens = (raw < s.lift_bound()).then_some(StageSens { dq_dy, dys });
        (q, dq + dq_dy * dy, sens)
    }

    /// Residual and Jacobian of the implicit step at unknowns `u` for stroke `x`.
    /// `hist_*` are the BDF history terms, `bh` = β h, `lag` = β h / τ.
    #[allow(clippy::too_many_arguments)]
    fn residual(
        &self,
        u: &Vec5,
        x: f64,
        hist_m: &[f64; 3],
        hist_z: [f64; 2],
        hist_y: (&[f64], &[f64]),
        bh: f64,
        lag: f64,
        jac: &mut Mat5,
        mut cache: Option<&mut SensCache>,
    ) -> Vec5 {
        let (pr, pc, pres, zr, zc) = (u[PR], u[PC], u[PRES], u[ZR], u[ZC]);
        let oil = &self.p.oil;
        let kj = self.p.joint_stiffness_n_per_m;
        let rho = oil.density_kg_per_m3;
        let xp = x - self.hydraulic_force(u) / kj;
        let (vr, vc) = self.volumes(xp, zr, zc);
        let (sr, dsr) = oil.specific_volume(pr);
        let (sc, dsc) = oil.specific_volume(pc);
        let mr = vr / sr;
        let mc = vc / sc;
        let (dvr, dvc) = self.volume_slopes();
        let (mres, dmres) = self.reservoir_mass(pres);
        if let Some(c) = cache.as_deref_mut() {
            (c.sr, c.dsr, c.sc, c.dsc, c.dmres) = (sr, dsr, sc, dsc, dmres);
        }

        // Piston flow r → c.
        let d = pr - pc;
        let (qb, dqb) = {
            let (q, dq) = self.bleed.unit_flow(d);
            (q * self.bleed_area, dq * self.bleed_area)
        };
        let mut q_pc = qb;
        let mut dq_pc_dd = dqb;
        for (i, s) in self.reb.iter().enumerate() {
            let (q, dq, st) = self.stage_flow(s, 1.0, hist_y.0[i], lag, d, 1.0);
            q_pc += q;
            dq_pc_dd += dq;
            if let Some(c) = cache.as_deref_mut() {
                c.reb[i] = st;
            }
        }
        for (i, s) in self.comp.iter().enumerate() {
            let (q, dq, st) = self.stage_flow(s, 1.0, hist_y.1[i], lag, d, -1.0);
            q_pc += q;
            dq_pc_dd += dq;
            if let Some(c) = cache.as_deref_mut() {
                c.comp[i] = st;
            }
        }
        let mut dq_pc_dzr = 0.0;
        let mut dq_pc_dzc = 0.0;
        let mut gr = (0.0, 0.0, 0.0);
        let mut gc = (0.0, 0.0, 0.0);
        if self.with_fsd {
            for (f, zz, dqz) in [
                (&self.fsd_r, zr, &mut dq_pc_dzr),
                (&self.fsd_c, zc, &mut dq_pc_dzc),
            ] {
                let (a, da, dh, ddh) = f.port(zz);
                if a > 0.0 {
                    let (q, dq, dqa, dqd) =
                        variable_flow(self.k.cq_max, self.k.c, self.k.two_over_rho, a, dh, d);
                    q_pc += q;
                    dq_pc_dd += dq;
                    *dqz = dqa * da + dqd * ddh;
                }
            }
            gr = self.fsd_r.rate(&self.k, d, zr);
            gc = self.fsd_c.rate(&self.k, -d, zc);
            gc.1 = -gc.1; // drive = −d
        }
        // Piloted head valve r → reservoir (the rod volume in compression).
        let (q_head, dqh_pr, dqh_pc, dqh_pres) = self.head_flow(pr, pc, pres);
        // Foot check valve reservoir → c.
        let sf = pres - pc - self.p.foot_valve_cracking_pa;
        let (q_foot, dq_foot) = if sf > 0.0 {
            let (q, dq) = self.foot.unit_flow(sf);
            (
                q * self.p.foot_valve_area_m2,
                dq * self.p.foot_valve_area_m2,
            )
        } else {
            (0.0, 0.0)
        };

        let mut r = Vec5::zeros();
        r[0] = mr - hist_m[0] + bh * rho * (q_pc + q_head);
        r[1] = mc - hist_m[1] - bh * rho * (q_pc + q_foot);
        r[2] = mres - hist_m[2] - bh * rho * (q_head - q_foot);
        r[3] = zr - hist_z[0] - bh * gr.0;
        r[4] = zc - hist_z[1] - bh * gc.0;

        // Jacobian.
        jac.fill(0.0);
        for j in 0..5 {
            jac[(0, j)] = dvr[j] / sr;
            jac[(1, j)] = dvc[j] / sc;
        }
        jac[(0, PR)] -= mr * dsr / sr;
        jac[(1, PC)] -= mc * dsc / sc;
        jac[(2, PRES)] = dmres;
        // q_pc: d/dpr = dq_pc_dd, d/dpc = −dq_pc_dd, d/dzr, d/dzc.
        let dq_pc = [dq_pc_dd, -dq_pc_dd, 0.0, dq_pc_dzr, dq_pc_dzc];
        let dq_head_u = [dqh_pr, dqh_pc, dqh_pres, 0.0, 0.0];
        let dq_foot_u = [0.0, -dq_foot, dq_foot, 0.0, 0.0];
        for j in 0..5 {
            jac[(0, j)] += bh * rho * (dq_pc[j] + dq_head_u[j]);
            jac[(1, j)] -= bh * rho * (dq_pc[j] + dq_foot_u[j]);
            jac[(2, j)] -= bh * rho * (dq_head_u[j] - dq_foot_u[j]);
        }
        jac[(3, ZR)] = 1.0;
        jac[(4, ZC)] = 1.0;
        if self.with_fsd {
            jac[(3, PR)] -= bh * gr.1;
            jac[(3, PC)] += bh * gr.1;
            jac[(3, ZR)] -= bh * gr.2;
            jac[(4, PR)] -= bh * gc.1;
            jac[(4, PC)] += bh * gc.1;
            jac[(4, ZC)] -= bh * gc.2;
        }
        r
    }

    /// One implicit substep of length h to stroke `x`: variable-step BDF2 (backward Euler on
    /// the first step after initialisation).
    /// Returns the scaled local-error estimate (≤ 1: accept) and whether Newton converged.
    ///
    /// `dx` is the derivative of `x` with respect to the coupling step's end stroke and end
    /// velocity; with sensitivities on (`self.sens`), the substep's are returned
    /// ([`Self::propagate_sensitivities`], at the Newton solution with its factorisation) for
    /// the caller to keep if it accepts the substep. `last`: the coupling step's last substep
    /// (only the unknowns' sensitivities are needed there).
    fn substep(
        &mut self,
        x: f64,
        dx: [f64; 2],
        h: f64,
        last: bool,
    ) -> (f64, bool, Option<SensState>) {
        let (a1, a2, b) = if self.h_prev > 0.0 {
            let w = h / self.h_prev;
            (
                (1.0 + w).powi(2) / (1.0 + 2.0 * w),
                -w * w / (1.0 + 2.0 * w),
                (1.0 + w) / (1.0 + 2.0 * w),
            )
        } else {
            (1.0, 0.0, 1.0)
        };
        let hist_m = std::array::from_fn(|i| a1 * self.cur.m[i] + a2 * self.prev.m[i]);
        let hist_z = [
            a1 * self.cur.u[ZR] + a2 * self.prev.u[ZR],
            a1 * self.cur.u[ZC] + a2 * self.prev.u[ZC],
        ];
        let hist =
            |c: &Lifts, p: &Lifts| -> Lifts { std::array::from_fn(|i| a1 * c[i] + a2 * p[i]) };
        let hy_r = hist(&self.cur.y_reb, &self.prev.y_reb);
        let hy_c = hist(&self.cur.y_comp, &self.prev.y_comp);
        let bh = b * h;
        let lag = bh / self.p.valve_time_constant_s;

        // Predictor: linear extrapolation.
        let mut u = if self.h_prev > 0.0 {
            self.cur.u + (self.cur.u - self.prev.u) * (h / self.h_prev)
        } else {
            self.cur.u
        };
        let predicted = u;
        let z_max = [self.fsd_r.p.travel_max_m, self.fsd_c.p.travel_max_m];
        let pfloor = 0.5 * self.p.oil.vapour_pressure_pa;
        for k in 0..3 {
            u[k] = u[k].max(pfloor);
        }
        for (i, k) in [ZR, ZC].into_iter().enumerate() {
            u[k] = u[k].clamp(0.0, z_max[i]);
        }
        let mut jac = Mat5::zeros();
        let mut converged = false;
        // The last iteration's factorisation and active bounds, for the sensitivities.
        let mut active = [false; 2];
        let mut cache = SensCache::default();
        // The sensitivities' history (None while it is zero: the first substep of a step).
        let sens_hist = self
            .sens
            .filter(|_| !self.sens_fresh)
            .map(|(sc, sp)| SensState {
                m: sc.m * a1 + sp.m * a2,
                u: sc.u * a1 + sp.u * a2,
                y_reb: sc.y_reb * a1 + sp.y_reb * a2,
                y_comp: sc.y_comp * a1 + sp.y_comp * a2,
            });
        let mut sens_next = None;
        for it in 0..40 {
            self.newton_iterations += 1;
            // Newton can cycle between the kinks of the valve laws: damp late iterations.
            let damping = if it < 8 {
                1.0
            } else if it < 20 {
                0.5
            } else {
                0.25
            };
            let mut r = self.residual(
                &u,
                x,
                &hist_m,
                hist_z,
                (&hy_r, &hy_c),
                bh,
                lag,
                &mut jac,
                self.sens.is_some().then_some(&mut cache),
            );
            // End stops of the auxiliary pistons: an active bound replaces the equation.
            for (i, k) in [ZR, ZC].into_iter().enumerate() {
                let at_low = u[k] <= 0.0 && r[k] >= 0.0;
                let at_high = u[k] >= z_max[i] && r[k] <= 0.0;
                active[i] = !self.with_fsd || at_low || at_high;
                if active[i] {
                    r[k] = 0.0;
                    for j in 0..5 {
                        jac[(k, j)] = 0.0;
                    }
                    jac[(k, k)] = 1.0;
                }
            }
            let lu = jac.lu();
            let Some(du) = lu.solve(&r) else { break };
            let mut done = true;
            for k in 0..3 {
                let step = -du[k] * damping;
                // Limit pressure steps to keep Newton inside the physical range.
                let lim = 0.5 * u[k].max(1e5) + 20e5;
                let step = step.clamp(-lim, lim);
                // Quadratic convergence: an update this small leaves an error far below it.
                if step.abs() > 1e-4 * (u[k].abs() + 1e5) {
                    done = false;
                }
                u[k] = (u[k] + step).max(pfloor);
            }
            for (i, k) in [ZR, ZC].into_iter().enumerate() {
                let step = -du[k] * damping;
                if step.abs() > 1e-9 {
                    done = false;
                }
                u[k] = (u[k] + step).clamp(0.0, z_max[i]);
            }
            if self.sens.is_some() && (done || it == 39) {
                let l = Lin {
                    x,
                    dx,
                    cache: &cache,
                    bh,
                    lag,
                    active,
                    last,
                };
                sens_next = Some(self.propagate_sensitivities(&u, sens_hist.as_ref(), &l, &lu));
            }
            if done {
                converged = true;
                break;
            }
        }
        if !converged {
            self.newton_failures += 1;
        }
        self.substeps += 1;

        // Accept: masses by the conservative update, valve lifts from the lag law.
        let d = u[PR] - u[PC];
        let lift = |stages: &[Stage], hist: &Lifts, dp: f64| -> Lifts {
            std::array::from_fn(|i| {
                stages.get(i).map_or(0.0, |s| {
                    ((hist[i] + lag * s.static_lift(dp).0) / (1.0 + lag)).clamp(0.0, s.lift_bound())
                })
            })
        };
        let y_reb = lift(&self.reb, &hy_r, d);
        let y_comp = lift(&self.comp, &hy_c, -d);
        // Flows at the solution for the conservative mass update.
        let flows = self.flows(&u, &y_reb, &y_comp);
        let rho = self.p.oil.density_kg_per_m3;
        let m_new = [
            hist_m[0] - bh * rho * (flows.q_pc + flows.q_head),
            hist_m[1] + bh * rho * (flows.q_pc + flows.q_foot),
            hist_m[2] + bh * rho * (flows.q_head - flows.q_foot),
        ];
        let new = State {
            m: m_new,
            u,
            y_reb,
            y_comp,
        };
        // Local error estimate of BDF2 from the distance between the linear predictor and the
        // corrector (Milne's device; the predictor error is ≈ 3× the corrector's at constant
        // step). On the first step after a start the predictor is constant: use backward
        // Euler's estimate, half the distance.
        let c = if self.h_prev > 0.0 { 1.0 / 3.0 } else { 0.5 };
        let tol_p = self.p.error_tolerance_pa;
        let tol_z = self.p.error_tolerance_m;
        let mut err: f64 = 0.0;
        for k in 0..3 {
            err = err.max(c * (u[k] - predicted[k]).abs() / tol_p);
        }
        if self.with_fsd {
            for k in [ZR, ZC] {
                err = err.max(c * (u[k] - predicted[k]).abs() / tol_z);
            }
        }
        self.prev = std::mem::replace(&mut self.cur, new);
        self.h_prev = h;
        self.stroke_m = x;
        self.piston_stroke_m = x - self.hydraulic_force(&u) / self.p.joint_stiffness_n_per_m;
        self.fsd_flow = flows.fsd;
        (err, converged, sens_next)
    }

    /// The sensitivities of the accepted substep state `new` (stroke `x`, `dx` its derivatives
    /// with respect to the step's end stroke and end velocity), from those of the BDF history
    /// `hist` (the same combination of the last two states as the history terms) and `cache`
    /// (the last residual evaluation's slopes, at the same iterate as the factorisation). The implicit
    /// function theorem on the substep's residual R(u; x, m_hist, z_hist, y_hist) = 0:
    /// `∂R/∂u · du = −(∂R/∂x dx + ∂R/∂hist · dhist)`, with ∂R/∂u the last Newton iteration's own
    /// factorisation (one back-substitution per input; that iterate is within the Newton
    /// tolerance of the solution, 1e-4 relative). An auxiliary piston at an end stop has du = 0.
    /// Then the valve lifts through their lag law and the masses through the equation of state
    /// (equal to the conservative update at the solution). The step sequence is taken as fixed
    /// (a perturbation too small to change the error controller's choices), the temperature as
    /// constant over the step.
    fn propagate_sensitivities(
        &self,
        u: &Vec5,
        hist: Option<&SensState>,
        l: &Lin,
        lu: &nalgebra::LU<f64, nalgebra::Const<5>, nalgebra::Const<5>>,
    ) -> SensState {
        let (x, dx, cache, bh, lag) = (l.x, l.dx, l.cache, l.bh, l.lag);
        let rho = self.p.oil.density_kg_per_m3;
        let (sr, dsr, sc, dsc) = (cache.sr, cache.dsr, cache.sc, cache.dsc);
        let dr_dx = [-self.a_a / sr, self.a_p / sc];
        let mut b = Sens5::zeros();
        for j in 0..2 {
            b[(0, j)] = -dr_dx[0] * dx[j];
            b[(1, j)] = -dr_dx[1] * dx[j];
        }
        if let Some(hist) = hist {
            for j in 0..2 {
                // ∂R/∂hist_y of a stage: bh ρ ∂Q/∂y · ∂y/∂hist where its lift is inside its
                // bounds.
                let mut g = 0.0;
                for i in 0..MAX_STAGES {
                    if let Some(t) = cache.reb[i] {
                        g += t.dq_dy * hist.y_reb[(i, j)];
                    }
                    if let Some(t) = cache.comp[i] {
                        g += t.dq_dy * hist.y_comp[(i, j)];
                    }
                }
                let g = g * bh * rho / (1.0 + lag);
                b[(0, j)] += hist.m[(0, j)] - g;
                b[(1, j)] += hist.m[(1, j)] + g;
                b[(2, j)] = hist.m[(2, j)];
                for (i, k) in [ZR, ZC].into_iter().enumerate() {
                    b[(k, j)] = if l.active[i] { 0.0 } else { hist.u[(k, j)] };
                }
            }
        }
        let du = if hist.is_none() && dx[1] == 0.0 {
            // A step's only substep: the end velocity does not enter (∂x/∂v_end = 0 at its end),
            // one right-hand side.
            let mut du = Sens5::zeros();
            if let Some(c) = lu.solve(&b.column(0).into_owned()) {
                du.set_column(0, &c);
            }
            du
        } else {
            lu.solve(&b).unwrap_or_else(Sens5::zeros)
        };
        let mut out = SensState {
            u: du,
            ..SensState::zero()
        };
        if l.last {
            // The step's last substep: only the force's sensitivity (from u) is read.
            return out;
        }
        let zero = SensState::zero();
        let hist = hist.unwrap_or(&zero);
        let kj = self.p.joint_stiffness_n_per_m;
        let (dvr, dvc) = self.volume_slopes();
        let xp = x - self.hydraulic_force(u) / kj;
        let (vr, vc) = self.volumes(xp, u[ZR], u[ZC]);
        for (j, dxj) in dx.into_iter().enumerate() {
            let col = du.column(j);
            let dd = col[PR] - col[PC];
            for i in 0..MAX_STAGES {
                if let Some(t) = cache.reb[i] {
                    out.y_reb[(i, j)] = (hist.y_reb[(i, j)] + lag * t.dys * dd) / (1.0 + lag);
                }
                if let Some(t) = cache.comp[i] {
                    out.y_comp[(i, j)] = (hist.y_comp[(i, j)] - lag * t.dys * dd) / (1.0 + lag);
                }
            }
            // Masses from the equation of state at the solution, m = V(x, u)/v(p).
            let dvr_j: f64 = (0..5).map(|k| dvr[k] * col[k]).sum::<f64>() - self.a_a * dxj;
            let dvc_j: f64 = (0..5).map(|k| dvc[k] * col[k]).sum::<f64>() + self.a_p * dxj;
            out.m[(0, j)] = dvr_j / sr - vr * dsr / (sr * sr) * col[PR];
            out.m[(1, j)] = dvc_j / sc - vc * dsc / (sc * sc) * col[PC];
            out.m[(2, j)] = cache.dmres * col[PRES];
        }
        out
    }

    /// Flows at a state with known lifts.
    fn flows(&self, u: &Vec5, y_reb: &[f64], y_comp: &[f64]) -> Flows {
        let d = u[PR] - u[PC];
        let k = &self.k;
        let curtain = |stages: &[Stage], ys: &[f64], scale: f64, dp: f64| -> f64 {
            stages
                .iter()
                .zip(ys)
                .filter(|(_, y)| **y > 0.0)
                .map(|(s, &y)| {
                    variable_flow(
                        k.cq_max,
                        k.c,
                        k.two_over_rho,
                        s.p.flow_perimeter_m * scale * y,
                        2.0 * y,
                        dp,
                    )
                    .0
                })
                .sum()
        };
        let mut q_pc = self.bleed_area * self.bleed.unit_flow(d).0
            + curtain(&self.reb, y_reb, 1.0, d)
            + curtain(&self.comp, y_comp, 1.0, d);
        let mut fsd = [0.0; 2];
        if self.with_fsd {
            for (i, (f, z)) in [(&self.fsd_r, u[ZR]), (&self.fsd_c, u[ZC])]
                .into_iter()
                .enumerate()
            {
                let (a, _, dh, _) = f.port(z);
                if a > 0.0 {
                    fsd[i] = variable_flow(k.cq_max, k.c, k.two_over_rho, a, dh, d).0;
                    q_pc += fsd[i];
                }
            }
        }
        let q_head = self.head_flow(u[PR], u[PC], u[PRES]).0;
        let sf = u[PRES] - u[PC] - self.p.foot_valve_cracking_pa;
        let q_foot = if sf > 0.0 {
            self.p.foot_valve_area_m2 * self.foot.unit_flow(sf).0
        } else {
            0.0
        };
        Flows {
            q_pc,
            q_head,
            q_foot,
            fsd,
        }
    }

    fn signals(&self) -> DamperSignals {
        let u = &self.cur.u;
        DamperSignals {
            force_n: self.hydraulic_force(u),
            pressure_rebound_pa: u[PR],
            pressure_compression_pa: u[PC],
            pressure_reservoir_pa: u[PRES],
            aux_travel_rebound_m: if self.with_fsd { u[ZR] } else { 0.0 },
            aux_travel_compression_m: if self.with_fsd { u[ZC] } else { 0.0 },
            fsd_flow_rebound_m3_per_s: self.fsd_flow[0],
            fsd_flow_compression_m3_per_s: self.fsd_flow[1],
            piston_stroke_m: self.piston_stroke_m,
            oil_temperature_c: self.temp_c,
            ..DamperSignals::default()
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Flows {
    q_pc: f64,
    q_head: f64,
    q_foot: f64,
    fsd: [f64; 2],
}

impl Damper for HydraulicDamper {
    fn implementation(&self) -> &str {
        self.name
    }

    /// At rest at `stroke_m`: every chamber at the reservoir pressure, valves closed, auxiliary
    /// pistons seated. The velocity is not used (the hydraulic state at rest has no flow);
    /// bench runs discard their settle cycles.
    fn initialize(&mut self, stroke_m: f64, _velocity_m_per_s: f64) -> DamperSignals {
        self.set_temperature(self.p.thermal.initial_temperature_c);
        self.dissipated_j = 0.0;
        self.convected_j = 0.0;
        self.radiated_j = 0.0;
        let p0 = self.p.reservoir_pressure_pa;
        let mut u = Vec5::zeros();
        u[PR] = p0;
        u[PC] = p0;
        u[PRES] = p0;
        let xp = stroke_m - self.hydraulic_force(&u) / self.p.joint_stiffness_n_per_m;
        let (vr, vc) = self.volumes(xp, 0.0, 0.0);
        let (s0, _) = self.p.oil.specific_volume(p0);
        let res_oil_m3 = self.p.reservoir_oil_volume_m3;
        self.res_total_m3 = self.p.reservoir_gas_volume_m3 + res_oil_m3;
        let m = [vr / s0, vc / s0, res_oil_m3 / s0];
        self.cur = State {
            m,
            u,
            y_reb: [0.0; MAX_STAGES],
            y_comp: [0.0; MAX_STAGES],
        };
        self.prev = self.cur;
        self.h_prev = 0.0;
        self.stroke_m = stroke_m;
        self.piston_stroke_m = xp;
        self.fsd_flow = [0.0; 2];
        self.h_next = 1e-5;
        let th = &self.p.thermal;
        self.heat_capacity_j_per_k = self.oil_mass_kg() * th.oil_specific_heat_j_per_kg_k
            + (th.inner_tube_mass_kg + th.housing_mass_kg) * th.steel_specific_heat_j_per_kg_k;
        self.signals()
    }

    fn step(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        if !(dt_s > 0.0 && dt_s.is_finite()) {
            return self.signals();
        }
        // Adaptive sub-steps: h ≤ max_substep_s, shrunk on a rejected error estimate, grown by
        // at most 2× per step (keeps variable-step BDF2 zero-stable).
        let h_min = 1e-6_f64.min(dt_s);
        let (f0, x0) = (self.hydraulic_force(&self.cur.u), self.stroke_m);
        let mut t = 0.0;
        while t < dt_s * (1.0 - 1e-12) {
            let mut h = self.h_next.min(self.p.max_substep_s).max(h_min);
            if t + h > dt_s * (1.0 - 1e-9) {
                h = dt_s - t;
            } else if t + 1.5 * h > dt_s {
                h = 0.5 * (dt_s - t); // avoid a sliver at the end of the coupling step
            }
            let saved = (
                self.cur,
                self.prev,
                self.h_prev,
                self.stroke_m,
                self.piston_stroke_m,
                self.fsd_flow,
            );
            let tau = (t + h) / dt_s;
            let (x, _) = input.at(tau, dt_s);
            // ∂x/∂(end stroke), ∂x/∂(end velocity): the Hermite basis of the stroke input.
            let dx = [
                tau * tau * (3.0 - 2.0 * tau),
                tau * tau * (tau - 1.0) * dt_s,
            ];
            let last = t + h >= dt_s * (1.0 - 1e-12);
            let (err, ok, next) = self.substep(x, dx, h, last);
            if (err > 1.0 || !ok) && h > h_min {
                (
                    self.cur,
                    self.prev,
                    self.h_prev,
                    self.stroke_m,
                    self.piston_stroke_m,
                    self.fsd_flow,
                ) = saved;
                self.rejected_substeps += 1;
                self.h_next =
                    (h * (0.9 * err.max(1e-12).powf(-1.0 / 3.0)).clamp(0.1, 0.5)).max(h_min);
                continue;
            }
            t += h;
            self.h_next = h * (0.9 * err.max(1e-12).powf(-1.0 / 3.0)).clamp(0.2, 2.0);
            // Accepted: carry the sensitivities through it (`self.cur` is its state now).
            if let (Some((c, p)), Some(next)) = (&mut self.sens, next) {
                *p = std::mem::replace(c, next);
                self.sens_fresh = false;
            }
        }
        if self.p.thermal.heating {
            // Work done on the damper over the step (trapezoid), then the lumped heat balance by
            // backward Euler, the radiation linearised at T₀:
            // C (T₁ − T₀) = E − (hA + h_r(T₀) A) dt (T₁ − T_amb).
            let e = 0.5 * (f0 + self.hydraulic_force(&self.cur.u)) * (self.stroke_m - x0);
            let th = &self.p.thermal;
            let (c, ga, gr, ta) = (
                self.heat_capacity_j_per_k,
                self.conductance_w_per_k * dt_s,
                th.radiation_coefficient_w_per_m2_k(self.temp_c) * th.surface_area_m2 * dt_s,
                th.ambient_temperature_c,
            );
            let t1 = (c * self.temp_c + e + (ga + gr) * ta) / (c + ga + gr);
            self.dissipated_j += e;
            self.convected_j += ga * (t1 - ta);
            self.radiated_j += gr * (t1 - ta);
            if t1 != self.temp_c {
                self.set_temperature(t1);
            }
        }
        self.signals()
    }

    /// Analytic: the step with its forward sensitivities ([`Self::propagate_sensitivities`]):
    /// ∂F/∂s and ∂F/∂v are the derivatives of the end force with respect to the step's end
    /// stroke and end velocity (the stroke input's Hermite path), the discrete-step stiffness of
    /// joints and oil column in series with the valves and its velocity counterpart. The step
    /// itself is the plain step's, bit for bit.
    fn step_with_jacobian(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        self.sens = Some((SensState::zero(), SensState::zero()));
        self.sens_fresh = true;
        let mut out = self.step(input, dt_s);
        if let Some((s, _)) = self.sens.take() {
            out.dforce_dstroke_n_per_m = self.a_a * s.u[(PR, 0)] - self.a_p * s.u[(PC, 0)];
            out.dforce_dvelocity_ns_per_m = self.a_a * s.u[(PR, 1)] - self.a_p * s.u[(PC, 1)];
        }
        out
    }
}
