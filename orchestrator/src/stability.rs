//! Running stability of the locomotive with its yaw dampers, by the two established
//! methods, so that they can be held against each other:
//!
//! * **linear**: the linearised 78-DOF model (`vehicle_proc::loco::linear`) on a cone of the
//!   equivalent conicity with the fixed-coefficient creep law, its eigenvalues over speed (root
//!   locus), the least-damped carbody-lateral and bogie-lateral modes and the linear critical
//!   speed. The yaw dampers enter as linear Maxwell elements ([`equivalent_maxwell`]): the
//!   presets with their own damping and series stiffness (below blow-off); the hydraulic and FSD
//!   dampers as the Maxwell element with the damper's complex dynamic stiffness, measured on the
//!   bench at the mode's frequency and a stroke amplitude, the frequency iterated with the
//!   mode's ([`linear_point`]).
//! * **nonlinear**: the time-domain co-simulation with the real contact table, creep law and
//!   dampers (in-process, the scenario's coupling step) on a perfect tangent after a single
//!   lateral track defect (a raised-cosine alignment bump, the kick), held `duration_s` ≥ 30 s at
//!   constant speed; the growth rate and frequency of the wheelset-1 and carbody lateral motion
//!   fitted from the response's peaks ([`fit_growth`]); the nonlinear critical speed where the
//!   fitted growth rate of the leading wheelset crosses zero or a limit cycle remains.

use crate::runner::{RunOptions, RunnerError, run_scenario};
use crate::scenario::Scenario;
use cosim::observers::{Observer, Outcome, RunInfo, StepRecord};
use damper_proc::DamperConfig;
use damper_proc::bench::{BenchPoint, analyze, run_in_process};
use std::sync::Arc;
use vehicle_proc::VehicleConfig;
use vehicle_proc::loco::Locomotive;
use vehicle_proc::loco::creep_linear::LinearCreep;
use vehicle_proc::loco::linear::{LinearMaxwell, ModeKind, modal_analysis};
use vehicle_proc::wheelrail::track::{IrregularitySource, Segment, TrackSpec};
use vehicle_proc::wheelrail::{ConeContact, PerfectTangent};

/// Errors of a stability analysis, each naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    #[error("the scenario's vehicle is `{0}`: the stability analysis needs the locomotive")]
    NotALocomotive(String),
    #[error("the dampers differ between positions ({0}): the analysis takes one model at all four")]
    MixedDampers(String),
    #[error("the `{0}` damper has no linear equivalent (an FMU or external process)")]
    NotLinearisable(String),
    #[error("damper bench at {frequency_hz} Hz, {amplitude_mm} mm: {message}")]
    Bench {
        frequency_hz: f64,
        amplitude_mm: f64,
        message: String,
    },
    #[error("linear model at {speed_km_per_h} km/h: {message}")]
    Linear {
        speed_km_per_h: f64,
        message: String,
    },
    #[error("nonlinear run at {speed_km_per_h} km/h: {source}")]
    Run {
        speed_km_per_h: f64,
        #[source]
        source: Box<RunnerError>,
    },
    #[error("nonlinear run at {speed_km_per_h} km/h did not complete ({outcome})")]
    Incomplete {
        speed_km_per_h: f64,
        outcome: String,
    },
    #[error("the kick's irregularity file {path}: {source}")]
    KickFile {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

/// The one damper model of a scenario (the same at all four positions).
pub fn scenario_damper(sc: &Scenario) -> Result<DamperConfig, StabilityError> {
    let ds: Vec<&DamperConfig> = sc
        .positions()
        .iter()
        .filter_map(|p| sc.damper(*p))
        .collect();
    let first = ds
        .first()
        .copied()
        .cloned()
        .ok_or_else(|| StabilityError::MixedDampers("no dampers".into()))?;
    if ds.iter().any(|d| **d != first) {
        let names: Vec<&str> = ds.iter().map(|d| d.model_name()).collect();
        return Err(StabilityError::MixedDampers(names.join(", ")));
    }
    Ok(first)
}

/// The linear Maxwell element that stands for a damper in the linear analysis at `frequency_hz`
/// and stroke amplitude `amplitude_m`.
///
/// * `c200` … `c800`, `maxwell`: their own damping and series stiffness (the element below its
///   blow-off force; the blow-off is the nonlinearity the linear model leaves out);
/// * `linear`: the dashpot with a rigid series spring (1e12 N/m);
/// * `fsd`, `hydraulic`: the Maxwell element with the same complex dynamic stiffness
///   K* = K′ + iωc″ as the damper on the bench at that frequency and amplitude (EN 13802-style
///   sine, [`damper_proc::bench`], 0.1 ms): 1/K* = 1/k + 1/(iωc), so k = |K*|²/K′ and
///   c = |K*|²/(ω² c″).
pub fn equivalent_maxwell(
    damper: &DamperConfig,
    frequency_hz: f64,
    amplitude_m: f64,
) -> Result<LinearMaxwell, StabilityError> {
    let preset = |c: f64| damper_proc::maxwell::MaxwellParams::preset(c);
    let m = match damper {
        DamperConfig::C200(_) => preset(200e3),
        DamperConfig::C400(_) => preset(400e3),
        DamperConfig::C600(_) => preset(600e3),
        DamperConfig::C800(_) => preset(800e3),
        DamperConfig::Maxwell(p) => *p,
        DamperConfig::Linear(p) => {
            return Ok(LinearMaxwell {
                damping_ns_per_m: p.damping_ns_per_m,
                series_stiffness_n_per_m: 1e12,
            });
        }
        DamperConfig::Fsd(_) | DamperConfig::Hydraulic(_) => {
            return bench_maxwell(damper, frequency_hz, amplitude_m);
        }
        other => return Err(StabilityError::NotLinearisable(other.model_name().into())),
    };
    Ok(LinearMaxwell {
        damping_ns_per_m: m.damping_ns_per_m,
        series_stiffness_n_per_m: m.series_stiffness_n_per_m,
    })
}

/// Bench results already measured in this process: (damper digest, frequency in 1/1000 Hz,
/// amplitude in µm) → element. The frequency iteration of [`linear_point`] asks for nearly the
/// same frequencies at every speed.
type BenchKey = (u64, i64, i64);
static BENCH_CACHE: std::sync::Mutex<Vec<(BenchKey, LinearMaxwell)>> =
    std::sync::Mutex::new(Vec::new());

/// The Maxwell element with a damper's bench dynamic stiffness (see [`equivalent_maxwell`]), at
/// the frequency rounded to 1 mHz and the amplitude to 1 µm.
pub fn bench_maxwell(
    damper: &DamperConfig,
    frequency_hz: f64,
    amplitude_m: f64,
) -> Result<LinearMaxwell, StabilityError> {
    let key = (
        damper.digest(),
        (frequency_hz * 1e3).round() as i64,
        (amplitude_m * 1e6).round() as i64,
    );
    if let Some(m) = BENCH_CACHE
        .lock()
        .ok()
        .and_then(|c| c.iter().find(|(k, _)| *k == key).map(|(_, m)| *m))
    {
        return Ok(m);
    }
    let m = bench_maxwell_uncached(damper, key.1 as f64 * 1e-3, key.2 as f64 * 1e-6)?;
    if let Ok(mut c) = BENCH_CACHE.lock() {
        c.push((key, m));
    }
    Ok(m)
}

fn bench_maxwell_uncached(
    damper: &DamperConfig,
    frequency_hz: f64,
    amplitude_m: f64,
) -> Result<LinearMaxwell, StabilityError> {
    let err = |message: String| StabilityError::Bench {
        frequency_hz,
        amplitude_mm: amplitude_m * 1e3,
        message,
    };
    // Settled for at least 1 s (the Maxwell presets' relaxation time c/k is 0.02–0.08 s), two
    // cycles measured.
    let point = BenchPoint {
        settle_cycles: frequency_hz.ceil().max(1.0) as u32,
        measure_cycles: 2,
        ..BenchPoint::new(
            "stability",
            "stability",
            damper.clone(),
            amplitude_m,
            frequency_hz,
        )
    };
    let trace = run_in_process(&point, 1e-4).map_err(|e| err(e.to_string()))?;
    let r = analyze(&point, &trace, None);
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    let (k1, c2) = (r.dynamic_stiffness_n_per_m, r.dynamic_damping_ns_per_m);
    let mag2 = k1 * k1 + (w * c2) * (w * c2);
    if !(mag2.is_finite() && c2 > 0.0) {
        return Err(err(format!(
            "no damping to linearise (K′ = {k1} N/m, c″ = {c2} N·s/m)"
        )));
    }
    Ok(LinearMaxwell {
        damping_ns_per_m: mag2 / (w * w * c2),
        series_stiffness_n_per_m: if k1 > 0.0 { mag2 / k1 } else { 1e12 },
    })
}

/// The contact and creep law the linear analysis linearises.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinearContact {
    /// A cone of this equivalent conicity with the fixed-coefficient creep law (the usual
    /// quasi-linear hunting analysis; `vehicle_proc::loco::creep_linear`: coefficients for a
    /// 70 kN wheel on a fixed 28 mm² contact).
    Cone(f64),
    /// The same cone with the scenario's creep law (Kalker coefficients from the cone's Hertz
    /// ellipse at the actual wheel load, Shen–Hedrick–Elkins saturation).
    ConeKalker(f64),
    /// The scenario's own contact table and Kalker/Shen–Hedrick–Elkins creep law, linearised
    /// about the centred wheelset: the linearisation of the very model the nonlinear runs use.
    Scenario,
}

impl LinearContact {
    /// The conicity column of the files: the cone's, or the scenario state's nominal one.
    pub fn conicity(self, sc: &Scenario) -> f64 {
        match self {
            LinearContact::Cone(c) | LinearContact::ConeKalker(c) => c,
            LinearContact::Scenario => sc
                .vehicle
                .wheel_rail()
                .map_or(f64::NAN, |w| w.target_conicity()),
        }
    }
    /// The contact column of the files.
    pub fn name(self) -> &'static str {
        match self {
            LinearContact::Cone(_) => "cone",
            LinearContact::ConeKalker(_) => "cone-kalker",
            LinearContact::Scenario => "scenario",
        }
    }
}

/// The locomotive of a scenario for the linear analysis at `speed_km_per_h` on a perfect
/// tangent, with the contact of `contact`.
fn linear_locomotive(
    sc: &Scenario,
    contact: LinearContact,
    speed_km_per_h: f64,
) -> Result<Locomotive, StabilityError> {
    let VehicleConfig::Locomotive(l) = &sc.vehicle else {
        return Err(StabilityError::NotALocomotive(
            sc.vehicle.model_name().into(),
        ));
    };
    let (conicity, kalker) = match contact {
        LinearContact::Cone(c) => (c, false),
        LinearContact::ConeKalker(c) => (c, true),
        LinearContact::Scenario => {
            let mut c = l.clone();
            c.speed_km_per_h = speed_km_per_h;
            c.track = TrackSpec::straight(1000.0, None);
            return c.build().map_err(|e| StabilityError::Linear {
                speed_km_per_h,
                message: e.to_string(),
            });
        }
    };
    let p = l.params;
    let cone = Arc::new(ConeContact {
        conicity,
        radius_m: p.wheel_radius_m,
        half_gauge_m: p.half_contact_distance_m,
        hertz_a_per_n13_m: 1.3e-4,
        hertz_b_per_n13_m: 1.1e-4,
    });
    let creep: Arc<dyn vehicle_proc::wheelrail::CreepModel + Send + Sync> = if kalker {
        Arc::new(vehicle_proc::wheelrail::creep::KalkerShe { params: l.creep })
    } else {
        Arc::new(LinearCreep::from_params(&p))
    };
    Locomotive::with_contact_params(
        p,
        l.contact,
        cone,
        creep,
        Arc::new(PerfectTangent { length_m: 1000.0 }),
        speed_km_per_h / 3.6,
    )
    .map_err(|e| StabilityError::Linear {
        speed_km_per_h,
        message: e.to_string(),
    })
}

/// The mode kinds the analysis follows, with their names in the files.
pub const KINDS: [(ModeKind, &str); 2] = [
    (ModeKind::CarbodyLateral, "carbody-lateral"),
    (ModeKind::BogieLateral, "bogie-lateral"),
];
/// The band the hunting modes are taken from, Hz (above it: wheelset and drive modes).
pub const BAND_HZ: (f64, f64) = (0.2, 15.0);

/// The least-damped mode of one kind at one speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearMode {
    pub speed_km_per_h: f64,
    pub kind: &'static str,
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    /// Re λ, 1/s (> 0: growing).
    pub growth_rate_per_s: f64,
    /// The damper's linear Maxwell element for this mode.
    pub damper: LinearMaxwell,
}

/// The least-damped carbody-lateral and bogie-lateral modes at one speed. For a
/// frequency-dependent damper (hydraulic, FSD) each mode's damper element is taken at that
/// mode's frequency: start at `start_hz` (1 Hz for the carbody, 5 Hz for the bogie), then the
/// mode's own frequency, until it moves by less than 0.005 Hz (at most 8 times).
pub fn linear_point(
    sc: &Scenario,
    damper: &DamperConfig,
    contact: LinearContact,
    speed_km_per_h: f64,
    amplitude_m: f64,
) -> Result<Vec<LinearMode>, StabilityError> {
    let loco = linear_locomotive(sc, contact, speed_km_per_h)?;
    let frequency_dependent = matches!(damper, DamperConfig::Fsd(_) | DamperConfig::Hydraulic(_));
    let mut out = Vec::new();
    for ((kind, name), start_hz) in KINDS.iter().zip([1.0, 5.0]) {
        let mut f = start_hz;
        let mut found = None;
        for _ in 0..if frequency_dependent { 8 } else { 1 } {
            let d = equivalent_maxwell(damper, f, amplitude_m)?;
            let ma = modal_analysis(&loco, Some(d)).map_err(|e| StabilityError::Linear {
                speed_km_per_h,
                message: e.to_string(),
            })?;
            let Some(m) = ma.lowest_damped_between(*kind, BAND_HZ.0, BAND_HZ.1) else {
                break;
            };
            let moved = (m.frequency_hz - f).abs();
            found = Some(LinearMode {
                speed_km_per_h,
                kind: name,
                frequency_hz: m.frequency_hz,
                damping_ratio: m.damping_ratio,
                growth_rate_per_s: m.eigenvalue_re,
                damper: d,
            });
            f = m.frequency_hz;
            if moved < 0.005 {
                break;
            }
        }
        out.extend(found);
    }
    Ok(out)
}

/// The lowest speed of a sorted grid at which a mode grows, refined by bisection to 0.5 km/h
/// between that grid speed and the one before; `None` if no mode grows on the grid. The growth
/// at a speed is the largest `growth_rate_per_s` of its modes.
pub fn critical_speed(
    grid: &[(f64, f64)],
    mut growth_at: impl FnMut(f64) -> Result<f64, StabilityError>,
) -> Result<Option<f64>, StabilityError> {
    let Some(i) = grid.iter().position(|(_, g)| *g > 0.0) else {
        return Ok(None);
    };
    if i == 0 {
        return Ok(Some(grid[0].0));
    }
    let (mut lo, mut hi) = (grid[i - 1].0, grid[i].0);
    while hi - lo > 0.5 {
        let mid = 0.5 * (lo + hi);
        if growth_at(mid)? > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(0.5 * (lo + hi)))
}

/// The growth rate and frequency of a decaying or growing oscillation, fitted from its peaks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// σ of the half-cycle amplitudes ∝ e^{σt}, 1/s (least squares of their logarithm over t).
    pub growth_rate_per_s: f64,
    /// 1 / mean period between successive maxima, Hz.
    pub frequency_hz: f64,
    /// Mean |peak| of the last three half-cycles, m (the limit-cycle amplitude when σ ≈ 0).
    pub final_amplitude_m: f64,
    /// Half-cycles fitted.
    pub peaks: usize,
}

/// Fits [`Growth`] to the samples `x` at `t` from `t0` on. The extremum of every half-cycle
/// (between zero crossings of x − mean) is taken; the amplitude of a half-cycle is half the
/// difference between it and the previous extremum (so that a static offset cancels), at the
/// mean of their times; amplitudes below `floor_m` (round-off, a decayed response) are left out.
/// `None` with fewer than 4 amplitudes.
pub fn fit_growth(t: &[f64], x: &[f64], t0: f64, floor_m: f64) -> Option<Growth> {
    let start = t.iter().position(|&v| v >= t0)?;
    let (t, x) = (&t[start..], &x[start..]);
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let mut extrema: Vec<(f64, f64)> = Vec::new();
    let mut best: Option<(f64, f64)> = None;
    let mut sign = 0.0f64;
    for (&ti, &xi) in t.iter().zip(x) {
        let v = xi - mean;
        let s = v.signum();
        if v != 0.0 && s != sign {
            if sign != 0.0 {
                extrema.extend(best.take());
            }
            sign = s;
        }
        if best.is_none_or(|(_, b)| (b - mean).abs() < v.abs()) {
            best = Some((ti, xi));
        }
    }
    // The first half-cycle may start before t0 and the last is cut by the record's end: both
    // left out.
    let extrema: Vec<(f64, f64)> = extrema.into_iter().skip(1).collect();
    let mut amps: Vec<(f64, f64)> = extrema
        .windows(2)
        .map(|w| (0.5 * (w[0].0 + w[1].0), 0.5 * (w[1].1 - w[0].1).abs()))
        .collect();
    let final_amplitude_m = {
        let tail: Vec<f64> = amps.iter().rev().take(3).map(|p| p.1).collect();
        if tail.is_empty() {
            0.0
        } else {
            tail.iter().sum::<f64>() / tail.len() as f64
        }
    };
    amps.retain(|p| p.1 > floor_m);
    if amps.len() < 4 {
        return None;
    }
    let n = amps.len() as f64;
    let (st, sy) = amps
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1.ln()));
    let (mt, my) = (st / n, sy / n);
    let (mut num, mut den) = (0.0, 0.0);
    for p in &amps {
        num += (p.0 - mt) * (p.1.ln() - my);
        den += (p.0 - mt) * (p.0 - mt);
    }
    let half_period = (amps[amps.len() - 1].0 - amps[0].0) / (n - 1.0);
    Some(Growth {
        growth_rate_per_s: num / den,
        frequency_hz: 0.5 / half_period,
        final_amplitude_m,
        peaks: amps.len(),
    })
}

/// The kick of the nonlinear runs: one raised-cosine alignment bump.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kick {
    /// Peak lateral displacement of the track (both rails), m.
    pub amplitude_m: f64,
    /// Length of the bump, m.
    pub length_m: f64,
    /// Where it starts on the track, m.
    pub start_m: f64,
}

impl Default for Kick {
    /// 5 mm over 10 m starting 20 m into the track: a sharp lateral disturbance of every
    /// wheelset in turn, short of flange contact on the centred wheelset (flangeway clearance
    /// ≈ 8 mm with the shipped profiles).
    fn default() -> Self {
        Self {
            amplitude_m: 5e-3,
            length_m: 10.0,
            start_m: 20.0,
        }
    }
}

impl Kick {
    /// The irregularity CSV of the kick (alignment only, 0.25 m steps, zero elsewhere; the track
    /// is perfect after the file's end).
    pub fn csv(&self) -> String {
        let mut s = String::from("s_m,alignment_mm\n");
        let end = self.start_m + self.length_m + 5.0;
        let n = (end / 0.25).round() as usize;
        for i in 0..=n {
            let x = i as f64 * 0.25;
            let u = (x - self.start_m) / self.length_m;
            let a = if (0.0..=1.0).contains(&u) {
                0.5 * self.amplitude_m * (1.0 - (2.0 * std::f64::consts::PI * u).cos())
            } else {
                0.0
            };
            s.push_str(&format!("{x},{}\n", a * 1e3));
        }
        s
    }
}

/// What the nonlinear runs keep of every step: time and lateral displacements of wheelset 1,
/// frame 1 and the carbody (every `every`-th step).
#[derive(Debug, Default, Clone)]
pub struct LateralRecorder {
    pub every: u64,
    pub t_s: Vec<f64>,
    pub wheelset1_m: Vec<f64>,
    pub frame1_m: Vec<f64>,
    pub carbody_m: Vec<f64>,
    pub outcome: Option<Outcome>,
}

impl Observer for LateralRecorder {
    fn start(&mut self, _info: &RunInfo) {}
    fn step(&mut self, r: &StepRecord) {
        if r.step.is_multiple_of(self.every.max(1)) {
            self.t_s.push(r.t_s());
            self.wheelset1_m.push(r.vehicle.wheelset_lateral_m[0]);
            self.frame1_m.push(r.vehicle.frame_lateral_m[0]);
            self.carbody_m.push(r.vehicle.carbody_lateral_m);
        }
    }
    fn finish(&mut self, outcome: &Outcome) {
        self.outcome = Some(outcome.clone());
    }
}

/// One nonlinear run's result.
#[derive(Debug, Clone)]
pub struct NonlinearPoint {
    pub speed_km_per_h: f64,
    /// Wheelset-1 lateral motion (the bogie's hunting).
    pub wheelset: Option<Growth>,
    /// Carbody lateral motion.
    pub carbody: Option<Growth>,
    /// Largest |wheelset-1 lateral displacement| in the last 5 s, m.
    pub wheelset_final_max_m: f64,
    pub record: LateralRecorder,
}

/// The scenario of one nonlinear run: the scenario's vehicle, dampers and coupling step at
/// `speed_km_per_h` on a perfect tangent long enough for `duration_s`, with the kick
/// (irregularity file `kick_path`) and no other irregularity.
pub fn nonlinear_scenario(
    sc: &Scenario,
    speed_km_per_h: f64,
    duration_s: f64,
    kick_path: &str,
) -> Result<Scenario, StabilityError> {
    let mut s = sc.clone();
    let VehicleConfig::Locomotive(l) = &mut s.vehicle else {
        return Err(StabilityError::NotALocomotive(
            sc.vehicle.model_name().into(),
        ));
    };
    l.speed_km_per_h = speed_km_per_h;
    let length_m = speed_km_per_h / 3.6 * duration_s + 100.0;
    l.track = TrackSpec {
        segments: vec![Segment::Tangent { length_m }],
        rail_base_m: l.track.rail_base_m,
        irregularity: Some(IrregularitySource::File {
            path: kick_path.to_string(),
            scale: 1.0,
        }),
        irregularity_start_m: 0.0,
        irregularity_fade_in_m: 0.0,
    };
    s.run.duration_s = duration_s;
    s.run.name = format!("stability-{speed_km_per_h}");
    Ok(s)
}

/// Runs the nonlinear case at one speed in-process and fits the response after the kick has
/// passed the last wheelset (plus 1 s).
pub fn nonlinear_point(
    sc: &Scenario,
    speed_km_per_h: f64,
    duration_s: f64,
    kick: &Kick,
    kick_path: &str,
    stop: Arc<std::sync::atomic::AtomicBool>,
) -> Result<NonlinearPoint, StabilityError> {
    let s = nonlinear_scenario(sc, speed_km_per_h, duration_s, kick_path)?;
    let every = ((1e-3 / s.run.step_s).round() as u64).max(1);
    let mut rec = LateralRecorder {
        every,
        ..Default::default()
    };
    let opts = RunOptions {
        in_process: true,
        stop,
        ..Default::default()
    };
    run_scenario(&s, &opts, &mut [&mut rec]).map_err(|e| StabilityError::Run {
        speed_km_per_h,
        source: Box::new(e),
    })?;
    match &rec.outcome {
        Some(Outcome::Completed { .. }) => {}
        other => {
            return Err(StabilityError::Incomplete {
                speed_km_per_h,
                outcome: format!("{other:?}"),
            });
        }
    }
    // The leading wheelset starts about half the vehicle's length into the track; the last one
    // passes the kick's end ≈ 20 m (wheelbases and bogie distance) later.
    let v = speed_km_per_h / 3.6;
    let t0 = (kick.start_m + kick.length_m + 20.0) / v + 1.0;
    let wheelset = fit_growth(&rec.t_s, &rec.wheelset1_m, t0, 1e-7);
    let carbody = fit_growth(&rec.t_s, &rec.carbody_m, t0, 1e-7);
    let t_end = rec.t_s.last().copied().unwrap_or(0.0);
    let wheelset_final_max_m = rec
        .t_s
        .iter()
        .zip(&rec.wheelset1_m)
        .filter(|(t, _)| **t >= t_end - 5.0)
        .fold(0.0f64, |m, (_, y)| m.max(y.abs()));
    Ok(NonlinearPoint {
        speed_km_per_h,
        wheelset,
        carbody,
        wheelset_final_max_m,
        record: rec,
    })
}

/// Whether a nonlinear run is unstable: the wheelset's oscillation grows, or a limit cycle of
/// more than 0.5 mm remains at the record's end.
pub fn nonlinear_unstable(p: &NonlinearPoint) -> bool {
    p.wheelset.is_some_and(|g| g.growth_rate_per_s > 0.0) || p.wheelset_final_max_m > 0.5e-3
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped sine x = A e^{σt} sin(2πft) + offset: the fit recovers σ and f (closed form),
    /// for decay and growth, and leaves out peaks below the floor.
    #[test]
    fn fit_growth_recovers_a_damped_sines_rate_and_frequency() {
        for (sigma, f) in [(-0.4, 1.3), (0.25, 6.0), (0.0, 0.85)] {
            let dt = 1e-3;
            let t: Vec<f64> = (0..30_000).map(|i| i as f64 * dt).collect();
            let x: Vec<f64> = t
                .iter()
                .map(|&t| {
                    2e-3 * (sigma * t).exp() * (2.0 * std::f64::consts::PI * f * t).sin() + 1e-4
                })
                .collect();
            let g = fit_growth(&t, &x, 2.0, 1e-9).unwrap();
            assert!(
                (g.growth_rate_per_s - sigma).abs() < 0.01,
                "σ {sigma}: {g:?}"
            );
            assert!((g.frequency_hz - f).abs() / f < 2e-3, "f {f}: {g:?}");
        }
        // A response that decays into round-off: only the peaks above the floor count.
        let t: Vec<f64> = (0..30_000).map(|i| i as f64 * 1e-3).collect();
        let x: Vec<f64> = t
            .iter()
            .map(|&t| 1e-3 * (-3.0 * t).exp() * (2.0 * std::f64::consts::PI * 2.0 * t).sin())
            .collect();
        let g = fit_growth(&t, &x, 0.0, 1e-7).unwrap();
        assert!((g.growth_rate_per_s + 3.0).abs() < 0.05, "{g:?}");
        assert!(fit_growth(&t, &vec![0.0; t.len()], 0.0, 1e-7).is_none());
    }

    /// The presets' linear element is their own Maxwell element; the bench-fitted element of a
    /// Maxwell damper (run through the bench like the hydraulic one) gives back its k and c
    /// (closed form K* = k iωc / (k + iωc) inverted), within 0.5 %.
    #[test]
    fn equivalent_maxwell_of_a_maxwell_damper_is_itself() {
        let c800 = DamperConfig::from_name("c800").unwrap();
        let m = equivalent_maxwell(&c800, 1.0, 2e-3).unwrap();
        let k = damper_proc::maxwell::PRESET_SERIES_STIFFNESS_N_PER_M;
        assert_eq!((m.damping_ns_per_m, m.series_stiffness_n_per_m), (800e3, k));
        for f in [0.8, 2.0, 6.0] {
            let b = bench_maxwell(&c800, f, 1e-3).unwrap();
            assert!(
                (b.damping_ns_per_m / 800e3 - 1.0).abs() < 5e-3,
                "{f} Hz: {b:?}"
            );
            assert!(
                (b.series_stiffness_n_per_m / k - 1.0).abs() < 5e-3,
                "{f} Hz: {b:?}"
            );
        }
    }

    /// The kick file: zero before and after the bump, its peak at the bump's middle.
    #[test]
    fn the_kick_is_one_bump() {
        let k = Kick::default();
        let rows: Vec<(f64, f64)> = k
            .csv()
            .lines()
            .skip(1)
            .map(|l| {
                let (a, b) = l.split_once(',').unwrap();
                (a.parse().unwrap(), b.parse().unwrap())
            })
            .collect();
        let peak = rows
            .iter()
            .fold((0.0, 0.0), |b, r| if r.1 > b.1 { *r } else { b });
        assert_eq!(peak, (25.0, 5.0));
        assert!(
            rows.iter()
                .all(|(s, a)| (*s >= 20.0 && *s <= 30.0) || *a == 0.0)
        );
    }
}
