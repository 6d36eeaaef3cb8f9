//! `orchestrator study [STUDY.toml]`: plan (every run resolved; `--plan FILE` writes it and
//! stops), run (every entry in parallel, as `run-plan` runs it, the longest first; an entry whose
//! scenario is an earlier one's in all but its name gets that run's outputs instead of running
//! again), the bench, and collect (the tables
//! `straight.csv`, `boss_height.csv`, `s_curve.csv`, the plots and `report.md`, written by
//! `orchestrator::studies::collect`; `--collect DIR` alone does this from the finished runs of
//! `DIR/plan.json`).

use crate::cli::StudyArgs;
use crate::commands::{bad_input, preflight, stop_flag};
use cosim::outfile::{lock_dir, partial_path, write_atomic};
use orchestrator::runner::RunOptions;
use orchestrator::studies::collect::{How, read_finished, study_outputs, write_outputs};
use orchestrator::studies::plan::{Mode, Plan, binaries_for, link_entry, plan_in, run_entry};
use orchestrator::studies::study::{EMBEDDED_SCENARIOS, RunFailure, RunResult, StudyFile};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub(crate) fn run(a: StudyArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    if let Some(dir) = &a.collect {
        return collect_only(dir, t0);
    }
    let (file, base, source) = match &a.file {
        Some(p) => match StudyFile::load(p) {
            Ok(f) => (
                f,
                p.parent().map(Path::to_path_buf).unwrap_or_default(),
                p.display().to_string(),
            ),
            Err(e) => return Ok(bad_input(e)),
        },
        None => (
            StudyFile::default_study(),
            PathBuf::from("."),
            "<embedded default study>".to_string(),
        ),
    };
    if let Err(e) = preflight::check_process_args(&a.process.ipc, !a.process.in_process) {
        return Ok(bad_input(e));
    }
    let mode = if a.process.in_process {
        Mode::InProcess
    } else {
        Mode::MultiProcess
    };
    let binaries = match binaries_for(mode, a.process.ipc.bin_dir.as_deref()) {
        Ok(s) => s,
        Err(e) => return Ok(bad_input(e)),
    };
    // Plan: every run resolved; a run whose scenario does not resolve is a failed run, the others go on.
    let plan = Plan::build(&file, &base, &source, mode, &binaries);
    // The study's inputs, checked before anything runs (exit 2): every scenario file a run
    // names that exists is a regular file within the size bound (a missing one leaves its run
    // unresolved: a failed run), and the files the resolved scenarios read (irregularity CSVs)
    // are bounded and parse.
    let inputs = match study_inputs(a.file.as_deref(), &base, &plan) {
        Ok(i) => i,
        Err(e) => return Ok(bad_input(e)),
    };
    if let Some(p) = &a.plan {
        if let Err(e) = preflight::check_distinct(
            &[
                ("--plan".into(), p.clone()),
                ("--plan (its temporary name)".into(), partial_path(p)),
            ],
            &inputs,
        ) {
            return Ok(bad_input(e));
        }
        if let Err(e) = write_atomic(p, plan.to_json().as_bytes()) {
            return Ok(bad_input(format!("--plan {e}")));
        }
        let unresolved = plan.entries.iter().filter(|e| e.error.is_some()).count();
        eprintln!(
            "plan: {} entries ({unresolved} unresolved), {}{} -> {}",
            plan.entries.len(),
            mode.name(),
            if plan.bench {
                "; the bench is not a plan entry (the local study and yawdamp_dask run it into bench/)"
            } else {
                ""
            },
            p.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let out = a.out.clone();
    if let Err(e) = preflight::check_distinct(&study_outputs(&out, &plan), &inputs) {
        return Ok(bad_input(e));
    }
    // The directory is this study's until it ends: a second study (or bench) on it is refused.
    let _lock = match lock_dir(&out) {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--out {e}"))),
    };
    let _bench_lock = match plan.bench.then(|| lock_dir(&out.join("bench"))).transpose() {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--out {e}"))),
    };
    if let Err(e) = std::fs::create_dir_all(out.join("runs")) {
        return Ok(bad_input(format!("--out {}: {e}", out.display())));
    }
    let plan_path = plan_in(&out);
    if let Err(e) = write_atomic(&plan_path, plan.to_json().as_bytes()) {
        return Ok(bad_input(format!("--out {e}")));
    }
    let opts = RunOptions {
        in_process: a.process.in_process,
        bin_dir: a.process.ipc.bin_dir.clone(),
        iox_prefix: a.process.ipc.iox_prefix.clone(),
        run_id: a.process.ipc.run_id.clone(),
        stop: stop_flag(),
        ..RunOptions::default()
    };
    let jobs = a
        .jobs
        .unwrap_or_else(orchestrator::studies::jobs::default_jobs);
    // Several runs at once outnumber the cores: placing each run's vehicle on "its own" CPU
    // would put every run's vehicle on the same one.
    let opts = RunOptions {
        placement: if jobs == 1 {
            a.process.placement
        } else {
            cosim::participant::placement::Placement::Off
        },
        ..opts
    };
    eprintln!(
        "study: {} runs{}, {jobs} parallel job(s), {} -> {}",
        plan.entries.len(),
        if plan.bench { " + bench" } else { "" },
        mode.name(),
        out.display()
    );
    // Run: each entry as `run-plan` runs it, the longest first; an entry whose scenario is an
    // earlier one's (all but the name) is not run again but gets that run's outputs.
    let same = plan.same_as();
    for (i, j) in same.iter().enumerate() {
        if let Some(j) = j {
            eprintln!(
                "run {}: the same scenario as run {}: not run again, its outputs are that run's",
                plan.entries[i].name, plan.entries[*j].name
            );
        }
    }
    let order = plan.run_order();
    let ran = orchestrator::studies::jobs::run_parallel(
        order.len(),
        jobs,
        "run",
        |k| plan.entries[order[k]].name.clone(),
        |k| run_entry(&plan, order[k], &out, &opts, a.force),
    );
    let mut slots: Vec<Option<Result<RunResult, RunFailure>>> =
        (0..plan.entries.len()).map(|_| None).collect();
    for (&i, r) in order.iter().zip(ran) {
        slots[i] = Some(r);
    }
    for (i, j) in same.iter().enumerate() {
        if let Some(j) = *j {
            let r = match &slots[j] {
                Some(Ok(first)) => link_entry(&plan, j, i, &out, first, a.force),
                _ => Err(RunFailure::SameAsFailed {
                    original: plan.entries[j].name.clone(),
                }),
            };
            slots[i] = Some(r);
        }
    }
    let results: Vec<Result<RunResult, RunFailure>> = slots
        .into_iter()
        .map(|r| r.expect("every entry ran or was linked"))
        .collect();
    let runs_wall = t0.elapsed().as_secs_f64();
    let mut run_errors = BTreeMap::new();
    let mut write_failure: Option<String> = None;
    let (mut done, mut skipped) = (0, 0);
    for (i, r) in results.into_iter().enumerate() {
        match r {
            Ok(rr) => {
                done += 1;
                skipped += rr.skipped as usize;
            }
            Err(e) => {
                if e.is_write() && write_failure.is_none() {
                    write_failure = Some(e.to_string());
                }
                run_errors.insert(i, e.to_string());
            }
        }
    }
    eprintln!(
        "runs: {done} done ({skipped} skipped, unchanged), {} failed, {runs_wall:.1} s",
        run_errors.len()
    );
    // A write error (full disk, …) stopped the study at once (the runs share the stop flag):
    // no bench, no tables; what each run wrote is kept.
    if let Some(e) = &write_failure {
        eprintln!(
            "error: the study was stopped at once: {}",
            crate::output::clean(e)
        );
        eprintln!(
            "study stopped after {:.1} s: no bench, no tables or report written",
            t0.elapsed().as_secs_f64()
        );
        return Ok(ExitCode::FAILURE);
    }

    let mut bench_failure = None;
    if plan.bench && opts.stop.load(std::sync::atomic::Ordering::SeqCst) {
        // Stopped (Ctrl-C) during the runs: the bench is not started (each of its points would
        // only report the interruption).
        bench_failure = Some("bench: not started: the study was stopped".to_string());
    } else if plan.bench {
        let tb = std::time::Instant::now();
        match orchestrator::studies::bench::run_bench(
            &damper_proc::bench::default_bench(),
            &opts,
            jobs,
            &out.join("bench"),
        ) {
            Ok(rows) => eprintln!(
                "bench: {} points, {:.1} s -> {}",
                rows.len(),
                tb.elapsed().as_secs_f64(),
                out.join("bench").display()
            ),
            Err(e) => bench_failure = Some(format!("bench: {e}")),
        }
    }
    // Collect: tables, figures and report.md from the finished runs.
    let how = How {
        jobs: Some(jobs),
        skipped: Some(skipped),
        collected_only: false,
        t0,
        command: command_line(),
    };
    let failures = collect(&out, &plan, &run_errors, bench_failure, &how)?;
    finish(&out, t0, &failures)
}

/// `orchestrator study --collect DIR`: tables, figures and report.md from the finished runs of
/// the plan kept in DIR (`DIR/plan.json`).
fn collect_only(dir: &Path, t0: std::time::Instant) -> anyhow::Result<ExitCode> {
    let _lock = match lock_dir(dir) {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--collect {e}"))),
    };
    let plan = match Plan::load(&plan_in(dir)) {
        Ok(p) => p,
        Err(e) => {
            return Ok(bad_input(format!(
                "--collect {}: {e} (the study's plan; `orchestrator study --plan` writes one, copy it there)",
                dir.display()
            )));
        }
    };
    let bench_failure = (plan.bench && !dir.join("bench/results.csv").is_file()).then(|| {
        "bench: not run (the plan asks for it; `orchestrator bench --out DIR/bench` runs it)"
            .to_string()
    });
    let how = How {
        jobs: None,
        skipped: None,
        collected_only: true,
        t0,
        command: command_line(),
    };
    let failures = collect(dir, &plan, &BTreeMap::new(), bench_failure, &how)?;
    let finished = plan.entries.len()
        - failures
            .iter()
            .filter(|f| !f.starts_with("bench: "))
            .count();
    eprintln!("collected {finished} of {} runs", plan.entries.len());
    finish(dir, t0, &failures)
}

/// Reads the finished runs of `plan` in `out`, prints the coupling monitor's warnings, and writes
/// the tables, figures and report.md; returns the failures.
fn collect(
    out: &Path,
    plan: &Plan,
    run_errors: &BTreeMap<usize, String>,
    bench_failure: Option<String>,
    how: &How,
) -> anyhow::Result<Vec<String>> {
    let finished = read_finished(out, plan, run_errors);
    for u in &finished.unconverged {
        eprintln!("warning: {u}");
    }
    Ok(write_outputs(out, plan, finished, bench_failure, how)?)
}

fn command_line() -> String {
    std::env::args().collect::<Vec<_>>().join(" ")
}

fn finish(out: &Path, t0: std::time::Instant, failures: &[String]) -> anyhow::Result<ExitCode> {
    eprintln!(
        "study done in {:.1} s: {}",
        t0.elapsed().as_secs_f64(),
        out.join("report.md").display()
    );
    if failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!("{} failure(s):", failures.len());
        for f in failures {
            eprintln!("  {f}");
        }
        Ok(ExitCode::FAILURE)
    }
}

/// A file a study reads is not a file it can read.
#[derive(Debug, thiserror::Error)]
enum StudyInputError {
    /// A run's scenario file (the message names the run and the file).
    #[error(transparent)]
    Scenario(#[from] orchestrator::input::InputError),
    /// A file a run's scenario refers to.
    #[error("run `{run}`: {source}")]
    Referenced {
        run: String,
        source: Box<orchestrator::preflight::PreflightError>,
    },
}

/// The files a study reads besides the embedded ones, named: the study file, the scenario files
/// its runs name, and the files the resolved scenarios read. Each existing one must be a
/// regular file within [`orchestrator::input::MAX_INPUT_BYTES`]; each referenced file's content parses.
fn study_inputs(
    file: Option<&Path>,
    base: &Path,
    plan: &Plan,
) -> Result<Vec<(String, PathBuf)>, StudyInputError> {
    let mut inputs = Vec::new();
    if let Some(f) = file {
        inputs.push(("the study file".to_string(), f.to_path_buf()));
    }
    for e in &plan.entries {
        if !EMBEDDED_SCENARIOS.iter().any(|(n, _)| *n == e.run.scenario) {
            let p = base.join(&e.run.scenario);
            orchestrator::input::check_existing_input(
                &p,
                &format!("scenario file of run `{}`", e.name),
            )?;
            inputs.push((format!("the scenario file of run `{}`", e.name), p));
        }
        if let Ok(sc) = e.scenario() {
            for (what, p) in preflight::check_referenced_files(&sc).map_err(|source| {
                StudyInputError::Referenced {
                    run: e.name.clone(),
                    source: Box::new(source),
                }
            })? {
                inputs.push((format!("{what} of run `{}`", e.name), p));
            }
        }
    }
    Ok(inputs)
}
