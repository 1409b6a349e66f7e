//! The controllers of supertwist for C (`include/supertwist.h`): create a controller from its
//! parameters, step it one sample at a time, read its state, reset it, free it.
//!
//! A controller is described as in a scenario file: a one-joint scenario whose first
//! controller it is (`[[joints]]` with its `plant`, the controllers' nominal model, and
//! `[[joints.controllers]]`), so that C programs, Simulink S-functions and scenario files
//! share one set of keys, defaults and checks.
//!
//! Errors are codes plus a message, never a crash: every function checks its pointers, and a
//! panic cannot cross the boundary (each entry point catches it and returns
//! [`StStatus::Internal`]). Stepping allocates nothing. A controller is not shared: use
//! each from one thread at a time; different controllers may run on different threads.
//!
//! The same library carries the FMI 2.0 and 3.0 functions of the FMUs `supertwist fmu`
//! writes ([`fmi`], around `supertwist_lab::cosim`): an FMU's binary is this library.
//!
//! This crate is the project's one boundary to C: the `unsafe` here is the raw pointers C
//! hands over, each block with why it is sound.
#![allow(unsafe_code)]

/// The FMUs' FMI 2.0 and 3.0 functions: their declarations are the standards' own headers,
/// not this library's.
///
/// cbindgen:ignore
pub mod fmi;

use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use supertwist_lab::sim::core::{Measured, Sample};
use supertwist_lab::sim::{Refused, Stepped};

/// What a call did.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StStatus {
    /// It worked.
    Ok = 0,
    /// A parameter, scenario text or argument cannot be used; the message says which key and
    /// what is allowed.
    Invalid = 1,
    /// A pointer that must not be null was null.
    Null = 2,
    /// Something went wrong inside the library (a bug: please report the message).
    Internal = 3,
    /// The sample was refused: an input is not a finite number, or the update would make the
    /// torque non-finite or the controller's state non-finite or beyond 1e6 (it diverges,
    /// as the simulator's divergence test says). Nothing
    /// changed: the state is as before the call, `*u` is not written, and
    /// `st_controller_error` says which.
    Refused = 4,
}

/// A controller and its state. Opaque to C.
#[derive(Debug)]
pub struct StController {
    stepped: Stepped,
    refused: Option<Refused>,
}

/// Copies `message` into `buf` (`len` bytes, NUL-terminated, cut to fit) if `buf` is not
/// null.
fn write_message(buf: *mut c_char, len: usize, message: &str) {
    if buf.is_null() || len == 0 {
        return;
    }
    let bytes = message.as_bytes();
    let n = bytes.len().min(len - 1);
    // SAFETY: the caller promises `buf` points to `len` writable bytes (the header says so);
    // we write `n + 1 <= len` of them.
    unsafe {
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf.cast::<u8>(), n);
        *buf.add(n) = 0;
    }
}

/// Builds a controller from `scenario`, the TOML text of a one-joint scenario whose first
/// controller it is: its gains, learning rates and safeguards with the keys of scenario files
/// (docs/scenarios.md), its nominal model in `[joints.plant]`, `ts` its sample time. On
/// success `*out` is the new controller (free it with `st_controller_free`); on failure
/// `*out` is null and `error` (if not null, `error_len` bytes) holds the one-line message,
/// e.g. `joints[0].controllers[0].lambda2: must be a finite number > 0, got -1`.
///
/// # Safety
///
/// `scenario` is a NUL-terminated string; `out` points to a writable pointer; `error` is null
/// or points to `error_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_new(
    scenario: *const c_char,
    out: *mut *mut StController,
    error: *mut c_char,
    error_len: usize,
) -> StStatus {
    if out.is_null() {
        write_message(error, error_len, "out: must not be null");
        return StStatus::Null;
    }
    // SAFETY: `out` is not null and, as documented, points to a writable pointer.
    unsafe { *out = std::ptr::null_mut() };
    if scenario.is_null() {
        write_message(error, error_len, "scenario: must not be null");
        return StStatus::Null;
    }
    // SAFETY: `scenario` is not null and, as documented, a NUL-terminated string that lives
    // for the call.
    let text = unsafe { CStr::from_ptr(scenario) };
    let built = catch_unwind(|| -> Result<StController, String> {
        let text = text
            .to_str()
            .map_err(|_| "scenario: must be UTF-8 text".to_string())?;
        let (law, ts) = supertwist_lab::run::build::first_controller(text, "<scenario>")
            .map_err(|e| e.to_string())?;
        Ok(StController {
            stepped: Stepped::new(law, ts),
            refused: None,
        })
    });
    match built {
        Ok(Ok(c)) => {
            // SAFETY: as above, `out` is a writable pointer.
            unsafe { *out = Box::into_raw(Box::new(c)) };
            StStatus::Ok
        }
        Ok(Err(message)) => {
            write_message(error, error_len, &message);
            StStatus::Invalid
        }
        Err(_) => {
            write_message(
                error,
                error_len,
                "internal error while building the controller",
            );
            StStatus::Internal
        }
    }
}

/// The controller behind `c`, if `c` is not null.
///
/// # Safety
///
/// `c` is null or a pointer `st_controller_new` returned and `st_controller_free` has not
/// freed, used by one thread at a time.
unsafe fn controller<'a>(c: *mut StController) -> Option<&'a mut StController> {
    // SAFETY: the caller's promise above.
    unsafe { c.as_mut() }
}

/// One sample: the torque `*u` (N·m) for the reference `r` (rad) with its derivatives and the
/// measured motor angle `theta`, rate `theta_dot` and link angle `phi`. Advances the
/// controller by one sample period. Allocates nothing.
///
/// A sample with a non-finite input, or whose update diverges, is refused with
/// `ST_STATUS_REFUSED`: the state is left as it was and `*u` is not written, so the next good
/// sample continues as if the bad one had never come (`st_controller_error` says why).
///
/// # Safety
///
/// `c` is a live controller (or null: `ST_STATUS_NULL`); `u` points to a writable double (or is
/// null: `ST_STATUS_NULL`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_step(
    c: *mut StController,
    r: f64,
    r_dot: f64,
    r_ddot: f64,
    theta: f64,
    theta_dot: f64,
    phi: f64,
    u: *mut f64,
) -> StStatus {
    // SAFETY: the caller's promise on `c`.
    let Some(c) = (unsafe { controller(c) }) else {
        return StStatus::Null;
    };
    if u.is_null() {
        return StStatus::Null;
    }
    let sample = Sample {
        r,
        r_dot,
        r_ddot,
        y: Measured {
            theta,
            theta_dot,
            phi,
        },
    };
    let out = catch_unwind(AssertUnwindSafe(|| c.stepped.step(&sample)));
    match out {
        Ok(Ok(out)) => {
            c.refused = None;
            // SAFETY: `u` is not null and, as documented, writable.
            unsafe { *u = out.u };
            StStatus::Ok
        }
        Ok(Err(why)) => {
            c.refused = Some(why);
            StStatus::Refused
        }
        Err(_) => StStatus::Internal,
    }
}

/// Why the last `st_controller_step` was refused, as one line in `error` (`error_len` bytes,
/// NUL-terminated, cut to fit), e.g. `theta: must be a finite number, got NaN; the sample is
/// refused and the controller's state is unchanged`; the empty string if the last step was
/// not refused.
///
/// # Safety
///
/// `c` is a live controller (or null: `ST_STATUS_NULL`); `error` is null or points to
/// `error_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_error(
    c: *mut StController,
    error: *mut c_char,
    error_len: usize,
) -> StStatus {
    // SAFETY: the caller's promise on `c`.
    let Some(c) = (unsafe { controller(c) }) else {
        return StStatus::Null;
    };
    let message = c.refused.map(|r| r.to_string()).unwrap_or_default();
    write_message(error, error_len, &message);
    StStatus::Ok
}

/// What the controller's last step computed, and its state after it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StState {
    /// The torque of the last step (N·m).
    pub u: f64,
    /// Its tracking error `e` (rad).
    pub e: f64,
    /// Its `e_dot` (rad/s).
    pub e_dot: f64,
    /// Its sliding variable `zeta` (rad/s).
    pub zeta: f64,
    /// Its estimate `f_hat` (rad/s²): the network's, or the nominal model's.
    pub f_hat: f64,
    /// The super-twisting integral `v` (0 for first-order laws).
    pub v: f64,
    /// Samples stepped since creation or the last reset.
    pub samples: u64,
    /// Neurons of the network (0 without one).
    pub neurons: usize,
}

/// The controller's last output and state.
///
/// # Safety
///
/// `c` is a live controller; `state` points to a writable `StState` (either null: `ST_STATUS_NULL`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_state(
    c: *mut StController,
    state: *mut StState,
) -> StStatus {
    // SAFETY: the caller's promise on `c`.
    let Some(c) = (unsafe { controller(c) }) else {
        return StStatus::Null;
    };
    if state.is_null() {
        return StStatus::Null;
    }
    let (last, now) = (c.stepped.last(), c.stepped.state());
    let s = StState {
        u: last.u,
        e: last.e,
        e_dot: last.e_dot,
        zeta: last.zeta,
        f_hat: last.f_hat,
        v: now.integral(),
        samples: c.stepped.samples(),
        neurons: now.network().map_or(0, |n| n.weights.len()),
    };
    // SAFETY: `state` is not null and, as documented, writable.
    unsafe { *state = s };
    StStatus::Ok
}

/// Copies the network's weights, widths and centers (on `e`, then on `e_dot`) into the
/// arrays given (each null, or of `neurons` doubles, `StState.neurons`). `ST_STATUS_INVALID` if the
/// controller has no network or `neurons` is not its size.
///
/// # Safety
///
/// `c` is a live controller; each array is null or points to `neurons` writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_network(
    c: *mut StController,
    neurons: usize,
    weights: *mut f64,
    widths: *mut f64,
    centers_e: *mut f64,
    centers_e_dot: *mut f64,
) -> StStatus {
    // SAFETY: the caller's promise on `c`.
    let Some(c) = (unsafe { controller(c) }) else {
        return StStatus::Null;
    };
    let Some(net) = c.stepped.state().network() else {
        return StStatus::Invalid;
    };
    if net.weights.len() != neurons {
        return StStatus::Invalid;
    }
    for (to, from) in [
        (weights, &net.weights),
        (widths, &net.widths),
        (centers_e, &net.centers[0]),
        (centers_e_dot, &net.centers[1]),
    ] {
        if !to.is_null() {
            // SAFETY: `to` is not null and, as documented, holds `neurons` writable doubles,
            // which is `from.len()`.
            unsafe { std::ptr::copy_nonoverlapping(from.as_ptr(), to, neurons) };
        }
    }
    StStatus::Ok
}

/// Back to the state at `t = 0`.
///
/// # Safety
///
/// `c` is a live controller (or null: `ST_STATUS_NULL`).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_reset(c: *mut StController) -> StStatus {
    // SAFETY: the caller's promise on `c`.
    let Some(c) = (unsafe { controller(c) }) else {
        return StStatus::Null;
    };
    c.stepped.reset();
    c.refused = None;
    StStatus::Ok
}

/// Frees a controller (null is ignored).
///
/// # Safety
///
/// `c` is null or a live controller, not used again after this call.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn st_controller_free(c: *mut StController) {
    if !c.is_null() {
        // SAFETY: `c` came from `Box::into_raw` in `st_controller_new` and, as documented,
        // is freed once.
        drop(unsafe { Box::from_raw(c) });
    }
}

/// The library's version, a static NUL-terminated string.
#[unsafe(no_mangle)]
pub extern "C" fn st_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}
