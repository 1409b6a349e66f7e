//! The C API from Rust, as C calls it: errors are codes and one-line messages, never a crash;
//! a controller steps as the simulator's does; state, network, reset and free.
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char};
use supertwist::{
    StController, StState, StStatus, st_controller_free, st_controller_network, st_controller_new,
    st_controller_reset, st_controller_state, st_controller_step,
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
