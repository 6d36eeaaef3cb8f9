//! iceoryx2 glue. Models never see this crate; only the thin participant binaries and the
//! orchestrator do.
//!
//! * [`Ipc`]: the iceoryx2 configuration of one run (a file prefix, so that the run's shared
//!   memory and files are recognisable and removable) and its run id (part of every service name).
//! * [`Link`]: one participant's pair of publish-subscribe services, seen from either side.
//! * [`Backoff`]: the wait strategy: a bounded number of `yield_now` polls, then sleeps that grow
//!   to a cap (six processes share two cores here: pure spinning starves the peers, pure
//!   blocking costs ~100 µs a step).
//! * [`serve`]: the participant loop (receive command, call the handler, reply), which also exits
//!   when the orchestrator process is gone.
//! * [`Ipc::sweep`]: removal of every file of a prefix that belongs to no live process, including
//!   the nodes iceoryx2's own cleanup cannot see (a process killed while creating its node), see
//!   [`sweep`].
//!
//! ```no_run
//! use schemas::wire::{DamperCommand, DamperReply};
//! # fn answer(_: &DamperCommand) -> (DamperReply, bool) { unimplemented!() }
//! // A participant's whole `main`: the standard arguments (run id, prefix, position, config),
//! // then one answer per command until the orchestrator says stop or is gone.
//! fn main() -> std::process::ExitCode {
//!     transport::participant_main::<DamperCommand, DamperReply, _>(
//!         "my-damper",
//!         "Serves my damper model to the yawdamp orchestrator",
//!         None,
//!         |_args| Ok(|cmd: &DamperCommand| answer(cmd)),
//!     )
//! }
//! ```

pub mod sweep;
pub use sweep::Sweep;

pub mod participant_main;
pub use participant_main::{ParticipantArgs, participant_main};

pub mod wake;

use iceoryx2::node::NodeView;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use schemas::wire::{Direction, Sealed, service_name};
use std::cell::Cell;
use std::fmt::Debug;
use std::path::{Path as StdPath, PathBuf};
use std::time::{Duration, Instant};

/// Transport errors, each naming what failed.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("invalid iceoryx2 name `{0}`: {1}")]
    Name(String, String),
    #[error("iceoryx2 {what} failed for `{name}`: {detail}")]
    Ipc {
        what: &'static str,
        name: String,
        detail: String,
    },
    #[error("the orchestrator (pid {0}) is gone")]
    OrchestratorGone(u32),
    #[error("no command for {0:?}")]
    Idle(Duration),
    #[error("terminated by a signal")]
    Terminated,
    #[error(
        "a message on {channel} is corrupt: {detail} (message step index {step}); something wrote into the run's shared memory"
    )]
    Corrupt {
        channel: String,
        step: u64,
        detail: String,
    },
    #[error(
        "the {what} {path} of this run belongs to {}, not to this process's user (uid {me}): another user could disturb the run through it; use another --iox-prefix or --run-id (or remove the file as root)",
        user_of(*owner)
    )]
    ForeignSegment {
        /// What the file is (`iceoryx2 node counter`, `wake segment`).
        what: &'static str,
        path: String,
        owner: u32,
        me: u32,
    },
}

/// `user NAME (uid N)`, or `uid N` when the uid has no name on this machine.
pub fn user_of(uid: u32) -> String {
    match nix::unistd::User::from_uid(nix::unistd::Uid::from_raw(uid)) {
        Ok(Some(u)) => format!("user {} (uid {uid})", u.name),
        _ => format!("uid {uid}"),
    }
}

/// A file of this user's run must be its own: [`TransportError::ForeignSegment`] when `path`
/// exists (not followed if a link) and another uid owns it.
pub fn check_own(what: &'static str, path: &StdPath) -> Result<(), TransportError> {
    use std::os::unix::fs::MetadataExt;
    let me = sweep::my_uid();
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.uid() != me => Err(TransportError::ForeignSegment {
            what,
            path: path.display().to_string(),
            owner: m.uid(),
            me,
        }),
        _ => Ok(()),
    }
}

fn ipc_err(what: &'static str, name: &str, e: impl Debug) -> TransportError {
    TransportError::Ipc {
        what,
        name: name.to_string(),
        detail: format!("{e:?}"),
    }
}

/// Default iceoryx2 file prefix of the project's runs.
pub const DEFAULT_PREFIX: &str = "yawdamp_";

/// The iceoryx2 setting of one run.
#[derive(Debug, Clone)]
pub struct Ipc {
    pub run_id: String,
    pub prefix: String,
    pub config: Config,
}

impl Ipc {
    /// `prefix` becomes the iceoryx2 global prefix (every shared-memory segment and file of the
    /// run starts with it).
    pub fn new(run_id: &str, prefix: &str) -> Result<Self, TransportError> {
        if run_id.is_empty()
            || !run_id
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return Err(TransportError::Name(
                run_id.into(),
                "a run id takes ASCII letters, digits, '-' and '_' only".into(),
            ));
        }
        let mut config = Config::default();
        config.global.prefix = FileName::new(prefix.as_bytes())
            .map_err(|e| TransportError::Name(prefix.into(), format!("{e:?}")))?;
        // Dead nodes are removed by the orchestrator's [`Self::sweep`] before and after every
        // run (and by `orchestrator clean`), not by iceoryx2 in every node's creation and drop:
        // iceoryx2 0.10's cleanup can wait forever on a segment a killed process left unsized
        // ([`sweep::remove_unfinished_segments`]), and a participant must never hang in it.
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        Ok(Self {
            run_id: run_id.to_string(),
            prefix: prefix.to_string(),
            config,
        })
    }

    /// A node of this run. Signal handling is left to the process (ctrlc in the orchestrator,
    /// default actions in participants).
    ///
    /// The prefix's node counter (`/dev/shm/<prefix>…_node.<version>.global_mgmt`, which
    /// iceoryx2 creates world-writable, mode 0666, so that every user of a domain can number its
    /// nodes) is checked before and restricted to mode 0600 after: a counter created by another
    /// user is refused ([`TransportError::ForeignSegment`]), so no other user can truncate or
    /// rewrite it under a run (see docs/reliability.md, "Shared memory and trust").
    pub fn node(&self, name: &str) -> Result<Node<ipc::Service>, TransportError> {
        let node_name: NodeName = name
            .try_into()
            .map_err(|e| TransportError::Name(name.into(), format!("{e:?}")))?;
        self.check_global_mgmt(false)?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&self.config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ipc_err("node creation", name, e))?;
        self.check_global_mgmt(true)?;
        Ok(node)
    }

    /// The prefix's `*.global_mgmt` files in /dev/shm: refused when another uid owns one,
    /// restricted to 0600 when `restrict`.
    fn check_global_mgmt(&self, restrict: bool) -> Result<(), TransportError> {
        use std::os::unix::fs::{MetadataExt, PermissionsExt};
        let me = sweep::my_uid();
        for p in global_mgmt_files(&self.prefix) {
            let Ok(m) = std::fs::symlink_metadata(&p) else {
                continue;
            };
            if m.uid() != me {
                return Err(TransportError::ForeignSegment {
                    what: "iceoryx2 node counter",
                    path: p.display().to_string(),
                    owner: m.uid(),
                    me,
                });
            }
            if restrict && m.mode() & 0o077 != 0 {
                std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).map_err(
                    |e| {
                        ipc_err(
                            "restricting the node counter to 0600",
                            &p.display().to_string(),
                            e,
                        )
                    },
                )?;
            }
        }
        Ok(())
    }

    /// Removes every iceoryx2 file of this prefix that belongs to no live process, and says what
    /// it removed and kept ([`sweep`]): first iceoryx2's own cleanup of dead nodes, then the
    /// nodes it cannot see (killed while being created), then, when no node of the prefix is
    /// alive, the services, shared memory, event sockets and the node counter.
    ///
    /// Only this user's files: another user's dead nodes are left to that user (root included:
    /// `orchestrator clean` run by root must not take other users' leftovers unasked).
    pub fn sweep(&self) -> Sweep {
        self.sweep_scoped(false)
    }

    /// [`Self::sweep`] over every user's files of this prefix (root's `orchestrator clean --all`).
    pub fn sweep_all_users(&self) -> Sweep {
        self.sweep_scoped(true)
    }

    fn sweep_scoped(&self, all_users: bool) -> Sweep {
        let prefix = self.prefix.clone();
        let mut s = sweep::sweep(&self.prefix, all_users, || {
            let mut n = 0;
            let _ = Node::<ipc::Service>::list(&self.config, |state| {
                if let NodeState::Dead(view) = state
                    && (all_users || sweep::node_is_own(&prefix, view.id().value()))
                    && view.try_remove_stale_resources().is_ok()
                {
                    n += 1;
                }
                CallbackProgression::Continue
            });
            n
        });
        s.empty_node_dirs = sweep::remove_empty_dead_node_dirs(all_users);
        s
    }

    /// [`Self::sweep`], for callers that need no report: how many files it removed.
    pub fn cleanup_dead_nodes(&self) -> usize {
        self.sweep().removed.len()
    }

    /// Removes the wake segments of this run's `participants` and of the orchestrator (their
    /// names hold the run id, so no other run's are touched), for the end of a run whose
    /// participants are gone: a participant removes its own when it ends, one that was killed
    /// cannot. Returns the files removed.
    pub fn remove_run_wake_files(&self, participants: &[&str]) -> Vec<PathBuf> {
        let mut removed = Vec::new();
        for name in participants.iter().copied().chain([ORCHESTRATOR]) {
            let p = wake::segment_path(&self.prefix, &wake_name(&self.run_id, name));
            if std::fs::remove_file(&p).is_ok() {
                removed.push(p);
            }
        }
        removed
    }

    /// The files of this run that another user could have created beforehand (the prefix's node
    /// counters, the wake segments of the orchestrator and of `participants`): the first one
    /// another uid owns, for the check before a run starts (a planted wake
    /// segment failed the run after its start).
    pub fn check_run_files_own(&self, participants: &[&str]) -> Result<(), TransportError> {
        for p in global_mgmt_files(&self.prefix) {
            check_own("iceoryx2 node counter", &p)?;
        }
        for name in participants.iter().copied().chain([ORCHESTRATOR]) {
            let p = wake::segment_path(&self.prefix, &wake_name(&self.run_id, name));
            check_own("wake segment", &p)?;
        }
        Ok(())
    }

    /// Whether a live node under this prefix has exactly this name ([`node_name`]).
    pub fn live_node_exists(&self, name: &str) -> bool {
        let mut found = false;
        let _ = Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Alive(view) = &state
                && view
                    .details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str() == name)
            {
                found = true;
                return CallbackProgression::Stop;
            }
            CallbackProgression::Continue
        });
        found
    }

    /// Number of live nodes under this prefix whose name contains `needle`.
    pub fn live_nodes_named(&self, needle: &str) -> usize {
        let mut n = 0;
        let _ = Node::<ipc::Service>::list(&self.config, |state| {
            if let NodeState::Alive(view) = &state
                && view
                    .details()
                    .as_ref()
                    .is_some_and(|d| d.name().as_str().contains(needle))
            {
                n += 1;
            }
            CallbackProgression::Continue
        });
        n
    }
}

/// The iceoryx2 node name of one participant of a run (`orchestrator` for the orchestrator).
pub fn node_name(run_id: &str, participant: &str) -> String {
    format!("yawdamp-{run_id}-{participant}")
}

/// The prefix's node counters (`*.global_mgmt`) in /dev/shm.
pub fn global_mgmt_files(prefix: &str) -> Vec<PathBuf> {
    leftover_files(prefix)
        .into_iter()
        .filter(|p| p.starts_with("/dev/shm") && p.to_string_lossy().ends_with(".global_mgmt"))
        .collect()
}

/// Files of iceoryx2 (shared memory in /dev/shm, service and node files under the iceoryx2
/// root) whose names start with `prefix`: what a finished run must not leave behind.
pub fn leftover_files(prefix: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let root = Config::default().global.root_path().to_string();
    fn walk(dir: &StdPath, prefix: &str, out: &mut Vec<PathBuf>, depth: usize) {
        let Ok(rd) = std::fs::read_dir(dir) else {
            return;
        };
        for e in rd.flatten() {
            let p = e.path();
            if e.file_name().to_string_lossy().starts_with(prefix) {
                out.push(p.clone());
            }
            if depth < 4 && p.is_dir() {
                walk(&p, prefix, out, depth + 1);
            }
        }
    }
    walk(StdPath::new("/dev/shm"), prefix, &mut out, 0);
    walk(StdPath::new(&root), prefix, &mut out, 0);
    out
}

/// Removes everything [`leftover_files`] finds (for tests and for `orchestrator clean`).
pub fn remove_leftovers(prefix: &str) -> usize {
    let files = leftover_files(prefix);
    let mut n = 0;
    for f in files {
        let r = if f.is_dir() {
            std::fs::remove_dir_all(&f)
        } else {
            std::fs::remove_file(&f)
        };
        if r.is_ok() {
            n += 1;
        }
    }
    n
}

type Pub<T> = Publisher<ipc::Service, T, ()>;
type Sub<T> = Subscriber<ipc::Service, T, ()>;

/// One participant's two services, from one side: `Tx` is what this side sends.
pub struct Link<Tx, Rx>
where
    Tx: Debug + WireType + Copy + 'static,
    Rx: Debug + WireType + Copy + 'static,
{
    tx_service: PortFactory<ipc::Service, Tx, ()>,
    rx_service: PortFactory<ipc::Service, Rx, ()>,
    publisher: Pub<Tx>,
    subscriber: Sub<Rx>,
    /// Wakes the peer after every send (its parker, if it is parked).
    waker: wake::Waker,
    /// The participant side's own parker (the orchestrator has one [`Parker`] for all links).
    parker: Option<Parker>,
    pub participant: String,
    /// Service name of the receiving direction (named in corruption errors).
    rx_name: String,
    /// Sequence number of the next message sent and of the next one expected.
    tx_seq: Cell<u64>,
    rx_seq: Cell<u64>,
}

impl<Tx, Rx> Debug for Link<Tx, Rx>
where
    Tx: Debug + WireType + Copy + 'static,
    Rx: Debug + WireType + Copy + 'static,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Link({})", self.participant)
    }
}

fn open_service<T: Debug + ZeroCopySend + Copy + 'static>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<PortFactory<ipc::Service, T, ()>, TransportError> {
    let sn: ServiceName = name
        .try_into()
        .map_err(|e| TransportError::Name(name.into(), format!("{e:?}")))?;
    node.service_builder(&sn)
        .publish_subscribe::<T>()
        .max_publishers(1)
        .max_subscribers(1)
        .history_size(0)
        .subscriber_max_buffer_size(4)
        .open_or_create()
        .map_err(|e| ipc_err("service open", name, e))
}

impl<Tx, Rx> Link<Tx, Rx>
where
    Tx: Debug + WireType + Copy + 'static,
    Rx: Debug + WireType + Copy + 'static,
{
    /// `tx_dir`: the direction this side sends in (the orchestrator sends commands).
    pub fn open(
        node: &Node<ipc::Service>,
        ipc: &Ipc,
        participant: &str,
        tx_dir: Direction,
    ) -> Result<Self, TransportError> {
        let rx_dir = match tx_dir {
            Direction::Command => Direction::Reply,
            Direction::Reply => Direction::Command,
        };
        let tx_name = service_name(&ipc.run_id, participant, tx_dir);
        let rx_name = service_name(&ipc.run_id, participant, rx_dir);
        let tx_service = open_service::<Tx>(node, &tx_name)?;
        let rx_service = open_service::<Rx>(node, &rx_name)?;
        let publisher = tx_service
            .publisher_builder()
            .create()
            .map_err(|e| ipc_err("publisher creation", &tx_name, e))?;
        let subscriber = rx_service
            .subscriber_builder()
            .create()
            .map_err(|e| ipc_err("subscriber creation", &rx_name, e))?;
        // The orchestrator wakes the participant's waiter; participants wake the orchestrator's.
        let (peer_wake, parker) = match tx_dir {
            Direction::Command => (wake_name(&ipc.run_id, participant), None),
            Direction::Reply => (
                wake_name(&ipc.run_id, ORCHESTRATOR),
                Some(Parker::open(ipc, participant)?),
            ),
        };
        let waker = wake::Waker::open(&ipc.prefix, &peer_wake)?;
        Ok(Self {
            tx_service,
            rx_service,
            publisher,
            subscriber,
            waker,
            parker,
            participant: participant.to_string(),
            rx_name,
            tx_seq: Cell::new(0),
            rx_seq: Cell::new(0),
        })
    }

    /// True once the peer's subscriber and publisher exist.
    pub fn peer_connected(&self) -> bool {
        self.tx_service.dynamic_config().number_of_subscribers() >= 1
            && self.rx_service.dynamic_config().number_of_publishers() >= 1
    }

    /// True when a node that opened one of this link's services is dead: its process ended
    /// without removing its resources (a crash or SIGKILL). iceoryx2's dead-node detection; it
    /// supervises a peer that is not our child process (an external participant).
    pub fn peer_node_dead(&self) -> bool {
        fn any_dead<T: Debug + ZeroCopySend + Copy + 'static>(
            svc: &PortFactory<ipc::Service, T, ()>,
        ) -> bool {
            let mut dead = false;
            let _ = svc.nodes(|state| {
                if let NodeState::Dead(_) = state {
                    dead = true;
                    return CallbackProgression::Stop;
                }
                CallbackProgression::Continue
            });
            dead
        }
        any_dead(&self.rx_service) || any_dead(&self.tx_service)
    }

    /// Sends one message (a copy into shared memory; the receiver reads it in place), sealed
    /// with this link's next sequence number and its checksum.
    pub fn send(&self, mut msg: Tx) -> Result<(), TransportError> {
        if integrity() {
            msg.seal(self.tx_seq.get());
            self.tx_seq.set(self.tx_seq.get() + 1);
        }
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| ipc_err("loan", &self.participant, e))?;
        sample
            .write_payload(msg)
            .send()
            .map_err(|e| ipc_err("send", &self.participant, e))?;
        self.waker.wake();
        Ok(())
    }

    /// The next received message, if any, copied out of shared memory and checked: its
    /// checksum, and its sequence number is the next expected one ([`TransportError::Corrupt`]).
    pub fn try_recv(&self) -> Result<Option<Rx>, TransportError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => {
                let m = *s.payload();
                if !integrity() {
                    return Ok(Some(m));
                }
                let corrupt = |detail: String| TransportError::Corrupt {
                    channel: self.rx_name.clone(),
                    step: m.step_index(),
                    detail,
                };
                if !m.intact() {
                    return Err(corrupt(format!(
                        "checksum mismatch in message {}",
                        self.rx_seq.get()
                    )));
                }
                if m.seq() != self.rx_seq.get() {
                    return Err(corrupt(format!(
                        "sequence number {} where {} was expected (a message lost, repeated or injected)",
                        m.seq(),
                        self.rx_seq.get()
                    )));
                }
                self.rx_seq.set(self.rx_seq.get() + 1);
                Ok(Some(m))
            }
            Ok(None) => Ok(None),
            Err(e) => Err(ipc_err("receive", &self.participant, e)),
        }
    }
}

/// Environment variable that turns the per-message sequence number and checksum off in every
/// process of a run (`YAWDAMP_NO_INTEGRITY=1`, inherited by the participants): for measuring
/// their cost only (docs/reliability.md, "Shared memory and trust").
pub const NO_INTEGRITY_ENV: &str = "YAWDAMP_NO_INTEGRITY";

/// True unless [`NO_INTEGRITY_ENV`] is `1` (read once per process).
pub fn integrity() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var(NO_INTEGRITY_ENV).as_deref() != Ok("1"))
}

/// Name of the orchestrator's wake event in [`wake_name`].
pub const ORCHESTRATOR: &str = "orchestrator";

/// Name of the wake event of `name`, `yawdamp/<run-id>/<name>/wake` ([`wake`]): woken after
/// every message sent to `name`.
pub fn wake_name(run_id: &str, name: &str) -> String {
    format!("yawdamp/{run_id}/{name}/wake")
}

/// Where a process blocks when nothing arrived during the spin phase: its own futex wait
/// ([`wake::Waiter`]), which every peer wakes after it sends. A wake sent before the wait began
/// is not lost; a peer that does not wake (an external process that only publishes) is still
/// seen, one park timeout later.
pub struct Parker {
    waiter: wake::Waiter,
}

impl Debug for Parker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Parker")
    }
}

impl Parker {
    /// The waiter of `name` (`ORCHESTRATOR` for the orchestrator) in this run.
    pub fn open(ipc: &Ipc, name: &str) -> Result<Self, TransportError> {
        Ok(Self {
            waiter: wake::Waiter::open(&ipc.prefix, &wake_name(&ipc.run_id, name))?,
        })
    }

    /// First call after a poll found nothing: arms and returns (poll once more); the next call
    /// blocks until a peer wakes it or `timeout`.
    pub fn park(&self, timeout: Duration) {
        self.waiter.park(timeout);
    }

    /// Call when a poll found something: ends an armed wait.
    pub fn disarm(&self) {
        self.waiter.disarm();
    }
}

/// The wait strategy: up to `spins` polls separated by `yield_now`, for at most `spin_for`,
/// then sleeps doubling from `min_sleep` to `max_sleep` (or parks, [`Self::snooze_on`]).
#[derive(Debug, Clone)]
pub struct Backoff {
    pub spins: u32,
    /// Wall-time bound of the spin phase (a yield costs 0.1 µs on an idle core and a context
    /// switch on a busy one, so a count alone does not bound the time a waiter takes from peers).
    pub spin_for: Duration,
    pub min_sleep: Duration,
    pub max_sleep: Duration,
    n: u32,
    sleep: Duration,
    spin_start: Option<Instant>,
}

/// `YAWDAMP_<name>` as `count` or `count/µs` (spins and spin time bound), for tuning runs.
fn env_spins(name: &str) -> Option<(u32, Duration)> {
    let v = std::env::var(format!("YAWDAMP_{name}")).ok()?;
    let mut it = v.split('/');
    let n = it.next()?.trim().parse().ok()?;
    let us = it
        .next()
        .and_then(|u| u.trim().parse().ok())
        .unwrap_or(1_000_000u64);
    Some((n, Duration::from_micros(us)))
}

impl Default for Backoff {
    /// The orchestrator's: 200 yield-polls (≈ 20–60 µs on this machine when the other core is
    /// busy), then park on the wake segment (or, without one, sleep from 20 µs doubling to 10 ms).
    fn default() -> Self {
        let (n, t) = env_spins("SPINS").unwrap_or((200, Duration::from_secs(1)));
        Self::new(n, Duration::from_micros(20), Duration::from_millis(10)).spin_for(t)
    }
}

impl Backoff {
    pub fn new(spins: u32, min_sleep: Duration, max_sleep: Duration) -> Self {
        Self {
            spins,
            spin_for: Duration::from_secs(1),
            min_sleep,
            max_sleep,
            n: 0,
            sleep: min_sleep,
            spin_start: None,
        }
    }

    /// Bounds the spin phase to `t` of wall time.
    pub fn spin_for(mut self, t: Duration) -> Self {
        self.spin_for = t;
        self
    }

    /// A participant's: like [`Default::default`] unless tuned.
    pub fn participant() -> Self {
        let (n, t) = env_spins("PARTICIPANT_SPINS").unwrap_or((200, Duration::from_secs(1)));
        Self::new(n, Duration::from_micros(20), Duration::from_millis(10)).spin_for(t)
    }

    fn spinning(&mut self) -> bool {
        if self.n >= self.spins {
            return false;
        }
        let now = Instant::now();
        let start = *self.spin_start.get_or_insert(now);
        if now.duration_since(start) >= self.spin_for {
            self.n = self.spins;
            return false;
        }
        true
    }

    /// Waits a little; call it each time a poll found nothing.
    pub fn snooze(&mut self) {
        if self.spinning() {
            std::thread::yield_now();
        } else {
            std::thread::sleep(self.sleep);
            self.sleep = (self.sleep * 2).min(self.max_sleep);
        }
        self.n = self.n.saturating_add(1);
    }

    /// Like [`Self::snooze`], but after the spin phase it blocks on `parker` (woken by the peer's
    /// notification) instead of sleeping.
    pub fn snooze_on(&mut self, parker: Option<&Parker>) {
        match parker {
            Some(p) if !self.spinning() => {
                p.park(self.max_sleep);
                self.n = self.n.saturating_add(1);
            }
            _ => self.snooze(),
        }
    }

    /// True once the spin phase is over (the caller may do slower checks then).
    pub fn is_sleeping(&self) -> bool {
        self.n >= self.spins
    }

    pub fn reset(&mut self) {
        self.n = 0;
        self.sleep = self.min_sleep;
        self.spin_start = None;
    }
}

/// How a participant binary serves its link.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Exit when no command came for this long (the orchestrator hung or forgot us).
    pub idle_timeout: Duration,
    pub backoff: Backoff,
    /// Set by the process's SIGTERM/SIGINT handler: the loop returns (and the node is dropped
    /// cleanly) instead of the process dying with its iceoryx2 files half written.
    pub terminate: std::sync::Arc<std::sync::atomic::AtomicBool>,
    /// The orchestrator's pid, taken when the options are made: build them first thing in `main`,
    /// so that an orchestrator that dies while the model is still being built is noticed too.
    pub parent_pid: u32,
}

/// Environment variable in which the orchestrator hands every process it spawns its own pid.
pub const ORCHESTRATOR_PID_ENV: &str = "YAWDAMP_ORCHESTRATOR_PID";

/// The orchestrator's pid as a participant should watch it: the one the orchestrator put in
/// [`ORCHESTRATOR_PID_ENV`], else the parent's. Reading the parent alone is not enough: an
/// orchestrator killed between `fork` and the participant's `main` has already reparented it, and
/// the participant would watch its new parent forever (a flaky leftover process).
pub fn orchestrator_pid() -> u32 {
    std::env::var(ORCHESTRATOR_PID_ENV)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(std::os::unix::process::parent_id)
}

impl Default for ServeOptions {
    fn default() -> Self {
        Self {
            idle_timeout: Duration::from_secs(600),
            backoff: Backoff::participant(),
            terminate: Default::default(),
            parent_pid: orchestrator_pid(),
        }
    }
}

/// Serves a participant: every received command goes to `handler`, whose reply is sent back;
/// the loop ends after the reply for which `handler` returned `true` (STOP). It also ends,
/// with an error, when the parent process (the orchestrator) is gone or the link is idle too
/// long, so that a crashed orchestrator never leaves participants behind.
pub fn serve<C, R>(
    link: &Link<R, C>,
    opts: &ServeOptions,
    mut handler: impl FnMut(&C) -> (R, bool),
) -> Result<(), TransportError>
where
    C: Debug + WireType + Copy + 'static,
    R: Debug + WireType + Copy + 'static,
{
    let parent = opts.parent_pid;
    let mut backoff = opts.backoff.clone();
    let mut last = Instant::now();
    let mut polls: u32 = 0;
    loop {
        match link.try_recv()? {
            Some(cmd) => {
                if let Some(p) = link.parker.as_ref() {
                    p.disarm();
                }
                let (reply, stop) = handler(&cmd);
                link.send(reply)?;
                if stop {
                    return Ok(());
                }
                backoff.reset();
                last = Instant::now();
            }
            None => {
                if opts.terminate.load(std::sync::atomic::Ordering::Relaxed) {
                    return Err(TransportError::Terminated);
                }
                backoff.snooze_on(link.parker.as_ref());
                polls = polls.wrapping_add(1);
                if backoff.is_sleeping() || polls.is_multiple_of(1024) {
                    if std::os::unix::process::parent_id() != parent {
                        return Err(TransportError::OrchestratorGone(parent));
                    }
                    if last.elapsed() > opts.idle_timeout {
                        return Err(TransportError::Idle(opts.idle_timeout));
                    }
                }
            }
        }
    }
}

/// The sweep of a participant whose orchestrator is gone. Its siblings see the orchestrator gone
/// at about the same moment, and each one's sweep keeps the run's shared files while another's
/// node is still there (alive or being dropped): "the last one out" can then be nobody. So it
/// sweeps again, every 20 ms for at most 2 s, until nothing of the prefix is left; siblings exit
/// within milliseconds of noticing. While a node of another run is alive under the prefix (a
/// retry already running), what is left is that run's own sweeps' to remove.
fn sweep_after_siblings(ipc: &Ipc) {
    let t0 = Instant::now();
    let siblings = format!("yawdamp-{}-", ipc.run_id);
    loop {
        ipc.sweep();
        let another_run = ipc.live_nodes_named("") > ipc.live_nodes_named(&siblings);
        if leftover_files(&ipc.prefix).is_empty()
            || another_run
            || t0.elapsed() > Duration::from_secs(2)
        {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The node type of every yawdamp process.
pub type IpcNode = Node<ipc::Service>;
/// A message type the transport carries: shared-memory safe (`ZeroCopySend`) and sealed with a
/// sequence number and checksum on every send, checked on every receive ([`schemas::wire::Sealed`]).
pub trait WireType: ZeroCopySend + Sealed {}
impl<T: ZeroCopySend + Sealed> WireType for T {}

/// The whole participant side of a process: opens the run's iceoryx2 node
/// `yawdamp-<run-id>-<participant>` under `prefix`, the participant's link, and [`serve`]s it.
pub fn serve_participant<C, R>(
    run_id: &str,
    participant: &str,
    prefix: &str,
    opts: &ServeOptions,
    handler: impl FnMut(&C) -> (R, bool),
) -> Result<(), TransportError>
where
    C: Debug + WireType + Copy + 'static,
    R: Debug + WireType + Copy + 'static,
{
    let ipc = Ipc::new(run_id, prefix)?;
    let result = {
        let node = ipc.node(&node_name(run_id, participant))?;
        let link = Link::<R, C>::open(&node, &ipc, participant, Direction::Reply)?;
        serve(&link, opts, handler)
    };
    // An orchestrator that died did not sweep the run's files after it: every participant
    // sweeps after its own node is gone, so the last one out finds no node alive and removes
    // the rest (iceoryx2's own cleanup on node drop is off, see `Ipc::new`).
    if matches!(
        result,
        Err(TransportError::OrchestratorGone(_) | TransportError::Idle(_))
    ) {
        sweep_after_siblings(&ipc);
    }
    result
}
