use crate::error::SimError;
use core::f64::consts::PI;
use supertwist_core::{
    FilteredDifference, FilteredDifferenceState, Levant, LevantState, Measured, Real,
    VelocityEstimator,
};

/// How the motor rate is estimated from the quantized motor angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum VelocityModel {
    /// `v_k = a v_{k-1} + (1-a)(y_k - y_{k-1})/Ts`, corner `cutoff_hz`.
    FilteredDifference {
        /// Corner (Hz), below Nyquist.
        cutoff_hz: f64,
    },
    /// First-order Levant differentiator with Lipschitz constant `lipschitz` (rad/s²).
    Levant {
        /// Bound on the angle's second derivative.
        lipschitz: f64,
    },
}

/// What the controller sees of the plant (docs/spec.md §2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sensor {
    /// The true `theta, theta_dot, phi`.
    Ideal,
    /// Both angles quantized to `2π / counts_per_rev` (round half away from zero); the motor
    /// rate estimated from the quantized motor angle.
    Encoder {
        /// Counts per revolution (> 0).
        counts_per_rev: u32,
        /// The rate estimator.
        velocity: VelocityModel,
    },
}

impl Sensor {
    /// The sensor's state for one run at sample time `ts`.
    pub fn start(&self, ts: f64) -> Result<SensorState, SimError> {
        Ok(match *self {
            Sensor::Ideal => SensorState::Ideal,
            Sensor::Encoder {
                counts_per_rev,
                velocity,
            } => {
                if counts_per_rev == 0 {
                    return Err(SimError::invalid(
                        "counts_per_rev",
                        "must be a whole number >= 1",
                    ));
                }
                let q = 2.0 * PI / counts_per_rev as f64;
                match velocity {
                    VelocityModel::FilteredDifference { cutoff_hz } => {
                        let f = FilteredDifference::try_new(cutoff_hz, ts)?;
                        SensorState::Filtered(q, f, f.initial_state())
                    }
                    VelocityModel::Levant { lipschitz } => {
                        let l = Levant::try_new(lipschitz, ts)?;
                        SensorState::Levant(q, l, l.initial_state())
                    }
                }
            }
        })
    }
}

/// A sensor during one run.
#[derive(Clone, Copy, Debug)]
pub enum SensorState {
    /// Ideal.
    Ideal,
    /// Encoder of quantum `q` (rad) with a filtered difference.
    Filtered(f64, FilteredDifference, FilteredDifferenceState),
    /// Encoder of quantum `q` (rad) with a Levant differentiator.
    Levant(f64, Levant, LevantState),
}

/// `angle` to the nearest multiple of `q`, ties away from zero.
#[inline(always)]
pub(crate) fn quantize<T: Real>(angle: T, q: T) -> T {
    (angle / q).round() * q
}

impl SensorState {
    /// Reads the plant's `[theta, theta_dot, phi, phi_dot]`.
    #[inline(always)]
    pub fn measure(&mut self, y: &[f64; 4]) -> Measured {
        match self {
            SensorState::Ideal => Measured {
                theta: y[0],
                theta_dot: y[1],
                phi: y[2],
            },
            SensorState::Filtered(q, f, s) => {
                let theta = quantize(y[0], *q);
                Measured {
                    theta,
                    theta_dot: f.update(s, theta),
                    phi: quantize(y[2], *q),
                }
            }
            SensorState::Levant(q, l, s) => {
                let theta = quantize(y[0], *q);
                Measured {
                    theta,
                    theta_dot: l.update(s, theta),
                    phi: quantize(y[2], *q),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encoder_rounds_to_the_nearest_count_and_ties_away_from_zero() {
        let q = 2.0 * PI / 4096.0;
        let mut s = Sensor::Encoder {
            counts_per_rev: 4096,
            velocity: VelocityModel::FilteredDifference { cutoff_hz: 50.0 },
        }
        .start(1e-3)
        .unwrap();
        let m = s.measure(&[0.4 * q, 0.0, -2.5 * q, 0.0]);
        assert_eq!(m.theta, 0.0);
        assert_eq!(m.phi, -3.0 * q);
        let m = s.measure(&[0.6 * q, 0.0, 1.49 * q, 0.0]);
        assert_eq!(m.theta, q);
        assert_eq!(m.phi, q);
    }

    #[test]
    fn zero_counts_is_refused() {
        let e = Sensor::Encoder {
            counts_per_rev: 0,
            velocity: VelocityModel::Levant { lipschitz: 1.0 },
        }
        .start(1e-3)
        .unwrap_err();
        assert_eq!(e.parameter(), "counts_per_rev");
    }
}
