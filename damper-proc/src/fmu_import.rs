//! A damper served by an FMU (`model = "fmu"`): the configuration only. This crate opens no file
//! and loads no library: the FMU is unpacked, checked, loaded and stepped by the `fmu-import`
//! crate, which the programs that host dampers (the `damper-proc` binary, the orchestrator) link
//! and install as the [`FmuHost`] at start. A program without it refuses `model = "fmu"` when the
//! damper is built, naming why.

use crate::Damper;
use schemas::validate::{ConfigError, Validate};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::OnceLock;

/// A start value for an FMU parameter (`parameters = { damping_ns_per_m = 2e5, heating = false }`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(untagged)]
pub enum FmuStart {
    Boolean(bool),
    Real(f64),
    String(String),
}

/// `model = "fmu"`: an FMU at `path` and how its variables map to the damper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FmuParams {
    /// The FMU file (relative paths from the working directory of the run).
    pub path: PathBuf,
    /// FMU input (causality input, Real; FMI 3.0: Float64) that takes the stroke, m.
    #[serde(default = "default_stroke")]
    pub stroke_input: String,
    /// FMU input that takes the stroke velocity, m/s; empty: the FMU has none.
    #[serde(default = "default_velocity")]
    pub velocity_input: String,
    /// FMU output (causality output, Real; FMI 3.0: Float64) that is the force, N, positive in
    /// tension.
    #[serde(default = "default_force")]
    pub force_output: String,
    /// Start values of FMU parameters by variable name, set before initialisation.
    #[serde(default)]
    pub parameters: BTreeMap<String, FmuStart>,
}

impl FmuParams {
    /// The FMU at `path` with the conventional variable names and no start values.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            stroke_input: default_stroke(),
            velocity_input: default_velocity(),
            force_output: default_force(),
            parameters: BTreeMap::new(),
        }
    }
}

fn default_stroke() -> String {
    crate::fmi::INPUT_STROKE.into()
}
fn default_velocity() -> String {
    crate::fmi::INPUT_VELOCITY.into()
}
fn default_force() -> String {
    crate::fmi::OUTPUT_FORCE.into()
}

/// What opens and runs an FMU: installed once per program by `fmu_import::install()`.
#[derive(Debug, Clone, Copy)]
pub struct FmuHost {
    /// Opens the FMU and checks it against the mapping (FMI 2.0 or 3.0, co-simulation, a binary
    /// for this platform, each mapped variable with its causality and type), loading no library:
    /// the preflight check. The message names the problem; the caller names the file.
    pub check: fn(&FmuParams) -> Result<(), String>,
    /// Unpacks, loads and instantiates the FMU as a damper.
    pub build: fn(&FmuParams) -> Result<Box<dyn Damper>, String>,
}

static HOST: OnceLock<FmuHost> = OnceLock::new();

/// Installs the program's FMU host (the first installation wins; later calls are ignored).
pub fn install_host(host: FmuHost) {
    let _ = HOST.set(host);
}

/// The program's FMU host, if one is installed.
pub fn host() -> Option<FmuHost> {
    HOST.get().copied()
}

/// Why a program without an FMU host cannot run `model = "fmu"`.
pub const NO_HOST: &str = "this program hosts no FMU (it does not link the fmu-import crate)";

impl Validate for FmuParams {
    /// The mapped names are not empty; with an installed [`FmuHost`], the FMU is opened and
    /// checked against them: this is the orchestrator's preflight check of `model = "fmu"`,
    /// before any process starts.
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        for (field, name) in [
            ("stroke_input", &self.stroke_input),
            ("force_output", &self.force_output),
        ] {
            if name.is_empty() {
                return Err(ConfigError::new(
                    schemas::validate::join(path, field),
                    "\"\"",
                    "must name an FMU variable",
                ));
            }
        }
        let Some(host) = host() else { return Ok(()) };
        (host.check)(self).map_err(|e| {
            ConfigError::new(
                schemas::validate::join(path, "path"),
                self.path.display(),
                e,
            )
        })
    }
}

/// Builds the damper of `model = "fmu"` through the installed host.
pub(crate) fn build(p: &FmuParams) -> Result<Box<dyn Damper>, String> {
    match host() {
        Some(h) => (h.build)(p),
        None => Err(NO_HOST.into()),
    }
}
