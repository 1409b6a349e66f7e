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
    /// Both families in one batch of lanes ([`Switching::gather`]): `u_swi = lambda1
    /// sqrt|zeta| sign(zeta) + v + K sign(zeta)`, `v_dot = lambda2 sign(zeta)`, with `K = 0` in
    /// the super-twisting lanes and `lambda1 = lambda2 = 0` in the first-order ones, which
    /// gives each lane its own family's value (up to the sign of a zero).
    Mixed {
        /// `lambda1` of the super-twisting lanes, 0 in the others.
        lambda1: T,
        /// `lambda2` of the super-twisting lanes, 0 in the others.
        lambda2: T,
        /// `K` of the first-order lanes, 0 in the others.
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
            Switching::Mixed {
                lambda1,
                lambda2,
                gain,
            } => Self::super_twisting(lambda1, lambda2).and(Self::first_order(gain).map(drop)),
        }
    }

    /// The laws of `N` runs in lanes: of their family if they share one, else
    /// [`Switching::Mixed`].
    pub fn gather<const N: usize>(laws: [&Self; N]) -> Option<Switching<Lanes<N>>> {
        let first = **laws.first()?;
        let (mut l1, mut l2, mut k) = ([0.0; N], [0.0; N], [0.0; N]);
        let mut families = [false; 2];
        for (i, law) in laws.iter().enumerate() {
            match **law {
                Switching::SuperTwisting { lambda1, lambda2 } => {
                    (l1[i], l2[i]) = (lambda1, lambda2);
                    families[0] = true;
                }
                Switching::FirstOrder { gain } => {
                    k[i] = gain;
                    families[1] = true;
                }
                Switching::Mixed { .. } => return None,
            }
        }
        Some(match (families, first) {
            ([true, true], _) => Switching::Mixed {
                lambda1: Lanes(l1),
                lambda2: Lanes(l2),
                gain: Lanes(k),
            },
            (_, Switching::SuperTwisting { .. }) => Switching::SuperTwisting {
                lambda1: Lanes(l1),
                lambda2: Lanes(l2),
            },
            _ => Switching::FirstOrder { gain: Lanes(k) },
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
            Switching::Mixed { lambda1, gain, .. } => {
                lambda1 * signed_sqrt(zeta) + v + gain * zeta.sign()
            }
        }
    }

    /// `v_{k+1} = v_k + Ts lambda2 sign(zeta_k)` (forward Euler; 0 for first-order laws).
    #[inline(always)]
    pub fn integrate(&self, v: T, zeta: T, ts: T) -> T {
        match *self {
            Switching::SuperTwisting { lambda2, .. } | Switching::Mixed { lambda2, .. } => {
                v + ts * lambda2 * zeta.sign()
            }
            Switching::FirstOrder { .. } => v,
        }
    }

    /// Whether this is super-twisting rather than first-order switching.
    pub fn is_super_twisting(&self) -> bool {
        matches!(self, Switching::SuperTwisting { .. })
    }
}

/// The gains of super-twisting control (`sta`, `rbf-sta`), by name:
/// `zeta = e_dot + k e`, `u_swi = lambda1 sqrt|zeta| sign(zeta) + v`, `v' = lambda2 sign(zeta)`
/// (paper 2.3, 2.7).
///
/// ```
/// use supertwist_core::StaGains;
/// // The paper's joint 1 (section 5), with the slope k the paper does not give.
/// let g = StaGains { k: 10.0, lambda1: 50.0, lambda2: 300.0 };
/// # let _ = g;
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaGains {
    /// Slope of the sliding surface (1/s).
    pub k: f64,
    /// Gain of the continuous term ((rad/s)^½/s).
    pub lambda1: f64,
    /// Gain of the integrated discontinuous term (rad/s³); it must exceed the bound of the
    /// disturbance's derivative for finite-time convergence.
    pub lambda2: f64,
}

/// The gains of first-order sliding-mode control (`smc`, `rbf-smc`), by name:
/// `zeta = e_dot + k e`, `u_swi = gain sign(zeta)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmcGains {
    /// Slope of the sliding surface (1/s).
    pub k: f64,
    /// The switching gain `K` (rad/s²).
    pub gain: f64,
}

impl StaGains {
    pub(crate) fn switching(&self) -> Result<Switching, ConfigError> {
        Switching::super_twisting(self.lambda1, self.lambda2)
    }
}

impl SmcGains {
    pub(crate) fn switching(&self) -> Result<Switching, ConfigError> {
        Switching::first_order(self.gain)
    }
}
