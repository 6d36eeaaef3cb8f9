//! `orchestrator export-fmu --model MODEL --out FILE.fmu`: one of our dampers as an FMI 2.0
//! co-simulation FMU (see `orchestrator::fmu` and `damper_proc::fmi`).

use crate::cli::ExportFmuArgs;
use crate::commands::bad_input;
use damper_proc::{DamperConfig, fmi::export_config};
use orchestrator::fmu::{FMU_LIBRARY, write_fmu};
use std::process::ExitCode;

pub(crate) fn run(a: ExportFmuArgs) -> anyhow::Result<ExitCode> {
    let Some(config) = export_config(&a.model) else {
        return Ok(bad_input(format!(
            "--model `{}`: unknown damper model (one of {})",
            a.model,
            DamperConfig::names_list()
        )));
    };
    let bin_dir = match a.bin_dir {
        Some(d) => d,
        None => std::env::current_exe()?
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default(),
    };
    let library = bin_dir.join(FMU_LIBRARY);
    match write_fmu(&config, &a.model, &library, &a.out) {
        Ok(()) => {
            out!(
                "wrote {} (FMI 2.0 co-simulation, model `{}`, {} parameters)",
                a.out.display(),
                a.model,
                damper_proc::fmi::parameters(&config).len()
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(e @ orchestrator::fmu::ExportError::MissingLibrary(_)) => Ok(bad_input(e)),
        // Reading the library or writing the FMU failed: exit 1, the file and the OS error.
        Err(e) => Err(e.into()),
    }
}
