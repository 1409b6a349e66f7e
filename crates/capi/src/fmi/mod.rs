//! The FMI functions of the FMUs `supertwist fmu` writes: FMI 2.0 ([`fmi2`]) and FMI 3.0
//! ([`fmi3`]) co-simulation, both in this one library (their names differ), around
//! [`supertwist_lab::cosim::Instance`], which does all the work in safe Rust.
//!
//! What is common to both lives here: an instance with its name and logger, reading an FMU's
//! resources, and the guard every entry point runs its body in (a null instance is refused,
//! a panic is caught and reported as `Fatal`, never unwound into the importer).

/// Entry points of what an FMU does not offer: each checks its instance and answers the
/// error status with why, logged.
macro_rules! refused {
    ($($name:ident($($arg:ident: $ty:ty),*) $why:literal;)*) => {$(
        #[doc = $why]
        ///
        /// # Safety
        ///
        /// `c` is a live instance.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void, $($arg: $ty),*) -> Status {
            $(let _ = $arg;)*
            // SAFETY: the importer's promise on `c`.
            unsafe { guard(c, stringify!($name), Phase::ANY, |_| Err($why.into())) }
        }
    )*};
}

pub mod fmi2;
pub mod fmi3;

use std::ffi::{CString, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use supertwist_lab::cosim::{FmuSpec, Instance};

/// A status of either standard (FMI 3 has no `Pending`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// It worked.
    Ok = 0,
    /// It worked, with something to say.
    Warning = 1,
    /// The step could not be taken; the instance is as before.
    Discard = 2,
    /// It failed; the instance may go on only after a reset (or a saved state).
    Error = 3,
    /// The instance is unusable.
    Fatal = 4,
}

/// Where an instance stands in its standard's state machine for co-simulation (FMI 2.0
/// §4.2.4, FMI 3.0 §4.2.1, without the event, configuration and intermediate-update modes
/// these FMUs do not have). Every entry point says in which phases it may be called; a call
/// out of order answers the error status with a logged message and changes nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Phase {
    /// After instantiation or a reset: parameters and start values may be set.
    Instantiated,
    /// Between entering and exiting initialization.
    Initialization,
    /// After initialization: steps, inputs, tunable parameters, outputs.
    Step,
    /// After terminate: outputs may be read; a reset starts again.
    Terminated,
}

impl Phase {
    /// Every phase.
    pub(crate) const ANY: &[Phase] = &[
        Phase::Instantiated,
        Phase::Initialization,
        Phase::Step,
        Phase::Terminated,
    ];
    /// Where values may be set.
    pub(crate) const SETTABLE: &[Phase] =
        &[Phase::Instantiated, Phase::Initialization, Phase::Step];
    /// Where values may be read.
    pub(crate) const READABLE: &[Phase] = &[Phase::Initialization, Phase::Step, Phase::Terminated];
    /// Where the model steps.
    pub(crate) const STEPPING: &[Phase] = &[Phase::Step];

    fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "the instantiated state (before initialization)",
            Phase::Initialization => "initialization mode",
            Phase::Step => "step mode (after initialization)",
            Phase::Terminated => "the terminated state",
        }
    }
}

/// How an instance reports: FMI 2's variadic logger or FMI 3's callback.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Logger {
    Fmi2(Option<fmi2::Logger2>, *mut c_void),
    Fmi3(Option<fmi3::LogMessage>, *mut c_void),
}

/// One instance: the model, and what the importer gave to report through.
#[derive(Debug)]
pub(crate) struct Component {
    pub(crate) instance: Instance,
    pub(crate) phase: Phase,
    name: CString,
    logger: Logger,
    logging_on: bool,
}

impl Component {
    pub(crate) fn new(instance: Instance, name: &str, logger: Logger, logging_on: bool) -> Self {
        Component {
            instance,
            phase: Phase::Instantiated,
            name: CString::new(name.replace('\0', " ")).expect("NULs replaced"),
            logger,
            logging_on,
        }
    }

    /// Reports `message` under `category` with `status`: errors always, the rest when
    /// debug logging is on.
    pub(crate) fn log(&self, status: Status, category: &str, message: &str) {
        if status == Status::Ok && !self.logging_on {
            return;
        }
        report(self.logger, &self.name, status, category, message);
    }

    pub(crate) fn set_logging(&mut self, on: bool) {
        self.logging_on = on;
    }
}

/// Reports through `logger` (which may be none).
pub(crate) fn report(
    logger: Logger,
    name: &CString,
    status: Status,
    category: &str,
    message: &str,
) {
    let category = CString::new(category).expect("categories have no NUL");
    let message = CString::new(message.replace('\0', " ")).expect("NULs replaced");
    match logger {
        Logger::Fmi2(Some(log), env) => {
            // SAFETY: the importer's logger, called as FMI 2 says, with NUL-terminated strings
            // that live for the call and a "%s" format taking exactly the one string given
            // (so no `%` in a message is read as a conversion).
            unsafe {
                log(
                    env,
                    name.as_ptr(),
                    status as i32,
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                )
            }
        }
        Logger::Fmi3(Some(log), env) => {
            // SAFETY: the importer's callback, called as FMI 3 says, with NUL-terminated
            // strings that live for the call.
            unsafe { log(env, status as i32, category.as_ptr(), message.as_ptr()) }
        }
        _ => {}
    }
}

/// The string of a C string argument ("" for null).
///
/// # Safety
///
/// `s` is null or NUL-terminated and lives for the call.
pub(crate) unsafe fn text<'a>(s: *const std::ffi::c_char) -> std::borrow::Cow<'a, str> {
    if s.is_null() {
        return "".into();
    }
    // SAFETY: the caller's promise.
    unsafe { std::ffi::CStr::from_ptr(s) }.to_string_lossy()
}

/// The instance of the FMU whose `resources` folder is `dir`, if its `model.toml` is there,
/// is this library's kind of FMU and has the token the importer read from
/// `modelDescription.xml`.
pub(crate) fn instance_of(dir: &Path, token: &str) -> Result<Instance, String> {
    let path = dir.join("model.toml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read the FMU's {}: {e}", path.display()))?;
    let spec = FmuSpec::from_toml(&text)?;
    if spec.token() != token {
        return Err(format!(
            "the token {token} is not this FMU's {}: modelDescription.xml and resources/model.toml come from different FMUs",
            spec.token()
        ));
    }
    Instance::new(spec)
}

/// A new instance of the FMU whose resources are at `resources`, as a pointer for the
/// importer; or null, with why reported through `logger` under `what` (the function's name).
pub(crate) fn instantiate(
    what: &str,
    (name, logger, logging_on): (&str, Logger, bool),
    resources: &Path,
    token: &str,
    refusal: Option<&str>,
) -> *mut c_void {
    let fail = |message: &str| {
        let name = CString::new(name.replace('\0', " ")).unwrap_or_default();
        report(
            logger,
            &name,
            Status::Error,
            "logStatusError",
            &format!("{what}: {message}"),
        );
        std::ptr::null_mut()
    };
    if let Some(why) = refusal {
        return fail(why);
    }
    match catch_unwind(|| instance_of(resources, token)) {
        Ok(Ok(instance)) => {
            let c = Component::new(instance, name, logger, logging_on);
            c.log(Status::Ok, "logEvents", "instantiated");
            Box::into_raw(Box::new(c)).cast()
        }
        Ok(Err(message)) => fail(&message),
        Err(_) => fail("internal error (a bug: please report it)"),
    }
}

/// Initialization begins.
pub(crate) fn enter_initialization(c: &mut Component) -> Result<Status, String> {
    c.phase = Phase::Initialization;
    Ok(Status::Ok)
}

/// Initialization ends: the model is built from its parameters.
pub(crate) fn exit_initialization(c: &mut Component) -> Result<Status, String> {
    c.instance.exit_initialization()?;
    c.phase = Phase::Step;
    c.log(Status::Ok, "logEvents", "initialized");
    Ok(Status::Ok)
}

/// The simulation ends: outputs stay readable, nothing steps until a reset.
pub(crate) fn terminate(c: &mut Component) -> Result<Status, String> {
    c.phase = Phase::Terminated;
    c.log(Status::Ok, "logEvents", "terminated");
    Ok(Status::Ok)
}

/// Back to the start values.
pub(crate) fn reset(c: &mut Component) -> Result<Status, String> {
    c.instance.reset()?;
    c.phase = Phase::Instantiated;
    c.log(Status::Ok, "logEvents", "reset");
    Ok(Status::Ok)
}

/// The models' time starts at 0: any other start is refused.
pub(crate) fn start_at(start_time: f64) -> Result<Status, String> {
    if start_time != 0.0 {
        return Err(format!(
            "startTime = {start_time}: the model's time starts at 0"
        ));
    }
    Ok(Status::Ok)
}

/// Runs `body` on the instance behind `c` if it is in one of the phases `allowed`: `Error`
/// for a null instance or a call out of order (logged, saying which phases it belongs to),
/// the body's error logged as `Error`, a panic logged and returned as `Fatal`.
///
/// # Safety
///
/// `c` is null or an instance this library made and has not freed, used by one thread at a
/// time (as both standards require of importers).
pub(crate) unsafe fn guard(
    c: *mut c_void,
    what: &str,
    allowed: &[Phase],
    body: impl FnOnce(&mut Component) -> Result<Status, String>,
) -> Status {
    if c.is_null() {
        return Status::Error;
    }
    // SAFETY: the caller's promise: `c` came from `Box::into_raw` of a `Component` and is
    // live and not shared.
    let comp = unsafe { &mut *c.cast::<Component>() };
    let logger = comp.logger;
    let name = comp.name.clone();
    if !allowed.contains(&comp.phase) {
        let phases: Vec<&str> = allowed.iter().map(|p| p.name()).collect();
        comp.log(
            Status::Error,
            "logStatusError",
            &format!(
                "{what}: not allowed in {}, only in {}; nothing changed",
                comp.phase.name(),
                phases.join(" or ")
            ),
        );
        return Status::Error;
    }
    match catch_unwind(AssertUnwindSafe(|| body(comp))) {
        Ok(Ok(status)) => status,
        Ok(Err(message)) => {
            comp.log(
                Status::Error,
                "logStatusError",
                &format!("{what}: {message}"),
            );
            Status::Error
        }
        Err(_) => {
            report(
                logger,
                &name,
                Status::Fatal,
                "logStatusError",
                &format!("{what}: internal error (a bug: please report it)"),
            );
            Status::Fatal
        }
    }
}

/// The `n` values at `p` as a slice (empty for `n = 0`, whatever `p`).
///
/// # Safety
///
/// `p` points to `n` readable values (or `n` is 0).
pub(crate) unsafe fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err("a null array".into());
    }
    // SAFETY: the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// The `n` values at `p` as a mutable slice.
///
/// # Safety
///
/// `p` points to `n` writable values (or `n` is 0).
pub(crate) unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err("a null array".into());
    }
    // SAFETY: the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// Reads the values of `vrs` into `values`.
pub(crate) fn get_reals(
    c: &mut Component,
    vrs: &[u32],
    values: &mut [f64],
) -> Result<Status, String> {
    if vrs.len() != values.len() {
        return Err(format!(
            "{} value references and {} values",
            vrs.len(),
            values.len()
        ));
    }
    for (vr, v) in vrs.iter().zip(values) {
        *v = c.instance.get(*vr)?;
    }
    Ok(Status::Ok)
}

/// Sets `vrs` to `values`, each checked; stops at the first refused.
pub(crate) fn set_reals(c: &mut Component, vrs: &[u32], values: &[f64]) -> Result<Status, String> {
    if vrs.len() != values.len() {
        return Err(format!(
            "{} value references and {} values",
            vrs.len(),
            values.len()
        ));
    }
    for (vr, v) in vrs.iter().zip(values) {
        c.instance.set(*vr, *v)?;
    }
    Ok(Status::Ok)
}

/// A saved state: a copy of the instance, and its phase.
#[derive(Debug)]
struct Saved {
    instance: Instance,
    phase: Phase,
}

/// Saves the instance into `*state` (a new state if null, else the one there).
pub(crate) fn save(c: &Component, state: *mut *mut c_void) -> Result<Status, String> {
    if state.is_null() {
        return Err("a null place for the state".into());
    }
    // SAFETY: `state` is not null and, as both standards say, points to a state pointer:
    // null, or one this library made and has not freed.
    let old = unsafe { *state };
    let saved = Saved {
        instance: c.instance.clone(),
        phase: c.phase,
    };
    if old.is_null() {
        // SAFETY: as above, `state` is writable.
        unsafe { *state = Box::into_raw(Box::new(saved)).cast() };
    } else {
        // SAFETY: `old` is a state this library made (a boxed `Saved`), live.
        unsafe { *old.cast::<Saved>() = saved };
    }
    c.log(Status::Ok, "logEvents", "state saved");
    Ok(Status::Ok)
}

/// Restores a saved state.
pub(crate) fn restore(c: &mut Component, state: *mut c_void) -> Result<Status, String> {
    if state.is_null() {
        return Err("a null state".into());
    }
    // SAFETY: `state` is a state this library made and has not freed.
    let saved = unsafe { &*state.cast::<Saved>() };
    if saved.instance.spec() != c.instance.spec() {
        return Err("the state is another FMU's".into());
    }
    c.instance = saved.instance.clone();
    c.phase = saved.phase;
    c.log(Status::Ok, "logEvents", "state restored");
    Ok(Status::Ok)
}

/// Frees a saved state and nulls the pointer.
pub(crate) fn free_state(state: *mut *mut c_void) -> Result<Status, String> {
    if state.is_null() {
        return Ok(Status::Ok);
    }
    // SAFETY: `state` points to a state pointer, null or one this library made.
    let s = unsafe { *state };
    if !s.is_null() {
        // SAFETY: `s` came from `Box::into_raw` in `save` and is freed once (nulled below).
        drop(unsafe { Box::from_raw(s.cast::<Saved>()) });
        // SAFETY: as above, writable.
        unsafe { *state = std::ptr::null_mut() };
    }
    Ok(Status::Ok)
}

/// The path of an FMI 2 resource location: a `file:` URI, percent-encoded.
pub(crate) fn path_of_uri(uri: &str) -> String {
    let rest = if let Some(r) = uri.strip_prefix("file://") {
        // The authority (empty or `localhost`) up to the path's first `/`.
        r.find('/').map_or(r, |i| &r[i..])
    } else {
        uri.strip_prefix("file:").unwrap_or(uri)
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = (bytes[i] == b'%' && i + 2 < bytes.len())
            .then(|| std::str::from_utf8(&bytes[i + 1..i + 3]).ok())
            .flatten()
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        if let Some(b) = hex {
            out.push(b);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

#[cfg(test)]
mod tests {
    use super::path_of_uri;

    #[test]
    fn resource_uris_become_paths() {
        assert_eq!(
            path_of_uri("file:///tmp/a%20b/resources"),
            "/tmp/a b/resources"
        );
        assert_eq!(path_of_uri("file://localhost/tmp/r"), "/tmp/r");
        assert_eq!(path_of_uri("file:/tmp/r/"), "/tmp/r/");
        assert_eq!(path_of_uri("/tmp/r%zz"), "/tmp/r%zz");
    }
}
