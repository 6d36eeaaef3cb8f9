//! A small parallel job pool for studies and benches: up to `jobs` runs at a time, each with its
//! own run id; a failed job is reported with its error and does not stop the others; a progress
//! bar (on a terminal) shows done / running / failed and the time left.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The default number of parallel jobs: the core count.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Runs `f(i)` for every `i < n` on up to `jobs` threads and returns the results in order.
/// `label(i)` names job i in the progress line.
pub fn run_parallel<T: Send, E: Send + std::fmt::Display>(
    n: usize,
    jobs: usize,
    what: &str,
    label: impl Fn(usize) -> String + Sync,
    f: impl Fn(usize) -> Result<T, E> + Sync,
) -> Vec<Result<T, E>> {
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let t0 = std::time::Instant::now();
    let running = AtomicUsize::new(0);
    let failed = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<T, E>>>> = Mutex::new((0..n).map(|_| None).collect());
    let bar = if std::io::stderr().is_terminal() {
        let b = ProgressBar::new(n as u64);
        b.set_style(ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} done, {elapsed} elapsed, ~{eta} left").unwrap_or_else(|_| ProgressStyle::default_bar()).progress_chars("=> "));
        Some(b)
    } else {
        None
    };
    let update = |bar: &Option<ProgressBar>| {
        if let Some(b) = bar {
            b.set_message(format!("{what}: {} running, {} failed", running.load(Ordering::Relaxed), failed.load(Ordering::Relaxed)));
        }
    };
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1).min(n.max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    running.fetch_add(1, Ordering::Relaxed);
                    update(&bar);
                    let tj = std::time::Instant::now();
                    let r = f(i);
                    running.fetch_sub(1, Ordering::Relaxed);
                    let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
                    let progress = progress_line(k, n, tj.elapsed().as_secs_f64(), t0.elapsed().as_secs_f64());
                    if let Err(e) = &r {
                        failed.fetch_add(1, Ordering::Relaxed);
                        let msg = format!("{what} {}: failed: {e}", label(i));
                        match &bar {
                            Some(b) => b.println(msg),
                            None => eprintln!("{progress} {msg}"),
                        }
                    } else if bar.is_none() {
                        eprintln!("{progress} {what} {}: done", label(i));
                    }
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                    update(&bar);
                    results.lock().expect("results lock")[i] = Some(r);
                }
            });
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    results.into_inner().expect("results lock").into_iter().map(|r| r.expect("every job ran")).collect()
}

/// The head of a progress line without a terminal: `[k/n] 2.3 s · ETA 30 s` (the job's own
/// time, and the time left at the mean rate so far).
pub fn progress_line(k: usize, n: usize, job_s: f64, elapsed_s: f64) -> String {
    let left = n.saturating_sub(k);
    let eta = if k == 0 { 0.0 } else { elapsed_s / k as f64 * left as f64 };
    format!("[{k}/{n}] {job_s:.1} s · ETA {eta:.0} s ·")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 of 12 done in 30 s: 9 left at 10 s each.
    #[test]
    fn progress_line_gives_the_count_and_the_time_left() {
        assert_eq!(progress_line(3, 12, 2.34, 30.0), "[3/12] 2.3 s · ETA 90 s ·");
        assert_eq!(progress_line(12, 12, 1.0, 60.0), "[12/12] 1.0 s · ETA 0 s ·");
    }

    #[test]
    fn results_keep_their_order_and_failures_do_not_stop_the_others() {
        let r = run_parallel(20, 3, "job", |i| i.to_string(), |i| if i % 7 == 3 { Err(format!("bad {i}")) } else { Ok(i * 2) });
        assert_eq!(r.len(), 20);
        for (i, x) in r.iter().enumerate() {
            match x {
                Ok(v) => assert_eq!(*v, i * 2),
                Err(e) => assert_eq!(e, &format!("bad {i}")),
            }
        }
        assert_eq!(r.iter().filter(|x| x.is_err()).count(), 3);
    }
}
