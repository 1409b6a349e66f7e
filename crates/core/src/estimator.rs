use crate::error::{ConfigError, positive, single};
use crate::math::signed_sqrt;
use crate::scalar::{exp, sqrt};
use crate::{Float, Lanes, Real};

/// A velocity estimator fed one (quantized) angle per sample, computing in `T` (`f64`, or
/// `f32` after `to_f32`).
///
/// ```
/// use supertwist_core::{FilteredDifference, VelocityEstimator};
///
/// let est = FilteredDifference::try_new(50.0, 1e-3).unwrap();
/// let mut s = est.initial_state();
/// let v: Vec<f64> = (0..2000).map(|k| est.update(&mut s, 2.0 * k as f64 * 1e-3)).collect();
/// assert!((v[1999] - 2.0).abs() < 1e-9); // a ramp of 2 rad/s, once the filter has settled
/// ```
pub trait VelocityEstimator<T: Float = f64> {
    /// What the estimator remembers between samples.
    type State;
    /// The state before the first sample.
    fn initial_state(&self) -> Self::State;
    /// Takes the angle `y_k` (rad) and returns the velocity estimate at `t_k` (rad/s).
    fn update(&self, state: &mut Self::State, y: T) -> T;
}

/// First-order low-pass of the backward difference (docs/spec.md §2):
/// `v_k = a v_{k-1} + (1 - a)(y_k - y_{k-1})/Ts`, `a = exp(-2π f_c Ts)`, `v_0 = 0`; in `f64`,
/// in [`Lanes`] for a batch of runs, or in `f32` ([`FilteredDifference::to_f32`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilteredDifference<T = f64> {
    a: T,
    inv_ts: T,
}

/// State of a [`FilteredDifference`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FilteredDifferenceState<T = f64> {
    previous: Option<T>,
    v: T,
}

impl FilteredDifference {
    /// The filters of `N` runs in lanes.
    pub fn gather<const N: usize>(filters: [&Self; N]) -> FilteredDifference<Lanes<N>> {
        FilteredDifference {
            a: Lanes::from_fn(|i| filters[i].a),
            inv_ts: Lanes::from_fn(|i| filters[i].inv_ts),
        }
    }
}

impl<T: Real> FilteredDifference<T> {
    /// The state before the first sample.
    pub fn start(&self) -> FilteredDifferenceState<T> {
        FilteredDifferenceState {
            previous: None,
            v: T::splat(0.0),
        }
    }

    /// [`VelocityEstimator::update`] in number type `T`.
    #[inline(always)]
    pub fn step(&self, s: &mut FilteredDifferenceState<T>, y: T) -> T {
        if let Some(previous) = s.previous {
            s.v = self.a * s.v + (T::splat(1.0) - self.a) * (y - previous) * self.inv_ts;
        }
        s.previous = Some(y);
        s.v
    }
}

impl FilteredDifference {
    /// Corner `cutoff_hz` in Hz, strictly between 0 and the Nyquist frequency `1/(2 ts)`.
    pub fn try_new(cutoff_hz: f64, ts: f64) -> Result<Self, ConfigError> {
        let ts = positive("Ts", ts)?;
        let fc = positive("cutoff_hz", cutoff_hz)?;
        if fc >= 0.5 / ts {
            return Err(ConfigError::AboveNyquist("cutoff_hz"));
        }
        Ok(FilteredDifference {
            a: exp(-2.0 * core::f64::consts::PI * fc * ts),
            inv_ts: 1.0 / ts,
        })
    }

    /// The same filter in `f32` (`a` and `1/Ts` rounded to the nearest `f32`).
    pub fn to_f32(&self) -> Result<FilteredDifference<f32>, ConfigError> {
        Ok(FilteredDifference {
            a: single("cutoff_hz", self.a)?,
            inv_ts: single("Ts", self.inv_ts)?,
        })
    }
}

impl<T: Float> VelocityEstimator<T> for FilteredDifference<T> {
    type State = FilteredDifferenceState<T>;

    fn initial_state(&self) -> Self::State {
        FilteredDifferenceState::default()
    }

    #[inline]
    fn update(&self, s: &mut Self::State, y: T) -> T {
        self.step(s, y)
    }
}

/// First-order robust exact differentiator (Levant 1998), forward Euler at `Ts`:
///
/// `z0' = -1.5 L^½ |z0 - y|^½ sign(z0 - y) + z1`, `z1' = -1.1 L sign(z0 - y)`,
///
/// `z0 = y_0`, `z1 = 0` at start; the estimate at `t_k` is `z1_k`, and the step to `k + 1` uses
/// `y_k`. `L` (rad/s²) bounds the signal's second derivative. In `f64`, or in `f32`
/// ([`Levant::to_f32`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Levant<T = f64> {
    lipschitz: T,
    sqrt_l: T,
    ts: T,
}

/// State `(z0, z1)` of a [`Levant`] differentiator.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LevantState<T = f64> {
    started: bool,
    /// Estimate of the signal.
    pub z0: T,
    /// Estimate of its derivative.
    pub z1: T,
}

impl Levant {
    /// Lipschitz constant `lipschitz > 0` of the derivative, sample time `ts > 0`.
    pub fn try_new(lipschitz: f64, ts: f64) -> Result<Self, ConfigError> {
        let lipschitz = positive("lipschitz", lipschitz)?;
        Ok(Levant {
            lipschitz,
            sqrt_l: sqrt(lipschitz),
            ts: positive("Ts", ts)?,
        })
    }

    /// The same differentiator in `f32`.
    pub fn to_f32(&self) -> Result<Levant<f32>, ConfigError> {
        Ok(Levant {
            lipschitz: single("lipschitz", self.lipschitz)?,
            sqrt_l: single("lipschitz", self.sqrt_l)?,
            ts: single("Ts", self.ts)?,
        })
    }
}

impl<T: Float> VelocityEstimator<T> for Levant<T> {
    type State = LevantState<T>;

    fn initial_state(&self) -> Self::State {
        LevantState::default()
    }

    #[inline]
    fn update(&self, s: &mut Self::State, y: T) -> T {
        if !s.started {
            *s = LevantState {
                started: true,
                z0: y,
                z1: T::splat(0.0),
            };
        }
        let estimate = s.z1;
        let d = s.z0 - y;
        s.z0 = s.z0 + self.ts * (T::splat(-1.5) * self.sqrt_l * signed_sqrt(d) + s.z1);
        s.z1 = s.z1 + self.ts * (T::splat(-1.1) * self.lipschitz * d.sign());
        estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filtered_difference_refuses_a_corner_above_nyquist() {
        assert_eq!(
            FilteredDifference::try_new(500.0, 1e-3),
            Err(ConfigError::AboveNyquist("cutoff_hz"))
        );
        assert!(FilteredDifference::try_new(499.0, 1e-3).is_ok());
    }

    #[test]
    fn filtered_difference_starts_at_zero_then_filters_the_difference() {
        let est = FilteredDifference::try_new(50.0, 1e-3).unwrap();
        let a = (-2.0 * core::f64::consts::PI * 50.0 * 1e-3).exp();
        let mut s = est.initial_state();
        assert_eq!(est.update(&mut s, 0.3), 0.0);
        let v1 = est.update(&mut s, 0.301);
        assert!((v1 - (1.0 - a) * 1.0).abs() < 1e-12);
    }

    #[test]
    fn levant_tracks_a_sine_derivative() {
        let ts = 1e-4;
        let est = Levant::try_new(2.0, ts).unwrap();
        let mut s = est.initial_state();
        let mut worst: f64 = 0.0;
        for k in 0..100_000 {
            let t = k as f64 * ts;
            let v = est.update(&mut s, t.sin());
            if t > 5.0 {
                worst = worst.max((v - t.cos()).abs());
            }
        }
        assert!(worst < 0.02, "worst derivative error {worst}");
    }
}
