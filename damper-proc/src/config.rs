//! The damper model chosen for one position, as written in a scenario file
//! (`[dampers.front-left] model = "c800"`), and the factory that builds it.

use crate::fmu_import::FmuParams;
use crate::hydraulic::{HydraulicDamper, HydraulicParams};
use crate::maxwell::{LinearDashpot, LinearParams, Maxwell, MaxwellParams};
use crate::{Damper, ModelError};
use schemas::validate::{ConfigError, Validate};
use serde::{Deserialize, Serialize};

/// A damper model selected by name (`model = "…"`) with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DamperConfig {
    /// Ideal linear dashpot.
    Linear(LinearParams),
    /// Maxwell element with blow-off, all parameters given.
    Maxwell(MaxwellParams),
    /// Comparison preset: 200 kN·s/m, blow-off 16 kN, series 13.8 MN/m (the hydraulic damper's
    /// own, [`crate::maxwell::MaxwellParams::series_stiffness_n_per_m`]); `c400` … `c800` alike.
    C200(Preset),
    /// Comparison preset: 400 kN·s/m, blow-off 16 kN, series 13.8 MN/m.
    C400(Preset),
    /// Comparison preset: 600 kN·s/m, blow-off 16 kN, series 13.8 MN/m.
    C600(Preset),
    /// Comparison preset: 800 kN·s/m, blow-off 16 kN, series 13.8 MN/m.
    C800(Preset),
    /// The physical-parameter hydraulic double-cycle damper with the two FSD valves
    /// of the reference damper, see [`crate::hydraulic`].
    Fsd(HydraulicParams),
    /// The same hydraulic damper without FSD valves: the conventional reference damper.
    /// The `fsd_*` parameters are accepted and ignored.
    Hydraulic(HydraulicParams),
    /// A damper served by a process outside this library (any language), see docs/protocol.md.
    External(ExternalParams),
    /// A damper served by an FMI 2.0 or FMI 3.0 co-simulation FMU (any supplier's; the version
    /// from its model description), hosted by the damper process through the `fmu-import` crate,
    /// see [`crate::fmu_import`].
    Fmu(FmuParams),
}

/// Builds a named model's configuration with its defaults ([`DamperConfig::BY_NAME`]).
pub type MakeConfig = fn() -> DamperConfig;

/// A preset takes no parameters (an empty table that refuses any field).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, schemars::JsonSchema,
)]
#[serde(deny_unknown_fields)]
pub struct Preset {}

/// An external damper: either spawned from `command` by the orchestrator, or (without a
/// command) attached by the user to the position's services within `attach_timeout_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ExternalParams {
    /// Command line to spawn (program and arguments). The orchestrator appends
    /// `--run-id ID --position POS --iox-prefix PREFIX`.
    #[serde(default)]
    pub command: Vec<String>,
    /// How long to wait for the process to say hello, s.
    #[serde(default = "default_attach_timeout")]
    pub attach_timeout_s: f64,
}

fn default_attach_timeout() -> f64 {
    10.0
}

impl DamperConfig {
    /// The configuration as it rides on a vehicle moving at `speed_m_per_s`: a hydraulic
    /// damper's cooling air follows the vehicle speed (`thermal.vehicle_speed_m_per_s`, see
    /// [`crate::hydraulic::ThermalParams`]); the other models have no thermal state and are
    /// unchanged.
    pub fn on_vehicle(mut self, speed_m_per_s: f64) -> Self {
        if let DamperConfig::Fsd(p) | DamperConfig::Hydraulic(p) = &mut self {
            p.thermal.vehicle_speed_m_per_s = speed_m_per_s;
        }
        self
    }

    /// Parses a model name as given on the command line (`--damper front-left=c200`): the
    /// presets and the parameter-free models with their defaults ([`Self::BY_NAME`]).
    pub fn from_name(name: &str) -> Option<DamperConfig> {
        Self::BY_NAME
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, make)| make())
    }

    /// The one table of the models that can be given by name alone, with their defaults: what
    /// [`Self::from_name`] accepts and [`Self::names`] lists. Each entry's
    /// [`Self::model_name`] is its name (tested). Not here: `linear` (needs its damping),
    /// `external` (a process) and `fmu` (a file).
    pub const BY_NAME: &'static [(&'static str, MakeConfig)] = &[
        ("c200", || DamperConfig::C200(Preset {})),
        ("c400", || DamperConfig::C400(Preset {})),
        ("c600", || DamperConfig::C600(Preset {})),
        ("c800", || DamperConfig::C800(Preset {})),
        (
            "maxwell",
            || DamperConfig::Maxwell(MaxwellParams::default()),
        ),
        ("fsd", || DamperConfig::Fsd(HydraulicParams::default())),
        ("hydraulic", || {
            DamperConfig::Hydraulic(HydraulicParams::default())
        }),
    ];

    /// The names [`Self::from_name`] accepts, for help and error messages.
    pub fn names() -> impl Iterator<Item = &'static str> {
        Self::BY_NAME.iter().map(|(n, _)| *n)
    }

    /// [`Self::names`] as one comma-separated list.
    pub fn names_list() -> String {
        Self::names().collect::<Vec<_>>().join(", ")
    }

    /// Short model name (`c800`, `maxwell`, `external`, …).
    pub fn model_name(&self) -> &'static str {
        match self {
            DamperConfig::Linear(_) => "linear",
            DamperConfig::Maxwell(_) => "maxwell",
            DamperConfig::C200(_) => "c200",
            DamperConfig::C400(_) => "c400",
            DamperConfig::C600(_) => "c600",
            DamperConfig::C800(_) => "c800",
            DamperConfig::Fsd(_) => "fsd",
            DamperConfig::Hydraulic(_) => "hydraulic",
            DamperConfig::External(_) => "external",
            DamperConfig::Fmu(_) => "fmu",
        }
    }

    /// Builds the model. `External` is not buildable here: its process is the model.
    pub fn build(&self) -> Result<Box<dyn Damper>, ModelError> {
        self.validate("")?;
        Ok(match self {
            DamperConfig::Linear(p) => Box::new(LinearDashpot::new(*p)),
            DamperConfig::Maxwell(p) => Box::new(Maxwell::new(*p, "maxwell")),
            DamperConfig::C200(_) => Box::new(Maxwell::new(MaxwellParams::preset(200e3), "c200")),
            DamperConfig::C400(_) => Box::new(Maxwell::new(MaxwellParams::preset(400e3), "c400")),
            DamperConfig::C600(_) => Box::new(Maxwell::new(MaxwellParams::preset(600e3), "c600")),
            DamperConfig::C800(_) => Box::new(Maxwell::new(MaxwellParams::preset(800e3), "c800")),
            DamperConfig::Fsd(p) => Box::new(HydraulicDamper::new(p.clone(), true)),
            DamperConfig::Hydraulic(p) => Box::new(HydraulicDamper::new(p.clone(), false)),
            DamperConfig::External(_) => {
                return Err(ModelError::NotBuildable(
                    "external".into(),
                    "it runs as its own process".into(),
                ));
            }
            DamperConfig::Fmu(p) => crate::fmu_import::build(p).map_err(ModelError::Fmu)?,
        })
    }

    /// Canonical JSON of the configuration (what the process receives and digests).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("damper configuration serialises")
    }

    /// Parameter digest reported in `hello`: FNV-1a 64 of [`Self::to_json`].
    pub fn digest(&self) -> u64 {
        schemas::fnv1a64(self.to_json().as_bytes())
    }
}

impl Validate for DamperConfig {
    fn validate(&self, path: &str) -> Result<(), ConfigError> {
        match self {
            DamperConfig::Linear(p) => p.validate(path),
            DamperConfig::Maxwell(p) => p.validate(path),
            DamperConfig::Fsd(p) | DamperConfig::Hydraulic(p) => p.validate(path),
            DamperConfig::Fmu(p) => p.validate(path),
            DamperConfig::External(e) => schemas::validate::in_range(
                path,
                "attach_timeout_s",
                e.attach_timeout_s,
                0.01,
                3600.0,
            ),
            // No parameters to check (every variant listed: a new one must say what it checks).
            DamperConfig::C200(Preset {})
            | DamperConfig::C400(Preset {})
            | DamperConfig::C600(Preset {})
            | DamperConfig::C800(Preset {}) => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names table and the models agree: every name builds the model of that name, and
    /// names are unique.
    #[test]
    fn every_name_is_its_models_name() {
        let names: Vec<&str> = DamperConfig::names().collect();
        for n in &names {
            let c = DamperConfig::from_name(n).unwrap();
            assert_eq!(c.model_name(), *n);
            c.validate("").unwrap();
        }
        let mut unique = names.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), names.len());
        assert!(DamperConfig::from_name("linear").is_none());
    }

    #[test]
    fn presets_and_parameter_sets_parse_from_toml() {
        let c: DamperConfig = toml::from_str("model = \"c800\"").unwrap();
        assert_eq!(c, DamperConfig::C800(Preset {}));
        let m: DamperConfig =
            toml::from_str("model = \"maxwell\"\ndamping_ns_per_m = 3e5").unwrap();
        match m {
            DamperConfig::Maxwell(p) => {
                assert_eq!(p.damping_ns_per_m, 3e5);
                assert_eq!(p.blowoff_force_n, 16e3); // default kept
            }
            other => panic!("parsed {other:?}"),
        }
    }

    #[test]
    fn unknown_fields_and_models_are_refused() {
        let e = toml::from_str::<DamperConfig>("model = \"maxwell\"\ndampng_ns_per_m = 3e5")
            .unwrap_err();
        assert!(e.to_string().contains("dampng_ns_per_m"), "{e}");
        assert!(toml::from_str::<DamperConfig>("model = \"c900\"").is_err());
        assert!(toml::from_str::<DamperConfig>("model = \"c800\"\nfoo = 1").is_err());
    }

    #[test]
    fn negative_damping_is_named_with_its_value() {
        let c: DamperConfig =
            toml::from_str("model = \"linear\"\ndamping_ns_per_m = -5.0").unwrap();
        let e = c.validate("dampers.front-left").unwrap_err();
        assert_eq!(e.field, "dampers.front-left.damping_ns_per_m");
        assert_eq!(e.value, "-5");
    }

    #[test]
    fn json_round_trip_keeps_the_digest() {
        let c = DamperConfig::Maxwell(MaxwellParams::preset(123e3));
        let back: DamperConfig = serde_json::from_str(&c.to_json()).unwrap();
        assert_eq!(back.digest(), c.digest());
        assert_ne!(
            DamperConfig::C200(Preset {}).digest(),
            DamperConfig::C800(Preset {}).digest()
        );
    }
}
