//! One participant as the execution sees it, whichever way it runs: in-process (the model's
//! protocol handler called directly) or a child process reached through iceoryx2.
//!
//! The application builds the participants of a scenario (the orchestrator's `runner`:
//! in-process handlers or spawned `damper-proc` / `vehicle-proc` processes) and runs the
//! execution with them; [`placement`] decides on which CPUs the processes run and how each
//! waits.

pub mod placement;

use schemas::wire::Direction;
use std::fmt::Debug;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use transport::{Ipc, Link};

use transport::WireType as ZeroCopySend;

/// A participant fault, before the execution adds the participant's name and the time.
#[derive(Debug, thiserror::Error)]
pub enum Fault {
    /// The process ended (exit status or signal).
    #[error("its process ended ({0})")]
    Exited(String),
    /// The transport failed (kept as the source).
    #[error("transport failure: {0}")]
    Transport(#[source] transport::TransportError),
    /// The participant's process never opened its services within the attach timeout.
    #[error("it never attached: {0}")]
    NotAttached(String),
}

/// A participant of the lockstep loop: commands `C` go in, replies `R` come out.
pub trait Participant<C, R> {
    fn name(&self) -> &str;
    /// Sends a command (in-process: computes the reply right away).
    fn post(&mut self, cmd: &C) -> Result<(), Fault>;
    /// The reply, if it has arrived. Never blocks.
    fn poll(&mut self) -> Result<Option<R>, Fault>;
    /// Checks that the participant still lives (child exit status).
    fn check_alive(&mut self) -> Result<(), Fault>;
    /// How the participant runs (`in-process`, `child process pid N`, …).
    fn mode(&self) -> String;
    /// Ends the participant's process if it still runs (after STOP, or at once on a failure).
    fn shutdown(&mut self, graceful: bool);
}

/// A model's protocol handler: the reply to a command, and whether to stop after it.
pub type Handler<C, R> = Box<dyn FnMut(&C) -> (R, bool)>;

/// The protocol handler of a model, called directly.
pub struct InProcess<C, R> {
    name: String,
    handler: Handler<C, R>,
    pending: Option<R>,
}

impl<C, R> InProcess<C, R> {
    pub fn new(name: &str, handler: impl FnMut(&C) -> (R, bool) + 'static) -> Self {
        Self {
            name: name.to_string(),
            handler: Box::new(handler),
            pending: None,
        }
    }
}

impl<C, R> Participant<C, R> for InProcess<C, R> {
    fn name(&self) -> &str {
        &self.name
    }
    fn post(&mut self, cmd: &C) -> Result<(), Fault> {
        self.pending = Some((self.handler)(cmd).0);
        Ok(())
    }
    fn poll(&mut self) -> Result<Option<R>, Fault> {
        Ok(self.pending.take())
    }
    fn check_alive(&mut self) -> Result<(), Fault> {
        Ok(())
    }
    fn mode(&self) -> String {
        "in-process".into()
    }
    fn shutdown(&mut self, _graceful: bool) {}
}

/// A participant in another process, reached over its iceoryx2 link. With a `child`, the
/// orchestrator spawned it and supervises its exit; without, it is an external process.
pub struct Remote<C, R>
where
    C: Debug + ZeroCopySend + Copy + 'static,
    R: Debug + ZeroCopySend + Copy + 'static,
{
    name: String,
    run_id: String,
    link: Link<C, R>,
    child: Option<Child>,
    /// The peer's ports were up once (a child-less peer that loses them has detached).
    connected: bool,
    /// When a child-less peer was last checked through iceoryx2 (node listing costs a few
    /// file reads, so it is done at most every [`PEER_CHECK_INTERVAL`]).
    last_peer_check: Option<Instant>,
}

/// How often an external (child-less) participant's node is checked for death.
const PEER_CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// Sends SIGTERM (a child that is already gone is no error here).
fn terminate(pid: u32) {
    let _ = nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid as i32),
        nix::sys::signal::Signal::SIGTERM,
    );
}

fn describe_exit(status: std::process::ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit status {c}"),
        (None, Some(9)) => "killed by SIGKILL".into(),
        (None, Some(s)) => format!("killed by signal {s}"),
        _ => status.to_string(),
    }
}

impl<C, R> Remote<C, R>
where
    C: Debug + ZeroCopySend + Copy + 'static,
    R: Debug + ZeroCopySend + Copy + 'static,
{
    /// Opens the participant's services and spawns `program args…` (with `env` added to its
    /// environment) in its own process group (so that a terminal's Ctrl-C reaches the
    /// orchestrator only). Call [`Self::wait_connected`] before the first command.
    pub fn spawn(
        node: &transport::IpcNode,
        ipc: &Ipc,
        name: &str,
        program: &Path,
        args: &[String],
        env: &[(String, String)],
    ) -> Result<Self, Fault> {
        use std::os::unix::process::CommandExt;
        let link =
            Link::<C, R>::open(node, ipc, name, Direction::Command).map_err(Fault::Transport)?;
        let child = Command::new(program)
            .args(args)
            .envs(env.iter().map(|(k, v)| (k, v)))
            .env(
                transport::ORCHESTRATOR_PID_ENV,
                std::process::id().to_string(),
            )
            .stdin(Stdio::null())
            .process_group(0)
            .spawn()
            .map_err(|e| Fault::Exited(format!("cannot start {}: {e}", program.display())))?;
        Ok(Self {
            name: name.to_string(),
            run_id: ipc.run_id.clone(),
            link,
            child: Some(child),
            connected: false,
            last_peer_check: None,
        })
    }

    /// Opens the services of a participant started by someone else and waits for it to attach.
    pub fn attach(
        node: &transport::IpcNode,
        ipc: &Ipc,
        name: &str,
        timeout: Duration,
    ) -> Result<Self, Fault> {
        let link =
            Link::<C, R>::open(node, ipc, name, Direction::Command).map_err(Fault::Transport)?;
        let mut me = Self {
            name: name.to_string(),
            run_id: ipc.run_id.clone(),
            link,
            child: None,
            connected: false,
            last_peer_check: None,
        };
        me.wait_connected(timeout)?;
        Ok(me)
    }

    /// Waits until the participant's ports are up (or its process died, or `timeout`).
    pub fn wait_connected(&mut self, timeout: Duration) -> Result<(), Fault> {
        let t0 = Instant::now();
        while !self.link.peer_connected() {
            self.check_alive()?;
            if t0.elapsed() > timeout {
                return Err(Fault::NotAttached(format!(
                    "no subscriber on `{}` and publisher on `{}` within {:.1} s",
                    schemas::wire::service_name(&self.run_id, &self.name, Direction::Command),
                    schemas::wire::service_name(&self.run_id, &self.name, Direction::Reply),
                    timeout.as_secs_f64()
                )));
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        self.connected = true;
        Ok(())
    }

    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }
}

impl<C, R> Participant<C, R> for Remote<C, R>
where
    C: Debug + ZeroCopySend + Copy + 'static,
    R: Debug + ZeroCopySend + Copy + 'static,
{
    fn name(&self) -> &str {
        &self.name
    }
    fn post(&mut self, cmd: &C) -> Result<(), Fault> {
        self.link.send(*cmd).map_err(Fault::Transport)
    }
    fn poll(&mut self) -> Result<Option<R>, Fault> {
        self.link.try_recv().map_err(Fault::Transport)
    }
    fn check_alive(&mut self) -> Result<(), Fault> {
        if let Some(c) = self.child.as_mut() {
            if let Ok(Some(status)) = c.try_wait() {
                return Err(Fault::Exited(describe_exit(status)));
            }
            return Ok(());
        }
        // Not our child (attached by the user): iceoryx2 tells whether its node died, and
        // whether its ports are still there.
        if self
            .last_peer_check
            .is_some_and(|t| t.elapsed() < PEER_CHECK_INTERVAL)
        {
            return Ok(());
        }
        self.last_peer_check = Some(Instant::now());
        if self.link.peer_node_dead() {
            return Err(Fault::Exited(
                "iceoryx2 reports the external process's node dead".into(),
            ));
        }
        if self.connected && !self.link.peer_connected() {
            return Err(Fault::Exited(
                "the external process closed its ports".into(),
            ));
        }
        Ok(())
    }
    fn mode(&self) -> String {
        match self.pid() {
            Some(p) => format!("child process pid {p}"),
            None => "external process".into(),
        }
    }
    fn shutdown(&mut self, graceful: bool) {
        if let Some(mut c) = self.child.take() {
            let wait_exit = |c: &mut Child, limit: Duration| {
                let t0 = Instant::now();
                while t0.elapsed() < limit {
                    if let Ok(Some(_)) = c.try_wait() {
                        return true;
                    }
                    std::thread::sleep(Duration::from_millis(1));
                }
                false
            };
            // After STOP it exits by itself; otherwise SIGTERM lets it drop its iceoryx2 node
            // cleanly (a SIGKILL during node creation leaves files no one can identify); SIGKILL
            // only if it does not react (hung, stopped).
            if graceful && wait_exit(&mut c, Duration::from_secs(2)) {
                return;
            }
            if !graceful {
                terminate(c.id());
                if wait_exit(&mut c, Duration::from_millis(300)) {
                    return;
                }
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl<C, R> Drop for Remote<C, R>
where
    C: Debug + ZeroCopySend + Copy + 'static,
    R: Debug + ZeroCopySend + Copy + 'static,
{
    fn drop(&mut self) {
        self.shutdown(false);
    }
}
