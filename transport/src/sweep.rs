//! Removal of the iceoryx2 files of one prefix that belong to no live process.
//!
//! iceoryx2's own dead-node cleanup (`Node::list` → `NodeState::Dead` →
//! `try_remove_stale_resources`) only sees a node whose monitor is complete. A node is created in
//! this order (iceoryx2 0.10, `NodeBuilder::create`):
//!
//! 1. the node id (pid, counter from the prefix's `*.global_mgmt` segment, monotonic time);
//! 2. `nodes/<id>/<prefix>node.details` (the node's directory and its details file);
//! 3. the monitor token, `ProcessGuard::create`: `nodes/<prefix><id>.node_monitor_context`
//!    (mode 0600 = "initialising"), `….node_monitor`, `….node_monitor_owner_lock`, the pid
//!    written into the context, the write lock on `….node_monitor`, then the final modes
//!    (context 0400).
//!
//! A process killed between 2 and 3 leaves a details directory with no monitor: `Node::list`
//! iterates monitors only and never sees it. Killed inside 3 before the context's final mode, the
//! monitor reads `ProcessState::Starting`, which iceoryx2 maps to `State::DoesNotExist`: the node
//! is skipped by `Node::list`, again forever. Both leave `node_monitor` / `_context` /
//! `_owner_lock` / `node.details` files (and, killed later while opening services, `service_tag`
//! / `port_tag` files in the node directory) that nothing removes. This is a gap in iceoryx2
//! (a half-created node has no owner that could ever be declared dead), worked around here.
//!
//! The workaround: a node's id contains the pid of the process that created it
//! (`UniqueSystemId { seconds, nanoseconds, pid, counter }`, `repr(C)`, bits 64..96 of the id).
//! A node whose process no longer exists cannot be alive, whatever state its files are in, so
//! its monitor files and its directory are removed. Every other file of the prefix (services,
//! shared memory, event sockets, the `*.global_mgmt` node counter) is removed only when no node
//! of the prefix is alive (checked twice, before and after collecting the files). A pid that
//! exists counts as alive even if it was reused by an unrelated process: that only keeps files,
//! never removes a live one. In a nested pid namespace (iceoryx2 records the outermost pid from
//! `/proc/self/status` `NSpid`, which this process's `/proc` may not show) the pid test is not
//! trusted and only iceoryx2's own cleanup runs.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// What a sweep of one prefix did: every path it removed, every path it kept and why, every
/// removal that failed.
#[derive(Debug, Default, Clone)]
pub struct Sweep {
    /// Files removed (by iceoryx2's cleanup or by the sweep).
    pub removed: Vec<PathBuf>,
    /// Node directories (`<root>/nodes/<id>/`) of dead nodes the sweep removed once empty.
    pub removed_dirs: Vec<PathBuf>,
    /// Paths kept, with the reason (e.g. `node of live pid 1234`).
    pub kept: Vec<(PathBuf, String)>,
    pub failed: Vec<(PathBuf, String)>,
    /// Dead nodes that iceoryx2's own cleanup removed (their files are in `removed` too).
    pub iceoryx2_cleaned_nodes: usize,
    /// Empty node directories of dead processes, of no prefix (they hold nothing that names
    /// one), removed too: [`remove_empty_dead_node_dirs`].
    pub empty_node_dirs: Vec<PathBuf>,
}

/// The iceoryx2 root (node and service files, event sockets) and the shared-memory directory.
pub fn roots() -> (PathBuf, PathBuf) {
    let root = iceoryx2::prelude::Config::default()
        .global
        .root_path()
        .to_string();
    (PathBuf::from(root), PathBuf::from("/dev/shm"))
}

/// True when `rest` (a file name with the prefix taken off) looks like an iceoryx2 name: a
/// 40-hex-digit hash or a decimal id, followed by `_` or `.`, or the node details file. This
/// keeps a sweep of prefix `a` off the files of prefix `ab_`.
fn iceoryx2_name(rest: &str) -> bool {
    if rest == "node.details" {
        return true;
    }
    let hex = rest.bytes().take_while(u8::is_ascii_hexdigit).count();
    let dec = rest.bytes().take_while(u8::is_ascii_digit).count();
    let next = |n: usize| {
        rest.as_bytes()
            .get(n)
            .is_some_and(|&b| b == b'_' || b == b'.')
    };
    (hex == 40 && next(40)) || (dec > 0 && next(dec))
}

/// Where a file belongs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Owner {
    /// A node's monitor or a file in its directory.
    Node(u128),
    /// A service, port segment, event socket or the node counter: the prefix as a whole.
    Prefix,
}

/// The pid inside an iceoryx2 node id (`UniqueSystemId`, `repr(C)` {seconds: u32,
/// nanoseconds: u32, pid: u32, counter: u32} transmuted to a little-endian u128).
pub fn node_pid(id: u128) -> u32 {
    (id >> 64) as u32
}

/// True when process `pid` exists and is not a zombie. A zombie (`Z`, or `X` while being reaped)
/// has ended: it holds no file, lock or mapping any more and never will again, but its
/// `/proc/<pid>` stays until its parent reaps it, and an orphan's new parent may take its time:
/// here pid 1 is a process manager that reaps late, so a SIGKILLed orchestrator stayed a zombie
/// for the whole of its retried run, and every sweep of that run kept its node and, with it,
/// every file of the prefix (found as the flaky Dask cleanliness check, reproduced with a cold
/// page cache).
fn pid_alive(pid: u32) -> bool {
    if pid == 0 {
        return false;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // The state is the first field after the command name, which may hold spaces and ')'.
        Ok(stat) => !matches!(
            stat.rsplit_once(')')
                .and_then(|(_, r)| r.split_whitespace().next()),
            Some("Z" | "X")
        ),
        Err(_) => Path::new(&format!("/proc/{pid}")).exists(),
    }
}

/// How much later than its node's creation a process may seem to have started and still be the
/// node's creator: `/proc/<pid>/stat` counts start times in clock ticks (10 ms), the node id in
/// nanoseconds.
const START_TIME_SLACK: Duration = Duration::from_millis(100);

/// The creation time of node `id` on `CLOCK_MONOTONIC` (iceoryx2 0.10's `UniqueSystemId`:
/// seconds in bits 0..32, nanoseconds in bits 32..64).
pub fn node_created(id: u128) -> Duration {
    Duration::new(u64::from(id as u32), ((id >> 32) as u32).min(999_999_999))
}

/// When process `pid` started, on `CLOCK_MONOTONIC`; `None` when it is gone or unreadable.
/// `/proc/<pid>/stat` gives the start in clock ticks since boot (`CLOCK_BOOTTIME`); the two
/// clocks differ by the time the machine was suspended, taken as it is now (a suspend after the
/// process started makes it look older, never younger: the safe side, see [`node_alive`]).
fn process_started(pid: u32) -> Option<Duration> {
    use nix::time::{ClockId, clock_gettime};
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Field 22 (starttime); the command name (field 2) may hold spaces and parentheses.
    let ticks: u64 = stat
        .rsplit_once(')')?
        .1
        .split_whitespace()
        .nth(19)?
        .parse()
        .ok()?;
    let hz = nix::unistd::sysconf(nix::unistd::SysconfVar::CLK_TCK)
        .ok()
        .flatten()
        .filter(|&h| h > 0)? as u64;
    let d = |c: ClockId| clock_gettime(c).ok().map(Duration::from);
    let suspended = d(ClockId::CLOCK_BOOTTIME)?.saturating_sub(d(ClockId::CLOCK_MONOTONIC)?);
    let started_boot =
        Duration::from_secs(ticks / hz) + Duration::from_nanos((ticks % hz) * 1_000_000_000 / hz);
    Some(started_boot.saturating_sub(suspended))
}

/// True when the process that created node `id` is still running. The pid alone is not enough:
/// pids are reused (`pid_max` is 32768 on many machines, and a busy test run wraps it in
/// minutes), and a node whose creator died while a new process took its pid would be kept, and
/// with it every file of its prefix (found as a flaky test: a half-created node of an
/// orchestrator SIGKILLed at start-up kept a whole retried run's files). A process that started
/// after the node was created cannot have created it.
pub fn node_alive(id: u128) -> bool {
    let pid = node_pid(id);
    if !pid_alive(pid) {
        return false;
    }
    match process_started(pid) {
        Some(started) => started <= node_created(id) + START_TIME_SLACK,
        // Alive but its start unreadable (e.g. it exits right now): keep its files.
        None => pid_alive(pid),
    }
}

/// True when this process is in a nested pid namespace (its `NSpid` line has more than one
/// pid): iceoryx2 then records pids this `/proc` may not show.
fn nested_pid_namespace() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("NSpid:"))
                .map(|l| l.split_whitespace().count() > 2)
        })
        .unwrap_or(true)
}

/// Every iceoryx2 file of `prefix`, with its owner; plus the node directories (named by the
/// node id) that hold only files of `prefix` or nothing.
///
/// Files of another uid are left out (a process cannot judge another user's nodes, and must
/// not remove their files even as root): they go to `foreign`; unless `all_users` (root's
/// `clean --all`), which takes every user's files alike.
fn collect(
    prefix: &str,
    all_users: bool,
    foreign: &mut Vec<(PathBuf, u32)>,
) -> (Vec<(PathBuf, Owner)>, BTreeMap<u128, PathBuf>) {
    use std::os::unix::fs::MetadataExt;
    let (root, shm) = roots();
    let mut files = Vec::new();
    let mut dirs = BTreeMap::new();
    let me = my_uid();
    let strip = |name: &str| {
        name.strip_prefix(prefix)
            .filter(|r| iceoryx2_name(r))
            .map(str::to_string)
    };
    let mut list = |dir: &Path| -> Vec<(String, PathBuf, bool)> {
        std::fs::read_dir(dir)
            .map(|rd| {
                rd.flatten()
                    .filter_map(|e| {
                        let is_dir = e.file_type().is_ok_and(|t| t.is_dir());
                        let uid = e.metadata().map(|m| m.uid()).unwrap_or(me);
                        let name = e.file_name().to_string_lossy().into_owned();
                        if uid != me && !all_users {
                            if strip(&name).is_some() {
                                foreign.push((e.path(), uid));
                            }
                            return None;
                        }
                        Some((name, e.path(), is_dir))
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    for (name, path, _) in list(&shm) {
        if strip(&name).is_some() {
            files.push((path, Owner::Prefix));
        }
    }
    for (name, path, is_dir) in list(&root) {
        if !is_dir && strip(&name).is_some() {
            files.push((path, Owner::Prefix));
        }
    }
    for (name, path, _) in list(&root.join("services")) {
        if strip(&name).is_some() {
            files.push((path, Owner::Prefix));
        }
    }
    for (name, path, is_dir) in list(&root.join("nodes")) {
        if is_dir {
            let Ok(id) = name.parse::<u128>() else {
                continue;
            };
            let inside = list(&path);
            let ours: Vec<_> = inside
                .iter()
                .filter(|(n, _, _)| strip(n).is_some())
                .collect();
            for (_, p, _) in &ours {
                files.push((p.clone(), Owner::Node(id)));
            }
            if ours.len() == inside.len() {
                dirs.insert(id, path);
            }
        } else if let Some(rest) = strip(&name) {
            let id = rest.split('.').next().and_then(|d| d.parse::<u128>().ok());
            files.push((path, id.map_or(Owner::Prefix, Owner::Node)));
        }
    }
    (files, dirs)
}

/// This process's effective uid (the owner of `/proc/self`).
pub fn my_uid() -> u32 {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata("/proc/self")
        .map(|m| m.uid())
        .unwrap_or(u32::MAX)
}

fn remove(path: &Path, out: &mut Sweep) {
    let is_dir = path.is_dir();
    let r = if is_dir {
        std::fs::remove_dir(path)
    } else {
        std::fs::remove_file(path)
    };
    match r {
        Ok(()) if is_dir => out.removed_dirs.push(path.to_path_buf()),
        Ok(()) => out.removed.push(path.to_path_buf()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(e) => out.failed.push((path.to_path_buf(), e.to_string())),
    }
}

/// True when the files of node `id` of `prefix` (its directory and its monitor under
/// `<root>/nodes`) belong to this process's user, or do not exist.
pub(crate) fn node_is_own(prefix: &str, id: u128) -> bool {
    use std::os::unix::fs::MetadataExt;
    let nodes = roots().0.join("nodes");
    let me = my_uid();
    [
        nodes.join(id.to_string()),
        nodes.join(format!("{prefix}{id}.node_monitor")),
    ]
    .iter()
    .filter_map(|p| std::fs::symlink_metadata(p).ok())
    .all(|m| m.uid() == me)
}

/// Removes the files of `prefix` that belong to no live process (see the module doc), after
/// iceoryx2's own cleanup of dead nodes (`cleaned` is how many nodes that removed). Only this
/// user's files unless `all_users` (the caller's iceoryx2 cleanup must keep to the same scope,
/// [`node_is_own`]).
pub(crate) fn sweep(
    prefix: &str,
    all_users: bool,
    iceoryx2_cleanup: impl FnOnce() -> usize,
) -> Sweep {
    let mut foreign = Vec::new();
    let before: BTreeSet<PathBuf> = collect(prefix, all_users, &mut vec![])
        .0
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    // First the segments iceoryx2's own cleanup would wait on forever.
    let unfinished = remove_unfinished_segments(prefix);
    let mut out = Sweep {
        iceoryx2_cleaned_nodes: iceoryx2_cleanup(),
        ..Sweep::default()
    };
    out.removed.extend(unfinished);
    let (files, dirs) = collect(prefix, all_users, &mut foreign);
    for (p, uid) in foreign {
        out.kept
            .push((p, format!("owned by uid {uid}, another user")));
    }
    let after: BTreeSet<&PathBuf> = files.iter().map(|(p, _)| p).collect();
    out.removed
        .extend(before.iter().filter(|p| !after.contains(p)).cloned());
    if nested_pid_namespace() {
        for (p, _) in files {
            out.kept.push((
                p,
                "in a nested pid namespace node pids cannot be checked".into(),
            ));
        }
        return out;
    }
    let nodes: BTreeSet<u128> = files
        .iter()
        .filter_map(|(_, o)| {
            if let Owner::Node(id) = o {
                Some(*id)
            } else {
                None
            }
        })
        .collect();
    let live: BTreeSet<u128> = nodes.iter().copied().filter(|&id| node_alive(id)).collect();
    for (p, owner) in &files {
        match owner {
            Owner::Node(id) if live.contains(id) => out
                .kept
                .push((p.clone(), format!("node of live pid {}", node_pid(*id)))),
            Owner::Node(_) => remove(p, &mut out),
            Owner::Prefix => {}
        }
    }
    for (id, dir) in &dirs {
        if !live.contains(id) && !node_alive(*id) {
            remove(dir, &mut out);
        }
    }
    // Prefix-wide files only when no node of the prefix is alive, checked again now (a run that
    // started meanwhile has a node before it has any service).
    let live_now: BTreeSet<u32> = collect(prefix, all_users, &mut vec![])
        .0
        .iter()
        .filter_map(|(_, o)| {
            if let Owner::Node(id) = o {
                Some(*id)
            } else {
                None
            }
        })
        .filter(|&id| node_alive(id))
        .map(node_pid)
        .collect();
    for (p, owner) in &files {
        if *owner == Owner::Prefix {
            if live_now.is_empty() {
                remove(p, &mut out);
            } else {
                out.kept.push((
                    p.clone(),
                    format!("a node of the prefix is alive (pid {:?})", live_now),
                ));
            }
        }
    }
    out.removed.sort();
    out.removed.dedup();
    out
}

/// How long a zero-length segment may exist while a live node of its prefix is there before it
/// counts as abandoned: its creator sizes it (`ftruncate`) microseconds after creating it.
const UNFINISHED_SEGMENT_AGE: std::time::Duration = std::time::Duration::from_secs(1);

/// Removes the zero-length shared-memory segments of `prefix` in /dev/shm: a process killed
/// between creating a segment (`shm_open`) and sizing it leaves one, and iceoryx2 0.10's
/// dead-node cleanup then waits forever on it (`posix_shared_memory` `open_impl` retries a
/// zero-size mapping, `MappingSizeIsZero`, without its timeout: found as a hung test, the
/// `*.dynamic` service segment of a damper SIGKILLed during start-up, mode 0200, size 0). A
/// segment is removed when no node of the prefix is alive, or when it is older than
/// [`UNFINISHED_SEGMENT_AGE`] (a live creator would have sized it long before). Returns what it
/// removed.
pub(crate) fn remove_unfinished_segments(prefix: &str) -> Vec<PathBuf> {
    use std::os::unix::fs::MetadataExt;
    let (_, shm) = roots();
    let me = my_uid();
    let zero: Vec<(PathBuf, std::fs::Metadata)> = std::fs::read_dir(&shm)
        .into_iter()
        .flatten()
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_prefix(prefix))
                .is_some_and(iceoryx2_name)
        })
        .filter_map(|e| e.metadata().ok().map(|m| (e.path(), m)))
        .filter(|(_, m)| m.is_file() && m.len() == 0 && m.uid() == me)
        .collect();
    if zero.is_empty() {
        return vec![];
    }
    let nobody_alive = !nested_pid_namespace()
        && !collect(prefix, false, &mut vec![])
            .0
            .iter()
            .any(|(_, o)| matches!(o, Owner::Node(id) if node_alive(*id)));
    let mut out = Sweep::default();
    for (p, m) in zero {
        let old = m
            .modified()
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|a| a >= UNFINISHED_SEGMENT_AGE);
        if nobody_alive || old {
            remove(&p, &mut out);
        }
    }
    out.removed
}

/// Empty node directories (`<root>/nodes/<id>/`) whose process is gone: they carry no prefix
/// (earlier versions removed the files inside but not the directory). Returns what it removed.
pub fn remove_empty_dead_node_dirs(all_users: bool) -> Vec<PathBuf> {
    use std::os::unix::fs::MetadataExt;
    let mut out = Sweep::default();
    let me = my_uid();
    if nested_pid_namespace() {
        return vec![];
    }
    let nodes = roots().0.join("nodes");
    for e in std::fs::read_dir(&nodes).into_iter().flatten().flatten() {
        let Ok(id) = e.file_name().to_string_lossy().parse::<u128>() else {
            continue;
        };
        let p = e.path();
        if p.is_dir()
            && (all_users || std::fs::symlink_metadata(&p).is_ok_and(|m| m.uid() == me))
            && !node_alive(id)
            && std::fs::read_dir(&p).is_ok_and(|mut rd| rd.next().is_none())
        {
            remove(&p, &mut out);
        }
    }
    out.removed_dirs
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The name filter, against the file names iceoryx2 0.10 writes (observed in a live run).
    #[test]
    fn iceoryx2_names_are_recognised_and_longer_prefixes_are_not() {
        for ok in [
            "0354a209029e7d094a819e2d4030ea331e6caaf0_1346878872246319384603643618587.data",
            "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt",
            "05ca8e89860df471bbc4d7585345d7bac1f74d21.service_tag",
            "109503488977733031044379.node_monitor_owner_lock",
            "158456434532079177227122517275.event",
            "node.details",
        ] {
            assert!(iceoryx2_name(ok), "{ok}");
        }
        // Prefix `a` must not take the files of prefix `ab_` or `a1x_`.
        for not in [
            "b_0354a209029e7d094a819e2d4030ea331e6caaf0_1.data",
            "1x_123.event",
            "",
            "node.detailsx",
        ] {
            assert!(!iceoryx2_name(not), "{not}");
        }
    }

    /// The pid inside a node id: the layout of iceoryx2-bb-posix `UniqueSystemId` (seconds,
    /// nanoseconds, pid, counter as u32, little-endian), checked against this process's own
    /// node.
    #[test]
    fn the_pid_of_a_node_id_is_the_creating_process() {
        let prefix = format!("ydsw{}a_", std::process::id());
        let ipc = crate::Ipc::new("sweep-unit", &prefix).unwrap();
        let node = ipc.node("sweep-unit").unwrap();
        let id = node.id().value();
        assert_eq!(node_pid(id), std::process::id());
        drop(node);
        let s = ipc.sweep();
        assert!(s.failed.is_empty(), "{:?}", s.failed);
        assert!(
            crate::leftover_files(&prefix).is_empty(),
            "{:?}",
            crate::leftover_files(&prefix)
        );
    }
}

#[cfg(test)]
mod partial_states {
    use super::*;

    /// A zero-length segment (a creator killed between `shm_open` and `ftruncate`, on which
    /// iceoryx2 0.10's own cleanup spins forever): removed by the sweep when no node of the prefix
    /// lives; while one lives, kept when young and removed once older than
    /// [`UNFINISHED_SEGMENT_AGE`]; a sized segment or another prefix's is never touched here.
    #[test]
    fn zero_length_segments_are_removed_before_iceoryx2_cleanup_sees_them() {
        let prefix = format!("ydsw{}c_", std::process::id());
        let (root, shm) = roots();
        let seg = shm.join(format!(
            "{prefix}{}_{}.dynamic",
            "ab".repeat(20),
            396141383150769326u64
        ));
        let sized = shm.join(format!("{prefix}{}_{}.dynamic", "cd".repeat(20), 1u64));
        let other = shm.join(format!("{prefix}x_{}_{}.dynamic", "ab".repeat(20), 1u64));
        write(&seg, 0o200);
        std::fs::write(&sized, b"x").unwrap();
        write(&other, 0o200);
        // No node alive: removed before the cleanup closure runs.
        let mut seen_by_cleanup = true;
        let s = sweep(&prefix, false, || {
            seen_by_cleanup = seg.exists();
            0
        });
        assert!(
            !seen_by_cleanup,
            "iceoryx2's cleanup ran while the zero-length segment was there"
        );
        assert!(s.removed.contains(&seg), "{:?}", s.removed);
        assert!(other.exists(), "a longer prefix's segment was removed");
        // A live node of the prefix (this process): a young segment is kept, an old one removed.
        let live = node_id(std::process::id(), 7);
        let nodes = root.join("nodes");
        write(
            &nodes
                .join(live.to_string())
                .join(format!("{prefix}node.details")),
            0o400,
        );
        write(&nodes.join(format!("{prefix}{live}.node_monitor")), 0o600);
        write(&seg, 0o200);
        std::fs::write(&sized, b"x").unwrap();
        assert!(remove_unfinished_segments(&prefix).is_empty());
        assert!(seg.exists() && sized.exists());
        let f = std::fs::OpenOptions::new().write(true).open(&seg).unwrap();
        f.set_modified(std::time::SystemTime::now() - 2 * UNFINISHED_SEGMENT_AGE)
            .unwrap();
        assert_eq!(remove_unfinished_segments(&prefix), vec![seg.clone()]);
        assert!(sized.exists(), "a sized segment was removed");
        for p in [
            sized,
            other,
            nodes.join(format!("{prefix}{live}.node_monitor")),
            nodes
                .join(live.to_string())
                .join(format!("{prefix}node.details")),
        ] {
            std::fs::remove_file(p).unwrap();
        }
        std::fs::remove_dir(nodes.join(live.to_string())).unwrap();
    }

    /// A node id as iceoryx2 0.10 makes it, for `pid`, created now.
    fn node_id(pid: u32, counter: u32) -> u128 {
        node_id_at(pid, counter, monotonic_now())
    }

    /// A node id for `pid` created at `created` (on `CLOCK_MONOTONIC`).
    fn node_id_at(pid: u32, counter: u32, created: Duration) -> u128 {
        (u128::from(counter) << 96)
            | (u128::from(pid) << 64)
            | (u128::from(created.subsec_nanos()) << 32)
            | u128::from(created.as_secs() as u32)
    }

    fn monotonic_now() -> Duration {
        nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC)
            .unwrap()
            .into()
    }

    /// The node id layout read back: iceoryx2's own `UniqueSystemId` of a node made here carries
    /// this process's pid and a creation time between the two clock readings around it.
    #[test]
    fn a_node_id_of_iceoryx2_carries_its_pid_and_monotonic_creation_time() {
        let ipc = crate::Ipc::new("sweepid", &format!("ydid{}_", std::process::id())).unwrap();
        let before = monotonic_now();
        let node = ipc.node("sweep-id").unwrap();
        let after = monotonic_now();
        let id = node.id().value();
        assert_eq!(node_pid(id), std::process::id());
        let created = node_created(id);
        assert!(
            before <= created && created <= after,
            "{before:?} <= {created:?} <= {after:?}"
        );
        assert!(node_alive(id));
        drop(node);
        ipc.sweep();
    }

    /// A zombie has ended: a node whose process is a zombie (a child of this test that exited
    /// and is not reaped yet) is dead, and the sweep removes its files; once the same pid was a
    /// running process, its node was alive. Validated against the kernel's own state (`Z` in
    /// `/proc/<pid>/stat`).
    #[test]
    fn a_node_of_a_zombie_process_is_dead() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .expect("spawn sleep");
        let pid = child.id();
        let id = node_id(pid, 11);
        assert!(node_alive(id), "a node of a running process");
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(pid as i32),
            nix::sys::signal::Signal::SIGKILL,
        )
        .expect("kill");
        // Not reaped: the child stays a zombie until `wait`.
        let t0 = std::time::Instant::now();
        while !std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
            s.rsplit_once(')')
                .is_some_and(|(_, r)| r.trim_start().starts_with('Z'))
        }) {
            assert!(
                t0.elapsed() < Duration::from_secs(5),
                "the killed child never became a zombie"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(
            Path::new(&format!("/proc/{pid}")).exists(),
            "a zombie keeps its /proc entry"
        );
        assert!(!node_alive(id), "a zombie's node counts as alive");
        let prefix = format!("ydsw{}z_", std::process::id());
        let (root, _) = roots();
        let nodes = root.join("nodes");
        write(&nodes.join(format!("{prefix}{id}.node_monitor")), 0o600);
        write(
            &nodes
                .join(id.to_string())
                .join(format!("{prefix}node.details")),
            0o400,
        );
        let s = sweep(&prefix, false, || 0);
        assert!(s.failed.is_empty(), "{:?}", s.failed);
        assert!(
            crate::leftover_files(&prefix).is_empty(),
            "{:?}",
            crate::leftover_files(&prefix)
        );
        child.wait().expect("reap");
    }

    /// Pid reuse: a node whose id carries the pid of a live process that started after the node
    /// was created (here: this test process, and a creation time 60 s before it started) belongs
    /// to a dead process; the same pid with a creation time after this process started is alive.
    /// Validated against the fact it guards: a process cannot create a node before it exists.
    #[test]
    fn a_node_whose_pid_was_reused_by_a_younger_process_is_dead() {
        let me = std::process::id();
        let started = process_started(me).expect("this process's start time");
        assert!(started <= monotonic_now());
        let reused = node_id_at(me, 7, started.saturating_sub(Duration::from_secs(60)));
        let mine = node_id_at(me, 8, started + Duration::from_millis(5));
        assert!(
            !node_alive(reused),
            "a node created 60 s before its pid's process started counts as alive"
        );
        assert!(node_alive(mine));
        assert!(!node_alive(node_id(dead_pid(), 9)));

        // And the sweep removes such a node's files, and then the prefix-wide ones.
        let prefix = format!("ydsw{me}r_");
        let (root, _) = roots();
        let nodes = root.join("nodes");
        write(
            &nodes
                .join(reused.to_string())
                .join(format!("{prefix}node.details")),
            0o400,
        );
        let service = root
            .join("services")
            .join(format!("{prefix}{}.service", "cd".repeat(20)));
        write(&service, 0o600);
        let s = sweep(&prefix, false, || 0);
        assert!(s.failed.is_empty(), "{:?}", s.failed);
        assert!(
            crate::leftover_files(&prefix).is_empty(),
            "{:?}",
            crate::leftover_files(&prefix)
        );
        assert!(!nodes.join(reused.to_string()).exists());
    }

    fn dead_pid() -> u32 {
        let mut c = std::process::Command::new("true")
            .spawn()
            .expect("spawn true");
        let pid = c.id();
        c.wait().unwrap();
        pid
    }

    fn write(path: &Path, mode: u32) {
        use std::os::unix::fs::PermissionsExt;
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(path, b"").unwrap();
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
    }

    /// The two states iceoryx2's `Node::list` never reports, built file by file as
    /// `NodeBuilder::create` / `ProcessGuard::create` leave them when killed (module doc): a
    /// details directory without a monitor, and a monitor whose context still has its
    /// initialisation mode 0600 (`ProcessState::Starting`, listed as "does not exist"). With the
    /// pid dead both are removed; the same files with a live pid (this process) are kept, and so
    /// is the prefix's service file while that live node exists.
    #[test]
    fn half_created_nodes_of_dead_processes_are_removed_and_of_live_ones_kept() {
        let prefix = format!("ydsw{}b_", std::process::id());
        let (root, _) = roots();
        let nodes = root.join("nodes");
        let dead = dead_pid();
        let (a, b, live) = (
            node_id(dead, 1),
            node_id(dead, 2),
            node_id(std::process::id(), 3),
        );
        write(
            &nodes
                .join(a.to_string())
                .join(format!("{prefix}node.details")),
            0o400,
        );
        for id in [b, live] {
            write(
                &nodes
                    .join(id.to_string())
                    .join(format!("{prefix}node.details")),
                0o400,
            );
            write(
                &nodes.join(format!("{prefix}{id}.node_monitor_context")),
                0o600,
            );
            write(&nodes.join(format!("{prefix}{id}.node_monitor")), 0o600);
        }
        let service = root
            .join("services")
            .join(format!("{prefix}{}.service", "ab".repeat(20)));
        write(&service, 0o600);
        let s = sweep(&prefix, false, || 0);
        assert!(s.failed.is_empty(), "{:?}", s.failed);
        let left = crate::leftover_files(&prefix);
        for id in [a, b] {
            assert!(
                !left
                    .iter()
                    .any(|p| p.to_string_lossy().contains(&id.to_string())),
                "dead node {id} left: {left:?}"
            );
            assert!(
                !nodes.join(id.to_string()).exists(),
                "directory of dead node {id} left"
            );
        }
        assert_eq!(
            left.iter()
                .filter(|p| p.to_string_lossy().contains(&live.to_string()))
                .count(),
            3,
            "{left:?}"
        );
        assert!(
            service.exists(),
            "the prefix's service was removed while a node of the prefix is alive"
        );
        // The live node gone (its files removed by hand, as its Drop would), the service goes too.
        for p in left
            .iter()
            .filter(|p| p.to_string_lossy().contains(&live.to_string()))
        {
            std::fs::remove_file(p).unwrap();
        }
        std::fs::remove_dir(nodes.join(live.to_string())).unwrap();
        let s = sweep(&prefix, false, || 0);
        assert_eq!(s.removed, vec![service.clone()]);
        assert!(crate::leftover_files(&prefix).is_empty());
    }
}
