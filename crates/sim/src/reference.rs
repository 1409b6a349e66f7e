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
