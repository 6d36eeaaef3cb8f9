//! `orchestrator export RUN.mcap`: the log's channels as CSV or Parquet tables.

use crate::cli::ExportArgs;
use crate::commands::bad_input;
use orchestrator::reports::export::{ExportError, export};
use std::process::ExitCode;

pub(crate) fn run(a: ExportArgs) -> anyhow::Result<ExitCode> {
    let started = std::time::Instant::now();
    match export(&a.mcap, &a.topics, a.format, &a.out) {
        Ok(tables) => {
            for t in &tables {
                if t.rows == 0 {
                    eprintln!("{}: no messages, no table", t.topic);
                } else {
                    eprintln!(
                        "wrote {} ({} rows × {} columns, {})",
                        t.file.display(),
                        t.rows,
                        t.columns,
                        t.topic
                    );
                }
            }
            eprintln!(
                "wrote {} and {} ({:.1} s)",
                a.out.join("columns.csv").display(),
                a.out.join("metadata.csv").display(),
                started.elapsed().as_secs_f64()
            );
            Ok(ExitCode::SUCCESS)
        }
        // Bad input (exit 2): the log cannot be read or a topic is not in it.
        Err(e @ (ExportError::Log(_) | ExportError::UnknownTopic { .. })) => Ok(bad_input(e)),
        Err(e @ ExportError::Write { .. }) => {
            eprintln!("error: {}", crate::output::clean_message(&e.to_string()));
            Ok(ExitCode::FAILURE)
        }
    }
}
