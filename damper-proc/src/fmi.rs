//! The FMI co-simulation view of a damper model, without any C: the variable table, the
//! `modelDescription.xml` generated from it (FMI 2.0 or 3.0, [`model_description_of`]), and the
//! slave state machine that the `fmu` crate's C APIs (`fmi2DoStep`, `fmi3DoStep`,
//! `fmi2GetReal`, `fmi3GetFloat64`, …) call. Safe Rust, testable here.
//!
//! **One parameter list.** The FMU parameters are the leaves of the model's own configuration as it
//! serialises ([`DamperConfig::to_json`]): `piston_diameter_m`, `oil.density_kg_per_m3`,
//! `rebound_valves[1].preload_n`, … — the same serde structs the scenario files and the
//! `damper-proc` binary read, so the XML cannot drift from the model. The start values are the
//! configuration's values (the defaults from the reference study for `fsd`/`hydraulic`, the preset
//! values for the C-presets). The unit of each variable comes from its name's unit suffix
//! ([`unit_of`]), the project's naming rule.
//!
//! **Inputs and stepping.** Inputs `stroke_m` (m) and `stroke_velocity_mps` (m/s) are the values
//! at the communication point `t_n` (FMI 2.0 semantics). `fmi2DoStep(t_n, h)` drives the model
//! with the stroke extrapolated from them at constant velocity over `[t_n, t_n + h]`
//! ([`StrokeInput::extrapolated`]) — exactly what the orchestrator sends a native damper under
//! the Jacobi and interface-Jacobian algorithms, so an FMU in the co-simulation steps bit for
//! bit like the native model there. (Under Gauss-Seidel a native damper is given the end
//! stroke as well; an FMI 2.0 slave is not, so there the FMU's result differs by the
//! extrapolation error.)
//!
//! **Outputs.** Every field of [`DamperSignals`] (`force_n`, chamber pressures, FSD travels and
//! bypass flows, `oil_temperature_c`, …) at the end of the step, including the interface
//! Jacobian `dforce_dstroke_n_per_m` (every step is [`Damper::step_with_jacobian`], whose force is
//! bit-identical to `step`'s; for the hydraulic model this costs one extra probe step).

use crate::{Damper, DamperConfig, DamperSignals, StrokeInput};
use schemas::validate::{self, Validate};
use serde_json::Value;

/// The `modelIdentifier` of every FMU exported by this project (the shared library's name in
/// `binaries/linux64/`, FMI 3.0: `binaries/x86_64-linux/`); which model it runs is in `resources/` ([`CONFIG_RESOURCE`]).
pub const MODEL_IDENTIFIER: &str = "yawdamp_damper";
/// The configuration the FMU runs with, inside the FMU's `resources/` folder (JSON of
/// [`DamperConfig`], the parameters' start values).
pub const CONFIG_RESOURCE: &str = "damper.json";
/// Conventional input names (the import side maps by them by default).
pub const INPUT_STROKE: &str = "stroke_m";
pub const INPUT_VELOCITY: &str = "stroke_velocity_mps";
/// Conventional force output name.
pub const OUTPUT_FORCE: &str = "force_n";
/// The unit of dimensionless variables in the model description (all base-unit exponents 0).
pub(crate) const DIMENSIONLESS: &str = "1";
/// Value reference of the first output (inputs are 0 and 1).
const FIRST_OUTPUT_VR: u32 = 2;
/// Value reference of the first parameter.
pub const FIRST_PARAMETER_VR: u32 = 1000;

/// A unit of the model description: its name and SI base-unit exponents (kg, m, s, K), plus
/// the offset for °C.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub k: i32,
    pub offset: f64,
}

const fn u(name: &'static str, kg: i32, m: i32, s: i32, k: i32) -> Unit {
    Unit {
        name,
        kg,
        m,
        s,
        k,
        offset: 0.0,
    }
}

/// Name suffix → unit, longest suffixes first (the first match wins).
const UNITS: &[(&str, Unit)] = &[
    ("_j_per_kg_k", u("J/(kg.K)", 0, 2, -2, -1)),
    ("_w_per_m2_k", u("W/(m2.K)", 1, 0, -3, -1)),
    ("_mm2_per_s", u("mm2/s", 0, 2, -1, 0)),
    ("_m3_per_s", u("m3/s", 0, 3, -1, 0)),
    ("_kg_per_m3", u("kg/m3", 1, -3, 0, 0)),
    ("_ns_per_m", u("N.s/m", 1, 0, -1, 0)),
    ("_n_per_m", u("N/m", 1, 0, -2, 0)),
    ("_m_per_s", u("m/s", 0, 1, -1, 0)),
    ("_per_k", u("1/K", 0, 0, 0, -1)),
    ("_kg_m2", u("kg.m2", 1, 2, 0, 0)),
    ("_pa_s", u("Pa.s", 1, -1, -1, 0)),
    ("_mps", u("m/s", 0, 1, -1, 0)),
    ("_m2", u("m2", 0, 2, 0, 0)),
    ("_m3", u("m3", 0, 3, 0, 0)),
    ("_kg", u("kg", 1, 0, 0, 0)),
    ("_pa", u("Pa", 1, -1, -2, 0)),
    (
        "_c",
        Unit {
            name: "degC",
            kg: 0,
            m: 0,
            s: 0,
            k: 1,
            offset: 273.15,
        },
    ),
    ("_m", u("m", 0, 1, 0, 0)),
    ("_n", u("N", 1, 1, -2, 0)),
    ("_s", u("s", 0, 0, 1, 0)),
];

/// The attributes of a unit's `BaseUnit` element (FMI 2.0 and SSP write it alike): the nonzero
/// SI exponents, the offset of °C, the factor of mm²/s.
pub(crate) fn base_unit_attributes(u: &Unit) -> String {
    use std::fmt::Write;
    let mut base = String::new();
    for (k, e) in [("kg", u.kg), ("m", u.m), ("s", u.s), ("K", u.k)] {
        if e != 0 {
            let _ = write!(base, r#" {k}="{e}""#);
        }
    }
    if u.offset != 0.0 {
        let _ = write!(base, r#" offset="{}""#, real(u.offset));
    }
    if u.name == "mm2/s" {
        base.push_str(r#" factor="1e-6""#);
    }
    base
}

/// The unit of a variable by its name's suffix (`…_n_per_m` → N/m); `None` for dimensionless
/// names (`air_fraction`, `polytropic_index`, `cq_max`, …).
pub fn unit_of(name: &str) -> Option<Unit> {
    let leaf = name.rsplit('.').next().unwrap_or(name);
    UNITS
        .iter()
        .find(|(suffix, _)| leaf.ends_with(suffix))
        .map(|(_, u)| *u)
}

/// The value of a parameter.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

/// One step of a parameter's path in the configuration's JSON.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Key {
    Field(String),
    Index(usize),
}

/// One FMU parameter: a leaf of the configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Structured FMI name (`fsd_rebound.boss_height_m`, `rebound_valves[1].preload_n`; array
    /// indices 1-based, as in Modelica).
    pub name: String,
    pub value_reference: u32,
    pub start: ParamValue,
    pub(crate) path: Vec<Key>,
}

/// The output variables: the fields of [`DamperSignals`], `force_n` first (value reference 2),
/// the others in name order.
pub fn output_names() -> Vec<String> {
    let mut names: Vec<String> = match serde_json::to_value(DamperSignals::default()) {
        Ok(Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    };
    names.sort_by_key(|n| (n != OUTPUT_FORCE, n.clone()));
    names
}

fn output_value(s: &DamperSignals, name: &str) -> Option<f64> {
    serde_json::to_value(s).ok()?.get(name)?.as_f64()
}

/// Errors of the FMI view.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FmiError {
    #[error("unknown value reference {0} for {1}")]
    UnknownValueReference(u32, &'static str),
    #[error("parameter `{0}` cannot be set after initialisation (variability fixed)")]
    FixedParameter(String),
    #[error("`{0}` is an output and cannot be set")]
    NotSettable(String),
    #[error("{0} is not allowed in this state ({1})")]
    State(&'static str, &'static str),
    #[error("the configuration does not build: {0}")]
    Build(String),
    #[error("the model returned a non-finite force ({0}) at t = {1} s")]
    NonFinite(f64, f64),
}

/// The configuration exported for a model name: the C-presets resolved to their Maxwell
/// parameters (so they appear as FMU parameters), everything else as [`DamperConfig::from_name`].
pub fn export_config(name: &str) -> Option<DamperConfig> {
    Some(expand_preset(DamperConfig::from_name(name)?))
}

/// A configuration with its parameters spelled out: a C-preset as the Maxwell parameters it
/// stands for (a preset has none of its own); any other configuration unchanged.
pub fn expand_preset(c: DamperConfig) -> DamperConfig {
    match c {
        DamperConfig::C200(_) => {
            DamperConfig::Maxwell(crate::maxwell::MaxwellParams::preset(200e3))
        }
        DamperConfig::C400(_) => {
            DamperConfig::Maxwell(crate::maxwell::MaxwellParams::preset(400e3))
        }
        DamperConfig::C600(_) => {
            DamperConfig::Maxwell(crate::maxwell::MaxwellParams::preset(600e3))
        }
        DamperConfig::C800(_) => {
            DamperConfig::Maxwell(crate::maxwell::MaxwellParams::preset(800e3))
        }
        other => other,
    }
}

/// The parameters of a configuration: every leaf of its JSON but the `model` tag, in order.
pub fn parameters(config: &DamperConfig) -> Vec<Parameter> {
    let mut out = Vec::new();
    let v = serde_json::to_value(config).unwrap_or(Value::Null);
    fn walk(v: &Value, name: &str, path: &mut Vec<Key>, out: &mut Vec<Parameter>) {
        let mut push = |start| {
            let value_reference = FIRST_PARAMETER_VR + out.len() as u32;
            out.push(Parameter {
                name: name.to_string(),
                value_reference,
                start,
                path: path.clone(),
            })
        };
        match v {
            Value::Object(m) => {
                for (k, x) in m {
                    if path.is_empty() && k == "model" {
                        continue;
                    }
                    path.push(Key::Field(k.clone()));
                    let n = if name.is_empty() {
                        k.clone()
                    } else {
                        format!("{name}.{k}")
                    };
                    walk(x, &n, path, out);
                    path.pop();
                }
            }
            Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    path.push(Key::Index(i));
                    walk(x, &format!("{name}[{}]", i + 1), path, out);
                    path.pop();
                }
            }
            Value::Bool(b) => push(ParamValue::Boolean(*b)),
            Value::Number(n) if n.is_i64() || n.is_u64() => {
                match n.as_i64().and_then(|i| i32::try_from(i).ok()) {
                    Some(i) => push(ParamValue::Integer(i)),
                    None => push(ParamValue::Real(n.as_f64().unwrap_or(f64::NAN))),
                }
            }
            Value::Number(n) => push(ParamValue::Real(n.as_f64().unwrap_or(f64::NAN))),
            Value::String(s) => push(ParamValue::String(s.clone())),
            Value::Null => {}
        }
    }
    walk(&v, "", &mut Vec::new(), &mut out);
    out
}

/// What the model description says of a parameter besides its name, type and start value.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterDoc {
    /// The first paragraph of its field's doc comment in the configuration structs (through
    /// their JSON Schema, the text `docs/scenario_reference.md` shows), on one line.
    pub description: String,
    /// The range its validation accepts ([`validate::record_ranges`] over the configuration's
    /// own `validate`): the model refuses a value outside it when the FMU is initialised. `min`
    /// is exclusive where the check is `> min` (`positive`); ±∞ where the check sets no bound.
    pub min: f64,
    pub min_exclusive: bool,
    pub max: f64,
}

/// The dotted path of a parameter as validation names it (`rebound_valves[0].preload_n`:
/// indices 0-based, where the FMI name is 1-based).
fn field_path(path: &[Key]) -> String {
    let mut out = String::new();
    for k in path {
        match k {
            Key::Field(f) => out = validate::join(&out, f),
            Key::Index(i) => out = format!("{out}[{i}]"),
        }
    }
    out
}

/// `node` with its `$ref`s followed and a lone `allOf` entry unwrapped.
fn resolve<'a>(root: &'a Value, mut node: &'a Value) -> &'a Value {
    for _ in 0..32 {
        if let Some(r) = node.get("$ref").and_then(Value::as_str) {
            let name = r.rsplit('/').next().unwrap_or(r);
            match root
                .get("$defs")
                .or_else(|| root.get("definitions"))
                .and_then(|d| d.get(name))
            {
                Some(def) => node = def,
                None => return node,
            }
        } else if let Some([one]) = node
            .get("allOf")
            .and_then(Value::as_array)
            .map(Vec::as_slice)
        {
            node = one;
        } else {
            return node;
        }
    }
    node
}

/// The schema of field `key` below `node`, looking through `oneOf`/`anyOf` alternatives (the
/// tagged enums and `Option`s) for the one that has it.
fn property<'a>(root: &'a Value, node: &'a Value, key: &str) -> Option<&'a Value> {
    let node = resolve(root, node);
    if let Some(p) = node.get("properties").and_then(|p| p.get(key)) {
        return Some(p);
    }
    ["oneOf", "anyOf"]
        .iter()
        .filter_map(|k| node.get(*k).and_then(Value::as_array))
        .flatten()
        .find_map(|alt| property(root, alt, key))
}

/// The description of the variable at `path` in the schema `root` (the field's own doc, else
/// its type's), empty where neither has one.
fn schema_description(root: &Value, path: &[Key]) -> String {
    let mut node = root;
    let mut doc = root.get("description");
    for k in path {
        let next = match k {
            Key::Field(f) => property(root, node, f),
            Key::Index(_) => resolve(root, node).get("items"),
        };
        let Some(next) = next else {
            return String::new();
        };
        node = next;
        doc = match k {
            // An array element: its type's doc when it has one, else the array field's.
            Key::Index(_) => resolve(root, node).get("description").or(doc),
            Key::Field(_) => node
                .get("description")
                .or_else(|| resolve(root, node).get("description")),
        };
    }
    doc.and_then(Value::as_str)
        .map(schemas::doc::first_paragraph)
        .unwrap_or_default()
}

/// The description and accepted range of every parameter of [`parameters`], in its order.
pub fn parameter_docs(config: &DamperConfig) -> Vec<ParameterDoc> {
    let schema = schemars::schema_for!(DamperConfig);
    let root = schema.as_value();
    let (_, ranges) = validate::record_ranges(|| config.validate(""));
    parameters(config)
        .iter()
        .map(|p| {
            let field = field_path(&p.path);
            // Several checks of one field: what all of them accept.
            let (mut min, mut min_exclusive, mut max) = (f64::NEG_INFINITY, false, f64::INFINITY);
            for r in ranges.iter().filter(|r| r.field == field) {
                if r.min > min || (r.min == min && r.min_exclusive) {
                    min = r.min;
                    min_exclusive = r.min_exclusive;
                }
                max = max.min(r.max);
            }
            ParameterDoc {
                description: schema_description(root, &p.path),
                min,
                min_exclusive,
                max,
            }
        })
        .collect()
}

pub(crate) fn leaf_mut<'a>(root: &'a mut Value, path: &[Key]) -> Option<&'a mut Value> {
    let mut v = root;
    for k in path {
        v = match k {
            Key::Field(f) => v.get_mut(f.as_str())?,
            Key::Index(i) => v.get_mut(*i)?,
        };
    }
    Some(v)
}

/// The GUID of the FMU of a configuration: FNV-1a 64 of its canonical JSON, so an FMU whose
/// `resources/damper.json` was edited no longer matches its model description.
pub fn guid(config: &DamperConfig) -> String {
    format!("{{yawdamp-{:016x}}}", config.digest())
}

pub(crate) fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

pub(crate) fn real(x: f64) -> String {
    // `{:e}` is the shortest representation that reads back to the same f64.
    format!("{x:e}")
}

/// The FMI version of a model description.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0 co-simulation: `<ScalarVariable>`, `binaries/linux64`.
    V2,
    /// FMI 3.0 co-simulation: typed variable elements, `binaries/x86_64-linux`, a `time` variable.
    V3,
}

impl FmiVersion {
    /// `fmiVersion` as written in the model description.
    pub fn as_str(self) -> &'static str {
        match self {
            FmiVersion::V2 => "2.0",
            FmiVersion::V3 => "3.0",
        }
    }

    /// The folder of the Linux x86-64 binary inside the FMU (the platform names of each version).
    pub fn platform_dir(self) -> &'static str {
        match self {
            FmiVersion::V2 => "binaries/linux64",
            FmiVersion::V3 => "binaries/x86_64-linux",
        }
    }
}

/// The value reference of FMI 3.0's independent variable `time` (FMI 2.0 has none): below the
/// parameters, above every output.
pub const TIME_VR: u32 = FIRST_PARAMETER_VR - 1;

/// The type, start value and bounds of one variable of the model description.
enum VarType {
    /// A Real (FMI 3.0: Float64) with its unit.
    Real {
        unit: String,
        start: Option<f64>,
        min: f64,
        max: f64,
    },
    /// An Integer (FMI 3.0: Int32).
    Integer {
        start: i32,
        min: f64,
        max: f64,
    },
    Boolean(bool),
    String(String),
}

/// One variable of the model description, whatever the FMI version.
struct VarSpec {
    name: String,
    value_reference: u32,
    description: String,
    /// `input`, `output` or `parameter`.
    causality: &'static str,
    /// `continuous` (inputs, outputs) or `fixed` (parameters).
    variability: &'static str,
    /// `calculated` (outputs) or `exact` (parameters); inputs have none.
    initial: Option<&'static str>,
    ty: VarType,
}

/// The variables of a configuration's FMU (inputs, outputs, parameters, in that order) and the
/// units they use: what both model descriptions are written from.
fn variable_table(config: &DamperConfig) -> (Vec<Unit>, Vec<VarSpec>) {
    let params = parameters(config);
    let outputs = output_names();
    let mut units: Vec<Unit> = Vec::new();
    for n in [INPUT_STROKE, INPUT_VELOCITY]
        .iter()
        .map(|s| s.to_string())
        .chain(outputs.iter().cloned())
        .chain(params.iter().map(|p| p.name.clone()))
    {
        if let Some(u) = unit_of(&n)
            && !units.iter().any(|x| x.name == u.name)
        {
            units.push(u);
        }
    }
    // A dimensionless Real (`air_fraction`, `cq_max`, …) has the unit "1" (no base unit), so that
    // every Real states a unit.
    let unit = |name: &str| unit_of(name).map_or(DIMENSIONLESS, |u| u.name).to_string();
    let unbounded = |unit: String, start: Option<f64>| VarType::Real {
        unit,
        start,
        min: f64::NEG_INFINITY,
        max: f64::INFINITY,
    };
    let input = |name: &str, vr: u32, description: &str| VarSpec {
        name: name.to_string(),
        value_reference: vr,
        description: description.to_string(),
        causality: "input",
        variability: "continuous",
        initial: None,
        ty: unbounded(unit(name), Some(0.0)),
    };
    let mut vars = vec![
        input(INPUT_STROKE, 0, "Stroke, positive in extension (rebound)"),
        input(INPUT_VELOCITY, 1, "Stroke velocity, positive in extension"),
    ];
    // The outputs' descriptions: their fields' docs in `DamperSignals`.
    let signals_schema = schemars::schema_for!(DamperSignals);
    for (i, n) in outputs.iter().enumerate() {
        vars.push(VarSpec {
            name: n.clone(),
            value_reference: FIRST_OUTPUT_VR + i as u32,
            description: schema_description(signals_schema.as_value(), &[Key::Field(n.into())]),
            causality: "output",
            variability: "continuous",
            initial: Some("calculated"),
            ty: unbounded(unit(n), None),
        });
    }
    for (p, doc) in params.iter().zip(parameter_docs(config)) {
        let ty = match &p.start {
            ParamValue::Real(v) => VarType::Real {
                unit: unit(&p.name),
                start: Some(*v),
                min: doc.min,
                max: doc.max,
            },
            ParamValue::Integer(v) => VarType::Integer {
                start: *v,
                min: doc.min,
                max: doc.max,
            },
            ParamValue::Boolean(v) => VarType::Boolean(*v),
            ParamValue::String(v) => VarType::String(v.clone()),
        };
        // FMI's `min` and `max` are inclusive: an exclusive bound (`> 0`) is written as the bound
        // and said in the description.
        let mut description = doc.description.clone();
        if doc.min_exclusive {
            description.push_str(&format!(" Must be > {}.", doc.min));
        }
        vars.push(VarSpec {
            name: p.name.clone(),
            value_reference: p.value_reference,
            description,
            causality: "parameter",
            variability: "fixed",
            initial: Some("exact"),
            ty,
        });
    }
    (units, vars)
}

/// The `start`, `min` and `max` attributes of a variable (the finite bounds only).
fn value_attributes(ty: &VarType) -> String {
    let bounds = |min: f64, max: f64| {
        let mut a = String::new();
        if min.is_finite() {
            a.push_str(&format!(r#" min="{}""#, real(min)));
        }
        if max.is_finite() {
            a.push_str(&format!(r#" max="{}""#, real(max)));
        }
        a
    };
    match ty {
        VarType::Real {
            unit,
            start,
            min,
            max,
        } => {
            let start = start.map_or(String::new(), |v| format!(r#" start="{}""#, real(v)));
            format!(
                r#" unit="{}"{start}{}"#,
                xml_escape(unit),
                bounds(*min, *max)
            )
        }
        VarType::Integer { start, min, max } => {
            format!(r#" start="{start}"{}"#, bounds(*min, *max))
        }
        VarType::Boolean(v) => format!(r#" start="{v}""#),
        VarType::String(v) => format!(r#" start="{}""#, xml_escape(v)),
    }
}

/// The head of a model description and its units, common to both versions.
fn description_head(
    x: &mut String,
    version: FmiVersion,
    config: &DamperConfig,
    model_name: &str,
    units: &[Unit],
) {
    use std::fmt::Write;
    let token = match version {
        FmiVersion::V2 => "guid",
        FmiVersion::V3 => "instantiationToken",
    };
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let v = version.as_str();
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="{v}" modelName="{}" {token}="{}" description="yawdamp yaw damper {} (FMI {v} co-simulation)" generationTool="yawdamp {}" variableNamingConvention="structured"{}>"#,
        xml_escape(model_name),
        guid(config),
        xml_escape(model_name),
        env!("CARGO_PKG_VERSION"),
        if version == FmiVersion::V2 {
            r#" numberOfEventIndicators="0""#
        } else {
            ""
        }
    );
    let _ = writeln!(
        x,
        "  <CoSimulation modelIdentifier=\"{MODEL_IDENTIFIER}\" {}/>",
        match version {
            FmiVersion::V2 =>
                r#"canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false""#,
            FmiVersion::V3 =>
                r#"canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUState="false" canSerializeFMUState="false" providesDirectionalDerivatives="false" providesAdjointDerivatives="false" hasEventMode="false" providesIntermediateUpdate="false" canReturnEarlyAfterIntermediateUpdate="false""#,
        }
    );
    let _ = writeln!(x, "  <UnitDefinitions>");
    for u in units {
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit{}/></Unit>"#,
            xml_escape(u.name),
            base_unit_attributes(u)
        );
    }
    let _ = writeln!(x, r#"    <Unit name="{DIMENSIONLESS}"><BaseUnit/></Unit>"#);
    let _ = writeln!(x, "  </UnitDefinitions>");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0" stopTime="1" stepSize="1e-4"/>"#
    );
}

/// The FMI 2.0 `modelDescription.xml` of a configuration (co-simulation).
pub fn model_description(config: &DamperConfig, model_name: &str) -> String {
    model_description_of(FmiVersion::V2, config, model_name)
}

/// The `modelDescription.xml` of a configuration (co-simulation) in FMI 2.0 or 3.0: the same
/// variables, value references, units, descriptions and bounds in each; FMI 3.0 adds its
/// independent variable `time` ([`TIME_VR`]).
pub fn model_description_of(
    version: FmiVersion,
    config: &DamperConfig,
    model_name: &str,
) -> String {
    use std::fmt::Write;
    let (units, vars) = variable_table(config);
    let mut x = String::new();
    description_head(&mut x, version, config, model_name, &units);
    let _ = writeln!(x, "  <ModelVariables>");
    let mut outputs = Vec::new();
    match version {
        FmiVersion::V2 => {
            for (i, v) in vars.iter().enumerate() {
                let index = i + 1;
                let ty = match v.ty {
                    VarType::Real { .. } => "Real",
                    VarType::Integer { .. } => "Integer",
                    VarType::Boolean(_) => "Boolean",
                    VarType::String(_) => "String",
                };
                let initial = v
                    .initial
                    .map_or(String::new(), |i| format!(r#" initial="{i}""#));
                // The inputs' attributes in the order they always had (cosmetic).
                let _ = writeln!(
                    x,
                    "    <!-- {index} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{}\" {}><{ty}{}/></ScalarVariable>",
                    xml_escape(&v.name),
                    v.value_reference,
                    if v.causality == "input" {
                        format!(
                            r#"causality="input" variability="continuous" description="{}""#,
                            xml_escape(&v.description)
                        )
                    } else {
                        format!(
                            r#"description="{}" causality="{}" variability="{}"{initial}"#,
                            xml_escape(&v.description),
                            v.causality,
                            v.variability
                        )
                    },
                    value_attributes(&v.ty)
                );
                if v.causality == "output" {
                    outputs.push(index.to_string());
                }
            }
        }
        FmiVersion::V3 => {
            let _ = writeln!(
                x,
                r#"    <Float64 name="time" valueReference="{TIME_VR}" description="Simulation time, s" causality="independent" variability="continuous"/>"#
            );
            for v in &vars {
                let ty = match v.ty {
                    VarType::Real { .. } => "Float64",
                    VarType::Integer { .. } => "Int32",
                    VarType::Boolean(_) => "Boolean",
                    VarType::String(_) => "String",
                };
                let initial = v
                    .initial
                    .map_or(String::new(), |i| format!(r#" initial="{i}""#));
                let head = format!(
                    r#"<{ty} name="{}" valueReference="{}" description="{}" causality="{}" variability="{}"{initial}"#,
                    xml_escape(&v.name),
                    v.value_reference,
                    xml_escape(&v.description),
                    v.causality,
                    v.variability
                );
                // FMI 3.0 gives a String its start value as a child element.
                let _ = match &v.ty {
                    VarType::String(s) => writeln!(
                        x,
                        r#"    {head}><Start value="{}"/></String>"#,
                        xml_escape(s)
                    ),
                    ty => writeln!(x, "    {head}{}/>", value_attributes(ty)),
                };
                if v.causality == "output" {
                    outputs.push(v.value_reference.to_string());
                }
            }
        }
    }
    let _ = writeln!(x, "  </ModelVariables>\n  <ModelStructure>");
    let (output, initial_unknown, attr, wrap) = match version {
        FmiVersion::V2 => ("Unknown", "Unknown", "index", true),
        FmiVersion::V3 => ("Output", "InitialUnknown", "valueReference", false),
    };
    for (list, element) in [("Outputs", output), ("InitialUnknowns", initial_unknown)] {
        if wrap {
            let _ = writeln!(x, "    <{list}>");
        }
        for k in &outputs {
            let indent = if wrap { "      " } else { "    " };
            let _ = writeln!(x, r#"{indent}<{element} {attr}="{k}"/>"#);
        }
        if wrap {
            let _ = writeln!(x, "    </{list}>");
        }
    }
    let _ = writeln!(x, "  </ModelStructure>\n</fmiModelDescription>");
    x
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    Instantiated,
    Initialization,
    Stepping,
    Failed,
}

impl State {
    fn name(self) -> &'static str {
        match self {
            State::Instantiated => "instantiated",
            State::Initialization => "initialization mode",
            State::Stepping => "stepping",
            State::Failed => "failed",
        }
    }
}

/// One FMU instance: the parameters (a JSON tree of the configuration), the inputs, and the
/// model, built when initialisation ends.
pub struct Slave {
    initial: Value,
    config: Value,
    params: Vec<Parameter>,
    n_outputs: usize,
    output_names: Vec<String>,
    stroke_m: f64,
    velocity_m_per_s: f64,
    outputs: DamperSignals,
    model: Option<Box<dyn Damper>>,
    time_s: f64,
    state: State,
}

impl std::fmt::Debug for Slave {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Slave({:?}, t = {})", self.state, self.time_s)
    }
}

impl Slave {
    /// An instance running `config` (its values the parameters' start values).
    pub fn new(config: &DamperConfig) -> Self {
        let initial = serde_json::to_value(config).unwrap_or(Value::Null);
        Self {
            config: initial.clone(),
            initial,
            params: parameters(config),
            n_outputs: output_names().len(),
            output_names: output_names(),
            stroke_m: 0.0,
            velocity_m_per_s: 0.0,
            outputs: DamperSignals::default(),
            model: None,
            time_s: 0.0,
            state: State::Instantiated,
        }
    }

    fn param(&self, vr: u32) -> Option<&Parameter> {
        vr.checked_sub(FIRST_PARAMETER_VR)
            .and_then(|i| self.params.get(i as usize))
    }

    fn param_value(&self, vr: u32) -> Option<Value> {
        let p = self.param(vr)?;
        let mut c = self.config.clone();
        leaf_mut(&mut c, &p.path).cloned()
    }

    fn set_param(&mut self, vr: u32, v: Value, ty: &'static str) -> Result<(), FmiError> {
        let p = self
            .param(vr)
            .ok_or(FmiError::UnknownValueReference(vr, ty))?
            .clone();
        if self.state == State::Stepping || self.state == State::Failed {
            return Err(FmiError::FixedParameter(p.name));
        }
        let matches = matches!(
            (&p.start, &v),
            (ParamValue::Real(_), Value::Number(_))
                | (ParamValue::Integer(_), Value::Number(_))
                | (ParamValue::Boolean(_), Value::Bool(_))
                | (ParamValue::String(_), Value::String(_))
        );
        if !matches {
            return Err(FmiError::UnknownValueReference(vr, ty));
        }
        if let Some(slot) = leaf_mut(&mut self.config, &p.path) {
            *slot = v;
        }
        Ok(())
    }

    pub fn set_real(&mut self, vr: u32, v: f64) -> Result<(), FmiError> {
        match vr {
            0 => self.stroke_m = v,
            1 => self.velocity_m_per_s = v,
            _ if (FIRST_OUTPUT_VR..FIRST_OUTPUT_VR + self.n_outputs as u32).contains(&vr) => {
                return Err(FmiError::NotSettable(
                    self.output_names[(vr - FIRST_OUTPUT_VR) as usize].clone(),
                ));
            }
            _ => {
                let n = serde_json::Number::from_f64(v)
                    .map(Value::Number)
                    .unwrap_or(Value::Null);
                return self.set_param(vr, n, "Real");
            }
        }
        Ok(())
    }

    pub fn get_real(&self, vr: u32) -> Result<f64, FmiError> {
        match vr {
            0 => Ok(self.stroke_m),
            1 => Ok(self.velocity_m_per_s),
            _ if vr >= FIRST_OUTPUT_VR && vr < FIRST_OUTPUT_VR + self.n_outputs as u32 => {
                output_value(
                    &self.outputs,
                    &self.output_names[(vr - FIRST_OUTPUT_VR) as usize],
                )
                .ok_or(FmiError::UnknownValueReference(vr, "Real"))
            }
            _ => match (self.param(vr).map(|p| &p.start), self.param_value(vr)) {
                (Some(ParamValue::Real(_)), Some(v)) => v
                    .as_f64()
                    .ok_or(FmiError::UnknownValueReference(vr, "Real")),
                _ => Err(FmiError::UnknownValueReference(vr, "Real")),
            },
        }
    }

    pub fn set_integer(&mut self, vr: u32, v: i32) -> Result<(), FmiError> {
        self.set_param(vr, Value::from(v), "Integer")
    }

    pub fn get_integer(&self, vr: u32) -> Result<i32, FmiError> {
        match (self.param(vr).map(|p| &p.start), self.param_value(vr)) {
            (Some(ParamValue::Integer(_)), Some(v)) => v
                .as_i64()
                .and_then(|i| i32::try_from(i).ok())
                .ok_or(FmiError::UnknownValueReference(vr, "Integer")),
            _ => Err(FmiError::UnknownValueReference(vr, "Integer")),
        }
    }

    pub fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), FmiError> {
        self.set_param(vr, Value::Bool(v), "Boolean")
    }

    pub fn get_boolean(&self, vr: u32) -> Result<bool, FmiError> {
        match (self.param(vr).map(|p| &p.start), self.param_value(vr)) {
            (Some(ParamValue::Boolean(_)), Some(Value::Bool(b))) => Ok(b),
            _ => Err(FmiError::UnknownValueReference(vr, "Boolean")),
        }
    }

    pub fn set_string(&mut self, vr: u32, v: &str) -> Result<(), FmiError> {
        self.set_param(vr, Value::String(v.to_string()), "String")
    }

    pub fn get_string(&self, vr: u32) -> Result<String, FmiError> {
        match (self.param(vr).map(|p| &p.start), self.param_value(vr)) {
            (Some(ParamValue::String(_)), Some(Value::String(s))) => Ok(s),
            _ => Err(FmiError::UnknownValueReference(vr, "String")),
        }
    }

    /// `fmi2SetupExperiment`: the start time.
    pub fn setup_experiment(&mut self, start_time_s: f64) -> Result<(), FmiError> {
        if self.state != State::Instantiated {
            return Err(FmiError::State("fmi2SetupExperiment", self.state.name()));
        }
        self.time_s = start_time_s;
        Ok(())
    }

    pub fn enter_initialization(&mut self) -> Result<(), FmiError> {
        if self.state != State::Instantiated {
            return Err(FmiError::State(
                "fmi2EnterInitializationMode",
                self.state.name(),
            ));
        }
        self.state = State::Initialization;
        Ok(())
    }

    /// Builds the model from the parameters and initialises it at rest at the current inputs.
    pub fn exit_initialization(&mut self) -> Result<(), FmiError> {
        if self.state != State::Initialization {
            return Err(FmiError::State(
                "fmi2ExitInitializationMode",
                self.state.name(),
            ));
        }
        let config: DamperConfig = serde_json::from_value(self.config.clone())
            .map_err(|e| FmiError::Build(e.to_string()))?;
        let mut model = config.build().map_err(|e| FmiError::Build(e.to_string()))?;
        self.outputs = model.initialize(self.stroke_m, self.velocity_m_per_s);
        self.model = Some(model);
        self.state = State::Stepping;
        Ok(())
    }

    /// `fmi2DoStep(t, h)`: one step on the stroke extrapolated from the current inputs.
    pub fn do_step(&mut self, _current_time_s: f64, step_s: f64) -> Result<(), FmiError> {
        let Some(model) = self
            .model
            .as_mut()
            .filter(|_| self.state == State::Stepping)
        else {
            return Err(FmiError::State("fmi2DoStep", self.state.name()));
        };
        let input = StrokeInput::extrapolated(self.stroke_m, self.velocity_m_per_s, step_s);
        let s = model.step_with_jacobian(&input, step_s);
        self.time_s += step_s;
        self.outputs = s;
        if !s.force_n.is_finite() {
            self.state = State::Failed;
            return Err(FmiError::NonFinite(s.force_n, self.time_s));
        }
        Ok(())
    }

    /// `fmi2Reset`: back to the instantiated state with the start values.
    pub fn reset(&mut self) {
        self.config = self.initial.clone();
        self.model = None;
        self.outputs = DamperSignals::default();
        self.stroke_m = 0.0;
        self.velocity_m_per_s = 0.0;
        self.time_s = 0.0;
        self.state = State::Instantiated;
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) {
        self.model = None;
        self.state = State::Failed;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every parameter and output of the exported models has a unit from its name, except the
    /// known dimensionless ones (checked against the names in the parameter structs' docs).
    #[test]
    fn every_exported_variable_has_its_unit_or_is_dimensionless() {
        let dimensionless = [
            "air_fraction",
            "polytropic_index",
            "cq_max",
            "critical_flow_number",
            "heating",
            "air_speed_fraction_of_vehicle_speed",
            "emissivity",
        ];
        for name in DamperConfig::names() {
            let c = export_config(name).unwrap();
            for p in parameters(&c) {
                let leaf = p.name.rsplit('.').next().unwrap();
                let leaf = leaf.split('[').next().unwrap();
                assert!(
                    unit_of(&p.name).is_some() || dimensionless.contains(&leaf),
                    "{name}: {} has no unit",
                    p.name
                );
            }
        }
        assert_eq!(unit_of("fsd_rebound.boss_height_m").unwrap().name, "m");
        assert_eq!(unit_of("damping_ns_per_m").unwrap().name, "N.s/m");
        assert_eq!(unit_of("series_stiffness_n_per_m").unwrap().name, "N/m");
        assert_eq!(unit_of("oil_temperature_c").unwrap().name, "degC");
        assert_eq!(unit_of(INPUT_VELOCITY).unwrap().name, "m/s");
        assert_eq!(unit_of(OUTPUT_FORCE).unwrap().name, "N");
    }

    /// The parameter list is the configuration: setting every parameter to its start value
    /// and building gives the same configuration (digest), and a changed parameter reaches the
    /// model (the C800 preset's damping set to 200 kN·s/m steps exactly like C200).
    #[test]
    fn parameters_round_trip_and_reach_the_model() {
        let c = export_config("c800").unwrap();
        let ps = parameters(&c);
        let damping = ps.iter().find(|p| p.name == "damping_ns_per_m").unwrap();
        let mut a = Slave::new(&c);
        a.set_real(damping.value_reference, 200e3).unwrap();
        let mut b = Slave::new(&export_config("c200").unwrap());
        for s in [&mut a, &mut b] {
            s.setup_experiment(0.0).unwrap();
            s.enter_initialization().unwrap();
            s.exit_initialization().unwrap();
        }
        for n in 0..100 {
            let t = n as f64 * 1e-3;
            for s in [&mut a, &mut b] {
                s.set_real(0, 3e-3 * (10.0 * t).sin()).unwrap();
                s.set_real(1, 3e-2 * (10.0 * t).cos()).unwrap();
                s.do_step(t, 1e-3).unwrap();
            }
            assert_eq!(
                a.get_real(2).unwrap().to_bits(),
                b.get_real(2).unwrap().to_bits()
            );
        }
        assert!(a.get_real(2).unwrap().abs() > 100.0);
        assert_eq!(
            a.set_real(damping.value_reference, 1.0),
            Err(FmiError::FixedParameter("damping_ns_per_m".into()))
        );
        assert!(matches!(a.set_real(2, 1.0), Err(FmiError::NotSettable(_))));
        let fsd = export_config("fsd").unwrap();
        let s = Slave::new(&fsd);
        for p in parameters(&fsd) {
            match p.start {
                ParamValue::Real(v) => {
                    assert_eq!(s.get_real(p.value_reference).unwrap(), v, "{}", p.name)
                }
                ParamValue::Boolean(v) => {
                    assert_eq!(s.get_boolean(p.value_reference).unwrap(), v, "{}", p.name)
                }
                ParamValue::Integer(v) => {
                    assert_eq!(s.get_integer(p.value_reference).unwrap(), v, "{}", p.name)
                }
                ParamValue::String(ref v) => {
                    assert_eq!(&s.get_string(p.value_reference).unwrap(), v, "{}", p.name)
                }
            }
        }
    }

    /// Every parameter and output of every exported model has a description, and every number
    /// parameter the range its validation accepts, finite at both ends and holding its start
    /// value; the XML carries them (the boss height: its doc and the validated [0, 0.02] m).
    #[test]
    fn every_parameter_has_a_description_and_a_finite_validated_range() {
        let mut missing = Vec::new();
        for name in DamperConfig::names() {
            let c = export_config(name).unwrap();
            for (p, d) in parameters(&c).iter().zip(parameter_docs(&c)) {
                if d.description.len() < 10 {
                    missing.push(format!("{name}: {} has no description", p.name));
                }
                let start = match p.start {
                    ParamValue::Real(v) => v,
                    ParamValue::Integer(v) => f64::from(v),
                    _ => continue,
                };
                if !(d.min.is_finite() && d.max.is_finite()) {
                    missing.push(format!("{name}: {} accepts [{}, {}]", p.name, d.min, d.max));
                } else {
                    assert!(
                        d.min <= start && start <= d.max && !(d.min_exclusive && start == d.min),
                        "{name}: {} = {start} outside its range [{}, {}]",
                        p.name,
                        d.min,
                        d.max
                    );
                }
            }
            let x = model_description(&c, name);
            // Every variable has a description (the model's own is the one more).
            assert_eq!(
                x.matches("<ScalarVariable ").count(),
                x.matches(r#"description=""#).count() - 1,
                "{name}: a variable without a description"
            );
            for l in x.lines().filter(|l| l.contains(r#"description="""#)) {
                missing.push(format!("{name}: empty description: {}", l.trim()));
            }
        }
        assert!(missing.is_empty(), "{}", missing.join("\n"));
        let x = model_description(&export_config("fsd").unwrap(), "fsd");
        // Every Real states its unit, the dimensionless ones "1".
        assert_eq!(
            x.matches("<Real").count(),
            x.matches("<Real unit=").count(),
            "a Real without a unit"
        );
        assert!(
            x.contains(r#"name="oil.air_fraction""#)
                && x.contains(r#"<Real unit="1" start="1e-3""#)
        );
        let line = x
            .lines()
            .find(|l| l.contains(r#"name="fsd_rebound.boss_height_m""#))
            .unwrap();
        assert!(
            line.contains(r#"start="1.4e-3" min="0e0" max="2e-2""#) && line.contains("oss"),
            "{line}"
        );
        assert!(
            x.contains(r#"name="force_n" valueReference="2" description=""#),
            "the force output's description"
        );
    }

    /// The model description lists each parameter once with its start value, and the outputs
    /// in the model structure (an independent count of the XML against the parameter list).
    #[test]
    fn model_description_lists_every_parameter() {
        let c = export_config("fsd").unwrap();
        let x = model_description(&c, "fsd");
        let n = parameters(&c).len();
        assert!(n > 80, "{n}");
        assert_eq!(x.matches(r#"causality="parameter""#).count(), n);
        assert_eq!(
            x.matches(r#"causality="output""#).count(),
            output_names().len()
        );
        assert!(x.contains(r#"name="fsd_rebound.boss_height_m" valueReference="#));
        assert!(
            x.contains(r#"<Real unit="m" start="1.4e-3" min="0e0" max="2e-2"/>"#),
            "boss height start"
        );
    }

    /// The FMI 3.0 description has the FMI 2.0 one's variables: the same names, value
    /// references, causalities, types (Real → Float64, Integer → Int32), start values, bounds
    /// and descriptions (read back with an XML parser from both), plus the independent `time`,
    /// whose value reference no other variable has; the outputs in the model structure.
    #[test]
    fn the_fmi3_description_has_the_fmi2_variables_and_time() {
        for name in ["fsd", "c800"] {
            let c = export_config(name).unwrap();
            let x2 = model_description_of(FmiVersion::V2, &c, name);
            let x3 = model_description_of(FmiVersion::V3, &c, name);
            let d2 = roxmltree::Document::parse(&x2).unwrap();
            let d3 = roxmltree::Document::parse(&x3).unwrap();
            let r3 = d3.root_element();
            assert_eq!(r3.attribute("fmiVersion"), Some("3.0"));
            assert_eq!(r3.attribute("instantiationToken"), Some(guid(&c).as_str()));
            assert!(r3.attribute("guid").is_none());
            let cs = r3
                .children()
                .find(|n| n.has_tag_name("CoSimulation"))
                .unwrap();
            assert_eq!(cs.attribute("modelIdentifier"), Some(MODEL_IDENTIFIER));
            let vars3: Vec<_> = r3
                .children()
                .find(|n| n.has_tag_name("ModelVariables"))
                .unwrap()
                .children()
                .filter(|n| n.is_element())
                .collect();
            let vars2: Vec<_> = d2
                .descendants()
                .filter(|n| n.has_tag_name("ScalarVariable"))
                .collect();
            let time = vars3[0];
            assert_eq!(
                (time.tag_name().name(), time.attribute("name")),
                ("Float64", Some("time"))
            );
            assert_eq!(time.attribute("causality"), Some("independent"));
            assert_eq!(
                time.attribute("valueReference"),
                Some(TIME_VR.to_string().as_str())
            );
            assert_eq!(vars3.len(), vars2.len() + 1, "{name}");
            for (v2, v3) in vars2.iter().zip(&vars3[1..]) {
                let t2 = v2.children().find(|n| n.is_element()).unwrap();
                let ty = match t2.tag_name().name() {
                    "Real" => "Float64",
                    "Integer" => "Int32",
                    other => other,
                };
                assert_eq!(v3.tag_name().name(), ty, "{:?}", v2.attribute("name"));
                for a in [
                    "name",
                    "valueReference",
                    "causality",
                    "variability",
                    "initial",
                    "description",
                ] {
                    assert_eq!(
                        v3.attribute(a),
                        v2.attribute(a),
                        "{name}: {a} of {:?}",
                        v2.attribute("name")
                    );
                }
                let start3 = if ty == "String" {
                    v3.children()
                        .find(|n| n.has_tag_name("Start"))
                        .and_then(|s| s.attribute("value"))
                } else {
                    v3.attribute("start")
                };
                assert_eq!(start3, t2.attribute("start"), "{:?}", v2.attribute("name"));
                for a in ["min", "max", "unit"] {
                    assert_eq!(
                        v3.attribute(a),
                        t2.attribute(a),
                        "{a} of {:?}",
                        v2.attribute("name")
                    );
                }
                let vr: u32 = v3.attribute("valueReference").unwrap().parse().unwrap();
                assert_ne!(vr, TIME_VR);
            }
            let structure = r3
                .children()
                .find(|n| n.has_tag_name("ModelStructure"))
                .unwrap();
            let outputs: Vec<_> = structure
                .children()
                .filter(|n| n.has_tag_name("Output"))
                .map(|n| {
                    n.attribute("valueReference")
                        .unwrap()
                        .parse::<u32>()
                        .unwrap()
                })
                .collect();
            let expected: Vec<u32> = (0..output_names().len() as u32)
                .map(|i| FIRST_OUTPUT_VR + i)
                .collect();
            assert_eq!(outputs, expected);
            assert_eq!(
                structure
                    .children()
                    .filter(|n| n.has_tag_name("InitialUnknown"))
                    .count(),
                expected.len()
            );
            assert!(*expected.last().unwrap() < TIME_VR);
        }
    }

    /// The FMU against the bench, and what separates them. Driven as FMPy drives it (the exact
    /// sine sampled at each communication point, constant velocity over the step), the FMU with
    /// the bench's configuration (oil at the point's 40 °C, heating off) gives the native bench
    /// loop (`bench::run_in_process`: the exact sine at both ends of each step) at 5 mm / 2 Hz
    /// within 0.05 N at 0.1 ms: the input extrapolation's error, of second order in the step
    /// (halving it divides the difference by ≈ 4: measured 0.047, 0.012, 0.0030 N at 0.1, 0.05,
    /// 0.025 ms). The exported default has heating on: the oil warms by the damper's own
    /// dissipation and the valve transitions move, hundreds of newtons over the point's two
    /// cycles, and the same native model stepped on the bench's exact input with heating on is
    /// again within the input error of that FMU: the oil temperature alone is the difference.
    #[test]
    fn the_fmu_gives_the_bench_loop_and_heating_is_the_only_difference() {
        let w = 2.0 * std::f64::consts::PI * 2.0;
        let point = crate::bench::BenchPoint::new(
            "fsd-5mm-2hz",
            "fmu",
            export_config("fsd").unwrap(),
            5e-3,
            2.0,
        );
        // Largest |F_fmu − F_reference| over the point, and the reference's peak.
        let fmu_against = |config: &DamperConfig, h: f64, reference: &[f64]| {
            let mut s = Slave::new(config);
            s.setup_experiment(0.0).unwrap();
            s.enter_initialization().unwrap();
            s.set_real(0, 0.0).unwrap();
            s.set_real(1, 5e-3 * w).unwrap();
            s.exit_initialization().unwrap();
            let mut worst = 0.0f64;
            for (k, f_ref) in reference.iter().enumerate() {
                let t = k as f64 * h;
                s.set_real(0, 5e-3 * (w * t).sin()).unwrap();
                s.set_real(1, 5e-3 * w * (w * t).cos()).unwrap();
                s.do_step(t, h).unwrap();
                worst = worst.max((s.get_real(2).unwrap() - f_ref).abs());
            }
            worst
        };
        let bench = |h: f64| -> Vec<f64> {
            let tr = crate::bench::run_in_process(&point, h).unwrap();
            tr.signals[1..].iter().map(|s| s.force_n).collect()
        };
        let errors: Vec<f64> = [1e-4, 5e-5, 2.5e-5]
            .iter()
            .map(|&h| fmu_against(&point.bench_model(), h, &bench(h)))
            .collect();
        assert!(errors[0] < 0.05, "{errors:?}");
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!((3.0..5.0).contains(&ratio), "second order: {errors:?}");
        }
        // Heating on (the exported default) against the bench: the oil temperature moves the loop.
        let h = 1e-4;
        let exported = export_config("fsd").unwrap();
        let heated = fmu_against(&exported, h, &bench(h));
        assert!(heated > 100.0, "{heated} N");
        // The same heated model on the bench's exact input: within the input error again.
        let mut d = exported.build().unwrap();
        let n = (point.duration_s() / h).round() as u64;
        d.initialize(0.0, 5e-3 * w);
        let heated_native: Vec<f64> = (0..n)
            .map(|k| {
                d.step(&crate::bench::bench_step_input(&point, k, h), h)
                    .force_n
            })
            .collect();
        let input_only = fmu_against(&exported, h, &heated_native);
        assert!(input_only < 0.05, "{input_only} N (heated {heated} N)");
    }
}
