//! A small parallel job pool for studies and benches: up to `jobs` runs at a time, each with its
//! own run id; a failed job is reported with its error and does not stop the others; a progress
//! bar (on a terminal) shows done / running / failed and the time left.
//!
//! When there are at least as many CPUs as workers (and more than one worker), each worker
//! thread is pinned to a CPU of its own before it takes its first job, so a multi-process run's
//! processes (and its log writer thread), which inherit the mask of the thread that starts them,
//! stay on one CPU: two runs of six processes each then do not spin against each other across
//! both CPUs (measured, BENCHMARKS.md: two default runs side by side take 12–13 s each pinned,
//! 17 s each left to the scheduler).

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The default number of parallel jobs: the core count.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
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
        b.set_style(
            ProgressStyle::with_template(
                "{msg} [{bar:30}] {pos}/{len} done, {elapsed} elapsed, ~{eta} left",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        Some(b)
    } else {
        None
    };
    let update = |bar: &Option<ProgressBar>| {
        if let Some(b) = bar {
            b.set_message(format!(
                "{what}: {} running, {} failed",
                running.load(Ordering::Relaxed),
                failed.load(Ordering::Relaxed)
            ));
        }
    };
    let workers = jobs.max(1).min(n.max(1));
    let cpus = worker_cpus(workers, &cosim::participant::placement::allowed_cpus());
    std::thread::scope(|s| {
        for w in 0..workers {
            let cpu = cpus.get(w).copied();
            let (next, finished, running, failed, results, bar, update, label, f) = (
                &next, &finished, &running, &failed, &results, &bar, &update, &label, &f,
            );
            s.spawn(move || {
                if let Some(c) = cpu {
                    // Best effort: a refused mask leaves the worker where the scheduler puts it.
                    let _ = cosim::participant::placement::pin(0, &[c]);
                }
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    running.fetch_add(1, Ordering::Relaxed);
                    update(bar);
                    let tj = std::time::Instant::now();
                    let r = f(i);
                    running.fetch_sub(1, Ordering::Relaxed);
                    let k = finished.fetch_add(1, Ordering::Relaxed) + 1;
                    let progress =
                        progress_line(k, n, tj.elapsed().as_secs_f64(), t0.elapsed().as_secs_f64());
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
                    update(bar);
                    results.lock().expect("results lock")[i] = Some(r);
                }
            });
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    results
        .into_inner()
        .expect("results lock")
        .into_iter()
        .map(|r| r.expect("every job ran"))
        .collect()
}

/// The CPU of each of `workers` worker threads, from the CPUs `allowed`: one each when there are
/// at least as many CPUs as workers and more than one worker, otherwise none (not pinned).
pub fn worker_cpus(workers: usize, allowed: &[usize]) -> Vec<usize> {
    if workers > 1 && allowed.len() >= workers {
        allowed[..workers].to_vec()
    } else {
        vec![]
    }
}

/// The head of a progress line without a terminal: `[k/n] 2.3 s · ETA 30 s` (the job's own
/// time, and the time left at the mean rate so far).
pub fn progress_line(k: usize, n: usize, job_s: f64, elapsed_s: f64) -> String {
    let left = n.saturating_sub(k);
    let eta = if k == 0 {
        0.0
    } else {
        elapsed_s / k as f64 * left as f64
    };
    format!("[{k}/{n}] {job_s:.1} s · ETA {eta:.0} s ·")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 of 12 done in 30 s: 9 left at 10 s each.
    #[test]
    fn progress_line_gives_the_count_and_the_time_left() {
        assert_eq!(
            progress_line(3, 12, 2.34, 30.0),
            "[3/12] 2.3 s · ETA 90 s ·"
        );
        assert_eq!(
            progress_line(12, 12, 1.0, 60.0),
            "[12/12] 1.0 s · ETA 0 s ·"
        );
    }

    /// One CPU per worker only when each can have its own; a single worker is never pinned.
    #[test]
    fn workers_get_a_cpu_each_only_when_there_are_enough() {
        assert_eq!(worker_cpus(2, &[0, 1]), vec![0, 1]);
        assert_eq!(worker_cpus(2, &[4, 6, 7]), vec![4, 6]);
        assert!(worker_cpus(3, &[0, 1]).is_empty());
        assert!(worker_cpus(1, &[0, 1]).is_empty());
    }

    /// With two workers on a machine of two or more CPUs, every job runs on one CPU, and the two
    /// workers on different ones (the kernel's own record of each thread's mask).
    #[test]
    fn each_worker_runs_its_jobs_on_a_cpu_of_its_own() {
        let allowed = cosim::participant::placement::allowed_cpus();
        if allowed.len() < 2 {
            eprintln!("skipped: {} CPU(s) allowed", allowed.len());
            return;
        }
        let masks = run_parallel(
            8,
            2,
            "job",
            |i| i.to_string(),
            |_| {
                // Long enough that both workers take jobs.
                std::thread::sleep(std::time::Duration::from_millis(20));
                Ok::<_, String>(cosim::participant::placement::allowed_cpus())
            },
        );
        let masks: Vec<Vec<usize>> = masks.into_iter().map(Result::unwrap).collect();
        assert!(masks.iter().all(|m| m.len() == 1), "{masks:?}");
        let mut used: Vec<usize> = masks.iter().map(|m| m[0]).collect();
        used.sort_unstable();
        used.dedup();
        assert_eq!(used, allowed[..2].to_vec(), "{masks:?}");
    }

    #[test]
    fn results_keep_their_order_and_failures_do_not_stop_the_others() {
        let r = run_parallel(
            20,
            3,
            "job",
            |i| i.to_string(),
            |i| {
                if i % 7 == 3 {
                    Err(format!("bad {i}"))
                } else {
                    Ok(i * 2)
                }
            },
        );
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
