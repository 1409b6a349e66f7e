//! FMI 3.0 co-simulation. Every function of the standard is here, since importers load them
//! all: those of co-simulation without event mode work; Float64 is the only variable type
//! (the other getters and setters succeed for no variables and refuse any); model exchange,
//! scheduled execution, clocks, event mode and serialized states are refused with a logged
//! reason.

use super::{
    Component, Logger, Phase, Status, enter_initialization, exit_initialization, free_state,
    get_reals, guard, instantiate, reset, restore, save, set_reals, slice, slice_mut, start_at,
    terminate, text,
};
use std::ffi::{c_char, c_int, c_void};
use std::path::Path;
use supertwist_lab::cosim::Causality;

/// `fmi3LogMessageCallback`.
pub type LogMessage = unsafe extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char);

#[unsafe(no_mangle)]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

/// # Safety
///
/// As FMI 3 says: `c` an instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    c: *mut c_void,
    logging_on: bool,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(c, "fmi3SetDebugLogging", Phase::ANY, |c| {
            c.set_logging(logging_on);
            Ok(Status::Ok)
        })
    }
}

/// Makes a co-simulation instance of the FMU whose resources are at `resource_path`.
///
/// # Safety
///
/// As FMI 3 says: NUL-terminated strings; `log_message` null or a callback that outlives
/// the instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const u32,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
    _intermediate_update: *const c_void,
) -> *mut c_void {
    let logger = Logger::Fmi3(log_message, instance_environment);
    // SAFETY: the importer's promise on the strings.
    let (name, token, path) = unsafe {
        (
            text(instance_name),
            text(instantiation_token),
            text(resource_path),
        )
    };
    let refusal = event_mode_used.then_some("this FMU has no event mode (hasEventMode=\"false\")");
    instantiate(
        "fmi3InstantiateCoSimulation",
        (&name, logger, logging_on),
        Path::new(&*path),
        &token,
        refusal,
    )
}

/// Not offered: this FMU is for co-simulation only.
///
/// # Safety
///
/// As FMI 3 says.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
) -> *mut c_void {
    // SAFETY: the importer's promise on the string.
    let name = unsafe { text(instance_name) };
    let logger = Logger::Fmi3(log_message, instance_environment);
    only_co_simulation("fmi3InstantiateModelExchange", &name, logger)
}

/// Not offered: this FMU is for co-simulation only.
///
/// # Safety
///
/// As FMI 3 says.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    instance_name: *const c_char,
    _instantiation_token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    instance_environment: *mut c_void,
    log_message: Option<LogMessage>,
    _clock_update: *const c_void,
    _lock_preemption: *const c_void,
    _unlock_preemption: *const c_void,
) -> *mut c_void {
    // SAFETY: the importer's promise on the string.
    let name = unsafe { text(instance_name) };
    let logger = Logger::Fmi3(log_message, instance_environment);
    only_co_simulation("fmi3InstantiateScheduledExecution", &name, logger)
}

/// No instance: this FMU is for co-simulation only (reported through `logger`).
fn only_co_simulation(what: &str, name: &str, logger: Logger) -> *mut c_void {
    instantiate(
        what,
        (name, logger, false),
        Path::new(""),
        "",
        Some("this FMU is for co-simulation only"),
    )
}

/// # Safety
///
/// `c` is null or a live instance, not used after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        // SAFETY: `c` came from `Box::into_raw` in `fmi3InstantiateCoSimulation`, freed once.
        drop(unsafe { Box::from_raw(c.cast::<Component>()) });
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(
            c,
            "fmi3EnterInitializationMode",
            &[Phase::Instantiated],
            |c| {
                start_at(start_time)?;
                enter_initialization(c)
            },
        )
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe {
        guard(
            c,
            "fmi3ExitInitializationMode",
            &[Phase::Initialization],
            exit_initialization,
        )
    }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Terminate(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi3Terminate", Phase::STEPPING, terminate) }
}

/// # Safety
///
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3Reset(c: *mut c_void) -> Status {
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi3Reset", Phase::ANY, reset) }
}

/// # Safety
///
/// `c` is a live instance; `vrs` holds `nvr` value references and `values` `n_values`
/// writable values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFloat64(
    c: *mut c_void,
    vrs: *const u32,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Status {
    // SAFETY: the importer's promises on `c` and the arrays.
    unsafe {
        guard(c, "fmi3GetFloat64", Phase::READABLE, |c| {
            let vrs = slice(vrs, nvr)?;
            let values = slice_mut(values, n_values)?;
            // The independent variable `time` is value reference 0.
            if vrs.len() == values.len() && vrs.contains(&0) {
                for (vr, v) in vrs.iter().zip(values.iter_mut()) {
                    *v = if *vr == 0 {
                        c.instance.time()
                    } else {
                        c.instance.get(*vr)?
                    };
                }
                return Ok(Status::Ok);
            }
            get_reals(c, vrs, values)
        })
    }
}

/// # Safety
///
/// `c` is a live instance; `vrs` holds `nvr` value references and `values` `n_values`
/// values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFloat64(
    c: *mut c_void,
    vrs: *const u32,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Status {
    // SAFETY: the importer's promises on `c` and the arrays.
    unsafe {
        guard(c, "fmi3SetFloat64", Phase::SETTABLE, |c| {
            set_reals(c, slice(vrs, nvr)?, slice(values, n_values)?)
        })
    }
}

/// The getters and setters of the types this FMU has no variables of.
macro_rules! none_of_type {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        /// This FMU has no variables of this type: succeeds for none, refuses any.
        ///
        /// # Safety
        ///
        /// `c` is a live instance.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            c: *mut c_void,
            _vrs: *const u32,
            nvr: usize,
            $($arg: $ty),*
        ) -> Status {
            $(let _ = $arg;)*
            // SAFETY: the importer's promise on `c`.
            unsafe {
                guard(c, stringify!($name), Phase::ANY, |_| {
                    if nvr == 0 {
                        Ok(Status::Ok)
                    } else {
                        Err("this FMU's variables are all Float64".into())
                    }
                })
            }
        }
    )*};
}

none_of_type! {
    fmi3GetFloat32(values: *mut f32, n: usize);
    fmi3GetInt8(values: *mut i8, n: usize);
    fmi3GetUInt8(values: *mut u8, n: usize);
    fmi3GetInt16(values: *mut i16, n: usize);
    fmi3GetUInt16(values: *mut u16, n: usize);
    fmi3GetInt32(values: *mut i32, n: usize);
    fmi3GetUInt32(values: *mut u32, n: usize);
    fmi3GetInt64(values: *mut i64, n: usize);
    fmi3GetUInt64(values: *mut u64, n: usize);
    fmi3GetBoolean(values: *mut bool, n: usize);
    fmi3GetString(values: *mut *const c_char, n: usize);
    fmi3GetBinary(sizes: *mut usize, values: *mut *const u8, n: usize);
    fmi3GetClock(values: *mut bool);
    fmi3SetFloat32(values: *const f32, n: usize);
    fmi3SetInt8(values: *const i8, n: usize);
    fmi3SetUInt8(values: *const u8, n: usize);
    fmi3SetInt16(values: *const i16, n: usize);
    fmi3SetUInt16(values: *const u16, n: usize);
    fmi3SetInt32(values: *const i32, n: usize);
    fmi3SetUInt32(values: *const u32, n: usize);
    fmi3SetInt64(values: *const i64, n: usize);
    fmi3SetUInt64(values: *const u64, n: usize);
    fmi3SetBoolean(values: *const bool, n: usize);
    fmi3SetString(values: *const *const c_char, n: usize);
    fmi3SetBinary(sizes: *const usize, values: *const *const u8, n: usize);
    fmi3SetClock(values: *const bool);
    fmi3GetIntervalDecimal(intervals: *mut f64, qualifiers: *mut c_int);
    fmi3GetIntervalFraction(counters: *mut u64, resolutions: *mut u64, qualifiers: *mut c_int);
    fmi3GetShiftDecimal(shifts: *mut f64);
    fmi3GetShiftFraction(counters: *mut u64, resolutions: *mut u64);
    fmi3SetIntervalDecimal(intervals: *const f64);
    fmi3SetIntervalFraction(counters: *const u64, resolutions: *const u64);
    fmi3SetShiftDecimal(shifts: *const f64);
    fmi3SetShiftFraction(counters: *const u64, resolutions: *const u64);
    fmi3GetOutputDerivatives(orders: *const i32, values: *mut f64, n: usize);
}

/// The inputs an output depends on at the same time: a controller's outputs on its
/// inputs, nothing else on anything.
fn dependencies(c: &Component, vr: u32) -> Result<Vec<u32>, String> {
    let vars = &c.instance.description().variables;
    let v = vars
        .iter()
        .find(|v| v.vr == vr)
        .ok_or_else(|| format!("no variable has value reference {vr}"))?;
    Ok(if v.depends_on_inputs {
        vars.iter()
            .filter(|v| v.causality == Causality::Input)
            .map(|v| v.vr)
            .collect()
    } else {
        vec![]
    })
}

/// # Safety
///
/// `c` is a live instance; `n` writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    c: *mut c_void,
    vr: u32,
    n: *mut usize,
) -> Status {
    let body = |c: &mut Component| {
        let deps = dependencies(c, vr)?;
        // SAFETY: the importer's promise that `n` is writable (checked for null).
        match unsafe { n.as_mut() } {
            Some(n) => *n = deps.len(),
            None => return Err("a null count".into()),
        }
        Ok(Status::Ok)
    };
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi3GetNumberOfVariableDependencies", Phase::ANY, body) }
}

/// # Safety
///
/// `c` is a live instance; each array holds `n` writable values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    c: *mut c_void,
    dependent: u32,
    element_indices_of_dependent: *mut usize,
    independents: *mut u32,
    element_indices_of_independents: *mut usize,
    dependency_kinds: *mut c_int,
    n: usize,
) -> Status {
    let body = |c: &mut Component| {
        let deps = dependencies(c, dependent)?;
        if deps.len() != n {
            return Err(format!("{} dependencies, not {n}", deps.len()));
        }
        // SAFETY: the importer's promise: `n` writable values each.
        let (a, b, d, k) = unsafe {
            (
                slice_mut(element_indices_of_dependent, n)?,
                slice_mut(independents, n)?,
                slice_mut(element_indices_of_independents, n)?,
                slice_mut(dependency_kinds, n)?,
            )
        };
        for (i, vr) in deps.iter().enumerate() {
            a[i] = 0;
            b[i] = *vr;
            d[i] = 0;
            // fmi3Dependent: no more is said of how.
            k[i] = 5;
        }
        Ok(Status::Ok)
    };
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi3GetVariableDependencies", Phase::ANY, body) }
}

/// # Safety
///
/// `c` is a live instance; `state` points to a state pointer (null or this FMU's).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3GetFMUState(c: *mut c_void, state: *mut *mut c_void) -> Status {
    // SAFETY: the importer's promises.
    unsafe { guard(c, "fmi3GetFMUState", Phase::ANY, |c| save(c, state)) }
}

/// # Safety
///
/// `c` is a live instance; `state` one of its saved states.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3SetFMUState(c: *mut c_void, state: *mut c_void) -> Status {
    // SAFETY: the importer's promises.
    unsafe { guard(c, "fmi3SetFMUState", Phase::ANY, |c| restore(c, state)) }
}

/// # Safety
///
/// `c` is a live instance; `state` points to a state pointer (null or this FMU's).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3FreeFMUState(c: *mut c_void, state: *mut *mut c_void) -> Status {
    // SAFETY: the importer's promises.
    unsafe { guard(c, "fmi3FreeFMUState", Phase::ANY, |_| free_state(state)) }
}

refused! {
    fmi3SerializedFMUStateSize(state: *mut c_void, size: *mut usize)
        "states are not serialized (canSerializeFMUState=\"false\")";
    fmi3SerializeFMUState(state: *mut c_void, bytes: *mut u8, size: usize)
        "states are not serialized (canSerializeFMUState=\"false\")";
    fmi3DeserializeFMUState(bytes: *const u8, size: usize, state: *mut *mut c_void)
        "states are not serialized (canSerializeFMUState=\"false\")";
    fmi3GetDirectionalDerivative(
        unknowns: *const u32, n_unknowns: usize, knowns: *const u32, n_knowns: usize,
        seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize)
        "no directional derivatives (providesDirectionalDerivatives=\"false\")";
    fmi3GetAdjointDerivative(
        unknowns: *const u32, n_unknowns: usize, knowns: *const u32, n_knowns: usize,
        seed: *const f64, n_seed: usize, sensitivity: *mut f64, n_sensitivity: usize)
        "no adjoint derivatives (providesAdjointDerivatives=\"false\")";
    fmi3EnterConfigurationMode() "no structural parameters: no configuration mode";
    fmi3ExitConfigurationMode() "no structural parameters: no configuration mode";
    fmi3EnterEventMode() "no event mode (hasEventMode=\"false\")";
    fmi3EnterStepMode() "no event mode to leave (hasEventMode=\"false\")";
    fmi3EvaluateDiscreteStates() "model exchange only: this FMU is for co-simulation";
    fmi3UpdateDiscreteStates(
        discrete_states_need_update: *mut bool, terminate_simulation: *mut bool,
        nominals_changed: *mut bool, values_changed: *mut bool,
        next_event_time_defined: *mut bool, next_event_time: *mut f64)
        "no event mode (hasEventMode=\"false\")";
    fmi3EnterContinuousTimeMode() "model exchange only: this FMU is for co-simulation";
    fmi3CompletedIntegratorStep(
        no_set_prior: bool, enter_event_mode: *mut bool, terminate_simulation: *mut bool)
        "model exchange only: this FMU is for co-simulation";
    fmi3SetTime(time: f64) "model exchange only: this FMU is for co-simulation";
    fmi3SetContinuousStates(states: *const f64, n: usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3GetContinuousStateDerivatives(derivatives: *mut f64, n: usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3GetEventIndicators(indicators: *mut f64, n: usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3GetContinuousStates(states: *mut f64, n: usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3GetNominalsOfContinuousStates(nominals: *mut f64, n: usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3GetNumberOfEventIndicators(n: *mut usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3GetNumberOfContinuousStates(n: *mut usize)
        "model exchange only: this FMU is for co-simulation";
    fmi3ActivateModelPartition(clock: u32, activation_time: f64)
        "scheduled execution only: this FMU is for co-simulation";
}

/// One communication step.
///
/// # Safety
///
/// `c` is a live instance; the four out-pointers writable (or null).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi3DoStep(
    c: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    let body = |c: &mut Component| {
        let stepped = c
            .instance
            .do_step(current_communication_point, communication_step_size);
        // SAFETY: the importer's promise that each is writable, where not null.
        unsafe {
            if let Some(x) = event_handling_needed.as_mut() {
                *x = false;
            }
            if let Some(x) = terminate_simulation.as_mut() {
                *x = false;
            }
            if let Some(x) = early_return.as_mut() {
                *x = false;
            }
            if let Some(x) = last_successful_time.as_mut() {
                *x = c.instance.time();
            }
        }
        stepped?;
        Ok(Status::Ok)
    };
    // SAFETY: the importer's promise on `c`.
    unsafe { guard(c, "fmi3DoStep", Phase::STEPPING, body) }
}
