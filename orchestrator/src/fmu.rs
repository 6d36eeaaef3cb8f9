//! FMI: packaging our dampers as FMI 2.0 co-simulation FMUs (`orchestrator export-fmu`).
//! The model description and the variables come from `damper_proc::fmi` (generated from the
//! model's own parameter structs); the binary is the `yawdamp-fmu` cdylib of the workspace
//! (`libyawdamp_fmu.so`, built by `cargo build --release`).

use damper_proc::DamperConfig;
use damper_proc::fmi::{CONFIG_RESOURCE, MODEL_IDENTIFIER, model_description};
use std::io::Write;
use std::path::{Path, PathBuf};

/// File name of the FMU shared library the workspace builds.
pub const FMU_LIBRARY: &str = "libyawdamp_fmu.so";
/// The platform folder of the FMU binary (FMI 2.0: `binaries/linux64`).
pub const PLATFORM_DIR: &str = "binaries/linux64";

/// Errors of building an FMU.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error(
        "the FMU library {0} is missing (build it with `cargo build --release` at the workspace root)"
    )]
    MissingLibrary(PathBuf),
    /// The library could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    ReadLibrary {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The archive could not be assembled (in memory, before anything is written).
    #[error("assembling the FMU: {0}")]
    Zip(#[source] zip::result::ZipError),
    /// The FMU could not be written: the file and the OS error; nothing is left under its name
    /// (a full disk left an empty `.partial` and two messages on one line).
    #[error(transparent)]
    Write(#[from] cosim::outfile::WriteError),
}

/// Writes the FMU of `config` (named `model_name` in its description) to `out`, with the shared
/// library `library` as `binaries/linux64/yawdamp_damper.so`. The archive is assembled in memory
/// and written as every output is ([`cosim::outfile::write_atomic`]: its `.partial`, synced,
/// renamed when whole).
pub fn write_fmu(
    config: &DamperConfig,
    model_name: &str,
    library: &Path,
    out: &Path,
) -> Result<(), ExportError> {
    if !library.is_file() {
        return Err(ExportError::MissingLibrary(library.to_path_buf()));
    }
    let so = std::fs::read(library).map_err(|source| ExportError::ReadLibrary {
        path: library.to_path_buf(),
        source,
    })?;
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let md = model_description(config, model_name);
    let json = config.to_json();
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), md.as_bytes()),
        (format!("resources/{CONFIG_RESOURCE}"), json.as_bytes()),
        (format!("{PLATFORM_DIR}/{MODEL_IDENTIFIER}.so"), &so),
    ];
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), opts)
            .map_err(ExportError::Zip)?;
        zip.write_all(bytes)
            .map_err(|e| ExportError::Zip(e.into()))?;
    }
    let bytes = zip.finish().map_err(ExportError::Zip)?.into_inner();
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| {
            cosim::outfile::WriteError::CannotWriteHere {
                path: dir.to_path_buf(),
                source,
            }
        })?;
    }
    cosim::outfile::write_atomic(out, &bytes)?;
    Ok(())
}
