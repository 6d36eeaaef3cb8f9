//! Checks made before a run starts anything (issue 20): input files bounded and regular, the
//! contents of referenced files parsed, CLI names valid, outputs distinct from each other and
//! from the inputs. Every failure here is bad input (exit 2).

use crate::cli::IpcArgs;
pub(crate) use orchestrator::input::read_input;
#[cfg(test)]
use orchestrator::input::MAX_INPUT_BYTES;
use orchestrator::outfile::same_file;
use orchestrator::scenario::Scenario;
use std::path::{Path, PathBuf};
use vehicle_proc::wheelrail::track::IrregularitySource;

/// Longest `--run-id`, characters. ASSUMED: iceoryx2 node and service names (which embed the
/// run id with a role and a position, under the prefix) must fit in 255-byte file names; 64
/// leaves room for the rest.
pub(crate) const MAX_RUN_ID_CHARS: usize = 64;
/// Longest `--iox-prefix`, characters (ASSUMED, same reason as [`MAX_RUN_ID_CHARS`]).
pub(crate) const MAX_IOX_PREFIX_CHARS: usize = 32;

/// Reads and validates a scenario file ([`read_input`], then [`Scenario::parse`]).
pub(crate) fn load_scenario(path: &Path) -> Result<Scenario, String> {
    let text = read_input(path, "scenario file").map_err(|e| e.to_string())?;
    Scenario::parse(&text, &path.display().to_string()).map_err(|e| e.to_string())
}

/// A `--run-id` / `--iox-prefix` value: 1 to `max` ASCII letters, digits, `-` or `_` (what
/// iceoryx2 file names and the transport's service names accept, with a length bound).
fn check_name(option: &str, value: &str, max: usize) -> Result<(), String> {
    let n = value.chars().count();
    if n == 0 || n > max {
        return Err(format!("{option} {value:?}: must have 1 to {max} characters (has {n})"));
    }
    if let Some(c) = value.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_')) {
        return Err(format!("{option} {value:?}: the character {c:?} is not allowed (ASCII letters, digits, '-' and '_' only)"));
    }
    Ok(())
}

/// The CLI's process options: run id and iceoryx2 prefix valid, and (for a multi-process run)
/// the participant binaries present.
pub(crate) fn check_process_args(p: &IpcArgs, spawns: bool) -> Result<(), String> {
    if let Some(id) = &p.run_id {
        check_name("--run-id", id, MAX_RUN_ID_CHARS)?;
    }
    check_name("--iox-prefix", &p.iox_prefix, MAX_IOX_PREFIX_CHARS)?;
    transport::Ipc::new(p.run_id.as_deref().unwrap_or("check"), &p.iox_prefix).map_err(|e| format!("--iox-prefix {:?}: {e}", p.iox_prefix))?;
    if spawns {
        orchestrator::participant::runner::find_bin_dir(p.bin_dir.as_deref()).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The files a scenario reads (besides itself), with what they are; each one's content is
/// parsed here, before any process starts, with the parser the participant uses.
pub(crate) fn check_referenced_files(sc: &Scenario) -> Result<Vec<(String, PathBuf)>, String> {
    let mut files = Vec::new();
    if let Some(track) = sc.vehicle.track()
        && let Some(IrregularitySource::File { path, .. }) = &track.irregularity
    {
        let p = PathBuf::from(path);
        let text = read_input(&p, "irregularity file (vehicle.track.irregularity.path)").map_err(|e| e.to_string())?;
        vehicle_proc::wheelrail::irregularity::Irregularity::parse_csv(path, &text)
            .map_err(|e| format!("vehicle.track.irregularity.path = {path}: {e}"))?;
        files.push(("the irregularity file (vehicle.track.irregularity.path)".to_string(), p));
    }
    Ok(files)
}

/// `--metrics FILE` on a run too short for its metrics: the run gives
/// `steps − round(skip_initial_s / step)` samples, the Sperling index needs at least 2 (a record
/// shorter than `sperling_window_s` is one window over the whole record, so the window sets no
/// minimum; the Welch segment's 8 cover them), the Welch segment `max(8, round(welch_segment_s / step))` — the same counts as
/// `vehicle_proc::metrics` (`skipped_samples`, `sperling`, `welch_psd`; the streamed computation
/// counts alike). A shortfall only the end can see still fails the run with exit 1 and the reason.
pub(crate) fn check_metrics_feasible(sc: &Scenario, path: &Path) -> Result<(), String> {
    let o = &sc.metrics;
    let clock = sc.clock();
    let (dt, n) = (clock.dt.as_secs_f64(), clock.steps as usize);
    let skip = ((o.skip_initial_s / dt).round() as usize).min(n);
    let have = n - skip;
    // The Welch segment's at least 8 samples cover the Sperling index's 2.
    let need = ((o.welch_segment_s / dt).round() as usize).max(8);
    let what = format!("the Welch segment (metrics.welch_segment_s = {} s)", o.welch_segment_s);
    if have < need {
        let min_s = o.skip_initial_s + need as f64 * dt;
        return Err(format!(
            "metrics: --metrics {} cannot be written: run.duration_s = {} s leaves {have} samples after metrics.skip_initial_s = {} s, and {what} needs {need}; run at least {min_s} s (nothing was started)",
            path.display(),
            sc.run.duration_s,
            o.skip_initial_s
        ));
    }
    Ok(())
}

/// Every output distinct from every other output and from every input (the same file by
/// canonical path or inode).
pub(crate) fn check_distinct(outputs: &[(String, PathBuf)], inputs: &[(String, PathBuf)]) -> Result<(), String> {
    for (i, (oa, pa)) in outputs.iter().enumerate() {
        for (ob, pb) in &outputs[i + 1..] {
            if same_file(pa, pb) {
                return Err(format!("{oa} {} and {ob} {} are the same file: each output needs its own path", pa.display(), pb.display()));
            }
        }
        for (ib, pb) in inputs {
            if same_file(pa, pb) {
                return Err(format!("{oa} {} is {ib} {}: an output must not overwrite an input", pa.display(), pb.display()));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names iceoryx2 cannot hold (a '/', non-ASCII, over-long, empty) are refused; the
    /// shapes the project and its tests use pass. Validated against the transport's rule
    /// (ASCII letters, digits, '-', '_').
    #[test]
    fn run_ids_and_prefixes_are_checked() {
        assert!(check_name("--run-id", "t123-4-tag_x", 64).is_ok());
        for bad in ["a/b", "", "é", "a b", "x\u{1b}[31m", &"r".repeat(65)] {
            let e = check_name("--run-id", bad, 64).unwrap_err();
            assert!(e.starts_with("--run-id"), "{e}");
        }
    }

    /// A FIFO and `/dev/zero` are refused without being read (the test would hang otherwise),
    /// a file over the bound is refused by its size.
    #[test]
    fn non_regular_and_oversized_inputs_are_refused() {
        assert!(read_input(Path::new("/dev/zero"), "scenario file").unwrap_err().to_string().contains("not a regular file"));
        let d = std::env::temp_dir().join(format!("yawdamp-preflight-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let fifo = d.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        let ok = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
        if ok {
            assert!(read_input(&fifo, "scenario file").unwrap_err().to_string().contains("not a regular file"));
        } else {
            println!("SKIP FIFO case: mkfifo unavailable");
        }
        let big = d.join("big.toml");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_INPUT_BYTES + 1).unwrap();
        assert!(read_input(&big, "scenario file").unwrap_err().to_string().contains("more than the limit"));
        let _ = std::fs::remove_dir_all(&d);
    }
}
