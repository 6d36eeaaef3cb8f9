//! `orchestrator recover BROKEN.mcap [-o FIXED.mcap]`: rebuilds a valid MCAP from the log of a
//! killed run. The recovery itself is
//! [`cosim::observers::mcap_recover`]; here the arguments are checked, the output reserved
//! (written under its `.partial` name, renamed when whole) and the result printed.

use crate::cli::RecoverArgs;
use crate::commands::bad_input;
use cosim::observers::mcap_recover::{RecoverError, recover_into};
use cosim::outfile::{Reserved, same_file};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `RUN.mcap.partial` / `RUN.mcap` → `RUN.recovered.mcap`.
fn default_out(p: &Path) -> PathBuf {
    let name = p
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name.strip_suffix(".partial").unwrap_or(&name);
    let stem = stem.strip_suffix(".mcap").unwrap_or(stem);
    p.with_file_name(format!("{stem}.recovered.mcap"))
}

pub(crate) fn run(a: RecoverArgs) -> anyhow::Result<ExitCode> {
    let out = a.out.clone().unwrap_or_else(|| default_out(&a.mcap));
    if same_file(&a.mcap, &out) {
        return Ok(bad_input(format!(
            "-o {}: the same file as the input; the rebuilt log needs its own path",
            out.display()
        )));
    }
    if out.exists() {
        return Ok(bad_input(format!(
            "-o {}: exists; not overwritten (choose another path or remove it)",
            out.display()
        )));
    }
    // Opened, not read into memory: the recovery streams it.
    let input = match std::fs::metadata(&a.mcap) {
        Ok(m) if m.is_file() => match std::fs::File::open(&a.mcap) {
            Ok(f) => f,
            Err(e) => return Ok(bad_input(format!("{}: cannot read: {e}", a.mcap.display()))),
        },
        Ok(_) => {
            return Ok(bad_input(format!(
                "{}: not a regular file",
                a.mcap.display()
            )));
        }
        Err(e) => return Ok(bad_input(format!("{}: cannot read: {e}", a.mcap.display()))),
    };
    let res = match Reserved::reserve(&out, false) {
        Ok(r) => r,
        Err(e) => return Ok(bad_input(format!("-o: {e}"))),
    };
    let file = res.file().try_clone()?;
    let source = a.mcap.display().to_string();
    let rebuilt = recover_into(input, &source, file);
    match rebuilt {
        Ok(r) if r.messages.values().sum::<usize>() > 0 => {
            let partial = res.partial.clone();
            if let Err(e) = res.commit() {
                let _ = std::fs::remove_file(&partial);
                return Err(written_err(&out, e.to_string()));
            }
            eprintln!("recovered {} -> {}", a.mcap.display(), out.display());
            for (t, n) in &r.messages {
                let dropped = r
                    .dropped
                    .get(t)
                    .map(|d| format!(" ({d} of an incomplete step left out)"))
                    .unwrap_or_default();
                eprintln!("  {t}: {n} messages{dropped}");
            }
            if let Some(n) = r.steps {
                eprintln!(
                    "  whole steps: {n}{}",
                    if r.status_added {
                        " (a /run/status `failed` was added: the run's own was never written)"
                    } else {
                        ""
                    }
                );
            }
            eprintln!("  last log time: {:.6} s", r.last_log_time_ns as f64 * 1e-9);
            eprintln!(
                "  reading stopped at: {}",
                r.stopped
                    .as_deref()
                    .unwrap_or("the end of the data section (the file was whole)")
            );
            Ok(ExitCode::SUCCESS)
        }
        Ok(r) => {
            res.abandon();
            eprintln!(
                "error: {}: no message is readable ({} records read; {}); nothing written",
                a.mcap.display(),
                r.records,
                r.stopped.as_deref().unwrap_or("no data")
            );
            Ok(ExitCode::FAILURE)
        }
        Err(e @ RecoverError::NoRecord { .. }) => {
            res.abandon();
            eprintln!(
                "error: {}: nothing is readable: {e}; nothing written",
                a.mcap.display()
            );
            Ok(ExitCode::FAILURE)
        }
        // The output's fault (a full disk, …), not the input's (this was
        // reported as the input being unreadable).
        Err(e) => {
            res.abandon();
            Err(written_err(&out, e.to_string()))
        }
    }
}

/// A write error of the rebuilt log: the file and the OS error (exit 1, nothing left under its
/// name: the `.partial` is removed).
fn written_err(out: &Path, e: String) -> anyhow::Error {
    anyhow::anyhow!("{}: writing failed: {e}; nothing written", out.display())
}
