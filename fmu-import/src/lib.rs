//! FMU import: any FMI 2.0 co-simulation FMU with a stroke input, optionally a stroke-velocity
//! input, and a force output, as a yawdamp [`Damper`] (`model = "fmu"`).
//!
//! The FMI 2.0 C API is declared in Rust in [`ffi`] (the standard's function types, a few dozen
//! lines) and the FMU's library is loaded with `libloading`: no C header is parsed at build time
//! and no system library is needed (the crate's one C file is the variadic logger
//! callback, compiled by the machine's C compiler). The damper model crate stays pure: it holds
//! the configuration ([`damper_proc::fmu_import::FmuParams`]) and calls this crate through the
//! [`FmuHost`] that a program installs with [`install`]:
//!
//! ```no_run
//! fmu_import::install();
//! let p = damper_proc::fmu_import::FmuParams::new("supplier_damper.fmu");
//! let damper = damper_proc::DamperConfig::Fmu(p).build()?; // unpacked, loaded, instantiated
//! # Ok::<(), damper_proc::ModelError>(())
//! ```
//!
//! Stepping: before the step over `[t_n, t_n + h]` the FMU's inputs are set to the stroke and
//! velocity at `t_n` (FMI 2.0: inputs at the communication point), then `fmi2DoStep(t_n, h)`;
//! the outputs are read at its end. Besides the force, every FMU output named like a field of
//! [`DamperSignals`] (`oil_temperature_c`, `dforce_dstroke_n_per_m`, …, what this project's
//! exported FMUs provide) is reported in it; the others are 0.
//!
//! Files: the check before a run ([`check`]) reads the archive's directory, `modelDescription.xml`
//! and the library's header only (it must be this platform's shared object, not a link);
//! building the damper unpacks the binary for this platform and `resources/` (at most
//! [`archive::MAX_UNPACKED_BYTES`], declared and counted) once, into a folder that is removed
//! when the damper is dropped: under the run's own directory ([`RUN_DIR_ENV`], which the
//! orchestrator removes at the run's end whatever its outcome) or the temporary directory.
//!
//! Threads: an FMU instance is a C pointer that FMI 2.0 does not promise may move between
//! threads, while a [`Damper`] must be `Send`; so the FMU lives on its own worker thread, which
//! loads, instantiates and steps it, and the [`FmuDamper`] sends it each step over a channel. A
//! crash inside the FMU (a segfault, an abort) ends the process: in the `damper-proc` binary
//! that is a crashing participant, detected and reported by the orchestrator like any other.

mod archive;
mod description;
mod ffi;

use damper_proc::fmu_import::{FmuHost, FmuParams, FmuStart};
use damper_proc::{Damper, DamperSignals, StrokeInput};
use description::{Causality, Kind, ModelDescription};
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
    guid: String,
    model_identifier: String,
    stroke_vr: u32,
    velocity_vr: Option<u32>,
    force_vr: u32,
    /// Further outputs named like a [`DamperSignals`] field.
    signals: Vec<(String, u32)>,
    starts: Vec<(u32, Kind, FmuStart, String)>,
}

/// Opens the FMU and checks it against the mapping: FMI 2.0, co-simulation, a binary for this
/// platform, each mapped variable present with the right causality and type. Loads no library
/// and unpacks nothing: the orchestrator's preflight check. The message names the problem; the
/// caller names the file.
pub fn check(p: &FmuParams) -> Result<(), String> {
    resolve(p).map(|_| ())
}

fn resolve(p: &FmuParams) -> Result<(archive::Archive, Resolved), String> {
    if !p.path.is_file() {
        return Err("no such file".into());
    }
    let mut zip = archive::Archive::open(&p.path)?;
    let md = ModelDescription::parse(&zip.model_description()?)?;
    let Some(model_identifier) = md.co_simulation.clone() else {
        return Err("model exchange only: the FMU has no CoSimulation interface".into());
    };
    let lib = archive::library_entry(&model_identifier);
    if !zip.has(&lib) {
        return Err(format!(
            "no binary for this platform: {lib} is missing in the FMU"
        ));
    }
    zip.check_library(&lib)?;
    zip.check_declared_size()?;
    let find = |name: &str, causality: Causality, role: &str| -> Result<(u32, Kind), String> {
        let v = md
            .variable(name)
            .ok_or_else(|| format!("{role} `{name}`: no such variable in the model description"))?;
        if v.causality != causality {
            return Err(format!(
                "{role} `{name}`: causality {}, expected {causality}",
                v.causality
            ));
        }
        Ok((v.value_reference, v.kind))
    };
    let real = |(vr, k): (u32, Kind), role: &str, name: &str| {
        if k == Kind::Real {
            Ok(vr)
        } else {
            Err(format!("{role} `{name}`: type {k:?}, expected Real"))
        }
    };
    let stroke_vr = real(
        find(&p.stroke_input, Causality::Input, "stroke_input")?,
        "stroke_input",
        &p.stroke_input,
    )?;
    let velocity_vr = if p.velocity_input.is_empty() {
        None
    } else {
        Some(real(
            find(&p.velocity_input, Causality::Input, "velocity_input")?,
            "velocity_input",
            &p.velocity_input,
        )?)
    };
    let force_vr = real(
        find(&p.force_output, Causality::Output, "force_output")?,
        "force_output",
        &p.force_output,
    )?;
    let mut starts = Vec::new();
    for (name, value) in &p.parameters {
        let v = md.variable(name).ok_or_else(|| {
            format!("parameters.`{name}`: no such variable in the model description")
        })?;
        if !matches!(v.causality, Causality::Parameter | Causality::Input) {
            return Err(format!(
                "parameters.`{name}`: causality {}, expected parameter",
                v.causality
            ));
        }
        let k = v.kind;
        let ok = matches!(
            (k, value),
            (Kind::Real, FmuStart::Real(_))
                | (Kind::Integer, FmuStart::Real(_))
                | (Kind::Boolean, FmuStart::Boolean(_))
                | (Kind::String, FmuStart::String(_))
        );
        if !ok {
            return Err(format!(
                "parameters.`{name}`: a {value:?} for a variable of type {k:?}"
            ));
        }
        if let (Kind::Integer, FmuStart::Real(x)) = (k, value)
            && (x.fract() != 0.0 || x.abs() > i32::MAX as f64)
        {
            return Err(format!("parameters.`{name}`: {x} for an Integer variable"));
        }
        starts.push((v.value_reference, k, value.clone(), name.clone()));
    }
    let fields = damper_proc::fmi::output_names();
    let signals = md
        .variables
        .iter()
        .filter(|v| {
            v.causality == Causality::Output
                && v.kind == Kind::Real
                && v.name != p.force_output
                && fields.contains(&v.name)
        })
        .map(|v| (v.name.clone(), v.value_reference))
        .collect();
    Ok((
        zip,
        Resolved {
            guid: md.guid,
            model_identifier,
            stroke_vr,
            velocity_vr,
            force_vr,
            signals,
            starts,
        },
    ))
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
fn open(p: &FmuParams) -> Result<(ffi::Instance, Resolved, tempfile::TempDir), String> {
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
    zip.unpack_runtime(dir.path())?;
    let lib = dir.path().join(archive::library_entry(&r.model_identifier));
    let resources = format!("file://{}", dir.path().join("resources").display());
    let mut inst =
        ffi::Instance::new(&lib, "yawdamp", &r.guid, &resources).map_err(|e| e.to_string())?;
    for (vr, k, v, name) in &r.starts {
        let res = match (k, v) {
            (Kind::Real, FmuStart::Real(x)) => inst.set_real(&[*vr], &[*x]),
            (Kind::Integer, FmuStart::Real(x)) => inst.set_integer(*vr, *x as i32),
            (Kind::Boolean, FmuStart::Boolean(b)) => inst.set_boolean(*vr, *b),
            (Kind::String, FmuStart::String(s)) => inst.set_string(*vr, s),
            _ => Ok(()),
        };
        res.map_err(|e| format!("setting parameter `{name}`: {e}"))?;
    }
    inst.setup_experiment(0.0).map_err(|e| e.to_string())?;
    inst.enter_initialization_mode()
        .map_err(|e| e.to_string())?;
    Ok((inst, r, dir))
}

/// The FMU's loop on its worker thread.
fn serve(
    mut inst: ffi::Instance,
    r: &Resolved,
    p: &FmuParams,
    requests: mpsc::Receiver<Request>,
    replies: mpsc::Sender<Result<DamperSignals, String>>,
) {
    let mut t = 0.0f64;
    let read = |inst: &mut ffi::Instance| -> Result<DamperSignals, String> {
        let mut f = [0.0];
        inst.get_real(&[r.force_vr], &mut f)
            .map_err(|e| e.to_string())?;
        let mut s = DamperSignals {
            force_n: f[0],
            ..DamperSignals::default()
        };
        if !r.signals.is_empty() {
            let vrs: Vec<u32> = r.signals.iter().map(|(_, vr)| *vr).collect();
            let mut vals = vec![0.0; vrs.len()];
            inst.get_real(&vrs, &mut vals).map_err(|e| e.to_string())?;
            let mut j = serde_json::to_value(s).map_err(|e| e.to_string())?;
            for ((name, _), v) in r.signals.iter().zip(vals) {
                j[name.as_str()] = serde_json::Value::from(v);
            }
            s = serde_json::from_value(j).map_err(|e| e.to_string())?;
        }
        Ok(s)
    };
    let set_inputs = |inst: &mut ffi::Instance, x: f64, v: f64| -> Result<(), String> {
        inst.set_real(&[r.stroke_vr], &[x])
            .map_err(|e| e.to_string())?;
        if let Some(vr) = r.velocity_vr {
            inst.set_real(&[vr], &[v]).map_err(|e| e.to_string())?;
        }
        Ok(())
    };
    while let Ok(req) = requests.recv() {
        let out = match req {
            Request::Initialize(x, v) => (|| {
                set_inputs(&mut inst, x, v)?;
                inst.exit_initialization_mode().map_err(|e| e.to_string())?;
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

    /// One `fmi2DoStep`; the interface-Jacobian fields are reported 0, as a native model's
    /// `step` does.
    fn step(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        let s = self.call(Request::Step(*input, dt_s));
        DamperSignals {
            dforce_dstroke_n_per_m: 0.0,
            dforce_dvelocity_ns_per_m: 0.0,
            ..s
        }
    }

    /// One `fmi2DoStep`, with the FMU's own `dforce_dstroke_n_per_m` and
    /// `dforce_dvelocity_ns_per_m` outputs when it has them (this project's FMUs do), else zeros
    /// (the vehicle then holds the force, as in Jacobi). The force is the same either way.
    fn step_with_jacobian(&mut self, input: &StrokeInput, dt_s: f64) -> DamperSignals {
        self.call(Request::Step(*input, dt_s))
    }
}
