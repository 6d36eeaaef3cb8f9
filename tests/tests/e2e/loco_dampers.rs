//! The locomotive model with damper models in the loop: quasi-static curving against the
//! independent equilibrium, the S-curve to the end with its metrics, and the run-down against
//! the linearised eigenvalue. Moved here from `vehicle-proc`'s unit tests so that the
//! vehicle models do not depend on the damper models; the assertions are unchanged.
//!
//! These are model tests, not coupling tests: the dampers are stepped in a plain Gauss-Seidel
//! loop ([`run_with_maxwell`]: vehicle first with the force held, then each damper on the
//! vehicle's stroke over the step), with stand-in contact and track geometries that no scenario
//! file can express. The coupling itself is tested through the orchestrator in `coupling.rs`,
//! `convergence.rs` and `locomotive.rs`.

use approx::assert_relative_eq;
use damper_proc::Damper;
use damper_proc::maxwell::{Maxwell, MaxwellParams};
use std::sync::Arc;
use vehicle_proc::loco::creep_linear::LinearCreep;
use vehicle_proc::loco::fixture::{loco_on, run_gauss_seidel, tangent};
use vehicle_proc::loco::flanged_cone::FlangedCone;
use vehicle_proc::loco::linear::{LinearMaxwell, ModeKind, modal_analysis};
use vehicle_proc::loco::track_curve::{PiecewiseCurve, Segment};
use vehicle_proc::loco::{Locomotive, LocomotiveParams};
use vehicle_proc::wheelrail::{ContactGeometry, CreepModel, TrackGeometry};
use vehicle_proc::{Vehicle, VehicleSignals};

/// Runs the locomotive coupled to four in-loop Maxwell dampers (damper-proc's C-preset with
/// damping `c`), vehicle first with F_n held, then the dampers on the vehicle's stroke over the
/// step (Gauss-Seidel). Returns the vehicle signals and damper forces at every step end.
fn run_with_maxwell(
    loco: &mut Locomotive,
    c: f64,
    dt: f64,
    steps: usize,
) -> (Vec<VehicleSignals>, Vec<[f64; 4]>) {
    let mut dampers: Vec<Maxwell> = (0..4)
        .map(|_| Maxwell::new(MaxwellParams::preset(c), "c"))
        .collect();
    let start = loco.initialize();
    let f0 = std::array::from_fn(|i| {
        dampers[i]
            .initialize(start.damper_stroke_m[i], start.damper_velocity_m_per_s[i])
            .force_n
    });
    let (mut sig, mut forces) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    run_gauss_seidel(
        loco,
        start,
        f0,
        dt,
        steps,
        |i, input, dt| dampers[i].step(input, dt).force_n,
        |s, f| {
            sig.push(*s);
            forces.push(*f);
        },
    );
    (sig, forces)
}

/// Mean over whole cycles of a (possibly oscillating) steady signal: between the first and the
/// last upward crossing of its plain mean (the plain mean if it does not cross).
fn periodic_mean(x: &[f64]) -> f64 {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let ups: Vec<usize> = (1..x.len())
        .filter(|&i| x[i - 1] < m && x[i] >= m)
        .collect();
    match (ups.first(), ups.last()) {
        (Some(&a), Some(&b)) if b > a + 10 => x[a..b].iter().sum::<f64>() / (b - a) as f64,
        _ => m,
    }
}

fn mean_of(sig: &[VehicleSignals], get: impl Fn(&VehicleSignals) -> f64) -> f64 {
    sig.iter().map(&get).sum::<f64>() / sig.len() as f64
}

/// Quasi-static curving on R 190 m at 43 km/h (the reference study's S-curve radius and speed), no
/// cant, C800 dampers in the loop, on the flanged-cone stand-in (λ 0.10, 8 mm flangeway clearance,
/// 70° flange) with the creep stand-in. Checked in the steady curve against independent
/// quasi-static equilibria, not against the model's own equations:
/// * the eight rail-on-wheel lateral forces sum to `M V² / R` (whole-vehicle balance), 1 %;
/// * per wheelset, wheel forces plus axle-box force equal `m_w V² / R`, 1 % (averaged over whole
///   cycles: the leading wheelset of bogie 1 runs a ≈ 24 Hz, ±1 mm limit cycle against the
///   stand-in flange, independent of the step size);
/// * the leading wheelset of each bogie runs in steady flange contact on the outer (right) rail;
/// * each yaw damper's stroke equals the bogie–carbody relative yaw (chord geometry `x_b / R`
///   plus the bodies' own yaw) times its lateral arm, 3 %, with ≈ 0 steady force.
///
/// The same check with the real contact table and creep law:
/// [`quasi_static_curving_on_r190_with_the_real_contact_table_and_creep_law`].
#[test]
fn quasi_static_curving_on_r190_balances_the_centrifugal_force() {
    let p = LocomotiveParams::default();
    check_quasi_static_curving(
        Arc::new(FlangedCone::standard(0.10)),
        Arc::new(LinearCreep::from_params(&p)),
        -8e-3,
    );
}

/// The checks of [`quasi_static_curving_on_r190_balances_the_centrifugal_force`] for any
/// contact geometry and creep law; `flange_y_m`: the lateral displacement (toward the outer rail,
/// negative) beyond which a wheelset runs on its flange.
fn check_quasi_static_curving(
    contact: Arc<dyn ContactGeometry>,
    creep: Arc<dyn CreepModel>,
    flange_y_m: f64,
) {
    let v = 43.0 / 3.6;
    let r = 190.0;
    let track: Arc<dyn TrackGeometry> = Arc::new(PiecewiseCurve::circular(20.0, r, 220.0));
    let p = LocomotiveParams::default();
    let mut loco = Locomotive::new(p, contact, creep, track, v).unwrap();
    let dt = 1e-3;
    let steps = (200.0 / v / dt) as usize;
    let (sig, forces) = run_with_maxwell(&mut loco, 800e3, dt, steps);
    let last = &sig[sig.len() - 2000..];
    let a = v * v / r;
    let sum_y = mean_of(last, |s| s.wheel_lateral_force_n.iter().sum());
    eprintln!("ΣY = {sum_y:.1} N, M V²/R = {:.1} N", p.total_mass_kg() * a);
    assert_relative_eq!(sum_y, p.total_mass_kg() * a, max_relative = 0.01);
    for k in 0..4 {
        let hk = mean_of(last, |s| s.wheelset_lateral_force_n[k]);
        let yq = last
            .iter()
            .map(|s| vehicle_proc::metrics::yq_of(s, k))
            .fold(f64::NEG_INFINITY, f64::max);
        let y = mean_of(last, |s| s.wheelset_lateral_m[k]);
        let (ql, qr) = (
            mean_of(last, |s| s.wheel_vertical_force_n[2 * k]),
            mean_of(last, |s| s.wheel_vertical_force_n[2 * k + 1]),
        );
        let (yl, yr) = (
            mean_of(last, |s| s.wheel_lateral_force_n[2 * k]),
            mean_of(last, |s| s.wheel_lateral_force_n[2 * k + 1]),
        );
        eprintln!(
            "wheelset {}: y {:.2} mm, H {hk:.0} N, Y_L {yl:.0} Y_R {yr:.0} N, Q_L {ql:.0} Q_R {qr:.0} N, Y/Q max {yq:.3}",
            k + 1,
            y * 1e3
        );
        let series: Vec<f64> = last
            .iter()
            .map(|s| {
                s.wheel_lateral_force_n[2 * k]
                    + s.wheel_lateral_force_n[2 * k + 1]
                    + s.wheelset_lateral_force_n[k]
            })
            .collect();
        let spread = series
            .iter()
            .fold((f64::MAX, f64::MIN), |m, x| (m.0.min(*x), m.1.max(*x)));
        let bal = periodic_mean(&series);
        eprintln!(
            "   ΣY+H = {bal:.1} N over whole cycles (range {:.0} … {:.0}), m_w V²/R = {:.1} N",
            spread.0,
            spread.1,
            p.wheelset_mass_kg * a
        );
        assert!(
            (bal - p.wheelset_mass_kg * a).abs() < 0.01 * p.wheelset_mass_kg * a,
            "wheelset {k}: ΣY + H = {bal}"
        );
        if k == 0 || k == 2 {
            assert!(
                y < flange_y_m,
                "leading wheelset {} not in flange contact: y = {y}, flange from {flange_y_m}",
                k + 1
            );
        }
    }
    let (q, _) = loco.state();
    for (i, ex) in [-1.0, -1.0, 1.0, 1.0].iter().enumerate() {
        let j = i / 2;
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let x_b = if j == 0 { 4.5 } else { -4.5 };
        let rel_yaw = x_b / r + q[6 + 6 * j + 5] - q[5];
        let expect = ex * rel_yaw * side * p.yaw_damper_half_spacing_m;
        let st = mean_of(last, |s| s.damper_stroke_m[i]);
        let fm = forces[forces.len() - 2000..]
            .iter()
            .map(|f| f[i])
            .sum::<f64>()
            / 2000.0;
        eprintln!(
            "damper {i}: stroke {:.2} mm (relative yaw × arm {:.2} mm), force {fm:.1} N",
            st * 1e3,
            expect * 1e3
        );
        assert_relative_eq!(st, expect, max_relative = 0.03);
        assert!(fm.abs() < 100.0);
    }
}

/// The reference study's S-curve (two reverse R 190 m curves of 57 m, 6 m straight between, no
/// transitions, 120 m in all, plus 20 m tangents each end) at 43 km/h with C800 in the loop:
/// runs to the end with finite signals, and the metrics are computed (values printed; they are
/// stand-in figures until the real contact lands).
#[test]
fn s_curve_runs_to_the_end_with_c800_and_metrics_are_computed() {
    let seg = |l, k| Segment {
        length_m: l,
        curvature_1_per_m: k,
        cant_rad: 0.0,
    };
    let track: Arc<dyn TrackGeometry> = Arc::new(PiecewiseCurve::new(vec![
        seg(20.0, 0.0),
        seg(57.0, 1.0 / 190.0),
        seg(6.0, 0.0),
        seg(57.0, -1.0 / 190.0),
        seg(20.0, 0.0),
    ]));
    let v = 43.0 / 3.6;
    let p = LocomotiveParams::default();
    let contact = Arc::new(FlangedCone::standard(0.10));
    let mut loco =
        Locomotive::new(p, contact, Arc::new(LinearCreep::from_params(&p)), track, v).unwrap();
    let dt = 1e-3;
    let steps = ((loco.end_distance_m() - loco.start_distance_m()) / v / dt) as usize;
    let (sig, forces) = run_with_maxwell(&mut loco, 800e3, dt, steps);
    assert!(sig.iter().all(|s| {
        s.damper_stroke_m
            .iter()
            .chain(&s.wheel_vertical_force_n)
            .all(|x| x.is_finite())
    }));
    let m = vehicle_proc::metrics::compute(
        &sig,
        &forces,
        dt,
        &vehicle_proc::metrics::MetricsOptions::default(),
    )
    .unwrap();
    eprintln!(
        "S-curve C800 (stand-ins): {}",
        serde_json::to_string(&m).unwrap()
    );
    assert!(
        m.yaw_damper_force_max_n
            .iter()
            .all(|f| *f > 0.0 && f.is_finite())
    );
}

/// Cross-check of the modal analysis against the nonlinear time-domain model: at 200 km/h,
/// cone λ 0.70, C200 (damper-proc's Maxwell element in the loop, 0.25 ms Gauss-Seidel
/// coupling with the force held over the step, far below blow-off), a 10 nm disturbance of
/// wheelsets 1 and 3 in anti-phase (+, −) grows in the unstable bogie hunting mode. The 78-DOF
/// model has two unstable bogie modes close together (σ 2.105 1/s at 5.729 Hz and 1.903 1/s at
/// 5.702 Hz); a disturbance of wheelset 1 alone excites both and the fitted growth rate lies
/// between them (1.985 1/s, measured), the anti-phase disturbance excites mostly the faster
/// one. The growth rate and frequency of the
/// wheelset-1 lateral peaks between 2 s and 4 s must match the eigenvalue of the linearised
/// model (σ within 5 %, f within 2 %). C200, not C800 as in the 34-DOF model: with the traction
/// motors and hollow shafts C800 is (just) stable at 200 km/h on this cone (critical speed
/// ≈ 207 km/h, see docs/validation.md), C200 is not (≈ 157 km/h).
/// Measured (34-DOF model, C800): eigenvalue σ 1.267 1/s, 7.936 Hz; run-down σ 1.248 1/s.
/// Measured (78-DOF model, C200): eigenvalue σ 2.105 1/s, 5.729 Hz; run-down σ 2.090 1/s,
/// 5.750 Hz.
#[test]
fn run_down_matches_the_linearised_hunting_eigenvalue() {
    let v = 200.0 / 3.6;
    let mut loco = loco_on(0.70, tangent(), v);
    let m = modal_analysis(&loco, Some(LinearMaxwell::preset(200e3))).unwrap();
    let mode = m
        .lowest_damped_between(ModeKind::BogieLateral, 0.2, 15.0)
        .unwrap();
    assert!(
        mode.eigenvalue_re > 0.0,
        "expected the unstable hunting mode of the cone at 0.70"
    );
    for x in m.modes.iter().filter(|x| x.eigenvalue_re > 0.0) {
        eprintln!(
            "unstable mode: σ {:.3} 1/s, {:.3} Hz, {:?}",
            x.eigenvalue_re, x.frequency_hz, x.kind
        );
    }
    loco.disturb_wheelset(0, 1e-8, 0.0);
    loco.disturb_wheelset(2, -1e-8, 0.0);
    let dt: f64 = 2.5e-4;
    let (sig, _) = run_with_maxwell(&mut loco, 200e3, dt, (4.0 / dt) as usize);
    let y: Vec<f64> = sig.iter().map(|s| s.wheelset_lateral_m[0]).collect();
    // Positive peaks (parabolic interpolation) between 2 s and 4 s.
    let mut peaks = Vec::new();
    for i in (2.0 / dt) as usize..y.len() - 1 {
        if y[i] > y[i - 1] && y[i] >= y[i + 1] && y[i] > 0.0 {
            let (a, b, c) = (y[i - 1], y[i], y[i + 1]);
            let d = 0.5 * (a - c) / (a - 2.0 * b + c);
            peaks.push(((i as f64 + 1.0 + d) * dt, b - 0.25 * (a - c) * d));
        }
    }
    assert!(peaks.len() > 8, "too few peaks: {}", peaks.len());
    let n = peaks.len() as f64;
    let (st, sl) = peaks
        .iter()
        .fold((0.0, 0.0), |acc, (t, a)| (acc.0 + t, acc.1 + a.ln()));
    let (mt, ml) = (st / n, sl / n);
    let (num, den) = peaks.iter().fold((0.0, 0.0), |acc, (t, a)| {
        (acc.0 + (t - mt) * (a.ln() - ml), acc.1 + (t - mt).powi(2))
    });
    let sigma = num / den;
    let f = (peaks.len() - 1) as f64 / (peaks[peaks.len() - 1].0 - peaks[0].0);
    eprintln!(
        "eigenvalue: σ {:.3} 1/s, f {:.3} Hz | run-down: σ {sigma:.3} 1/s, f {f:.3} Hz",
        mode.eigenvalue_re, mode.frequency_hz
    );
    assert_relative_eq!(sigma, mode.eigenvalue_re, max_relative = 0.05);
    assert_relative_eq!(f, mode.frequency_hz, max_relative = 0.02);
}

/// The quasi-static curving check of [`quasi_static_curving_on_r190_balances_the_centrifugal_force`]
/// with the real wheel–rail parts: the `normal` state's contact table (S1002 on UIC60 1:40 at
/// gauge 1439 mm, flange back 1360 mm, λe 0.10) and the Kalker/Shen–Hedrick–Elkins creep law. The whole-vehicle lateral balance
/// ΣY = M V²/R, the per-wheelset balance and the yaw-damper chord strokes are checked against the
/// independent quasi-static equilibrium, and the leading wheelsets must run in flange contact.
#[test]
fn quasi_static_curving_on_r190_with_the_real_contact_table_and_creep_law() {
    let table = vehicle_proc::wheelrail::states::contact_table(
        vehicle_proc::wheelrail::states::WheelRailState::Normal,
    );
    let creep = vehicle_proc::wheelrail::creep::KalkerShe {
        params: vehicle_proc::wheelrail::creep::CreepParams::default(),
    };
    // Flange contact of the outer (right) wheel: from the smallest |y| toward the outer rail at
    // which its contact leaves the tread for the flange root (contact angle above 0.25 rad: the
    // S1002 tread is below 0.13 rad, its flange root 0.29-0.43 rad, its flank 1.0-1.2 rad); read
    // off the table itself, so that it follows the state's geometry.
    let flange_y_m = table
        .rows()
        .iter()
        .filter(|r| r.y_m < 0.0 && r.geometry.right.contact_angle_rad.abs() > 0.25)
        .map(|r| r.y_m)
        .fold(f64::NEG_INFINITY, f64::max);
    eprintln!("flange contact of the outer wheel from y = {flange_y_m}");
    assert!(flange_y_m.is_finite() && flange_y_m < -3e-3, "{flange_y_m}");
    check_quasi_static_curving(Arc::new(table), Arc::new(creep), flange_y_m);
}

/// The linear analysis' presets are the damper crate's (the two crates do not know each other).
#[test]
fn the_linear_presets_are_the_damper_presets() {
    for c in [200e3, 400e3, 600e3, 800e3] {
        let l = LinearMaxwell::preset(c);
        let d = MaxwellParams::preset(c);
        assert_eq!(
            (l.damping_ns_per_m, l.series_stiffness_n_per_m),
            (d.damping_ns_per_m, d.series_stiffness_n_per_m)
        );
    }
}
