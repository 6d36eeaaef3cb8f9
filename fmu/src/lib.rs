//! The shared library inside the FMUs of `orchestrator export-fmu`: the FMI 2.0 and the FMI 3.0
//! co-simulation C APIs over [`damper_proc::fmi::Slave`], both exported by the one library (the
//! functions' prefixes, `fmi2` and `fmi3`, keep them apart; an FMU of either version packs the
//! same file). Why hand-written: the kept Rust crate for FMU export (`fmi-export` 0.3) produces
//! FMI 3.0 only, and FMI 2.0 co-simulation is what most importing tools load (Simpack, Dymola,
//! Simulink, OMSimulator, FMPy); each C API is a flat set of functions, and the model logic
//! stays in safe Rust in `damper_proc::fmi`, shared by both.
//!
//! Which model an FMU runs is its `resources/damper.json` (a [`damper_proc::DamperConfig`]);
//! `fmi2Instantiate` (`fmi3InstantiateCoSimulation`) reads it and checks it against the GUID
//! (the instantiation token) of the model description. All `unsafe` code is in the modules
//! `ffi` (FMI 2.0) and `ffi3` (FMI 3.0), the only places it is allowed.
//!
//! ```no_run
//! // Not called from Rust: an importing tool loads the library and calls the FMI functions.
//! // The model it serves is the one `orchestrator export-fmu` wrote into the FMU:
//! let config = damper_proc::DamperConfig::from_name("fsd").unwrap();
//! std::fs::write("resources/damper.json", config.to_json()).unwrap();
//! ```

#[allow(unsafe_code)]
mod ffi;
#[allow(unsafe_code)]
mod ffi3;

use damper_proc::DamperConfig;
use damper_proc::fmi::{CONFIG_RESOURCE, Slave, guid};
use std::path::PathBuf;

/// Test hook (fault-injection tests of the importing side): when this environment variable
/// holds a time in seconds, `fmi2DoStep` aborts the process once the FMU's time reaches it — a
/// crashing FMU, as a supplier's faulty binary would be.
pub const ABORT_AT_ENV: &str = "YAWDAMP_FMU_TEST_ABORT_AT_S";

/// The directory of a `file:` URI as FMI 2.0 passes `fmuResourceLocation` (`file:///a/b`,
/// `file:/a/b`, `file://localhost/a/b`, percent-encoded).
pub fn path_of_file_uri(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file:")
        .ok_or_else(|| format!("fmuResourceLocation `{uri}` is not a file: URI"))?;
    let rest = if let Some(r) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let (host, path) = r.split_at(r.find('/').unwrap_or(r.len()));
        if !(host.is_empty() || host == "localhost") {
            return Err(format!("fmuResourceLocation `{uri}` names host `{host}`"));
        }
        path
    } else {
        rest
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3])
                .ok()
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            if let Some(b) = hex {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8(out)
        .map(PathBuf::from)
        .map_err(|_| format!("fmuResourceLocation `{uri}` is not UTF-8"))
}

/// Reads the configuration of an FMU from its resources (FMI 2.0: `fmuResourceLocation`, a
/// `file:` URI) and checks it against the GUID the importer read from the model description.
pub fn load_config(resource_uri: &str, expected_guid: &str) -> Result<DamperConfig, String> {
    load_config_in(&path_of_file_uri(resource_uri)?, expected_guid)
}

/// Reads the configuration from the resources folder `dir` (FMI 3.0: `resourcePath`, a native
/// path) and checks it against the GUID (FMI 3.0: the instantiation token) of the description.
pub fn load_config_in(dir: &std::path::Path, expected_guid: &str) -> Result<DamperConfig, String> {
    let path = dir.join(CONFIG_RESOURCE);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let config: DamperConfig =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let g = guid(&config);
    if g != expected_guid {
        return Err(format!(
            "{}: GUID {g} of the configuration differs from the model description's {expected_guid}",
            path.display()
        ));
    }
    Ok(config)
}

/// One instance behind an `fmi2Component`.
pub(crate) struct Instance {
    pub slave: Slave,
    pub name: String,
    pub logging_on: bool,
    pub abort_at_s: Option<f64>,
    pub time_s: f64,
}

impl Instance {
    pub(crate) fn new(config: &DamperConfig, name: &str, logging_on: bool) -> Self {
        let abort_at_s = std::env::var(ABORT_AT_ENV)
            .ok()
            .and_then(|v| v.parse().ok());
        Self {
            slave: Slave::new(config),
            name: name.to_string(),
            logging_on,
            abort_at_s,
            time_s: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_of_the_importers_parse() {
        assert_eq!(
            path_of_file_uri("file:///tmp/x%20y/resources").unwrap(),
            PathBuf::from("/tmp/x y/resources")
        );
        assert_eq!(
            path_of_file_uri("file:/tmp/r").unwrap(),
            PathBuf::from("/tmp/r")
        );
        assert_eq!(
            path_of_file_uri("file://localhost/tmp/r/").unwrap(),
            PathBuf::from("/tmp/r/")
        );
        assert!(path_of_file_uri("http://a/b").is_err());
        assert!(path_of_file_uri("file://server/b").is_err());
    }
}
