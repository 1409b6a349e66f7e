//! The C API from Rust, as C calls it: errors are codes and one-line messages, never a crash;
//! a controller steps as the simulator's does; state, network, reset and free.
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char};
use supertwist::{
    StController, StState, StStatus, st_controller_error, st_controller_free,
    st_controller_network, st_controller_new, st_controller_reset, st_controller_state,
    st_controller_step,
};

const EXAMPLE: &str = include_str!("../examples/paper-joint2-rbf-sta.toml");

fn new(text: &str) -> (StStatus, *mut StController, String) {
    let text = CString::new(text).unwrap();
    let mut out = std::ptr::null_mut();
    let mut error = [0 as c_char; 256];
    // SAFETY: a NUL-terminated string, a writable pointer, a buffer of its length.
    let status =
        unsafe { st_controller_new(text.as_ptr(), &mut out, error.as_mut_ptr(), error.len()) };
    // SAFETY: the library NUL-terminates what it writes, and the buffer starts zeroed.
    let message = unsafe { CStr::from_ptr(error.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    (status, out, message)
}

#[test]
fn bad_parameters_are_a_code_and_the_key_path() {
    let (status, c, message) = new(&EXAMPLE.replace("lambda2 = 110.0", "lambda2 = -1.0"));
    assert_eq!(status, StStatus::Invalid);
    assert!(c.is_null());
    // The message docs/c-api.md shows is the one a C program gets.
    let doc = include_str!("../../../docs/c-api.md");
    let shown = doc
        .split("with the one-line message in `error`")
        .nth(1)
        .and_then(|rest| rest.split("e.g. `").nth(1))
        .and_then(|rest| rest.split('`').next())
        .expect("docs/c-api.md shows an example message");
    assert_eq!(message, shown);
    assert!(
        message.contains("joints[0].controllers[0].lambda2"),
        "{message}"
    );
    let (status, _, message) = new("not toml [");
    assert_eq!(status, StStatus::Invalid);
    assert!(!message.is_empty());
    // A message longer than the buffer is cut, NUL-terminated.
    let long = EXAMPLE.replace("eta_w = 0.001", "eta_w = 0.0");
    let text = CString::new(long).unwrap();
    let mut out = std::ptr::null_mut();
    let mut small = [1 as c_char; 8];
    // SAFETY: as in `new`, with an 8-byte buffer.
    let status =
        unsafe { st_controller_new(text.as_ptr(), &mut out, small.as_mut_ptr(), small.len()) };
    assert_eq!(status, StStatus::Invalid);
    assert_eq!(small[7], 0);
    // Null pointers are refused, not followed.
    // SAFETY: null is what the functions check for.
    unsafe {
        assert_eq!(
            st_controller_new(std::ptr::null(), &mut out, std::ptr::null_mut(), 0),
            StStatus::Null
        );
        let mut u = 0.0;
        assert_eq!(
            st_controller_step(std::ptr::null_mut(), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, &mut u),
            StStatus::Null
        );
        assert_eq!(st_controller_reset(std::ptr::null_mut()), StStatus::Null);
        st_controller_free(std::ptr::null_mut());
    }
}

#[test]
fn a_controller_steps_reads_back_and_resets() {
    let (status, c, message) = new(EXAMPLE);
    assert_eq!(status, StStatus::Ok, "{message}");
    let mut first = [0.0; 3];
    // SAFETY: `c` is live until freed below, used by this thread only.
    unsafe {
        for (k, u) in first.iter_mut().enumerate() {
            assert_eq!(
                st_controller_step(c, 0.3, 0.0, 0.0, 0.01 * k as f64, 0.0, 0.0, u),
                StStatus::Ok
            );
        }
        let mut s = StState::default();
        assert_eq!(st_controller_state(c, &mut s), StStatus::Ok);
        assert_eq!((s.samples, s.neurons, s.u), (3, 9, first[2]));
        assert!(s.v > 0.0);
        let mut w = [0.0; 9];
        let mut b = [0.0; 9];
        assert_eq!(
            st_controller_network(
                c,
                9,
                w.as_mut_ptr(),
                b.as_mut_ptr(),
                std::ptr::null_mut(),
                std::ptr::null_mut()
            ),
            StStatus::Ok
        );
        assert!(b.iter().all(|&x| x > 0.0) && w != [0.0; 9]);
        assert_eq!(
            st_controller_network(
                c,
                8,
                w.as_mut_ptr(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null_mut()
            ),
            StStatus::Invalid
        );
        assert_eq!(st_controller_reset(c), StStatus::Ok);
        let mut again = 0.0;
        st_controller_step(c, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, &mut again);
        assert_eq!(again, first[0], "a reset controller starts over");
        st_controller_free(c);
    }
}

/// The last refusal's message, through `st_controller_error`.
fn refusal(c: *mut StController) -> String {
    let mut error = [0 as c_char; 256];
    // SAFETY: `c` is live; a buffer of its length.
    let status = unsafe { st_controller_error(c, error.as_mut_ptr(), error.len()) };
    assert_eq!(status, StStatus::Ok);
    // SAFETY: NUL-terminated by the library.
    unsafe { CStr::from_ptr(error.as_ptr()) }
        .to_string_lossy()
        .into_owned()
}

/// A non-finite measurement or reference is refused with its name, `*u` is left alone, and
/// the network's state is untouched: the next good sample gives the torque of a controller
/// that never saw the bad one, bit for bit. Gains that overflow the torque are refused the
/// same way, never returned as an infinite torque.
#[test]
fn a_non_finite_sample_is_refused_and_poisons_nothing() {
    let (_, c, _) = new(EXAMPLE);
    let (_, clean, _) = new(EXAMPLE);
    // SAFETY: both live until freed below, used by this thread only.
    unsafe {
        let mut u = 0.0;
        for k in 0..50 {
            let theta = 0.004 * k as f64;
            assert_eq!(
                st_controller_step(c, 0.3, 0.0, 0.0, theta, 0.1, 0.0, &mut u),
                StStatus::Ok
            );
            assert_eq!(
                st_controller_step(clean, 0.3, 0.0, 0.0, theta, 0.1, 0.0, &mut u),
                StStatus::Ok
            );
        }
        assert_eq!(refusal(c), "");
        for (i, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
            .into_iter()
            .enumerate()
        {
            let mut inputs = [0.3, 0.0, 0.0, 0.2, 0.1, 0.0];
            inputs[(i * 2 + 3) % 6] = bad;
            let [r, rd, rdd, th, thd, phi] = inputs;
            let mut u = 7.0;
            assert_eq!(
                st_controller_step(c, r, rd, rdd, th, thd, phi, &mut u),
                StStatus::Refused
            );
            assert_eq!(u, 7.0, "*u is not written");
            let why = refusal(c);
            let name = ["r", "r_dot", "r_ddot", "theta", "theta_dot", "phi"][(i * 2 + 3) % 6];
            assert!(
                why.starts_with(&format!("{name}: must be a finite number")),
                "{why}"
            );
        }
        let mut s = StState::default();
        st_controller_state(c, &mut s);
        assert_eq!(s.samples, 50);
        let (mut a, mut b) = (0.0, 0.0);
        assert_eq!(
            st_controller_step(c, 0.3, 0.0, 0.0, 0.2, 0.1, 0.0, &mut a),
            StStatus::Ok
        );
        assert_eq!(
            st_controller_step(clean, 0.3, 0.0, 0.0, 0.2, 0.1, 0.0, &mut b),
            StStatus::Ok
        );
        assert_eq!(a.to_bits(), b.to_bits());
        assert!(a.is_finite());
        assert_eq!(refusal(c), "", "a good step clears the refusal");
        st_controller_free(c);
        st_controller_free(clean);
    }
    let (status, big, message) = new(&EXAMPLE.replace("lambda2 = 110.0", "lambda2 = 1e300"));
    assert_eq!(status, StStatus::Ok, "{message}");
    // SAFETY: live until freed below.
    unsafe {
        let mut u = 7.0;
        let mut refused = false;
        for k in 0..20 {
            match st_controller_step(big, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, &mut u) {
                StStatus::Ok => assert!(u.is_finite(), "sample {k}: {u}"),
                StStatus::Refused => {
                    refused = true;
                    assert!(refusal(big).contains("diverges"), "{}", refusal(big));
                }
                other => panic!("{other:?}"),
            }
        }
        assert!(refused, "a torque of order 1e300 is refused");
        st_controller_free(big);
    }
}
