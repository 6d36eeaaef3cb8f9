//! `orchestrator export`: a locomotive run's log as CSV and Parquet tables, read back by pandas
//! and polars with default arguments, every value equal to the log's record.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;
use tests::{TestRun, output_within, python, read_mcap};

/// `value` flattened as `export` documents it: object keys joined with `_`, array entries
/// numbered from 1. Order-independent (a map by column name), so it checks the names and values,
/// not the exporter's own traversal.
fn flatten(prefix: &str, value: &serde_json::Value, out: &mut BTreeMap<String, serde_json::Value>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}_{k}")
        }
    };
    match value {
        serde_json::Value::Object(m) => m.iter().for_each(|(k, v)| flatten(&join(k), v, out)),
        serde_json::Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, v)| flatten(&join(&(i + 1).to_string()), v, out)),
        v => {
            out.insert(prefix.to_string(), v.clone());
        }
    }
}

/// The locomotive (the embedded default scenario) for 0.3 s at 1 ms, in five processes.
fn loco_log(run: &TestRun) -> std::path::PathBuf {
    let log = run.path("run.mcap");
    let o = output_within(
        run.orchestrator(&[
            "run",
            "--duration",
            "0.3",
            "--step",
            "0.001",
            "--out",
            log.to_str().unwrap(),
        ]),
        Duration::from_secs(120),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    log
}

fn export(run: &TestRun, log: &Path, args: &[&str]) -> std::process::Output {
    let mut a = vec!["export", log.to_str().unwrap()];
    a.extend_from_slice(args);
    output_within(run.tool(&a), Duration::from_secs(60))
}

const READ_BACK: &str = r#"
import json, math, sys
import pandas as pd
import polars as pl
expect = json.load(open(sys.argv[1]))
csv_dir, pq_dir = sys.argv[2], sys.argv[3]
bad = []
for table, want in expect.items():
    frames = {
        "pandas csv": pd.read_csv(f"{csv_dir}/{table}.csv"),
        "pandas parquet": pd.read_parquet(f"{pq_dir}/{table}.parquet"),
        "polars csv": pl.read_csv(f"{csv_dir}/{table}.csv"),
        "polars parquet": pl.read_parquet(f"{pq_dir}/{table}.parquet"),
    }
    for how, df in frames.items():
        cols = list(df.columns)
        if sorted(cols) != sorted(want["columns"]):
            bad.append(f"{table} ({how}): columns {sorted(set(cols) ^ set(want['columns']))} differ")
            continue
        if "step" in want["columns"]:
            if cols[:2] != ["step", "t_s"]:
                bad.append(f"{table} ({how}): the first columns are {cols[:2]}, not step, t_s")
        if len(df) != want["rows"]:
            bad.append(f"{table} ({how}): {len(df)} rows, the log has {want['rows']}")
            continue
        rows = df.to_dicts() if isinstance(df, pl.DataFrame) else df.to_dict("records")
        for i, values in want["checks"].items():
            got = rows[int(i)]
            for c, v in values.items():
                g = got[c]
                if v is None:
                    ok = g is None or (isinstance(g, float) and math.isnan(g))
                elif v == "":
                    # pandas and polars read an empty CSV field as missing
                    ok = g == "" or g is None or (isinstance(g, float) and math.isnan(g))
                elif isinstance(v, bool) or isinstance(v, str):
                    ok = g == v
                else:
                    ok = float(g) == float(v)
                if not ok:
                    bad.append(f"{table} ({how}): row {i} {c} = {g!r}, the log has {v!r}")
        numeric = [c for c in want["numeric"]]
        if isinstance(df, pl.DataFrame):
            wrong = [c for c in numeric if not df[c].dtype.is_numeric() and df[c].null_count() < len(df)]
        else:
            wrong = [c for c in numeric if not pd.api.types.is_numeric_dtype(df[c]) and df[c].notna().any()]
        if wrong:
            bad.append(f"{table} ({how}): numeric columns not read as numbers: {wrong[:5]}")
    print(f"{table}: {want['rows']} rows x {len(want['columns'])} columns read by pandas and polars, csv and parquet")
if bad:
    print("FAILED:\n" + "\n".join(bad[:40]))
    sys.exit(1)
"#;

/// Every channel of the log exported twice (CSV, Parquet) and read by pandas and polars with
/// default arguments: the columns are exactly the flattened fields of the records, the rows are
/// the messages, and the first, a middle and the last row hold the logged values exactly
/// (numbers compared as doubles: the CSV writes the shortest form that reads back to the same
/// double). Validated against the log itself, read with the `mcap` crate.
#[test]
fn export_tables_read_back_in_pandas_and_polars_equal_to_the_log() {
    let Some(py) = python() else { return };
    let run = TestRun::new("export");
    let log = loco_log(&run);
    let csv = run.path("csv");
    let pq = run.path("pq");
    for (dir, format) in [(&csv, "csv"), (&pq, "parquet")] {
        let o = export(
            &run,
            &log,
            &["--format", format, "--out", dir.to_str().unwrap()],
        );
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let m = read_mcap(&log);
    let mut expect = serde_json::Map::new();
    for topic in m.messages.keys() {
        let records = m.json(topic);
        let flat: Vec<BTreeMap<String, serde_json::Value>> = records
            .iter()
            .map(|r| {
                let mut f = BTreeMap::new();
                flatten("", r, &mut f);
                f
            })
            .collect();
        let n = flat.len();
        let mut checks = serde_json::Map::new();
        for i in [0, n / 2, n - 1] {
            checks.insert(i.to_string(), serde_json::to_value(&flat[i]).unwrap());
        }
        let numeric: Vec<&String> = flat[0]
            .iter()
            .filter(|(_, v)| v.is_number())
            .map(|(k, _)| k)
            .collect();
        let table = topic.trim_start_matches('/').replace('/', "_");
        expect.insert(
            table,
            serde_json::json!({
                "columns": flat[0].keys().collect::<Vec<_>>(),
                "rows": n,
                "checks": checks,
                "numeric": numeric,
            }),
        );
    }
    for t in ["vehicle", "damper_front_left", "coupling", "run_status"] {
        assert!(
            expect.contains_key(t),
            "the log has no {t}: {:?}",
            expect.keys()
        );
    }
    let expect_file = run.path("expect.json");
    std::fs::write(&expect_file, serde_json::to_string(&expect).unwrap()).unwrap();
    let o = std::process::Command::new(py)
        .args(["-c", READ_BACK])
        .args([&expect_file, &csv, &pq])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{out}");
    // The description of a column comes from its channel's JSON schema.
    let columns = std::fs::read_to_string(csv.join("columns.csv")).unwrap();
    assert!(
        columns.lines().any(
            |l| l.starts_with("vehicle,damper_force_applied_n_3,double,")
                && l.contains("index = position")
        ),
        "{columns}"
    );
    let metadata = std::fs::read_to_string(csv.join("metadata.csv")).unwrap();
    assert!(
        metadata.lines().any(|l| l == "run,mode,multi-process"),
        "{metadata}"
    );
    run.assert_clean();
}

/// `--topics` picks channels (with or without the leading `/`); an unknown one is bad input
/// (exit 2) with the closest channel suggested, and nothing is written; a directory given as the
/// log is named as such.
#[test]
fn export_picks_topics_and_refuses_an_unknown_one_writing_nothing() {
    let run = TestRun::new("exporttopics");
    let log = tests::bogie_log(&run, "0.2");
    let some = run.path("some");
    let o = export(
        &run,
        &log,
        &[
            "--topics",
            "vehicle,/damper/front_left",
            "--out",
            some.to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let mut files: Vec<String> = std::fs::read_dir(&some)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "columns.csv",
            "damper_front_left.csv",
            "metadata.csv",
            "vehicle.csv"
        ]
    );

    let none = run.path("none");
    let o = export(
        &run,
        &log,
        &["--topics", "/vehicel", "--out", none.to_str().unwrap()],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`/vehicel` is not a channel") && err.contains("did you mean `/vehicle`?"),
        "{err}"
    );
    assert!(!none.exists(), "nothing is written for bad input");

    let o = export(&run, &run.path(""), &["--out", none.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("is a directory, not a run log"), "{err}");

    // A log cut short (as a full disk or a kill leaves one) is named as such, with the way out.
    let cut = run.path("cut.mcap");
    let bytes = std::fs::read(&log).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = export(&run, &cut, &["--out", none.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("not a finished MCAP log") && err.contains("orchestrator recover"),
        "{err}"
    );
    assert!(!none.exists(), "nothing is written for bad input");
    run.assert_clean();
}
