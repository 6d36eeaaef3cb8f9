//! `orchestrator bench`: the EN 13802-style damper bench of the reference study.

use crate::cli::BenchArgs;
use crate::commands::{bad_input, preflight, stop_flag};
use damper_proc::bench::{BenchFile, default_bench};
use orchestrator::runner::RunOptions;
use std::process::ExitCode;

pub(crate) fn run(a: BenchArgs) -> anyhow::Result<ExitCode> {
    if let Err(e) = preflight::check_process_args(&a.process.ipc, !a.process.in_process) {
        return Ok(bad_input(e));
    }
    let file = match &a.file {
        Some(p) => {
            let text = match preflight::read_input(p, "bench file") {
                Ok(t) => t,
                Err(e) => return Ok(bad_input(e)),
            };
            match BenchFile::from_toml(&text) {
                Ok(f) => f,
                Err(e) => return Ok(bad_input(format!("{}: {e}", p.display()))),
            }
        }
        None => default_bench(),
    };
    // Outputs distinct from each other and from the bench file; the directory this bench's until
    // it ends (a second bench or study on it is refused). Exit 2, nothing started.
    let inputs: Vec<(String, std::path::PathBuf)> = a
        .file
        .iter()
        .map(|p| ("the bench file".to_string(), p.clone()))
        .collect();
    if let Err(e) = preflight::check_distinct(
        &orchestrator::studies::bench::bench_outputs(&file, &a.out),
        &inputs,
    ) {
        return Ok(bad_input(e));
    }
    let _lock = match cosim::outfile::lock_dir(&a.out) {
        Ok(l) => l,
        Err(e) => return Ok(bad_input(format!("--out {e}"))),
    };
    let opts = RunOptions {
        in_process: a.process.in_process,
        bin_dir: a.process.ipc.bin_dir.clone(),
        iox_prefix: a.process.ipc.iox_prefix.clone(),
        stop: stop_flag(),
        ..RunOptions::default()
    };
    let jobs = a
        .jobs
        .unwrap_or_else(orchestrator::studies::jobs::default_jobs);
    eprintln!(
        "bench: {} test points, coupling step {} s, {jobs} parallel job(s) -> {}",
        file.points.len(),
        file.coupling_step_s,
        a.out.display()
    );
    let t0 = std::time::Instant::now();
    match orchestrator::studies::bench::run_bench(&file, &opts, jobs, &a.out) {
        Ok(rows) => {
            out!(
                "{:<28} {:>9} {:>8} {:>6} {:>6} {:>10} {:>10}",
                "point",
                "ampl_mm",
                "freq_hz",
                "dvr",
                "dvr_lp",
                "F_reb_kN",
                "F_com_kN"
            );
            for (p, r, _) in &rows {
                out!(
                    "{:<28} {:>9.2} {:>8.3} {:>6.3} {:>6.3} {:>10.2} {:>10.2}",
                    p.label,
                    p.amplitude_m * 1e3,
                    p.frequency_hz,
                    r.dvr,
                    r.dvr_from_loop,
                    r.peak_force_rebound_n * 1e-3,
                    r.peak_force_compression_n * 1e-3
                );
            }
            eprintln!(
                "bench done in {:.1} s: {}/results.csv, loops/, plots",
                t0.elapsed().as_secs_f64(),
                a.out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e) => {
            eprintln!("error: {e}");
            Ok(ExitCode::FAILURE)
        }
    }
}
