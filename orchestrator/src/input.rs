//! Input files read bounded: a scenario, a study or bench file, a referenced CSV, a
//! run plan must be a regular file (not a FIFO, a device such as `/dev/zero`, or a directory) of
//! at most [`MAX_INPUT_BYTES`], and the read itself is bounded (`take`).

use std::io::Read;
use std::path::Path;

/// Largest input file read (scenario, study, bench, plan, irregularity CSV), bytes: 16 MiB.
/// ASSUMED: the largest shipped input is a few hundred kB; a measured irregularity of 100 km at
/// 0.25 m spacing with five columns is about 12 MB of CSV.
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Why an input file is not read. Each names the file and what it is.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{path}: cannot read the {what}: {source}")]
    Read {
        path: String,
        what: String,
        source: std::io::Error,
    },
    #[error(
        "{path}: the {what} is not a regular file (a FIFO, a device or a directory is not read)"
    )]
    NotRegular { path: String, what: String },
    #[error(
        "{path}: the {what} has {bytes} bytes, more than the limit of {MAX_INPUT_BYTES} bytes (16 MiB)"
    )]
    TooLarge {
        path: String,
        what: String,
        bytes: u64,
    },
    #[error("{path}: the {what} grew beyond the limit of {MAX_INPUT_BYTES} bytes while being read")]
    Grew { path: String, what: String },
    #[error("{path}: the {what} is not UTF-8 text (invalid byte at offset {offset})")]
    NotUtf8 {
        path: String,
        what: String,
        offset: usize,
    },
}

/// Reads a whole input file: it must be a regular file of at most [`MAX_INPUT_BYTES`], in
/// UTF-8. The read itself is bounded too (`take`), in case the file grows after the check.
/// `what` names the file in the error (`scenario file`, `study file`, …).
pub fn read_input(path: &Path, what: &str) -> Result<String, InputError> {
    let p = || path.display().to_string();
    let read = |source| InputError::Read {
        path: p(),
        what: what.into(),
        source,
    };
    let m = std::fs::metadata(path).map_err(read)?;
    check_metadata(&m, path, what)?;
    let f = std::fs::File::open(path).map_err(read)?;
    let mut bytes = Vec::with_capacity(m.len() as usize);
    f.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read)?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(InputError::Grew {
            path: p(),
            what: what.into(),
        });
    }
    String::from_utf8(bytes).map_err(|e| InputError::NotUtf8 {
        path: p(),
        what: what.into(),
        offset: e.utf8_error().valid_up_to(),
    })
}

/// Checks, without reading it, that an input that exists is one [`read_input`] reads (a regular
/// file within the bound); `Ok` for a file that does not exist (the caller's own error names it).
pub fn check_existing_input(path: &Path, what: &str) -> Result<(), InputError> {
    let Ok(m) = std::fs::metadata(path) else {
        return Ok(());
    };
    check_metadata(&m, path, what)
}

fn check_metadata(m: &std::fs::Metadata, path: &Path, what: &str) -> Result<(), InputError> {
    if !m.is_file() {
        return Err(InputError::NotRegular {
            path: path.display().to_string(),
            what: what.into(),
        });
    }
    if m.len() > MAX_INPUT_BYTES {
        return Err(InputError::TooLarge {
            path: path.display().to_string(),
            what: what.into(),
            bytes: m.len(),
        });
    }
    Ok(())
}
