//! A process SIGKILLed while it creates its iceoryx2 node (before step 0) left
//! `node_monitor` / `_context` / `_owner_lock` / `service_tag` / `node.details` files (and
//! half-written `*.service` files) that iceoryx2's own dead-node cleanup never sees, so
//! `orchestrator clean` removed nothing and still said it succeeded. Validated against the file
//! system itself: after `clean`, no file of the prefix exists (counted independently of the
//! code under test with `transport::leftover_files`, a plain prefix walk), and `clean` names
//! exactly the files that were there.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tests::{TestRun, bin_dir, kill, output_within};

/// A damper participant started alone (no orchestrator): it builds its model, creates its node
/// and services, then waits for commands.
fn damper(run_id: &str, prefix: &str) -> Child {
    Command::new(bin_dir().join("damper-proc"))
        .args([
            "--run-id",
            run_id,
            "--position",
            "front-left",
            "--iox-prefix",
            prefix,
            "--config-json",
            r#"{"model":"c800"}"#,
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn damper-proc")
}

fn files(prefix: &str) -> BTreeSet<PathBuf> {
    transport::leftover_files(prefix).into_iter().collect()
}

/// `orchestrator clean --iox-prefix P`: exit status and stdout.
fn clean(run: &TestRun, prefix: &str) -> (Option<i32>, String) {
    let o = output_within(
        run.tool(&["clean", "--iox-prefix", prefix]),
        Duration::from_secs(20),
    );
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
    )
}

/// Waits until the participant's node is alive (its monitor complete) and its services exist.
fn wait_alive(prefix: &str, run_id: &str) {
    let ipc = transport::Ipc::new("probe", prefix).unwrap();
    let t0 = Instant::now();
    while ipc.live_nodes_named(run_id) == 0
        || !files(prefix)
            .iter()
            .any(|p| p.to_string_lossy().ends_with(".service"))
    {
        assert!(
            t0.elapsed() < tests::patience(Duration::from_secs(10)),
            "participant of {run_id} never came up"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // The link is opened a little after the first service file appears.
    std::thread::sleep(Duration::from_millis(200));
}

/// SIGKILL at 20 delays over the participant's first 600 ms (dense over the first 40 ms, when it
/// creates its node and services on this machine; on a loaded one this is the 160–555 ms of the
/// issue). For every trial: `clean` exits 0, lists every file that was there by name with the
/// right count (or says "nothing to remove"), and afterwards no file of the prefix is left, the
/// node counter `*.global_mgmt` included; a second `clean` has nothing to remove.
#[test]
fn a_participant_sigkilled_during_start_up_leaves_nothing_after_clean() {
    let delays_ms = [
        0u64, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 18, 22, 26, 30, 40, 60, 120, 300, 600,
    ];
    let mut left_before = 0;
    for d in delays_ms {
        let run = TestRun::new("skill");
        let mut child = damper(&run.run_id, &run.prefix);
        std::thread::sleep(Duration::from_millis(d));
        kill(child.id(), libc::SIGKILL);
        let _ = child.wait();
        let before = files(&run.prefix);
        let (code, out) = clean(&run, &run.prefix);
        assert_eq!(code, Some(0), "delay {d} ms: {out}");
        if before.is_empty() {
            assert!(out.contains("nothing to remove"), "delay {d} ms: {out}");
        } else {
            left_before += 1;
            let n = before.len();
            assert!(
                out.contains(&format!("removed {n} file(s) under prefix {}", run.prefix)),
                "delay {d} ms, before {before:?}: {out}"
            );
            for p in &before {
                assert!(
                    out.contains(&p.display().to_string()),
                    "delay {d} ms: {} not reported: {out}",
                    p.display()
                );
            }
        }
        let after = files(&run.prefix);
        assert!(
            after.is_empty(),
            "delay {d} ms: left after clean: {after:?} (clean said: {out})"
        );
        let (code, again) = clean(&run, &run.prefix);
        assert_eq!(code, Some(0));
        assert!(
            again.contains("nothing to remove"),
            "delay {d} ms, second clean: {again}"
        );
        println!(
            "| SIGKILL of a damper {d} ms after spawn | files before clean: {} | after: 0 |",
            before.len()
        );
    }
    println!(
        "{left_before} of {} trials had files to remove",
        delays_ms.len()
    );
}

/// `clean` must not touch a live run, of its own prefix or of another: a live participant's files
/// (snapshot once it is up) all survive a `clean` of its prefix that also removes a killed
/// participant's files, and a live participant under another prefix keeps every file; after the
/// live one is killed, `clean` leaves nothing.
#[test]
fn clean_keeps_the_files_of_live_participants_of_the_same_and_other_prefixes() {
    let run = TestRun::new("live");
    let other = TestRun::new("other");
    let mut live = damper(&run.run_id, &run.prefix);
    let mut live_other = damper(&other.run_id, &other.prefix);
    wait_alive(&run.prefix, &run.run_id);
    wait_alive(&other.prefix, &other.run_id);
    let live_files = files(&run.prefix);
    let other_files = files(&other.prefix);
    // A second participant of the same prefix, killed while starting.
    let dead_id = format!("{}-dead", run.run_id);
    let mut dead = damper(&dead_id, &run.prefix);
    std::thread::sleep(Duration::from_millis(15));
    kill(dead.id(), libc::SIGKILL);
    let _ = dead.wait();
    let (code, out) = clean(&run, &run.prefix);
    assert_eq!(code, Some(0), "{out}");
    let now = files(&run.prefix);
    for p in &live_files {
        assert!(
            now.contains(p),
            "clean removed {} of the live participant: {out}",
            p.display()
        );
    }
    assert_eq!(
        files(&other.prefix),
        other_files,
        "clean of {} touched prefix {}",
        run.prefix,
        other.prefix
    );
    assert_eq!(
        transport::Ipc::new("probe", &run.prefix)
            .unwrap()
            .live_nodes_named(&run.run_id),
        1
    );
    assert!(
        live.try_wait().unwrap().is_none() && live_other.try_wait().unwrap().is_none(),
        "a live participant died"
    );
    // The dead participant's node files are gone even while the live one runs.
    for p in &now {
        assert!(!p.to_string_lossy().contains(&dead_id), "{}", p.display());
    }
    kill(live.id(), libc::SIGKILL);
    let _ = live.wait();
    let (code, out) = clean(&run, &run.prefix);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        files(&run.prefix).is_empty(),
        "left: {:?}; clean said {out}",
        files(&run.prefix)
    );
    assert_eq!(files(&other.prefix), other_files);
    kill(live_other.id(), libc::SIGKILL);
    let _ = live_other.wait();
    let (code, _) = clean(&other, &other.prefix);
    assert_eq!(code, Some(0));
    assert!(files(&other.prefix).is_empty());
}

/// The next run under the prefix removes what a start-up kill left, and leaves nothing itself
/// (not even the node counter `*.global_mgmt`, which used to stay in /dev/shm forever).
#[test]
fn the_next_run_removes_start_up_leftovers_and_leaves_no_file() {
    let run = TestRun::new("next");
    let mut child = damper(&format!("{}-k", run.run_id), &run.prefix);
    std::thread::sleep(Duration::from_millis(12));
    kill(child.id(), libc::SIGKILL);
    let _ = child.wait();
    let before = files(&run.prefix);
    let sc = run.scenario("s.toml", "[run]\nname = \"next\"\nduration_s = 0.05\nstep_s = 0.001\n[vehicle]\nmodel = \"test-bogie\"\n[dampers.all]\nmodel = \"c800\"\n");
    let out = run.path("run.mcap");
    let o = output_within(
        run.orchestrator(&["run", sc.to_str().unwrap(), "--out", out.to_str().unwrap()]),
        Duration::from_secs(30),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let after = files(&run.prefix);
    assert!(
        after.is_empty(),
        "files before the run: {before:?}; after: {after:?}"
    );
    println!(
        "{} file(s) of the killed participant before the run, 0 after",
        before.len()
    );
}

/// A short multi-process run of the test bogie.
const SHORT: &str = "[run]\nname = \"short\"\nduration_s = 0.2\nstep_s = 0.001\n[vehicle]\nmodel = \"test-bogie\"\n[dampers.all]\nmodel = \"c800\"\n";

/// Waits (up to 10 s) until no process of the run is left: a participant whose orchestrator was
/// killed notices within its idle poll and sweeps before it exits.
fn wait_no_process(run: &TestRun) {
    assert!(
        run.wait_no_process(Duration::from_secs(10)),
        "processes left: {:?}",
        run.processes()
    );
}

/// The orchestrator SIGKILLed at each point of its start-up and at its finalisation
/// (`--inject-kill`, a hidden test hook that raises SIGKILL there). On 8d33ade a kill at the final
/// rename of the log (`strace -e inject=rename:signal=SIGKILL`, the issue's reproduction) left all
/// 66 of the run's shared-memory files, a kill during start-up 2–7. Now the run releases its node
/// and sweeps as soon as its participants have ended, before its outputs are finalised, and
/// participants of a killed orchestrator sweep when they notice: once the run's processes are gone,
/// no file of the prefix is left (the node counter `*.global_mgmt` included), nor the run's own
/// directory. At `node` (the orchestrator's node made, no participant spawned) no process remains
/// that could remove the orchestrator's own node files: `clean` (or the next run of the prefix)
/// removes them, and nothing else is there.
#[test]
fn an_orchestrator_killed_in_start_up_or_finalisation_leaves_no_shared_memory() {
    for point in ["vehicle", "spawned", "finalise", "node"] {
        let run = TestRun::new(&format!("ok{point}"));
        let sc = run.scenario("s.toml", SHORT);
        let out = run.path("run.mcap");
        let o = output_within(
            run.orchestrator(&[
                "run",
                sc.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--inject-kill",
                point,
            ]),
            Duration::from_secs(30),
        );
        use std::os::unix::process::ExitStatusExt;
        assert_eq!(
            o.status.signal(),
            Some(libc::SIGKILL),
            "{point}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        wait_no_process(&run);
        // The run's own directory (FMUs are unpacked there): removed by the last participant out
        // (at `node` it was not made yet).
        let run_dir = std::env::temp_dir().join(format!("yawdamp-run-{}", run.run_id));
        assert!(!run_dir.exists(), "{point}: {} left", run_dir.display());
        let left = files(&run.prefix);
        if point == "node" {
            let (code, said) = clean(&run, &run.prefix);
            assert_eq!(code, Some(0), "{said}");
            assert!(
                files(&run.prefix).is_empty(),
                "node: left after clean: {:?}",
                files(&run.prefix)
            );
            println!(
                "| kill at {point} | {} file(s) of the orchestrator's node, removed by clean |",
                left.len()
            );
        } else {
            assert!(left.is_empty(), "{point}: left behind {left:?}");
            println!("| kill at {point} | 0 files |");
        }
        if point == "finalise" {
            assert!(
                std::path::PathBuf::from(format!("{}.partial", out.display())).is_file(),
                "the log was being finalised: its .partial stays for `recover`"
            );
        }
    }
}

/// A run that ends while another run of the same prefix is alive leaves none of
/// its files: the prefix holds exactly the live run's files before and after. On 8d33ade the
/// finished run's 6 `*.wake` files stayed for as long as the other run lived (the sweep keeps a
/// prefix's files while any of its nodes is alive; the wake files are now removed by their
/// waiters and, for a participant that could not, by the orchestrator at the run's end).
#[test]
fn a_run_that_ends_beside_a_live_run_of_its_prefix_leaves_none_of_its_files() {
    let run = TestRun::new("beside");
    let long = run.scenario(
        "long.toml",
        &SHORT.replace("duration_s = 0.2", "duration_s = 600.0"),
    );
    let sc = run.scenario("s.toml", SHORT);
    let live = run
        .orchestrator(&[
            "run",
            long.to_str().unwrap(),
            "--out",
            run.path("live.mcap").to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    tests::wait_for_participant(&run, "rear-right", Duration::from_secs(20))
        .expect("the live run's rear-right damper");
    // Its files are all there once its first steps are logged.
    let partial = run.path("live.mcap.partial");
    let t0 = Instant::now();
    while std::fs::metadata(&partial).map_or(0, |m| m.len()) < 16 * 1024 {
        assert!(
            t0.elapsed() < tests::patience(Duration::from_secs(60)),
            "the live run did not start"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let before = files(&run.prefix);
    let other_id = format!("{}-b", run.run_id);
    let o = output_within(
        {
            let mut c = run.tool(&[
                "run",
                sc.to_str().unwrap(),
                "--out",
                run.path("short.mcap").to_str().unwrap(),
                "--run-id",
                &other_id,
                "--iox-prefix",
                &run.prefix,
            ]);
            c.stdout(Stdio::null());
            c
        },
        Duration::from_secs(30),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let after = files(&run.prefix);
    let added: Vec<_> = after.difference(&before).collect();
    let gone: Vec<_> = before.difference(&after).collect();
    assert!(
        added.is_empty() && gone.is_empty(),
        "left by the finished run: {added:?}; the live run's files removed: {gone:?}"
    );
    kill(live.id(), libc::SIGINT);
    let o = tests::wait_output(live, Duration::from_secs(30));
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    run.assert_clean();
    assert!(files(&run.prefix).is_empty(), "{:?}", files(&run.prefix));
}
