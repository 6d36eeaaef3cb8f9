//! The shipped coupling defaults are converged: for a few scenario × damper cases,
//! halving the scenario's own coupling step changes no reported metric by more than 1 %, and the
//! coupling monitor judges both runs converged; the known bad case (Jacobi at 1 ms with C800
//! dampers) is flagged. The whole matrix is `python3 tools/convergence.py` (docs/validation.md).
//! In-process runs: bit-identical to the multi-process ones (tests/tests/e2e/coupling.rs).

use orchestrator::Scenario;
use std::path::Path;
use std::time::Duration;
use tests::{TestRun, output_within, repo};

/// The numbers of a metrics JSON by name (per-position, -wheelset and -frame values indexed in
/// their order, `yq_max[0]`), without frequencies, windows, resolutions, the coupling verdict
/// and the `meta` block (the same rule as tools/convergence.py). Any other value is an error:
/// a metric this function cannot read must not drop out of the comparison unseen.
fn numbers(v: &serde_json::Value) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for (k, x) in v.as_object().expect("metrics object") {
        if k == "coupling"
            || k == "meta"
            || k.ends_with("_hz")
            || k.ends_with("_window_s")
            || k.contains("resolution")
        {
            continue;
        }
        let number = |y: &serde_json::Value| {
            y.as_f64()
                .unwrap_or_else(|| panic!("metric {k}: {y} is not a number"))
        };
        match x {
            serde_json::Value::Object(o) => out.extend(
                o.values()
                    .enumerate()
                    .map(|(i, y)| (format!("{k}[{i}]"), number(y))),
            ),
            y => out.push((k.clone(), number(y))),
        }
    }
    assert!(
        out.iter().any(|(k, _)| k == "yq_max[3]"),
        "the per-wheelset metrics were not read: {out:?}"
    );
    out
}

/// Largest relative difference over every metric: |a − b| / max(|b|, 1e-3 · the largest |b| of
/// the same metric family), families that are 0 throughout skipped; fractions of time
/// (`fsd_bypass_open_fraction`) by their absolute difference (0.01 = 1 % of the time).
fn max_rel_diff(a: &serde_json::Value, b: &serde_json::Value) -> (f64, String) {
    let (na, nb) = (numbers(a), numbers(b));
    let family = |k: &str| k.split('[').next().unwrap().to_string();
    let mut worst = (0.0, String::new());
    for ((ka, va), (kb, vb)) in na.iter().zip(&nb) {
        assert_eq!(ka, kb);
        let scale = nb
            .iter()
            .filter(|(k, _)| family(k) == family(kb))
            .map(|(_, v)| v.abs())
            .fold(0.0, f64::max);
        if scale == 0.0 {
            continue;
        }
        let d = if ka.contains("fraction") {
            (va - vb).abs()
        } else {
            (va - vb).abs() / vb.abs().max(1e-3 * scale)
        };
        if d > worst.0 {
            worst = (d, ka.clone());
        }
    }
    worst
}

fn run(run: &TestRun, tag: &str, scenario: &Path, args: &[&str]) -> serde_json::Value {
    let out = run.path(&format!("{tag}.mcap"));
    let metrics = run.path(&format!("{tag}.json"));
    let mut a = vec![
        "run",
        scenario.to_str().unwrap(),
        "--in-process",
        "--out",
        out.to_str().unwrap(),
        "--metrics",
        metrics.to_str().unwrap(),
    ];
    a.extend_from_slice(args);
    let o = output_within(run.orchestrator(&a), Duration::from_secs(120));
    assert!(
        o.status.success(),
        "{tag}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&metrics).unwrap()).unwrap()
}

/// How much of a scenario's track the halving is run on.
#[derive(Clone, Copy)]
enum Record {
    /// The whole run (the S-curve: its flange contact is in both curves, which end 1.5 s before
    /// the run does).
    Whole,
    /// The shortest run that gives every metric: the settling time the metrics skip, one Welch
    /// segment of the spectra, and 0.5 s. On straight track the irregularity is statistically
    /// the same along the track, so a step that is converged on this record is converged on the
    /// whole (11.9 s of the 17.8 s track;
    /// the whole-track halving of every damper at the shipped steps is the convergence matrix of
    /// docs/validation.md).
    Shortest,
}

/// The scenario's default step and its half give the same metrics within 1 %.
fn halving_the_default_step_moves_no_metric(file: &str, damper: &str, record: Record) {
    let path = repo().join("scenarios").join(file);
    let sc = Scenario::load(&path).unwrap();
    let half = format!("{}", sc.run.step_s / 2.0);
    let duration = match record {
        Record::Whole => sc.run.duration_s,
        Record::Shortest => sc.metrics.skip_initial_s + sc.metrics.welch_segment_s + 0.5,
    };
    assert!(duration <= sc.run.duration_s, "{file}: {duration} s");
    let duration = format!("{duration}");
    let r = TestRun::new(&format!(
        "conv-{}-{damper}",
        file.replace(".toml", "").replace('_', "-")
    ));
    let dm = format!("all={damper}");
    let a = run(
        &r,
        "default",
        &path,
        &["--damper", &dm, "--duration", &duration],
    );
    let b = run(
        &r,
        "half",
        &path,
        &["--damper", &dm, "--step", &half, "--duration", &duration],
    );
    let (d, worst) = max_rel_diff(&a, &b);
    println!(
        "{file} {damper} {} at {} s vs {half} s over {duration} s: largest metric change {:.3} % ({worst})",
        sc.run.algorithm.name(),
        sc.run.step_s,
        d * 100.0
    );
    assert!(
        d <= 0.01,
        "{file} {damper}: halving the step {} s moves {worst} by {:.2} % (> 1 %)",
        sc.run.step_s,
        d * 100.0
    );
    for (tag, m) in [("default", &a), ("half", &b)] {
        assert_eq!(
            m["coupling"]["converged"], true,
            "{file} {damper} {tag}: the monitor says {}",
            m["coupling"]
        );
    }
    r.assert_clean();
}

#[test]
fn straight_low_conicity_c800_default_is_converged() {
    halving_the_default_step_moves_no_metric(
        "straight_low_conicity.toml",
        "c800",
        Record::Shortest,
    );
}

#[test]
fn straight_high_conicity_fsd_default_is_converged() {
    halving_the_default_step_moves_no_metric(
        "straight_high_conicity.toml",
        "fsd",
        Record::Shortest,
    );
}

#[test]
fn s_curve_c200_default_is_converged() {
    halving_the_default_step_moves_no_metric("s_curve.toml", "c200", Record::Whole);
}

/// The case the convergence matrix found (C800, Jacobi at 1 ms: a 26 Hz interface oscillation) is
/// flagged by the monitor, and `on_unconverged_coupling = "fail"` turns the flag into exit status
/// 1 with a complete, valid log.
#[test]
fn the_monitor_flags_jacobi_at_1_ms_with_c800() {
    let r = TestRun::new("conv-bad");
    let sc = repo().join("scenarios/straight_low_conicity.toml");
    let m = run(
        &r,
        "bad",
        &sc,
        &[
            "--damper",
            "all=c800",
            "--algorithm",
            "jacobi",
            "--step",
            "0.001",
        ],
    );
    assert_eq!(m["coupling"]["converged"], false, "{}", m["coupling"]);
    let text = std::fs::read_to_string(&sc)
        .unwrap()
        .replace("[run]\n", "[run]\non_unconverged_coupling = \"fail\"\n");
    let failing = r.scenario("fail.toml", &text);
    let out = r.path("fail.mcap");
    let o = output_within(
        r.orchestrator(&[
            "run",
            failing.to_str().unwrap(),
            "--in-process",
            "--damper",
            "all=c800",
            "--algorithm",
            "jacobi",
            "--step",
            "0.001",
            "--out",
            out.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("not converged")
            && err.contains("energy residual")
            && err.contains("interface-jacobian"),
        "{err}"
    );
    let log = tests::read_mcap(&out);
    assert_eq!(log.status()["outcome"], "completed");
    assert_eq!(log.count("/coupling"), log.count("/vehicle"));
    assert_eq!(log.json("/coupling/summary")[0]["converged"], false);
    r.assert_clean();
}
