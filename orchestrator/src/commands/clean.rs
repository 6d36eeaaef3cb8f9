//! `orchestrator clean`: removes the iceoryx2 resources of dead runs under a prefix.

use crate::cli::CleanArgs;
use std::process::ExitCode;

pub fn run(a: CleanArgs) -> anyhow::Result<ExitCode> {
    let ipc = transport::Ipc::new("clean", &a.iox_prefix)?;
    let n = ipc.cleanup_dead_nodes();
    out!("removed the resources of {n} dead iceoryx2 node(s) under prefix {}", a.iox_prefix);
    Ok(ExitCode::SUCCESS)
}
