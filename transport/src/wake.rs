//! Cross-process wake-up on a shared futex: the "I sent you something" signal of the
//! lockstep, in place of iceoryx2's event service.
//!
//! iceoryx2 0.10's IPC event (a counting bit set in shared memory plus a Unix datagram socket)
//! costs about eight system calls per wake-up of a parked process: the notifier's `sendto`, and
//! in the listener's `timed_wait` a `setsockopt` for the timeout, four `fcntl` to switch the
//! socket between blocking and non-blocking, and two `recvfrom` to drain it (counted with
//! `strace -f -c` on the straight-track run with parking participants: per step 5 `sendto`, 5
//! `setsockopt`, 20 `fcntl`, 10 `recvfrom`). A parked process is woken here by one `futex`
//! wait and one `futex` wake, and a sender whose peer is not parked makes no system call at
//! all: an atomic increment and a load.
//!
//! Each waiter owns one 64-byte segment, `/dev/shm/<prefix><40 hex digits>.wake` (the name
//! hashed from the event's name, so that [`crate::sweep`] recognises it as a file of the
//! prefix and removes it with the run's other files), mode 0600 and refused if another user owns
//! it. The waiter removes its segment when it is dropped (a finished run left its wake
//! files for as long as another run of the prefix was alive, since the sweep keeps a prefix's
//! files while any of its nodes lives); a peer that still has it mapped keeps its mapping. It
//! holds two `u32` words:
//!
//! * `seq`, the futex word: every sender increments it after publishing its message;
//! * `waiting`: set by the waiter before it parks, cleared after.
//!
//! The waiter arms ([`Parker::park`] called the first time): `waiting = 1`, then reads `seq`
//! (its ticket), then polls its subscribers once more; if nothing came, the next
//! [`Parker::park`] waits on the futex while `seq` still equals the ticket. A sender publishes,
//! increments `seq`, then wakes the futex if `waiting` is set. All four accesses are `SeqCst`,
//! so either the sender sees `waiting == 1` (and wakes), or its increment came before the
//! waiter's read of `seq`, in which case the waiter's last poll sees the message (the publish
//! happens before the increment) or its futex wait returns at once (the word moved): no wake-up
//! is lost, and a lost one would still only cost one park timeout.
#![allow(unsafe_code)]

use crate::TransportError;
use linux_futex::{Futex, Shared};
use std::cell::Cell;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU32, Ordering::SeqCst};
use std::time::Duration;

/// Size of a wake segment (one cache line).
const SEGMENT_BYTES: u64 = 64;

/// The two words of a wake segment.
#[repr(C)]
struct WakeWords {
    seq: Futex<Shared>,
    waiting: AtomicU32,
}

/// The path of the wake segment of `name` (see the module doc): 40 hex digits from the FNV-1a
/// hashes of the name with three salts.
pub fn segment_path(prefix: &str, name: &str) -> PathBuf {
    let h = |salt: u8| {
        let mut b = name.as_bytes().to_vec();
        b.push(salt);
        schemas::fnv1a64(&b)
    };
    let hex = format!("{:016x}{:016x}{:08x}", h(0), h(1), h(2) as u32);
    PathBuf::from("/dev/shm").join(format!("{prefix}{hex}.wake"))
}

/// One mapped wake segment, opened or created by either side.
struct Segment {
    map: memmap2::MmapMut,
    path: PathBuf,
    /// Device and inode of the file mapped: the waiter removes the path only while it is still
    /// this file.
    id: (u64, u64),
}

impl Segment {
    fn open(prefix: &str, name: &str) -> Result<Self, TransportError> {
        use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
        let path = segment_path(prefix, name);
        let err = |what: &'static str, e: std::io::Error| TransportError::Ipc {
            what,
            name: path.display().to_string(),
            detail: e.to_string(),
        };
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .mode(0o600)
            // A symlink planted at the segment's path is refused, not followed.
            .custom_flags(libc::O_NOFOLLOW)
            .open(&path)
            .map_err(|e| err("wake segment open", e))?;
        let meta = file.metadata().map_err(|e| err("wake segment stat", e))?;
        let me = crate::sweep::my_uid();
        if meta.uid() != me {
            return Err(TransportError::ForeignSegment {
                what: "wake segment",
                path: path.display().to_string(),
                owner: meta.uid(),
                me,
            });
        }
        if meta.len() < SEGMENT_BYTES {
            // Both sides may size it; the second `set_len` to the same length changes nothing.
            file.set_len(SEGMENT_BYTES)
                .map_err(|e| err("wake segment sizing", e))?;
        }
        // SAFETY: the file is this user's own (mode 0600, owner checked above) and at least
        // SEGMENT_BYTES long; its bytes are only ever accessed through the atomics of
        // `WakeWords` (never through a `&mut [u8]`), so concurrent access by the peer process
        // is the intended, data-race-free use. Truncation by another process of the same user
        // is outside the threat model (docs/reliability.md, "Shared memory and trust").
        let map = unsafe { memmap2::MmapMut::map_mut(&file) }
            .map_err(|e| err("wake segment mapping", e))?;
        if map.len() < std::mem::size_of::<WakeWords>() {
            return Err(err(
                "wake segment mapping",
                std::io::Error::other("shorter than its two words"),
            ));
        }
        Ok(Self {
            map,
            path,
            id: (meta.dev(), meta.ino()),
        })
    }

    /// Removes the segment's file if the path still names the file this segment mapped (not one
    /// created under the name since).
    fn unlink(&self) {
        use std::os::unix::fs::MetadataExt;
        if let Ok(m) = std::fs::symlink_metadata(&self.path)
            && (m.dev(), m.ino()) == self.id
        {
            let _ = std::fs::remove_file(&self.path);
        }
    }

    fn words(&self) -> &WakeWords {
        // SAFETY: the mapping is page-aligned (so aligned for u32) and at least
        // size_of::<WakeWords>() long (checked in `open`); `WakeWords` is two `repr(transparent)`
        // atomics, valid for every bit pattern (a new segment is zero-filled).
        unsafe { &*(self.map.as_ptr() as *const WakeWords) }
    }
}

/// The sending side of a wake event: wakes the waiter of `name` after each message.
pub struct Waker {
    segment: Segment,
}

impl Waker {
    pub fn open(prefix: &str, name: &str) -> Result<Self, TransportError> {
        Ok(Self {
            segment: Segment::open(prefix, name)?,
        })
    }

    /// Call after publishing: a system call only when the waiter is parked (or about to).
    pub fn wake(&self) {
        let w = self.segment.words();
        w.seq.value.fetch_add(1, SeqCst);
        if w.waiting.load(SeqCst) != 0 {
            w.seq.wake(1);
        }
    }

    /// The segment's path.
    pub fn path(&self) -> &std::path::Path {
        &self.segment.path
    }
}

/// The waiting side: where a process blocks when its spin phase found nothing.
pub struct Waiter {
    segment: Segment,
    /// The ticket (`seq` when armed), while armed.
    armed: Cell<Option<u32>>,
}

impl Waiter {
    pub fn open(prefix: &str, name: &str) -> Result<Self, TransportError> {
        Ok(Self {
            segment: Segment::open(prefix, name)?,
            armed: Cell::new(None),
        })
    }

    /// First call: arms and returns at once (the caller polls once more). Second call: blocks
    /// until a sender wakes it or `timeout`, then disarms.
    pub fn park(&self, timeout: Duration) {
        let w = self.segment.words();
        match self.armed.get() {
            None => {
                w.waiting.store(1, SeqCst);
                self.armed.set(Some(w.seq.value.load(SeqCst)));
            }
            Some(ticket) => {
                let _ = w.seq.wait_for(ticket, timeout);
                self.disarm();
            }
        }
    }

    /// Ends an armed wait (call when a poll found something): senders stop waking.
    pub fn disarm(&self) {
        if self.armed.take().is_some() {
            self.segment.words().waiting.store(0, SeqCst);
        }
    }

    /// The segment's path.
    pub fn path(&self) -> &std::path::Path {
        &self.segment.path
    }
}

impl Drop for Waiter {
    /// The waiter owns its segment: its file goes with it (a peer's mapping stays valid).
    fn drop(&mut self) {
        self.segment.unlink();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// A waiter parked on the futex is woken by a waker in another thread (the same mapping
    /// semantics as another process: two independent mappings of the file), long before its
    /// timeout; a waker whose waiter is not parked makes the sequence move without blocking
    /// anyone; an armed waiter whose word moved before its wait returns at once.
    #[test]
    fn a_parked_waiter_is_woken_and_no_wake_up_is_lost() {
        let prefix = format!("ydwk{}a_", std::process::id());
        let waiter = Waiter::open(&prefix, "w").unwrap();
        let waker = Waker::open(&prefix, "w").unwrap();
        assert_eq!(waiter.path(), waker.path());
        // Moved before the wait: returns at once.
        waiter.park(Duration::from_secs(5));
        waker.wake();
        let t0 = Instant::now();
        waiter.park(Duration::from_secs(5));
        assert!(
            t0.elapsed() < Duration::from_secs(1),
            "a wake before the wait was lost"
        );
        // Parked, woken by another thread.
        let path = waker.path().to_path_buf();
        let p = prefix.clone();
        waiter.park(Duration::from_secs(5));
        let t = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(50));
            Waker::open(&p, "w").unwrap().wake();
        });
        let t0 = Instant::now();
        waiter.park(Duration::from_secs(5));
        let waited = t0.elapsed();
        t.join().unwrap();
        assert!(
            waited >= Duration::from_millis(40) && waited < Duration::from_secs(2),
            "waited {waited:?}"
        );
        // Not armed: waking changes the word only.
        waker.wake();
        assert_eq!(waiter.segment.words().waiting.load(SeqCst), 0);
        // Unarmed timeout path: armed, nothing sent, the wait ends at its timeout.
        waiter.park(Duration::from_millis(20));
        let t0 = Instant::now();
        waiter.park(Duration::from_millis(20));
        assert!(t0.elapsed() >= Duration::from_millis(15));
        // The waiter removes its segment's file when dropped; the waker's mapping outlives it.
        drop(waiter);
        assert!(!path.exists(), "{} left after its waiter", path.display());
        waker.wake();
    }

    /// A waiter's drop removes only the file it mapped: a file created under the same name after
    /// the first was removed (a later run's) stays.
    #[test]
    fn a_dropped_waiter_removes_its_own_segment_only() {
        let prefix = format!("ydwk{}b_", std::process::id());
        let first = Waiter::open(&prefix, "w").unwrap();
        let path = first.path().to_path_buf();
        std::fs::remove_file(&path).unwrap();
        let second = Waiter::open(&prefix, "w").unwrap();
        drop(first);
        assert!(
            path.exists(),
            "the first waiter removed the second's segment"
        );
        drop(second);
        assert!(!path.exists());
    }

    /// The segment's name is one the sweep recognises as a file of the prefix.
    #[test]
    fn segment_names_belong_to_their_prefix() {
        let p = segment_path("yd_", "yawdamp/r1/front-left/wake");
        let name = p.file_name().unwrap().to_str().unwrap();
        let rest = name.strip_prefix("yd_").unwrap();
        assert_eq!(rest.len(), 40 + ".wake".len());
        assert!(rest[..40].bytes().all(|b| b.is_ascii_hexdigit()));
        assert_ne!(segment_path("yd_", "a"), segment_path("yd_", "b"));
    }
}
