//! The exported C functions: the FMI 2.0 Co-Simulation API (`fmi2Functions.h`) and
//! `drillcore_fmu_model_description` (the packager's). Each entry point checks its pointers,
//! runs inside `catch_unwind` (no panic crosses the C boundary: a panic is `fmi2Fatal` with a
//! logged message) and turns an error into `fmi2Error` with the message sent to the
//! importer's logger. A component pointer is used only if this library handed it out and has
//! not freed it (a registry of live instances), so a stale or foreign pointer is an error, not
//! a crash.

use std::collections::HashSet;
use std::ffi::{c_char, c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;
use std::sync::Mutex;

use drillcore::config::RunConfig;

use crate::abi::{
    Boolean, Byte, CallbackFunctions, Component, FmiString, FmuState, Integer, Real, Status,
    ValueReference, CO_SIMULATION, FALSE, LAST_SUCCESSFUL_TIME, TERMINATED, TRUE,
};
use crate::description::{guid, model_description};
use crate::instance::{Instance, Mode};

/// An instance with the importer's callbacks.
struct Slot {
    inst: Instance,
    callbacks: CallbackFunctions,
}

/// The addresses of the live instances.
static LIVE: Mutex<Option<HashSet<usize>>> = Mutex::new(None);

fn live(c: Component) -> bool {
    let guard = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    guard.as_ref().is_some_and(|s| s.contains(&(c as usize)))
}

fn register(c: Component, alive: bool) {
    let mut guard = LIVE.lock().unwrap_or_else(|e| e.into_inner());
    let set = guard.get_or_insert_with(HashSet::new);
    if alive {
        set.insert(c as usize);
    } else {
        set.remove(&(c as usize));
    }
}

/// Sends `message` to the importer's logger (errors always, other statuses only with logging
/// on). The message is passed as the printf format with its `%` doubled.
fn log_to(callbacks: &CallbackFunctions, instance: &str, status: Status, message: &str) {
    let Some(logger) = callbacks.logger else {
        return;
    };
    let clean = |s: &str| CString::new(s.replace('\0', " ")).expect("NULs replaced");
    let name = clean(instance);
    let category = clean(if status >= Status::Error {
        "logStatusError"
    } else {
        "logStatusWarning"
    });
    let text = clean(&message.replace('%', "%%"));
    // SAFETY: the importer's logger, called with NUL-terminated strings that outlive the call
    // and no variadic arguments (the format has no conversions left).
    unsafe {
        logger(
            callbacks.component_environment,
            name.as_ptr(),
            status as c_int,
            category.as_ptr(),
            text.as_ptr(),
        );
    }
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs `f` on the live instance `c`: its error is logged and is `fmi2Error` (the instance is
/// then failed); a panic is `fmi2Fatal`. A null or unknown `c` is `fmi2Error` (nothing to
/// log to).
fn with_instance(c: Component, f: impl FnOnce(&mut Instance) -> Result<(), String>) -> Status {
    if c.is_null() || !live(c) {
        return Status::Error;
    }
    // SAFETY: `c` was returned by fmi2Instantiate (Box<Slot>::into_raw) and is not freed (it
    // is in the registry); the importer calls one instance from one thread at a time (FMI 2.0,
    // section 2.1.6).
    let slot = unsafe { &mut *(c as *mut Slot) };
    let result = catch_unwind(AssertUnwindSafe(|| f(&mut slot.inst)));
    let (status, message) = match result {
        Ok(Ok(())) => return Status::Ok,
        Ok(Err(message)) => (Status::Error, message),
        Err(payload) => (
            Status::Fatal,
            format!("internal error (please report): {}", panic_text(&*payload)),
        ),
    };
    slot.inst.fail();
    log_to(&slot.callbacks, &slot.inst.name, status, &message);
    status
}

/// A panic-free string from a C string (`None` for null).
///
/// # Safety
/// `s` is null or a NUL-terminated string.
unsafe fn text(s: FmiString) -> Option<String> {
    // SAFETY: per the contract.
    (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
}

/// The slice of `n` elements at `p`, or an error naming `what` if `p` is null and `n > 0`.
///
/// # Safety
/// `p` is null or points to `n` valid elements.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is a null pointer with {n} elements"));
    }
    // SAFETY: per the contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The mutable slice of `n` elements at `p`, or an error if `p` is null and `n > 0`.
///
/// # Safety
/// `p` is null or points to `n` valid, writable elements.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is a null pointer with {n} elements"));
    }
    // SAFETY: per the contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// The directory of a `file:` URI (`file:///dir`, `file://localhost/dir`, `file:/dir`),
/// percent-decoded.
fn resource_dir(uri: &str) -> Result<PathBuf, String> {
    let path = uri
        .strip_prefix("file://localhost/")
        .map(|p| format!("/{p}"))
        .or_else(|| uri.strip_prefix("file://").map(str::to_string))
        .or_else(|| uri.strip_prefix("file:").map(str::to_string))
        .ok_or_else(|| format!("fmuResourceLocation {uri:?} is not a file: URI"))?;
    let decoded = percent_encoding::percent_decode_str(&path)
        .decode_utf8()
        .map_err(|e| format!("fmuResourceLocation {uri:?} is not UTF-8: {e}"))?;
    Ok(PathBuf::from(decoded.into_owned()))
}

/// The packaged configuration of `resources/config.toml`, checked against the GUID.
fn packaged_config(resources: &str, fmu_guid: &str) -> Result<RunConfig, String> {
    let file = resource_dir(resources)?.join(crate::CONFIG_RESOURCE);
    let toml = std::fs::read_to_string(&file).map_err(|e| {
        format!(
            "cannot read the packaged configuration {}: {e}",
            file.display()
        )
    })?;
    let expected = guid(&toml);
    if fmu_guid != expected {
        return Err(format!(
            "fmuGUID {fmu_guid} is not this FMU's {expected} (modelDescription.xml and \
             {} do not belong together, or the library is another build)",
            file.display()
        ));
    }
    RunConfig::from_toml_str(&toml).map_err(|e| format!("{}: {}", file.display(), e.message))
}

// ---------------------------------------------------------------------------------------------
// Inquiry, creation and destruction

/// `fmi2GetTypesPlatform`: `"default"`.
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> FmiString {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> FmiString {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: a Co-Simulation instance of the packaged configuration, or null (the
/// reason logged) for another FMU type, a wrong GUID or an unreadable configuration.
///
/// # Safety
/// The strings are null or NUL-terminated; `functions` is null or a valid
/// `fmi2CallbackFunctions`.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: FmiString,
    fmu_type: c_int,
    fmu_guid: FmiString,
    fmu_resource_location: FmiString,
    functions: *const CallbackFunctions,
    _visible: Boolean,
    logging_on: Boolean,
) -> Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    // SAFETY: non-null, and valid per the contract; copied (FMI 2.0 does not promise it stays).
    let callbacks = unsafe { *functions };
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: per the contract.
        let (name, guid, resources) = unsafe {
            (
                text(instance_name),
                text(fmu_guid),
                text(fmu_resource_location),
            )
        };
        let name = name.ok_or("fmi2Instantiate: instanceName is a null pointer")?;
        if fmu_type != CO_SIMULATION {
            return Err(format!(
                "fmi2Instantiate: fmuType {fmu_type} is not supported: this FMU is \
                 Co-Simulation only (fmi2CoSimulation = {CO_SIMULATION})"
            ));
        }
        let guid = guid.ok_or("fmi2Instantiate: fmuGUID is a null pointer")?;
        let resources =
            resources.ok_or("fmi2Instantiate: fmuResourceLocation is a null pointer")?;
        let base =
            packaged_config(&resources, &guid).map_err(|e| format!("fmi2Instantiate: {e}"))?;
        Ok(Instance::new(&name, base, logging_on != FALSE))
    }));
    let message = match result {
        Ok(Ok(inst)) => {
            let c = Box::into_raw(Box::new(Slot { inst, callbacks })) as Component;
            register(c, true);
            return c;
        }
        Ok(Err(message)) => message,
        Err(payload) => format!("internal error (please report): {}", panic_text(&*payload)),
    };
    // SAFETY: per the contract.
    let name = unsafe { text(instance_name) }.unwrap_or_default();
    log_to(&callbacks, &name, Status::Error, &message);
    std::ptr::null_mut()
}

/// `fmi2FreeInstance` (a null or unknown pointer is ignored).
///
/// # Safety
/// `c` is null or any pointer (only one handed out by `fmi2Instantiate` is freed).
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if c.is_null() || !live(c) {
        return;
    }
    register(c, false);
    // SAFETY: `c` was live: made by Box::into_raw in fmi2Instantiate and now unregistered, so
    // it is dropped exactly once.
    let slot = unsafe { Box::from_raw(c as *mut Slot) };
    let _ = catch_unwind(AssertUnwindSafe(|| drop(slot)));
}

/// `fmi2SetDebugLogging` (the categories are not distinguished).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: Boolean,
    _n_categories: usize,
    _categories: *const FmiString,
) -> Status {
    with_instance(c, |inst| {
        inst.logging_on = logging_on != FALSE;
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Initialisation, termination, reset

/// `fmi2SetupExperiment` (the stop time, when defined, ends the run).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    _tolerance_defined: Boolean,
    _tolerance: Real,
    start_time: Real,
    stop_time_defined: Boolean,
    stop_time: Real,
) -> Status {
    with_instance(c, |inst| {
        let stop = (stop_time_defined != FALSE).then_some(stop_time);
        inst.setup_experiment(start_time, stop)
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> Status {
    with_instance(c, Instance::enter_initialization)
}

/// `fmi2ExitInitializationMode`: the parameters are checked here.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> Status {
    with_instance(c, Instance::exit_initialization)
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> Status {
    with_instance(c, Instance::terminate)
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> Status {
    with_instance(c, |inst| {
        inst.reset();
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
// Getting and setting values

/// Applies `each` to the value references and values of a get/set call.
fn each_value<T>(
    vr: &[ValueReference],
    values: &mut [T],
    mut each: impl FnMut(u32, &mut T) -> Result<(), String>,
) -> Result<(), String> {
    vr.iter().zip(values).try_for_each(|(&r, v)| each(r, v))
}

macro_rules! getter {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $get:ident, $conv:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` is any pointer; `vr` and `value` are null or point to `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: Component,
            vr: *const ValueReference,
            nvr: usize,
            value: *mut $ty,
        ) -> Status {
            with_instance(c, |inst| {
                // SAFETY: per the contract.
                let vr = unsafe { slice(vr, nvr, concat!(stringify!($name), ": vr")) }?;
                // SAFETY: per the contract.
                let out = unsafe { slice_mut(value, nvr, concat!(stringify!($name), ": value")) }?;
                each_value(vr, out, |r, slot| {
                    *slot = $conv(inst.$get(r)?);
                    Ok(())
                })
            })
        }
    };
}

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident, $ty:ty, $set:ident, $conv:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` is any pointer; `vr` and `value` are null or point to `nvr` elements.
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: Component,
            vr: *const ValueReference,
            nvr: usize,
            value: *const $ty,
        ) -> Status {
            with_instance(c, |inst| {
                // SAFETY: per the contract.
                let vr = unsafe { slice(vr, nvr, concat!(stringify!($name), ": vr")) }?;
                // SAFETY: per the contract.
                let values = unsafe { slice(value, nvr, concat!(stringify!($name), ": value")) }?;
                vr.iter().zip(values).try_for_each(|(&r, &x)| inst.$set(r, $conv(x)))
            })
        }
    };
}

getter!(
    /// `fmi2GetReal`: parameters, the input and the outputs at the current time.
    fmi2GetReal, Real, get_real, |x: f64| x
);
getter!(
    /// `fmi2GetInteger`: integer parameters and the event counters.
    fmi2GetInteger, Integer, get_integer, |n: i32| n
);
getter!(
    /// `fmi2GetBoolean`: boolean parameters.
    fmi2GetBoolean, Boolean, get_boolean, |b: bool| if b { TRUE } else { FALSE }
);
setter!(
    /// `fmi2SetReal`: real parameters (checked at `fmi2ExitInitializationMode`) and `v_c`.
    fmi2SetReal, Real, set_real, |x: f64| x
);
setter!(
    /// `fmi2SetInteger`: integer parameters.
    fmi2SetInteger, Integer, set_integer, |n: i32| n
);
setter!(
    /// `fmi2SetBoolean`: boolean parameters (any non-zero is true).
    fmi2SetBoolean, Boolean, set_boolean, |b: Boolean| b != FALSE
);

/// `fmi2GetString`: the FMU has no string variables.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    _vr: *const ValueReference,
    nvr: usize,
    _value: *mut FmiString,
) -> Status {
    with_instance(c, |_| no_strings("fmi2GetString", nvr))
}

/// `fmi2SetString`: the FMU has no string variables.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    _vr: *const ValueReference,
    nvr: usize,
    _value: *const FmiString,
) -> Status {
    with_instance(c, |_| no_strings("fmi2SetString", nvr))
}

fn no_strings(function: &str, nvr: usize) -> Result<(), String> {
    if nvr == 0 {
        return Ok(());
    }
    Err(format!("{function}: this FMU has no String variables"))
}

// ---------------------------------------------------------------------------------------------
// Capabilities this FMU does not declare (modelDescription.xml): an error with the reason.

fn unsupported(function: &str, capability: &str) -> Result<(), String> {
    Err(format!(
        "{function} is not supported: {capability} is false in modelDescription.xml"
    ))
}

/// `fmi2GetFMUstate`: not supported (`canGetAndSetFMUstate="false"`).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, _state: *mut FmuState) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2GetFMUstate", "canGetAndSetFMUstate")
    })
}

/// `fmi2SetFMUstate`: not supported.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, _state: FmuState) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2SetFMUstate", "canGetAndSetFMUstate")
    })
}

/// `fmi2FreeFMUstate`: not supported.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, _state: *mut FmuState) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2FreeFMUstate", "canGetAndSetFMUstate")
    })
}

/// `fmi2SerializedFMUstateSize`: not supported.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    _state: FmuState,
    _size: *mut usize,
) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2SerializedFMUstateSize", "canSerializeFMUstate")
    })
}

/// `fmi2SerializeFMUstate`: not supported.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    _state: FmuState,
    _bytes: *mut Byte,
    _size: usize,
) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2SerializeFMUstate", "canSerializeFMUstate")
    })
}

/// `fmi2DeSerializeFMUstate`: not supported.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    _bytes: *const Byte,
    _size: usize,
    _state: *mut FmuState,
) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2DeSerializeFMUstate", "canSerializeFMUstate")
    })
}

/// `fmi2GetDirectionalDerivative`: not supported.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _unknown: *const ValueReference,
    _n_unknown: usize,
    _known: *const ValueReference,
    _n_known: usize,
    _dv_known: *const Real,
    _dv_unknown: *mut Real,
) -> Status {
    with_instance(c, |_| {
        unsupported(
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative",
        )
    })
}

/// `fmi2SetRealInputDerivatives`: not supported (`canInterpolateInputs="false"`).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const Integer,
    _value: *const Real,
) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2SetRealInputDerivatives", "canInterpolateInputs")
    })
}

/// `fmi2GetRealOutputDerivatives`: not supported (`maxOutputDerivativeOrder="0"`).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const ValueReference,
    _nvr: usize,
    _order: *const Integer,
    _value: *mut Real,
) -> Status {
    with_instance(c, |_| {
        Err("fmi2GetRealOutputDerivatives is not supported: maxOutputDerivativeOrder is 0".into())
    })
}

// ---------------------------------------------------------------------------------------------
// Simulating the slave

/// `fmi2DoStep`: holds `v_c` and advances the plant from `current_communication_point` by
/// `communication_step_size`, its events and jumps inside the step.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Component,
    current_communication_point: Real,
    communication_step_size: Real,
    _no_set_fmu_state_prior_to_current_point: Boolean,
) -> Status {
    with_instance(c, |inst| {
        inst.do_step(current_communication_point, communication_step_size)
    })
}

/// `fmi2CancelStep`: not supported (`fmi2DoStep` is synchronous).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> Status {
    with_instance(c, |_| {
        unsupported("fmi2CancelStep", "canRunAsynchronuously")
    })
}

/// `fmi2GetStatus`: not available (`fmi2DoStep` never returns `fmi2Pending`).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, _kind: c_int, _value: *mut Status) -> Status {
    with_instance(c, |_| {
        Err("fmi2GetStatus: no status kind of it applies (fmi2DoStep is synchronous)".into())
    })
}

/// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`: the time the plant has reached.
///
/// # Safety
/// `c` is any pointer; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut Real) -> Status {
    with_instance(c, |inst| {
        if kind != LAST_SUCCESSFUL_TIME {
            return Err(format!(
                "fmi2GetRealStatus: status kind {kind} has no real value"
            ));
        }
        // SAFETY: per the contract.
        let out = unsafe { slice_mut(value, 1, "fmi2GetRealStatus: value") }?;
        out[0] = inst.last_successful_time()?;
        Ok(())
    })
}

/// `fmi2GetIntegerStatus`: no integer status kind exists in FMI 2.0.
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    kind: c_int,
    _value: *mut Integer,
) -> Status {
    with_instance(c, |_| {
        Err(format!(
            "fmi2GetIntegerStatus: status kind {kind} has no integer value"
        ))
    })
}

/// `fmi2GetBooleanStatus(fmi2Terminated)`: false (the plant never asks to stop).
///
/// # Safety
/// `c` is any pointer; `value` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    kind: c_int,
    value: *mut Boolean,
) -> Status {
    with_instance(c, |inst| {
        if kind != TERMINATED {
            return Err(format!(
                "fmi2GetBooleanStatus: status kind {kind} has no boolean value"
            ));
        }
        // SAFETY: per the contract.
        let out = unsafe { slice_mut(value, 1, "fmi2GetBooleanStatus: value") }?;
        out[0] = if inst.mode() == Mode::Terminated {
            TRUE
        } else {
            FALSE
        };
        Ok(())
    })
}

/// `fmi2GetStringStatus`: not available (`fmi2DoStep` never returns `fmi2Pending`).
///
/// # Safety
/// `c` is any pointer.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Component,
    kind: c_int,
    _value: *mut FmiString,
) -> Status {
    with_instance(c, |_| {
        Err(format!(
            "fmi2GetStringStatus: status kind {kind} has no string value"
        ))
    })
}

// ---------------------------------------------------------------------------------------------
// The packager's function (not FMI)

/// Writes `modelDescription.xml` for the configuration file text `config_toml` into `out`
/// (`capacity` bytes, NUL-terminated, truncated if too small) and its length without the NUL
/// into `*length`; returns 0, or 1 with the error message (naming the key) written instead.
/// Call with `capacity` 0 to learn the length.
///
/// # Safety
/// `config_toml` is null or NUL-terminated; `out` is null or has `capacity` writable bytes;
/// `length` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn drillcore_fmu_model_description(
    config_toml: *const c_char,
    out: *mut c_char,
    capacity: usize,
    length: *mut usize,
) -> c_int {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: per the contract.
        let toml = unsafe { text(config_toml) }.ok_or("config_toml is a null pointer")?;
        let cfg = RunConfig::from_toml_str(&toml).map_err(|e| e.message)?;
        model_description(&cfg, &toml)
    }))
    .unwrap_or_else(|p| {
        Err(format!(
            "internal error (please report): {}",
            panic_text(&*p)
        ))
    });
    let (code, bytes) = match result {
        Ok(xml) => (0, xml.into_bytes()),
        Err(message) => (1, message.into_bytes()),
    };
    if !length.is_null() {
        // SAFETY: per the contract.
        unsafe { *length = bytes.len() };
    }
    // SAFETY: per the contract.
    if let Ok(buf) = unsafe { slice_mut(out as *mut u8, capacity, "out") } {
        let n = bytes.len().min(capacity.saturating_sub(1));
        if !buf.is_empty() {
            buf[..n].copy_from_slice(&bytes[..n]);
            buf[n] = 0;
        }
    }
    code
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resource_uris() {
        assert_eq!(
            resource_dir("file:///tmp/a%20b/resources").unwrap(),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(
            resource_dir("file://localhost/x").unwrap(),
            PathBuf::from("/x")
        );
        assert_eq!(resource_dir("file:/x").unwrap(), PathBuf::from("/x"));
        assert!(resource_dir("http://x").is_err());
    }

    #[test]
    fn null_and_unknown_components_are_errors() {
        let mut dangling = 0u8;
        let c = &mut dangling as *mut u8 as Component;
        // SAFETY: any pointer is allowed: it is checked against the registry.
        unsafe {
            assert_eq!(
                fmi2DoStep(std::ptr::null_mut(), 0.0, 1e-3, 0),
                Status::Error
            );
            assert_eq!(fmi2DoStep(c, 0.0, 1e-3, 0), Status::Error);
            assert_eq!(fmi2EnterInitializationMode(c), Status::Error);
            fmi2FreeInstance(c);
            assert!(fmi2Instantiate(
                std::ptr::null(),
                1,
                std::ptr::null(),
                std::ptr::null(),
                std::ptr::null(),
                0,
                0
            )
            .is_null());
        }
    }
}
