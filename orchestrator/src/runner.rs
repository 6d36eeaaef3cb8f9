//! Builds the participants of a scenario (child processes over iceoryx2, or in-process) and
//! runs the execution with the observers.

use crate::observers::metrics_obs::{MetricsAndLog, MetricsObserver};
use crate::scenario::Scenario;
use cosim::execution::{
    Coupled, DamperParticipant, ExecOptions, RunError, Summary, VehicleParticipant, WheelLift,
    execute,
};
use cosim::observers::mcap_log::McapLogger;
use cosim::observers::{Mode, Observer, Outcome, RunInfo};
use cosim::participant::placement::{self, Placement};
use cosim::participant::{Fault, InProcess, Remote};
use damper_proc::DamperConfig;
use damper_proc::participant::DamperHandler;
use schemas::wire::{DamperCommand, DamperReply, VehicleCommand, VehicleReply};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;
use transport::{Backoff, Ipc};
use vehicle_proc::participant::VehicleHandler;

/// How to run a scenario.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Run every model inside this process (the baseline).
    pub in_process: bool,
    /// Where `damper-proc` and `vehicle-proc` are (default: next to this executable).
    pub bin_dir: Option<PathBuf>,
    /// Run id (default: generated, unique on this machine).
    pub run_id: Option<String>,
    /// iceoryx2 file prefix.
    pub iox_prefix: String,
    pub stop: Arc<AtomicBool>,
    pub time_steps: bool,
    pub backoff: Backoff,
    /// Test hook: make the damper at this position return NaN from this step on.
    pub inject_nan: Option<(schemas::Position, u64)>,
    /// Test hook: make the vehicle return a NaN damper stroke from this step on.
    pub inject_nan_vehicle: Option<u64>,
    /// CPU placement and per-process wait strategy of a multi-process run ([`Placement`]).
    pub placement: Placement,
    /// Test hook: the orchestrator SIGKILLs itself at this point of a multi-process run.
    pub inject_kill: Option<KillPoint>,
}

/// Where a multi-process run's orchestrator SIGKILLs itself, for the tests of what a killed
/// orchestrator leaves behind (killed during finalisation it left all of the run's
/// shared memory, killed during start-up some of it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KillPoint {
    /// Its node created, no participant spawned yet.
    Node,
    /// The vehicle spawned, the dampers not yet (the vehicle may still be building its model).
    Vehicle,
    /// Every participant spawned and connected, before step 0.
    Spawned,
    /// After the last step, the participants stopped and the transport released, where the
    /// outputs are finalised (the log's last chunk, index and rename).
    Finalise,
}

/// [`RunOptions::inject_kill`] at `point`.
fn kill_at(opts: &RunOptions, point: KillPoint) {
    if opts.inject_kill == Some(point) {
        let _ = nix::sys::signal::raise(nix::sys::signal::Signal::SIGKILL);
    }
}

impl RunOptions {
    /// How this run's models run.
    pub fn mode(&self) -> Mode {
        if self.in_process {
            Mode::InProcess
        } else {
            Mode::MultiProcess
        }
    }
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            in_process: false,
            bin_dir: None,
            run_id: None,
            iox_prefix: transport::DEFAULT_PREFIX.into(),
            stop: Arc::new(AtomicBool::new(false)),
            time_steps: false,
            backoff: Backoff::default(),
            inject_nan: None,
            inject_nan_vehicle: None,
            placement: Placement::Off,
            inject_kill: None,
        }
    }
}

/// Errors before or during a run.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// The participant binaries are not there.
    #[error(transparent)]
    BinDir(#[from] BinDirError),
    /// The run's iceoryx2 setting, node or wake-up service could not be made.
    #[error(transparent)]
    Transport(#[from] transport::TransportError),
    /// An in-process model could not be built from its configuration (`what`: `vehicle`,
    /// `dampers.<position>`).
    #[error("{what}: {source}")]
    Model {
        what: String,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// An external damper is a process of its own: it cannot run in-process.
    #[error("dampers.{position}: an external damper cannot run --in-process")]
    ExternalInProcess { position: String },
    #[error(transparent)]
    Run(#[from] RunError),
    /// The run's own directory could not be made.
    #[error("the run's directory {}: {source}", path.display())]
    RunDir {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A multi-process run's own directory, `<temporary directory>/yawdamp-run-<run id>` (mode
/// 0700): its damper processes unpack FMUs there ([`schemas::RUN_DIR_ENV`]). Removed when
/// dropped, which the run does once its participants have ended, whatever the outcome: even a
/// damper process killed by SIGKILL leaves nothing.
struct RunDir(PathBuf);

impl RunDir {
    fn create(run_id: &str) -> Result<Self, RunnerError> {
        use std::os::unix::fs::{DirBuilderExt, MetadataExt};
        let path = std::env::temp_dir().join(format!("yawdamp-run-{run_id}"));
        let err = |source| RunnerError::RunDir {
            path: path.clone(),
            source,
        };
        let mk = || std::fs::DirBuilder::new().mode(0o700).create(&path);
        match mk() {
            Ok(()) => {}
            // Left by a killed run with this run id: this user's own directory is replaced;
            // anything else (a link, another user's) is refused.
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let m = std::fs::symlink_metadata(&path).map_err(err)?;
                if !m.is_dir() || m.uid() != nix::unistd::getuid().as_raw() {
                    return Err(err(std::io::Error::other(
                        "exists and is not this user's directory",
                    )));
                }
                std::fs::remove_dir_all(&path).map_err(err)?;
                mk().map_err(err)?;
            }
            Err(e) => return Err(err(e)),
        }
        Ok(Self(path))
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The participant binaries are not found.
#[derive(Debug, thiserror::Error)]
pub enum BinDirError {
    #[error("{0}")]
    CurrentExe(#[source] std::io::Error),
    #[error("participant binary `{binary}` not found in {}; build them with `cargo build --release` at the workspace root, or pass --bin-dir", dir.display())]
    Missing { binary: &'static str, dir: PathBuf },
}

/// A run id unique on this machine: pid, time and a counter.
pub fn new_run_id() -> String {
    static N: AtomicU64 = AtomicU64::new(0);
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros() % 1_000_000_000)
        .unwrap_or(0);
    format!(
        "r{}-{}-{}",
        std::process::id(),
        t,
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// The directory of the participant binaries: `bin_dir`, else this executable's directory.
pub fn find_bin_dir(bin_dir: Option<&Path>) -> Result<PathBuf, BinDirError> {
    let dir = match bin_dir {
        Some(d) => d.to_path_buf(),
        None => std::env::current_exe()
            .map_err(BinDirError::CurrentExe)?
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    for b in ["damper-proc", "vehicle-proc"] {
        if !dir.join(b).is_file() {
            return Err(BinDirError::Missing { binary: b, dir });
        }
    }
    Ok(dir)
}

/// Runs a scenario with its standard outputs, as `run`, the study and the run plan do: the MCAP
/// `log` (which runs the run's coupling monitor: its verdict is [`McapLogger::coupling_summary`]
/// afterwards) with, when given, the `metrics` observer in front of it (finished first, so that
/// the log's `/metrics` holds its result), and any `extra` observers (a progress bar).
pub fn run_logged(
    sc: &Scenario,
    opts: &RunOptions,
    log: &mut McapLogger,
    metrics: Option<&mut MetricsObserver>,
    extra: &mut [&mut dyn Observer],
) -> Result<Summary, RunnerError> {
    let mut both = MetricsAndLog { metrics, log };
    let mut observers: Vec<&mut dyn Observer> = vec![&mut both];
    observers.extend(extra.iter_mut().map(|o| &mut **o as &mut dyn Observer));
    run_scenario(sc, opts, &mut observers)
}

/// How far a run got, for the message of a log that could not be written: `after its last step
/// (N)`, `after step N` (interrupted by the log's stop), or the run's own error in parentheses.
pub fn stopped_at(result: &Result<Summary, RunnerError>) -> String {
    match result {
        Ok(s) => format!("after its last step ({})", s.completed_steps),
        Err(RunnerError::Run(cosim::RunError::Interrupted { steps, .. })) => {
            format!("after step {steps}")
        }
        Err(e) => format!("({e})"),
    }
}

/// Runs a scenario to its end (or its first fault) with the given observers.
pub fn run_scenario(
    sc: &Scenario,
    opts: &RunOptions,
    observers: &mut [&mut dyn Observer],
) -> Result<Summary, RunnerError> {
    let run_id = opts.run_id.clone().unwrap_or_else(new_run_id);
    let clock = sc.clock();
    let info = RunInfo {
        run_id: run_id.clone(),
        name: sc.run.name.clone(),
        scenario_toml: sc.to_toml(),
        algorithm: sc.run.algorithm,
        clock,
        mode: opts.mode(),
        participants: vec![],
        initial: None,
        coupling: sc.run.coupling,
        program_version: env!("CARGO_PKG_VERSION").into(),
        git_commit: env!("YAWDAMP_GIT_COMMIT").into(),
    };
    let exec = ExecOptions {
        algorithm: sc.run.algorithm,
        clock,
        step_timeout: Duration::from_secs_f64(sc.run.step_timeout_s),
        stop: opts.stop.clone(),
        backoff: opts.backoff.clone(),
        time_steps: opts.time_steps,
        max_damper_force_n: sc.run.max_damper_force_n,
        // Only the locomotive reports wheel–rail forces (the other vehicles report Q = 0).
        wheel_lift: sc.vehicle.has_wheel_lift().then(|| WheelLift {
            q_n: sc.run.wheel_lift_q_n,
            max_steps: clock.dt.count_in_secs(sc.run.max_wheel_lift_s),
        }),
    };
    if opts.in_process {
        let c = in_process(sc, opts)?;
        return Ok(execute(c, &exec, info, observers)?);
    }
    let bin_dir = find_bin_dir(opts.bin_dir.as_deref())?;
    // The calling thread may be pinned for the run ([`Placement::Auto`]); it gets its CPUs back.
    let cpus_before = placement::allowed_cpus();
    let ipc = Ipc::new(&run_id, &opts.iox_prefix)?;
    // Resources left by runs that were killed (SIGKILL leaves shared memory behind).
    ipc.cleanup_dead_nodes();
    let node = ipc.node(&transport::node_name(&run_id, "orchestrator"))?;
    kill_at(opts, KillPoint::Node);
    let run_dir = RunDir::create(&run_id)?;
    let spawned = spawn_all(sc, opts, &ipc, &node, &bin_dir, &run_dir.0);
    kill_at(opts, KillPoint::Spawned);
    let result = match spawned {
        Ok(mut c) => {
            // The node and the run's files go once the participants have ended, before the
            // observers finalise the outputs.
            let positions: Vec<&'static str> = sc.positions().iter().map(|p| p.name()).collect();
            let ipc = ipc.clone();
            let inject_kill = opts.inject_kill;
            c.release = Some(Box::new(move || {
                drop(node);
                release(&ipc, &positions);
                drop(run_dir);
                if inject_kill == Some(KillPoint::Finalise) {
                    let _ = nix::sys::signal::raise(nix::sys::signal::Signal::SIGKILL);
                }
            }));
            execute(c, &exec, info, observers).map_err(RunnerError::Run)
        }
        Err(e) => {
            // A participant that never came (or could not start): the log still says which
            // and why, with zero completed steps.
            let participant = match &e {
                RunnerError::Run(r) => r.participant().map(str::to_string),
                _ => None,
            };
            let outcome = Outcome::Failed {
                steps: 0,
                message: e.to_string(),
                participant,
            };
            drop(node);
            release(
                &ipc,
                &sc.positions().iter().map(|p| p.name()).collect::<Vec<_>>(),
            );
            drop(run_dir);
            for o in observers.iter_mut() {
                o.start(&info);
                o.finish(&outcome);
            }
            Err(e)
        }
    };
    if opts.placement == Placement::Auto {
        let _ = placement::pin(0, &cpus_before);
    }
    result
}

/// The end of a multi-process run's transport, its node dropped and its participants ended:
/// the files of dead nodes and, when no other run of the prefix is alive, every file of the
/// prefix; this run's wake segments in any case (their names hold the run id).
fn release(ipc: &Ipc, positions: &[&str]) {
    ipc.cleanup_dead_nodes();
    let mut names = positions.to_vec();
    names.push("vehicle");
    ipc.remove_run_wake_files(&names);
}

fn in_process(sc: &Scenario, opts: &RunOptions) -> Result<Coupled, RunnerError> {
    let mut vh = VehicleHandler::new(&sc.vehicle).map_err(|e| RunnerError::Model {
        what: "vehicle".into(),
        source: e.into(),
    })?;
    vh.inject_nan_at_step = opts.inject_nan_vehicle;
    let vehicle: VehicleParticipant = Box::new(InProcess::<VehicleCommand, VehicleReply>::new(
        "vehicle",
        move |c| vh.handle(c),
    ));
    let mut dampers = Vec::new();
    for p in sc.positions() {
        let cfg = &sc.damper_on_vehicle(p).expect("position has a damper");
        if matches!(cfg, DamperConfig::External(_)) {
            return Err(RunnerError::ExternalInProcess {
                position: p.to_string(),
            });
        }
        let mut h = DamperHandler::new(cfg).map_err(|e| RunnerError::Model {
            what: format!("dampers.{p}"),
            source: e.into(),
        })?;
        if let Some((np, step)) = opts.inject_nan
            && np == p
        {
            h.inject_nan_at_step = Some(step);
        }
        let d: DamperParticipant = Box::new(InProcess::<DamperCommand, DamperReply>::new(
            p.name(),
            move |c| h.handle(c),
        ));
        dampers.push((p, d, Some(cfg.digest())));
    }
    Ok(Coupled {
        vehicle,
        vehicle_digest: Some(sc.vehicle.digest()),
        dampers,
        parker: None,
        release: None,
    })
}

fn spawn_all(
    sc: &Scenario,
    opts: &RunOptions,
    ipc: &Ipc,
    node: &transport::IpcNode,
    bin_dir: &Path,
    run_dir: &Path,
) -> Result<Coupled, RunnerError> {
    let common = |name: &str| {
        vec![
            "--run-id".to_string(),
            ipc.run_id.clone(),
            "--position".into(),
            name.to_string(),
            "--iox-prefix".into(),
            ipc.prefix.clone(),
        ]
    };
    let fault = |who: &str, f: Fault| {
        RunnerError::Run(RunError::Fault {
            participant: who.into(),
            t_s: 0.0,
            step: 0,
            fault: f,
        })
    };
    let parker = transport::Parker::open(ipc, transport::ORCHESTRATOR)?;
    let places = match opts.placement {
        Placement::Auto => placement::plan(&placement::allowed_cpus(), sc.positions().len()),
        Placement::Off => placement::plan(&[], 0),
    };
    // A placement the kernel refuses (a cgroup's CPU limit, say) only costs speed: said once.
    let mut pin_warned = false;
    let mut pin = |pid: Option<u32>, role: &placement::Role| {
        if let Err(e) = placement::pin(pid.unwrap_or(0), &role.cpus)
            && !std::mem::replace(&mut pin_warned, true)
        {
            eprintln!("warning: CPU placement not applied ({e}); the run continues unplaced");
        }
    };
    pin(None, &places.orchestrator);
    // Every participant knows the run's directory: a damper unpacks FMUs there, and the last
    // one out of a run whose orchestrator died removes it.
    let mut vehicle_env = places.vehicle.env();
    vehicle_env.push((
        schemas::RUN_DIR_ENV.to_string(),
        run_dir.display().to_string(),
    ));
    let mut vargs = common("vehicle");
    vargs.extend(["--config-json".into(), sc.vehicle.to_json()]);
    if let Some(step) = opts.inject_nan_vehicle {
        vargs.extend(["--inject-nan-at-step".into(), step.to_string()]);
    }
    let mut vehicle = Remote::<VehicleCommand, VehicleReply>::spawn(
        node,
        ipc,
        "vehicle",
        &bin_dir.join("vehicle-proc"),
        &vargs,
        &vehicle_env,
    )
    .map_err(|f| fault("vehicle", f))?;
    pin(vehicle.pid(), &places.vehicle);
    kill_at(opts, KillPoint::Vehicle);
    // Position, its process, its expected parameter digest, its attach timeout.
    type Spawned = (
        schemas::Position,
        Remote<DamperCommand, DamperReply>,
        Option<u64>,
        Duration,
    );
    let mut dampers: Vec<Spawned> = Vec::new();
    let mut damper_env = places.dampers.env();
    damper_env.push((
        schemas::RUN_DIR_ENV.to_string(),
        run_dir.display().to_string(),
    ));
    for p in sc.positions() {
        let cfg = &sc.damper_on_vehicle(p).expect("position has a damper");
        let name = p.name();
        let (remote, digest, timeout) = match cfg {
            DamperConfig::External(ext) => {
                let timeout = Duration::from_secs_f64(ext.attach_timeout_s);
                if ext.command.is_empty() {
                    eprintln!(
                        "waiting up to {:.1} s for an external damper at {name} (run id {}, iox prefix {})",
                        ext.attach_timeout_s, ipc.run_id, ipc.prefix
                    );
                    (
                        Remote::attach(node, ipc, name, timeout).map_err(|f| fault(name, f))?,
                        None,
                        timeout,
                    )
                } else {
                    let mut args: Vec<String> = ext.command[1..].to_vec();
                    args.extend(common(name));
                    (
                        Remote::spawn(node, ipc, name, Path::new(&ext.command[0]), &args, &[])
                            .map_err(|f| fault(name, f))?,
                        None,
                        timeout,
                    )
                }
            }
            _ => {
                let mut args = common(name);
                args.extend(["--config-json".into(), cfg.to_json()]);
                if let Some((np, step)) = opts.inject_nan
                    && np == p
                {
                    args.extend(["--inject-nan-at-step".into(), step.to_string()]);
                }
                (
                    Remote::spawn(
                        node,
                        ipc,
                        name,
                        &bin_dir.join("damper-proc"),
                        &args,
                        &damper_env,
                    )
                    .map_err(|f| fault(name, f))?,
                    Some(cfg.digest()),
                    Duration::from_secs(10),
                )
            }
        };
        pin(remote.pid(), &places.dampers);
        dampers.push((p, remote, digest, timeout));
    }
    vehicle
        .wait_connected(Duration::from_secs(10))
        .map_err(|f| fault("vehicle", f))?;
    for (p, d, _, t) in &mut dampers {
        d.wait_connected(*t).map_err(|f| fault(p.name(), f))?;
    }
    Ok(Coupled {
        vehicle: Box::new(vehicle),
        vehicle_digest: Some(sc.vehicle.digest()),
        dampers: dampers
            .into_iter()
            .map(|(p, d, g, _)| (p, Box::new(d) as DamperParticipant, g))
            .collect(),
        parker: Some(parker),
        release: None,
    })
}
