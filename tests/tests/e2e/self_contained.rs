//! A clone of the repository runs its own tests: nothing in the tree points at reference data
//! outside it, and the vendored reference data is there with its notices.

use std::path::{Path, PathBuf};
use tests::repo;

/// Text files of the tree (code, tests, docs, CI), without build output, the venv and git.
fn tree_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().into_owned();
        if p.is_dir() {
            if !matches!(
                name.as_str(),
                "target" | ".git" | ".venv" | "out" | "runs" | "__pycache__"
            ) {
                tree_files(&p, out);
            }
        } else if name == "run"
            || [".rs", ".md", ".toml", ".py", ".sh", ".txt", ".json"]
                .iter()
                .any(|x| name.ends_with(x))
        {
            out.push(p);
        }
    }
}

/// The tests read reference data from a folder beside the repository, which a user's clone does not
/// have. No file of the tree (code, tests, README, docs, `.ci/run`) may name a location outside the
/// repository for its data. Validated against the tree itself (every text file is read).
#[test]
fn no_file_points_outside_the_repository() {
    let mut files = Vec::new();
    tree_files(&repo(), &mut files);
    assert!(
        files.len() > 50 && files.iter().any(|f| f.ends_with(".ci/run")),
        "the walk found too little: {} files",
        files.len()
    );
    // Built so that this file does not match itself.
    let needles = [
        format!("../{}", "shared"),
        format!("/work/{}", "shared"),
        format!("{}/data", "shared"),
    ];
    let mut hits = Vec::new();
    for f in &files {
        let Ok(text) = std::fs::read_to_string(f) else {
            continue;
        };
        for (k, line) in text.lines().enumerate() {
            if needles.iter().any(|n| line.contains(n.as_str())) {
                hits.push(format!(
                    "{}:{}: {}",
                    f.strip_prefix(repo()).unwrap_or(f).display(),
                    k + 1,
                    line.trim()
                ));
            }
        }
    }
    assert!(
        hits.is_empty(),
        "references to data outside the repository:\n{}",
        hits.join("\n")
    );
}

/// The reference data the tests read is in the tree, with its licence notices beside it
/// (CONTACT profiles Apache-2.0, EN 15302 cases MIT): the nine Annex E cases, each a Δr table
/// and a reference table of numbers.
#[test]
fn vendored_reference_data_is_complete_with_notices() {
    let data = repo().join("vehicle-proc/data");
    for f in [
        "MBench_S1002_v3.prw",
        "MBench_UIC60_v3.prr",
        "NOTICE",
        "reference/en15302/LICENSE",
        "reference/en15302/README.md",
    ] {
        assert!(data.join(f).is_file(), "{f} missing in vehicle-proc/data");
    }
    let notice = std::fs::read_to_string(data.join("NOTICE")).unwrap();
    assert!(
        notice.contains("Apache License, Version 2.0") && notice.contains("Vollebregt"),
        "NOTICE lacks the CONTACT profiles' licence"
    );
    let lic = std::fs::read_to_string(data.join("reference/en15302/LICENSE")).unwrap();
    assert!(
        lic.contains("MIT License") && lic.contains("Criogenox"),
        "LICENSE lacks the MIT notice"
    );
    for case in 1..=9 {
        for f in [format!("dr_ce_E{case}.dat"), format!("ben_E{case}.dat")] {
            let text = std::fs::read_to_string(data.join("reference/en15302").join(&f))
                .unwrap_or_else(|e| panic!("{f}: {e}"));
            let values: Vec<f64> = text
                .split_whitespace()
                .map(|v| {
                    v.parse::<f64>()
                        .unwrap_or_else(|_| panic!("{f}: not a number: {v}"))
                })
                .collect();
            let n = values.len();
            assert!(n > 100, "{f}: only {n} numbers");
        }
    }
}
