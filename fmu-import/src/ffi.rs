//! The FMI 2.0 and FMI 3.0 co-simulation C APIs as the importer calls them, declared here once
//! (FMI 2.0: fmi2TypesPlatform.h, fmi2FunctionTypes.h of the FMI 2.0.4 standard; FMI 3.0:
//! fmi3PlatformTypes.h, fmi3FunctionTypes.h of FMI 3.0), and the FMU's shared library loaded with
//! `libloading`. The only module of this crate with `unsafe`: every C call goes through
//! [`Instance`] (FMI 2.0) or [`Instance3`] (FMI 3.0), whose methods take and return Rust values.
//!
//! The two APIs differ where it matters here: FMI 3.0 names the functions by type width
//! (`fmi3SetFloat64`, `fmi3SetInt32`, …) and passes the number of values besides the number of
//! value references; its `fmi3Boolean` is C `bool` (one byte, FMI 2.0's `fmi2Boolean` is an
//! `int`); `fmi3InstantiateCoSimulation` takes the resources folder as a native path and a log
//! callback that is not variadic (a Rust function here, where FMI 2.0's needs the C file); setup
//! and the start of initialisation are one call (`fmi3EnterInitializationMode`); and
//! `fmi3DoStep` reports through out-parameters whether the FMU asks to end the simulation or
//! returned early.
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char, c_double, c_int, c_uint, c_void};
use std::path::Path;

/// `fmi2Status`.
pub(crate) type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const STATUS_NAMES: [&str; 6] = [
    "fmi2OK",
    "fmi2Warning",
    "fmi2Discard",
    "fmi2Error",
    "fmi2Fatal",
    "fmi2Pending",
];

type Component = *mut c_void;
type ComponentEnvironment = *mut c_void;
type ValueReference = c_uint;
type Boolean = c_int;
type FmiString = *const c_char;
/// `fmi2Type`: `fmi2CoSimulation`.
const CO_SIMULATION: c_int = 1;

/// `fmi2CallbackLogger` (variadic: a printf format follows).
type Logger =
    unsafe extern "C" fn(ComponentEnvironment, FmiString, Status, FmiString, FmiString, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
struct CallbackFunctions {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(ComponentEnvironment, Status)>,
    component_environment: ComponentEnvironment,
}

unsafe extern "C" {
    /// src/logger.c: formats the message and writes one line on stderr.
    fn yawdamp_fmi2_logger(
        env: ComponentEnvironment,
        instance: FmiString,
        status: Status,
        category: FmiString,
        message: FmiString,
        ...
    );
}

unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc with any sizes is defined (null on failure or overflow).
    unsafe { libc::calloc(n, size) }
}

unsafe extern "C" fn free(p: *mut c_void) {
    // SAFETY: FMI 2.0 hands back only pointers from `allocate` (or null).
    unsafe { libc::free(p) }
}

type Instantiate = unsafe extern "C" fn(
    FmiString,
    c_int,
    FmiString,
    FmiString,
    *const CallbackFunctions,
    Boolean,
    Boolean,
) -> Component;
type FreeInstance = unsafe extern "C" fn(Component);
type SetupExperiment =
    unsafe extern "C" fn(Component, Boolean, c_double, c_double, Boolean, c_double) -> Status;
type NoArgs = unsafe extern "C" fn(Component) -> Status;
type SetReal =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const c_double) -> Status;
type GetReal =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *mut c_double) -> Status;
type SetInteger =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const c_int) -> Status;
type SetString =
    unsafe extern "C" fn(Component, *const ValueReference, usize, *const FmiString) -> Status;
type DoStep = unsafe extern "C" fn(Component, c_double, c_double, Boolean) -> Status;

/// The functions of an FMI 2.0 co-simulation library that the host calls.
struct Functions {
    instantiate: Instantiate,
    free_instance: FreeInstance,
    setup_experiment: SetupExperiment,
    enter_initialization_mode: NoArgs,
    exit_initialization_mode: NoArgs,
    terminate: NoArgs,
    set_real: SetReal,
    get_real: GetReal,
    set_integer: SetInteger,
    set_boolean: SetInteger,
    set_string: SetString,
    do_step: DoStep,
}

/// An error of a C call: the function and the status it returned, or a missing symbol.
#[derive(Debug, thiserror::Error)]
pub(crate) enum CallError {
    #[error("{0} returned {1}")]
    Status(&'static str, &'static str),
    #[error("cannot load the FMU's library {0}: {1}")]
    Load(String, String),
    #[error("the FMU's library has no function {0} ({1})")]
    Symbol(&'static str, String),
    /// The instantiate function (`fmi2Instantiate`, `fmi3InstantiateCoSimulation`) returned null.
    #[error("{0} returned no instance")]
    Instantiate(&'static str),
    #[error("{0}: a string with a NUL byte")]
    Nul(&'static str),
    #[error("fmi3DoStep asked to terminate the simulation (terminateSimulation = true)")]
    Terminate,
    #[error(
        "fmi3DoStep returned early at t = {0} s (earlyReturn = true, which the host did not allow)"
    )]
    EarlyReturn(f64),
    #[error("{0} after an earlier fmi3Error or fmi3Fatal")]
    Failed(&'static str),
}

fn status(function: &'static str, s: Status) -> Result<(), CallError> {
    if s == OK || s == WARNING {
        Ok(())
    } else {
        let name = usize::try_from(s)
            .ok()
            .and_then(|i| STATUS_NAMES.get(i))
            .copied()
            .unwrap_or("an unknown status");
        Err(CallError::Status(function, name))
    }
}

/// One instance of an FMU's co-simulation slave, with the library it came from (kept loaded
/// while the instance lives; freed after `fmi2FreeInstance`).
pub(crate) struct Instance {
    f: Functions,
    component: Component,
    /// The callbacks the instance holds a pointer to: they live as long as it.
    _callbacks: Box<CallbackFunctions>,
    /// Initialisation mode was entered: `fmi2Terminate` is due before `fmi2FreeInstance`.
    initialized: bool,
    _library: libloading::Library,
}

impl Instance {
    /// Loads the library, resolves the FMI 2.0 co-simulation functions and instantiates a slave
    /// (`fmi2Instantiate(name, fmi2CoSimulation, guid, resource_uri, …, visible = false,
    /// loggingOn = false)`).
    pub(crate) fn new(
        library: &Path,
        name: &str,
        guid: &str,
        resource_uri: &str,
    ) -> Result<Self, CallError> {
        // SAFETY: loading a library runs its initialisers: the FMU's code, which the user chose to
        // run (as any FMI importer does). The symbols are taken with the signatures of the FMI 2.0
        // standard's headers, which an FMI 2.0 library must export.
        let lib = unsafe { libloading::Library::new(library) }
            .map_err(|e| CallError::Load(library.display().to_string(), e.to_string()))?;
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: see above: the symbol's type is its FMI 2.0 declaration; the function
                // pointer is copied out and used only while `lib` is loaded (held by Instance).
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| CallError::Symbol($name, e.to_string()))?
            };
        }
        let f = Functions {
            instantiate: sym!("fmi2Instantiate"),
            free_instance: sym!("fmi2FreeInstance"),
            setup_experiment: sym!("fmi2SetupExperiment"),
            enter_initialization_mode: sym!("fmi2EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi2ExitInitializationMode"),
            terminate: sym!("fmi2Terminate"),
            set_real: sym!("fmi2SetReal"),
            get_real: sym!("fmi2GetReal"),
            set_integer: sym!("fmi2SetInteger"),
            set_boolean: sym!("fmi2SetBoolean"),
            set_string: sym!("fmi2SetString"),
            do_step: sym!("fmi2DoStep"),
        };
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(yawdamp_fmi2_logger),
            allocate_memory: Some(allocate),
            free_memory: Some(free),
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        });
        let c = |s: &str| CString::new(s).map_err(|_| CallError::Nul("fmi2Instantiate"));
        let (name, guid, uri) = (c(name)?, c(guid)?, c(resource_uri)?);
        // SAFETY: every string is NUL-terminated and outlives the call; the callbacks are boxed
        // and kept in the Instance, so the pointer the FMU keeps stays valid until
        // fmi2FreeInstance (Drop).
        let component = unsafe {
            (f.instantiate)(
                name.as_ptr(),
                CO_SIMULATION,
                guid.as_ptr(),
                uri.as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        if component.is_null() {
            return Err(CallError::Instantiate("fmi2Instantiate"));
        }
        Ok(Self {
            f,
            component,
            _callbacks: callbacks,
            initialized: false,
            _library: lib,
        })
    }

    pub(crate) fn setup_experiment(&mut self, start_time_s: f64) -> Result<(), CallError> {
        // SAFETY: a live component of this library; plain values.
        let s = unsafe { (self.f.setup_experiment)(self.component, 0, 0.0, start_time_s, 0, 0.0) };
        status("fmi2SetupExperiment", s)
    }

    pub(crate) fn enter_initialization_mode(&mut self) -> Result<(), CallError> {
        // SAFETY: a live component of this library.
        let s = unsafe { (self.f.enter_initialization_mode)(self.component) };
        self.initialized = true;
        status("fmi2EnterInitializationMode", s)
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        // SAFETY: a live component of this library.
        let s = unsafe { (self.f.exit_initialization_mode)(self.component) };
        status("fmi2ExitInitializationMode", s)
    }

    pub(crate) fn set_real(&mut self, vr: &[u32], v: &[f64]) -> Result<(), CallError> {
        assert_eq!(vr.len(), v.len(), "one value per value reference");
        // SAFETY: both arrays hold `vr.len()` elements and live through the call.
        let s = unsafe { (self.f.set_real)(self.component, vr.as_ptr(), vr.len(), v.as_ptr()) };
        status("fmi2SetReal", s)
    }

    pub(crate) fn get_real(&mut self, vr: &[u32], v: &mut [f64]) -> Result<(), CallError> {
        assert_eq!(vr.len(), v.len(), "one value per value reference");
        // SAFETY: both arrays hold `vr.len()` elements; the FMU writes `v` only.
        let s = unsafe { (self.f.get_real)(self.component, vr.as_ptr(), vr.len(), v.as_mut_ptr()) };
        status("fmi2GetReal", s)
    }

    pub(crate) fn set_integer(&mut self, vr: u32, v: i32) -> Result<(), CallError> {
        // SAFETY: one value reference and one value, both live through the call.
        let s = unsafe { (self.f.set_integer)(self.component, &vr, 1, &v) };
        status("fmi2SetInteger", s)
    }

    pub(crate) fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), CallError> {
        let b = c_int::from(v);
        // SAFETY: one value reference and one fmi2Boolean, both live through the call.
        let s = unsafe { (self.f.set_boolean)(self.component, &vr, 1, &b) };
        status("fmi2SetBoolean", s)
    }

    pub(crate) fn set_string(&mut self, vr: u32, v: &str) -> Result<(), CallError> {
        let c = CString::new(v).map_err(|_| CallError::Nul("fmi2SetString"))?;
        let p = c.as_ptr();
        // SAFETY: one value reference and one NUL-terminated string pointer, both live through
        // the call (the FMU copies the string, FMI 2.0 §2.1.7).
        let s = unsafe { (self.f.set_string)(self.component, &vr, 1, &p) };
        status("fmi2SetString", s)
    }

    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        // SAFETY: a live component of this library; plain values.
        let s = unsafe { (self.f.do_step)(self.component, t, h, 1) };
        status("fmi2DoStep", s)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the component is live and freed once; fmi2Terminate only after initialisation
        // mode was entered (FMI 2.0 state machine), its status ignored (nothing to do about it).
        unsafe {
            if self.initialized {
                let _ = (self.f.terminate)(self.component);
            }
            (self.f.free_instance)(self.component);
        }
    }
}

// ---- FMI 3.0 (fmi3PlatformTypes.h, fmi3FunctionTypes.h) ----

/// `fmi3Status` (an enum: OK 0, Warning 1, Discard 2, Error 3, Fatal 4).
type Status3 = c_int;
const OK3: Status3 = 0;
const WARNING3: Status3 = 1;
const ERROR3: Status3 = 3;
const FATAL3: Status3 = 4;
const STATUS3_NAMES: [&str; 5] = [
    "fmi3OK",
    "fmi3Warning",
    "fmi3Discard",
    "fmi3Error",
    "fmi3Fatal",
];

/// `fmi3Instance`.
type Instance3Ptr = *mut c_void;
/// `fmi3InstanceEnvironment`.
type InstanceEnvironment = *mut c_void;
/// `fmi3Boolean` is C `bool`: Rust's `bool` has its size (1), alignment and values.
type Boolean3 = bool;

/// `fmi3LogMessageCallback`: not variadic (the message is formatted by the FMU).
type LogMessage = extern "C" fn(InstanceEnvironment, Status3, FmiString, FmiString);
/// `fmi3IntermediateUpdateCallback` (declared for the instantiate signature; passed as null).
type IntermediateUpdate = extern "C" fn(
    InstanceEnvironment,
    c_double,
    Boolean3,
    Boolean3,
    Boolean3,
    Boolean3,
    *mut Boolean3,
    *mut c_double,
);

type InstantiateCoSimulation = unsafe extern "C" fn(
    FmiString,
    FmiString,
    FmiString,
    Boolean3,
    Boolean3,
    Boolean3,
    Boolean3,
    *const ValueReference,
    usize,
    InstanceEnvironment,
    Option<LogMessage>,
    Option<IntermediateUpdate>,
) -> Instance3Ptr;
type FreeInstance3 = unsafe extern "C" fn(Instance3Ptr);
type EnterInitializationMode3 =
    unsafe extern "C" fn(Instance3Ptr, Boolean3, c_double, c_double, Boolean3, c_double) -> Status3;
type NoArgs3 = unsafe extern "C" fn(Instance3Ptr) -> Status3;
/// `fmi3Set<T>` for every value type T (`fmi3SetFloat64`, `fmi3SetInt32`, …, `fmi3SetString`):
/// value references, their count, the values, their count.
type Set3<T> =
    unsafe extern "C" fn(Instance3Ptr, *const ValueReference, usize, *const T, usize) -> Status3;
/// `fmi3GetFloat64`.
type GetFloat64 = unsafe extern "C" fn(
    Instance3Ptr,
    *const ValueReference,
    usize,
    *mut c_double,
    usize,
) -> Status3;
type DoStep3 = unsafe extern "C" fn(
    Instance3Ptr,
    c_double,
    c_double,
    Boolean3,
    *mut Boolean3,
    *mut Boolean3,
    *mut Boolean3,
    *mut c_double,
) -> Status3;

/// The functions of an FMI 3.0 co-simulation library that every run calls (the setters of the
/// parameters' other types are resolved when a parameter of that type is set).
struct Functions3 {
    instantiate: InstantiateCoSimulation,
    free_instance: FreeInstance3,
    enter_initialization_mode: EnterInitializationMode3,
    exit_initialization_mode: NoArgs3,
    terminate: NoArgs3,
    set_float64: Set3<c_double>,
    get_float64: GetFloat64,
    do_step: DoStep3,
}

/// An integer start value of the FMI 3.0 type it is set as.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Int3 {
    Int8(i8),
    UInt8(u8),
    Int16(i16),
    UInt16(u16),
    Int32(i32),
    UInt32(u32),
    Int64(i64),
    UInt64(u64),
}

/// The instance's environment: what the log callback is given back (the instance's name).
struct Environment {
    name: String,
}

/// `fmi3LogMessageCallback`: one line on stderr, as the FMI 2.0 logger writes it.
extern "C" fn log_message(
    env: InstanceEnvironment,
    status: Status3,
    category: FmiString,
    message: FmiString,
) {
    use std::io::Write;
    let text = |p: FmiString| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: FMI 3.0 passes NUL-terminated strings valid during the callback.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let name = if env.is_null() {
        "?".to_string()
    } else {
        // SAFETY: the environment is the `Environment` boxed in the `Instance3`, which outlives
        // every call into the instance (fmi3FreeInstance included); the FMU only hands it back.
        unsafe { &*(env as *const Environment) }.name.clone()
    };
    let s = ["OK", "Warning", "Discard", "Error", "Fatal"]
        .get(usize::try_from(status).unwrap_or(usize::MAX))
        .copied()
        .unwrap_or("?");
    // No panic may leave a C callback: a failed write is ignored.
    let _ = writeln!(
        std::io::stderr(),
        "FMU {name} [{s}, {}]: {}",
        text(category),
        text(message)
    );
}

/// One instance of an FMI 3.0 co-simulation FMU, with the library it came from (kept loaded
/// while the instance lives; freed after `fmi3FreeInstance`).
pub(crate) struct Instance3 {
    f: Functions3,
    instance: Instance3Ptr,
    /// What the log callback is given back: lives as long as the instance.
    _environment: Box<Environment>,
    /// `fmi3ExitInitializationMode` succeeded: the instance is in step mode, where
    /// `fmi3Terminate` is due before `fmi3FreeInstance`.
    stepping: bool,
    /// The worst error status a call returned (fmi3Error, fmi3Fatal): after fmi3Error only
    /// fmi3FreeInstance may be called, after fmi3Fatal nothing (FMI 3.0 §2.2.3).
    failed: Option<Status3>,
    library: libloading::Library,
}

impl Instance3 {
    /// Loads the library, resolves the FMI 3.0 co-simulation functions and instantiates the FMU
    /// (`fmi3InstantiateCoSimulation(name, instantiation_token, resource_path, visible = false,
    /// loggingOn = false, eventModeUsed = false, earlyReturnAllowed = false, no required
    /// intermediate variables, environment, log callback, no intermediate update)`).
    /// `resource_path` is the native path of the unpacked `resources/` folder with a trailing
    /// `/`.
    pub(crate) fn new(
        library: &Path,
        name: &str,
        instantiation_token: &str,
        resource_path: &str,
    ) -> Result<Self, CallError> {
        // SAFETY: loading a library runs its initialisers: the FMU's code, which the user chose to
        // run (as any FMI importer does). The symbols are taken with the signatures of the FMI 3.0
        // standard's headers, which an FMI 3.0 co-simulation library must export.
        let lib = unsafe { libloading::Library::new(library) }
            .map_err(|e| CallError::Load(library.display().to_string(), e.to_string()))?;
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: see above: the symbol's type is its FMI 3.0 declaration; the function
                // pointer is copied out and used only while `lib` is loaded (held by Instance3).
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| CallError::Symbol($name, e.to_string()))?
            };
        }
        let f = Functions3 {
            instantiate: sym!("fmi3InstantiateCoSimulation"),
            free_instance: sym!("fmi3FreeInstance"),
            enter_initialization_mode: sym!("fmi3EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi3ExitInitializationMode"),
            terminate: sym!("fmi3Terminate"),
            set_float64: sym!("fmi3SetFloat64"),
            get_float64: sym!("fmi3GetFloat64"),
            do_step: sym!("fmi3DoStep"),
        };
        let c =
            |s: &str| CString::new(s).map_err(|_| CallError::Nul("fmi3InstantiateCoSimulation"));
        let (c_name, token, resources) = (c(name)?, c(instantiation_token)?, c(resource_path)?);
        let environment = Box::new(Environment {
            name: name.to_string(),
        });
        let env = std::ptr::from_ref::<Environment>(&*environment)
            .cast_mut()
            .cast::<c_void>();
        // SAFETY: every string is NUL-terminated and outlives the call (the FMU copies what it
        // keeps, FMI 3.0 §2.3.1); no intermediate variables (null, 0); the environment is boxed
        // and kept in the Instance3, so the pointer the FMU keeps stays valid until
        // fmi3FreeInstance (Drop); the log callback is a plain function.
        let instance = unsafe {
            (f.instantiate)(
                c_name.as_ptr(),
                token.as_ptr(),
                resources.as_ptr(),
                false,
                false,
                false,
                false,
                std::ptr::null(),
                0,
                env,
                Some(log_message),
                None,
            )
        };
        if instance.is_null() {
            return Err(CallError::Instantiate("fmi3InstantiateCoSimulation"));
        }
        Ok(Self {
            f,
            instance,
            _environment: environment,
            stepping: false,
            failed: None,
            library: lib,
        })
    }

    /// The status of `function`'s call: OK and Warning pass; Error and Fatal are remembered
    /// (they restrict what may be called after, [`Drop`]).
    fn status(&mut self, function: &'static str, s: Status3) -> Result<(), CallError> {
        if s == OK3 || s == WARNING3 {
            return Ok(());
        }
        if s == ERROR3 || s == FATAL3 {
            self.failed = Some(self.failed.map_or(s, |f| f.max(s)));
        }
        let name = usize::try_from(s)
            .ok()
            .and_then(|i| STATUS3_NAMES.get(i))
            .copied()
            .unwrap_or("an unknown status");
        Err(CallError::Status(function, name))
    }

    /// No call after an fmi3Error or fmi3Fatal (FMI 3.0: only fmi3FreeInstance, or nothing).
    fn live(&self, function: &'static str) -> Result<(), CallError> {
        match self.failed {
            None => Ok(()),
            Some(_) => Err(CallError::Failed(function)),
        }
    }

    /// `fmi3EnterInitializationMode(toleranceDefined = false, startTime, stopTimeDefined =
    /// false)`.
    pub(crate) fn enter_initialization_mode(&mut self, start_time_s: f64) -> Result<(), CallError> {
        self.live("fmi3EnterInitializationMode")?;
        // SAFETY: a live instance of this library; plain values.
        let s = unsafe {
            (self.f.enter_initialization_mode)(self.instance, false, 0.0, start_time_s, false, 0.0)
        };
        self.status("fmi3EnterInitializationMode", s)
    }

    pub(crate) fn exit_initialization_mode(&mut self) -> Result<(), CallError> {
        self.live("fmi3ExitInitializationMode")?;
        // SAFETY: a live instance of this library.
        let s = unsafe { (self.f.exit_initialization_mode)(self.instance) };
        self.status("fmi3ExitInitializationMode", s)?;
        self.stepping = true;
        Ok(())
    }

    pub(crate) fn set_float64(&mut self, vr: &[u32], v: &[f64]) -> Result<(), CallError> {
        assert_eq!(vr.len(), v.len(), "one value per value reference");
        self.live("fmi3SetFloat64")?;
        // SAFETY: both arrays hold `vr.len()` elements (scalar variables: one value each) and
        // live through the call.
        let s = unsafe {
            (self.f.set_float64)(self.instance, vr.as_ptr(), vr.len(), v.as_ptr(), v.len())
        };
        self.status("fmi3SetFloat64", s)
    }

    pub(crate) fn get_float64(&mut self, vr: &[u32], v: &mut [f64]) -> Result<(), CallError> {
        assert_eq!(vr.len(), v.len(), "one value per value reference");
        self.live("fmi3GetFloat64")?;
        // SAFETY: both arrays hold `vr.len()` elements (scalar variables: one value each); the
        // FMU writes `v` only.
        let s = unsafe {
            (self.f.get_float64)(
                self.instance,
                vr.as_ptr(),
                vr.len(),
                v.as_mut_ptr(),
                v.len(),
            )
        };
        self.status("fmi3GetFloat64", s)
    }

    /// Sets one scalar through `fmi3Set<T>` named `function`, resolved now. Private: each caller
    /// below names the function whose value type is `T` (the header's declaration).
    fn set_one<T>(&mut self, function: &'static str, vr: u32, v: T) -> Result<(), CallError> {
        self.live(function)?;
        let symbol = format!("{function}\0");
        // SAFETY: the symbol is the FMI 3.0 setter whose value type is `T` (the callers pair
        // them as fmi3FunctionTypes.h declares); the pointer is used only in this call, while
        // the library is loaded.
        let set: Set3<T> = *unsafe { self.library.get::<Set3<T>>(symbol.as_bytes()) }
            .map_err(|e| CallError::Symbol(function, e.to_string()))?;
        // SAFETY: a live instance; one value reference and one value, both live through the
        // call.
        let s = unsafe { set(self.instance, &vr, 1, &v, 1) };
        self.status(function, s)
    }

    pub(crate) fn set_float32(&mut self, vr: u32, v: f32) -> Result<(), CallError> {
        self.set_one::<f32>("fmi3SetFloat32", vr, v)
    }

    pub(crate) fn set_int(&mut self, vr: u32, v: Int3) -> Result<(), CallError> {
        match v {
            Int3::Int8(x) => self.set_one::<i8>("fmi3SetInt8", vr, x),
            Int3::UInt8(x) => self.set_one::<u8>("fmi3SetUInt8", vr, x),
            Int3::Int16(x) => self.set_one::<i16>("fmi3SetInt16", vr, x),
            Int3::UInt16(x) => self.set_one::<u16>("fmi3SetUInt16", vr, x),
            Int3::Int32(x) => self.set_one::<i32>("fmi3SetInt32", vr, x),
            Int3::UInt32(x) => self.set_one::<u32>("fmi3SetUInt32", vr, x),
            Int3::Int64(x) => self.set_one::<i64>("fmi3SetInt64", vr, x),
            Int3::UInt64(x) => self.set_one::<u64>("fmi3SetUInt64", vr, x),
        }
    }

    pub(crate) fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), CallError> {
        self.set_one::<Boolean3>("fmi3SetBoolean", vr, v)
    }

    pub(crate) fn set_string(&mut self, vr: u32, v: &str) -> Result<(), CallError> {
        let c = CString::new(v).map_err(|_| CallError::Nul("fmi3SetString"))?;
        // The FMU copies the string (FMI 3.0 §2.2.6.2): `c` outlives the call.
        self.set_one::<FmiString>("fmi3SetString", vr, c.as_ptr())
    }

    /// `fmi3DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true)`: an error status, a request
    /// to terminate the simulation, or an early return (not allowed at instantiation) fail.
    pub(crate) fn do_step(&mut self, t: f64, h: f64) -> Result<(), CallError> {
        self.live("fmi3DoStep")?;
        // `eventHandlingNeeded` is for an importer that enabled event mode (this one does not:
        // eventModeUsed = false); the step is complete without it.
        let (mut event, mut terminate, mut early, mut last) = (false, false, false, t);
        // SAFETY: a live instance of this library; the out-parameters are locals that live
        // through the call (fmi3Boolean is C bool: one byte, like Rust's bool).
        let s = unsafe {
            (self.f.do_step)(
                self.instance,
                t,
                h,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        self.status("fmi3DoStep", s)?;
        if terminate {
            return Err(CallError::Terminate);
        }
        if early {
            return Err(CallError::EarlyReturn(last));
        }
        Ok(())
    }
}

impl Drop for Instance3 {
    fn drop(&mut self) {
        // SAFETY: the instance is live and freed once, by the FMI 3.0 state machine: fmi3Terminate
        // only in step mode (its status ignored: nothing to do about it), neither it after an
        // fmi3Error, nothing at all after an fmi3Fatal (the instance is then corrupt: leaked).
        unsafe {
            if self.failed == Some(FATAL3) {
                return;
            }
            if self.stepping && self.failed.is_none() {
                let _ = (self.f.terminate)(self.instance);
            }
            (self.f.free_instance)(self.instance);
        }
    }
}
