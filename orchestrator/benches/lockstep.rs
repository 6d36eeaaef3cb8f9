//! Benchmarks of the coupled run (run with `cargo build --release && cargo bench -p orchestrator --bench lockstep`;
//! `-- floor|null|fsd|mcap|testbogie|scaling|spread|ideal|local` runs those parts only). Documented in `BENCHMARKS.md`.
//!
//! 1. **floor**: a raw iceoryx2 publish/receive round trip between this process and one echo
//!    child (this bench binary re-executed with `--echo`), over `transport::Link` with the same
//!    wait strategy and wake segments as the real run: the cost of one exchange and nothing else.
//! 2. **null**: per-step exchange time with all five participants as processes and (almost) no
//!    model work: the bench rig and four linear dashpots. p50 / p99 / mean of the step wall time,
//!    and the same in-process (the cost of the loop without transport).
//! 3. **fsd**: the coupled straight-track FSD scenario (`scenarios/straight_low_conicity.toml`),
//!    multi-process vs in-process wall time, their ratio and the real-time factor.
//! 4. **mcap**: the MCAP logger's cost per step (the FSD scenario in-process with and without it).
//! 5. **testbogie**: wall-time ratio of the test bogie with four C800 dampers.
//! 6. **scaling**: lockstep steps with N = 1, 2, 4, 8, 16 participant processes (echo children
//!    of this binary, replying at once or after one FSD damper step each), p50 / p99 per step and
//!    the growth per added participant; then the same with two CPU hogs running (child busy
//!    loops started and killed by the bench).
//!    **spread**: the idle sweep (N = 1, 2, 4, 5, 8, 16) with the processes placed as in `ideal`'s
//!    second half.
//! 7. **ideal**: the machine's floor for a lockstep of N processes: the same star (a command to
//!    each of N participant processes, wait for every reply) with no message layer at all — one
//!    shared 64-bit word per direction and participant, written and polled with `yield_now`
//!    between polls. What no transport can beat on this machine with one process per
//!    participant. Twice: placed by the scheduler, then spread (this process on the first CPU,
//!    participant `i` on CPU `(i + 1) mod cpus`).
//! 8. **local**: the CPU cost of iceoryx2 messages alone: both ends of one link in this thread
//!    (a command sent and received, a reply sent and received), ns per round.
#![allow(clippy::unwrap_used)] // a bench/example program: a failure ends it with its location
#![allow(unsafe_code)] // `ideal`: two processes' atomics in one shared mapping (see `IdealWords`)

use cosim::observers::Observer;
use cosim::observers::mcap_log::McapLogger;
use cosim::participant::placement::Placement;
use orchestrator::runner::{RunOptions, run_scenario};
use orchestrator::scenario::Scenario;
use schemas::wire::{DamperCommand, DamperReply, DamperSignals, Direction, kind};
use std::path::PathBuf;
use std::time::{Duration, Instant};
use transport::{Backoff, Ipc, Link, Parker, ServeOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn bin_dir() -> PathBuf {
    let d = root().join("target/release");
    assert!(
        d.join("damper-proc").is_file() && d.join("vehicle-proc").is_file(),
        "run `cargo build --release` first"
    );
    d
}

fn stats(mut v: Vec<u64>) -> (f64, f64, f64) {
    v.sort_unstable();
    let q = |f: f64| v[((v.len() - 1) as f64 * f) as usize] as f64 / 1e3;
    let mean = v.iter().sum::<u64>() as f64 / v.len() as f64 / 1e3;
    (q(0.5), q(0.99), mean)
}

/// The placement of the multi-process runs: `YAWDAMP_BENCH_PLACEMENT=auto` for the placed
/// figures (default `off`, as `orchestrator run`).
fn placement() -> Placement {
    match std::env::var("YAWDAMP_BENCH_PLACEMENT").as_deref() {
        Ok("auto") => Placement::Auto,
        _ => Placement::Off,
    }
}

fn run_with(
    sc: &Scenario,
    in_process: bool,
    tag: &str,
    observers: &mut [&mut dyn Observer],
) -> cosim::execution::Summary {
    let opts = RunOptions {
        placement: placement(),
        in_process,
        bin_dir: Some(bin_dir()),
        run_id: Some(format!("bench-{}-{tag}", std::process::id())),
        time_steps: true,
        ..Default::default()
    };
    run_scenario(sc, &opts, observers).expect("run")
}

fn run(sc: &Scenario, in_process: bool, tag: &str) -> cosim::execution::Summary {
    run_with(sc, in_process, tag, &mut [])
}

const ECHO: &str = "echo";

/// The echo participant `name`: replies to every command until STOP — at once (`null`), or
/// after a step of the reference FSD damper model (`fsd`, the real damper work of one position).
fn echo_main(run_id: &str, prefix: &str, name: &str, work: &str) {
    let ipc = Ipc::new(run_id, prefix).expect("ipc");
    let node = ipc.node(&format!("yawdamp-{run_id}-{name}")).expect("node");
    let link = Link::<DamperReply, DamperCommand>::open(&node, &ipc, name, Direction::Reply)
        .expect("link");
    let mut fsd = (work == "fsd").then(|| {
        damper_proc::participant::DamperHandler::new(
            &damper_proc::DamperConfig::from_name("fsd").unwrap(),
        )
        .expect("fsd")
    });
    transport::serve(&link, &ServeOptions::default(), |c| match fsd.as_mut() {
        Some(h) if c.header.kind != kind::STOP => h.handle(c),
        _ => (
            DamperReply::ok(
                c.header.kind,
                c.header.step,
                c.header.t_ns,
                0,
                name,
                DamperSignals::default(),
            ),
            c.header.kind == kind::STOP,
        ),
    })
    .expect("serve");
}

/// Two CPU hogs (busy loops in child processes of this bench) while `f` runs, killed after it.
fn with_hogs<T>(hogs: bool, f: impl FnOnce() -> T) -> T {
    let children: Vec<std::process::Child> = if hogs {
        (0..2)
            .map(|_| {
                std::process::Command::new(std::env::current_exe().expect("exe"))
                    .arg("--hog")
                    .spawn()
                    .expect("spawn hog")
            })
            .collect()
    } else {
        vec![]
    };
    let r = f();
    for mut c in children {
        let _ = c.kill();
        let _ = c.wait();
    }
    r
}

/// Lockstep steps with `n` echo participant processes doing `work` (`null` or `fsd`): each step
/// sends every participant a command, then waits for every reply, as the Jacobi schedule does.
/// p50 / p99 / mean of the step wall time, µs.
/// Placed by [`place`].
fn scaling(n: usize, work: &str, steps: usize, spread: bool) -> (f64, f64, f64) {
    let run_id = format!("bench-{}-scale{n}{work}", std::process::id());
    let prefix = transport::DEFAULT_PREFIX;
    let ipc = Ipc::new(&run_id, prefix).expect("ipc");
    let node = ipc
        .node(&format!("yawdamp-{run_id}-orchestrator"))
        .expect("node");
    let parker = Parker::open(&ipc, transport::ORCHESTRATOR).expect("parker");
    let names: Vec<String> = (0..n).map(|i| format!("echo-{i}")).collect();
    let links: Vec<Link<DamperCommand, DamperReply>> = names
        .iter()
        .map(|nm| Link::open(&node, &ipc, nm, Direction::Command).expect("link"))
        .collect();
    let mut children: Vec<std::process::Child> = names
        .iter()
        .map(|nm| {
            std::process::Command::new(std::env::current_exe().expect("exe"))
                .args(["--echo", &run_id, prefix, nm, work])
                .spawn()
                .expect("spawn echo")
        })
        .collect();
    let allowed = place(&children, spread);
    let t0 = Instant::now();
    while !links.iter().all(|l| l.peer_connected()) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "echo children did not attach"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let dt_ns = 100_000;
    let exchange = |k: u32, step: u64| -> u64 {
        let t = Instant::now();
        for l in &links {
            let mut c = DamperCommand::new(k, step, step as i64 * dt_ns, dt_ns);
            let x = 0.005 * (step as f64 * 1e-4 * std::f64::consts::TAU).sin();
            (c.stroke.stroke_start_m, c.stroke.stroke_end_m) = (x, x);
            l.send(c).expect("send");
        }
        let mut got = vec![false; links.len()];
        let mut b = Backoff::default();
        while got.iter().any(|g| !g) {
            let mut any = false;
            for (l, g) in links.iter().zip(got.iter_mut()) {
                if !*g && let Some(r) = l.try_recv().expect("recv") {
                    assert_eq!(r.header.step, step);
                    *g = true;
                    any = true;
                }
            }
            if any {
                parker.disarm();
            } else {
                b.snooze_on(Some(&parker));
            }
        }
        parker.disarm();
        t.elapsed().as_nanos() as u64
    };
    exchange(kind::INITIALIZE, 0);
    for s in 0..1000 {
        exchange(kind::STEP, s);
    }
    let v: Vec<u64> = (0..steps as u64)
        .map(|s| exchange(kind::STEP, 1000 + s))
        .collect();
    exchange(kind::STOP, u64::MAX);
    for c in &mut children {
        let _ = c.wait();
    }
    drop(links);
    drop(parker);
    drop(node);
    ipc.cleanup_dead_nodes();
    unpin(&allowed);
    stats(v)
}

/// Round trips of one command and its reply to the echo child: p50 / p99 / mean, µs.
fn floor(n: usize) -> (f64, f64, f64) {
    let run_id = format!("bench-{}-floor", std::process::id());
    let prefix = transport::DEFAULT_PREFIX;
    let ipc = Ipc::new(&run_id, prefix).expect("ipc");
    let node = ipc
        .node(&format!("yawdamp-{run_id}-orchestrator"))
        .expect("node");
    let link = Link::<DamperCommand, DamperReply>::open(&node, &ipc, ECHO, Direction::Command)
        .expect("link");
    let parker = Parker::open(&ipc, transport::ORCHESTRATOR).expect("parker");
    let mut child = std::process::Command::new(std::env::current_exe().expect("exe"))
        .args(["--echo", &run_id, prefix, ECHO, "null"])
        .spawn()
        .expect("spawn echo");
    let t0 = Instant::now();
    while !link.peer_connected() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "echo child did not attach"
        );
        std::thread::sleep(Duration::from_millis(1));
    }
    let rt = |k: u32, step: u64| -> u64 {
        let t = Instant::now();
        link.send(DamperCommand::new(k, step, 0, 1_000_000))
            .expect("send");
        let mut b = Backoff::default();
        loop {
            if let Some(r) = link.try_recv().expect("recv") {
                parker.disarm();
                assert_eq!(r.header.step, step);
                return t.elapsed().as_nanos() as u64;
            }
            b.snooze_on(Some(&parker));
        }
    };
    for s in 0..1000 {
        rt(kind::STEP, s);
    }
    let v: Vec<u64> = (0..n as u64).map(|s| rt(kind::STEP, 1000 + s)).collect();
    rt(kind::STOP, u64::MAX);
    let _ = child.wait();
    drop(link);
    drop(parker);
    drop(node);
    ipc.cleanup_dead_nodes();
    stats(v)
}

/// The CPU cost of iceoryx2 messages without a second CPU: both ends of one link in this
/// thread, each round one command sent and received and one reply sent and received, timed over
/// `n` rounds (ns per round: two messages, with the sequence numbers and checksums).
fn local(n: usize) -> f64 {
    let run_id = format!("bench-{}-local", std::process::id());
    let prefix = transport::DEFAULT_PREFIX;
    let ipc = Ipc::new(&run_id, prefix).expect("ipc");
    let node = ipc
        .node(&format!("yawdamp-{run_id}-orchestrator"))
        .expect("node");
    let peer = ipc.node(&format!("yawdamp-{run_id}-{ECHO}")).expect("node");
    let orch = Link::<DamperCommand, DamperReply>::open(&node, &ipc, ECHO, Direction::Command)
        .expect("link");
    let echo = Link::<DamperReply, DamperCommand>::open(&peer, &ipc, ECHO, Direction::Reply)
        .expect("link");
    let round = |step: u64| {
        orch.send(DamperCommand::new(kind::STEP, step, 0, 1_000_000))
            .expect("send");
        let c = echo
            .try_recv()
            .expect("recv")
            .expect("the command is there");
        echo.send(DamperReply::ok(
            c.header.kind,
            c.header.step,
            c.header.t_ns,
            0,
            ECHO,
            DamperSignals::default(),
        ))
        .expect("send");
        let r = orch.try_recv().expect("recv").expect("the reply is there");
        assert_eq!(r.header.step, step);
    };
    for s in 0..10_000 {
        round(s);
    }
    let t = Instant::now();
    for s in 0..n as u64 {
        round(10_000 + s);
    }
    let ns = t.elapsed().as_nanos() as f64 / n as f64;
    drop((orch, echo, peer, node));
    ipc.cleanup_dead_nodes();
    ns
}

/// The shared words of the `ideal` part: for each participant a command word and a reply word,
/// each on a cache line of its own, in a file under /dev/shm mapped by every process.
struct IdealWords {
    map: memmap2::MmapMut,
    path: PathBuf,
    owner: bool,
}

/// Bytes per participant: the command word's cache line and the reply word's.
const IDEAL_SLOT: usize = 128;

/// A participant's first reply: it has mapped the words (the file's name can go).
const IDEAL_READY: u64 = u64::MAX - 1;

impl IdealWords {
    fn create(path: PathBuf, n: usize) -> Self {
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(true)
            .open(&path)
            .expect("create ideal words");
        f.set_len((n * IDEAL_SLOT) as u64).unwrap();
        Self::map(f, path, true)
    }

    fn open(path: PathBuf) -> Self {
        let f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .expect("open ideal words");
        Self::map(f, path, false)
    }

    fn map(f: std::fs::File, path: PathBuf, owner: bool) -> Self {
        // SAFETY: a file this bench created for itself; its bytes are only accessed through the
        // atomics of `word` by the bench's own processes.
        let map = unsafe { memmap2::MmapMut::map_mut(&f) }.expect("map ideal words");
        Self { map, path, owner }
    }

    /// Participant `i`'s command (`reply = false`) or reply word.
    fn word(&self, i: usize, reply: bool) -> &std::sync::atomic::AtomicU64 {
        let off = i * IDEAL_SLOT + if reply { 64 } else { 0 };
        assert!(off + 8 <= self.map.len());
        // SAFETY: in bounds (checked), 8-aligned (the mapping is page-aligned, `off` a multiple
        // of 64), and an AtomicU64 is valid for every bit pattern (the file starts zeroed).
        unsafe { &*(self.map.as_ptr().add(off) as *const std::sync::atomic::AtomicU64) }
    }
}

impl Drop for IdealWords {
    /// The file, if it is still there (a participant that never started).
    fn drop(&mut self) {
        if self.owner {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// An `ideal` participant: echoes every command word into its reply word until u64::MAX (or its
/// parent is gone).
fn ideal_main(path: &str, i: usize) {
    use std::sync::atomic::Ordering::{Acquire, Release};
    let parent = std::os::unix::process::parent_id();
    let w = IdealWords::open(PathBuf::from(path));
    let (cmd, rep) = (w.word(i, false), w.word(i, true));
    rep.store(IDEAL_READY, Release);
    let mut seen = 0;
    let mut polls = 0u32;
    loop {
        let c = cmd.load(Acquire);
        if c == seen {
            std::thread::yield_now();
            polls = polls.wrapping_add(1);
            if polls.is_multiple_of(4096) && std::os::unix::process::parent_id() != parent {
                return;
            }
            continue;
        }
        if c == u64::MAX {
            return;
        }
        seen = c;
        rep.store(c, Release);
    }
}

/// Pins process `pid` (0: this one) to CPU `cpu`.
fn pin(pid: u32, cpu: usize) {
    let mut set = nix::sched::CpuSet::new();
    set.set(cpu).unwrap();
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(pid as i32), &set)
        .expect("sched_setaffinity");
}

/// With `spread`, this process on its first allowed CPU and child `i` on CPU `(i + 1) mod
/// cpus`, so that each CPU holds an equal share of the processes; otherwise nothing is pinned.
/// Returns this process's CPUs before, for [`unpin`].
fn place(children: &[std::process::Child], spread: bool) -> nix::sched::CpuSet {
    let allowed =
        nix::sched::sched_getaffinity(nix::unistd::Pid::from_raw(0)).expect("sched_getaffinity");
    if spread {
        let cpus: Vec<usize> = (0..nix::sched::CpuSet::count())
            .filter(|&c| allowed.is_set(c).unwrap_or(false))
            .collect();
        pin(0, cpus[0]);
        for (i, c) in children.iter().enumerate() {
            pin(c.id(), cpus[(i + 1) % cpus.len()]);
        }
    }
    allowed
}

/// Gives this process back the CPUs [`place`] returned.
fn unpin(allowed: &nix::sched::CpuSet) {
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(0), allowed)
        .expect("sched_setaffinity");
}

/// The `ideal` star with `n` participant processes: p50 / p99 / mean per step, µs; placed by
/// [`place`].
fn ideal(n: usize, steps: usize, spread: bool) -> (f64, f64, f64) {
    use std::sync::atomic::Ordering::{Acquire, Release};
    let path =
        PathBuf::from("/dev/shm").join(format!("yawdamp-bench-ideal-{}-{n}", std::process::id()));
    let w = IdealWords::create(path.clone(), n);
    let mut children: Vec<std::process::Child> = (0..n)
        .map(|i| {
            std::process::Command::new(std::env::current_exe().expect("exe"))
                .args(["--ideal", path.to_str().unwrap(), &i.to_string()])
                .spawn()
                .expect("spawn ideal")
        })
        .collect();
    let allowed = place(&children, spread);
    // Once every participant has mapped the words, the file's name goes: nothing is left in
    // /dev/shm even when this bench is killed.
    let t0 = Instant::now();
    while (0..n).any(|i| w.word(i, true).load(Acquire) != IDEAL_READY) {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "ideal participants did not start"
        );
        std::thread::yield_now();
    }
    std::fs::remove_file(&path).expect("remove the ideal words' file");
    let exchange = |k: u64| -> u64 {
        let t = Instant::now();
        for i in 0..n {
            w.word(i, false).store(k, Release);
        }
        for i in 0..n {
            while w.word(i, true).load(Acquire) != k {
                std::thread::yield_now();
            }
        }
        t.elapsed().as_nanos() as u64
    };
    for k in 1..=1000 {
        exchange(k);
    }
    let v: Vec<u64> = (0..steps as u64).map(|s| exchange(1001 + s)).collect();
    for i in 0..n {
        w.word(i, false).store(u64::MAX, Release);
    }
    for c in &mut children {
        let _ = c.wait();
    }
    unpin(&allowed);
    stats(v)
}

/// Runs `step` for each participant count of `ns` and prints its p50 / p99 / mean per step
/// after `label(n)`, with the p50's growth per participant added since the first count.
fn sweep(
    ns: &[usize],
    label: impl Fn(usize) -> String,
    digits: usize,
    mut step: impl FnMut(usize) -> (f64, f64, f64),
) {
    let mut base = None;
    for &n in ns {
        let (p50, p99, mean) = step(n);
        let (n0, b) = *base.get_or_insert((n, p50));
        let growth = if n > n0 {
            (p50 - b) / (n - n0) as f64
        } else {
            0.0
        };
        println!(
            "{}: step p50 {p50:.digits$} us, p99 {p99:.digits$} us, mean {mean:.digits$} us; p50 growth per added participant {growth:.2} us",
            label(n)
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--ideal") {
        ideal_main(
            &args[i + 1],
            args[i + 2].parse().expect("participant index"),
        );
        return;
    }
    if args.iter().any(|a| a == "--list") {
        println!("lockstep: bench");
        return;
    }
    if let Some(i) = args.iter().position(|a| a == "--echo") {
        echo_main(&args[i + 1], &args[i + 2], &args[i + 3], &args[i + 4]);
        return;
    }
    if args.iter().any(|a| a == "--hog") {
        // A CPU hog for the "under load" figures: spins until the bench kills it (at most 10 min).
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(600) {
            std::hint::black_box(0u64.wrapping_add(1));
        }
        return;
    }
    let only: Vec<&str> = args[1..]
        .iter()
        .map(String::as_str)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let want = |p: &str| only.is_empty() || only.contains(&p);
    let cpus = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(0);
    println!(
        "placement of the multi-process runs: {:?} (YAWDAMP_BENCH_PLACEMENT)",
        placement()
    );
    println!(
        "machine: {cpus} cores; {}",
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|s| s
                .lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.to_string()))
            .unwrap_or_default()
    );
    if want("floor") {
        let (p50, p99, mean) = floor(20_000);
        println!(
            "       floor: raw iceoryx2 round trip (Link send + receive + futex wake, 2 processes, default Backoff): p50 {p50:.1} us, p99 {p99:.1} us, mean {mean:.1} us (20000 round trips)"
        );
    }
    if want("null") {
        let null = Scenario::parse(
            "[run]\nname = \"null\"\nduration_s = 20.0\nstep_s = 0.001\n[vehicle]\nmodel = \"bench-rig\"\n[dampers.all]\nmodel = \"linear\"\ndamping_ns_per_m = 1e5\n",
            "bench",
        )
        .unwrap();
        for alg in [schemas::Algorithm::Jacobi, schemas::Algorithm::GaussSeidel] {
            let mut sc = null.clone();
            sc.run.algorithm = alg;
            let m = run(&sc, false, "null-mp");
            let (p50, p99, mean) = stats(m.step_wall_ns.clone());
            let i = run(&sc, true, "null-ip");
            let (ip50, ip99, imean) = stats(i.step_wall_ns.clone());
            println!(
                "{:>12}: lockstep step, 5 participant processes, no model work: p50 {p50:.1} us, p99 {p99:.1} us, mean {mean:.1} us ({} steps); in-process p50 {ip50:.2} us, p99 {ip99:.2} us, mean {imean:.2} us",
                alg.name(),
                m.completed_steps
            );
        }
    }
    if want("local") {
        for _ in 0..3 {
            println!(
                "       local: iceoryx2 command + reply, both ends in one thread (no second CPU): {:.0} ns per round (two messages), 200 000 rounds",
                local(200_000)
            );
        }
    }
    if want("ideal") {
        for spread in [false, true] {
            let placed = if spread {
                "spread over the CPUs"
            } else {
                "placed by the scheduler"
            };
            sweep(
                &[1, 2, 4, 5, 8, 16],
                |n| {
                    format!(
                        "       ideal: {n:>2} participant processes, shared words + yield, no message layer, {placed}"
                    )
                },
                2,
                |n| ideal(n, 20_000, spread),
            );
        }
    }
    if want("scaling") {
        for hogs in [false, true] {
            let with = if hogs { " + 2 CPU hogs" } else { "" };
            for work in ["null", "fsd"] {
                sweep(
                    &[1, 2, 4, 8, 16],
                    |n| format!("     scaling: {n:>2} {work:<4} participant processes{with}"),
                    1,
                    |n| with_hogs(hogs, || scaling(n, work, 20_000, false)),
                );
            }
        }
    }
    if want("spread") {
        for work in ["null", "fsd"] {
            sweep(
                &[1, 2, 4, 5, 8, 16],
                |n| {
                    format!(
                        "      spread: {n:>2} {work:<4} participant processes spread over the CPUs"
                    )
                },
                1,
                |n| scaling(n, work, 20_000, true),
            );
        }
    }
    let fsd_path = root().join("scenarios/straight_low_conicity.toml");
    if want("fsd") {
        let sc = Scenario::load(&fsd_path).expect("scenario");
        let sim_s = sc.run.duration_s;
        let i = run(&sc, true, "fsd-ip");
        let m = run(&sc, false, "fsd-mp");
        let (p50, p99, _) = stats(m.step_wall_ns.clone());
        let (ip50, ip99, _) = stats(i.step_wall_ns.clone());
        println!(
            "         fsd: straight_low_conicity ({sim_s} s simulated, {} steps, {}): multi-process {:.3} s wall ({:.1}x real time, step p50 {p50:.1} us p99 {p99:.1} us), in-process {:.3} s wall ({:.1}x real time, step p50 {ip50:.1} us p99 {ip99:.1} us): ratio {:.2}",
            m.completed_steps,
            sc.run.algorithm.name(),
            m.wall_s,
            sim_s / m.wall_s,
            i.wall_s,
            sim_s / i.wall_s,
            m.wall_s / i.wall_s
        );
    }
    if want("mcap") {
        let sc = Scenario::load(&fsd_path).expect("scenario");
        let without = run(&sc, true, "mcap-off");
        let path = std::env::temp_dir().join(format!("yawdamp-bench-{}.mcap", std::process::id()));
        let mut log = McapLogger::create(&path).expect("mcap");
        let with = run_with(&sc, true, "mcap-on", &mut [&mut log]);
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        let _ = std::fs::remove_file(&path);
        let steps = with.completed_steps as f64;
        let (p50_off, _, mean_off) = stats(without.step_wall_ns.clone());
        let (p50_on, _, mean_on) = stats(with.step_wall_ns.clone());
        println!(
            "        mcap: FSD scenario in-process, {} steps: without logger {:.3} s, with {:.3} s wall (incl. writer join): {:.2} us per step total; on the step path (observer.step inside the timed step): mean {:.2} us, p50 {:.2} us per step; file {:.1} MB",
            with.completed_steps,
            without.wall_s,
            with.wall_s,
            (with.wall_s - without.wall_s) / steps * 1e6,
            mean_on - mean_off,
            p50_on - p50_off,
            size as f64 / 1e6
        );
    }
    if want("testbogie") {
        let coupled = Scenario::parse(
            "[run]\nname = \"coupled\"\nduration_s = 20.0\nstep_s = 0.001\n[vehicle]\nmodel = \"test-bogie\"\n[dampers.all]\nmodel = \"c800\"\n",
            "bench",
        )
        .unwrap();
        let m = run(&coupled, false, "tb-mp");
        let i = run(&coupled, true, "tb-ip");
        println!(
            "   testbogie: test bogie + 4 x C800, 20 s simulated at 1 ms: multi-process {:.3} s, in-process {:.3} s wall: ratio {:.1}",
            m.wall_s,
            i.wall_s,
            m.wall_s / i.wall_s
        );
    }
}
