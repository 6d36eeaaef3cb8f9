//! `orchestrator export-ssv (--model MODEL | --scenario FILE --position POS) --out FILE.ssv`: a
//! damper's parameters as SSP 1.0 parameter values (`damper_proc::ssv`).

use crate::cli::ExportSsvArgs;
use crate::commands::{bad_input, preflight};
use damper_proc::DamperConfig;
use schemas::Position;
use std::process::ExitCode;

pub(crate) fn run(a: ExportSsvArgs) -> anyhow::Result<ExitCode> {
    let (config, default_name) = match (&a.model, &a.scenario) {
        (Some(m), _) => match DamperConfig::from_name(m) {
            Some(c) => (c, m.clone()),
            None => {
                return Ok(bad_input(format!(
                    "--model `{m}`: unknown damper model (one of {})",
                    DamperConfig::names_list()
                )));
            }
        },
        (None, Some(path)) => {
            let sc = match preflight::load_scenario(path) {
                Ok(s) => s,
                Err(e) => return Ok(bad_input(e)),
            };
            let pos = a.position.as_deref().unwrap_or_default();
            let Some(p) = Position::parse(pos) else {
                return Ok(bad_input(format!(
                    "--position `{pos}`: no such position (front-left, front-right, rear-left, rear-right)"
                )));
            };
            let Some(c) = sc.damper(p) else {
                return Ok(bad_input(format!(
                    "--position {pos}: {} has no damper there",
                    path.display()
                )));
            };
            if matches!(c, DamperConfig::Fmu(_) | DamperConfig::External(_)) {
                return Ok(bad_input(format!(
                    "--position {pos}: the damper there is `{}`, whose parameters are not ours to write (an FMU's or an external process's)",
                    c.model_name()
                )));
            }
            (c.clone(), format!("{} {}", sc.run.name, p.name()))
        }
        (None, None) => unreachable!("clap requires --model or --scenario"),
    };
    let name = a.name.clone().unwrap_or(default_name);
    let text = damper_proc::ssv::to_ssv(&config, &name);
    let n = text.matches("<ssv:Parameter ").count();
    cosim::outfile::write_through_partial(&a.out, |partial| std::fs::write(partial, &text))
        .map_err(|e| anyhow::anyhow!("--out: {e}"))?;
    let model = damper_proc::fmi::expand_preset(config.clone()).model_name();
    let preset = if model == config.model_name() {
        String::new()
    } else {
        format!(" with {}'s parameters", config.model_name())
    };
    out!(
        "wrote {} (SSP 1.0 parameter values, model `{model}`{preset}, {n} parameters)",
        a.out.display(),
    );
    Ok(ExitCode::SUCCESS)
}
