use crate::error::{SimError, finite, positive};
use core::f64::consts::PI;

/// The trajectory the motor angle should follow (SPEC §2). Amplitudes in rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reference {
    /// `+A` where `floor(2 f t + 1e-9)` is even, else `-A`; derivatives 0 (jumps are not
    /// differentiated). The paper: `A = 20°`, `f = 0.1 Hz`.
    Square {
        /// `A` (rad).
        amplitude: f64,
        /// `f` (Hz).
        frequency: f64,
    },
    /// `r = A` from `t = 0`.
    Step {
        /// `A` (rad).
        amplitude: f64,
    },
    /// `A sin(2π f t)` with exact derivatives.
    Sine {
        /// `A` (rad).
        amplitude: f64,
        /// `f` (Hz).
        frequency: f64,
    },
}

/// The reference at one sample time ([`Reference::sample`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceSample {
    /// `(r, r_dot, r_ddot)`.
    pub r: (f64, f64, f64),
    /// The segment that holds the time.
    pub segment: u64,
    /// Time since that segment started (s).
    pub since_segment: f64,
}

impl Reference {
    /// Checks amplitude finite and frequency > 0.
    pub fn validate(&self) -> Result<(), SimError> {
        match *self {
            Reference::Square {
                amplitude,
                frequency,
            }
            | Reference::Sine {
                amplitude,
                frequency,
            } => {
                finite("amplitude", amplitude)?;
                positive("frequency_hz", frequency)?;
            }
            Reference::Step { amplitude } => {
                finite("amplitude", amplitude)?;
            }
        }
        Ok(())
    }

    /// `(r, r_dot, r_ddot)` at `t`.
    #[inline]
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        match *self {
            Reference::Square { amplitude, .. } => {
                let r = if self.segment(t).is_multiple_of(2) {
                    amplitude
                } else {
                    -amplitude
                };
                (r, 0.0, 0.0)
            }
            Reference::Step { amplitude } => (amplitude, 0.0, 0.0),
            Reference::Sine {
                amplitude,
                frequency,
            } => {
                let w = 2.0 * PI * frequency;
                let (s, c) = (w * t).sin_cos();
                (amplitude * s, amplitude * w * c, -amplitude * w * w * s)
            }
        }
    }

    /// [`Self::eval`], [`Self::segment`] and the time into that segment, at `t`, with the
    /// segment found once.
    #[inline]
    pub fn sample(&self, t: f64) -> ReferenceSample {
        let segment = self.segment(t);
        let (r, r_dot, r_ddot) = match *self {
            Reference::Square { amplitude, .. } => {
                let r = if segment.is_multiple_of(2) {
                    amplitude
                } else {
                    -amplitude
                };
                (r, 0.0, 0.0)
            }
            _ => self.eval(t),
        };
        ReferenceSample {
            r: (r, r_dot, r_ddot),
            segment,
            since_segment: t - self.segment_start(segment),
        }
    }

    /// Index of the reference segment (interval between jumps) that holds `t`.
    #[inline]
    pub fn segment(&self, t: f64) -> u64 {
        match *self {
            Reference::Square { frequency, .. } => {
                (2.0 * frequency * t + 1e-9).floor().max(0.0) as u64
            }
            Reference::Step { .. } | Reference::Sine { .. } => 0,
        }
    }

    /// Start time (s) of segment `index`.
    #[inline]
    pub fn segment_start(&self, index: u64) -> f64 {
        match *self {
            Reference::Square { frequency, .. } => index as f64 / (2.0 * frequency),
            Reference::Step { .. } | Reference::Sine { .. } => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sample` is `eval`, `segment` and `segment_start` taken together, for every kind,
    /// around the square wave's jumps too.
    #[test]
    fn a_sample_is_eval_segment_and_its_start() {
        let kinds = [
            Reference::Square {
                amplitude: 0.35,
                frequency: 0.1,
            },
            Reference::Step { amplitude: -0.2 },
            Reference::Sine {
                amplitude: 0.3,
                frequency: 0.7,
            },
        ];
        for reference in kinds {
            for k in 0..30_000 {
                let t = k as f64 * 1e-3;
                let at = reference.sample(t);
                let segment = reference.segment(t);
                assert_eq!(at.r, reference.eval(t), "{reference:?} at {t}");
                assert_eq!(at.segment, segment);
                assert_eq!(at.since_segment, t - reference.segment_start(segment));
            }
        }
        let square = kinds[0].sample(5.0);
        assert_eq!(
            (square.r.0, square.segment, square.since_segment),
            (-0.35, 1, 0.0)
        );
    }
}
