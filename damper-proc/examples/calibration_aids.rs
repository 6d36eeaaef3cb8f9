//! Calibration aids of the hydraulic and FSD dampers: tables printed on the bench, not checks
//! (the checks are `damper-proc/src/hydraulic/tests.rs`). Moved out of the test list,
//! where they were `#[ignore]`d tests.
//!
//! ```text
//! cargo run --release -p damper-proc --example calibration_aids -- table
//! cargo run --release -p damper-proc --example calibration_aids -- substep
//! PILOT=1.2e6 cargo run --release -p damper-proc --example calibration_aids -- newton
//! CLEAR=20,25,30 DC1C=9.5 cargo run --release -p damper-proc --example calibration_aids -- fsd-sweep
//! ```
//!
//! * `table`: the static and dynamic bench figures of both dampers (peak forces, dynamic
//!   stiffness and damping, the FSD damper's DVR by both methods, auxiliary-piston travel) and
//!   how much faster than real time the pair ran;
//! * `substep`: the FSD figures against the internal substep (`max_substep_s`) and the coupling
//!   step;
//! * `newton`: Newton iterations per substep, failures and rejected substeps of the FSD damper
//!   (`PILOT`: the head valve's pilot pressure, Pa);
//! * `fsd-sweep`: the FSD damper's DVR and opening forces against the FSD clearance (`CLEAR`, µm,
//!   a comma-separated list; default 25) and the compression stage's upper diameter (`DC1C`, mm).

// 0.318 Hz is a bench frequency of the reference study's bench tests (50 mm/s peak at ±25 mm), not
// 1/π.
#![allow(clippy::approx_constant)]

use damper_proc::StrokeInput;
use damper_proc::bench::{BenchPoint, analyze, bench_stroke, run_in_process};
use damper_proc::hydraulic::{HydraulicDamper, HydraulicParams};
use damper_proc::{Damper, DamperConfig};

fn point(model: &str, a: f64, f: f64) -> BenchPoint {
    let config = DamperConfig::from_name(model).expect("a damper of the table");
    BenchPoint::new(format!("{model}-{a}-{f}"), "aid", config, a, f)
}

fn with_params(model: &str, a: f64, f: f64, edit: impl Fn(&mut HydraulicParams)) -> BenchPoint {
    let mut p = HydraulicParams::default();
    edit(&mut p);
    let m = if model == "fsd" {
        DamperConfig::Fsd(p)
    } else {
        DamperConfig::Hydraulic(p)
    };
    BenchPoint::new(format!("{model}-{a}-{f}"), "aid", m, a, f)
}

fn table() {
    for &(a, fs) in &[
        (0.025, &[0.064, 0.318, 0.637, 1.237, 1.274, 1.911, 3.0][..]),
        (0.002, &[1.0, 5.0, 10.0, 15.0][..]),
    ] {
        for &f in fs {
            let conv = point("hydraulic", a, f);
            let fsd = point("fsd", a, f);
            let t0 = std::time::Instant::now();
            let tc = run_in_process(&conv, 1e-3).expect("conventional bench run");
            let tf = run_in_process(&fsd, 1e-3).expect("FSD bench run");
            let el = t0.elapsed().as_secs_f64();
            let rc = analyze(&conv, &tc, None);
            let rf = analyze(&fsd, &tf, Some(&tc));
            println!(
                "A={:.1}mm f={f:.3}: conv +{:.0}/-{:.0} N  K={:.3e} c={:.3e} | fsd +{:.0}/-{:.0} N dvr r{:.3} c{:.3} = {:.3} loop {:.3} zmax {:.2}/{:.2} mm | rt {:.0}x",
                a * 1e3,
                rc.peak_force_rebound_n,
                rc.peak_force_compression_n,
                rc.dynamic_stiffness_n_per_m,
                rc.dynamic_damping_ns_per_m,
                rf.peak_force_rebound_n,
                rf.peak_force_compression_n,
                rf.dvr_rebound,
                rf.dvr_compression,
                rf.dvr,
                rf.dvr_from_loop,
                rf.max_aux_travel_rebound_m * 1e3,
                rf.max_aux_travel_compression_m * 1e3,
                2.0 * conv.duration_s() / el
            );
        }
    }
}

fn substep() {
    for &(a, f) in &[
        (0.025, 0.637),
        (0.025, 1.911),
        (0.002, 10.0),
        (0.0005, 15.0),
    ] {
        for &h in &[0.05e-3, 0.1e-3, 0.25e-3, 0.5e-3, 1e-3] {
            for &dt in &[0.1e-3, 1e-3] {
                let pt = with_params("fsd", a, f, |p| p.max_substep_s = h);
                let conv = with_params("hydraulic", a, f, |p| p.max_substep_s = h);
                let t0 = std::time::Instant::now();
                let tr = run_in_process(&pt, dt).expect("FSD bench run");
                let el = t0.elapsed().as_secs_f64();
                let tc = run_in_process(&conv, dt).expect("conventional bench run");
                let r = analyze(&pt, &tr, Some(&tc));
                println!(
                    "A={:.1} f={f:5.2} h={:.2}ms dt={:.1}ms: F+ {:.1} F- {:.1} K {:.4e} c {:.4e} dvr {:.4} loop {:.4} rt {:.0}x",
                    a * 1e3,
                    h * 1e3,
                    dt * 1e3,
                    r.peak_force_rebound_n,
                    r.peak_force_compression_n,
                    r.dynamic_stiffness_n_per_m,
                    r.dynamic_damping_ns_per_m,
                    r.dvr,
                    r.dvr_from_loop,
                    pt.duration_s() / el
                );
            }
        }
    }
}

fn newton() {
    for &(a, f) in &[(0.025, 0.637), (0.025, 1.911), (0.002, 10.0), (0.004, 15.0)] {
        let mut hp = HydraulicParams::default();
        if let Ok(v) = std::env::var("PILOT") {
            hp.head_valve_pilot_pa = v.parse().expect("PILOT: a pressure in Pa");
        }
        let mut d = HydraulicDamper::new(hp, true);
        let pt = point("fsd", a, f);
        let dt = 1e-3;
        let n = (2.0 / f / dt) as usize;
        for k in 0..n {
            let (xa, va) = bench_stroke(&pt, k as f64 * dt);
            let (xb, vb) = bench_stroke(&pt, (k + 1) as f64 * dt);
            d.step(
                &StrokeInput {
                    stroke_start_m: xa,
                    stroke_end_m: xb,
                    velocity_start_m_per_s: va,
                    velocity_end_m_per_s: vb,
                },
                dt,
            );
        }
        println!(
            "A={a} f={f}: {:.2} iterations/substep, {} failures of {} substeps ({:.2} per ms), {} rejected",
            d.newton_iterations as f64 / d.substeps as f64,
            d.newton_failures,
            d.substeps,
            d.substeps as f64 / n as f64,
            d.rejected_substeps
        );
    }
}

fn fsd_sweep() {
    let cl: Vec<f64> = std::env::var("CLEAR").map_or(vec![25.0], |s| {
        s.split(',')
            .map(|x| {
                x.trim()
                    .parse()
                    .expect("CLEAR: clearances in µm, e.g. 20,25")
            })
            .collect()
    });
    let dc1c: Option<f64> = std::env::var("DC1C")
        .ok()
        .map(|s| s.parse().expect("DC1C: a diameter in mm"));
    for &c in &cl {
        let mut line = format!("clearance {c} µm:");
        for &(a, f) in &[
            (0.025, 0.064),
            (0.025, 0.318),
            (0.025, 0.637),
            (0.025, 1.237),
            (0.025, 1.911),
            (0.002, 1.0),
            (0.002, 2.0),
            (0.002, 3.0),
            (0.004, 2.0),
            (0.004, 3.0),
        ] {
            let edit = |p: &mut HydraulicParams| {
                for v in [&mut p.fsd_rebound, &mut p.fsd_compression] {
                    v.clearance_m = c * 1e-6;
                }
                if let Some(d) = dc1c {
                    p.fsd_compression.upper_diameter_m = d * 1e-3;
                }
            };
            let pt = with_params("fsd", a, f, edit);
            let conv = with_params("hydraulic", a, f, |_| {});
            let r = analyze(
                &pt,
                &run_in_process(&pt, 1e-3).expect("FSD bench run"),
                Some(&run_in_process(&conv, 1e-3).expect("conventional bench run")),
            );
            line += &format!(
                " {}mm/{f}: {:.3}/{:.3}/{:.3} [{:.0}/{:.0}]",
                a * 1e3,
                r.dvr_rebound,
                r.dvr_compression,
                r.dvr,
                r.open_force_rebound_n,
                r.open_force_compression_n
            );
        }
        println!("{line}");
    }
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        Some("table") => table(),
        Some("substep") => substep(),
        Some("newton") => newton(),
        Some("fsd-sweep") => fsd_sweep(),
        other => {
            eprintln!(
                "calibration_aids: expected one of table, substep, newton, fsd-sweep (got {other:?})"
            );
            std::process::exit(2);
        }
    }
}
