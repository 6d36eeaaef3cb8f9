//! `orchestrator clean`: removes every iceoryx2 file of a prefix that belongs to no live process
//! and to the calling user (`transport::Ipc::sweep`; every user's with `--all`, root only) and
//! says exactly what it removed, what it kept and why.

use crate::cli::CleanArgs;
use std::process::ExitCode;

pub(crate) fn run(a: CleanArgs) -> anyhow::Result<ExitCode> {
    let root = transport::sweep::my_uid() == 0;
    if a.all && !root {
        return Ok(crate::commands::bad_input(
            "--all: only root may remove other users' files (without --all, clean removes your own leftovers)",
        ));
    }
    let ipc = transport::Ipc::new("clean", &a.iox_prefix)?;
    let s = if a.all {
        ipc.sweep_all_users()
    } else {
        ipc.sweep()
    };
    let prefix = &a.iox_prefix;
    if s.removed.is_empty() && s.removed_dirs.is_empty() {
        out!("nothing to remove under prefix {prefix}");
    } else {
        out!(
            "removed {} file(s) under prefix {prefix} ({} dead node(s) cleaned by iceoryx2, {} node director(y/ies) of dead processes):",
            s.removed.len(),
            s.iceoryx2_cleaned_nodes,
            s.removed_dirs.len()
        );
        for p in s.removed.iter().chain(&s.removed_dirs) {
            out!("  {}", p.display());
        }
    }
    if !s.empty_node_dirs.is_empty() {
        out!(
            "removed {} empty iceoryx2 node director(y/ies) of dead processes (they name no prefix)",
            s.empty_node_dirs.len()
        );
    }
    if !s.kept.is_empty() {
        let mut reasons: Vec<&str> = s.kept.iter().map(|(_, r)| r.as_str()).collect();
        reasons.sort_unstable();
        reasons.dedup();
        out!("kept {} file(s): {}", s.kept.len(), reasons.join("; "));
    }
    if s.failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        for (p, e) in &s.failed {
            eprintln!("error: could not remove {}: {e}", p.display());
        }
        Ok(ExitCode::FAILURE)
    }
}
