//! The `main` of a participant binary (`damper-proc`, `vehicle-proc`): its command line, the
//! signal handler, serving the model, and the exit status with a message naming the process
//! and its position. Both binaries are this function with their own model.

use crate::{DEFAULT_PREFIX, ServeOptions, TransportError, WireType, serve_participant};
use clap::{CommandFactory, FromArgMatches};
use std::fmt::Debug;
use std::process::ExitCode;

/// The command line every participant binary takes (the orchestrator passes it).
#[derive(clap::Parser, Debug, Clone)]
pub struct ParticipantArgs {
    /// Run id (the orchestrator's `--run-id`).
    #[arg(long)]
    pub run_id: String,
    /// Participant name: the damper position (e.g. `front-left`) or `vehicle`.
    #[arg(long)]
    pub position: Option<String>,
    /// iceoryx2 file prefix of the run's shared memory.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub iox_prefix: String,
    /// The model configuration as JSON (e.g. `{"model":"c800"}`).
    #[arg(long)]
    pub config_json: String,
    /// Test hook: return a non-finite output from this step on.
    #[arg(long, hide = true)]
    pub inject_nan_at_step: Option<u64>,
    /// Build the model from `--config-json`, drop it and exit, attaching to no run: 0 when it
    /// builds, 2 with the reason on standard error when it does not. The orchestrator's check,
    /// before a run, of a model that loads foreign code (an FMU's library), in the kind of process
    /// that will run it.
    #[arg(long)]
    pub probe: bool,
}

/// Runs a participant process: parses [`ParticipantArgs`] (`binary` and `about` name it in
/// `--help`), builds its model handler with `make`, installs the SIGTERM/SIGINT handler (which
/// ends the serve loop so the node is removed cleanly) and serves until the orchestrator ends
/// the run. Exit 0 when the run ended; 1 with `binary position: error` otherwise; a stop by a
/// signal says so in those words (the orchestrator reports why it stopped the run). With
/// `--probe` only the model is built (see [`ParticipantArgs::probe`]).
pub fn participant_main<C, R, H>(
    binary: &'static str,
    about: &'static str,
    default_position: Option<&'static str>,
    make: impl FnOnce(&ParticipantArgs) -> anyhow::Result<H>,
) -> ExitCode
where
    C: Debug + WireType + Copy + 'static,
    R: Debug + WireType + Copy + 'static,
    H: FnMut(&C) -> (R, bool),
{
    // First of all: who the orchestrator is (see ServeOptions::parent_pid).
    let opts = ServeOptions::default();
    let matches = ParticipantArgs::command()
        .name(binary)
        .bin_name(binary)
        .about(about)
        .version(env!("CARGO_PKG_VERSION"))
        .get_matches();
    let args = match ParticipantArgs::from_arg_matches(&matches) {
        Ok(a) => a,
        Err(e) => e.exit(),
    };
    let Some(position) = args
        .position
        .clone()
        .or(default_position.map(str::to_string))
    else {
        eprintln!("{binary}: --position is required");
        return ExitCode::from(2);
    };
    if args.probe {
        return match make(&args) {
            Ok(handler) => {
                drop(handler);
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("{binary} {position}: {e:#}");
                ExitCode::from(2)
            }
        };
    }
    let run = || -> anyhow::Result<()> {
        let mut handler = make(&args)?;
        let term = opts.terminate.clone();
        ctrlc::set_handler(move || term.store(true, std::sync::atomic::Ordering::SeqCst))
            .map_err(|e| anyhow::anyhow!("signal handler: {e}"))?;
        serve_participant::<C, R>(
            &args.run_id,
            &position,
            &args.iox_prefix,
            &opts,
            &mut handler,
        )?;
        Ok(())
    };
    let result = run();
    // The model (and a damper's unpacked FMU folder) is gone. An orchestrator that died cannot
    // remove the run's own directory: the last participant out does, once it is empty.
    if std::os::unix::process::parent_id() != opts.parent_pid
        && let Some(dir) = std::env::var_os(schemas::RUN_DIR_ENV)
    {
        let _ = std::fs::remove_dir(dir);
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e)
            if matches!(
                e.downcast_ref::<TransportError>(),
                Some(TransportError::Terminated)
            ) =>
        {
            eprintln!("{binary} {position}: stopped by a signal (the orchestrator says why)");
            ExitCode::FAILURE
        }
        Err(e) => {
            eprintln!("{binary} {position}: {e:#}");
            ExitCode::FAILURE
        }
    }
}
