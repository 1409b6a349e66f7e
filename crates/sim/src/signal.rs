use crate::error::{SimError, finite, non_negative, positive};
use core::f64::consts::PI;

/// A torque signal for open-loop runs (N·m), to hold the plant model against a recorded
/// experiment or to excite it.
#[derive(Clone, Debug, PartialEq)]
pub enum Signal {
    /// `offset + amplitude` for `t >= start`, `offset` before.
    Step {
        /// Height (N·m).
        amplitude: f64,
        /// Added throughout (N·m).
        offset: f64,
        /// Switch-on time (s).
        start: f64,
    },
    /// `offset + amplitude sin(2π f (t - start))` for `t >= start`.
    Sine {
        /// Amplitude (N·m).
        amplitude: f64,
        /// Added throughout (N·m).
        offset: f64,
        /// Start time (s).
        start: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// Linear chirp: instantaneous frequency from `f0` to `f1` over `sweep`, then `f1`.
    Chirp {
        /// Amplitude (N·m).
        amplitude: f64,
        /// Added throughout (N·m).
        offset: f64,
        /// Start time (s).
        start: f64,
        /// Start frequency (Hz).
        f0: f64,
        /// End frequency (Hz).
        f1: f64,
        /// Sweep time (s).
        sweep: f64,
    },
    /// Samples `(t_i, u_i)` with strictly increasing `t_i`: zero-order hold of the last
    /// sample at or before `t` (or linear between neighbours); `u_0` before `t_0`, the last
    /// value after the end.
    Samples {
        /// Times (s).
        t: Vec<f64>,
        /// Torques (N·m).
        u: Vec<f64>,
        /// Linear interpolation instead of hold.
        linear: bool,
    },
}

impl Signal {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), SimError> {
        match self {
            Signal::Step {
                amplitude,
                offset,
                start,
            } => {
                finite("amplitude", *amplitude)?;
                finite("offset", *offset)?;
                non_negative("start", *start)?;
            }
            Signal::Sine {
                amplitude,
                offset,
                start,
                frequency,
            } => {
                finite("amplitude", *amplitude)?;
                finite("offset", *offset)?;
                non_negative("start", *start)?;
                positive("frequency_hz", *frequency)?;
            }
            Signal::Chirp {
                amplitude,
                offset,
                start,
                f0,
                f1,
                sweep,
            } => {
                finite("amplitude", *amplitude)?;
                finite("offset", *offset)?;
                non_negative("start", *start)?;
                non_negative("f0_hz", *f0)?;
                non_negative("f1_hz", *f1)?;
                positive("sweep_time", *sweep)?;
            }
            Signal::Samples { t, u, .. } => {
                if t.is_empty() || t.len() != u.len() {
                    return Err(SimError::invalid(
                        "file",
                        "needs at least one row, with one u per t",
                    ));
                }
                if let Some(x) = t.iter().chain(u).find(|x| !x.is_finite()) {
                    return Err(SimError::invalid(
                        "file",
                        format!("holds a non-finite number {x}"),
                    ));
                }
                for (i, w) in t.windows(2).enumerate() {
                    if w[1] <= w[0] {
                        return Err(SimError::invalid(
                            "file",
                            format!(
                                "t must increase strictly: row {} has t = {} after {}",
                                i + 2,
                                w[1],
                                w[0]
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// The torque at `t`; `cursor` remembers where the last look-up ended (times only grow
    /// within a run, so a look-up is amortized O(1)).
    #[inline]
    pub fn at(&self, t: f64, cursor: &mut usize) -> f64 {
        match self {
            Signal::Step {
                amplitude,
                offset,
                start,
            } => offset + if t >= *start { *amplitude } else { 0.0 },
            Signal::Sine {
                amplitude,
                offset,
                start,
                frequency,
            } => {
                let tau = t - start;
                offset
                    + if tau >= 0.0 {
                        amplitude * (2.0 * PI * frequency * tau).sin()
                    } else {
                        0.0
                    }
            }
            Signal::Chirp {
                amplitude,
                offset,
                start,
                f0,
                f1,
                sweep,
            } => {
                let tau = t - start;
                if tau < 0.0 {
                    return *offset;
                }
                let s = tau.min(*sweep);
                let mut cycles = f0 * s + (f1 - f0) * s * s / (2.0 * sweep);
                if tau > *sweep {
                    cycles += f1 * (tau - sweep);
                }
                offset + amplitude * (2.0 * PI * cycles).sin()
            }
            Signal::Samples { t: ts, u, linear } => {
                let n = ts.len();
                if *cursor >= n || ts[*cursor] > t {
                    *cursor = 0;
                }
                while *cursor + 1 < n && ts[*cursor + 1] <= t + 1e-12 {
                    *cursor += 1;
                }
                let i = *cursor;
                if t < ts[0] {
                    u[0]
                } else if *linear && i + 1 < n {
                    let w = (t - ts[i]) / (ts[i + 1] - ts[i]);
                    u[i] + w * (u[i + 1] - u[i])
                } else {
                    u[i]
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_hold_or_interpolate() {
        let s = Signal::Samples {
            t: vec![0.0, 1.0, 2.0],
            u: vec![1.0, 3.0, -1.0],
            linear: false,
        };
        let mut c = 0;
        let held: Vec<f64> = [0.0, 0.5, 1.0, 1.5, 2.5]
            .iter()
            .map(|&t| s.at(t, &mut c))
            .collect();
        assert_eq!(held, [1.0, 1.0, 3.0, 3.0, -1.0]);
        let s = Signal::Samples {
            t: vec![0.0, 1.0, 2.0],
            u: vec![1.0, 3.0, -1.0],
            linear: true,
        };
        let mut c = 0;
        let lin: Vec<f64> = [0.0, 0.5, 1.0, 1.5, 2.5]
            .iter()
            .map(|&t| s.at(t, &mut c))
            .collect();
        assert_eq!(lin, [1.0, 2.0, 3.0, 1.0, -1.0]);
    }

    #[test]
    fn chirp_sweeps_its_frequency() {
        let s = Signal::Chirp {
            amplitude: 1.0,
            offset: 0.0,
            start: 0.0,
            f0: 1.0,
            f1: 11.0,
            sweep: 10.0,
        };
        // Zero crossings near t = 10 come about every 1/(2·11) s.
        let mut c = 0;
        let dt = 1e-5;
        let xs: Vec<f64> = (0..200_000)
            .map(|k| s.at(9.0 + k as f64 * dt, &mut c))
            .collect();
        let crossings = xs.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
        // Average frequency over [9, 11] is (10 + 11)/2 for the first second and 11 after.
        let want = 2.0 * (10.5 + 11.0);
        assert!(
            (crossings as f64 - want).abs() <= 2.0,
            "{crossings} crossings, want {want}"
        );
    }

    #[test]
    fn samples_must_increase() {
        let s = Signal::Samples {
            t: vec![0.0, 1.0, 1.0],
            u: vec![0.0; 3],
            linear: false,
        };
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("row 3"), "{e}");
    }
}
