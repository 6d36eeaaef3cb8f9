//! Outputs and inputs of `study`, `bench` and `report` (the checks
//! `run` has, `tests/tests/e2e/outputs.rs`), end to end with the release binaries:
//!
//! * input files (study TOML, the scenario files a study names, the CSVs the scenarios read,
//!   bench TOML) are regular files within 16 MiB and referenced CSVs parse: exit 2 naming the
//!   file before anything runs;
//! * no output is an input (study file, scenario, bench file, the input log of `report`);
//! * an output directory is held by one study or bench at a time (a second one is refused while
//!   the first runs);
//! * a write error of a study's run ends the whole study at once with the OS error.
//!
//! Every test uses its own run id and iceoryx2 prefix ([`TestRun`]) and leaves no process.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use tests::{SmallFs, TestRun, kill, output_within, wait_for_participant, wait_output};

/// The test bogie, simulated 600 s at 1 ms: always mid-run when a test acts on it.
const LONG: &str = "[run]\nname = \"long\"\nduration_s = 600.0\nstep_s = 0.001\n[vehicle]\nmodel = \"test-bogie\"\n[dampers.all]\nmodel = \"c800\"\n";

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts a bad-input exit: status 2, every `expect` in the message, no process of the run.
fn assert_refused(run: &TestRun, o: &Output, what: &str, expect: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{what}: {err}");
    assert!(err.starts_with("error: "), "{what}: {err}");
    for e in expect {
        assert!(err.contains(e), "{what}: `{e}` not in: {err}");
    }
    assert!(
        run.processes().is_empty(),
        "{what}: a participant was started"
    );
}

/// No file under `dir` (recursively) other than those named in `allowed`.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                v.extend(files_under(&p));
            } else {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// A study of one run of `scenario` (a file name relative to the study, or an embedded name).
fn one_run_study(scenario: &str) -> String {
    format!("[study]\nbench = false\n\n[[runs]]\nname = \"a\"\nscenario = \"{scenario}\"\n")
}

/// Study and bench inputs: `/dev/zero`, a FIFO and a 17 MiB file are refused by their kind or
/// size without being read (reading the FIFO or `/dev/zero` would hang the test until its
/// timeout), and a scenario of a study run whose irregularity CSV is malformed is refused
/// naming the CSV and its line — each with exit 2, before the output directory gets any run
/// file. Validated against the exit-code rule (bad input: exit 2, nothing
/// started) and the bound of `orchestrator::input::MAX_INPUT_BYTES` (16 MiB).
#[test]
fn study_and_bench_inputs_are_bounded_and_checked_before_anything_runs() {
    let run = TestRun::new("stin");
    let out = run.path("out");
    let out_s = out.to_str().unwrap();
    let fifo = run.path("fifo.toml");
    assert!(
        Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let big = run.path("big.toml");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(17 << 20)
        .unwrap();
    let mut n = 0;
    for (what, p, expect) in [
        ("FIFO", fifo.as_path(), "not a regular file"),
        ("/dev/zero", Path::new("/dev/zero"), "not a regular file"),
        ("17 MiB", big.as_path(), "more than the limit"),
    ] {
        for cmd in ["study", "bench"] {
            let o = output_within(
                run.orchestrator(&[cmd, p.to_str().unwrap(), "--out", out_s]),
                Duration::from_secs(20),
            );
            assert_refused(
                &run,
                &o,
                &format!("{cmd} {what}"),
                &[expect, &format!("{cmd} file")],
            );
            n += 1;
        }
    }
    // A study whose run names a FIFO, /dev/zero (through a symbolic link) or a 17 MiB file as
    // its scenario.
    std::os::unix::fs::symlink("/dev/zero", run.path("zero.toml")).unwrap();
    for (what, sc, expect) in [
        ("FIFO", "fifo.toml", "not a regular file"),
        ("/dev/zero", "zero.toml", "not a regular file"),
        ("17 MiB", "big.toml", "more than the limit"),
    ] {
        let study = run.scenario("study.toml", &one_run_study(sc));
        let o = output_within(
            run.orchestrator(&["study", study.to_str().unwrap(), "--out", out_s]),
            Duration::from_secs(20),
        );
        assert_refused(
            &run,
            &o,
            &format!("study naming a {what} scenario"),
            &[expect, "scenario file of run `a`", sc],
        );
        n += 1;
    }
    // A study run whose scenario reads a malformed irregularity CSV.
    let loco = include_str!("../../../scenarios/straight_low_conicity.toml");
    let start = loco
        .find("[vehicle.track.irregularity]")
        .expect("the scenario has an irregularity table");
    let rest = &loco[start..];
    let end = rest[1..].find("\n[").map_or(rest.len(), |i| i + 1);
    let csv = run.scenario("text.csv", "s_m,alignment_mm\n0,0\n1,abc\n2,0\n");
    run.scenario(
        "loco.toml",
        &format!(
            "{}[vehicle.track.irregularity]\nkind = \"file\"\npath = \"{}\"\n{}",
            &loco[..start],
            csv.display(),
            &rest[end..]
        ),
    );
    let study = run.scenario("study.toml", &one_run_study("loco.toml"));
    let o = output_within(
        run.orchestrator(&["study", study.to_str().unwrap(), "--out", out_s]),
        Duration::from_secs(20),
    );
    assert_refused(
        &run,
        &o,
        "malformed CSV",
        &["run `a`", "text.csv:3: not a number"],
    );
    n += 1;
    assert!(
        files_under(&out).is_empty(),
        "a refused command wrote {:?}",
        files_under(&out)
    );
    println!("{n} bad study and bench inputs: exit 2 before anything ran");
    run.assert_clean();
}

/// No output may be an input: a study file kept as the study's `report.md`, a scenario kept as
/// a run's log, a bench file kept as the bench's `results.csv`, a log given to `report` that is
/// one of the report's figures — each refused with exit 2 naming both, the input byte for byte
/// as it was. Validated against the rule of `run` (`preflight::check_distinct`: the same file
/// by canonical path or inode); before these checks each input was overwritten.
#[test]
fn study_bench_and_report_outputs_must_not_overwrite_an_input() {
    let run = TestRun::new("stdist");
    let out = run.path("out");
    let out_s = out.to_str().unwrap();
    std::fs::create_dir_all(out.join("runs")).unwrap();
    let mut cases: Vec<(&str, Vec<String>, PathBuf, Vec<&str>)> = Vec::new();
    // The study file as the study's report.md.
    let study_md = out.join("report.md");
    std::fs::write(&study_md, one_run_study("test_bogie")).unwrap();
    cases.push((
        "study file = report.md",
        vec![
            "study".into(),
            study_md.to_str().unwrap().into(),
            "--out".into(),
            out_s.into(),
        ],
        study_md.clone(),
        vec!["is the study file", "report.md"],
    ));
    // A run's scenario file as its own log (the study in another directory, the scenario named
    // relative to it).
    let log = out.join("runs/a.mcap");
    std::fs::write(&log, LONG).unwrap();
    let study = run.scenario("study.toml", &one_run_study("out/runs/a.mcap"));
    cases.push((
        "scenario = a run's log",
        vec![
            "study".into(),
            study.to_str().unwrap().into(),
            "--out".into(),
            out_s.into(),
        ],
        log.clone(),
        vec!["the log of run `a`", "is the scenario file of run `a`"],
    ));
    // The bench file as the bench's results.csv.
    let bench_csv = out.join("results.csv");
    std::fs::write(&bench_csv, "coupling_step_s = 1e-3\n\n[[points]]\nlabel = \"p\"\ngroup = \"static\"\namplitude_m = 0.025\nfrequency_hz = 0.637\nmodel = { model = \"hydraulic\" }\n").unwrap();
    cases.push((
        "bench file = results.csv",
        vec![
            "bench".into(),
            bench_csv.to_str().unwrap().into(),
            "--out".into(),
            out_s.into(),
        ],
        bench_csv.clone(),
        vec!["is the bench file", "results.csv"],
    ));
    // A valid log (a short in-process test-bogie run) as one of the report's figures.
    let sc = run.scenario(
        "short.toml",
        &LONG.replace("duration_s = 600.0", "duration_s = 0.2"),
    );
    let png = out.join("yaw_damper_forces.png");
    let o = output_within(
        run.orchestrator(&[
            "run",
            sc.to_str().unwrap(),
            "--in-process",
            "--out",
            png.to_str().unwrap(),
        ]),
        Duration::from_secs(30),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    cases.push((
        "report log = its figure",
        vec![
            "report".into(),
            png.to_str().unwrap().into(),
            "--out".into(),
            out_s.into(),
        ],
        png.clone(),
        vec!["is the input log", "yaw_damper_forces.png"],
    ));
    let before = files_under(&out);
    for (what, args, input, expect) in &cases {
        let content = std::fs::read(input).unwrap();
        let mut c = Command::new(tests::bin_dir().join("orchestrator"));
        c.args(args).stdin(Stdio::null());
        if args[0] != "report" {
            c.args([
                "--in-process",
                "--run-id",
                &run.run_id,
                "--iox-prefix",
                &run.prefix,
            ]);
        }
        let o = output_within(c, Duration::from_secs(30));
        assert_refused(&run, &o, what, expect);
        assert_eq!(
            std::fs::read(input).unwrap(),
            content,
            "{what}: the input changed"
        );
        assert_eq!(files_under(&out), before, "{what}: a file was written");
    }
    // The same log reported into another directory: metrics written through `.partial` and
    // renamed, no `.partial` left.
    let rep = run.path("rep");
    let o = output_within(
        run.tool(&[
            "report",
            png.to_str().unwrap(),
            "--out",
            rep.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(rep.join("yaw_damper_forces.png").is_file());
    assert!(
        files_under(&rep)
            .iter()
            .all(|p| !p.to_string_lossy().ends_with(".partial")),
        "{:?}",
        files_under(&rep)
    );
    println!(
        "{} outputs clashing with an input refused with exit 2, inputs unchanged",
        cases.len()
    );
    run.assert_clean();
}

/// The output directory is one command's while it runs: a second `study` on it, and a `bench`
/// on it, are refused at once (exit 2, naming the lock) and start no process while the first
/// study's run is in progress; the first, interrupted, ends as before. Validated against
/// flock(2) semantics (the lock held by the first process's open file).
#[test]
fn a_second_study_on_the_same_directory_is_refused_while_the_first_runs() {
    let run = TestRun::new("stlock");
    run.scenario("long.toml", LONG);
    let study = run.scenario("study.toml", &one_run_study("long.toml"));
    let out = run.path("out");
    let first = run
        .orchestrator(&[
            "study",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_participant(&run, "rear-right", Duration::from_secs(20))
        .expect("the first study's rear-right damper process");
    let procs = run.processes().len();
    for (cmd, args) in [
        ("study", vec!["study", study.to_str().unwrap()]),
        ("bench", vec!["bench"]),
    ] {
        let mut c = Command::new(tests::bin_dir().join("orchestrator"));
        c.args(args)
            .args([
                "--jobs",
                "1",
                "--out",
                out.to_str().unwrap(),
                "--iox-prefix",
                &run.prefix,
                "--run-id",
                &format!("{}-second", run.run_id),
            ])
            .stdin(Stdio::null());
        let o = output_within(c, Duration::from_secs(20));
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "second {cmd}: {err}");
        assert!(
            err.contains("is in use by another study or bench") && err.contains(".yawdamp.lock"),
            "second {cmd}: {err}"
        );
        assert_eq!(
            run.processes().len(),
            procs,
            "the second {cmd} started a process"
        );
    }
    assert!(
        !out.join("results.csv").exists(),
        "the refused bench wrote into the directory"
    );
    kill(first.id(), libc::SIGINT);
    let o = wait_output(first, Duration::from_secs(30));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    run.assert_clean();
}

/// A study on a 2 MB filesystem: the first run's log fills it; the study ends at once (exit 1)
/// with the OS error ("No space left on device") and the step, the second run is not started,
/// no tables or report are written, what was written is kept in the `.partial`. Before, the
/// run computed its 600 s to the end (beyond this test's time limit) and the study went on.
/// Validated against ENOSPC semantics of tmpfs (a write past its size fails).
#[test]
fn a_full_disk_stops_the_study_at_once_with_the_os_error() {
    let run = TestRun::new("stfull");
    let Some(fs) = SmallFs::mount(run.path("fs"), "2m") else {
        return;
    };
    run.scenario("long.toml", LONG);
    let study = run.scenario(
        "study.toml",
        &format!(
            "{}\n[[runs]]\nname = \"b\"\nscenario = \"test_bogie\"\nduration_s = 0.5\n",
            one_run_study("long.toml")
        ),
    );
    let out = fs.0.join("study");
    let t0 = Instant::now();
    let o = output_within(
        run.orchestrator(&[
            "study",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ]),
        Duration::from_secs(120),
    );
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("No space left on device") && err.contains("of step "),
        "{err}"
    );
    assert!(err.contains("the study was stopped at once"), "{err}");
    assert!(
        err.contains("run b: failed: not started"),
        "the second run started: {err}"
    );
    assert!(
        !out.join("report.md").exists() && !out.join("straight.csv").exists(),
        "tables were written"
    );
    assert!(
        !out.join("runs/a.mcap").exists()
            && std::fs::metadata(out.join("runs/a.mcap.partial")).is_ok_and(|m| m.len() > 1 << 20),
        "what was written is kept in the .partial"
    );
    println!(
        "2 MB filesystem: the study stopped after {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    drop(fs);
    run.assert_clean();
}

/// A study interrupted (SIGINT) during its runs does not start its bench: one line says so,
/// instead of one "interrupted" failure per bench point, and no bench results are written.
#[test]
fn an_interrupted_study_does_not_start_its_bench() {
    let run = TestRun::new("stintb");
    run.scenario("long.toml", LONG);
    let study = run.scenario(
        "study.toml",
        &one_run_study("long.toml").replace("bench = false", "bench = true"),
    );
    let out = run.path("out");
    let first = run
        .orchestrator(&[
            "study",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_participant(&run, "rear-right", Duration::from_secs(20))
        .expect("the study's rear-right damper process");
    kill(first.id(), libc::SIGINT);
    let o = wait_output(first, Duration::from_secs(30));
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert!(
        err.contains("bench: not started: the study was stopped"),
        "{err}"
    );
    assert!(!err.contains("bench point"), "{err}");
    assert!(!out.join("bench/results.csv").exists());
    run.assert_clean();
}
