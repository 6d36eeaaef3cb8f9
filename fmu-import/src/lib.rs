//! FMU import: any FMI 2.0 or FMI 3.0 co-simulation FMU with a stroke input, optionally a
//! stroke-velocity input, and a force output, as a yawdamp [`Damper`] (`model = "fmu"`). The FMI
//! version is the model description's (`fmiVersion`): the configuration is the same for both.
//!
//! The FMI 2.0 and 3.0 C APIs are declared in Rust in [`ffi`] (the standards' function types, a
//! few dozen lines each) and the FMU's library is loaded with `libloading`: no C header is parsed
//! at build time and no system library is needed (the crate's one C file is FMI 2.0's variadic
//! logger callback, compiled by the machine's C compiler; FMI 3.0's is a Rust function). The
//! damper model crate stays pure: it holds the configuration
//! ([`damper_proc::fmu_import::FmuParams`]) and calls this crate through the [`FmuHost`] that a
//! program installs with [`install`]:
//!
//! ```no_run
//! fmu_import::install();
//! let p = damper_proc::fmu_import::FmuParams::new("supplier_damper.fmu");
//! let damper = damper_proc::DamperConfig::Fmu(p).build()?; // unpacked, loaded, instantiated
//! # Ok::<(), damper_proc::ModelError>(())
//! ```
//!
//! Versions: FMI 2.0 (`<ScalarVariable>`s with a `Real`, `Integer`, `Enumeration`, `Boolean` or
//! `String` child; the binary in `binaries/linux64/`) and FMI 3.0 (variable elements `<Float64>`,
//! `<Float32>`, `<Int8>` … `<UInt64>`, `<Enumeration>`, `<Boolean>`, `<String>`, …; the binary in
//! `binaries/x86_64-linux/`; the `instantiationToken` in place of the GUID). The stroke, velocity
//! and force are the version's 64-bit float (`Real`, `Float64`) and scalars: an FMI 3.0 array (a
//! variable with `<Dimension>`) is refused for them and for parameters. Parameters are set before
//! initialisation in their variable's type: a number onto a float, or onto an integer type when
//! it is integral and in the type's range; a boolean; a string. FMI 3.0 structural parameters
//! (set in configuration mode, which this host does not enter) are refused. Model exchange only,
//! FMI 1.0 and other versions are refused by name.
//!
//! Stepping: before the step over `[t_n, t_n + h]` the FMU's inputs are set to the stroke and
//! velocity at `t_n` (inputs at the communication point), then `fmi2DoStep(t_n, h)` or
//! `fmi3DoStep(t_n, h)`; the outputs are read at its end. FMI 3.0 is instantiated without event
//! mode and without early return; a `terminateSimulation` or an early return from `fmi3DoStep`
//! fails the step like an error status. Besides the force, every FMU output named like a field
//! of [`DamperSignals`] (`oil_temperature_c`, `dforce_dstroke_n_per_m`, …, what this project's
//! exported FMUs provide) is reported in it; the others are 0.
//!
//! Files: the check before a run ([`check`]) reads the archive's directory, `modelDescription.xml`
//! and the library's header only (it must be this platform's shared object, not a link);
//! building the damper unpacks the binary for this platform (the version's platform folder) and
//! `resources/` (at most [`archive::MAX_UNPACKED_BYTES`], declared and counted) once, into a
//! folder that is removed when the damper is dropped: under the run's own directory
//! ([`RUN_DIR_ENV`], which the orchestrator removes at the run's end whatever its outcome) or the
//! temporary directory.
//!
//! Threads: an FMU instance is a C pointer that FMI does not promise may move between threads,
//! while a [`Damper`] must be `Send`; so the FMU lives on its own worker thread, which loads,
//! instantiates and steps it, and the [`FmuDamper`] sends it each step over a channel. A
//! crash inside the FMU (a segfault, an abort) ends the process: in the `damper-proc` binary
//! that is a crashing participant, detected and reported by the orchestrator like any other.

mod archive;
mod description;
mod ffi;

use damper_proc::fmu_import::{FmuHost, FmuParams, FmuStart};
use damper_proc::{Damper, DamperSignals, StrokeInput};
use description::{Causality, FmiVersion, IntType, Kind, ModelDescription};
use std::path::PathBuf;
use std::sync::mpsc;

/// The run's own directory, where FMUs are unpacked ([`schemas::RUN_DIR_ENV`]).
pub use schemas::RUN_DIR_ENV;

/// Installs this crate as the program's FMU host (see [`damper_proc::fmu_import::FmuHost`]).
pub fn install() {
    damper_proc::fmu_import::install_host(FmuHost {
        check,
        build: |p| Ok(Box::new(FmuDamper::new(p)?)),
    });
}

/// The variables of an FMU resolved against its model description.
#[derive(Debug, Clone)]
struct Resolved {
    version: FmiVersion,
    /// FMI 2.0 `guid`, FMI 3.0 `instantiationToken`.
    token: String,
    model_identifier: String,
    stroke_vr: u32,
    velocity_vr: Option<u32>,
    force_vr: u32,
    /// Further outputs named like a [`DamperSignals`] field.
    signals: Vec<(String, u32)>,
    /// The parameters' start values as set: value reference, value, name.
    starts: Vec<(u32, Start, String)>,
}

/// A parameter's start value in the type its variable is set as.
#[derive(Debug, Clone, PartialEq)]
enum Start {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Float64(f64),
    /// FMI 3.0 `Float32`.
    Float32(f32),
    /// FMI 2.0 `Integer` and `Enumeration`.
    Integer(i32),
    /// FMI 3.0 `Int8` … `UInt64` and `Enumeration` (as `Int64`).
    Int(ffi::Int3),
    Boolean(bool),
    String(String),
}

/// Opens the FMU and checks it against the mapping: FMI 2.0 or 3.0, co-simulation, a binary for
/// this platform (in the version's platform folder), each mapped variable present with the right
/// causality and type (and, FMI 3.0, a scalar, not an array). Loads no library and unpacks
/// nothing: the orchestrator's preflight check. The message names the problem; the caller names
/// the file.
pub fn check(p: &FmuParams) -> Result<(), String> {
    resolve(p).map(|_| ())
}

fn resolve(p: &FmuParams) -> Result<(archive::Archive, Resolved), String> {
    if !p.path.is_file() {
        return Err("no such file".into());
    }
    let mut zip = archive::Archive::open(&p.path)?;
    let md = ModelDescription::parse(&zip.model_description()?)?;
    let model_identifier = co_simulation(&md)?;
    let lib = archive::library_entry(md.version, &model_identifier);
    if !zip.has(&lib) {
        return Err(format!(
            "no binary for this platform: {lib} is missing in the FMU"
        ));
    }
    zip.check_library(&lib)?;
    zip.check_declared_size(md.version)?;
    let r = map_variables(&md, model_identifier, p)?;
    Ok((zip, r))
}

/// The co-simulation model identifier, or why the FMU has none.
fn co_simulation(md: &ModelDescription) -> Result<String, String> {
    match &md.co_simulation {
        Some(m) => Ok(m.clone()),
        None if md.scheduled_execution && !md.model_exchange => {
            Err("scheduled execution only: the FMU has no CoSimulation interface".into())
        }
        None => Err("model exchange only: the FMU has no CoSimulation interface".into()),
    }
}

/// The mapping of `p` against the description's variables: the value references of the stroke,
/// velocity and force (the version's 64-bit float type, FMI 2.0 `Real` or FMI 3.0 `Float64`;
/// scalars), the parameters' start values in their variables' types, and the outputs named like
/// a [`DamperSignals`] field.
fn map_variables(
    md: &ModelDescription,
    model_identifier: String,
    p: &FmuParams,
) -> Result<Resolved, String> {
    let float = Kind::float64(md.version);
    let scalar = |v: &description::Variable, role: &str| {
        if v.dimensions == 0 {
            Ok(())
        } else {
            Err(format!(
                "{role} `{}`: an array (with {} <Dimension>), expected a scalar variable",
                v.name, v.dimensions
            ))
        }
    };
    let find = |name: &str, causality: Causality, role: &str| -> Result<u32, String> {
        let v = md
            .variable(name)
            .ok_or_else(|| format!("{role} `{name}`: no such variable in the model description"))?;
        if v.causality != causality {
            return Err(format!(
                "{role} `{name}`: causality {}, expected {causality}",
                v.causality
            ));
        }
        if v.kind != float {
            return Err(format!(
                "{role} `{name}`: type {}, expected {float}",
                v.kind
            ));
        }
        scalar(v, role)?;
        Ok(v.value_reference)
    };
    let stroke_vr = find(&p.stroke_input, Causality::Input, "stroke_input")?;
    let velocity_vr = if p.velocity_input.is_empty() {
        None
    } else {
        Some(find(&p.velocity_input, Causality::Input, "velocity_input")?)
    };
    let force_vr = find(&p.force_output, Causality::Output, "force_output")?;
    let mut starts = Vec::new();
    for (name, value) in &p.parameters {
        let v = md.variable(name).ok_or_else(|| {
            format!("parameters.`{name}`: no such variable in the model description")
        })?;
        if v.causality == Causality::StructuralParameter {
            return Err(format!(
                "parameters.`{name}`: causality structuralParameter, expected parameter (structural \
                 parameters are set in FMI 3.0's configuration mode, which this host does not enter)"
            ));
        }
        if !matches!(v.causality, Causality::Parameter | Causality::Input) {
            return Err(format!(
                "parameters.`{name}`: causality {}, expected parameter",
                v.causality
            ));
        }
        if v.dimensions > 0 {
            return Err(format!(
                "parameters.`{name}`: an array (with {} <Dimension>), expected a scalar variable",
                v.dimensions
            ));
        }
        let k = v.kind;
        let start = match (k, value) {
            (Kind::Real | Kind::Float64, FmuStart::Real(x)) => Start::Float64(*x),
            (Kind::Integer, FmuStart::Real(x)) => {
                if x.fract() != 0.0 || x.abs() > i32::MAX as f64 {
                    return Err(format!("parameters.`{name}`: {x} for an Integer variable"));
                }
                Start::Integer(*x as i32)
            }
            (Kind::Float32, FmuStart::Real(x)) => {
                if x.is_finite() && x.abs() > f64::from(f32::MAX) {
                    return Err(format!(
                        "parameters.`{name}`: {x} is out of the range of type Float32"
                    ));
                }
                Start::Float32(*x as f32)
            }
            (Kind::Int(t), FmuStart::Real(x)) => Start::Int(int3(t, *x).ok_or_else(|| {
                let (lo, end) = t.range();
                format!(
                    "parameters.`{name}`: {x} is not a value of type {k} (an integer from {lo} to {})",
                    end - 1.0
                )
            })?),
            (Kind::Boolean, FmuStart::Boolean(b)) => Start::Boolean(*b),
            (Kind::String, FmuStart::String(s)) => Start::String(s.clone()),
            _ => {
                return Err(format!(
                    "parameters.`{name}`: a {value:?} for a variable of type {k}"
                ));
            }
        };
        starts.push((v.value_reference, start, name.clone()));
    }
    let fields = damper_proc::fmi::output_names();
    let signals = md
        .variables
        .iter()
        .filter(|v| {
            v.causality == Causality::Output
                && v.kind == float
                && v.dimensions == 0
                && v.name != p.force_output
                && fields.contains(&v.name)
        })
        .map(|v| (v.name.clone(), v.value_reference))
        .collect();
    Ok(Resolved {
        version: md.version,
        token: md.token.clone(),
        model_identifier,
        stroke_vr,
        velocity_vr,
        force_vr,
        signals,
        starts,
    })
}

/// `x` as a value of the FMI 3.0 integer type `t` (`Enumeration` as `Int64`), if it is one.
fn int3(t: IntType, x: f64) -> Option<ffi::Int3> {
    let (lo, end) = t.range();
    if x.fract() != 0.0 || !(lo..end).contains(&x) {
        return None;
    }
    // In range and integral: each cast is exact.
    Some(match t {
        IntType::Int8 => ffi::Int3::Int8(x as i8),
        IntType::UInt8 => ffi::Int3::UInt8(x as u8),
        IntType::Int16 => ffi::Int3::Int16(x as i16),
        IntType::UInt16 => ffi::Int3::UInt16(x as u16),
        IntType::Int32 => ffi::Int3::Int32(x as i32),
        IntType::UInt32 => ffi::Int3::UInt32(x as u32),
        IntType::Int64 | IntType::Enumeration => ffi::Int3::Int64(x as i64),
        IntType::UInt64 => ffi::Int3::UInt64(x as u64),
    })
}

/// An FMU instance of either version: the calls the damper makes, in Rust values.
enum Slave {
    Fmi2(ffi::Instance),
    Fmi3(ffi::Instance3),
}

impl Slave {
    /// Loads `lib` and instantiates the co-simulation slave with the FMU's resources folder
    /// `resources` (FMI 2.0: as a `file://` URI; FMI 3.0: a native path with a trailing `/`).
    fn new(
        r: &Resolved,
        lib: &std::path::Path,
        resources: &std::path::Path,
    ) -> Result<Self, String> {
        Ok(match r.version {
            FmiVersion::V2 => {
                let uri = format!("file://{}", resources.display());
                Self::Fmi2(
                    ffi::Instance::new(lib, "yawdamp", &r.token, &uri)
                        .map_err(|e| e.to_string())?,
                )
            }
            FmiVersion::V3 => {
                let path = format!("{}/", resources.display());
                Self::Fmi3(
                    ffi::Instance3::new(lib, "yawdamp", &r.token, &path)
                        .map_err(|e| e.to_string())?,
                )
            }
        })
    }

    fn set_start(&mut self, vr: u32, start: &Start) -> Result<(), String> {
        let other = || Err(format!("a start value {start:?} of the other FMI version"));
        match self {
            Self::Fmi2(i) => match start {
                Start::Float64(x) => i.set_real(&[vr], &[*x]),
                Start::Integer(x) => i.set_integer(vr, *x),
                Start::Boolean(b) => i.set_boolean(vr, *b),
                Start::String(s) => i.set_string(vr, s),
                Start::Float32(_) | Start::Int(_) => return other(),
            }
            .map_err(|e| e.to_string()),
            Self::Fmi3(i) => match start {
                Start::Float64(x) => i.set_float64(&[vr], &[*x]),
                Start::Float32(x) => i.set_float32(vr, *x),
                Start::Int(x) => i.set_int(vr, *x),
                Start::Boolean(b) => i.set_boolean(vr, *b),
                Start::String(s) => i.set_string(vr, s),
                Start::Integer(_) => return other(),
            }
            .map_err(|e| e.to_string()),
        }
    }

    /// FMI 2.0: `fmi2SetupExperiment(start 0)` and `fmi2EnterInitializationMode`; FMI 3.0:
    /// `fmi3EnterInitializationMode(start 0, no tolerance, no stop time)`.
    fn enter_initialization_mode(&mut self) -> Result<(), String> {
        match self {
            Self::Fmi2(i) => {
                i.setup_experiment(0.0).map_err(|e| e.to_string())?;
                i.enter_initialization_mode().map_err(|e| e.to_string())
            }
            Self::Fmi3(i) => i.enter_initialization_mode(0.0).map_err(|e| e.to_string()),
        }
    }

    fn exit_initialization_mode(&mut self) -> Result<(), String> {
        match self {
            Self::Fmi2(i) => i.exit_initialization_mode().map_err(|e| e.to_string()),
            Self::Fmi3(i) => i.exit_initialization_mode().map_err(|e| e.to_string()),
        }
    }

    fn set_float64(&mut self, vr: &[u32], v: &[f64]) -> Result<(), String> {
        match self {
            Self::Fmi2(i) => i.set_real(vr, v).map_err(|e| e.to_string()),
            Self::Fmi3(i) => i.set_float64(vr, v).map_err(|e| e.to_string()),
        }
    }

    fn get_float64(&mut self, vr: &[u32], v: &mut [f64]) -> Result<(), String> {
        match self {
            Self::Fmi2(i) => i.get_real(vr, v).map_err(|e| e.to_string()),
            Self::Fmi3(i) => i.get_float64(vr, v).map_err(|e| e.to_string()),
        }
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), String> {
        match self {
            Self::Fmi2(i) => i.do_step(t, h).map_err(|e| e.to_string()),
            Self::Fmi3(i) => i.do_step(t, h).map_err(|e| e.to_string()),
        }
    }
}

enum Request {
    Initialize(f64, f64),
    Step(StrokeInput, f64),
}

/// A damper served by an FMU on its worker thread.
pub struct FmuDamper {
    /// `None` once dropped: the worker's loop ends, it frees the instance and removes the folder.
    tx: Option<mpsc::Sender<Request>>,
    rx: mpsc::Receiver<Result<DamperSignals, String>>,
    path: PathBuf,
    worker: Option<std::thread::JoinHandle<()>>,
}

impl Drop for FmuDamper {
    /// Waits for the worker to free the instance and remove the unpacked folder, so that a
    /// process that drops its damper and exits leaves nothing in the temporary directory.
    fn drop(&mut self) {
        self.tx = None;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl std::fmt::Debug for FmuDamper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "FmuDamper({})", self.path.display())
    }
}

/// Unpacks the FMU's runtime files and instantiates it (on the worker thread), sets the
/// parameters' start values and enters initialisation mode. The folder is returned with the
/// instance: it must outlive it (dropped after it).
fn open(p: &FmuParams) -> Result<(Slave, Resolved, tempfile::TempDir), String> {
    let (mut zip, r) = resolve(p)?;
    // In the run's own directory when the orchestrator gives one (it removes that directory at
    // the run's end, whatever the outcome, so not even a SIGKILLed damper process leaves its
    // folder), else in the temporary directory.
    let builder = tempfile::Builder::new().prefix("yawdamp-fmu-").clone();
    let dir = match std::env::var_os(RUN_DIR_ENV) {
        Some(run_dir) => builder.tempdir_in(run_dir),
        None => builder.tempdir(),
    }
    .map_err(|e| format!("a folder for the unpacked FMU: {e}"))?;
    zip.unpack_runtime(dir.path(), r.version)?;
    let lib = dir
        .path()
        .join(archive::library_entry(r.version, &r.model_identifier));
    let mut inst = Slave::new(&r, &lib, &dir.path().join("resources"))?;
    for (vr, start, name) in &r.starts {
        inst.set_start(*vr, start)
            .map_err(|e| format!("setting parameter `{name}`: {e}"))?;
    }
    inst.enter_initialization_mode()?;
    Ok((inst, r, dir))
}

/// The FMU's loop on its worker thread.
fn serve(
    mut inst: Slave,
    r: &Resolved,
    p: &FmuParams,
    requests: mpsc::Receiver<Request>,
    replies: mpsc::Sender<Result<DamperSignals, String>>,
) {
    let mut t = 0.0f64;
    let read = |inst: &mut Slave| -> Result<DamperSignals, String> {
        let mut f = [0.0];
        inst.get_float64(&[r.force_vr], &mut f)?;
        let mut s = DamperSignals {
            force_n: f[0],
            ..DamperSignals::default()
        };
        if !r.signals.is_empty() {
            let vrs: Vec<u32> = r.signals.iter().map(|(_, vr)| *vr).collect();
            let mut vals = vec![0.0; vrs.len()];
            inst.get_float64(&vrs, &mut vals)?;
            let mut j = serde_json::to_value(s).map_err(|e| e.to_string())?;
            for ((name, _), v) in r.signals.iter().zip(vals) {
                j[name.as_str()] = serde_json::Value::from(v);
            }
            s = serde_json::from_value(j).map_err(|e| e.to_string())?;
        }
        Ok(s)
    };
    let set_inputs = |inst: &mut Slave, x: f64, v: f64| -> Result<(), String> {
        inst.set_float64(&[r.stroke_vr], &[x])?;
        if let Some(vr) = r.velocity_vr {
            inst.set_float64(&[vr], &[v])?;
        }
        Ok(())
    };
    while let Ok(req) = requests.recv() {
        let out = match req {
            Request::Initialize(x, v) => (|| {
                set_inputs(&mut inst, x, v)?;
                inst.exit_initialization_mode()?;
                read(&mut inst)
            })(),
            Request::Step(input, h) => (|| {
                set_inputs(
                    &mut inst,
                    input.stroke_start_m,
                    input.velocity_start_m_per_s,
                )?;
                inst.do_step(t, h)
                    .map_err(|e| format!("{e} (t = {t} s, h = {h} s)"))?;
                t += h;
                read(&mut inst)
            })(),
        };
        if let Err(e) = &out {
            eprintln!("FMU {}: {e}", p.path.display());
        }
        if replies.send(out).is_err() {
            break;
        }
    }
}

impl FmuDamper {
    /// Loads the FMU, instantiates it on its worker thread, sets the parameters' start values
    /// and enters initialisation mode.
    pub fn new(p: &FmuParams) -> Result<Self, String> {
        let (tx, requests) = mpsc::channel();
        let (replies, rx) = mpsc::channel();
        let (ready_tx, ready_rx) = mpsc::channel();
        let p2 = p.clone();
        let worker = std::thread::Builder::new()
            .name("fmu".into())
            .spawn(move || match open(&p2) {
                Ok((inst, r, dir)) => {
                    let _ = ready_tx.send(Ok(()));
                    serve(inst, &r, &p2, requests, replies);
                    // The instance is freed (end of `serve`) before its folder is removed.
                    drop(dir);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            })
            .map_err(|e| e.to_string())?;
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(Self {
                tx: Some(tx),
                rx,
                path: p.path.clone(),
                worker: Some(worker),
            }),
            Ok(Err(e)) => Err(format!("{}: {e}", p.path.display())),
            Err(_) => Err(format!("{}: the FMU worker ended", p.path.display())),
        }
    }

    fn call(&self, r: Request) -> DamperSignals {
        let reply = self
            .tx
            .as_ref()
            .and_then(|tx| tx.send(r).ok())
            .and_then(|_| self.rx.recv().ok());
        match reply {
            Some(Ok(s)) => s,
            // The error is on stderr (named there); a non-finite force fails the run at this
            // step, naming the position, like any other damper's.
            _ => DamperSignals {
                force_n: f64::NAN,
                ..DamperSignals::default()
            },
        }
    }
}

impl Damper for FmuDamper {
    fn implementation(&self) -> &str {
        "fmu"
    }

    fn initialize(&mut self, stroke_m: f64, velocity_m_per_s: f64) -> DamperSignals {
        self.call(Request::Initialize(stroke_m, velocity_m_per_s))
    }

    /// One `fmi2DoStep` or `fmi3DoStep`; the interface-Jacobian fields are reported 0, as a
    /// native model's `step` does.
    fn step(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        let s = self.call(Request::Step(*input, dt_s));
        DamperSignals {
            dforce_dstroke_n_per_m: 0.0,
            dforce_dvelocity_ns_per_m: 0.0,
            ..s
        }
    }

    /// One `fmi2DoStep` or `fmi3DoStep`, with the FMU's own `dforce_dstroke_n_per_m` and
    /// `dforce_dvelocity_ns_per_m` outputs when it has them (this project's FMUs do), else zeros
    /// (the vehicle then holds the force, as in Jacobi). The force is the same either way.
    fn step_with_jacobian(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        self.call(Request::Step(*input, dt_s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use description::tests::{XML, XML3};

    fn map(xml: &str, p: &FmuParams) -> Result<Resolved, String> {
        let md = ModelDescription::parse(xml)?;
        let mi = co_simulation(&md)?;
        map_variables(&md, mi, p)
    }

    fn with(parameters: &[(&str, FmuStart)]) -> FmuParams {
        let mut p = FmuParams::new("x.fmu");
        for (n, v) in parameters {
            p.parameters.insert((*n).into(), v.clone());
        }
        p
    }

    /// An FMI 3.0 description maps as an FMI 2.0 one does: the conventional names to their
    /// value references, and each parameter's start value in its variable's type (a number onto
    /// Float64, Float32, Int32, UInt8 and Enumeration, as Int64; Boolean; String).
    #[test]
    fn an_fmi3_description_maps_the_stroke_velocity_force_and_typed_parameters() {
        use FmuStart::{Boolean, Real, String as S};
        let p = with(&[
            ("damping_ns_per_m", Real(2e5)),
            ("gain", Real(0.5)),
            ("n", Real(-3.0)),
            ("u", Real(255.0)),
            ("heating", Boolean(true)),
            ("label", S("fsd".into())),
            ("mode", Real(2.0)),
        ]);
        let r = map(XML3, &p).unwrap();
        assert_eq!(r.version, FmiVersion::V3);
        assert_eq!(r.token, "{t3}");
        assert_eq!(r.model_identifier, "lib3");
        assert_eq!((r.stroke_vr, r.velocity_vr, r.force_vr), (1, Some(2), 3));
        // By name (the parameters' map is ordered).
        assert_eq!(
            r.starts,
            [
                (4, Start::Float64(2e5), "damping_ns_per_m".to_string()),
                (5, Start::Float32(0.5), "gain".into()),
                (8, Start::Boolean(true), "heating".into()),
                (9, Start::String("fsd".into()), "label".into()),
                (10, Start::Int(ffi::Int3::Int64(2)), "mode".into()),
                (6, Start::Int(ffi::Int3::Int32(-3)), "n".into()),
                (7, Start::Int(ffi::Int3::UInt8(255)), "u".into()),
            ]
        );
        // The array output is no damper signal even when named like one.
        let named = XML3.replace(r#"name="forces_n""#, r#"name="oil_temperature_c""#);
        let with_signal = XML3.replace(
            "</ModelVariables>",
            r#"<Float64 name="dforce_dstroke_n_per_m" valueReference="20" causality="output"/></ModelVariables>"#,
        );
        assert!(
            map(&named, &FmuParams::new("x.fmu"))
                .unwrap()
                .signals
                .is_empty()
        );
        assert_eq!(
            map(&with_signal, &FmuParams::new("x.fmu")).unwrap().signals,
            [("dforce_dstroke_n_per_m".to_string(), 20)]
        );
    }

    /// Each mapping mistake of an FMI 3.0 FMU is named: an array (a variable with a
    /// `<Dimension>`) as the force, the stroke or a parameter; a missing force; a Float32 stroke;
    /// a structural parameter; integers out of their type's range or not integral; a Float32 out
    /// of range; a number for a Binary.
    #[test]
    fn fmi3_mapping_mistakes_are_refused_naming_the_variable() {
        use FmuStart::Real;
        let force = |name: &str| FmuParams {
            force_output: name.into(),
            ..FmuParams::new("x.fmu")
        };
        let stroke_array = XML3.replace(
            r#"<Float64 name="stroke_m" valueReference="1" causality="input" start="0"/>"#,
            r#"<Float64 name="stroke_m" valueReference="1" causality="input"><Dimension start="2"/></Float64>"#,
        );
        let param_array = XML3.replace(
            r#"name="forces_n" valueReference="12" causality="output""#,
            r#"name="forces_n" valueReference="12" causality="parameter""#,
        );
        let stroke_f32 = XML3.replace(r#"<Float64 name="stroke_m""#, r#"<Float32 name="stroke_m""#);
        let cases: Vec<(&str, String, FmuParams, &str)> = vec![
            (
                "array force",
                XML3.into(),
                force("forces_n"),
                "force_output `forces_n`: an array (with 1 <Dimension>), expected a scalar variable",
            ),
            (
                "array stroke",
                stroke_array,
                FmuParams::new("x.fmu"),
                "stroke_input `stroke_m`: an array (with 1 <Dimension>), expected a scalar variable",
            ),
            (
                "array parameter",
                param_array,
                with(&[("forces_n", Real(1.0))]),
                "parameters.`forces_n`: an array (with 1 <Dimension>), expected a scalar variable",
            ),
            (
                "missing force",
                XML3.into(),
                force("axial_force"),
                "force_output `axial_force`: no such variable in the model description",
            ),
            (
                "Float32 stroke",
                stroke_f32,
                FmuParams::new("x.fmu"),
                "stroke_input `stroke_m`: type Float32, expected Float64",
            ),
            (
                "independent as input",
                XML3.into(),
                FmuParams {
                    stroke_input: "time".into(),
                    ..FmuParams::new("x.fmu")
                },
                "stroke_input `time`: causality independent, expected input",
            ),
            (
                "structural parameter",
                XML3.into(),
                with(&[("nx", Real(3.0))]),
                "parameters.`nx`: causality structuralParameter, expected parameter (structural \
                 parameters are set in FMI 3.0's configuration mode, which this host does not enter)",
            ),
            (
                "UInt8 range",
                XML3.into(),
                with(&[("u", Real(256.0))]),
                "parameters.`u`: 256 is not a value of type UInt8 (an integer from 0 to 255)",
            ),
            (
                "Int32 fraction",
                XML3.into(),
                with(&[("n", Real(1.5))]),
                "parameters.`n`: 1.5 is not a value of type Int32 (an integer from -2147483648 to 2147483647)",
            ),
            (
                "Float32 range",
                XML3.into(),
                with(&[("gain", Real(1e39))]),
                "parameters.`gain`: 1000000000000000000000000000000000000000 is out of the range of type Float32",
            ),
            (
                "Binary",
                XML3.into(),
                with(&[("blob", Real(1.0))]),
                "parameters.`blob`: a Real(1.0) for a variable of type Binary",
            ),
        ];
        for (what, xml, p, want) in cases {
            let e = map(&xml, &p).unwrap_err();
            assert_eq!(e, want, "{what}");
        }
    }

    /// A model-exchange-only FMI 3.0 FMU is refused as an FMI 2.0 one is; one with only
    /// scheduled execution is named so.
    #[test]
    fn fmi3_without_cosimulation_is_refused() {
        let cs = r#"<CoSimulation modelIdentifier="lib3" canHandleVariableCommunicationStepSize="true"/>"#;
        for (interfaces, want) in [
            (
                r#"<ModelExchange modelIdentifier="lib3"/>"#,
                "model exchange only: the FMU has no CoSimulation interface",
            ),
            (
                r#"<ModelExchange modelIdentifier="lib3"/><ScheduledExecution modelIdentifier="lib3"/>"#,
                "model exchange only: the FMU has no CoSimulation interface",
            ),
            (
                r#"<ScheduledExecution modelIdentifier="lib3"/>"#,
                "scheduled execution only: the FMU has no CoSimulation interface",
            ),
        ] {
            let xml = XML3.replace(cs, interfaces);
            assert_eq!(
                map(&xml, &FmuParams::new("x.fmu")).unwrap_err(),
                want,
                "{interfaces}"
            );
        }
        // Co-simulation beside model exchange is hosted.
        let both = XML3.replace(cs, &format!("<ModelExchange modelIdentifier=\"me\"/>{cs}"));
        assert_eq!(
            map(&both, &FmuParams::new("x.fmu"))
                .unwrap()
                .model_identifier,
            "lib3"
        );
    }

    /// FMI 2.0 mapping as before: `Real` expected (not `Float64`), its Integer start values.
    #[test]
    fn fmi2_mapping_is_unchanged() {
        let p = FmuParams {
            stroke_input: "x".into(),
            velocity_input: String::new(),
            force_output: "f".into(),
            parameters: [("n".to_string(), FmuStart::Real(4.0))].into(),
            ..FmuParams::new("x.fmu")
        };
        let r = map(XML, &p).unwrap();
        assert_eq!(r.version, FmiVersion::V2);
        assert_eq!((r.stroke_vr, r.velocity_vr, r.force_vr), (0, None, 2));
        assert_eq!(r.starts, [(7, Start::Integer(4), "n".to_string())]);
        let e = map(
            XML,
            &FmuParams {
                force_output: "n".into(),
                ..p.clone()
            },
        )
        .unwrap_err();
        assert_eq!(e, "force_output `n`: causality parameter, expected output");
        let int_force = XML.replace(
            r#"causality="output"><Real/>"#,
            r#"causality="output"><Integer/>"#,
        );
        assert_eq!(
            map(&int_force, &p).unwrap_err(),
            "force_output `f`: type Integer, expected Real"
        );
        let e = map(
            XML,
            &FmuParams {
                parameters: [("n".to_string(), FmuStart::Real(0.5))].into(),
                ..p
            },
        )
        .unwrap_err();
        assert_eq!(e, "parameters.`n`: 0.5 for an Integer variable");
    }
}
