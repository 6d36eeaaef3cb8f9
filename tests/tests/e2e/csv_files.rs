//! Every CSV the CLI writes, and every CSV shipped in `vehicle-proc/data/`, reads with typed
//! columns in Python's `csv` module and in `pandas.read_csv` with its defaults: one
//! header line, numbers in the numeric columns, no comment lines that would become rows of text.
//! Uses the venv's Python (`tests::python`); without one it prints SKIP and passes.

use std::path::{Path, PathBuf};
use std::time::Duration;
use tests::{TestRun, output_within, python, repo};

/// The checker, run by the venv's Python with the CSV paths as arguments. For each file:
/// the `csv` module gives one header and rows of the header's length; `pandas.read_csv` with
/// defaults gives the same columns and row count; every column whose cells all parse as numbers
/// in `csv` is numeric in pandas; files named in `ALL_NUMERIC` (the wheel–rail tables) must be
/// numeric in every column; a header-only file (a study table without such runs) must read as
/// those columns and no row. Prints one line per file and exits 1 with the list of failures.
const CHECK_PY: &str = r#"
import csv, sys
import pandas as pd
from pandas.api.types import is_numeric_dtype
ALL_NUMERIC = ("contact.csv", "conicity.csv", "irregularity.csv", "psd.csv")
def number(s):
    try:
        float(s); return True
    except ValueError:
        return False
bad = []
for path in sys.argv[1:]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    if not body:
        # a table with no rows (a study without runs of that kind): the header must still read
        df = pd.read_csv(path)
        if list(df.columns) != header or len(df) != 0:
            bad.append(f"{path}: header-only file reads as {list(df.columns)} with {len(df)} rows")
        print(f"{path}: {len(header)} columns, header only")
        continue
    if any(len(r) != len(header) for r in body):
        bad.append(f"{path}: csv rows of other lengths than the header {header}"); continue
    try:
        df = pd.read_csv(path)
    except Exception as e:
        bad.append(f"{path}: pandas.read_csv fails: {e}"); continue
    if list(df.columns) != header or len(df) != len(body):
        bad.append(f"{path}: pandas sees columns {list(df.columns)[:4]}... and {len(df)} rows, csv {header[:4]}... and {len(body)} rows"); continue
    text = [c for c in header if not is_numeric_dtype(df[c])]
    numeric_in_csv = [c for i, c in enumerate(header) if all(number(r[i]) for r in body)]
    wrong = [c for c in numeric_in_csv if c in text]
    if wrong:
        bad.append(f"{path}: numeric in csv but not in pandas: {wrong}")
    if path.endswith(ALL_NUMERIC) and text:
        bad.append(f"{path}: non-numeric columns {text} ({[str(df[c].dtype) for c in text]})")
    print(f"{path}: {len(header)} columns x {len(df)} rows; text columns {text}")
if bad:
    print("FAILED:\n" + "\n".join(bad))
    sys.exit(1)
"#;

fn csv_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
    {
        let p = e.path();
        if p.is_dir() {
            csv_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "csv") {
            out.push(p);
        }
    }
}

fn ok(run: &TestRun, c: std::process::Command, what: &str) {
    let o = output_within(c, Duration::from_secs(120));
    assert!(
        o.status.success(),
        "{what} ({}): {}",
        run.run_id,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs every CLI command that writes CSV — `conicity` (profiles and a Δr file),
/// `irregularity`, `bench`, `study` (one short locomotive run) — and checks all their CSVs and
/// the shipped ones. Validated against the readers themselves (Python `csv`, pandas defaults).
#[test]
fn every_csv_reads_with_typed_columns_in_pandas() {
    let Some(py) = python() else { return };
    let run = TestRun::new("csvs");
    let data = repo().join("vehicle-proc/data");
    let d = |f: &str| data.join(f).to_str().unwrap().to_string();
    let out = run.path("out");
    let o = |sub: &str| out.join(sub).to_str().unwrap().to_string();
    ok(
        &run,
        run.tool(&[
            "conicity",
            "--wheel",
            &d("wheel_normal_0p10.prw"),
            "--rail",
            &d("MBench_UIC60_v3.prr"),
            "--out",
            &o("conicity"),
        ]),
        "conicity",
    );
    let mut cone = String::from("y_mm,delta_r_mm\n");
    for i in -80..=80 {
        cone.push_str(&format!("{},{}\n", i as f64 * 0.1, 0.02 * i as f64));
    }
    let cone = run.scenario("cone.csv", &cone);
    ok(
        &run,
        run.tool(&[
            "conicity",
            "--delta-r",
            cone.to_str().unwrap(),
            "--out",
            &o("conicity_dr"),
        ]),
        "conicity --delta-r",
    );
    ok(
        &run,
        run.tool(&[
            "irregularity",
            "--length-m",
            "400",
            "--seed",
            "3",
            "--out",
            &o("irregularity"),
        ]),
        "irregularity",
    );
    let bench = run.scenario(
        "bench.toml",
        "coupling_step_s = 0.001\n[[points]]\nlabel = \"c800-2mm-5Hz\"\ngroup = \"dynamic\"\nmodel = { model = \"c800\" }\namplitude_m = 0.002\nfrequency_hz = 5.0\n",
    );
    ok(
        &run,
        run.orchestrator(&[
            "bench",
            bench.to_str().unwrap(),
            "--out",
            &o("bench"),
            "--jobs",
            "1",
        ]),
        "bench",
    );
    // A study of one short run (metric windows shortened to fit 1.5 s, as in tests/study.rs).
    let sc = std::fs::read_to_string(repo().join("scenarios/straight_low_conicity.toml")).unwrap();
    let sc = sc
        .replace("welch_segment_s = 8.0", "welch_segment_s = 1.0")
        .replace("skip_initial_s = 3.386", "skip_initial_s = 0.2")
        .replace("irregularity_start_m = 150.0", "irregularity_start_m = 0.0");
    let sc = tests::with_step(&sc, 0.001);
    assert!(
        sc.contains("welch_segment_s = 1.0") && sc.contains("skip_initial_s = 0.2"),
        "the scenario's [metrics] changed"
    );
    run.scenario("short.toml", &sc);
    let study = run.scenario("study.toml", "[study]\nbench = false\n\n[[runs]]\nname = \"low_c200\"\ntable = \"straight\"\nscenario = \"short.toml\"\ndamper = \"c200\"\nduration_s = 1.5\n");
    ok(
        &run,
        run.orchestrator(&[
            "study",
            study.to_str().unwrap(),
            "--out",
            &o("study"),
            "--jobs",
            "1",
        ]),
        "study",
    );

    let mut files = Vec::new();
    csv_files(&out, &mut files);
    for f in [
        "conicity/contact.csv",
        "conicity/conicity.csv",
        "conicity_dr/contact.csv",
        "irregularity/irregularity.csv",
        "irregularity/psd.csv",
        "bench/results.csv",
        "study/straight.csv",
    ] {
        assert!(files.contains(&out.join(f)), "{f} not written");
        if !f.starts_with("bench") && !f.starts_with("study") {
            let meta = out.join(f).with_extension("meta.json");
            let m: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(&meta)
                    .unwrap_or_else(|e| panic!("{}: {e}", meta.display())),
            )
            .unwrap();
            assert!(
                m["columns"].is_object(),
                "{}: no column descriptions",
                meta.display()
            );
        }
    }
    let shipped_before = files.len();
    csv_files(&data, &mut files);
    assert!(
        files.len() - shipped_before >= 6,
        "the shipped wheel_*_contact/conicity.csv are missing"
    );
    let check = std::process::Command::new(&py)
        .arg("-c")
        .arg(CHECK_PY)
        .args(&files)
        .output()
        .expect("run the venv's Python");
    let stdout = String::from_utf8_lossy(&check.stdout);
    println!("{stdout}");
    assert!(
        check.status.success(),
        "{}{}\n(shipped files: regenerate them with `cargo run --release -p orchestrator --example design_wheel_states -- curves`)",
        stdout,
        String::from_utf8_lossy(&check.stderr)
    );
    run.assert_clean();
}
