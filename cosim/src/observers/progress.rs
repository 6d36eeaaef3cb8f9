//! A progress bar observer (stderr, only when it is a terminal): steps done, simulated time,
//! estimated time left.

use crate::observers::{Observer, Outcome, RunInfo, StepRecord};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// Shows the run's progress; a no-op when stderr is not a terminal.
#[derive(Debug, Default)]
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    pub fn new() -> Self {
        Self { bar: None }
    }
}

impl Observer for Progress {
    fn start(&mut self, info: &RunInfo) {
        if !std::io::stderr().is_terminal() {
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
        if let Some(b) = &self.bar
            && record.step.is_multiple_of(64)
        {
            b.set_position(record.step + 1);
        }
    }
    fn finish(&mut self, outcome: &Outcome) {
        if let Some(b) = self.bar.take() {
            b.set_position(outcome.steps());
            b.finish_and_clear();
        }
    }
}
