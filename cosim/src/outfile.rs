//! Output files written under a temporary name and renamed on completion.
//!
//! An output `DIR/NAME` is written as `DIR/NAME.partial` (same directory, so the rename is
//! atomic), held under an exclusive advisory lock (`flock`, through `File::try_lock`) for as
//! long as it is being written, and renamed to `DIR/NAME` by [`Reserved::commit`]. So:
//! * a second run writing the same output finds the `.partial` locked and is refused before it
//!   starts anything ([`ReserveError::InUse`]);
//! * a killed run leaves only its `.partial` (the earlier `NAME`, if any, is untouched); the
//!   next run refuses to overwrite a non-empty unlocked `.partial` of a log
//!   ([`ReserveError::Stale`]: `orchestrator recover` rebuilds it, or the user removes it).

use std::fs::{File, OpenOptions};
use std::io;
use std::os::unix::fs::{MetadataExt as _, OpenOptionsExt as _};
use std::path::{Path, PathBuf};

/// `DIR/NAME` → `DIR/NAME.partial`.
pub fn partial_path(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_os_string();
    s.push(".partial");
    PathBuf::from(s)
}

/// Why an output cannot be reserved. Every case is bad input (exit 2, nothing started).
#[derive(Debug, thiserror::Error)]
pub enum ReserveError {
    #[error("{path}: cannot write here: {source}")]
    Io { path: String, source: io::Error },
    #[error("{path}: exists and is not a regular file")]
    NotRegular { path: String },
    #[error("{partial} is being written by another run (it holds the lock); choose another output")]
    InUse { partial: String },
    #[error(
        "{partial} holds the log of a run that was killed; rebuild it with `orchestrator recover {partial}`, or remove it, before writing {path} again"
    )]
    Stale { path: String, partial: String },
    #[error(
        "{partial} is a hard link to another file ({links} names): a run would write into that file; remove {partial}"
    )]
    Linked { partial: String, links: u64 },
}

/// An output reserved for this run: its `.partial` created (or reused when empty) and locked.
#[derive(Debug)]
pub struct Reserved {
    pub path: PathBuf,
    pub partial: PathBuf,
    file: File,
}

impl Reserved {
    /// Creates the directory, checks the target, creates and locks `path.partial`.
    /// `reuse_stale`: an unlocked non-empty `.partial` (of a killed run) is truncated and reused
    /// instead of refused (for outputs that hold nothing worth recovering, such as the metrics
    /// JSON, which is written in one piece at the end).
    pub fn reserve(path: &Path, reuse_stale: bool) -> Result<Self, ReserveError> {
        let disp = |p: &Path| p.display().to_string();
        let io_err = |p: &Path, source| ReserveError::Io {
            path: disp(p),
            source,
        };
        if path.as_os_str().is_empty() || path.file_name().is_none() {
            return Err(ReserveError::NotRegular { path: disp(path) });
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
        }
        if let Ok(m) = std::fs::metadata(path)
            && !m.is_file()
        {
            return Err(ReserveError::NotRegular { path: disp(path) });
        }
        let partial = partial_path(path);
        let file = match std::fs::symlink_metadata(&partial) {
            Ok(m) if !m.is_file() => {
                return Err(ReserveError::NotRegular {
                    path: disp(&partial),
                });
            }
            Ok(_) => {
                // No-follow: a `.partial` swapped for a link after the check above is refused by
                // the open itself (ELOOP).
                let f = OpenOptions::new()
                    .read(true)
                    .write(true)
                    .custom_flags(nix::libc::O_NOFOLLOW)
                    .open(&partial)
                    .map_err(|e| io_err(&partial, e))?;
                // A hard link is a regular file too (an empty `.partial` hard-linked to
                // another file was reused, and the run wrote its log into that file).
                let links = f.metadata().map_err(|e| io_err(&partial, e))?.nlink();
                if links > 1 {
                    return Err(ReserveError::Linked {
                        partial: disp(&partial),
                        links,
                    });
                }
                match f.try_lock() {
                    Ok(()) => {}
                    Err(std::fs::TryLockError::WouldBlock) => {
                        return Err(ReserveError::InUse {
                            partial: disp(&partial),
                        });
                    }
                    Err(std::fs::TryLockError::Error(e)) => return Err(io_err(&partial, e)),
                }
                let len = f.metadata().map_err(|e| io_err(&partial, e))?.len();
                if len > 0 && !reuse_stale {
                    return Err(ReserveError::Stale {
                        path: disp(path),
                        partial: disp(&partial),
                    });
                }
                f.set_len(0).map_err(|e| io_err(&partial, e))?;
                f
            }
            Err(_) => {
                let f = match OpenOptions::new()
                    .read(true)
                    .write(true)
                    .create_new(true)
                    .open(&partial)
                {
                    Ok(f) => f,
                    Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
                        return Err(ReserveError::InUse {
                            partial: disp(&partial),
                        });
                    }
                    Err(e) => return Err(io_err(&partial, e)),
                };
                match f.try_lock() {
                    Ok(()) => f,
                    Err(std::fs::TryLockError::WouldBlock) => {
                        return Err(ReserveError::InUse {
                            partial: disp(&partial),
                        });
                    }
                    Err(std::fs::TryLockError::Error(e)) => {
                        let _ = std::fs::remove_file(&partial);
                        return Err(io_err(&partial, e));
                    }
                }
            }
        };
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            file,
        })
    }

    /// The open, locked `.partial`.
    pub fn file(&self) -> &File {
        &self.file
    }

    /// Flushes the file to disk and renames `.partial` to the final name (replacing an earlier
    /// file there), then syncs the directory so that the rename survives a crash.
    pub fn commit(self) -> io::Result<()> {
        self.file.sync_all()?;
        std::fs::rename(&self.partial, &self.path)?;
        if let Some(dir) = self.path.parent() {
            let dir = if dir.as_os_str().is_empty() {
                Path::new(".")
            } else {
                dir
            };
            if let Ok(d) = File::open(dir) {
                let _ = d.sync_all();
            }
        }
        Ok(())
    }

    /// Removes the `.partial` (nothing was written worth keeping).
    pub fn abandon(self) {
        let _ = std::fs::remove_file(&self.partial);
    }
}

/// Why an output could not be written ([`write_atomic`], [`write_through_partial`]) or its
/// directory not taken ([`lock_dir`]). Each names the file.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The output could not be reserved.
    #[error(transparent)]
    Reserve(#[from] ReserveError),
    /// Writing, syncing or renaming the temporary file failed; it is removed.
    #[error("{}: writing failed: {source}; {} not written", partial.display(), path.display())]
    Write {
        partial: PathBuf,
        path: PathBuf,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The directory (or the lock file) cannot be created.
    #[error("{}: cannot write here: {source}", path.display())]
    CannotWriteHere { path: PathBuf, source: io::Error },
    /// Something other than a regular file is in the output's place.
    #[error("{}: exists and is not a regular file", path.display())]
    NotRegular { path: PathBuf },
    /// Another study or bench holds the directory.
    #[error("{} is in use by another study or bench (it holds {}); wait for it to end or choose another output directory", dir.display(), lock.display())]
    InUse { dir: PathBuf, lock: PathBuf },
    /// The lock could not be taken for another reason.
    #[error("{}: cannot lock: {source}", path.display())]
    CannotLock { path: PathBuf, source: io::Error },
}

/// Writes `bytes` to `path` as [`Reserved`] does (under `path.partial`, locked, synced, then
/// renamed): a reader never sees a half-written file, a full disk leaves the earlier file (if
/// any) and no `.partial`. The error names the file and gives the OS error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    use std::io::Write;
    let r = Reserved::reserve(path, true)?;
    let partial = r.partial.clone();
    let failed = |e: io::Error| WriteError::Write {
        partial: partial.clone(),
        path: path.to_path_buf(),
        source: Box::new(e),
    };
    if let Err(e) = { r.file() }.write_all(bytes) {
        r.abandon();
        return Err(failed(e));
    }
    r.commit().map_err(|e| {
        let _ = std::fs::remove_file(&partial);
        failed(e)
    })
}

/// `DIR/NAME.EXT` → `DIR/NAME.partial.EXT`: the temporary name of an output whose writer picks
/// the format from the extension (the plot backend), so the extension must stay last.
pub fn partial_keeping_extension(path: &Path) -> PathBuf {
    match (path.file_stem(), path.extension()) {
        (Some(stem), Some(ext)) => {
            let mut name = stem.to_os_string();
            name.push(".partial.");
            name.push(ext);
            path.with_file_name(name)
        }
        _ => partial_path(path),
    }
}

/// Writes an output through a temporary name: `write` is given
/// [`partial_keeping_extension`]`(path)` to write to; on success that file is synced and renamed
/// to `path` (replacing an earlier file there), on failure it is removed and the earlier file,
/// if any, is untouched. A reader never sees a half-written file. The error names the file.
pub fn write_through_partial<E: Into<Box<dyn std::error::Error + Send + Sync>>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), WriteError> {
    let partial = partial_keeping_extension(path);
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| WriteError::CannotWriteHere {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    if let Ok(m) = std::fs::metadata(path)
        && !m.is_file()
    {
        return Err(WriteError::NotRegular {
            path: path.to_path_buf(),
        });
    }
    let fail = |e: Box<dyn std::error::Error + Send + Sync>| {
        let _ = std::fs::remove_file(&partial);
        WriteError::Write {
            partial: partial.clone(),
            path: path.to_path_buf(),
            source: e,
        }
    };
    write(&partial).map_err(|e| fail(e.into()))?;
    File::open(&partial)
        .and_then(|f| f.sync_all())
        .map_err(|e| fail(e.into()))?;
    std::fs::rename(&partial, path).map_err(|e| fail(e.into()))?;
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// The lock file of an output directory (see [`lock_dir`]).
pub const DIR_LOCK: &str = ".yawdamp.lock";

/// An output directory held by one command (a study, the bench) for as long as this value
/// lives: an exclusive advisory lock (`flock`) on `DIR/.yawdamp.lock`.
#[derive(Debug)]
pub struct DirLock {
    pub path: PathBuf,
    _file: File,
}

/// Creates `dir` and takes its lock; refused (the error says so) while another command holds
/// it. The lock file is left in place (removing it would race with a waiting locker); it is
/// empty.
pub fn lock_dir(dir: &Path) -> Result<DirLock, WriteError> {
    std::fs::create_dir_all(dir).map_err(|source| WriteError::CannotWriteHere {
        path: dir.to_path_buf(),
        source,
    })?;
    let path = dir.join(DIR_LOCK);
    let file = match OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
    {
        Ok(f) => f,
        Err(source) => return Err(WriteError::CannotWriteHere { path, source }),
    };
    match file.try_lock() {
        Ok(()) => Ok(DirLock { path, _file: file }),
        Err(std::fs::TryLockError::WouldBlock) => Err(WriteError::InUse {
            dir: dir.to_path_buf(),
            lock: path,
        }),
        Err(std::fs::TryLockError::Error(source)) => Err(WriteError::CannotLock { path, source }),
    }
}

/// The identity of a path for comparison: the canonical path of the file if it exists, else the
/// canonical path of its directory joined with its name (so `./a/../x` and `x` compare equal,
/// and a symbolic link compares equal to its target).
pub fn canonical(path: &Path) -> PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match (std::fs::canonicalize(dir), path.file_name()) {
        (Ok(d), Some(n)) => d.join(n),
        _ => path.to_path_buf(),
    }
}

/// Whether two paths name the same file: the same canonical path, or (both existing) the same
/// device and inode (hard links).
pub fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    if canonical(a) == canonical(b) {
        return true;
    }
    match (std::fs::metadata(a), std::fs::metadata(b)) {
        (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("yawdamp-outfile-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// A reserved output is locked: a second reservation is refused while the first is held,
    /// the commit renames, and a stale non-empty `.partial` is refused (or reused on request).
    /// Validated against the flock(2) semantics: the lock belongs to the open file description.
    #[test]
    fn reservation_locks_renames_and_refuses_a_stale_partial() {
        let d = tmp("lock");
        let out = d.join("run.mcap");
        std::fs::write(&out, b"earlier good log").unwrap();
        let r = Reserved::reserve(&out, false).unwrap();
        assert!(matches!(
            Reserved::reserve(&out, false),
            Err(ReserveError::InUse { .. })
        ));
        use std::io::Write;
        r.file().write_all(b"new").unwrap();
        // Until the commit, the earlier file is untouched.
        assert_eq!(std::fs::read(&out).unwrap(), b"earlier good log");
        r.commit().unwrap();
        assert_eq!(std::fs::read(&out).unwrap(), b"new");
        assert!(!partial_path(&out).exists());
        // A killed run: a non-empty .partial, nobody holding it.
        std::fs::write(partial_path(&out), b"chunks").unwrap();
        assert!(matches!(
            Reserved::reserve(&out, false),
            Err(ReserveError::Stale { .. })
        ));
        assert_eq!(
            std::fs::read(partial_path(&out)).unwrap(),
            b"chunks",
            "a refused reservation does not touch the .partial"
        );
        let r = Reserved::reserve(&out, true).unwrap();
        assert_eq!(r.file().metadata().unwrap().len(), 0);
        r.abandon();
        assert!(!partial_path(&out).exists());
        assert!(matches!(
            Reserved::reserve(&d, false),
            Err(ReserveError::NotRegular { .. })
        ));
        let _ = std::fs::remove_dir_all(&d);
    }

    /// The directory lock is exclusive while held and free once dropped; `write_atomic` leaves
    /// the content and no `.partial`. Validated against flock(2): a second open file
    /// description cannot take the lock.
    #[test]
    fn dir_lock_is_exclusive_and_write_atomic_renames() {
        let d = tmp("dirlock");
        let l = lock_dir(&d).unwrap();
        assert!(lock_dir(&d).unwrap_err().to_string().contains("in use"));
        drop(l);
        let _again = lock_dir(&d).unwrap();
        let f = d.join("report.md");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        assert!(!partial_path(&f).exists());
        assert!(
            write_atomic(&d, b"x").is_err(),
            "a directory is not overwritten"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    /// `write_through_partial` hands the writer `NAME.partial.EXT` (the extension kept last),
    /// renames it on success and leaves neither it nor a changed earlier file on failure.
    /// Validated against rename(2): the final name holds either the earlier or the new content.
    #[test]
    fn write_through_partial_renames_on_success_and_cleans_up_on_failure() {
        let d = tmp("through");
        let f = d.join("plot.png");
        assert_eq!(partial_keeping_extension(&f), d.join("plot.partial.png"));
        assert_eq!(
            partial_keeping_extension(&d.join("noext")),
            d.join("noext.partial")
        );
        write_through_partial(&f, |p| {
            assert_eq!(p, d.join("plot.partial.png"));
            std::fs::write(p, b"first")
        })
        .unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"first");
        assert!(!d.join("plot.partial.png").exists());
        let e = write_through_partial(&f, |p| {
            std::fs::write(p, b"half").unwrap();
            Err("disk full")
        })
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("plot.partial.png")
                && e.contains("disk full")
                && e.contains("plot.png not written"),
            "{e}"
        );
        assert_eq!(
            std::fs::read(&f).unwrap(),
            b"first",
            "the earlier file is untouched"
        );
        assert!(
            !d.join("plot.partial.png").exists(),
            "a failed write leaves no temporary file"
        );
        assert!(
            write_through_partial(&d, |p| std::fs::write(p, b"x")).is_err(),
            "a directory is not overwritten"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    /// An empty `.partial` that is a hard link to another file is refused, and
    /// that file is left as it was (on 8d33ade it was reused and the run's log went into it); a
    /// symbolic link in its place is refused too.
    #[test]
    fn a_partial_that_links_to_another_file_is_refused() {
        let d = tmp("linked");
        std::fs::create_dir_all(&d).unwrap();
        let victim = d.join("victim");
        std::fs::write(&victim, b"").unwrap();
        let out = d.join("run.mcap");
        std::fs::hard_link(&victim, partial_path(&out)).unwrap();
        let e = Reserved::reserve(&out, false).unwrap_err();
        assert!(matches!(e, ReserveError::Linked { links: 2, .. }), "{e}");
        assert!(e.to_string().contains("hard link"), "{e}");
        std::fs::remove_file(partial_path(&out)).unwrap();
        std::os::unix::fs::symlink(&victim, partial_path(&out)).unwrap();
        let e = Reserved::reserve(&out, false).unwrap_err();
        assert!(matches!(e, ReserveError::NotRegular { .. }), "{e}");
        assert_eq!(std::fs::read(&victim).unwrap(), b"");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// `x`, `./x`, `sub/../x` and a symbolic link to `x` are the same file; `y` is not.
    #[test]
    fn same_file_sees_through_dots_and_links() {
        let d = tmp("same");
        let x = d.join("x");
        std::fs::write(&x, b"1").unwrap();
        std::fs::create_dir_all(d.join("sub")).unwrap();
        std::os::unix::fs::symlink(&x, d.join("link")).unwrap();
        std::fs::hard_link(&x, d.join("hard")).unwrap();
        assert!(same_file(&x, &d.join("sub/../x")));
        assert!(same_file(&x, &d.join("link")));
        assert!(same_file(&x, &d.join("hard")));
        assert!(
            same_file(&d.join("new"), &d.join("sub/../new")),
            "not-yet-existing files compare by directory and name"
        );
        assert!(!same_file(&x, &d.join("y")));
        let _ = std::fs::remove_dir_all(&d);
    }
}
