//! FMI (issue 17): our dampers exported as FMI 2.0 co-simulation FMUs (`orchestrator
//! export-fmu`), checked by a third party, FMPy (PyPI `fmpy`, in the project venv like the other
//! Python tests): its validator finds no problem, and its own co-simulation master, driving the
//! FMU on a sine stroke, gets the forces of the native model stepped on the same inputs and step
//! sizes, computed here in Rust.
//!
//! The interpreter is `$YAWDAMP_PYTHON`, default `<repo>/.venv/bin/python3`; without it each
//! test prints `SKIP: …` and passes (unless `YAWDAMP_REQUIRE_PYTHON` is set, as in CI).

use damper_proc::fmi::export_config;
use damper_proc::{Damper, StrokeInput};
use std::path::Path;
use std::process::Command;
use std::time::Duration;
use tests::{TestRun, output_within, python, repo};

/// Builds the FMU of `model` with the CLI; panics with its output on failure.
fn export(run: &TestRun, model: &str) -> std::path::PathBuf {
    let fmu = run.path(&format!("{model}.fmu"));
    let o = output_within(run.tool(&["export-fmu", "--model", model, "--out", fmu.to_str().unwrap()]), Duration::from_secs(30));
    assert!(o.status.success(), "export-fmu {model}: {}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    fmu
}

/// One row of the FMPy result: time and the inputs that were set for the step ending there.
struct Row {
    t: f64,
    x: f64,
    v: f64,
    f: f64,
}

fn read_rows(csv: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(csv).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let c: Vec<f64> = l.split(',').map(|s| s.parse().unwrap()).collect();
            Row { t: c[0], x: c[1], v: c[2], f: c[3] }
        })
        .collect()
}

/// The native model stepped like FMPy stepped the FMU: initialised at row 0's inputs, then for
/// each later row one step of `t_k − t_{k−1}` (FMPy's own step sizes) on the stroke extrapolated
/// from the inputs FMPy had set (the FMU's documented FMI 2.0 input semantics).
fn native_forces(model: &str, rows: &[Row]) -> Vec<f64> {
    let mut m: Box<dyn Damper> = damper_proc::DamperConfig::from_name(model).unwrap().build().unwrap();
    let mut out = vec![m.initialize(rows[0].x, rows[0].v).force_n];
    for k in 1..rows.len() {
        let h = rows[k].t - rows[k - 1].t;
        out.push(m.step(&StrokeInput::extrapolated(rows[k].x, rows[k].v, h), h).force_n);
    }
    out
}

/// Exports `model`, lets FMPy validate and simulate it on a 5 mm / 2 Hz sine at 0.1 ms for
/// 0.5 s, and compares every force with the native model's: |ΔF| ≤ 1e-9 · max |F|.
fn check(model: &str) {
    let Some(py) = python() else { return };
    let run = TestRun::new(&format!("fmi-{model}"));
    assert_eq!(export_config(model).map(|c| c.model_name()), Some(if model.starts_with('c') { "maxwell" } else { model }));
    let fmu = export(&run, model);
    let csv = run.path(&format!("{model}.csv"));
    let mut c = Command::new(py);
    c.arg(repo().join("tools/fmu_check.py")).arg(&fmu).arg(&csv).args(["--amplitude-m", "5e-3", "--frequency-hz", "2", "--step-s", "1e-4", "--duration-s", "0.5"]);
    let o = output_within(c, Duration::from_secs(60));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "fmu_check.py {model}: {stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("fmpy.validate_fmu: no problems"), "{stdout}");
    let rows = read_rows(&csv);
    assert_eq!(rows.len(), 5001, "FMPy rows");
    // The inputs FMPy set are the sine (so the FMU was driven, not left at its start values).
    let w = 2.0 * std::f64::consts::PI * 2.0;
    for r in rows.iter().skip(1).step_by(97) {
        let t_set = r.t - 1e-4;
        assert!((r.x - 5e-3 * (w * t_set).sin()).abs() < 1e-9, "stroke at {}: {}", r.t, r.x);
    }
    let native = native_forces(model, &rows);
    let fmax = native.iter().fold(0.0f64, |a, f| a.max(f.abs()));
    assert!(fmax > 5e3, "{model}: the sine loads the damper ({fmax} N)");
    let (mut worst, mut at, mut identical) = (0.0f64, 0, 0);
    for (k, (r, n)) in rows.iter().zip(&native).enumerate() {
        let d = (r.f - n).abs();
        identical += usize::from(r.f.to_bits() == n.to_bits());
        if d > worst {
            (worst, at) = (d, k);
        }
    }
    println!("{model}: {} steps, max |F| {fmax:.1} N, max |F_fmu − F_native| {worst:e} N (row {at}), {identical} of {} rows bit-identical", rows.len() - 1, rows.len());
    assert!(worst <= 1e-9 * fmax, "{model}: FMU force differs from the native by {worst} N at row {at} (bound {} N)", 1e-9 * fmax);
}

/// The hydraulic FSD damper (SPEC §1.1–1.2 defaults as FMU parameter start values) through
/// FMPy against the native model (independent master: FMPy's loop, FMPy's input handling).
#[test]
fn exported_fsd_fmu_validates_and_matches_the_native_model_in_fmpy() {
    check("fsd");
}

/// A C-preset (C800: Maxwell 800 kN·s/m, blow-off 16 kN, 10 MN/m) the same way.
#[test]
fn exported_c800_fmu_validates_and_matches_the_native_model_in_fmpy() {
    check("c800");
}

/// export-fmu refuses an unknown model and a missing FMU library with exit 2, naming them.
#[test]
fn export_fmu_bad_input_exits_2_naming_the_problem() {
    let run = TestRun::new("fmi-bad");
    let out = run.path("x.fmu");
    let o = output_within(run.tool(&["export-fmu", "--model", "c900", "--out", out.to_str().unwrap()]), Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("c900"));
    let o = output_within(run.tool(&["export-fmu", "--model", "fsd", "--out", out.to_str().unwrap(), "--bin-dir", run.dir.to_str().unwrap()]), Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("libyawdamp_fmu.so") && e.contains("missing"), "{e}");
    assert!(!out.exists());
}
