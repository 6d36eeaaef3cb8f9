//! `orchestrator --version` names the git commit the binary was built from, and every run log
//! records the same commit in its `run` metadata (run metadata with version and git
//! hash, so a result can be traced to its source).

use std::time::Duration;
use tests::{TestRun, output_within, read_mcap, repo};

/// The version line is `orchestrator X.Y.Z (git ID)`, ID 12 hex digits (+ `-dirty`) or
/// `unknown` outside a checkout; a test-bogie run's MCAP `run` metadata has `git_commit` = ID
/// and `orchestrator_version` = X.Y.Z.
#[test]
fn version_and_run_metadata_name_the_git_commit() {
    let run = TestRun::new("version");
    let o = output_within(run.tool(&["--version"]), Duration::from_secs(30));
    assert_eq!(o.status.code(), Some(0));
    let line = String::from_utf8_lossy(&o.stdout).trim().to_string();
    let rest = line
        .strip_prefix("orchestrator ")
        .unwrap_or_else(|| panic!("{line}"));
    let (version, git) = rest
        .split_once(" (git ")
        .unwrap_or_else(|| panic!("{line}"));
    let id = git.strip_suffix(')').unwrap_or_else(|| panic!("{line}"));
    assert_eq!(version, env!("CARGO_PKG_VERSION"), "{line}");
    let hash = id.strip_suffix("-dirty").unwrap_or(id);
    assert!(
        id == "unknown" || (hash.len() == 12 && hash.chars().all(|c| c.is_ascii_hexdigit())),
        "{line}"
    );

    let mcap = run.path("v.mcap");
    let sc = repo().join("scenarios/test_bogie.toml");
    let o = output_within(
        run.orchestrator(&[
            "run",
            sc.to_str().unwrap(),
            "--duration",
            "0.05",
            "--in-process",
            "--out",
            mcap.to_str().unwrap(),
        ]),
        Duration::from_secs(60),
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let md = &read_mcap(&mcap).metadata["run"];
    assert_eq!(md.get("git_commit").map(String::as_str), Some(id));
    assert_eq!(
        md.get("orchestrator_version").map(String::as_str),
        Some(version)
    );
    run.assert_clean();
}
