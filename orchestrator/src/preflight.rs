//! Checks made before a run starts anything: input files bounded and regular, the
//! contents of referenced files parsed, CLI names valid, outputs distinct from each other and
//! from the inputs. Every failure here is bad input (exit 2): [`PreflightError`] names the
//! option or file and the value, and keeps its cause as `source()`.

use crate::input::{InputError, read_input};
use crate::runner::BinDirError;
use crate::scenario::{Scenario, ScenarioError};
use cosim::outfile::same_file;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::time::Duration;
use vehicle_proc::wheelrail::irregularity::IrregularityError;
use vehicle_proc::wheelrail::track::IrregularitySource;

/// Longest `--run-id`, characters. ASSUMED: iceoryx2 node and service names (which embed the
/// run id with a role and a position, under the prefix) must fit in 255-byte file names; 64
/// leaves room for the rest.
pub const MAX_RUN_ID_CHARS: usize = 64;
/// Longest `--iox-prefix`, characters (ASSUMED, same reason as [`MAX_RUN_ID_CHARS`]).
pub const MAX_IOX_PREFIX_CHARS: usize = 32;

/// Why a run (or study, bench, plan, report) is refused before it starts.
#[derive(Debug, thiserror::Error)]
pub enum PreflightError {
    /// A `--run-id` / `--iox-prefix` that is empty or too long.
    #[error("{option} {value:?}: must have 1 to {max} characters (has {chars})")]
    NameLength {
        option: String,
        value: String,
        max: usize,
        chars: usize,
    },
    /// A `--run-id` / `--iox-prefix` with a character iceoryx2 names do not take.
    #[error(
        "{option} {value:?}: the character {bad:?} is not allowed (ASCII letters, digits, '-' and '_' only)"
    )]
    NameCharacter {
        option: String,
        value: String,
        bad: char,
    },
    /// The transport refuses the prefix.
    #[error("--iox-prefix {prefix:?}: {source}")]
    IoxPrefix {
        prefix: String,
        source: transport::TransportError,
    },
    /// A live run under the same prefix has this run id.
    #[error(
        "--run-id {run_id:?}: a live run under --iox-prefix {prefix:?} has this run id; give another (or none: a generated one is unique)"
    )]
    RunIdInUse { run_id: String, prefix: String },
    /// The participant binaries are not found.
    #[error(transparent)]
    BinDir(#[from] BinDirError),
    /// An input file not read (not a regular file, over the size bound, not UTF-8, …).
    #[error(transparent)]
    Input(#[from] InputError),
    /// The scenario file does not parse or validate.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The irregularity file a scenario names does not parse.
    #[error("vehicle.track.irregularity.path = {path}: {source}")]
    Irregularity {
        path: String,
        source: IrregularityError,
    },
    /// `--metrics` on a run too short for its metrics.
    #[error(
        "metrics: --metrics {path} cannot be written: run.duration_s = {duration_s} s leaves {have} samples after metrics.skip_initial_s = {skip_initial_s} s, and {what} needs {need}; run at least {min_s} s (nothing was started)"
    )]
    MetricsTooShort {
        path: String,
        duration_s: f64,
        have: usize,
        skip_initial_s: f64,
        what: String,
        need: usize,
        min_s: f64,
    },
    /// Two outputs are the same file.
    #[error(
        "{option_a} {path_a} and {option_b} {path_b} are the same file: each output needs its own path"
    )]
    SameOutput {
        option_a: String,
        path_a: String,
        option_b: String,
        path_b: String,
    },
    /// An output is one of the inputs.
    #[error("{option} {path} is {input} {input_path}: an output must not overwrite an input")]
    OutputIsInput {
        option: String,
        path: String,
        input: String,
        input_path: String,
    },
    /// An FMU damper whose library does not load or instantiate (the probe's own message, the
    /// loader's or the FMU's).
    #[error("dampers.{position}.path = {path}: the FMU does not load: {message}")]
    FmuProbe {
        position: String,
        path: String,
        message: String,
    },
}

/// Longest wait for an FMU probe, s (ASSUMED: unpacking and instantiating an FMU takes 0.1 s for
/// ours and ≈ 1 s for a pythonfmu one, whose library starts a Python interpreter; 30 s leaves
/// room for a loaded machine without letting a library that hangs in `fmi2Instantiate` hold the
/// command).
pub const FMU_PROBE_TIMEOUT_S: u64 = 30;

/// Every FMU damper of the scenario unpacked, loaded and instantiated once, then freed, before
/// anything of the run starts: a library that cannot load (a missing shared library, a Python
/// runtime it does not find) is bad input naming the position, the file and the loader's
/// message, not a failure at the run's first step. A multi-process run probes in the damper
/// binary (`damper-proc --probe`, in `bin_dir`), the process that will host the FMU, so that no
/// foreign code is loaded into the orchestrator; an in-process run, which hosts the FMU itself,
/// builds the damper here. One probe per distinct configuration.
pub fn probe_fmu_dampers(
    sc: &Scenario,
    bin_dir: Option<&Path>,
    in_process: bool,
) -> Result<(), PreflightError> {
    let mut probed: Vec<String> = Vec::new();
    for p in sc.positions() {
        let Some(cfg @ damper_proc::DamperConfig::Fmu(fmu)) = sc.damper(p) else {
            continue;
        };
        let json = cfg.to_json();
        if probed.contains(&json) {
            continue;
        }
        let fail = |message: String| PreflightError::FmuProbe {
            position: p.name().into(),
            path: fmu.path.display().to_string(),
            message,
        };
        if in_process {
            drop(cfg.build().map_err(|e| fail(e.to_string()))?);
        } else {
            let bin = crate::runner::find_bin_dir(bin_dir)?.join("damper-proc");
            // The probe unpacks the FMU into a directory of its own (the run directory a damper
            // is given), removed here whatever the probe did, a killed one included.
            let dir = std::env::temp_dir().join(format!(
                "yawdamp-probe-{}-{}",
                std::process::id(),
                probed.len()
            ));
            std::fs::create_dir_all(&dir).map_err(|e| fail(format!("{}: {e}", dir.display())))?;
            let out = std::process::Command::new(&bin)
                .args(["--probe", "--run-id", "probe", "--position", p.name()])
                .args(["--config-json", &json])
                .env(schemas::RUN_DIR_ENV, &dir)
                .stdin(std::process::Stdio::null())
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .and_then(|child| {
                    wait_with_timeout(child, Duration::from_secs(FMU_PROBE_TIMEOUT_S))
                });
            let _ = std::fs::remove_dir_all(&dir);
            let out = out.map_err(|e| fail(format!("{}: {e}", bin.display())))?;
            let Some(out) = out else {
                return Err(fail(format!(
                    "loading and instantiating it took more than {FMU_PROBE_TIMEOUT_S} s (stopped)"
                )));
            };
            if !out.status.success() {
                let err = String::from_utf8_lossy(&out.stderr);
                // The probe's message without its `damper-proc <position>:` prefix.
                let prefix = format!("damper-proc {}: ", p.name());
                let msg = err
                    .lines()
                    .map(|l| l.strip_prefix(&prefix).unwrap_or(l))
                    .filter(|l| !l.trim().is_empty())
                    .collect::<Vec<_>>()
                    .join("; ");
                let how = out
                    .status
                    .signal()
                    .map(|sig| format!(" (the probe was killed by signal {sig})"))
                    .unwrap_or_default();
                return Err(fail(format!("{msg}{how}")));
            }
        }
        probed.push(json);
    }
    Ok(())
}

/// `child`'s output, or `None` (the child killed and reaped) when it runs longer than `timeout`.
/// Standard error is read on its own thread while waiting, so a chatty FMU cannot fill the pipe
/// and stall the probe.
fn wait_with_timeout(
    mut child: std::process::Child,
    timeout: Duration,
) -> std::io::Result<Option<std::process::Output>> {
    use std::io::Read;
    let mut stderr = child.stderr.take();
    let reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        if let Some(e) = stderr.as_mut() {
            let _ = e.read_to_end(&mut buf);
        }
        buf
    });
    let t0 = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait()? {
            break status;
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = reader.join().unwrap_or_default();
    Ok(Some(std::process::Output {
        status,
        stdout: Vec::new(),
        stderr,
    }))
}

/// Reads and validates a scenario file ([`read_input`], then [`Scenario::parse`]).
pub fn load_scenario(path: &Path) -> Result<Scenario, PreflightError> {
    let text = read_input(path, "scenario file")?;
    Ok(Scenario::parse(&text, &path.display().to_string())?)
}

/// A `--run-id` / `--iox-prefix` value: 1 to `max` ASCII letters, digits, `-` or `_` (what
/// iceoryx2 file names and the transport's service names accept, with a length bound).
fn check_name(option: &str, value: &str, max: usize) -> Result<(), PreflightError> {
    let chars = value.chars().count();
    if chars == 0 || chars > max {
        return Err(PreflightError::NameLength {
            option: option.into(),
            value: value.into(),
            max,
            chars,
        });
    }
    if let Some(bad) = value
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '-' || *c == '_'))
    {
        return Err(PreflightError::NameCharacter {
            option: option.into(),
            value: value.into(),
            bad,
        });
    }
    Ok(())
}

/// The process options of a run: run id and iceoryx2 prefix valid, and (`spawns`: a
/// multi-process run) the participant binaries present in `bin_dir` (or next to this
/// executable).
pub fn check_process_options(
    run_id: Option<&str>,
    iox_prefix: &str,
    bin_dir: Option<&Path>,
    spawns: bool,
) -> Result<(), PreflightError> {
    if let Some(id) = run_id {
        check_name("--run-id", id, MAX_RUN_ID_CHARS)?;
    }
    check_name("--iox-prefix", iox_prefix, MAX_IOX_PREFIX_CHARS)?;
    let ipc = transport::Ipc::new(run_id.unwrap_or("check"), iox_prefix).map_err(|source| {
        PreflightError::IoxPrefix {
            prefix: iox_prefix.into(),
            source,
        }
    })?;
    // A run id given twice under one prefix (the second run failed after it had
    // started, with iceoryx2's `ExceedsMaxSupportedPublishers`): refused while the first run's
    // orchestrator node is alive. A generated id is unique.
    if spawns
        && let Some(id) = run_id
        && ipc.live_node_exists(&transport::node_name(id, "orchestrator"))
    {
        return Err(PreflightError::RunIdInUse {
            run_id: id.into(),
            prefix: iox_prefix.into(),
        });
    }
    // Files of the run another user created beforehand (its wake segments are named by the run
    // id, the node counters by the prefix): refused here, naming the file and its owner, not at
    // the participant's start.
    if spawns {
        let mut names: Vec<&str> = schemas::Position::ALL.iter().map(|p| p.name()).collect();
        names.push("vehicle");
        ipc.check_run_files_own(&names)
            .map_err(|source| PreflightError::IoxPrefix {
                prefix: iox_prefix.into(),
                source,
            })?;
        crate::runner::find_bin_dir(bin_dir)?;
    }
    Ok(())
}

/// The files a scenario reads (besides itself), with what they are; each one's content is
/// parsed here, before any process starts, with the parser the participant uses.
pub fn check_referenced_files(sc: &Scenario) -> Result<Vec<(String, PathBuf)>, PreflightError> {
    let mut files = Vec::new();
    if let Some(track) = sc.vehicle.track()
        && let Some(IrregularitySource::File { path, .. }) = &track.irregularity
    {
        let p = PathBuf::from(path);
        let text = read_input(&p, "irregularity file (vehicle.track.irregularity.path)")?;
        vehicle_proc::wheelrail::irregularity::Irregularity::parse_csv(path, &text).map_err(
            |source| PreflightError::Irregularity {
                path: path.clone(),
                source,
            },
        )?;
        files.push((
            "the irregularity file (vehicle.track.irregularity.path)".to_string(),
            p,
        ));
    }
    Ok(files)
}

/// `--metrics FILE` on a run too short for its metrics: the run gives
/// `steps − round(skip_initial_s / step)` samples, the Sperling index needs at least 2 (a record
/// shorter than `sperling_window_s` is one window over the whole record, so the window sets no
/// minimum; the Welch segment's 8 cover them), the Welch segment `max(8, round(welch_segment_s / step))` — the same counts as
/// `vehicle_proc::metrics` (`skipped_samples`, `sperling`, `welch_psd`; the streamed computation
/// counts alike). A shortfall only the end can see still fails the run with exit 1 and the reason.
pub fn check_metrics_feasible(sc: &Scenario, path: &Path) -> Result<(), PreflightError> {
    let o = &sc.metrics;
    let clock = sc.clock();
    let (dt, n) = (clock.dt.as_secs_f64(), clock.steps as usize);
    let skip = ((o.skip_initial_s / dt).round() as usize).min(n);
    let have = n - skip;
    // The Welch segment's at least 8 samples cover the Sperling index's 2.
    let need = ((o.welch_segment_s / dt).round() as usize).max(8);
    if have < need {
        return Err(PreflightError::MetricsTooShort {
            path: path.display().to_string(),
            duration_s: sc.run.duration_s,
            have,
            skip_initial_s: o.skip_initial_s,
            what: format!(
                "the Welch segment (metrics.welch_segment_s = {} s)",
                o.welch_segment_s
            ),
            need,
            min_s: o.skip_initial_s + need as f64 * dt,
        });
    }
    Ok(())
}

/// Every output distinct from every other output and from every input (the same file by
/// canonical path or inode). Each is named by its option (or what it is) and its path.
pub fn check_distinct(
    outputs: &[(String, PathBuf)],
    inputs: &[(String, PathBuf)],
) -> Result<(), PreflightError> {
    for (i, (oa, pa)) in outputs.iter().enumerate() {
        for (ob, pb) in &outputs[i + 1..] {
            if same_file(pa, pb) {
                return Err(PreflightError::SameOutput {
                    option_a: oa.clone(),
                    path_a: pa.display().to_string(),
                    option_b: ob.clone(),
                    path_b: pb.display().to_string(),
                });
            }
        }
        for (ib, pb) in inputs {
            if same_file(pa, pb) {
                return Err(PreflightError::OutputIsInput {
                    option: oa.clone(),
                    path: pa.display().to_string(),
                    input: ib.clone(),
                    input_path: pb.display().to_string(),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::MAX_INPUT_BYTES;

    /// The names iceoryx2 cannot hold (a '/', non-ASCII, over-long, empty) are refused; the
    /// shapes the project and its tests use pass. Validated against the transport's rule
    /// (ASCII letters, digits, '-', '_').
    #[test]
    fn run_ids_and_prefixes_are_checked() {
        assert!(check_name("--run-id", "t123-4-tag_x", 64).is_ok());
        for bad in ["a/b", "", "é", "a b", "x\u{1b}[31m", &"r".repeat(65)] {
            let e = check_name("--run-id", bad, 64).unwrap_err().to_string();
            assert!(e.starts_with("--run-id"), "{e}");
        }
    }

    /// A FIFO and `/dev/zero` are refused without being read (the test would hang otherwise),
    /// a file over the bound is refused by its size.
    #[test]
    fn non_regular_and_oversized_inputs_are_refused() {
        assert!(
            read_input(Path::new("/dev/zero"), "scenario file")
                .unwrap_err()
                .to_string()
                .contains("not a regular file")
        );
        let d = std::env::temp_dir().join(format!("yawdamp-preflight-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let fifo = d.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        let ok = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            assert!(
                read_input(&fifo, "scenario file")
                    .unwrap_err()
                    .to_string()
                    .contains("not a regular file")
            );
        } else {
            println!("SKIP FIFO case: mkfifo unavailable");
        }
        let big = d.join("big.toml");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_INPUT_BYTES + 1).unwrap();
        assert!(
            read_input(&big, "scenario file")
                .unwrap_err()
                .to_string()
                .contains("more than the limit")
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
