//! `orchestrator run-plan FILE.json --index I --out DIR`: one entry of a run plan, run exactly as
//! `orchestrator study` runs it (same outputs under `DIR/runs/`, same key). A finished entry with
//! the same key is skipped (exit 0, prints `skipped`). The binaries must be those the plan's keys
//! name (exit 2 otherwise: re-make the plan with these binaries). The process options
//! (`--run-id`, `--iox-prefix`, the participant binaries) get the preflight of `run`: a bad one
//! exits 2 before anything starts.

use crate::cli::RunPlanArgs;
use crate::commands::{EXIT_INTERRUPTED, bad_input, preflight, stop_flag};
use orchestrator::runner::RunOptions;
use orchestrator::studies::plan::{Plan, binaries_for, link_if_finished, run_entry};
use std::process::ExitCode;
use std::sync::atomic::Ordering;

pub(crate) fn run(a: RunPlanArgs) -> anyhow::Result<ExitCode> {
    let t0 = std::time::Instant::now();
    let plan = match Plan::load(&a.plan) {
        Ok(p) => p,
        Err(e) => return Ok(bad_input(e)),
    };
    let Some(entry) = plan.entries.get(a.index) else {
        return Ok(bad_input(format!(
            "--index {}: {} has {} entries",
            a.index,
            a.plan.display(),
            plan.entries.len()
        )));
    };
    // The same checks as `run` makes of its process options (exit 2, nothing started); the
    // participant binaries are needed only by a multi-process plan.
    if let Err(e) = preflight::check_process_args(&a.ipc, !plan.mode.in_process()) {
        return Ok(bad_input(e));
    }
    if let Some(e) = &entry.error {
        eprintln!(
            "error: entry {} `{}` did not resolve: {e}",
            a.index, entry.name
        );
        return Ok(ExitCode::FAILURE);
    }
    match binaries_for(plan.mode, a.ipc.bin_dir.as_deref()) {
        Ok(b) if b == plan.binaries => {}
        Ok(b) => {
            return Ok(bad_input(format!(
                "the binaries differ from those the plan's keys name (plan: {:?}, here: {b:?}): make the plan with these binaries",
                plan.binaries
            )));
        }
        Err(e) => return Ok(bad_input(e)),
    }
    let stop = stop_flag();
    let opts = RunOptions {
        in_process: plan.mode.in_process(),
        bin_dir: a.ipc.bin_dir.clone(),
        iox_prefix: a.ipc.iox_prefix.clone(),
        run_id: a.ipc.run_id.clone(),
        stop: stop.clone(),
        ..RunOptions::default()
    };
    // A run of a finished earlier entry's scenario gets that entry's outputs, as in the local study.
    let (result, linked) = match link_if_finished(&plan, a.index, &a.out, a.force) {
        Some((j, r)) => (r, Some(j)),
        None => (run_entry(&plan, a.index, &a.out, &opts, a.force), None),
    };
    match result {
        Ok(r) if r.skipped => {
            println!(
                "entry {} `{}`: skipped (finished, same key)",
                a.index, entry.name
            );
            Ok(ExitCode::SUCCESS)
        }
        Ok(_) if let Some(j) = linked => {
            println!(
                "entry {} `{}`: linked (the same scenario as entry {j} `{}`: its outputs)",
                a.index, entry.name, plan.entries[j].name
            );
            Ok(ExitCode::SUCCESS)
        }
        Ok(r) => {
            if let Some(w) = r.coupling.as_ref().and_then(|c| c.warning()) {
                eprintln!("warning: {}: {w}", entry.name);
            }
            println!(
                "entry {} `{}`: done in {:.1} s",
                a.index,
                entry.name,
                t0.elapsed().as_secs_f64()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("error: entry {} `{}`: {e}", a.index, entry.name);
            Ok(if stop.load(Ordering::SeqCst) {
                ExitCode::from(EXIT_INTERRUPTED)
            } else {
                ExitCode::FAILURE
            })
        }
    }
}
