//! Exit statuses of the CLI: a run whose requested metrics cannot
//! be computed is refused (2, bad input), and a closed standard output (`| head`) is a clean end.

use std::process::{Command, Stdio};
use std::time::Duration;
use tests::{TestRun, output_within, wait_output};

/// docs/guide.md, "Exit status": 2 means bad input, nothing started. `--metrics FILE` on a 2 s run of
/// the default locomotive scenario cannot be computed (after the 2 s `skip_initial_s` no sample
/// is left; the Welch segment needs 8 s), so the command is refused before it starts (earlier it
/// exited 1 after the run, and before that 0), says why and
/// leaves neither the file nor a log. A run too short for metrics that only the end can tell
/// still exits 1 with the reason (commands/run.rs).
#[test]
fn run_whose_metrics_cannot_be_computed_is_refused_with_the_reason() {
    let run = TestRun::new("metrics-short");
    let out = run.path("run.mcap");
    let metrics = run.path("m.json");
    let o = output_within(
        run.orchestrator(&[
            "run",
            "--duration",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--metrics",
            metrics.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("error: metrics:") && err.contains("m.json cannot be written"),
        "{err}"
    );
    assert!(
        err.to_lowercase().contains("window") || err.to_lowercase().contains("segment"),
        "the reason (too short a record) is named: {err}"
    );
    assert!(!err.contains("running `"), "a run started: {err}");
    assert!(!metrics.exists(), "no metrics file may be left");
    assert!(!out.exists(), "no log may be left");
    run.assert_clean();
}

/// Runs `c` with its standard output a pipe whose reading end is closed at once (what `| head`
/// does after its lines, at the worst moment), and returns (status code, stderr).
fn with_closed_stdout(mut c: Command) -> (Option<i32>, String) {
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let o = wait_output(child, Duration::from_secs(120));
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `orchestrator bench | head` panicked with exit 101 (broken pipe). With standard output gone,
/// every command that prints results (bench, conicity, irregularity, run --print-scenario)
/// exits 0 and does its work (the bench still writes results.csv). Validated against the
/// documented exit statuses (0 done).
#[test]
fn closed_standard_output_is_a_clean_exit() {
    let run = TestRun::new("epipe");
    let bench = run.scenario(
        "bench.toml",
        "coupling_step_s = 0.001\n[[points]]\nlabel = \"c800-2mm-5Hz\"\ngroup = \"dynamic\"\nmodel = { model = \"c800\" }\namplitude_m = 0.002\nfrequency_hz = 5.0\n",
    );
    let bench_out = run.path("bench");
    let (code, err) = with_closed_stdout(run.orchestrator(&[
        "bench",
        bench.to_str().unwrap(),
        "--out",
        bench_out.to_str().unwrap(),
        "--jobs",
        "1",
    ]));
    assert_eq!(code, Some(0), "bench: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(bench_out.join("results.csv").is_file());
    let mut cone = String::from("y_mm,delta_r_mm\n");
    for i in -80..=80 {
        cone.push_str(&format!("{},{}\n", i as f64 * 0.1, 0.02 * i as f64));
    }
    let cone = run.scenario("cone.csv", &cone);
    let con_out = run.path("con");
    let irr_out = run.path("irr");
    for (what, c) in [
        (
            "conicity",
            run.tool(&[
                "conicity",
                "--delta-r",
                cone.to_str().unwrap(),
                "--out",
                con_out.to_str().unwrap(),
            ]),
        ),
        (
            "irregularity",
            run.tool(&[
                "irregularity",
                "--length-m",
                "200",
                "--out",
                irr_out.to_str().unwrap(),
            ]),
        ),
        (
            "run --print-scenario",
            run.tool(&["run", "--print-scenario"]),
        ),
    ] {
        let (code, err) = with_closed_stdout(c);
        assert_eq!(code, Some(0), "{what}: {err}");
        assert!(!err.contains("panicked"), "{what}: {err}");
    }
    assert!(con_out.join("conicity.csv").is_file() && irr_out.join("psd.csv").is_file());
    run.assert_clean();
}

/// A locomotive run longer than its track says so (the leading wheelset of the
/// straight scenario reaches the 1000 m track's end at (1000 − 11.9 m) / (200/3.6 m/s) = 17.786 s);
/// a run that ends before does not.
#[test]
fn a_run_longer_than_its_track_is_warned() {
    let run = TestRun::new("pasttrack");
    let out = run.path("run.mcap");
    for (duration, warned) in [("18", true), ("17.7", false)] {
        let o = output_within(
            run.orchestrator(&[
                "run",
                "--in-process",
                "--damper",
                "all=c800",
                "--step",
                "0.001",
                "--duration",
                duration,
                "--out",
                out.to_str().unwrap(),
            ]),
            Duration::from_secs(60),
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{err}");
        assert_eq!(
            err.contains("reaches the end of the track at t = 17.786 s"),
            warned,
            "--duration {duration}: {err}"
        );
    }
    run.assert_clean();
}
