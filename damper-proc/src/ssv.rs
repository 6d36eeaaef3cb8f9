//! A damper's parameters as SSP parameter values (`.ssv`, SSP 1.0
//! `SystemStructureParameterValues`): the file a supplier is handed with a design, and reads back.
//!
//! **Export** ([`to_ssv`]): one `ssv:Parameter` per parameter of the FMU view
//! ([`crate::fmi::parameters`]: the same structured names, `fsd_rebound.boss_height_m`,
//! `rebound_valves[1].preload_n`, so a `.ssv` applies to our exported FMU unchanged), each
//! Real with its unit, every unit defined in `ssv:Units` (SI base-unit exponents, °C with its
//! offset); the damper model in an annotation of type [`ANNOTATION_TYPE`]. Reals are written in
//! the shortest form that reads back to the same `f64`, so a round trip is exact.
//!
//! **Import** ([`from_ssv`]): the model's own defaults, each parameter of the file set on them
//! by name (a parameter the file does not list keeps the model's default), then the whole
//! configuration validated as a scenario's is. A name the model does not have, a value of the
//! wrong type, a Real in another unit than the parameter's (no conversion is made) or a value
//! the model refuses is an error naming the parameter.

use crate::DamperConfig;
use crate::fmi::{DIMENSIONLESS, ParamValue, expand_preset, leaf_mut, parameters, real, unit_of};
use schemas::validate::Validate;
use serde_json::Value;
use std::fmt::Write;

/// The SSV namespace (SSP 1.0).
pub const SSV_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
/// The SSP common namespace (units, annotations).
pub const SSC_NS: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";
/// The annotation that names the damper model (`<yawdamp:Damper model="fsd"/>`).
pub const ANNOTATION_TYPE: &str = "org.yawdamp.damper";
/// The namespace of that annotation's element.
pub const YAWDAMP_NS: &str = "urn:yawdamp:damper";

/// Why an `.ssv` file is not a damper's parameters.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SsvError {
    #[error("not an SSP parameter-values file: {0}")]
    Xml(String),
    #[error(
        "which damper model: no `{ANNOTATION_TYPE}` annotation, and the parameter set's name `{0}` is no model (one of {1})"
    )]
    NoModel(String, String),
    #[error("the annotation names the damper model `{0}`, which does not exist (one of {1})")]
    UnknownModel(String, String),
    #[error("parameter `{0}`: the {1} model has no such parameter")]
    UnknownParameter(String, &'static str),
    #[error("parameter `{name}`: a {found} value for a {expected} parameter")]
    Type {
        name: String,
        expected: &'static str,
        found: String,
    },
    #[error("parameter `{name}`: value {value:?} is not a valid {kind}")]
    Value {
        name: String,
        value: String,
        kind: &'static str,
    },
    #[error(
        "parameter `{name}`: unit `{found}`, the parameter's is `{expected}` (values are not converted)"
    )]
    Unit {
        name: String,
        expected: String,
        found: String,
    },
    #[error("parameter {0}")]
    Config(#[from] schemas::validate::ConfigError),
}

fn kind(v: &ParamValue) -> &'static str {
    match v {
        ParamValue::Real(_) => "Real",
        ParamValue::Integer(_) => "Integer",
        ParamValue::Boolean(_) => "Boolean",
        ParamValue::String(_) => "String",
    }
}

/// The `.ssv` of a configuration (a C-preset written as its Maxwell parameters), its parameter
/// set named `set_name`.
pub fn to_ssv(config: &DamperConfig, set_name: &str) -> String {
    use crate::fmi::xml_escape as esc;
    let config = expand_preset(config.clone());
    let params = parameters(&config);
    let mut units: Vec<crate::fmi::Unit> = Vec::new();
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<ssv:ParameterSet xmlns:ssv="{SSV_NS}" xmlns:ssc="{SSC_NS}" version="1.0" name="{}" generationTool="yawdamp {}" description="Parameters of the yawdamp damper model {} (the names of its FMU's parameters)">"#,
        esc(set_name),
        env!("CARGO_PKG_VERSION"),
        config.model_name()
    );
    let _ = writeln!(x, "  <ssv:Parameters>");
    let mut dimensionless = false;
    for p in &params {
        let value = match &p.start {
            ParamValue::Real(v) => {
                let unit = match unit_of(&p.name) {
                    Some(u) => {
                        if !units.iter().any(|x| x.name == u.name) {
                            units.push(u);
                        }
                        u.name
                    }
                    None => {
                        dimensionless = true;
                        DIMENSIONLESS
                    }
                };
                format!(r#"<ssv:Real value="{}" unit="{}"/>"#, real(*v), esc(unit))
            }
            ParamValue::Integer(v) => format!(r#"<ssv:Integer value="{v}"/>"#),
            ParamValue::Boolean(v) => format!(r#"<ssv:Boolean value="{v}"/>"#),
            ParamValue::String(v) => format!(r#"<ssv:String value="{}"/>"#, esc(v)),
        };
        let _ = writeln!(
            x,
            r#"    <ssv:Parameter name="{}">{value}</ssv:Parameter>"#,
            esc(&p.name)
        );
    }
    let _ = writeln!(x, "  </ssv:Parameters>");
    if !units.is_empty() || dimensionless {
        let _ = writeln!(x, "  <ssv:Units>");
        for u in &units {
            let _ = writeln!(
                x,
                r#"    <ssc:Unit name="{}"><ssc:BaseUnit{}/></ssc:Unit>"#,
                esc(u.name),
                crate::fmi::base_unit_attributes(u)
            );
        }
        if dimensionless {
            let _ = writeln!(
                x,
                r#"    <ssc:Unit name="{DIMENSIONLESS}"><ssc:BaseUnit/></ssc:Unit>"#
            );
        }
        let _ = writeln!(x, "  </ssv:Units>");
    }
    let _ = writeln!(
        x,
        r#"  <ssv:Annotations>
    <ssc:Annotation type="{ANNOTATION_TYPE}"><yawdamp:Damper xmlns:yawdamp="{YAWDAMP_NS}" model="{}"/></ssc:Annotation>
  </ssv:Annotations>
</ssv:ParameterSet>"#,
        config.model_name()
    );
    x
}

/// The damper configuration an `.ssv` file describes (see the module docs).
pub fn from_ssv(text: &str) -> Result<DamperConfig, SsvError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| SsvError::Xml(e.to_string()))?;
    let root = doc.root_element();
    if !root.has_tag_name((SSV_NS, "ParameterSet")) {
        return Err(SsvError::Xml(format!(
            "the root element is `{}`, not ssv:ParameterSet ({SSV_NS})",
            root.tag_name().name()
        )));
    }
    let set_name = root.attribute("name").unwrap_or("");
    let annotated = root
        .descendants()
        .find(|n| {
            n.has_tag_name((SSC_NS, "Annotation")) && n.attribute("type") == Some(ANNOTATION_TYPE)
        })
        .and_then(|a| a.children().find(|c| c.is_element()))
        .and_then(|d| d.attribute("model"));
    let model = match annotated {
        Some(m) => m,
        None if DamperConfig::from_name(set_name).is_some() => set_name,
        None => {
            return Err(SsvError::NoModel(
                set_name.into(),
                DamperConfig::names_list(),
            ));
        }
    };
    let Some(base) = DamperConfig::from_name(model) else {
        return Err(SsvError::UnknownModel(
            model.into(),
            DamperConfig::names_list(),
        ));
    };
    let base = expand_preset(base);
    let model_name = base.model_name();
    let params = parameters(&base);
    let mut json = serde_json::to_value(&base).unwrap_or(Value::Null);
    let list = root
        .children()
        .find(|n| n.has_tag_name((SSV_NS, "Parameters")));
    for p in list
        .iter()
        .flat_map(|l| l.children())
        .filter(|n| n.has_tag_name((SSV_NS, "Parameter")))
    {
        let name = p.attribute("name").unwrap_or("");
        let Some(param) = params.iter().find(|q| q.name == name) else {
            return Err(SsvError::UnknownParameter(name.into(), model_name));
        };
        let Some(v) = p.children().find(|c| c.is_element()) else {
            return Err(SsvError::Xml(format!("parameter `{name}` has no value")));
        };
        let found = v.tag_name().name();
        let expected = kind(&param.start);
        if found != expected || v.tag_name().namespace() != Some(SSV_NS) {
            return Err(SsvError::Type {
                name: name.into(),
                expected,
                found: found.into(),
            });
        }
        let text = v.attribute("value").unwrap_or("");
        let bad = || SsvError::Value {
            name: name.into(),
            value: text.into(),
            kind: expected,
        };
        let value = match param.start {
            ParamValue::Real(_) => {
                let want = unit_of(name).map_or(DIMENSIONLESS, |u| u.name);
                if let Some(unit) = v.attribute("unit")
                    && unit != want
                {
                    return Err(SsvError::Unit {
                        name: name.into(),
                        expected: want.into(),
                        found: unit.into(),
                    });
                }
                let x: f64 = text.trim().parse().map_err(|_| bad())?;
                serde_json::Number::from_f64(x)
                    .map(Value::Number)
                    .ok_or_else(bad)?
            }
            ParamValue::Integer(_) => Value::from(text.trim().parse::<i64>().map_err(|_| bad())?),
            ParamValue::Boolean(_) => Value::Bool(match text.trim() {
                "true" | "1" => true,
                "false" | "0" => false,
                _ => return Err(bad()),
            }),
            ParamValue::String(_) => Value::String(text.into()),
        };
        if let Some(slot) = leaf_mut(&mut json, &param.path) {
            *slot = value;
        }
    }
    let config: DamperConfig =
        serde_json::from_value(json).map_err(|e| SsvError::Xml(e.to_string()))?;
    config.validate("")?;
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every exported model's parameters survive the round trip bit for bit (the configuration's
    /// digest), a changed value in the file reaches the configuration, and each kind of bad file
    /// is refused naming the parameter.
    #[test]
    fn ssv_round_trips_every_model_and_refuses_bad_files_by_name() {
        for name in DamperConfig::names() {
            let Some(c) = crate::fmi::export_config(name) else {
                continue;
            };
            let back = from_ssv(&to_ssv(&c, name)).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(back.digest(), c.digest(), "{name}");
            assert_eq!(back, c, "{name}");
        }
        let fsd = crate::fmi::export_config("fsd").unwrap();
        let text = to_ssv(&fsd, "design-a");
        let line = r#"<ssv:Parameter name="fsd_rebound.boss_height_m"><ssv:Real value="1.4e-3" unit="m"/></ssv:Parameter>"#;
        assert!(text.contains(line), "{text}");
        let changed = from_ssv(&text.replace(
            line,
            r#"<ssv:Parameter name="fsd_rebound.boss_height_m"><ssv:Real value="1.1e-3" unit="m"/></ssv:Parameter>"#,
        ))
        .unwrap();
        let DamperConfig::Fsd(p) = &changed else {
            panic!("{changed:?}")
        };
        assert_eq!(p.fsd_rebound.boss_height_m, 1.1e-3);
        assert_eq!(p.fsd_compression.boss_height_m, 1.4e-3);
        // A file with only one parameter: the others are the model's defaults.
        let partial = format!(
            r#"<ssv:ParameterSet xmlns:ssv="{SSV_NS}" version="1.0" name="fsd"><ssv:Parameters><ssv:Parameter name="bleed_diameter_m"><ssv:Real value="5e-4"/></ssv:Parameter></ssv:Parameters></ssv:ParameterSet>"#
        );
        let DamperConfig::Fsd(p) = from_ssv(&partial).unwrap() else {
            panic!()
        };
        assert_eq!(p.bleed_diameter_m, 5e-4);
        assert_eq!(p.rod_diameter_m, 0.03);
        let cases = [
            (
                text.replace("fsd_rebound.boss_height_m", "fsd_rebound.boss_heigth_m"),
                "parameter `fsd_rebound.boss_heigth_m`: the fsd model has no such parameter",
            ),
            (
                text.replace(r#"value="1.4e-3" unit="m""#, r#"value="1.4" unit="mm""#),
                "parameter `fsd_compression.boss_height_m`: unit `mm`, the parameter's is `m`",
            ),
            (
                text.replace(r#"value="1.4e-3" unit="m""#, r#"value="1,4e-3" unit="m""#),
                "value \"1,4e-3\" is not a valid Real",
            ),
            (
                text.replace(r#"<ssv:Boolean value="true"/>"#, r#"<ssv:Real value="1"/>"#),
                "parameter `thermal.heating`: a Real value for a Boolean parameter",
            ),
            (
                text.replace(r#"value="1.4e-3" unit="m""#, r#"value="0.5" unit="m""#),
                "parameter fsd_rebound.boss_height_m = 0.5: must lie in [0, 0.02]",
            ),
            (
                text.replace(r#"model="fsd""#, r#"model="fsd2""#),
                "the annotation names the damper model `fsd2`",
            ),
            ("<a/>".to_string(), "not ssv:ParameterSet"),
        ];
        for (bad, want) in cases {
            let e = from_ssv(&bad).unwrap_err().to_string();
            assert!(e.contains(want), "`{want}` in: {e}");
        }
    }
}
