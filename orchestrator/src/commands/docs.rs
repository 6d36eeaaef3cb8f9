//! `orchestrator completions SHELL` and `orchestrator man`: the shell completions
//! (`clap_complete`) and man pages (`clap_mangen`) generated from the same clap definition the
//! program parses with, so they cannot drift from it; `orchestrator scenario-schema`: the scenario
//! files' JSON Schema and reference, generated from the configuration types
//! ([`orchestrator::scenario_reference`]).

use crate::cli::{Cli, CompletionsArgs, ManArgs, ScenarioSchemaArgs};
use clap::CommandFactory;
use std::process::ExitCode;

pub(crate) fn completions(a: CompletionsArgs) -> anyhow::Result<ExitCode> {
    let mut cmd = Cli::command();
    let mut out = Vec::new();
    clap_complete::generate(a.shell, &mut cmd, "orchestrator", &mut out);
    use std::io::Write;
    std::io::stdout().write_all(&out)?;
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn man(a: ManArgs) -> anyhow::Result<ExitCode> {
    let cmd = Cli::command();
    std::fs::create_dir_all(&a.out).map_err(|source| {
        cosim::outfile::WriteError::CannotWriteHere {
            path: a.out.clone(),
            source,
        }
    })?;
    let mut pages = vec![("orchestrator".to_string(), cmd.clone())];
    for sub in cmd.get_subcommands() {
        let name = format!("orchestrator-{}", sub.get_name());
        // clap's names are `'static` (its `string` feature is off): the page's own title is
        // leaked once per page of this short-lived command.
        let title: &'static str = Box::leak(name.clone().into_boxed_str());
        pages.push((name, sub.clone().name(title)));
    }
    for (name, page) in pages {
        let mut roff = Vec::new();
        clap_mangen::Man::new(page).render(&mut roff)?;
        let path = a.out.join(format!("{name}.1"));
        cosim::outfile::write_atomic(&path, &roff)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub(crate) fn scenario_schema(a: ScenarioSchemaArgs) -> anyhow::Result<ExitCode> {
    let text = if a.markdown {
        orchestrator::scenario_reference::markdown()
    } else {
        serde_json::to_string_pretty(&orchestrator::scenario_reference::json_schema())? + "\n"
    };
    use std::io::Write;
    std::io::stdout().write_all(text.as_bytes())?;
    Ok(ExitCode::SUCCESS)
}
