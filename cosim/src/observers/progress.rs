//! The run's progress on stderr: a bar when stderr is a terminal, else (piped, in CI, under a
//! batch system) a line every few seconds — steps, simulated time, real-time factor, time left —
//! so that a long run is never minutes of silence; [`Progress::quiet`] prints nothing.
//!
//! The line interval is [`LINE_INTERVAL`], or `YAWDAMP_PROGRESS_INTERVAL_S` seconds when set (a
//! positive number; for tests and for logs that want more or fewer lines).

use crate::observers::{Observer, Outcome, RunInfo, StepRecord};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// The interval of the progress lines when stderr is not a terminal.
pub const LINE_INTERVAL: Duration = Duration::from_secs(5);

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// A bar if stderr is a terminal, lines otherwise.
    Auto,
    /// Nothing.
    Quiet,
}

/// The progress lines of a run whose stderr is not a terminal.
#[derive(Debug)]
struct Lines {
    name: String,
    steps: u64,
    dt_s: f64,
    interval: Duration,
    started: Instant,
    last: Instant,
}

impl Lines {
    fn line(&self, done: u64) -> String {
        let wall = self.started.elapsed().as_secs_f64();
        let sim = done as f64 * self.dt_s;
        let left = if done > 0 {
            format!(
                ", ~{:.0} s left",
                wall / done as f64 * (self.steps - done.min(self.steps)) as f64
            )
        } else {
            String::new()
        };
        format!(
            "progress: `{}` step {done} of {} ({:.1} %), t = {sim:.3} s of {:.3} s, {:.2}x real time{left}",
            self.name,
            self.steps,
            100.0 * done as f64 / self.steps.max(1) as f64,
            self.steps as f64 * self.dt_s,
            if wall > 0.0 { sim / wall } else { 0.0 },
        )
    }
}

/// Shows the run's progress (see the module doc).
#[derive(Debug)]
pub struct Progress {
    mode: Mode,
    bar: Option<ProgressBar>,
    lines: Option<Lines>,
}

impl Default for Progress {
    fn default() -> Self {
        Self::new()
    }
}

impl Progress {
    /// A bar on a terminal, a line every [`LINE_INTERVAL`] otherwise.
    pub fn new() -> Self {
        Self {
            mode: Mode::Auto,
            bar: None,
            lines: None,
        }
    }

    /// No progress output (`--quiet`).
    pub fn quiet() -> Self {
        Self {
            mode: Mode::Quiet,
            ..Self::new()
        }
    }
}

fn interval() -> Duration {
    std::env::var("YAWDAMP_PROGRESS_INTERVAL_S")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|s| s.is_finite() && *s > 0.0)
        .map(Duration::from_secs_f64)
        .unwrap_or(LINE_INTERVAL)
}

impl Observer for Progress {
    fn start(&mut self, info: &RunInfo) {
        if self.mode == Mode::Quiet {
            return;
        }
        if !std::io::stderr().is_terminal() {
            let now = Instant::now();
            self.lines = Some(Lines {
                name: info.name.clone(),
                steps: info.clock.steps,
                dt_s: info.clock.dt.as_secs_f64(),
                interval: interval(),
                started: now,
                last: now,
            });
            return;
        }
        let bar = ProgressBar::new(info.clock.steps);
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} {msg} [{bar:40}] {pos}/{len} steps, {elapsed} elapsed, ~{eta} left",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        bar.set_message(info.name.clone());
        self.bar = Some(bar);
    }
    fn step(&mut self, record: &StepRecord) {
        if !record.step.is_multiple_of(64) {
            return;
        }
        if let Some(b) = &self.bar {
            b.set_position(record.step + 1);
        }
        if let Some(l) = &mut self.lines
            && l.last.elapsed() >= l.interval
        {
            l.last = Instant::now();
            eprintln!("{}", l.line(record.step + 1));
        }
    }
    fn finish(&mut self, outcome: &Outcome) {
        if let Some(b) = self.bar.take() {
            b.set_position(outcome.steps());
            b.finish_and_clear();
        }
        self.lines = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The line's numbers from its inputs: 1000 of 4000 steps of 1 ms after 0.5 s of wall time
    /// is 25 %, t = 1 s of 4 s, 2x real time, 1.5 s left (the rate so far).
    #[test]
    fn a_progress_line_says_where_the_run_is_and_how_fast() {
        let now = Instant::now();
        let l = Lines {
            name: "r".into(),
            steps: 4000,
            dt_s: 1e-3,
            interval: LINE_INTERVAL,
            started: now - Duration::from_millis(500),
            last: now,
        };
        let s = l.line(1000);
        assert!(
            s.starts_with("progress: `r` step 1000 of 4000 (25.0 %), t = 1.000 s of 4.000 s, "),
            "{s}"
        );
        let rtf: f64 = s
            .split(", ")
            .nth(2)
            .unwrap()
            .trim_end_matches("x real time")
            .parse()
            .unwrap();
        assert!((rtf - 2.0).abs() < 0.05, "{s}");
        let left: f64 = s
            .rsplit('~')
            .next()
            .unwrap()
            .trim_end_matches(" s left")
            .parse()
            .unwrap();
        assert!((left - 1.5).abs() <= 0.5, "{s}");
    }
}
