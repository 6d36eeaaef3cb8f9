//! Validation of configuration values with errors that name the field and the value.
//!
//! Every parameter struct of the project implements [`Validate`]; the orchestrator validates a
//! whole scenario before it spawns any process and reports the first bad field as
//! `dampers.front-left.damping_ns_per_m = -800000: must be > 0`.
//!
//! The same checks also say what they accept: [`record_ranges`] runs a validation and returns
//! the range each single-value check ([`positive`], [`non_negative`], [`in_range`], [`finite`])
//! accepted, so that a description of the parameters (the `min` and `max` of an exported FMU's
//! model description) comes from the code that refuses a bad value, not from a second list.

use std::cell::RefCell;
use thiserror::Error;

/// A bad configuration value: `field` is the dotted path from the file's root.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{field} = {value}: {reason}")]
pub struct ConfigError {
    pub field: String,
    pub value: String,
    pub reason: String,
}

impl ConfigError {
    pub fn new(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// A parameter set that can check itself. `path` is the dotted prefix of its fields.
pub trait Validate {
    fn validate(&self, path: &str) -> Result<(), ConfigError>;
}

/// Joins a path prefix and a field name.
pub fn join(path: &str, field: &str) -> String {
    if path.is_empty() {
        field.to_string()
    } else {
        format!("{path}.{field}")
    }
}

/// The values one check accepts for a field (recorded by [`record_ranges`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Range {
    /// Dotted path of the field, as in [`ConfigError::field`] (`rebound_valves[0].preload_n`).
    pub field: String,
    /// Smallest accepted value (`-∞`: none); with `min_exclusive` the value itself is refused.
    pub min: f64,
    pub min_exclusive: bool,
    /// Largest accepted value (`+∞`: none).
    pub max: f64,
}

thread_local! {
    /// The ranges of the checks run inside [`record_ranges`] on this thread (`None` outside).
    static RECORDED: RefCell<Option<Vec<Range>>> = const { RefCell::new(None) };
}

fn record(path: &str, field: &str, min: f64, min_exclusive: bool, max: f64) {
    RECORDED.with(|r| {
        if let Some(v) = r.borrow_mut().as_mut() {
            v.push(Range {
                field: join(path, field),
                min,
                min_exclusive,
                max,
            });
        }
    });
}

/// Runs `check` (a [`Validate::validate`] call) and returns its result with the range of every
/// single-value check it ran, in call order. A validation stops at its first error, so the list
/// is complete only for a valid parameter set; checks written by hand (`ConfigError::new` after
/// comparing two fields) record nothing. Nested calls are not supported (the inner one takes the
/// ranges).
pub fn record_ranges<T>(check: impl FnOnce() -> T) -> (T, Vec<Range>) {
    let previous = RECORDED.with(|r| r.borrow_mut().replace(Vec::new()));
    let out = check();
    let ranges = RECORDED.with(|r| std::mem::replace(&mut *r.borrow_mut(), previous));
    (out, ranges.unwrap_or_default())
}

/// `value` must be finite and > 0.
pub fn positive(path: &str, field: &str, value: f64) -> Result<(), ConfigError> {
    record(path, field, 0.0, true, f64::INFINITY);
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            join(path, field),
            value,
            "must be a finite number > 0",
        ))
    }
}

/// `value` must be finite and >= 0.
pub fn non_negative(path: &str, field: &str, value: f64) -> Result<(), ConfigError> {
    record(path, field, 0.0, false, f64::INFINITY);
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(
            join(path, field),
            value,
            "must be a finite number >= 0",
        ))
    }
}

/// `value` must be finite.
pub fn finite(path: &str, field: &str, value: f64) -> Result<(), ConfigError> {
    record(path, field, f64::NEG_INFINITY, false, f64::INFINITY);
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(
            join(path, field),
            value,
            "must be a finite number",
        ))
    }
}

/// `value` must lie in `[lo, hi]` (and be finite).
pub fn in_range(path: &str, field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    record(path, field, lo, false, hi);
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ConfigError::new(
            join(path, field),
            value,
            format!("must lie in [{lo}, {hi}]"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_dotted_field_and_the_value() {
        let e = positive("dampers.front-left", "damping_ns_per_m", -5.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "dampers.front-left.damping_ns_per_m = -5: must be a finite number > 0"
        );
        assert!(
            positive("", "x", f64::NAN)
                .unwrap_err()
                .to_string()
                .starts_with("x = NaN")
        );
        assert!(non_negative("a", "b", 0.0).is_ok());
        assert!(in_range("a", "b", 2.0, 0.0, 1.0).is_err());
    }

    /// The recorder returns what each check accepts, by dotted field, and nothing outside it.
    #[test]
    fn recorded_ranges_are_what_the_checks_accept() {
        let (r, ranges) = record_ranges(|| {
            positive("a", "p", 1.0)?;
            non_negative("a", "n", 0.0)?;
            in_range("", "r", 0.5, 0.1, 2.0)?;
            finite("b", "f", -3.0)
        });
        assert!(r.is_ok());
        let f = |field: &str, min, min_exclusive, max| Range {
            field: field.into(),
            min,
            min_exclusive,
            max,
        };
        assert_eq!(
            ranges,
            vec![
                f("a.p", 0.0, true, f64::INFINITY),
                f("a.n", 0.0, false, f64::INFINITY),
                f("r", 0.1, false, 2.0),
                f("b.f", f64::NEG_INFINITY, false, f64::INFINITY),
            ]
        );
        // Each recorded range refuses what lies outside it and accepts its ends as stated.
        assert!(positive("a", "p", 0.0).is_err() && in_range("", "r", 2.0, 0.1, 2.0).is_ok());
        // Outside `record_ranges` nothing is kept.
        let _ = positive("a", "p", 1.0);
        assert!(record_ranges(|| ()).1.is_empty());
    }
}
