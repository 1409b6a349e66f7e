use crate::error::{SimError, finite, positive};
use core::f64::consts::PI;

/// The trajectory the motor angle should follow (docs/spec.md §2). Amplitudes in rad.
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
        self.sample(t).r
    }

    /// The reference at `t`, the segment that holds `t` and the time into it, the segment
    /// found once.
    #[inline]
    pub fn sample(&self, t: f64) -> ReferenceSample {
        let segment = self.segment(t);
        let r = match *self {
            Reference::Square { amplitude, .. } => {
                let r = if segment.is_multiple_of(2) {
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
        };
        ReferenceSample {
            r,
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

    /// The square wave jumps every half period, with the segment and the time into it
    /// counted from each jump; the sine carries its exact derivatives; a step is constant.
    #[test]
    fn a_sample_gives_the_value_its_segment_and_the_time_into_it() {
        let square = Reference::Square {
            amplitude: 0.35,
            frequency: 0.1,
        };
        for k in 0..30_000 {
            let t = k as f64 * 1e-3;
            let at = square.sample(t);
            let half = (k / 5_000) as u64; // a jump every 5 s
            assert_eq!(at.segment, half, "t = {t}");
            let sign = if half.is_multiple_of(2) { 1.0 } else { -1.0 };
            assert_eq!(at.r, (0.35 * sign, 0.0, 0.0), "t = {t}");
            assert!(
                (at.since_segment - (t - 5.0 * half as f64)).abs() < 1e-12,
                "t = {t}"
            );
        }
        let sine = Reference::Sine {
            amplitude: 0.3,
            frequency: 0.7,
        };
        let w = 2.0 * PI * 0.7;
        for t in [0.0, 0.1, 1.3, 7.77] {
            let at = sine.sample(t);
            let want = (
                0.3 * (w * t).sin(),
                0.3 * w * (w * t).cos(),
                -0.3 * w * w * (w * t).sin(),
            );
            assert!((at.r.0 - want.0).abs() < 1e-15 && (at.r.1 - want.1).abs() < 1e-14);
            assert!((at.r.2 - want.2).abs() < 1e-13);
            assert_eq!((at.segment, at.since_segment), (0, t));
            assert_eq!(sine.eval(t), at.r);
        }
        let step = Reference::Step { amplitude: -0.2 };
        assert_eq!(step.sample(3.0).r, (-0.2, 0.0, 0.0));
    }
}
