//! `orchestrator diff A B`: two runs or two studies compared; exit 0 same, 1 different, 2 bad
//! input.

use crate::cli::DiffArgs;
use crate::commands::bad_input;
use orchestrator::reports::diff::{Difference, diff};
use std::process::ExitCode;

/// `1.23e-4` style for differences, the values as logged.
fn short(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        format!("{x:.6}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{x:.3e}")
    }
}

fn line(d: &Difference) -> String {
    let mut s = format!("  {}: A {} · B {}", d.item, d.a, d.b);
    if let Some(delta) = d.delta {
        s.push_str(&format!(" · B − A {}", short(delta)));
    }
    if let Some(r) = d.relative.filter(|r| r.is_finite()) {
        s.push_str(&format!(" ({r:.3e} relative)"));
    }
    if let Some(rms) = d.rms {
        s.push_str(&format!(" · rms {}", short(rms)));
    }
    if let Some(at) = &d.at {
        s.push_str(&format!(" · largest at {at}"));
    }
    s
}

pub(crate) fn run(a: DiffArgs) -> anyhow::Result<ExitCode> {
    let report = match diff(&a.a, &a.b, a.tolerance, a.signals) {
        Ok(r) => r,
        Err(e) => return Ok(bad_input(e)),
    };
    out!("A: {}", a.a.display());
    out!("B: {}", a.b.display());
    let mut differing = 0;
    for s in &report.sections {
        let note = if s.note.is_empty() {
            String::new()
        } else {
            format!(", {}", s.note)
        };
        if s.differences.is_empty() {
            out!("{}: same ({} compared{note})", s.name, s.compared);
            continue;
        }
        differing += 1;
        out!(
            "{}: {} differ ({} compared{note}):",
            s.name,
            s.differences.len(),
            s.compared
        );
        for d in s.differences.iter().take(a.max_lines) {
            out!("{}", line(d));
        }
        if s.differences.len() > a.max_lines {
            out!(
                "  … and {} more (--max-lines)",
                s.differences.len() - a.max_lines
            );
        }
    }
    let tol = if a.tolerance == 0.0 {
        "exactly".to_string()
    } else {
        format!("within a relative tolerance of {}", a.tolerance)
    };
    if report.same() {
        out!("same: every compared value equal {tol}");
        Ok(ExitCode::SUCCESS)
    } else {
        out!(
            "different: {differing} of {} sections differ (compared {tol})",
            report.sections.len()
        );
        Ok(ExitCode::FAILURE)
    }
}
