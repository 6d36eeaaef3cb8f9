//! What the host reads of an FMI 2.0 or FMI 3.0 `modelDescription.xml`: the version, the GUID
//! (FMI 2.0) or instantiation token (FMI 3.0), the co-simulation model identifier, and the
//! variables (name, value reference, causality, type; FMI 3.0: whether it is an array). FMI 2.0
//! lists them as `<ScalarVariable>` elements with a type child, FMI 3.0 as type elements
//! (`<Float64>`, `<Int32>`, …) directly under `<ModelVariables>`.

/// The FMI version of the description: it decides the platform folder and the C API.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FmiVersion {
    /// `fmiVersion="2.0"` (and 2.0.x).
    V2,
    /// `fmiVersion="3.0"` (and 3.0.x).
    V3,
}

/// `causality` of a variable (FMI 2.0 §2.2.7, FMI 3.0 §2.4.7.4; default `local`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
    Independent,
    /// FMI 3.0 only: set in configuration mode, which this host does not enter.
    StructuralParameter,
}

impl Causality {
    fn parse(s: &str, version: FmiVersion) -> Option<Self> {
        Some(match s {
            "parameter" => Self::Parameter,
            "calculatedParameter" => Self::CalculatedParameter,
            "input" => Self::Input,
            "output" => Self::Output,
            "local" => Self::Local,
            "independent" => Self::Independent,
            "structuralParameter" if version == FmiVersion::V3 => Self::StructuralParameter,
            _ => return None,
        })
    }
}

impl std::fmt::Display for Causality {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Parameter => "parameter",
            Self::CalculatedParameter => "calculatedParameter",
            Self::Input => "input",
            Self::Output => "output",
            Self::Local => "local",
            Self::Independent => "independent",
            Self::StructuralParameter => "structuralParameter",
        })
    }
}

/// An FMI 3.0 integer type (`Enumeration` is set and got as an `Int64`, FMI 3.0 §2.4.7.6).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum IntType {
    Int8,
    UInt8,
    Int16,
    UInt16,
    Int32,
    UInt32,
    Int64,
    UInt64,
    Enumeration,
}

impl IntType {
    /// The values of the type: `min <= x < end` (bounds exact in f64: powers of two).
    pub(crate) fn range(self) -> (f64, f64) {
        let signed = |bits: i32| (-(2f64.powi(bits - 1)), 2f64.powi(bits - 1));
        let unsigned = |bits: i32| (0.0, 2f64.powi(bits));
        match self {
            Self::Int8 => signed(8),
            Self::UInt8 => unsigned(8),
            Self::Int16 => signed(16),
            Self::UInt16 => unsigned(16),
            Self::Int32 => signed(32),
            Self::UInt32 => unsigned(32),
            Self::Int64 | Self::Enumeration => signed(64),
            Self::UInt64 => unsigned(64),
        }
    }
}

/// The type of a variable: FMI 2.0's type child of `<ScalarVariable>`, FMI 3.0's variable
/// element. Shown as the element's name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// FMI 2.0 `Real`.
    Real,
    /// FMI 2.0 `Integer` and `Enumeration` (both set with `fmi2SetInteger`).
    Integer,
    /// `Boolean` (FMI 2.0 and 3.0).
    Boolean,
    /// `String` (FMI 2.0 and 3.0).
    String,
    /// FMI 3.0 `Float64`.
    Float64,
    /// FMI 3.0 `Float32`.
    Float32,
    /// FMI 3.0 `Int8` … `UInt64` and `Enumeration`.
    Int(IntType),
    /// FMI 3.0 `Binary`: not settable from a scenario.
    Binary,
    /// FMI 3.0 `Clock`: not settable from a scenario.
    Clock,
}

impl Kind {
    /// The 64-bit floating-point type of the version: what the mapped stroke, velocity and
    /// force are.
    pub(crate) fn float64(version: FmiVersion) -> Self {
        match version {
            FmiVersion::V2 => Self::Real,
            FmiVersion::V3 => Self::Float64,
        }
    }

    fn parse_v3(element: &str) -> Option<Self> {
        use IntType::*;
        Some(match element {
            "Float64" => Self::Float64,
            "Float32" => Self::Float32,
            "Int8" => Self::Int(Int8),
            "UInt8" => Self::Int(UInt8),
            "Int16" => Self::Int(Int16),
            "UInt16" => Self::Int(UInt16),
            "Int32" => Self::Int(Int32),
            "UInt32" => Self::Int(UInt32),
            "Int64" => Self::Int(Int64),
            "UInt64" => Self::Int(UInt64),
            "Enumeration" => Self::Int(Enumeration),
            "Boolean" => Self::Boolean,
            "String" => Self::String,
            "Binary" => Self::Binary,
            "Clock" => Self::Clock,
            _ => return None,
        })
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Int(t) => write!(f, "{t:?}"),
            k => write!(f, "{k:?}"),
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Variable {
    pub(crate) name: String,
    pub(crate) value_reference: u32,
    pub(crate) causality: Causality,
    pub(crate) kind: Kind,
    /// FMI 3.0: the number of `<Dimension>` children (0: a scalar). Always 0 in FMI 2.0.
    pub(crate) dimensions: usize,
}

#[derive(Debug, Clone)]
pub(crate) struct ModelDescription {
    pub(crate) version: FmiVersion,
    /// FMI 2.0 `guid`, FMI 3.0 `instantiationToken`: passed to the instantiate function.
    pub(crate) token: String,
    /// `CoSimulation modelIdentifier`, if the FMU has that interface.
    pub(crate) co_simulation: Option<String>,
    /// FMI 3.0: the FMU has a `<ScheduledExecution>` interface (and it is not model exchange).
    pub(crate) scheduled_execution: bool,
    /// The FMU has a `<ModelExchange>` interface.
    pub(crate) model_exchange: bool,
    pub(crate) variables: Vec<Variable>,
}

impl ModelDescription {
    /// Parses the description; an FMI version other than 2.0 and 3.0 is refused by name.
    pub(crate) fn parse(xml: &str) -> Result<Self, String> {
        let bad = |e: String| format!("not a readable FMU (modelDescription.xml: {e})");
        let doc = roxmltree::Document::parse(xml).map_err(|e| bad(e.to_string()))?;
        let root = doc.root_element();
        if root.tag_name().name() != "fmiModelDescription" {
            return Err(bad(format!(
                "root element <{}>, expected <fmiModelDescription>",
                root.tag_name().name()
            )));
        }
        let version = root.attribute("fmiVersion").unwrap_or("");
        let is = |v: &str| version == v || version.starts_with(&format!("{v}."));
        let version = if is("2.0") {
            FmiVersion::V2
        } else if is("3.0") {
            FmiVersion::V3
        } else {
            return Err(format!(
                "FMI version {version:?}: only FMI 2.0 and 3.0 co-simulation FMUs are supported"
            ));
        };
        let token_attribute = match version {
            FmiVersion::V2 => "guid",
            FmiVersion::V3 => "instantiationToken",
        };
        let token = root
            .attribute(token_attribute)
            .ok_or_else(|| bad(format!("no {token_attribute} attribute")))?
            .to_string();
        let child = |name: &str| root.children().find(|n| n.has_tag_name(name));
        let co_simulation = child("CoSimulation")
            .map(|cs| {
                cs.attribute("modelIdentifier")
                    .map(str::to_string)
                    .ok_or_else(|| bad("<CoSimulation> without modelIdentifier".into()))
            })
            .transpose()?;
        let mut variables = Vec::new();
        if let Some(mv) = child("ModelVariables") {
            let elements = mv.children().filter(|n| match version {
                FmiVersion::V2 => n.has_tag_name("ScalarVariable"),
                FmiVersion::V3 => n.is_element(),
            });
            for v in elements {
                let element = v.tag_name().name();
                let name = v.attribute("name").ok_or_else(|| {
                    bad(match version {
                        FmiVersion::V2 => "a ScalarVariable without a name".into(),
                        FmiVersion::V3 => format!("a <{element}> variable without a name"),
                    })
                })?;
                let value_reference = v
                    .attribute("valueReference")
                    .and_then(|s| s.trim().parse::<u32>().ok())
                    .ok_or_else(|| bad(format!("`{name}`: no valid valueReference")))?;
                let causality = match v.attribute("causality") {
                    None => Causality::Local,
                    Some(c) => Causality::parse(c, version)
                        .ok_or_else(|| bad(format!("`{name}`: causality {c:?}")))?,
                };
                let (kind, dimensions) = match version {
                    FmiVersion::V2 => (
                        v.children()
                            .filter(|n| n.is_element())
                            .find_map(|n| match n.tag_name().name() {
                                "Real" => Some(Kind::Real),
                                "Integer" | "Enumeration" => Some(Kind::Integer),
                                "Boolean" => Some(Kind::Boolean),
                                "String" => Some(Kind::String),
                                _ => None,
                            })
                            .ok_or_else(|| bad(format!("`{name}`: no type element")))?,
                        0,
                    ),
                    FmiVersion::V3 => (
                        Kind::parse_v3(element).ok_or_else(|| {
                            bad(format!(
                                "`{name}`: <{element}> is not an FMI 3.0 variable type"
                            ))
                        })?,
                        v.children().filter(|n| n.has_tag_name("Dimension")).count(),
                    ),
                };
                variables.push(Variable {
                    name: name.to_string(),
                    value_reference,
                    causality,
                    kind,
                    dimensions,
                });
            }
        }
        Ok(Self {
            version,
            token,
            co_simulation,
            scheduled_execution: child("ScheduledExecution").is_some(),
            model_exchange: child("ModelExchange").is_some(),
            variables,
        })
    }

    pub(crate) fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) const XML: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{g}">
  <CoSimulation modelIdentifier="lib"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="input"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="f" valueReference="2" causality="output"><Real/></ScalarVariable>
    <ScalarVariable name="n" valueReference="7" causality="parameter" variability="fixed"><Integer start="1"/></ScalarVariable>
    <ScalarVariable name="e" valueReference="8" causality="parameter"><Enumeration declaredType="t" start="1"/></ScalarVariable>
    <ScalarVariable name="l" valueReference="9"><Boolean/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

    /// An FMI 3.0 description (as pythonfmu3 and the FMI 3.0 reference FMUs write them): the
    /// variables are type elements under `<ModelVariables>`, one of them an array.
    pub(crate) const XML3: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="m3" instantiationToken="{t3}">
  <CoSimulation modelIdentifier="lib3" canHandleVariableCommunicationStepSize="true"/>
  <ModelVariables>
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="stroke_m" valueReference="1" causality="input" start="0"/>
    <Float64 name="stroke_velocity_mps" valueReference="2" causality="input" start="0"/>
    <Float64 name="force_n" valueReference="3" causality="output"/>
    <Float64 name="damping_ns_per_m" valueReference="4" causality="parameter" variability="tunable" start="1e5"/>
    <Float32 name="gain" valueReference="5" causality="parameter" variability="tunable" start="1"/>
    <Int32 name="n" valueReference="6" causality="parameter" variability="fixed" start="1"/>
    <UInt8 name="u" valueReference="7" causality="parameter" variability="fixed" start="1"/>
    <Boolean name="heating" valueReference="8" causality="parameter" variability="fixed" start="false"/>
    <String name="label" valueReference="9" causality="parameter" variability="fixed"><Start value="a"/></String>
    <Enumeration name="mode" valueReference="10" causality="parameter" variability="fixed" declaredType="Mode" start="1"/>
    <UInt64 name="nx" valueReference="11" causality="structuralParameter" variability="fixed" start="2"/>
    <Float64 name="forces_n" valueReference="12" causality="output">
      <Dimension valueReference="11"/>
    </Float64>
    <Binary name="blob" valueReference="13" causality="parameter" variability="fixed"/>
    <Clock name="tick" valueReference="14" causality="input" intervalVariability="triggered"/>
    <Int16 name="k" valueReference="15"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="3"/>
    <Output valueReference="12"/>
  </ModelStructure>
</fmiModelDescription>"#;

    /// Names, value references, causalities (default `local`) and types as written in the XML.
    #[test]
    fn reads_the_variables_as_written() {
        let md = ModelDescription::parse(XML).unwrap();
        assert_eq!(md.version, FmiVersion::V2);
        assert_eq!(md.token, "{g}");
        assert_eq!(md.co_simulation.as_deref(), Some("lib"));
        let got: Vec<_> = md
            .variables
            .iter()
            .map(|v| (v.name.as_str(), v.value_reference, v.causality, v.kind))
            .collect();
        assert_eq!(
            got,
            [
                ("x", 0, Causality::Input, Kind::Real),
                ("f", 2, Causality::Output, Kind::Real),
                ("n", 7, Causality::Parameter, Kind::Integer),
                ("e", 8, Causality::Parameter, Kind::Integer),
                ("l", 9, Causality::Local, Kind::Boolean),
            ]
        );
        assert!(md.variables.iter().all(|v| v.dimensions == 0));
    }

    /// FMI 3.0: the instantiation token, the model identifier, and every variable element with its
    /// value reference, causality (default `local`; `independent` and `structuralParameter`
    /// included), type and number of dimensions (the array `forces_n` has one). 3.0.x reads as
    /// 3.0.
    #[test]
    fn reads_an_fmi3_description_as_written() {
        use IntType::*;
        for version in ["3.0", "3.0.2"] {
            let xml = XML3.replace(r#"fmiVersion="3.0""#, &format!(r#"fmiVersion="{version}""#));
            let md = ModelDescription::parse(&xml).unwrap();
            assert_eq!(md.version, FmiVersion::V3);
            assert_eq!(md.token, "{t3}");
            assert_eq!(md.co_simulation.as_deref(), Some("lib3"));
            assert!(!md.model_exchange && !md.scheduled_execution);
            let got: Vec<_> = md
                .variables
                .iter()
                .map(|v| {
                    (
                        v.name.as_str(),
                        v.value_reference,
                        v.causality,
                        v.kind,
                        v.dimensions,
                    )
                })
                .collect();
            assert_eq!(
                got,
                [
                    ("time", 0, Causality::Independent, Kind::Float64, 0),
                    ("stroke_m", 1, Causality::Input, Kind::Float64, 0),
                    ("stroke_velocity_mps", 2, Causality::Input, Kind::Float64, 0),
                    ("force_n", 3, Causality::Output, Kind::Float64, 0),
                    (
                        "damping_ns_per_m",
                        4,
                        Causality::Parameter,
                        Kind::Float64,
                        0
                    ),
                    ("gain", 5, Causality::Parameter, Kind::Float32, 0),
                    ("n", 6, Causality::Parameter, Kind::Int(Int32), 0),
                    ("u", 7, Causality::Parameter, Kind::Int(UInt8), 0),
                    ("heating", 8, Causality::Parameter, Kind::Boolean, 0),
                    ("label", 9, Causality::Parameter, Kind::String, 0),
                    ("mode", 10, Causality::Parameter, Kind::Int(Enumeration), 0),
                    (
                        "nx",
                        11,
                        Causality::StructuralParameter,
                        Kind::Int(UInt64),
                        0
                    ),
                    ("forces_n", 12, Causality::Output, Kind::Float64, 1),
                    ("blob", 13, Causality::Parameter, Kind::Binary, 0),
                    ("tick", 14, Causality::Input, Kind::Clock, 0),
                    ("k", 15, Causality::Local, Kind::Int(Int16), 0),
                ]
            );
        }
        assert_eq!(Kind::Int(UInt8).to_string(), "UInt8");
        assert_eq!(Kind::Float32.to_string(), "Float32");
        assert_eq!(Kind::Integer.to_string(), "Integer");
        assert_eq!(IntType::Int8.range(), (-128.0, 128.0));
        assert_eq!(IntType::UInt64.range(), (0.0, 18446744073709551616.0));
    }

    /// FMI 3.0 mistakes are named: a guid instead of an instantiationToken, an element that is
    /// not a variable type, a causality of FMI 3.0 in an FMI 2.0 file.
    #[test]
    fn fmi3_mistakes_are_named() {
        let e = ModelDescription::parse(&XML3.replace("instantiationToken=", "guid=")).unwrap_err();
        assert!(e.contains("no instantiationToken attribute"), "{e}");
        let e = ModelDescription::parse(&XML3.replace("<Binary ", "<Real ")).unwrap_err();
        assert!(
            e.contains("`blob`: <Real> is not an FMI 3.0 variable type"),
            "{e}"
        );
        let e = ModelDescription::parse(&XML.replace(
            r#"causality="parameter" variability="fixed""#,
            r#"causality="structuralParameter" variability="fixed""#,
        ))
        .unwrap_err();
        assert!(e.contains("`n`: causality \"structuralParameter\""), "{e}");
        // An FMI 2.0 file's variables are read as FMI 2.0 ones: a `<Float64>` is no variable.
        let md = ModelDescription::parse(&XML.replace(
            "</ModelVariables>",
            r#"<Float64 name="g" valueReference="3"/></ModelVariables>"#,
        ))
        .unwrap();
        assert!(md.variable("g").is_none());
    }

    /// FMI 1.0 and versions other than 2.0 and 3.0 are refused naming the version; broken XML is
    /// named.
    #[test]
    fn other_versions_and_broken_xml_are_refused_by_name() {
        for (version, xml) in [
            ("1.0", XML),
            ("2.1", XML),
            ("3.1", XML3),
            ("4.0", XML3),
            ("", XML),
        ] {
            let from = if xml == XML { "2.0" } else { "3.0" };
            let edited = xml.replace(
                &format!(r#"fmiVersion="{from}""#),
                &format!(r#"fmiVersion="{version}""#),
            );
            let e = ModelDescription::parse(&edited).unwrap_err();
            assert_eq!(
                e,
                format!(
                    "FMI version {version:?}: only FMI 2.0 and 3.0 co-simulation FMUs are supported"
                )
            );
        }
        let e = ModelDescription::parse("<fmiModelDescription").unwrap_err();
        assert!(
            e.starts_with("not a readable FMU (modelDescription.xml:"),
            "{e}"
        );
        let e =
            ModelDescription::parse(&XML.replace(r#"valueReference="2""#, r#"valueReference="x""#))
                .unwrap_err();
        assert!(e.contains("`f`: no valid valueReference"), "{e}");
    }
}
