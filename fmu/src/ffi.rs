//! The FMI 2.0 C functions (fmi2Functions.h). The only module with `unsafe`: raw pointers from
//! the importer are turned into Rust values here, every function body runs under
//! `catch_unwind` (a panic becomes `fmi2Fatal`, never an unwind across C), and everything else
//! is delegated to [`crate::Instance`] / [`damper_proc::fmi::Slave`].
// The FMI entry points are the shared library's C ABI (exported by `#[no_mangle]`, whatever
// the module path): they stay `pub`, as the C declarations they implement.
#![allow(unreachable_pub)]

use crate::{Instance, load_config};
use std::ffi::{CStr, CString, c_char, c_double, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

type Fmi2Status = c_int;
const OK: Fmi2Status = 0;
const ERROR: Fmi2Status = 3;
const FATAL: Fmi2Status = 4;
const CO_SIMULATION: c_int = 1;

type Fmi2Component = *mut c_void;
type Fmi2ComponentEnvironment = *mut c_void;
type Fmi2ValueReference = c_uint;
type Fmi2Boolean = c_int;
type Fmi2String = *const c_char;

/// `fmi2CallbackLogger` (variadic: a printf format follows).
type Logger = Option<
    unsafe extern "C" fn(
        Fmi2ComponentEnvironment,
        Fmi2String,
        Fmi2Status,
        Fmi2String,
        Fmi2String,
        ...
    ),
>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct Fmi2CallbackFunctions {
    logger: Logger,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>,
    component_environment: Fmi2ComponentEnvironment,
}

/// What an `fmi2Component` points to.
struct Component {
    instance: Instance,
    callbacks: Fmi2CallbackFunctions,
    name: CString,
    /// The last string handed out by `fmi2GetString` (valid until the next call, as FMI allows).
    strings: Vec<CString>,
}

static TYPES_PLATFORM: &CStr = c"default";
static VERSION: &CStr = c"2.0";

fn log(callbacks: &Fmi2CallbackFunctions, name: &CStr, status: Fmi2Status, message: &str) {
    if let Some(logger) = callbacks.logger {
        let msg = CString::new(message.replace('\0', " ")).unwrap_or_default();
        let category = if status >= ERROR {
            c"logStatusError"
        } else {
            c"logAll"
        };
        // SAFETY: the logger is the importer's function with the fmi2CallbackLogger signature;
        // every string is a valid NUL-terminated C string that lives through the call, and the
        // message is passed as the argument of a constant "%s" format, never as the format.
        unsafe {
            logger(
                callbacks.component_environment,
                name.as_ptr(),
                status,
                category.as_ptr(),
                c"%s".as_ptr(),
                msg.as_ptr(),
            )
        };
    }
}

/// Runs `f` on the component behind `c`, turning a null component, an error (logged) and a
/// panic into FMI statuses.
fn with(
    c: Fmi2Component,
    what: &str,
    f: impl FnOnce(&mut Component) -> Result<Fmi2Status, String>,
) -> Fmi2Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null fmi2Component is a pointer this library returned from fmi2Instantiate
    // (Box::into_raw) and not yet passed to fmi2FreeInstance: the FMI contract. FMI forbids
    // concurrent calls on one instance, so the exclusive borrow is unique.
    let comp = unsafe { &mut *(c as *mut Component) };
    let r = catch_unwind(AssertUnwindSafe(|| f(comp)));
    match r {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => {
            log(&comp.callbacks, &comp.name, ERROR, &format!("{what}: {e}"));
            ERROR
        }
        Err(_) => {
            log(
                &comp.callbacks,
                &comp.name,
                FATAL,
                &format!("{what}: internal panic"),
            );
            FATAL
        }
    }
}

pub(crate) fn status<T>(r: Result<T, damper_proc::fmi::FmiError>) -> Result<Fmi2Status, String> {
    r.map(|_| OK).map_err(|e| e.to_string())
}

/// The slices of a get/set call.
///
/// SAFETY (for callers): `vr` and `values` point to `n` elements each (or `n` is 0), as FMI
/// requires of the importer.
pub(crate) unsafe fn slices<'a, T>(
    vr: *const Fmi2ValueReference,
    n: usize,
    values: *const T,
) -> Result<(&'a [Fmi2ValueReference], *const T), String> {
    if n == 0 {
        return Ok((&[], values));
    }
    if vr.is_null() || values.is_null() {
        return Err("null value-reference or value array".into());
    }
    // SAFETY: non-null and `n` elements long, by the caller's contract.
    Ok((unsafe { std::slice::from_raw_parts(vr, n) }, values))
}

/// FMI 2.0: a static string.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    VERSION.as_ptr()
}

/// `fmi2Instantiate`. Returns null on error (logged through the callbacks).
///
/// # Safety
/// The string arguments are null or NUL-terminated; `functions` is null or points to a valid
/// `fmi2CallbackFunctions` (FMI 2.0).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    // SAFETY: non-null, and FMI requires it to point to a valid struct; copied, so the importer
    // may free it after the call.
    let callbacks = unsafe { *functions };
    // SAFETY: null or NUL-terminated, as FMI requires of strings.
    let cstr = |p: Fmi2String| {
        if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let name_s = cstr(instance_name);
    let name = CString::new(name_s.clone()).unwrap_or_default();
    let r = catch_unwind(AssertUnwindSafe(|| {
        if fmu_type != CO_SIMULATION {
            return Err("this FMU supports co-simulation only (fmi2CoSimulation)".to_string());
        }
        let config = load_config(&cstr(fmu_resource_location), &cstr(fmu_guid))?;
        Ok(Instance::new(&config, &name_s, logging_on != 0))
    }));
    match r {
        Ok(Ok(instance)) => Box::into_raw(Box::new(Component {
            instance,
            callbacks,
            name,
            strings: Vec::new(),
        })) as Fmi2Component,
        Ok(Err(e)) => {
            log(&callbacks, &name, ERROR, &format!("fmi2Instantiate: {e}"));
            std::ptr::null_mut()
        }
        Err(_) => {
            log(&callbacks, &name, FATAL, "fmi2Instantiate: internal panic");
            std::ptr::null_mut()
        }
    }
}

/// # Safety
/// `c` is null or a component from `fmi2Instantiate`, not used after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if !c.is_null() {
        // SAFETY: from Box::into_raw in fmi2Instantiate; FMI forbids any use after this call.
        drop(unsafe { Box::from_raw(c as *mut Component) });
    }
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    _n: usize,
    _categories: *const Fmi2String,
) -> Fmi2Status {
    with(c, "fmi2SetDebugLogging", |comp| {
        comp.instance.logging_on = logging_on != 0;
        Ok(OK)
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tol_defined: Fmi2Boolean,
    _tol: c_double,
    start_time: c_double,
    _stop_defined: Fmi2Boolean,
    _stop: c_double,
) -> Fmi2Status {
    with(c, "fmi2SetupExperiment", |comp| {
        comp.instance.time_s = start_time;
        status(comp.instance.slave.setup_experiment(start_time))
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2EnterInitializationMode", |comp| {
        status(comp.instance.slave.enter_initialization())
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2ExitInitializationMode", |comp| {
        status(comp.instance.slave.exit_initialization())
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2Terminate", |comp| {
        comp.instance.slave.terminate();
        Ok(OK)
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    with(c, "fmi2Reset", |comp| {
        comp.instance.slave.reset();
        comp.instance.time_s = 0.0;
        Ok(OK)
    })
}

macro_rules! get_set {
    ($get:ident, $set:ident, $cty:ty, $getter:ident, $setter:ident, $to_c:expr, $from_c:expr) => {
        /// # Safety
        /// `c` is a component from `fmi2Instantiate`; `vr` and `value` hold `n` elements.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: Fmi2Component,
            vr: *const Fmi2ValueReference,
            n: usize,
            value: *mut $cty,
        ) -> Fmi2Status {
            with(c, stringify!($get), |comp| {
                // SAFETY: `n` elements each, by the FMI contract.
                let (vrs, out) = unsafe { slices(vr, n, value as *const $cty) }?;
                for (i, &r) in vrs.iter().enumerate() {
                    let v = comp.instance.slave.$getter(r).map_err(|e| e.to_string())?;
                    let conv: fn(_) -> $cty = $to_c;
                    let cv = conv(v);
                    // SAFETY: `out` holds `n` writable elements (FMI contract), i < n.
                    unsafe { *(out as *mut $cty).add(i) = cv };
                }
                Ok(OK)
            })
        }

        /// # Safety
        /// `c` is a component from `fmi2Instantiate`; `vr` and `value` hold `n` elements.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: Fmi2Component,
            vr: *const Fmi2ValueReference,
            n: usize,
            value: *const $cty,
        ) -> Fmi2Status {
            with(c, stringify!($set), |comp| {
                // SAFETY: `n` elements each, by the FMI contract.
                let (vrs, vals) = unsafe { slices(vr, n, value) }?;
                for (i, &r) in vrs.iter().enumerate() {
                    // SAFETY: `vals` holds `n` readable elements, i < n.
                    let cv = unsafe { *vals.add(i) };
                    let conv: fn($cty) -> Result<_, String> = $from_c;
                    comp.instance
                        .slave
                        .$setter(r, conv(cv)?)
                        .map_err(|e| e.to_string())?;
                }
                Ok(OK)
            })
        }
    };
}

get_set!(
    fmi2GetReal,
    fmi2SetReal,
    c_double,
    get_real,
    set_real,
    |v| v,
    Ok
);
get_set!(
    fmi2GetInteger,
    fmi2SetInteger,
    c_int,
    get_integer,
    set_integer,
    |v| v,
    Ok
);
get_set!(
    fmi2GetBoolean,
    fmi2SetBoolean,
    Fmi2Boolean,
    get_boolean,
    set_boolean,
    |v: bool| v as Fmi2Boolean,
    |v| Ok(v != 0)
);

/// # Safety
/// `c` is a component from `fmi2Instantiate`; `vr` and `value` hold `n` elements. The strings
/// returned are valid until the next `fmi2GetString` call on this instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    with(c, "fmi2GetString", |comp| {
        // SAFETY: `n` elements each, by the FMI contract.
        let (vrs, out) = unsafe { slices(vr, n, value as *const Fmi2String) }?;
        comp.strings.clear();
        for &r in vrs {
            let s = comp
                .instance
                .slave
                .get_string(r)
                .map_err(|e| e.to_string())?;
            comp.strings.push(CString::new(s).unwrap_or_default());
        }
        for (i, s) in comp.strings.iter().enumerate() {
            // SAFETY: `out` holds `n` writable elements, i < n.
            unsafe { *(out as *mut Fmi2String).add(i) = s.as_ptr() };
        }
        Ok(OK)
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`; `vr` and `value` hold `n` elements, each string
/// null or NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    with(c, "fmi2SetString", |comp| {
        // SAFETY: `n` elements each, by the FMI contract.
        let (vrs, vals) = unsafe { slices(vr, n, value) }?;
        for (i, &r) in vrs.iter().enumerate() {
            // SAFETY: `vals` holds `n` elements, i < n.
            let p = unsafe { *vals.add(i) };
            if p.is_null() {
                return Err(format!("null string for value reference {r}"));
            }
            // SAFETY: non-null and NUL-terminated (FMI contract).
            let s = unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned();
            comp.instance
                .slave
                .set_string(r, &s)
                .map_err(|e| e.to_string())?;
        }
        Ok(OK)
    })
}

/// # Safety
/// `c` is a component from `fmi2Instantiate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_time: c_double,
    step: c_double,
    _no_set_prior: Fmi2Boolean,
) -> Fmi2Status {
    with(c, "fmi2DoStep", |comp| {
        if comp.instance.abort_at_s.is_some_and(|t| current_time >= t) {
            eprintln!(
                "yawdamp FMU `{}`: {} set, aborting at t = {current_time} s (test hook)",
                comp.instance.name,
                crate::ABORT_AT_ENV
            );
            std::process::abort();
        }
        if comp.instance.logging_on {
            log(
                &comp.callbacks,
                &comp.name,
                OK,
                &format!("fmi2DoStep({current_time}, {step})"),
            );
        }
        let r = comp.instance.slave.do_step(current_time, step);
        comp.instance.time_s = current_time + step;
        status(r)
    })
}

macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        /// Not supported by this FMU (capability flag false in the model description): fmi2Error.
        ///
        /// # Safety
        /// `c` is a component from `fmi2Instantiate`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: Fmi2Component, $(_: $ty),*) -> Fmi2Status {
            with(c, stringify!($name), |_| Err("not supported by this FMU".into()))
        }
    )*};
}

unsupported! {
    fmi2GetFMUstate(s: *mut *mut c_void);
    fmi2SetFMUstate(s: *mut c_void);
    fmi2FreeFMUstate(s: *mut *mut c_void);
    fmi2SerializedFMUstateSize(s: *mut c_void, size: *mut usize);
    fmi2SerializeFMUstate(s: *mut c_void, bytes: *mut c_char, size: usize);
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, s: *mut *mut c_void);
    fmi2GetDirectionalDerivative(a: *const Fmi2ValueReference, na: usize, b: *const Fmi2ValueReference, nb: usize, dv: *const c_double, df: *mut c_double);
    fmi2SetRealInputDerivatives(vr: *const Fmi2ValueReference, n: usize, order: *const c_int, value: *const c_double);
    fmi2GetRealOutputDerivatives(vr: *const Fmi2ValueReference, n: usize, order: *const c_int, value: *mut c_double);
    fmi2CancelStep();
    fmi2GetStatus(kind: c_int, value: *mut Fmi2Status);
    fmi2GetRealStatus(kind: c_int, value: *mut c_double);
    fmi2GetIntegerStatus(kind: c_int, value: *mut c_int);
    fmi2GetBooleanStatus(kind: c_int, value: *mut Fmi2Boolean);
    fmi2GetStringStatus(kind: c_int, value: *mut Fmi2String);
}
