//! FMI: packaging our dampers as FMI 2.0 or FMI 3.0 co-simulation FMUs (`orchestrator
//! export-fmu`). The model description and the variables come from `damper_proc::fmi`
//! (generated from the model's own parameter structs); the binary is the `yawdamp-fmu` cdylib of
//! the workspace (`libyawdamp_fmu.so`, built by `cargo build --release`; it serves both FMI
//! versions), or the portable build of it (`tools/portable_fmu_lib.sh`: linked against glibc 2.17
//! with zig, `target/portable/libyawdamp_fmu.so`). Which glibc the packed library needs is read
//! from its ELF version needs ([`glibc_needed`]) and reported.

use damper_proc::DamperConfig;
use damper_proc::fmi::{CONFIG_RESOURCE, FmiVersion, MODEL_IDENTIFIER, model_description_of};
use std::io::Write;
use std::path::{Path, PathBuf};

/// File name of the FMU shared library the workspace builds.
pub const FMU_LIBRARY: &str = "libyawdamp_fmu.so";
/// Where `tools/portable_fmu_lib.sh` puts the portable library, relative to the workspace root.
pub const PORTABLE_LIBRARY: &str = "target/portable/libyawdamp_fmu.so";

/// What an export packed.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    /// The newest glibc symbol version the packed library needs (`[2, 28]`), if any: the oldest
    /// glibc it loads on.
    pub glibc: Option<Vec<u32>>,
    /// Size of the packed library, bytes.
    pub library_bytes: usize,
}

/// The newest `GLIBC_x.y[.z]` symbol version among an ELF64 shared library's version needs
/// (what `objdump -T` lists per symbol): the oldest glibc the library loads on. `None` when it
/// needs no versioned glibc symbol; an error when the bytes are not a readable ELF64 file.
pub fn glibc_needed(bytes: &[u8]) -> Result<Option<Vec<u32>>, String> {
    use object::elf::FileHeader64;
    use object::read::elf::FileHeader;
    let e = |e: object::read::Error| format!("not a readable ELF64 shared library: {e}");
    let header = FileHeader64::<object::Endianness>::parse(bytes).map_err(e)?;
    let endian = header.endian().map_err(e)?;
    let sections = header.sections(endian, bytes).map_err(e)?;
    let Some((mut needs, link)) = sections.gnu_verneed(endian, bytes).map_err(e)? else {
        return Ok(None);
    };
    let strings = sections.strings(endian, bytes, link).map_err(e)?;
    let mut newest: Option<Vec<u32>> = None;
    while let Some((_file, mut aux)) = needs.next().map_err(e)? {
        while let Some(a) = aux.next().map_err(e)? {
            let name = a.name(endian, strings).map_err(e)?;
            let Some(v) = name.strip_prefix(b"GLIBC_") else {
                continue;
            };
            let parts: Option<Vec<u32>> = std::str::from_utf8(v)
                .ok()
                .and_then(|v| v.split('.').map(|p| p.parse().ok()).collect());
            if let Some(p) = parts
                && newest.as_ref().is_none_or(|n| p > *n)
            {
                newest = Some(p);
            }
        }
    }
    Ok(newest)
}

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
    /// The library is not an ELF64 shared library.
    #[error("{}: {reason}", path.display())]
    NotALibrary { path: PathBuf, reason: String },
    /// The archive could not be assembled (in memory, before anything is written).
    #[error("assembling the FMU: {0}")]
    Zip(#[source] zip::result::ZipError),
    /// The FMU could not be written: the file and the OS error; nothing is left under its name
    /// (a full disk left an empty `.partial` and two messages on one line).
    #[error(transparent)]
    Write(#[from] cosim::outfile::WriteError),
}

/// Writes the FMI `version` FMU of `config` (named `model_name` in its description) to `out`,
/// with the shared library `library` as `<platform folder>/yawdamp_damper.so`
/// (`binaries/linux64` for FMI 2.0, `binaries/x86_64-linux` for 3.0). The archive is assembled
/// in memory and written as every output is ([`cosim::outfile::write_atomic`]: its `.partial`,
/// synced, renamed when whole).
pub fn write_fmu(
    config: &DamperConfig,
    model_name: &str,
    version: FmiVersion,
    library: &Path,
    out: &Path,
) -> Result<Exported, ExportError> {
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
    let glibc = glibc_needed(&so).map_err(|reason| ExportError::NotALibrary {
        path: library.to_path_buf(),
        reason,
    })?;
    let md = model_description_of(version, config, model_name);
    let json = config.to_json();
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), md.as_bytes()),
        (format!("resources/{CONFIG_RESOURCE}"), json.as_bytes()),
        (
            format!("{}/{MODEL_IDENTIFIER}.so", version.platform_dir()),
            &so,
        ),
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
    Ok(Exported {
        glibc,
        library_bytes: so.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The glibc versions of an ELF's version needs, against `objdump -T`'s listing of the same
    /// file (binutils, an independent reader), for the library of this build; and a file that is
    /// not ELF is named as such.
    #[test]
    fn the_glibc_needed_is_the_newest_version_objdump_lists() {
        let exe = std::env::current_exe().unwrap();
        let bytes = std::fs::read(&exe).unwrap();
        let ours = glibc_needed(&bytes)
            .unwrap()
            .expect("a test binary needs glibc");
        let Ok(o) = std::process::Command::new("objdump")
            .arg("-T")
            .arg(&exe)
            .output()
        else {
            println!("SKIP the objdump comparison: no objdump (binutils)");
            return;
        };
        let text = String::from_utf8_lossy(&o.stdout);
        let newest = text
            .split(|c: char| c.is_whitespace() || c == '(' || c == ')')
            .filter_map(|w| w.strip_prefix("GLIBC_"))
            .filter_map(|v| {
                v.split('.')
                    .map(|p| p.parse::<u32>().ok())
                    .collect::<Option<Vec<u32>>>()
            })
            .max()
            .unwrap();
        assert_eq!(ours, newest, "objdump -T {}", exe.display());
        assert!(
            glibc_needed(b"not an ELF file")
                .unwrap_err()
                .contains("not a readable ELF64")
        );
    }
}
