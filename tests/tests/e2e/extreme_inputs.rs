//! Valid but extreme coupling steps: `--step 0.01` ended as "front-left did
//! not answer step 39 within 10 s", `--step 0.5` ran silently for 46 s. Now a step too coarse
//! for the metrics' 40 Hz band is refused before anything starts (exit 2, the limit and the
//! reason named), and a coarse step within it runs with the coupling monitor's verdict and the
//! remedy printed.

use std::time::Duration;
use tests::{TestRun, output_within};

/// `--step 0.5`: exit 2, message naming run.step_s, the value and the 0.0125 s limit, no log,
/// no process started.
#[test]
fn a_step_too_coarse_for_the_metrics_band_is_refused_before_any_process() {
    let run = TestRun::new("step-coarse");
    let mcap = run.path("coarse.mcap");
    let o = output_within(
        run.orchestrator(&["run", "--step", "0.5", "--out", mcap.to_str().unwrap()]),
        Duration::from_secs(60),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("run.step_s = 0.5") && err.contains("0.0125 s") && err.contains("40 Hz"),
        "{err}"
    );
    assert!(!err.contains("running"), "nothing may start: {err}");
    assert!(!mcap.exists());
    run.assert_clean();
}

/// `--step 0.01` on the default locomotive scenario (1 s of it): the run completes (exit 0) and
/// says plainly that the coupling is not converged at that step and what to do.
#[test]
fn a_coarse_step_within_the_band_runs_and_says_the_coupling_is_not_converged() {
    let run = TestRun::new("step-10ms");
    let mcap = run.path("s.mcap");
    let o = output_within(
        run.orchestrator(&[
            "run",
            "--step",
            "0.01",
            "--duration",
            "1",
            "--out",
            mcap.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("NOT converged") && err.contains("use a smaller run.step_s"),
        "{err}"
    );
    assert!(mcap.is_file());
    run.assert_clean();
}
