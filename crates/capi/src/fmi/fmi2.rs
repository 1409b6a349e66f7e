//! FMI 2.0 co-simulation: every function of the standard's common and co-simulation parts.
//! Reals are the only variables; integer, boolean and string calls succeed for no variables
//! and refuse any. States can be saved and restored, not serialized.

use super::{
    Component, Logger, Phase, Status, enter_initialization, exit_initialization, free_state,
    get_reals, guard, instantiate, path_of_uri, reset, restore, save, set_reals, slice, slice_mut,
    start_at, terminate, text,
};
use std::ffi::{c_char, c_int, c_uint, c_void};
use std::path::Path;

/// `fmi2CallbackLogger`.
pub type Logger2 =
    unsafe extern "C" fn(*mut c_void, *const c_char, c_int, *const c_char, *const c_char, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug)]
pub struct CallbackFunctions {
    logger: Option<Logger2>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    component_environment: *mut c_void,
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// # Safety
///
/// As FMI 2 says: `c` an instance, `categories` `n` strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(c, "fmi2SetDebugLogging", Phase::ANY, |c| {
            c.set_logging(logging_on != 0);
            Ok(Status::Ok)
        })
    }
}

/// Makes an instance of the FMU whose resources are at `resource_location`.
///
/// # Safety
///
/// As FMI 2 says: NUL-terminated strings, `functions` a callback table that outlives the
/// instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    // SAFETY: the importer's promise: null or a callback table.
    let (log, env) = match unsafe { functions.as_ref() } {
        Some(f) => (f.logger, f.component_environment),
        None => (None, std::ptr::null_mut()),
    };
    let logger = Logger::Fmi2(log, env);
    // SAFETY: the importer's promise on the strings.
    let (name, guid, location) =
        unsafe { (text(instance_name), text(guid), text(resource_location)) };
    let refusal =
        (fmu_type != 1).then_some("this FMU is for co-simulation only (fmi2CoSimulation)");
    instantiate(
        "fmi2Instantiate",
        (&name, logger, logging_on != 0),
        Path::new(&path_of_uri(&location)),
        &guid,
        refusal,
    )
}

/// # Safety
///
/// `c` is null or a live instance, not used after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        // SAFETY: `c` came from `Box::into_raw` in `fmi2Instantiate`, freed once.
        drop(unsafe { Box::from_raw(c.cast::<Component>()) });
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(c, "fmi2SetupExperiment", &[Phase::Instantiated], |_| {
            start_at(start_time)
        })
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(
            c,
            "fmi2EnterInitializationMode",
            &[Phase::Instantiated],
            enter_initialization,
        )
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(
            c,
            "fmi2ExitInitializationMode",
            &[Phase::Initialization],
            exit_initialization,
        )
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi2Terminate", Phase::STEPPING, terminate) }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi2Reset", Phase::ANY, reset) }
}

/// # Safety
///
/// `c` is a live instance; `vr` and `value` hold `nvr` values each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut f64,
) -> Status {
    // SAFETY: the importer's promises on `c` and the arrays.
    unsafe {
        guard(c, "fmi2GetReal", Phase::READABLE, |c| {
            get_reals(c, slice(vr, nvr)?, slice_mut(value, nvr)?)
        })
    }
}

/// # Safety
///
/// `c` is a live instance; `vr` and `value` hold `nvr` values each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const f64,
) -> Status {
    // SAFETY: the importer's promises on `c` and the arrays.
    unsafe {
        guard(c, "fmi2SetReal", Phase::SETTABLE, |c| {
            set_reals(c, slice(vr, nvr)?, slice(value, nvr)?)
        })
    }
}

/// The getters and setters of the types this FMU has no variables of.
macro_rules! none_of_type {
    ($($name:ident: $ty:ty),* $(,)?) => {$(
        /// This FMU has no variables of this type: succeeds for none, refuses any.
        ///
        /// # Safety
        ///
        /// `c` is a live instance.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            c: *mut c_void,
            _vr: *const c_uint,
            nvr: usize,
            _value: $ty,
        ) -> Status {
            // SAFETY: the importer's promise on `c`.
            unsafe {
                guard(c, stringify!($name), Phase::ANY, |_| {
                    if nvr == 0 {
                        Ok(Status::Ok)
                    } else {
                        Err("this FMU's variables are all reals".into())
                    }
                })
            }
        }
    )*};
}

none_of_type!(
    fmi2GetInteger: *mut c_int,
    fmi2GetBoolean: *mut c_int,
    fmi2GetString: *mut *const c_char,
    fmi2SetInteger: *const c_int,
    fmi2SetBoolean: *const c_int,
    fmi2SetString: *const *const c_char,
);

/// # Safety
///
/// `c` is a live instance; `state` points to a state pointer (null or this FMU's).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    // SAFETY: the importer's promises.
    unsafe { guard(c, "fmi2GetFMUstate", Phase::ANY, |c| save(c, state)) }
}

/// # Safety
///
/// `c` is a live instance; `state` one of its saved states.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, state: *mut c_void) -> Status {
    // SAFETY: the importer's promises.
    unsafe { guard(c, "fmi2SetFMUstate", Phase::ANY, |c| restore(c, state)) }
}

/// # Safety
///
/// `c` is a live instance; `state` points to a state pointer (null or this FMU's).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, state: *mut *mut c_void) -> Status {
    // SAFETY: the importer's promises.
    unsafe { guard(c, "fmi2FreeFMUstate", Phase::ANY, |_| free_state(state)) }
}

refused! {
    fmi2SerializedFMUstateSize(state: *mut c_void, size: *mut usize)
        "states are not serialized (canSerializeFMUstate=\"false\")";
    fmi2SerializeFMUstate(state: *mut c_void, bytes: *mut c_char, size: usize)
        "states are not serialized (canSerializeFMUstate=\"false\")";
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, state: *mut *mut c_void)
        "states are not serialized (canSerializeFMUstate=\"false\")";
    fmi2GetDirectionalDerivative(
        unknowns: *const c_uint, n_unknowns: usize, knowns: *const c_uint, n_knowns: usize,
        dv_known: *const f64, dv_unknown: *mut f64)
        "no directional derivatives (providesDirectionalDerivative=\"false\")";
    fmi2SetRealInputDerivatives(vr: *const c_uint, nvr: usize, order: *const c_int, value: *const f64)
        "inputs are held over a step: their derivatives are not used (canInterpolateInputs=\"false\")";
    fmi2GetRealOutputDerivatives(vr: *const c_uint, nvr: usize, order: *const c_int, value: *mut f64)
        "no output derivatives (maxOutputDerivativeOrder=\"0\")";
    fmi2CancelStep() "steps finish before they return: there is none to cancel";
}

/// One communication step.
///
/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: c_int,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(c, "fmi2DoStep", Phase::STEPPING, |c| {
            c.instance
                .do_step(current_communication_point, communication_step_size)?;
            Ok(Status::Ok)
        })
    }
}

/// # Safety
///
/// `c` is a live instance; `value` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(c: *mut c_void, _kind: c_int, value: *mut Status) -> Status {
    let body = |_: &mut Component| {
        // SAFETY: the importer's promise that `value` is writable (checked for null).
        match unsafe { value.as_mut() } {
            Some(v) => *v = Status::Ok,
            None => return Err("a null value".into()),
        }
        Ok(Status::Ok)
    };
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi2GetStatus", Phase::ANY, body) }
}

/// The time the last step reached (`fmi2LastSuccessfulTime`).
///
/// # Safety
///
/// `c` is a live instance; `value` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(c: *mut c_void, kind: c_int, value: *mut f64) -> Status {
    let body = |c: &mut Component| {
        if kind != 2 {
            return Err("only fmi2LastSuccessfulTime is a real status".into());
        }
        // SAFETY: the importer's promise that `value` is writable (checked for null).
        match unsafe { value.as_mut() } {
            Some(v) => *v = c.instance.time(),
            None => return Err("a null value".into()),
        }
        Ok(Status::Ok)
    };
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi2GetRealStatus", Phase::ANY, body) }
}

/// # Safety
///
/// `c` is a live instance; `value` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut c_int,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(c, "fmi2GetIntegerStatus", Phase::ANY, |_| {
            Err("no integer status".into())
        })
    }
}

/// Whether the simulation has ended (`fmi2Terminated`): never by itself.
///
/// # Safety
///
/// `c` is a live instance; `value` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: *mut c_void,
    kind: c_int,
    value: *mut c_int,
) -> Status {
    let body = |_: &mut Component| {
        if kind != 3 {
            return Err("only fmi2Terminated is a boolean status".into());
        }
        // SAFETY: the importer's promise that `value` is writable (checked for null).
        match unsafe { value.as_mut() } {
            Some(v) => *v = 0,
            None => return Err("a null value".into()),
        }
        Ok(Status::Ok)
    };
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi2GetBooleanStatus", Phase::ANY, body) }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: *mut c_void,
    _kind: c_int,
    _value: *mut *const c_char,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(c, "fmi2GetStringStatus", Phase::ANY, |_| {
            Err("no pending step: no string status".into())
        })
    }
}
