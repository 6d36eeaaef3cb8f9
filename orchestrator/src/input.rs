//! Input files read bounded (issue 20): a scenario, a study or bench file, a referenced CSV, a
//! run plan must be a regular file (not a FIFO, a device such as `/dev/zero`, or a directory) of
//! at most [`MAX_INPUT_BYTES`], and the read itself is bounded (`take`).

use std::io::Read;
use std::path::Path;

/// Largest input file read (scenario, study, bench, plan, irregularity CSV), bytes: 16 MiB.
/// ASSUMED: the largest shipped input is a few hundred kB; a measured irregularity of 100 km at
/// 0.25 m spacing with five columns is about 12 MB of CSV.
pub const MAX_INPUT_BYTES: u64 = 16 << 20;

/// Reads a whole input file: it must be a regular file of at most [`MAX_INPUT_BYTES`], in
/// UTF-8. The read itself is bounded too (`take`), in case the file grows after the check.
/// `what` names the file in the error (`scenario file`, `study file`, …).
pub fn read_input(path: &Path, what: &str) -> Result<String, String> {
    let p = path.display();
    let m = std::fs::metadata(path).map_err(|e| format!("{p}: cannot read the {what}: {e}"))?;
    if !m.is_file() {
        return Err(format!("{p}: the {what} is not a regular file (a FIFO, a device or a directory is not read)"));
    }
    if m.len() > MAX_INPUT_BYTES {
        return Err(format!("{p}: the {what} has {} bytes, more than the limit of {MAX_INPUT_BYTES} bytes (16 MiB)", m.len()));
    }
    let f = std::fs::File::open(path).map_err(|e| format!("{p}: cannot read the {what}: {e}"))?;
    let mut bytes = Vec::with_capacity(m.len() as usize);
    f.take(MAX_INPUT_BYTES + 1).read_to_end(&mut bytes).map_err(|e| format!("{p}: cannot read the {what}: {e}"))?;
    if bytes.len() as u64 > MAX_INPUT_BYTES {
        return Err(format!("{p}: the {what} grew beyond the limit of {MAX_INPUT_BYTES} bytes while being read"));
    }
    String::from_utf8(bytes).map_err(|e| format!("{p}: the {what} is not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()))
}

/// Checks, without reading it, that an input that exists is one [`read_input`] reads (a regular
/// file within the bound); `Ok` for a file that does not exist (the caller's own error names it).
pub fn check_existing_input(path: &Path, what: &str) -> Result<(), String> {
    let Ok(m) = std::fs::metadata(path) else { return Ok(()) };
    let p = path.display();
    if !m.is_file() {
        return Err(format!("{p}: the {what} is not a regular file (a FIFO, a device or a directory is not read)"));
    }
    if m.len() > MAX_INPUT_BYTES {
        return Err(format!("{p}: the {what} has {} bytes, more than the limit of {MAX_INPUT_BYTES} bytes (16 MiB)", m.len()));
    }
    Ok(())
}
