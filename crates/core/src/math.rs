//! The few elementary functions the controllers need, from the platform's libm when `std` is
//! on and from the pure-Rust `libm` crate on a bare board.

/// `sign(x)` with `sign(0) = 0` (SPEC §3), unlike `f64::signum`.
#[inline(always)]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn sqrt(x: f64) -> f64 {
    x.sqrt()
}

#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

#[cfg(feature = "std")]
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    x.exp()
}

#[cfg(not(feature = "std"))]
#[inline(always)]
pub(crate) fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// `sqrt(|x|) sign(x)`, the super-twisting's continuous term.
#[inline(always)]
pub(crate) fn signed_sqrt(x: f64) -> f64 {
    sqrt(x.abs()) * sign(x)
}
