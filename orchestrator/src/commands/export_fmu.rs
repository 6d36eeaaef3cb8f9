//! `orchestrator export-fmu --model MODEL --out FILE.fmu [--fmi-version 2|3] [--library LIB]`:
//! one of our dampers as an FMI 2.0 or 3.0 co-simulation FMU (see `orchestrator::fmu` and
//! `damper_proc::fmi`), with the oldest glibc its binary loads on; the written FMU is loaded,
//! instantiated and initialised before the command says it is done.

use crate::cli::ExportFmuArgs;
use crate::commands::bad_input;
use damper_proc::DamperConfig;
use damper_proc::fmi::export_config;
use orchestrator::fmu::{FMU_LIBRARY, PORTABLE_LIBRARY, write_fmu};
use std::process::ExitCode;

pub(crate) fn run(a: ExportFmuArgs) -> anyhow::Result<ExitCode> {
    let Some(config) = export_config(&a.model) else {
        return Ok(bad_input(format!(
            "--model `{}`: unknown damper model (one of {})",
            a.model,
            DamperConfig::names_list()
        )));
    };
    let version = a.fmi_version;
    let library = match (a.library, a.bin_dir) {
        (Some(l), _) => l,
        (None, Some(d)) => d.join(FMU_LIBRARY),
        (None, None) => std::env::current_exe()?
            .parent()
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default()
            .join(FMU_LIBRARY),
    };
    match write_fmu(&config, &a.model, version, &library, &a.out) {
        Ok(done) => {
            // The FMU as an importer would use it: unpacked, its library loaded, instantiated
            // with its own resources and initialised. A library built from other sources than
            // this program (a stale copy, say) fails here rather than at its user's: the FMU is
            // removed and the library named.
            let probe = damper_proc::fmu_import::FmuParams::new(&a.out);
            if let Err(e) = DamperConfig::Fmu(probe).build() {
                let _ = std::fs::remove_file(&a.out);
                return Ok(bad_input(format!(
                    "{}: the FMU packing it does not run this model ({e}); is the library built from these sources? (cargo build --release; for the portable one tools/portable_fmu_lib.sh)",
                    library.display()
                )));
            }
            out!(
                "wrote {} (FMI {} co-simulation, model `{}`, {} parameters)",
                a.out.display(),
                version.as_str(),
                a.model,
                damper_proc::fmi::parameters(&config).len()
            );
            let beyond_portable = done.glibc.as_ref().is_some_and(|v| *v > vec![2, 17]);
            let glibc = done
                .glibc
                .map(|v| v.iter().map(u32::to_string).collect::<Vec<_>>().join("."));
            out!(
                "{}/{}.so: {} ({:.1} MB), from {}",
                version.platform_dir(),
                damper_proc::fmi::MODEL_IDENTIFIER,
                glibc.as_deref().map_or_else(
                    || "needs no versioned glibc symbol".to_string(),
                    |g| format!(
                        "Linux x86-64, needs glibc >= {g} (its newest GLIBC_ symbol version)"
                    )
                ),
                done.library_bytes as f64 / 1e6,
                library.display()
            );
            if beyond_portable {
                out!(
                    "  (this machine's build; for an FMU that loads on older systems (glibc 2.17: RHEL 7 and 8, SLES 12 and 15, Ubuntu 16.04+) run tools/portable_fmu_lib.sh and pass --library {PORTABLE_LIBRARY})"
                );
            }
            Ok(ExitCode::SUCCESS)
        }
        Err(
            e @ (orchestrator::fmu::ExportError::MissingLibrary(_)
            | orchestrator::fmu::ExportError::NotALibrary { .. }),
        ) => Ok(bad_input(e)),
        // Reading the library or writing the FMU failed: exit 1, the file and the OS error.
        Err(e) => Err(e.into()),
    }
}
