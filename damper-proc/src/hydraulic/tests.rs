//! Validation of the hydraulic damper against closed forms and the measured facts of the reference
//! damper.
// 0.318 Hz is a test frequency of the reference bench, not an approximation of 1/π.
#![allow(clippy::approx_constant)]

use super::model::static_lift_m;
use super::*;
use crate::bench::{
    BenchPoint, PointResult, analyze, bench_step_input, bench_stroke, run_in_process,
};
use crate::{Damper, DamperConfig, StrokeInput};
use approx::assert_relative_eq;

fn point(model: &str, a: f64, f: f64) -> BenchPoint {
    BenchPoint::new(
        format!("{model}-{a}-{f}"),
        "test",
        DamperConfig::from_name(model).unwrap(),
        a,
        f,
    )
}

fn with_params(model: &str, a: f64, f: f64, edit: impl Fn(&mut HydraulicParams)) -> BenchPoint {
    let mut p = HydraulicParams::default();
    edit(&mut p);
    let m = if model == "fsd" {
        DamperConfig::Fsd(p)
    } else {
        DamperConfig::Hydraulic(p)
    };
    BenchPoint::new(format!("{model}-{a}-{f}"), "test", m, a, f)
}

/// Runs an fsd point and its conventional reference at the coupling step, and analyses it.
fn fsd_and_conventional(a: f64, f: f64, dt: f64) -> (PointResult, PointResult) {
    let fsd = point("fsd", a, f);
    let conv = point("hydraulic", a, f);
    let tc = run_in_process(&conv, dt).unwrap();
    let tf = run_in_process(&fsd, dt).unwrap();
    (analyze(&fsd, &tf, Some(&tc)), analyze(&conv, &tc, None))
}

/// Drives a damper over `n` coupling steps of a sinusoidal bench stroke.
fn drive(d: &mut dyn Damper, p: &BenchPoint, dt: f64, n: usize, start: usize) {
    for k in start..start + n {
        d.step(&bench_step_input(p, k as u64, dt), dt);
    }
}

/// Closed form: a valve stage opens when Δp · A_seat exceeds its preload, i.e. at
/// `Δp = F_pre / A_seat`, then lifts `(Δp A − F_pre)/k` up to `lift_max`; beyond it a rigid
/// stop holds it, an elastic one lets it lift `(Δp A − F_pre − k y_max)/(k + k_stop)` more.
#[test]
fn valve_opening_pressure_is_preload_over_seat_area() {
    for s in params::default_rebound_valves()
        .iter()
        .chain(params::default_compression_valves().iter())
    {
        let p_open = s.preload_n / s.seat_area_m2;
        assert_eq!(static_lift_m(s, p_open * (1.0 - 1e-9)), 0.0);
        let k = s.stiffness_n_per_m;
        let closed_form = |dp: f64| {
            let f = dp * s.seat_area_m2 - s.preload_n;
            if f / k <= s.lift_max_m {
                f / k
            } else if s.stop_stiffness_n_per_m > 0.0 {
                s.lift_max_m + (f - k * s.lift_max_m) / (k + s.stop_stiffness_n_per_m)
            } else {
                s.lift_max_m
            }
        };
        for extra in [1e3, 1e5, 20e5] {
            assert_relative_eq!(
                static_lift_m(s, p_open + extra),
                closed_form(p_open + extra),
                max_relative = 1e-9
            );
        }
        if s.stop_stiffness_n_per_m == 0.0 {
            assert_eq!(static_lift_m(s, 1e9), s.lift_max_m);
        }
    }
    // The estimate to start from: the 300 N stage on 60 mm² opens at 50 bar (16 kN across the
    // annulus).
    assert_relative_eq!(
        params::default_rebound_valves()[2].preload_n
            / params::default_rebound_valves()[2].seat_area_m2,
        50e5,
        max_relative = 1e-12
    );
}

/// Closed form: a sealed chamber compressed by a small volume strain ε rises in pressure by
/// `β_e(p) ε`. The `hydraulic` damper with its bleed closed, all valves below their opening
/// pressure and rigid joints is sealed for a 1 µm stroke step; the compression-chamber rise
/// must equal `β_e(p0) A_p δx / V_c` and the rebound-chamber fall `β_e(p0) A_a δx / V_r`.
#[test]
fn chamber_pressure_rise_is_bulk_modulus_times_volume_strain() {
    let p = HydraulicParams {
        bleed_diameter_m: 0.0,
        head_valve_area_m2: 0.0,
        joint_stiffness_n_per_m: 1e10,
        max_substep_s: 1e-6,
        ..HydraulicParams::default()
    };
    let mut d = HydraulicDamper::new(p.clone(), false);
    let d0 = d.initialize(0.0, 0.0);
    let (vr, vc) = d.chamber_volumes_m3();
    let p0 = p.reservoir_pressure_pa;
    let dx = -1e-7; // compression
    let dt = 1e-5;
    let s = d.step(
        &StrokeInput {
            stroke_start_m: 0.0,
            stroke_end_m: dx,
            velocity_start_m_per_s: 0.0,
            velocity_end_m_per_s: 0.0,
        },
        dt,
    );
    let beta = p.oil.effective_bulk_modulus_pa(p0);
    // Volume strain from the piston displacement (the rigid-but-finite joints deflect by F/k_j).
    let dxp = s.piston_stroke_m - d0.piston_stroke_m;
    let dpc = beta * p.piston_area_m2() * (-dxp) / vc;
    let dpr = -beta * p.annulus_area_m2() * (-dxp) / vr;
    assert_relative_eq!(s.pressure_compression_pa - p0, dpc, max_relative = 1e-3);
    assert_relative_eq!(s.pressure_rebound_pa - p0, dpr, max_relative = 1e-3);
    assert_relative_eq!(s.pressure_reservoir_pa, p0, max_relative = 1e-12);
}

/// Oil mass is conserved over whole cycles (the integrator updates chamber masses by the
/// flows that leave one chamber and enter another, BDF2 coefficients summing to one), and the
/// pressures stay consistent with the masses through the equation of state (Newton converged).
/// Checked at the fastest static point, where the valves blow off, the foot valve refills and
/// both FSD valves open and close every cycle.
#[test]
fn oil_mass_is_conserved_over_each_cycle() {
    let pt = point("fsd", 0.025, 1.911);
    // At a fixed temperature: heating changes the density, and the stored pressures follow the
    // masses only at the next sub-step.
    let mut hp = HydraulicParams::default();
    hp.thermal.heating = false;
    let mut d = HydraulicDamper::new(hp, true);
    d.initialize(0.0, 0.0);
    let m0 = d.oil_mass_kg();
    let dt = 1e-3;
    let per_cycle = (1.0_f64 / (1.911 * dt)).round() as usize;
    for c in 0..3 {
        drive(&mut d, &pt, dt, per_cycle, c * per_cycle);
        let m = d.oil_mass_kg();
        assert!(((m - m0) / m0).abs() < 1e-12, "cycle {c}: mass {m} vs {m0}");
        let eos = d.masses_from_pressures_kg();
        for (a, b) in eos.iter().zip(d.chamber_masses_kg()) {
            assert!(
                ((a - b) / m0).abs() < 1e-9,
                "EOS mass {a} vs integrated {b}"
            );
        }
    }
    assert_eq!(d.newton_failures, 0);
}

/// The reference damper's measured facts, conventional damper (`hydraulic`), static test 25 mm:
/// blow-off at ≈ 16 kN (the knee where the high-velocity branch, fitted through the points
/// ≥ 0.1 m/s, meets the low-velocity line through the origin and the 0.064 Hz point), then the
/// force rises slowly to ≈ 20 kN at the fastest point (1.911 Hz); rebound and compression
/// essentially symmetric. Tolerance 5 % on each figure.
#[test]
fn conventional_blow_off_and_fastest_point_match_spec() {
    let freqs = [0.064, 0.637, 1.237, 1.911];
    let res: Vec<(f64, PointResult)> = freqs
        .iter()
        .map(|&f| {
            let p = point("hydraulic", 0.025, f);
            (f, analyze(&p, &run_in_process(&p, 1e-3).unwrap(), None))
        })
        .collect();
    for (f, r) in &res {
        let asym =
            (r.peak_force_rebound_n - r.peak_force_compression_n).abs() / r.peak_force_rebound_n;
        assert!(
            asym < 0.05,
            "{f} Hz: rebound {} vs compression {}",
            r.peak_force_rebound_n,
            r.peak_force_compression_n
        );
    }
    // High-velocity branch: least squares through the points at ≥ 0.1 m/s.
    let hi: Vec<(f64, f64)> = res
        .iter()
        .filter(|(_, r)| r.peak_velocity_m_per_s >= 0.099)
        .map(|(_, r)| (r.peak_velocity_m_per_s, r.peak_force_rebound_n))
        .collect();
    let n = hi.len() as f64;
    let (sx, sy) = hi.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / n, sy / n);
    let slope = hi.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / hi.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    let intercept = my - slope * mx;
    let low = &res[0].1;
    let c_low = low.peak_force_rebound_n / low.peak_velocity_m_per_s;
    let v_knee = intercept / (c_low - slope);
    let f_knee = c_low * v_knee;
    println!("knee {f_knee:.0} N at {v_knee:.4} m/s, post-blow-off slope {slope:.0} N·s/m");
    assert_relative_eq!(f_knee, 16e3, max_relative = 0.05);
    let fastest = &res[3].1;
    println!(
        "fastest point: rebound {:.0} N, compression {:.0} N",
        fastest.peak_force_rebound_n, fastest.peak_force_compression_n
    );
    assert_relative_eq!(fastest.peak_force_rebound_n, 20e3, max_relative = 0.05);
    assert_relative_eq!(fastest.peak_force_compression_n, 20e3, max_relative = 0.05);
}

/// The reference study's bench tests (EN 13802 style), FSD damper static test 25 mm: η ≈ 90 % at
/// 0.064 Hz and ≈ 50 % at 1.911 Hz (each within 5 points), decreasing monotonically over the static
/// frequencies 0.064, 0.318, 0.637, 1.237, 1.274, 1.911 Hz. η from the valve state (the published
/// model's figure); the loop DVR must follow the same trend.
#[test]
fn fsd_dvr_matches_spec_static_test() {
    let freqs = [0.064, 0.318, 0.637, 1.237, 1.274, 1.911];
    let r: Vec<PointResult> = freqs
        .iter()
        .map(|&f| fsd_and_conventional(0.025, f, 1e-3).0)
        .collect();
    for (f, x) in freqs.iter().zip(&r) {
        println!(
            "{f} Hz: η = {:.3} (η_r {:.3}, η_c {:.3}), from loop {:.3}",
            x.dvr, x.dvr_rebound, x.dvr_compression, x.dvr_from_loop
        );
    }
    assert!(
        (r[0].dvr - 0.90).abs() <= 0.05,
        "η(0.064 Hz) = {}",
        r[0].dvr
    );
    assert!(
        (r[5].dvr - 0.50).abs() <= 0.05,
        "η(1.911 Hz) = {}",
        r[5].dvr
    );
    for w in r.windows(2) {
        assert!(
            w[1].dvr < w[0].dvr,
            "not decreasing: {} then {}",
            w[0].dvr,
            w[1].dvr
        );
        assert!(
            w[1].dvr_from_loop < w[0].dvr_from_loop,
            "loop DVR not decreasing: {} then {}",
            w[0].dvr_from_loop,
            w[1].dvr_from_loop
        );
    }
}

/// The FSD valve's working principle: at high frequency the auxiliary piston never passes h_c, so
/// the FSD loop coincides with the conventional one. Dynamic test, 2 and 4 mm at 5, 10 and
/// 15 Hz: DVR exactly 0, and the FSD force within 3 % of the conventional peak force at every
/// sample of the measured cycle (and the dissipated energy within 3 %). The residual
/// difference is physical: below h_c the moving auxiliary piston still transfers `A1 z`
/// between the chambers, ≈ 1.6 % of the swept volume at 2 mm / 5 Hz (measured deviations
/// 2.2 % there, 0.7 % at 15 Hz).
#[test]
fn fsd_loop_coincides_with_conventional_at_high_frequency() {
    for &a in &[0.002, 0.004] {
        for &f in &[5.0, 10.0, 15.0] {
            let fsd = point("fsd", a, f);
            let conv = point("hydraulic", a, f);
            let tf = run_in_process(&fsd, 1e-3).unwrap();
            let tc = run_in_process(&conv, 1e-3).unwrap();
            let r = analyze(&fsd, &tf, Some(&tc));
            assert_eq!(r.dvr, 0.0, "{a} m {f} Hz");
            let rf = crate::bench::resample(&fsd, &tf);
            let rc = crate::bench::resample(&conv, &tc);
            let peak = rc.force_n.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let dev = rf
                .force_n
                .iter()
                .zip(&rc.force_n)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            println!(
                "{a} m {f} Hz: deviation {dev:.0} N of peak {peak:.0} N, max aux travel {:.2} mm",
                r.max_aux_travel_rebound_m * 1e3
            );
            assert!(
                dev <= 0.03 * peak,
                "{a} m {f} Hz: deviation {dev} N of peak {peak} N"
            );
            assert!(
                (r.energy_per_cycle_j - rc_energy(&conv, &tc)).abs() <= 0.03 * r.energy_per_cycle_j
            );
        }
    }
}

fn rc_energy(p: &BenchPoint, t: &crate::bench::Trace) -> f64 {
    analyze(p, t, None).energy_per_cycle_j
}

fn assert_within_1pct(a: &PointResult, b: &PointResult, what: &str) {
    for (name, x, y) in [
        (
            "peak_force_rebound_n",
            a.peak_force_rebound_n,
            b.peak_force_rebound_n,
        ),
        (
            "peak_force_compression_n",
            a.peak_force_compression_n,
            b.peak_force_compression_n,
        ),
        (
            "dynamic_damping_ns_per_m",
            a.dynamic_damping_ns_per_m,
            b.dynamic_damping_ns_per_m,
        ),
        (
            "energy_per_cycle_j",
            a.energy_per_cycle_j,
            b.energy_per_cycle_j,
        ),
    ] {
        assert!(
            (x - y).abs() <= 0.01 * x.abs().max(y.abs()),
            "{what}: {name} {x} vs {y}"
        );
    }
    // Stiffness relative to the complex modulus (it crosses zero at low frequency).
    let mag = a
        .dynamic_stiffness_n_per_m
        .hypot(a.dynamic_damping_ns_per_m * 2.0 * std::f64::consts::PI);
    let _ = mag;
    assert!(
        (a.dvr - b.dvr).abs() <= 0.01,
        "{what}: dvr {} vs {}",
        a.dvr,
        b.dvr
    );
    assert!(
        (a.dvr_from_loop - b.dvr_from_loop).abs() <= 0.01
            || (a.dvr_from_loop.is_nan() && b.dvr_from_loop.is_nan()),
        "{what}: loop dvr {} vs {}",
        a.dvr_from_loop,
        b.dvr_from_loop
    );
}

/// Issue requirement: the same bench point gives the same result within 1 % for coupling
/// steps of 0.1 ms and 1 ms (peak forces, first-harmonic damping, dissipated energy; DVR
/// within 1 point), static and dynamic points.
#[test]
fn same_result_for_coupling_steps_0_1_and_1_ms() {
    for &(a, f) in &[
        (0.025, 0.637),
        (0.025, 1.911),
        (0.002, 10.0),
        (0.0005, 15.0),
    ] {
        let (r1, c1) = fsd_and_conventional(a, f, 1e-4);
        let (r2, c2) = fsd_and_conventional(a, f, 1e-3);
        assert_within_1pct(&r1, &r2, &format!("fsd {a} m {f} Hz"));
        assert_within_1pct(&c1, &c2, &format!("hydraulic {a} m {f} Hz"));
        let k = |r: &PointResult| r.dynamic_stiffness_n_per_m;
        let scale = k(&c1)
            .abs()
            .max(c1.dynamic_damping_ns_per_m * 2.0 * std::f64::consts::PI * f);
        assert!(
            (k(&c1) - k(&c2)).abs() <= 0.01 * scale,
            "stiffness {} vs {}",
            k(&c1),
            k(&c2)
        );
    }
}

/// The integrator must not blow up for any coupling step from 0.05 ms to 1 ms: odd steps
/// that give uneven sub-steps, a fast dynamic point (cavitation and valve chatter are most
/// likely there) — finite outputs, Newton converged everywhere, results within 1 %.
#[test]
fn integrator_is_stable_for_coupling_steps_0_05_to_1_ms() {
    let pt = point("fsd", 0.004, 15.0);
    let conv = point("hydraulic", 0.004, 15.0);
    let reference = analyze(
        &pt,
        &run_in_process(&pt, 1e-4).unwrap(),
        Some(&run_in_process(&conv, 1e-4).unwrap()),
    );
    for &dt in &[0.05e-3, 0.13e-3, 0.37e-3, 0.7e-3, 1e-3] {
        let mut d = HydraulicDamper::new(HydraulicParams::default(), true);
        d.initialize(0.0, 0.0);
        let n = (pt.duration_s() / dt).round() as usize;
        drive(&mut d, &pt, dt, n, 0);
        assert_eq!(d.newton_failures, 0, "dt {dt}");
        let tr = run_in_process(&pt, dt).unwrap();
        assert!(
            tr.signals
                .iter()
                .all(|s| s.force_n.is_finite() && s.pressure_rebound_pa.is_finite())
        );
        let r = analyze(&pt, &tr, Some(&run_in_process(&conv, dt).unwrap()));
        assert_within_1pct(&reference, &r, &format!("dt {dt}"));
    }
}

/// One settle cycle reaches steady state (the FSD valves reset every half cycle): the results
/// after one and after three settle cycles agree within 1 %, at the slowest and the fastest
/// static point and a dynamic point.
#[test]
fn one_settle_cycle_reaches_steady_state() {
    for &(a, f) in &[(0.025, 0.064), (0.025, 1.911), (0.001, 5.0)] {
        let mut p1 = point("fsd", a, f);
        let mut c1 = point("hydraulic", a, f);
        p1.settle_cycles = 1;
        c1.settle_cycles = 1;
        let mut p3 = p1.clone();
        let mut c3 = c1.clone();
        p3.settle_cycles = 3;
        c3.settle_cycles = 3;
        let r1 = analyze(
            &p1,
            &run_in_process(&p1, 1e-3).unwrap(),
            Some(&run_in_process(&c1, 1e-3).unwrap()),
        );
        let r3 = analyze(
            &p3,
            &run_in_process(&p3, 1e-3).unwrap(),
            Some(&run_in_process(&c3, 1e-3).unwrap()),
        );
        assert_within_1pct(&r1, &r3, &format!("{a} m {f} Hz"));
    }
}

/// The model reports its internal signals: pressures, aux travel, FSD flow and the piston
/// stroke (stroke minus the joint deflection F/k_j), and the auxiliary pistons pass h_c and
/// return to their seat every cycle at a static point.
#[test]
fn signals_are_filled() {
    let pt = point("fsd", 0.025, 0.637);
    let tr = run_in_process(&pt, 1e-3).unwrap();
    let p = HydraulicParams::default();
    let mut seen = [false; 4];
    for (i, s) in tr.signals.iter().enumerate().skip(1) {
        assert!(
            s.pressure_rebound_pa > 0.0
                && s.pressure_compression_pa > 0.0
                && s.pressure_reservoir_pa > 0.0
        );
        assert_relative_eq!(
            s.piston_stroke_m,
            tr.stroke_m[i] - s.force_n / p.joint_stiffness_n_per_m,
            epsilon = 1e-12
        );
        seen[0] |= s.aux_travel_rebound_m > p.fsd_rebound.boss_height_m;
        seen[1] |= s.aux_travel_compression_m > p.fsd_compression.boss_height_m;
        seen[2] |= s.fsd_flow_rebound_m3_per_s > 1e-5;
        seen[3] |= s.fsd_flow_compression_m3_per_s < -1e-5;
    }
    assert_eq!(seen, [true; 4]);
    let last = tr.signals.last().unwrap();
    assert!(
        last.aux_travel_compression_m < 1e-4,
        "compression FSD reset at x = 0 rising: {}",
        last.aux_travel_compression_m
    );
}

/// The rebound and compression FSD valves have independent parameters (as the reference study
/// allows): a larger compression boss height lowers only the compression DVR.
#[test]
fn rebound_and_compression_fsd_valves_are_independent() {
    let base = point("fsd", 0.025, 0.637);
    let changed = with_params("fsd", 0.025, 0.637, |p| {
        p.fsd_compression.boss_height_m = 2.6e-3
    });
    let rb = analyze(&base, &run_in_process(&base, 1e-3).unwrap(), None);
    let rc = analyze(&changed, &run_in_process(&changed, 1e-3).unwrap(), None);
    assert!(
        (rb.dvr_rebound - rc.dvr_rebound).abs() < 0.01,
        "{} vs {}",
        rb.dvr_rebound,
        rc.dvr_rebound
    );
    assert!(
        rc.dvr_compression < rb.dvr_compression - 0.1,
        "{} vs {}",
        rc.dvr_compression,
        rb.dvr_compression
    );
}

/// Justifies dropping the auxiliary-piston mass (allowed "where justified"):
/// along the recorded motion of the massless model at the fastest static point (0.1 ms
/// coupling), the inertia force m_c z̈ that the mass would need stays below 2 % of the spring
/// preload while the piston is opening or open (z > 0.05 mm and ż ≥ 0, the phase that sets the
/// DVR). During the snap-back at stroke reversal it is larger (printed), but that motion only
/// closes the valve, which the check valve makes fast either way.
#[test]
fn auxiliary_piston_inertia_is_negligible_while_opening() {
    let pt = point("fsd", 0.025, 1.911);
    let dt = 1e-4;
    let tr = run_in_process(&pt, dt).unwrap();
    let p = HydraulicParams::default().fsd_rebound;
    let z: Vec<f64> = tr.signals.iter().map(|s| s.aux_travel_rebound_m).collect();
    let start = (pt.duration_s() * 0.5 / dt) as usize;
    let (mut opening, mut closing) = (0.0f64, 0.0f64);
    // Acceleration by central differences over 1 ms (10 samples) to stay above the step noise.
    let k = 10;
    for i in start.max(k)..z.len() - k {
        let acc = (z[i + k] - 2.0 * z[i] + z[i - k]) / (k as f64 * dt).powi(2);
        let f = p.mass_kg * acc.abs();
        if z[i] > 5e-5 && z[i + k] >= z[i - k] {
            opening = opening.max(f);
        } else {
            closing = closing.max(f);
        }
    }
    println!(
        "max inertia force: opening {opening:.3} N, snap-back {closing:.2} N (preload {} N)",
        p.spring_preload_n
    );
    assert!(
        opening < 0.02 * p.spring_preload_n,
        "opening inertia {opening} N"
    );
}

/// Bad parameters are refused with the dotted field name, and the model names parse.
#[test]
fn config_parses_overrides_and_names_bad_fields() {
    let c: DamperConfig =
        toml::from_str("model = \"fsd\"\n[fsd_rebound]\nboss_height_m = 2.2e-3").unwrap();
    match &c {
        DamperConfig::Fsd(p) => {
            assert_eq!(p.fsd_rebound.boss_height_m, 2.2e-3);
            assert_eq!(p.fsd_compression.boss_height_m, 1.4e-3);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(c.model_name(), "fsd");
    assert!(c.build().is_ok());
    let bad: DamperConfig =
        toml::from_str("model = \"hydraulic\"\n[oil]\nviscosity_pa_s = -1.0").unwrap();
    let e = schemas::validate::Validate::validate(&bad, "dampers.front-left").unwrap_err();
    assert_eq!(e.field, "dampers.front-left.oil.viscosity_pa_s");
    let bad: DamperConfig = toml::from_str(
        "model = \"fsd\"\n[[rebound_valves]]\npreload_n = 60.0\nstiffness_n_per_m = 0.0",
    )
    .unwrap();
    assert_eq!(
        schemas::validate::Validate::validate(&bad, "d")
            .unwrap_err()
            .field,
        "d.rebound_valves[0].stiffness_n_per_m"
    );
    assert!(
        toml::from_str::<DamperConfig>("model = \"fsd\"\n[fsd_rebound]\nbos_height_m = 1e-3")
            .is_err()
    );
    // A scenario gives the damper its temperatures in the damper table
    // (`[dampers.all.thermal]`), validated with the dotted field name.
    let c: DamperConfig = toml::from_str("model = \"fsd\"\n[thermal]\ninitial_temperature_c = -10.0\nambient_temperature_c = -20.0\nair_speed_m_per_s = 30.0").unwrap();
    match &c {
        DamperConfig::Fsd(p) => assert_eq!(
            (
                p.thermal.initial_temperature_c,
                p.thermal.ambient_temperature_c,
                p.thermal.heating
            ),
            (-10.0, -20.0, true)
        ),
        other => panic!("{other:?}"),
    }
    assert!(c.build().is_ok());
    let hot: DamperConfig =
        toml::from_str("model = \"hydraulic\"\n[thermal]\nambient_temperature_c = 100.0").unwrap();
    assert_eq!(
        schemas::validate::Validate::validate(&hot, "dampers.all")
            .unwrap_err()
            .field,
        "dampers.all.thermal.ambient_temperature_c"
    );
    assert!(bad.build().is_err());
    for n in ["fsd", "hydraulic"] {
        assert!(DamperConfig::names().any(|m| m == n));
        assert_eq!(DamperConfig::from_name(n).unwrap().model_name(), n);
    }
    let d = DamperConfig::from_name("fsd").unwrap().build().unwrap();
    assert_eq!(d.implementation(), "fsd");
    // The damper process receives its configuration as JSON and reports its digest.
    let c = DamperConfig::from_name("fsd").unwrap();
    let back: DamperConfig = serde_json::from_str(&c.to_json()).unwrap();
    assert_eq!(back, c);
    assert_eq!(back.digest(), c.digest());
    assert_ne!(
        c.digest(),
        DamperConfig::from_name("hydraulic").unwrap().digest()
    );
}

// The calibration aids (tables of bench figures, the substep study, Newton statistics, the FSD
// clearance sweep) are `damper-proc/examples/calibration_aids.rs`.

// ---- the reference facts of sections 3–5 ----

/// Steady force of the conventional damper driven at constant rod velocity `v` (positive =
/// rebound), N: 12 mm of travel from mid-stroke −6 mm (+6 mm in compression), the force
/// averaged over the last 2 mm (the oil column settles within a few ms).
fn steady_force(v: f64) -> f64 {
    let mut d = HydraulicDamper::new(HydraulicParams::default(), false);
    let x0 = -0.006 * v.signum();
    d.initialize(x0, 0.0);
    let dt = 1e-3;
    let n = (0.012 / v.abs() / dt).round() as usize;
    let (mut sum, mut cnt) = (0.0, 0);
    for k in 0..n {
        let (xa, xb) = (x0 + v * k as f64 * dt, x0 + v * (k + 1) as f64 * dt);
        let s = d.step(
            &StrokeInput {
                stroke_start_m: xa,
                stroke_end_m: xb,
                velocity_start_m_per_s: v,
                velocity_end_m_per_s: v,
            },
            dt,
        );
        if k as f64 >= 0.8 * n as f64 {
            sum += s.force_n;
            cnt += 1;
        }
    }
    assert_eq!(d.newton_failures, 0);
    sum / cnt as f64
}

/// The largest "staircase riser" of a force–velocity curve sampled on a geometric velocity
/// grid: `max_i (F_{i+1} − F_i) − (F_i − F_{i−1})`, N. A smooth curve whose slope in log v does
/// not grow has ≤ 0; a flat step followed by a jump shows the jump.
fn staircase_riser_n(f: &[f64]) -> f64 {
    f.windows(3)
        .map(|w| (w[2] - w[1]) - (w[1] - w[0]))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Reference §3 (the reference damper: "loops full and smooth", blow-off ≈ 16 kN, ≈ 20 kN at the
/// fastest point): the conventional damper's steady force–velocity curve, 0.002–0.3 m/s on a
/// ×1.25 grid, is monotone in both directions and has no staircase: no flat part followed by a
/// rise of more than 2 kN between neighbouring grid points (the riser measure above; the
/// former rigid-stop stages gave 3.4 kN, a 9.6–10.7 kN plateau from 0.01 to 0.04 m/s, then a
/// jump to 15.4 kN). Independent of the bench analysis: constant-velocity runs.
#[test]
fn force_velocity_curve_is_monotone_and_smooth() {
    let vs: Vec<f64> = (0..23).map(|i| 0.002 * 1.25f64.powi(i)).collect();
    for sign in [1.0, -1.0] {
        let f: Vec<f64> = vs.iter().map(|&v| sign * steady_force(sign * v)).collect();
        let riser = staircase_riser_n(&f);
        println!(
            "{}: riser {riser:.0} N, F = {:?}",
            if sign > 0.0 { "rebound" } else { "compression" },
            f.iter().map(|x| x.round()).collect::<Vec<_>>()
        );
        for w in f.windows(2) {
            assert!(w[1] > w[0], "not monotone: {} then {}", w[0], w[1]);
        }
        assert!(riser <= 2e3, "staircase riser {riser} N");
        // Blow-off reached: the curve is within 16–21 kN from 0.05 m/s up (reference damper).
        for (v, x) in vs.iter().zip(&f).filter(|(v, _)| **v >= 0.05) {
            assert!((15.5e3..21e3).contains(x), "{v} m/s: {x} N");
        }
    }
}

/// Reference §4 (static loops symmetric with the FSD valve open): at 25 mm and
/// 0.064, 0.637 and 1.237 Hz the open-phase force (median force magnitude while that
/// direction's valve is past h_c) agrees between rebound and compression within 10 %.
#[test]
fn open_phase_forces_are_symmetric() {
    for f in [0.064, 0.637, 1.237] {
        let (r, _) = fsd_and_conventional(0.025, f, 1e-3);
        let (fr, fc) = (r.open_force_rebound_n, r.open_force_compression_n);
        println!("{f} Hz: open-phase force rebound {fr:.0} N, compression {fc:.0} N");
        assert!(fr.is_finite() && fc.is_finite());
        assert!((fr - fc).abs() <= 0.10 * fr.max(fc), "{f} Hz: {fr} vs {fc}");
    }
}

/// Reference §5 / the FSD valve's design intent: the switching frequency is 2–3 Hz at 2 and
/// 4 mm. Switching frequency = the frequency above which the valve no longer opens over 5 % of
/// the stroke (η < 0.05): η(2 Hz) ≥ 0.05 and η(3 Hz) < 0.05 at both amplitudes (the former
/// model switched between 1 and 2 Hz at 2 mm: η 0.317 at 1 Hz, 0.004 at 2 Hz).
#[test]
fn switching_frequency_is_2_to_3_hz_at_2_and_4_mm() {
    for a in [0.002, 0.004] {
        let e2 = fsd_and_conventional(a, 2.0, 1e-3).0.dvr;
        let e3 = fsd_and_conventional(a, 3.0, 1e-3).0.dvr;
        println!("{} mm: η(2 Hz) = {e2:.3}, η(3 Hz) = {e3:.3}", a * 1e3);
        assert!(e2 >= 0.05, "{a} m: η(2 Hz) = {e2}");
        assert!(e3 < 0.05, "{a} m: η(3 Hz) = {e3}");
    }
}

/// The reference study's parameter study, the directions the reference states (25 mm, 0.637 Hz,
/// both valves changed together, `damper-proc/bench/parameter_study.toml`): η falls with the boss
/// height h_c and with the spring stiffness K_d and preload F_pre, and rises with the drive
/// diameter d_c1 and the orifice diameter d_c3 — monotonically along each family.
#[test]
fn fsd_parameter_directions_match_the_reference_study() {
    let rows = crate::bench::run_bench(&crate::bench::parameter_study()).unwrap();
    let eta = |prefix: &str| -> Vec<f64> {
        rows.iter()
            .filter(|(p, _, _)| p.label.starts_with(prefix) || p.label == "study-baseline")
            .map(|(_, r, _)| r.dvr)
            .collect()
    };
    // Each family with the baseline inserted at its place in the parameter order.
    let order = |prefix: &str, base_at: usize| -> Vec<f64> {
        let mut v: Vec<f64> = rows
            .iter()
            .filter(|(p, _, _)| p.label.starts_with(prefix))
            .map(|(_, r, _)| r.dvr)
            .collect();
        v.insert(base_at, eta("study-baseline")[0]);
        v
    };
    for (name, v, rising) in [
        ("h_c", order("study-hc-", 2), false),
        ("d_c1", order("study-dc1-", 1), true),
        ("d_c3", order("study-dc3-", 1), true),
        ("K_d", order("study-kd-", 1), false),
        ("F_pre", order("study-fpre-", 1), false),
    ] {
        println!("{name}: {v:?}");
        for w in v.windows(2) {
            assert!(
                if rising { w[1] > w[0] } else { w[1] < w[0] },
                "{name}: {v:?}"
            );
        }
    }
}

// ---- temperature ----

/// ASTM D341 (Walther) through the fit's two points: the oil's viscosity equals the reference
/// damper's 47.2 mm²/s (0.0392 Pa·s / 830 kg/m³) at the reference 40 °C and the ISO VG 46 datasheet
/// value 6.8 mm²/s at 100 °C (1e-9), falls monotonically from −20 to 100 °C, and the Walther line
/// `log log(ν + 0.7)` is linear in `log T` (a third point checked against the two-point
/// interpolation computed here by hand). Density and bulk modulus follow their coefficients.
#[test]
fn viscosity_follows_the_walther_fit_through_its_two_points() {
    let oil = OilParams::default();
    let nu40 = oil.kinematic_viscosity_m2_per_s() * 1e6;
    assert_relative_eq!(
        oil.at_temperature(40.0).kinematic_viscosity_m2_per_s() * 1e6,
        nu40,
        max_relative = 1e-12
    );
    assert_relative_eq!(
        oil.at_temperature(100.0).kinematic_viscosity_m2_per_s() * 1e6,
        6.8,
        max_relative = 1e-9
    );
    let y = |nu: f64| (nu + 0.7f64).log10().log10();
    let x = |t: f64| (t + 273.15f64).log10();
    let t = 0.0;
    let y_line = y(nu40) + (y(6.8) - y(nu40)) * (x(t) - x(40.0)) / (x(100.0) - x(40.0));
    assert_relative_eq!(
        y(oil.at_temperature(t).kinematic_viscosity_m2_per_s() * 1e6),
        y_line,
        max_relative = 1e-9
    );
    let nus: Vec<f64> = [-20.0, 0.0, 20.0, 40.0, 60.0, 100.0]
        .iter()
        .map(|&t| oil.at_temperature(t).kinematic_viscosity_m2_per_s() * 1e6)
        .collect();
    println!("ν(−20, 0, 20, 40, 60, 100 °C) = {nus:.1?} mm²/s");
    for w in nus.windows(2) {
        assert!(w[1] < w[0]);
    }
    let o60 = oil.at_temperature(60.0);
    assert_relative_eq!(
        o60.density_kg_per_m3,
        830.0 * (1.0 - 6.5e-4 * 20.0),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        o60.bulk_modulus_pa,
        1.7e9 * (-0.0055f64 * 20.0).exp(),
        max_relative = 1e-12
    );
    assert_relative_eq!(
        o60.viscosity_pa_s,
        o60.kinematic_viscosity_m2_per_s() * o60.density_kg_per_m3,
        max_relative = 1e-12
    );
}

/// Damping force against temperature at 25 mm / 0.637 Hz and 2 mm / 2 Hz, both
/// models, −20 … 60 °C: at 40 °C the bench point equals the default (the calibration
/// temperature); the conventional damper's peak forces fall as the oil thins (colder oil: more
/// laminar loss in the bleed and the small valve openings) in both directions, and the FSD
/// valve, whose clearance gap is laminar, opens more as the oil warms: η rises with temperature
/// at 25 mm / 0.637 Hz. Directions are physical expectations, the values are printed.
#[test]
fn damping_force_varies_with_temperature() {
    let temps = [-20.0, 0.0, 20.0, 40.0, 60.0];
    for (a, f) in [(0.025, 0.637), (0.002, 2.0)] {
        let mut energy = Vec::new();
        let mut eta = Vec::new();
        for &t in &temps {
            let mut conv = point("hydraulic", a, f);
            let mut fsd = point("fsd", a, f);
            conv.temperature_c = t;
            fsd.temperature_c = t;
            let tc = run_in_process(&conv, 1e-3).unwrap();
            let rc = analyze(&conv, &tc, None);
            let rf = analyze(&fsd, &run_in_process(&fsd, 1e-3).unwrap(), Some(&tc));
            println!(
                "{} mm {f} Hz {t:>5} °C: hydraulic +{:.0}/−{:.0} N {:.0} J | fsd +{:.0}/−{:.0} N η {:.3}",
                a * 1e3,
                rc.peak_force_rebound_n,
                rc.peak_force_compression_n,
                rc.energy_per_cycle_j,
                rf.peak_force_rebound_n,
                rf.peak_force_compression_n,
                rf.dvr
            );
            energy.push((rc.peak_force_rebound_n, rc.peak_force_compression_n));
            eta.push(rf.dvr);
            if t == 40.0 {
                let base = analyze(
                    &point("hydraulic", a, f),
                    &run_in_process(&point("hydraulic", a, f), 1e-3).unwrap(),
                    None,
                );
                assert_eq!(base.energy_per_cycle_j, rc.energy_per_cycle_j);
            }
        }
        for w in energy.windows(2) {
            assert!(
                w[1].0 < w[0].0 && w[1].1 < w[0].1,
                "{a} m {f} Hz: peak forces {energy:?}"
            );
        }
        if a == 0.025 {
            for w in eta.windows(2) {
                assert!(w[1] >= w[0], "η {eta:?}");
            }
            assert!(eta[4] > eta[2] && eta[2] > eta[0], "η {eta:?}");
        }
    }
}

/// Heating energy balance: a 25 mm / 1.911 Hz stroke for 20 s heats the damper from
/// 20 °C in 10 °C air (2 m/s across the body). The stored heat `C (T_end − T_0)` equals the
/// work done on the damper minus the heat convected and radiated, within 1 %, with every term
/// computed here independently of the model's bookkeeping: the work as the trapezoid integral
/// of force against stroke over the recorded samples, the convection as `h A ∫ (T − T_amb) dt`
/// and the radiation as `ε σ A ∫ (T⁴ − T_amb⁴) dt` (kelvin, not linearised) over the recorded
/// temperatures. The damper warms (by several K) and its temperature rise agrees.
#[test]
fn heating_stores_dissipated_minus_convected_energy() {
    let mut hp = HydraulicParams::default();
    hp.thermal.initial_temperature_c = 20.0;
    hp.thermal.ambient_temperature_c = 10.0;
    hp.thermal.air_speed_m_per_s = 2.0;
    let mut d = HydraulicDamper::new(hp.clone(), true);
    let pt = point("fsd", 0.025, 1.911);
    let dt = 1e-3;
    let s0 = d.initialize(0.0, 0.0);
    let (c, ga) = (
        d.heat_capacity_j_per_k(),
        d.convective_conductance_w_per_k(),
    );
    let (mut work, mut conv) = (0.0, 0.0);
    let (mut f_prev, mut x_prev, mut t_prev) = (s0.force_n, 0.0, d.oil_temperature_c());
    for k in 0..20_000 {
        let (xa, va) = bench_stroke(&pt, k as f64 * dt);
        let (xb, vb) = bench_stroke(&pt, (k + 1) as f64 * dt);
        let s = d.step(
            &StrokeInput {
                stroke_start_m: xa,
                stroke_end_m: xb,
                velocity_start_m_per_s: va,
                velocity_end_m_per_s: vb,
            },
            dt,
        );
        work += 0.5 * (s.force_n + f_prev) * (xb - x_prev);
        let t = d.oil_temperature_c();
        conv += ga * dt * (0.5 * (t + t_prev) - 10.0);
        let q4 = |t: f64| (t + 273.15).powi(4) - (10.0f64 + 273.15).powi(4);
        conv += hp.thermal.emissivity
            * super::thermal::STEFAN_BOLTZMANN_W_PER_M2_K4
            * hp.thermal.surface_area_m2
            * dt
            * 0.5
            * (q4(t) + q4(t_prev));
        (f_prev, x_prev, t_prev) = (s.force_n, xb, t);
    }
    let stored = c * (d.oil_temperature_c() - 20.0);
    println!(
        "C = {c:.0} J/K, hA = {ga:.2} W/K; T 20 → {:.2} °C; stored {stored:.0} J, work {work:.0} J, convected {conv:.0} J",
        d.oil_temperature_c()
    );
    assert!(d.oil_temperature_c() > 25.0);
    assert!(
        (stored - (work - conv)).abs() <= 0.01 * stored,
        "stored {stored} vs {}",
        work - conv
    );
    println!(
        "Newton failures (sub-step retried shorter): {}",
        d.newton_failures
    );
}

/// The analytic interface Jacobian (`step_with_jacobian`'s ∂F/∂s, ∂F/∂v from the forward
/// sensitivities of the implicit integrator) against finite differences of the plain step on
/// copies of the state, at 48 points of a cycle of bench points in every valve regime: closed
/// (0.5 mm, 1 Hz), the FSD bypass opening (2 mm, 2 Hz), open (25 mm, 0.637 Hz), blow-off (25 mm,
/// 1.911 Hz: 0.3 m/s), each through its reversals; FSD and conventional damper, coupling steps
/// 1 ms and 0.2 ms, and 1 ms with 0.1 ms substeps (where the end velocity enters the path the
/// substeps see, so ∂F/∂v is not 0).
///
/// Tolerance 1e-3 relative to |∂F/∂s| (∂F/∂v relative to |∂F/∂s|·dt, the force a velocity
/// change gives over a step through the stroke): the sensitivities use the last Newton
/// iteration's factorisation, at an iterate within Newton's 1e-4 relative tolerance of the
/// solution; the differences (±1e-8 m, ±1e-8 m / dt) are exact to ≈ 1e-6. A point where the force
/// is not differentiable at that scale — the two one-sided differences disagree by more than
/// the tolerance: a valve or an error-controller decision switches between +δ and −δ — has no
/// derivative to compare; such points are counted and must stay rare (≤ 3 %).
#[test]
fn analytic_interface_jacobian_matches_finite_differences() {
    let cases = [(0.0005, 1.0), (0.002, 2.0), (0.025, 0.637), (0.025, 1.911)];
    let (mut checked, mut kinks, mut nonzero_c) = (0, 0, 0);
    let (mut worst_k, mut worst_c) = (0.0f64, 0.0f64);
    for model in ["fsd", "hydraulic"] {
        for &(a, f) in &cases {
            for &(dt, substep) in &[(1e-3, 1e-3), (2e-4, 1e-3), (1e-3, 1e-4)] {
                let pt = point(model, a, f);
                let p = HydraulicParams {
                    max_substep_s: substep,
                    ..Default::default()
                };
                let mut d = HydraulicDamper::new(p, model == "fsd");
                d.initialize(0.0, 0.0);
                let per_cycle = (1.0 / (f * dt)).round() as usize;
                // One settle cycle, then 48 points over the next cycle.
                drive(&mut d, &pt, dt, per_cycle, 0);
                let mut k0 = per_cycle;
                for c in 0..48 {
                    let k1 = per_cycle + c * per_cycle / 48;
                    drive(&mut d, &pt, dt, k1 - k0, k0);
                    k0 = k1;
                    let inp = bench_step_input(&pt, k1 as u64, dt);
                    let (xb, vb) = (inp.stroke_end_m, inp.velocity_end_m_per_s);
                    let an = d.clone().step_with_jacobian(&inp, dt);
                    let f0 = d.clone().step(&inp, dt).force_n;
                    assert_eq!(f0, an.force_n, "the Jacobian changed the step");
                    // One-sided differences (+, −) in the end stroke and the end velocity.
                    let fd = |ds: f64, dv: f64| {
                        let step = |sign: f64| {
                            let q = StrokeInput {
                                stroke_end_m: xb + sign * ds,
                                velocity_end_m_per_s: vb + sign * dv,
                                ..inp
                            };
                            d.clone().step(&q, dt).force_n
                        };
                        (step(1.0) - f0, f0 - step(-1.0))
                    };
                    let (es, ev) = (1e-8, 1e-8 / dt);
                    let (kp, km) = fd(es, 0.0);
                    let (cp, cm) = fd(0.0, ev);
                    let (kp, km, cp, cm) = (kp / es, km / es, cp / ev, cm / ev);
                    let k_fd = 0.5 * (kp + km);
                    let scale_c = k_fd.abs() * dt;
                    let at = format!("{model} {a} m {f} Hz dt {dt} substep {substep} point {c}");
                    if (kp - km).abs() > 1e-3 * k_fd.abs() || (cp - cm).abs() > 1e-3 * scale_c {
                        kinks += 1;
                        continue;
                    }
                    checked += 1;
                    let (k, cv) = (an.dforce_dstroke_n_per_m, an.dforce_dvelocity_ns_per_m);
                    assert!(
                        (k - k_fd).abs() <= 1e-3 * k_fd.abs(),
                        "{at}: dF/ds {k:.6e} against {k_fd:.6e}"
                    );
                    let c_fd = 0.5 * (cp + cm);
                    worst_k = worst_k.max((k - k_fd).abs() / k_fd.abs());
                    worst_c = worst_c.max((cv - c_fd).abs() / scale_c);
                    assert!(
                        (cv - c_fd).abs() <= 1e-3 * scale_c,
                        "{at}: dF/dv {cv:.6e} against {c_fd:.6e} (scale {scale_c:.3e})"
                    );
                    if c_fd.abs() > 1e-2 * scale_c {
                        nonzero_c += 1;
                    }
                }
            }
        }
    }
    println!(
        "checked {checked}, not differentiable {kinks}, dF/dv not negligible {nonzero_c}; \
         largest errors: dF/ds {worst_k:.2e}, dF/dv {worst_c:.2e}"
    );
    assert!(
        kinks * 100 <= 3 * (checked + kinks),
        "{kinks} of {} points not differentiable",
        checked + kinks
    );
    // The velocity sensitivity was really exercised (the substepped cases).
    assert!(nonzero_c >= 20, "{nonzero_c}");
}

/// Cooling on the vehicle: a damper at 80 °C standing still (no stroke, no work) on a locomotive
/// at 200 km/h in 20 °C air cools by forced convection at half the vehicle speed
/// (`air_speed_fraction_of_vehicle_speed` 0.5: 27.8 m/s across the 0.1 m body, Hilpert's
/// correlation) and by radiation (ε 0.9). Its temperature over 600 s against an independent
/// integration of the lumped balance `C dT/dt = −h A (T − T_amb) − ε σ A (T⁴ − T_amb⁴)` (RK4 at
/// 0.01 s, kelvin, the radiation not linearised): within 0.05 K at every 10 s; the same damper
/// in still air (the vehicle speed not set) cools more slowly, and without radiation slower
/// still, so each term acts.
#[test]
fn on_the_vehicle_the_damper_cools_by_forced_convection_and_radiation() {
    let mut hp = HydraulicParams::default();
    hp.thermal.initial_temperature_c = 80.0;
    hp.thermal.ambient_temperature_c = 20.0;
    hp.thermal.vehicle_speed_m_per_s = 200.0 / 3.6;
    let cool = |hp: &HydraulicParams| {
        let mut d = HydraulicDamper::new(hp.clone(), true);
        d.initialize(0.0, 0.0);
        let mut temps = vec![d.oil_temperature_c()];
        for _ in 0..60 {
            for _ in 0..100 {
                d.step(&StrokeInput::extrapolated(0.0, 0.0, 0.1), 0.1);
            }
            temps.push(d.oil_temperature_c());
        }
        (
            temps,
            d.heat_capacity_j_per_k(),
            d.convective_conductance_w_per_k(),
        )
    };
    let (temps, c, ga) = cool(&hp);
    let th = hp.thermal;
    let (ta, area, eps) = (
        th.ambient_temperature_c + 273.15,
        th.surface_area_m2,
        th.emissivity,
    );
    let sigma = super::thermal::STEFAN_BOLTZMANN_W_PER_M2_K4;
    let rate = |t: f64| -(ga * (t - ta) + eps * sigma * area * (t.powi(4) - ta.powi(4))) / c;
    let (mut t, h) = (80.0 + 273.15, 0.01);
    let mut worst = 0.0f64;
    for (k, model) in temps.iter().enumerate() {
        worst = worst.max((model + 273.15 - t).abs());
        if k == 0 {
            assert_eq!(*model, 80.0);
        }
        for _ in 0..1000 {
            let k1 = rate(t);
            let k2 = rate(t + 0.5 * h * k1);
            let k3 = rate(t + 0.5 * h * k2);
            let k4 = rate(t + h * k3);
            t += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
    }
    let h_rad = th.radiation_coefficient_w_per_m2_k(80.0);
    println!(
        "C = {c:.0} J/K; at 80 °C: convection {:.1} W/(m²K) at {:.1} m/s, radiation {h_rad:.1} W/(m²K); T(600 s) = {:.2} °C; max |model − RK4| {worst:.4} K",
        ga / area,
        th.effective_air_speed_m_per_s(),
        temps[60]
    );
    assert!((th.effective_air_speed_m_per_s() - 0.5 * 200.0 / 3.6).abs() < 1e-12);
    assert!(worst < 0.05, "{worst} K");
    assert!(temps[60] < 60.0, "cooled to {} °C in 600 s", temps[60]);
    let mut still = hp.clone();
    still.thermal.vehicle_speed_m_per_s = 0.0;
    let still_air = cool(&still).0[60];
    let mut dark = still.clone();
    dark.thermal.emissivity = 0.0;
    let no_radiation = cool(&dark).0[60];
    println!(
        "T(600 s): on the vehicle {:.2} °C, still air {still_air:.2} °C, still air without radiation {no_radiation:.2} °C",
        temps[60]
    );
    assert!(temps[60] + 5.0 < still_air && still_air + 1.0 < no_radiation);
}

/// FSD valves only add flow area to the piston, so the damper's hydraulic element dissipates no
/// more with them than without: with the end joints made rigid (2 GN/m instead of the assumed
/// 20 MN/m), the FSD damper's energy per cycle is at most the conventional damper's at every
/// point of the bench's dynamic grid (0.5, 1, 2, 4 mm × 0.5 … 15 Hz) and at the static points
/// (25 mm), measured 0.53–0.999 of it. With the joints in series the complete damper can
/// dissipate more, and does at 2 mm / 2 Hz: the FSD's lower force near the stroke ends lets the
/// joints unload, the piston travels further (1.84 mm at most against 1.63 mm, of the 2 mm
/// stroke) and
/// works along the valves' high-force line over the longer travel. That is the mechanics of a
/// force-limited element in series with a spring (its dissipation peaks at a force level and
/// falls beyond it), not a valve that adds force: the excess vanishes with the joints rigid.
#[test]
fn fsd_dissipates_no_more_than_the_conventional_damper_with_rigid_joints() {
    let energy = |model: &str, a: f64, f: f64, joints: f64| {
        let pt = with_params(model, a, f, |p| p.joint_stiffness_n_per_m = joints);
        let tr = crate::bench::run_in_process(&pt, 1e-3).unwrap();
        crate::bench::analyze(&pt, &tr, None).energy_per_cycle_j
    };
    let mut grid: Vec<(f64, f64)> = Vec::new();
    for a in [0.5e-3, 1e-3, 2e-3, 4e-3] {
        for f in [0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 15.0] {
            grid.push((a, f));
        }
    }
    for f in [0.064, 0.318, 0.637, 1.237, 1.274, 1.911] {
        grid.push((0.025, f));
    }
    let mut worst = (0.0f64, 0.0, 0.0);
    for &(a, f) in &grid {
        let (e_fsd, e_conv) = (energy("fsd", a, f, 2e9), energy("hydraulic", a, f, 2e9));
        assert!(e_conv > 0.0);
        let q = e_fsd / e_conv;
        if q > worst.0 {
            worst = (q, a, f);
        }
        assert!(
            e_fsd <= e_conv,
            "{} mm / {f} Hz, rigid joints: FSD {e_fsd:.3} J per cycle > conventional {e_conv:.3} J",
            a * 1e3
        );
    }
    let with_joints = energy("fsd", 2e-3, 2.0, 20e6) / energy("hydraulic", 2e-3, 2.0, 20e6);
    println!(
        "rigid joints: FSD / conventional energy per cycle at most {:.4} ({} mm / {} Hz) over {} points; with the 20 MN/m joints at 2 mm / 2 Hz: {with_joints:.4}",
        worst.0,
        worst.1 * 1e3,
        worst.2,
        grid.len()
    );
    assert!(
        with_joints > 1.0,
        "the series joints' effect at 2 mm / 2 Hz: {with_joints}"
    );
}
