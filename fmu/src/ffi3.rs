//! The FMI 3.0 co-simulation C functions (fmi3Functions.h), beside the FMI 2.0 ones of
//! [`crate::ffi`] in the same library. As there: raw pointers from the importer become Rust
//! values here, every function body runs under `catch_unwind` (a panic becomes `fmi3Fatal`), and
//! the model is [`damper_proc::fmi::Slave`], the same state machine as FMI 2.0's. What FMI 3.0
//! changes for this FMU: the resources are a native path (not a URI), the log callback is not
//! variadic, a get or set names the number of values (no arrays here: it must equal the number
//! of value references), `fmi3EnterInitializationMode` carries the start time, `fmi3DoStep`
//! reports through four out-parameters, and the independent variable `time`
//! ([`damper_proc::fmi::TIME_VR`]) can be read. Functions of the interfaces and capabilities this
//! FMU does not declare (model exchange, scheduled execution, event mode, clocks, FMU states,
//! derivatives) return `fmi3Error` with a log message; the instantiation functions of model
//! exchange and scheduled execution return null.
// The FMI entry points are the shared library's C ABI (exported by `#[no_mangle]`, whatever
// the module path): they stay `pub`, as the C declarations they implement.
#![allow(unreachable_pub)]

use crate::ffi::{slices, status};
use crate::{Instance, load_config_in};
use damper_proc::fmi::TIME_VR;
use std::ffi::{CStr, CString, c_char, c_double, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `fmi3Status` (a C enum: `int`).
type Fmi3Status = c_int;
const OK: Fmi3Status = 0;
const ERROR: Fmi3Status = 3;
const FATAL: Fmi3Status = 4;

type Fmi3Instance = *mut c_void;
type Fmi3InstanceEnvironment = *mut c_void;
type Fmi3ValueReference = u32;
/// `fmi3Boolean` is C's `bool`, which Rust's `bool` is ABI-compatible with.
type Fmi3Boolean = bool;
type Fmi3String = *const c_char;

/// `fmi3LogMessageCallback` (not variadic in FMI 3.0).
type LogMessage =
    Option<unsafe extern "C" fn(Fmi3InstanceEnvironment, Fmi3Status, Fmi3String, Fmi3String)>;

/// What an `fmi3Instance` points to.
struct Component {
    instance: Instance,
    log_message: LogMessage,
    environment: Fmi3InstanceEnvironment,
    /// The strings handed out by the last `fmi3GetString` (valid until the next call).
    strings: Vec<CString>,
}

static VERSION: &CStr = c"3.0";

fn log(log_message: LogMessage, env: Fmi3InstanceEnvironment, status: Fmi3Status, message: &str) {
    if let Some(f) = log_message {
        let msg = CString::new(message.replace('\0', " ")).unwrap_or_default();
        let category = if status >= ERROR {
            c"logStatusError"
        } else {
            c"logAll"
        };
        // SAFETY: the callback is the importer's fmi3LogMessageCallback; both strings are valid
        // NUL-terminated C strings that live through the call.
        unsafe { f(env, status, category.as_ptr(), msg.as_ptr()) };
    }
}

/// Runs `f` on the component behind `c`, turning a null instance, an error (logged) and a panic
/// into FMI statuses.
fn with(
    c: Fmi3Instance,
    what: &str,
    f: impl FnOnce(&mut Component) -> Result<Fmi3Status, String>,
) -> Fmi3Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null fmi3Instance is a pointer this library returned from
    // fmi3InstantiateCoSimulation (Box::into_raw) and not yet passed to fmi3FreeInstance: the FMI
    // contract. FMI forbids concurrent calls on one instance, so the exclusive borrow is unique.
    let comp = unsafe { &mut *(c as *mut Component) };
    match catch_unwind(AssertUnwindSafe(|| f(comp))) {
        Ok(Ok(s)) => s,
        Ok(Err(e)) => {
            log(
                comp.log_message,
                comp.environment,
                ERROR,
                &format!("{what}: {e}"),
            );
            ERROR
        }
        Err(_) => {
            log(
                comp.log_message,
                comp.environment,
                FATAL,
                &format!("{what}: internal panic"),
            );
            FATAL
        }
    }
}

/// The number of values of a get or set: one per value reference (this FMU has no arrays).
fn scalar_count(n_vr: usize, n_values: usize) -> Result<(), String> {
    if n_values == n_vr {
        Ok(())
    } else {
        Err(format!(
            "nValues {n_values} differs from nValueReferences {n_vr} (this FMU has no array variables)"
        ))
    }
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr()
}

/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: Fmi3Instance,
    logging_on: Fmi3Boolean,
    _n_categories: usize,
    _categories: *const Fmi3String,
) -> Fmi3Status {
    with(c, "fmi3SetDebugLogging", |comp| {
        comp.instance.logging_on = logging_on;
        Ok(OK)
    })
}

/// `fmi3InstantiateCoSimulation`. Returns null on error (logged through `log_message`).
///
/// # Safety
/// The string arguments are null or NUL-terminated; `log_message` is null or the importer's
/// callback (FMI 3.0).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: Fmi3String,
    instantiation_token: Fmi3String,
    resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    logging_on: Fmi3Boolean,
    event_mode_used: Fmi3Boolean,
    _early_return_allowed: Fmi3Boolean,
    _required_intermediate_variables: *const Fmi3ValueReference,
    _n_required_intermediate_variables: usize,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: LogMessage,
    _intermediate_update: *const c_void,
) -> Fmi3Instance {
    // SAFETY: null or NUL-terminated, as FMI requires of strings.
    let cstr = |p: Fmi3String| {
        if p.is_null() {
            String::new()
        } else {
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let name = cstr(instance_name);
    let r = catch_unwind(AssertUnwindSafe(|| {
        if event_mode_used {
            return Err("this FMU has no event mode (hasEventMode=\"false\")".to_string());
        }
        if resource_path.is_null() {
            return Err("no resourcePath: the FMU's resources hold its configuration".into());
        }
        let dir = std::path::PathBuf::from(cstr(resource_path));
        let config = load_config_in(&dir, &cstr(instantiation_token))?;
        Ok(Instance::new(&config, &name, logging_on))
    }));
    match r {
        Ok(Ok(instance)) => Box::into_raw(Box::new(Component {
            instance,
            log_message,
            environment: instance_environment,
            strings: Vec::new(),
        })) as Fmi3Instance,
        Ok(Err(e)) => {
            log(
                log_message,
                instance_environment,
                ERROR,
                &format!("fmi3InstantiateCoSimulation `{name}`: {e}"),
            );
            std::ptr::null_mut()
        }
        Err(_) => {
            log(
                log_message,
                instance_environment,
                FATAL,
                "fmi3InstantiateCoSimulation: internal panic",
            );
            std::ptr::null_mut()
        }
    }
}

/// Not an interface of this FMU (co-simulation only): logs and returns null.
///
/// # Safety
/// `log_message` is null or the importer's callback.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: LogMessage,
) -> Fmi3Instance {
    log(
        log_message,
        instance_environment,
        ERROR,
        "fmi3InstantiateModelExchange: this FMU supports co-simulation only",
    );
    std::ptr::null_mut()
}

/// Not an interface of this FMU (co-simulation only): logs and returns null.
///
/// # Safety
/// `log_message` is null or the importer's callback.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instance_name: Fmi3String,
    _instantiation_token: Fmi3String,
    _resource_path: Fmi3String,
    _visible: Fmi3Boolean,
    _logging_on: Fmi3Boolean,
    instance_environment: Fmi3InstanceEnvironment,
    log_message: LogMessage,
    _clock_update: *const c_void,
    _lock_preemption: *const c_void,
    _unlock_preemption: *const c_void,
) -> Fmi3Instance {
    log(
        log_message,
        instance_environment,
        ERROR,
        "fmi3InstantiateScheduledExecution: this FMU supports co-simulation only",
    );
    std::ptr::null_mut()
}

/// # Safety
/// `c` is null or an instance from `fmi3InstantiateCoSimulation`, not used after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(c: Fmi3Instance) {
    if !c.is_null() {
        // SAFETY: from Box::into_raw in fmi3InstantiateCoSimulation; FMI forbids any use after.
        drop(unsafe { Box::from_raw(c as *mut Component) });
    }
}

/// `fmi3EnterInitializationMode`: FMI 2.0's `fmi2SetupExperiment` and
/// `fmi2EnterInitializationMode` in one (the start time; tolerance and stop time unused).
///
/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: Fmi3Instance,
    _tolerance_defined: Fmi3Boolean,
    _tolerance: c_double,
    start_time: c_double,
    _stop_time_defined: Fmi3Boolean,
    _stop_time: c_double,
) -> Fmi3Status {
    with(c, "fmi3EnterInitializationMode", |comp| {
        comp.instance.time_s = start_time;
        status(comp.instance.slave.setup_experiment(start_time))?;
        status(comp.instance.slave.enter_initialization())
    })
}

/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Fmi3Instance) -> Fmi3Status {
    with(c, "fmi3ExitInitializationMode", |comp| {
        status(comp.instance.slave.exit_initialization())
    })
}

/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(c: Fmi3Instance) -> Fmi3Status {
    with(c, "fmi3Terminate", |comp| {
        comp.instance.slave.terminate();
        Ok(OK)
    })
}

/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(c: Fmi3Instance) -> Fmi3Status {
    with(c, "fmi3Reset", |comp| {
        comp.instance.slave.reset();
        comp.instance.time_s = 0.0;
        Ok(OK)
    })
}

/// A get of one type: `|instance, value reference| value` gives each value.
macro_rules! get3 {
    ($get:ident, $cty:ty, |$inst:ident, $r:ident| $value:expr) => {
        /// # Safety
        /// `c` is an instance from `fmi3InstantiateCoSimulation`; `vr` holds `n_vr` elements
        /// and `values` `n_values`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: Fmi3Instance,
            vr: *const Fmi3ValueReference,
            n_vr: usize,
            values: *mut $cty,
            n_values: usize,
        ) -> Fmi3Status {
            with(c, stringify!($get), |comp| {
                scalar_count(n_vr, n_values)?;
                // SAFETY: `n_vr` elements each, by the FMI contract.
                let (vrs, out) = unsafe { slices(vr, n_vr, values as *const $cty) }?;
                for (i, &$r) in vrs.iter().enumerate() {
                    let $inst = &comp.instance;
                    let v: $cty = $value.map_err(|e| e.to_string())?;
                    // SAFETY: `out` holds `n_vr` writable elements, i < n_vr.
                    unsafe { *(out as *mut $cty).add(i) = v };
                }
                Ok(OK)
            })
        }
    };
}

/// A set of one type: the inputs (Float64) and the parameters (before initialisation ends).
macro_rules! set3 {
    ($set:ident, $cty:ty, $setter:ident) => {
        /// # Safety
        /// `c` is an instance from `fmi3InstantiateCoSimulation`; `vr` holds `n_vr` elements
        /// and `values` `n_values`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: Fmi3Instance,
            vr: *const Fmi3ValueReference,
            n_vr: usize,
            values: *const $cty,
            n_values: usize,
        ) -> Fmi3Status {
            with(c, stringify!($set), |comp| {
                scalar_count(n_vr, n_values)?;
                // SAFETY: `n_vr` elements each, by the FMI contract.
                let (vrs, vals) = unsafe { slices(vr, n_vr, values) }?;
                for (i, &r) in vrs.iter().enumerate() {
                    if r == TIME_VR {
                        return Err("`time` (the independent variable) cannot be set".into());
                    }
                    // SAFETY: `vals` holds `n_vr` readable elements, i < n_vr.
                    let v = unsafe { *vals.add(i) };
                    comp.instance
                        .slave
                        .$setter(r, v)
                        .map_err(|e| e.to_string())?;
                }
                Ok(OK)
            })
        }
    };
}

// `fmi3GetFloat64`: the inputs, outputs, Real parameters, and `time`.
get3!(fmi3GetFloat64, c_double, |inst, r| if r == TIME_VR {
    Ok(inst.time_s)
} else {
    inst.slave.get_real(r)
});
get3!(fmi3GetInt32, i32, |inst, r| inst.slave.get_integer(r));
get3!(fmi3GetBoolean, bool, |inst, r| inst.slave.get_boolean(r));
set3!(fmi3SetFloat64, c_double, set_real);
set3!(fmi3SetInt32, i32, set_integer);
set3!(fmi3SetBoolean, bool, set_boolean);

/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`; `vr` holds `n_vr` elements and
/// `values` `n_values`. The strings returned are valid until the next `fmi3GetString` call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetString(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n_vr: usize,
    values: *mut Fmi3String,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3GetString", |comp| {
        scalar_count(n_vr, n_values)?;
        // SAFETY: `n_vr` elements each, by the FMI contract.
        let (vrs, out) = unsafe { slices(vr, n_vr, values as *const Fmi3String) }?;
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
            // SAFETY: `out` holds `n_vr` writable elements, i < n_vr.
            unsafe { *(out as *mut Fmi3String).add(i) = s.as_ptr() };
        }
        Ok(OK)
    })
}

/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`; `vr` holds `n_vr` elements and
/// `values` `n_values`, each string null or NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetString(
    c: Fmi3Instance,
    vr: *const Fmi3ValueReference,
    n_vr: usize,
    values: *const Fmi3String,
    n_values: usize,
) -> Fmi3Status {
    with(c, "fmi3SetString", |comp| {
        scalar_count(n_vr, n_values)?;
        // SAFETY: `n_vr` elements each, by the FMI contract.
        let (vrs, vals) = unsafe { slices(vr, n_vr, values) }?;
        for (i, &r) in vrs.iter().enumerate() {
            // SAFETY: `vals` holds `n_vr` elements, i < n_vr.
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

/// `fmi3DoStep`: one step over `[t, t + h]` on the stroke extrapolated from the inputs at `t`
/// (as `fmi2DoStep`); never an event, an early return or a request to terminate.
///
/// # Safety
/// `c` is an instance from `fmi3InstantiateCoSimulation`; each out-pointer is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    c: Fmi3Instance,
    current_time: c_double,
    step: c_double,
    _no_set_prior: Fmi3Boolean,
    event_handling_needed: *mut Fmi3Boolean,
    terminate_simulation: *mut Fmi3Boolean,
    early_return: *mut Fmi3Boolean,
    last_successful_time: *mut c_double,
) -> Fmi3Status {
    with(c, "fmi3DoStep", |comp| {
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
                comp.log_message,
                comp.environment,
                OK,
                &format!("fmi3DoStep({current_time}, {step})"),
            );
        }
        let r = comp.instance.slave.do_step(current_time, step);
        let done = r.is_ok();
        if done {
            comp.instance.time_s = current_time + step;
        }
        // SAFETY: each pointer is null or points to a writable value (FMI contract).
        unsafe {
            for p in [event_handling_needed, terminate_simulation, early_return] {
                if !p.is_null() {
                    *p = false;
                }
            }
            if !last_successful_time.is_null() {
                *last_successful_time = if done {
                    current_time + step
                } else {
                    current_time
                };
            }
        }
        status(r)
    })
}

macro_rules! unsupported3 {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        /// Not supported by this FMU (its model description declares neither the interface nor
        /// the capability): logs and returns fmi3Error.
        ///
        /// # Safety
        /// `c` is an instance from `fmi3InstantiateCoSimulation`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: Fmi3Instance, $(_: $ty),*) -> Fmi3Status {
            with(c, stringify!($name), |_| Err("not supported by this FMU".into()))
        }
    )*};
}

/// A get or set of a variable type this FMU has none of: fine for no value references, an
/// error naming the type otherwise.
macro_rules! no_variables_of_type {
    ($($name:ident($values:ty);)*) => {$(
        /// This FMU has no variable of this type: fmi3OK for zero value references, fmi3Error
        /// otherwise.
        ///
        /// # Safety
        /// `c` is an instance from `fmi3InstantiateCoSimulation`.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            c: Fmi3Instance,
            _vr: *const Fmi3ValueReference,
            n_vr: usize,
            _values: $values,
            _n_values: usize,
        ) -> Fmi3Status {
            with(c, stringify!($name), |_| {
                if n_vr == 0 {
                    Ok(OK)
                } else {
                    Err("this FMU has no variable of this type".into())
                }
            })
        }
    )*};
}

no_variables_of_type! {
    fmi3GetFloat32(*mut f32);
    fmi3SetFloat32(*const f32);
    fmi3GetInt8(*mut i8);
    fmi3SetInt8(*const i8);
    fmi3GetUInt8(*mut u8);
    fmi3SetUInt8(*const u8);
    fmi3GetInt16(*mut i16);
    fmi3SetInt16(*const i16);
    fmi3GetUInt16(*mut u16);
    fmi3SetUInt16(*const u16);
    fmi3GetUInt32(*mut u32);
    fmi3SetUInt32(*const u32);
    fmi3GetInt64(*mut i64);
    fmi3SetInt64(*const i64);
    fmi3GetUInt64(*mut u64);
    fmi3SetUInt64(*const u64);
}

unsupported3! {
    fmi3EnterEventMode();
    fmi3GetBinary(vr: *const Fmi3ValueReference, n: usize, sizes: *mut usize, values: *mut *const u8, nv: usize);
    fmi3SetBinary(vr: *const Fmi3ValueReference, n: usize, sizes: *const usize, values: *const *const u8, nv: usize);
    fmi3GetClock(vr: *const Fmi3ValueReference, n: usize, values: *mut bool);
    fmi3SetClock(vr: *const Fmi3ValueReference, n: usize, values: *const bool);
    fmi3GetNumberOfVariableDependencies(vr: Fmi3ValueReference, n: *mut usize);
    fmi3GetVariableDependencies(vr: Fmi3ValueReference, ei: *mut usize, ind: *mut Fmi3ValueReference, eii: *mut usize, kinds: *mut c_int, n: usize);
    fmi3GetFMUState(s: *mut *mut c_void);
    fmi3SetFMUState(s: *mut c_void);
    fmi3FreeFMUState(s: *mut *mut c_void);
    fmi3SerializedFMUStateSize(s: *mut c_void, size: *mut usize);
    fmi3SerializeFMUState(s: *mut c_void, bytes: *mut u8, size: usize);
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, s: *mut *mut c_void);
    fmi3GetDirectionalDerivative(u: *const Fmi3ValueReference, nu: usize, k: *const Fmi3ValueReference, nk: usize, seed: *const c_double, ns: usize, sens: *mut c_double, nsens: usize);
    fmi3GetAdjointDerivative(u: *const Fmi3ValueReference, nu: usize, k: *const Fmi3ValueReference, nk: usize, seed: *const c_double, ns: usize, sens: *mut c_double, nsens: usize);
    fmi3EnterConfigurationMode();
    fmi3ExitConfigurationMode();
    fmi3GetIntervalDecimal(vr: *const Fmi3ValueReference, n: usize, intervals: *mut c_double, q: *mut c_int);
    fmi3GetIntervalFraction(vr: *const Fmi3ValueReference, n: usize, counters: *mut u64, res: *mut u64, q: *mut c_int);
    fmi3GetShiftDecimal(vr: *const Fmi3ValueReference, n: usize, shifts: *mut c_double);
    fmi3GetShiftFraction(vr: *const Fmi3ValueReference, n: usize, counters: *mut u64, res: *mut u64);
    fmi3SetIntervalDecimal(vr: *const Fmi3ValueReference, n: usize, intervals: *const c_double);
    fmi3SetIntervalFraction(vr: *const Fmi3ValueReference, n: usize, counters: *const u64, res: *const u64);
    fmi3SetShiftDecimal(vr: *const Fmi3ValueReference, n: usize, shifts: *const c_double);
    fmi3SetShiftFraction(vr: *const Fmi3ValueReference, n: usize, counters: *const u64, res: *const u64);
    fmi3EvaluateDiscreteStates();
    fmi3UpdateDiscreteStates(a: *mut bool, b: *mut bool, c2: *mut bool, d: *mut bool, e: *mut bool, t: *mut c_double);
    fmi3EnterContinuousTimeMode();
    fmi3CompletedIntegratorStep(no_set: bool, enter_event: *mut bool, terminate: *mut bool);
    fmi3SetTime(t: c_double);
    fmi3SetContinuousStates(x: *const c_double, n: usize);
    fmi3GetContinuousStateDerivatives(dx: *mut c_double, n: usize);
    fmi3GetEventIndicators(z: *mut c_double, n: usize);
    fmi3GetContinuousStates(x: *mut c_double, n: usize);
    fmi3GetNominalsOfContinuousStates(x: *mut c_double, n: usize);
    fmi3GetNumberOfEventIndicators(n: *mut usize);
    fmi3GetNumberOfContinuousStates(n: *mut usize);
    fmi3EnterStepMode();
    fmi3GetOutputDerivatives(vr: *const Fmi3ValueReference, n: usize, orders: *const i32, values: *mut c_double, nv: usize);
    fmi3ActivateModelPartition(clock: Fmi3ValueReference, t: c_double);
}
