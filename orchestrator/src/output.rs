//! Standard output of the CLI. Every subcommand prints its results through [`out!`] /
//! [`out_raw!`] so that a closed pipe (`orchestrator bench | head`) is a clean end of output,
//! not a panic: `println!` panics on `EPIPE` because Rust ignores `SIGPIPE`. After the reader
//! has gone, further output is dropped and the command finishes its work (files, cleanup of its
//! processes) with its own exit status. Any other write error is reported once on stderr and
//! makes the command exit 1 ([`failed`]).

use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Standard output is gone (closed pipe or write error): print nothing more.
static CLOSED: AtomicBool = AtomicBool::new(false);
/// A write error other than a closed pipe happened.
static FAILED: AtomicBool = AtomicBool::new(false);

/// Writes `args` to standard output and flushes, so that a closed pipe is seen here.
pub fn write(args: std::fmt::Arguments<'_>) {
    if CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args).and_then(|()| out.flush()) {
        CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != ErrorKind::BrokenPipe {
            FAILED.store(true, Ordering::Relaxed);
            eprintln!("error: cannot write to standard output: {e}");
        }
    }
}

/// Whether writing to standard output failed for a reason other than a closed pipe.
pub fn failed() -> bool {
    FAILED.load(Ordering::Relaxed)
}

/// `println!` through [`write`].
macro_rules! out {
    () => {
        $crate::output::write(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::write(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `print!` through [`write`].
macro_rules! out_raw {
    ($($arg:tt)*) => {
        $crate::output::write(format_args!($($arg)*))
    };
}
