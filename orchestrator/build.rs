//! Build script: the git commit the orchestrator is built from, for `--version` and the `run`
//! metadata of every log (`YAWDAMP_GIT_COMMIT`: 12 hex digits, `-dirty` when tracked files
//! differ from it, `unknown` outside a git checkout, e.g. a source tarball).

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status
        .success()
        .then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let id = match git(&["rev-parse", "--short=12", "HEAD"]) {
        Some(hash) if !hash.is_empty() => {
            // `--no-optional-locks`: status must not refresh the index. A refreshed index is a
            // changed index to the rerun-if-changed below, so every cargo command after this one
            // re-ran the script and rebuilt the orchestrator library (50 s of `cargo test`'s
            // build in CI after `cargo build`).
            let dirty = git(&[
                "--no-optional-locks",
                "status",
                "--porcelain",
                "--untracked-files=no",
            ])
            .is_some_and(|s| !s.is_empty());
            if dirty { format!("{hash}-dirty") } else { hash }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=YAWDAMP_GIT_COMMIT={id}");
    // A new commit (HEAD or the branch it names moves) or a changed index rebuilds the id.
    if let Some(dir) = git(&["rev-parse", "--absolute-git-dir"]) {
        println!("cargo:rerun-if-changed={dir}/HEAD");
        println!("cargo:rerun-if-changed={dir}/index");
        if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
            println!("cargo:rerun-if-changed={dir}/{r}");
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
