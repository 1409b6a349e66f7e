use crate::disturbance::Disturbance;
use crate::error::{SimError, positive};
use crate::integrator::Integrator;
use crate::law::{Law, LawState};
use crate::plant::Plant;
use crate::reference::Reference;
use crate::sensor::Sensor;
use supertwist_core::{Measured, Output};

/// A state or controller value beyond this magnitude ends the run as diverged (docs/spec.md §7).
pub const DIVERGENCE_LIMIT: f64 = 1e6;

/// Everything one closed-loop run needs besides the controller.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Sample time `Ts` (s).
    pub ts: f64,
    /// Number of samples `N = round(duration / Ts)`.
    pub samples: usize,
    /// The true plant.
    pub plant: Plant,
    /// How it is integrated between samples.
    pub integrator: Integrator,
    /// What `theta` should follow.
    pub reference: Reference,
    /// Torque disturbance on the motor.
    pub disturbance: Disturbance,
    /// What the controller sees.
    pub sensor: Sensor,
    /// Symmetric limit on the applied torque (N·m), or none.
    pub torque_limit: Option<f64>,
    /// Whole samples between computing `u_k` and applying it (0 = none).
    pub delay_samples: usize,
}

impl Setup {
    /// Checks what the builders of the parts do not.
    pub fn validate(&self) -> Result<(), SimError> {
        positive("ts", self.ts)?;
        if self.samples == 0 {
            return Err(SimError::invalid(
                "duration",
                "must hold at least one sample",
            ));
        }
        self.reference.validate()?;
        self.disturbance.validate(self.ts, self.samples)?;
        if let Some(limit) = self.torque_limit {
            positive("torque_limit", limit)?;
        }
        self.sensor.start(self.ts)?;
        self.integrator.check(&self.plant)
    }

    /// Checks the setup and a law for it together.
    pub fn validate_with(&self, law: &Law) -> Result<(), SimError> {
        self.validate()?;
        if let Law::OpenLoop { signal, .. } = law {
            signal.validate()?;
        }
        Ok(())
    }
}

/// A setup and a law checked together ([`Setup::validate_with`]): a run that cannot fail to
/// start. [`Checked::simulate`] and [`simulate_checked_batch`] run it without a `Result`;
/// the only way to change one is [`Checked::replace_disturbance`], which checks again.
#[derive(Clone, Debug)]
pub struct Checked {
    setup: Setup,
    law: Law,
}

impl Checked {
    /// `setup` and `law`, if they pass every check [`crate::simulate`] makes.
    pub fn new(setup: Setup, law: Law) -> Result<Self, SimError> {
        setup.validate_with(&law)?;
        Ok(Checked { setup, law })
    }

    /// The setup.
    pub fn setup(&self) -> &Setup {
        &self.setup
    }

    /// The law.
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// The setup and the law.
    pub fn into_parts(self) -> (Setup, Law) {
        (self.setup, self.law)
    }

    /// Replaces the disturbance, if the new one is valid for this setup's sample time and
    /// length (a recorded one must hold a value per sample).
    pub fn replace_disturbance(&mut self, disturbance: Disturbance) -> Result<(), SimError> {
        disturbance.validate(self.setup.ts, self.setup.samples)?;
        self.setup.disturbance = disturbance;
        Ok(())
    }
}

/// What the loop reports of one sample to an [`Observer`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Record {
    /// Sample index `k`.
    pub k: usize,
    /// `t_k = k Ts` (s).
    pub t: f64,
    /// `r, r_dot, r_ddot` at `t_k`.
    pub reference: (f64, f64, f64),
    /// Index of the reference segment of `t_k`.
    pub segment: u64,
    /// Time since that segment started (s).
    pub since_segment: f64,
    /// True `[theta, theta_dot, phi, phi_dot]` at `t_k`.
    pub x: [f64; 4],
    /// What the sensor gave the controller.
    pub y: Measured,
    /// What the controller computed (from measured signals).
    pub out: Output,
    /// The torque applied over `[t_k, t_k+1)` after limit and delay (N·m).
    pub u: f64,
    /// `L(t_k)` (N·m).
    pub disturbance: f64,
}

impl Record {
    /// True tracking error `e = r - theta`.
    #[inline]
    pub fn e_true(&self) -> f64 {
        self.reference.0 - self.x[0]
    }

    /// True sliding variable `r_dot - theta_dot + k e` for slope `k`.
    #[inline]
    pub fn zeta_true(&self, k: f64) -> f64 {
        self.reference.1 - self.x[1] + k * self.e_true()
    }
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// Samples logged.
    pub samples: usize,
    /// `Some(t)` if the run diverged, `t` the time of the state that failed the test.
    pub diverged: Option<f64>,
}

/// Watches a run (argmin's `Observe` pattern): every method has a no-op default.
pub trait Observer {
    /// Before the first sample.
    fn observe_init(&mut self, _setup: &Setup, _law: &Law) {}
    /// After each sample's control computation; `state` is the controller state after this
    /// sample's update (what acts at `k + 1`).
    fn observe_sample(&mut self, _record: &Record, _state: &LawState) {}
    /// After the last sample, with the controller's final state.
    fn observe_final(&mut self, _outcome: &Outcome, _state: &LawState) {}
    /// Whether `observe_sample` reads its `state`. A batched run
    /// ([`crate::simulate_batch`]) keeps each lane's [`LawState`] up to date at every sample
    /// only for observers that do.
    fn needs_state(&self) -> bool {
        true
    }
}

impl Observer for () {
    fn needs_state(&self) -> bool {
        false
    }
}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe_init(&mut self, setup: &Setup, law: &Law) {
        self.0.observe_init(setup, law);
        self.1.observe_init(setup, law);
    }
    fn observe_sample(&mut self, record: &Record, state: &LawState) {
        self.0.observe_sample(record, state);
        self.1.observe_sample(record, state);
    }
    fn observe_final(&mut self, outcome: &Outcome, state: &LawState) {
        self.0.observe_final(outcome, state);
        self.1.observe_final(outcome, state);
    }
    fn needs_state(&self) -> bool {
        self.0.needs_state() || self.1.needs_state()
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn observe_init(&mut self, setup: &Setup, law: &Law) {
        (**self).observe_init(setup, law);
    }
    fn observe_sample(&mut self, record: &Record, state: &LawState) {
        (**self).observe_sample(record, state);
    }
    fn observe_final(&mut self, outcome: &Outcome, state: &LawState) {
        (**self).observe_final(outcome, state);
    }
    fn needs_state(&self) -> bool {
        (**self).needs_state()
    }
}
