//! A controller stepped one sample at a time by a caller outside the simulator (Python, C, a
//! lock-step link): the law, its state, and the one policy every such surface follows for a
//! sample it cannot use.
//!
//! **A sample is refused, never half taken.** An input that is not a finite number (NaN, ±∞)
//! is refused before the law sees it; an update that would make the torque non-finite, or
//! the state non-finite or beyond [`DIVERGENCE_LIMIT`] (what the simulator calls diverged),
//! is refused after it is
//! computed on a spare copy. Either way the caller gets [`Refused`] saying which, and the
//! controller's state is exactly what it was before the call: the next good sample continues
//! as if the bad one had never come. Stepping allocates nothing (the spare state is the
//! controller's own, reused).

use crate::law::{Law, LawState};
use crate::run::DIVERGENCE_LIMIT;
use supertwist_core::{Output, Sample};

/// Why a sample was refused; the controller's state is as before the call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Refused {
    /// An input is not a finite number: its name (`r`, `r_dot`, `r_ddot`, `theta`,
    /// `theta_dot`, `phi`) and value.
    NonFinite {
        /// The input's name.
        input: &'static str,
        /// What it was.
        value: f64,
    },
    /// The update would make the torque non-finite, or the state non-finite or larger than
    /// [`DIVERGENCE_LIMIT`] (the simulator's divergence test): the gains or the inputs drive
    /// the law out of range.
    Diverged {
        /// The torque it would have returned (N·m).
        u: f64,
    },
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refused::NonFinite { input, value } => write!(
                f,
                "{input}: must be a finite number, got {value}; the sample is refused and the \
                 controller's state is unchanged"
            ),
            Refused::Diverged { u } => write!(
                f,
                "the update diverges (torque {u:e}, or a state beyond {DIVERGENCE_LIMIT:e} or not \
                 finite); the sample is refused and the controller's state is unchanged"
            ),
        }
    }
}

impl std::error::Error for Refused {}

/// A [`Law`] with its state, stepped a sample at a time (see the module's policy).
#[derive(Clone, Debug)]
pub struct Stepped {
    law: Law,
    state: LawState,
    spare: LawState,
    last: Output,
    ts: f64,
    samples: u64,
}

impl Stepped {
    /// `law` at `t = 0`, sampled every `ts` seconds.
    pub fn new(law: Law, ts: f64) -> Self {
        let state = law.initial_state();
        Stepped {
            spare: state.clone(),
            state,
            law,
            last: Output::default(),
            ts,
            samples: 0,
        }
    }

    /// One sample: the law's output for `s`, the state advanced; or why the sample is
    /// refused, the state unchanged.
    pub fn step(&mut self, s: &Sample) -> Result<Output, Refused> {
        let out = self.compute(s)?;
        std::mem::swap(&mut self.state, &mut self.spare);
        self.last = out;
        self.samples += 1;
        Ok(out)
    }

    /// What [`Stepped::step`] would return for `s`, the state not advanced (what a simulator
    /// that evaluates outputs more than once per sample calls).
    pub fn peek(&mut self, s: &Sample) -> Result<Output, Refused> {
        self.compute(s)
    }

    /// The update of `s` computed into the spare state, checked.
    fn compute(&mut self, s: &Sample) -> Result<Output, Refused> {
        let inputs = [
            ("r", s.r),
            ("r_dot", s.r_dot),
            ("r_ddot", s.r_ddot),
            ("theta", s.y.theta),
            ("theta_dot", s.y.theta_dot),
            ("phi", s.y.phi),
        ];
        if let Some(&(input, value)) = inputs.iter().find(|(_, v)| !v.is_finite()) {
            return Err(Refused::NonFinite { input, value });
        }
        self.spare.copy_from(&self.state);
        let t = self.samples as f64 * self.ts;
        let out = self.law.update_dispatched(&mut self.spare, s, t);
        let bounded = out.u.is_finite() && self.spare.is_bounded(DIVERGENCE_LIMIT);
        if !bounded {
            return Err(Refused::Diverged { u: out.u });
        }
        Ok(out)
    }

    /// Back to the state at `t = 0`.
    pub fn reset(&mut self) {
        self.state = self.law.initial_state();
        self.last = Output::default();
        self.samples = 0;
    }

    /// The law.
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// The state after the last accepted sample.
    pub fn state(&self) -> &LawState {
        &self.state
    }

    /// The output of the last accepted sample (zeros before the first).
    pub fn last(&self) -> &Output {
        &self.last
    }

    /// The sample time (s).
    pub fn ts(&self) -> f64 {
        self.ts
    }

    /// Samples accepted since the start or the last reset.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use supertwist_core::{Measured, ModelController, NominalModel, StaGains};

    fn sample(theta: f64) -> Sample {
        Sample::regulate(
            0.3,
            Measured {
                theta,
                theta_dot: 0.0,
                phi: 0.0,
            },
        )
    }

    fn sta(lambda2: f64) -> Stepped {
        let gains = StaGains {
            k: 10.0,
            lambda1: 50.0,
            lambda2,
        };
        let model = NominalModel::flexible_joint(0.0637, 4.5, 9.0).unwrap();
        let law = ModelController::sta(gains, model, 1e-3).unwrap();
        Stepped::new(Law::Model(law), 1e-3)
    }

    /// A non-finite input is refused by name and leaves the state as it was: the next good
    /// sample gives the torque it gives on a controller that never saw the bad one.
    #[test]
    fn a_non_finite_input_is_refused_and_changes_nothing() {
        let mut c = sta(300.0);
        let mut clean = sta(300.0);
        for k in 0..20 {
            let y = 0.01 * k as f64;
            c.step(&sample(y)).unwrap();
            clean.step(&sample(y)).unwrap();
        }
        let before = c.state().clone();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let err = c.step(&sample(bad)).unwrap_err();
            assert!(
                matches!(err, Refused::NonFinite { input: "theta", value } if value.to_bits() == bad.to_bits()),
                "{err:?}"
            );
            assert!(
                err.to_string()
                    .starts_with("theta: must be a finite number")
            );
        }
        assert_eq!(c.state(), &before);
        assert_eq!(c.samples(), 20);
        let u = c.step(&sample(0.25)).unwrap().u;
        assert_eq!(u.to_bits(), clean.step(&sample(0.25)).unwrap().u.to_bits());
    }

    /// A gain so large that one sample carries the integral `v` past the divergence limit:
    /// refused as diverging, the state unchanged.
    #[test]
    fn an_update_that_diverges_is_refused_and_changes_nothing() {
        let mut c = sta(1e300);
        let before = c.state().clone();
        let err = c.step(&sample(0.0)).unwrap_err();
        assert!(matches!(err, Refused::Diverged { .. }), "{err}");
        assert_eq!(c.state(), &before);
        assert_eq!(c.samples(), 0);
    }

    fn value() -> impl proptest::strategy::Strategy<Value = f64> {
        use proptest::prelude::*;
        prop_oneof![
            4 => -1.0f64..1.0,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => Just(f64::NEG_INFINITY),
            1 => Just(1e300),
            1 => Just(-1e300),
        ]
    }

    proptest::proptest! {
        /// Whatever samples come, in whatever order: an accepted one returns a finite
        /// torque and leaves a bounded state, a refused one leaves the state exactly as it
        /// was, and the count of samples counts the accepted ones.
        #[test]
        fn no_sequence_of_samples_poisons_the_state(
            samples in proptest::collection::vec(proptest::array::uniform6(value()), 1..60),
            lambda2 in proptest::prop_oneof![proptest::strategy::Just(300.0), proptest::strategy::Just(1e300)],
        ) {
            let mut c = sta(lambda2);
            let mut accepted = 0;
            for [r, r_dot, r_ddot, theta, theta_dot, phi] in samples {
                let s = Sample { r, r_dot, r_ddot, y: Measured { theta, theta_dot, phi } };
                let before = c.state().clone();
                match c.step(&s) {
                    Ok(out) => {
                        accepted += 1;
                        proptest::prop_assert!(out.u.is_finite());
                        proptest::prop_assert!(c.state().is_bounded(DIVERGENCE_LIMIT));
                    }
                    Err(_) => proptest::prop_assert_eq!(c.state(), &before),
                }
            }
            proptest::prop_assert_eq!(c.samples(), accepted);
        }
    }
}
