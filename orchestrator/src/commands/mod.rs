//! One module per subcommand, each exposing `run(args)`.

pub(crate) mod bench;
pub(crate) mod clean;
pub(crate) mod diff;
pub(crate) mod docs;
pub(crate) mod export;
pub(crate) mod export_fmu;
pub(crate) mod export_ssv;
pub(crate) mod preflight;
pub(crate) mod recover;
pub(crate) mod report;
pub(crate) mod run;
pub(crate) mod run_plan;
pub(crate) mod stability;
pub(crate) mod study;
pub(crate) mod wheelrail;

use crate::cli::{Cli, Command};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Exit status for bad input: nothing was started.
pub(crate) const EXIT_BAD_INPUT: u8 = 2;
/// Exit status after Ctrl-C / SIGTERM.
pub(crate) const EXIT_INTERRUPTED: u8 = 130;

pub(crate) fn dispatch(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(a) => run::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Conicity(a) => wheelrail::conicity(a),
        Command::Irregularity(a) => wheelrail::irregularity(a),
        Command::Clean(a) => clean::run(a),
        Command::Study(a) => study::run(a),
        Command::Report(a) => report::run(a),
        Command::Diff(a) => diff::run(a),
        Command::Export(a) => export::run(a),
        Command::Recover(a) => recover::run(a),
        Command::RunPlan(a) => run_plan::run(a),
        Command::ExportFmu(a) => export_fmu::run(a),
        Command::ExportSsv(a) => export_ssv::run(a),
        Command::Stability(a) => stability::run(a),
        Command::Completions(a) => docs::completions(a),
        Command::Man(a) => docs::man(a),
        Command::ScenarioSchema(a) => docs::scenario_schema(a),
    }
}

/// Installs the Ctrl-C / SIGTERM handler: the run stops cleanly at the next step.
pub(crate) fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = flag.clone();
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
    flag
}

/// Prints a bad-input error (through [`crate::output::clean_message`]: control characters
/// escaped, huge values cut) and returns exit status 2.
pub(crate) fn bad_input(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {}", crate::output::clean_message(&e.to_string()));
    ExitCode::from(EXIT_BAD_INPUT)
}
