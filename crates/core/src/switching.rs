use crate::error::{ConfigError, non_negative};
use crate::math::{sign, signed_sqrt};

/// The robust term `u_swi` of a sliding-mode law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Switching {
    /// Super-twisting (paper 2.7): `u_swi = lambda1 sqrt|zeta| sign(zeta) + v`,
    /// `v_dot = lambda2 sign(zeta)`. `lambda1` in (rad/s)^½/s, `lambda2` in rad/s³.
    SuperTwisting {
        /// Gain of the continuous term.
        lambda1: f64,
        /// Gain of the integrated discontinuous term.
        lambda2: f64,
    },
    /// First-order sliding mode: `u_swi = K sign(zeta)`, `K` in rad/s².
    FirstOrder {
        /// The switching gain `K`.
        gain: f64,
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

    /// `u_swi` (rad/s²) from `zeta` and the integral state `v`.
    #[inline(always)]
    pub fn term(&self, zeta: f64, v: f64) -> f64 {
        match *self {
            Switching::SuperTwisting { lambda1, .. } => lambda1 * signed_sqrt(zeta) + v,
            Switching::FirstOrder { gain } => gain * sign(zeta),
        }
    }

    /// `v_{k+1} = v_k + Ts lambda2 sign(zeta_k)` (forward Euler; 0 for first-order laws).
    #[inline(always)]
    pub fn integrate(&self, v: f64, zeta: f64, ts: f64) -> f64 {
        match *self {
            Switching::SuperTwisting { lambda2, .. } => v + ts * lambda2 * sign(zeta),
            Switching::FirstOrder { .. } => v,
        }
    }

    /// `"sta"`-style short name of the switching family.
    pub fn is_super_twisting(&self) -> bool {
        matches!(self, Switching::SuperTwisting { .. })
    }
}
