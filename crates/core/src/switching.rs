use crate::error::{ConfigError, non_negative};
use crate::math::signed_sqrt;
use crate::{Lanes, Real};

/// The robust term `u_swi` of a sliding-mode law; the gains are `f64`, or [`Lanes`] of them
/// for a batch of runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switching<T = f64> {
    /// Super-twisting (paper 2.7): `u_swi = lambda1 sqrt|zeta| sign(zeta) + v`,
    /// `v_dot = lambda2 sign(zeta)`. `lambda1` in (rad/s)^½/s, `lambda2` in rad/s³.
    SuperTwisting {
        /// Gain of the continuous term.
        lambda1: T,
        /// Gain of the integrated discontinuous term.
        lambda2: T,
    },
    /// First-order sliding mode: `u_swi = K sign(zeta)`, `K` in rad/s².
    FirstOrder {
        /// The switching gain `K`.
        gain: T,
    },
}

impl Switching {
    /// Super-twisting gains, each finite and `>= 0`.
    pub fn super_twisting(lambda1: f64, lambda2: f64) -> Result<Self, ConfigError> {
        Ok(Switching::SuperTwisting {
            lambda1: non_negative("lambda1", lambda1)?,
            lambda2: non_negative("lambda2", lambda2)?,
        })
    }

    /// First-order gain `K`, finite and `>= 0`.
    pub fn first_order(gain: f64) -> Result<Self, ConfigError> {
        Ok(Switching::FirstOrder {
            gain: non_negative("K", gain)?,
        })
    }

    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        match *self {
            Switching::SuperTwisting { lambda1, lambda2 } => {
                Self::super_twisting(lambda1, lambda2).map(drop)
            }
            Switching::FirstOrder { gain } => Self::first_order(gain).map(drop),
        }
    }

    /// The laws of `N` runs in lanes, if they are all of one family.
    pub fn gather<const N: usize>(laws: [&Self; N]) -> Option<Switching<Lanes<N>>> {
        let first = **laws.first()?;
        let (mut a, mut b) = ([0.0; N], [0.0; N]);
        for (i, law) in laws.iter().enumerate() {
            match (first, **law) {
                (
                    Switching::SuperTwisting { .. },
                    Switching::SuperTwisting { lambda1, lambda2 },
                ) => {
                    (a[i], b[i]) = (lambda1, lambda2);
                }
                (Switching::FirstOrder { .. }, Switching::FirstOrder { gain }) => a[i] = gain,
                _ => return None,
            }
        }
        Some(match first {
            Switching::SuperTwisting { .. } => Switching::SuperTwisting {
                lambda1: Lanes(a),
                lambda2: Lanes(b),
            },
            Switching::FirstOrder { .. } => Switching::FirstOrder { gain: Lanes(a) },
        })
    }
}

impl<T: Real> Switching<T> {
    /// `u_swi` (rad/s²) from `zeta` and the integral state `v`.
    #[inline(always)]
    pub fn term(&self, zeta: T, v: T) -> T {
        match *self {
            Switching::SuperTwisting { lambda1, .. } => lambda1 * signed_sqrt(zeta) + v,
            Switching::FirstOrder { gain } => gain * zeta.sign(),
        }
    }

    /// `v_{k+1} = v_k + Ts lambda2 sign(zeta_k)` (forward Euler; 0 for first-order laws).
    #[inline(always)]
    pub fn integrate(&self, v: T, zeta: T, ts: T) -> T {
        match *self {
            Switching::SuperTwisting { lambda2, .. } => v + ts * lambda2 * zeta.sign(),
            Switching::FirstOrder { .. } => v,
        }
    }

    /// Whether this is super-twisting rather than first-order switching.
    pub fn is_super_twisting(&self) -> bool {
        matches!(self, Switching::SuperTwisting { .. })
    }
}
