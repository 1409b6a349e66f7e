//! One closed-loop run of one joint: the simulator's loop ([`crate::sample`]) around a plant
//! alone, dispatched to the processor's best instruction set.

use crate::error::SimError;
use crate::integrator::Stepper;
use crate::law::Law;
use crate::plant::Plant;
use crate::run::{Checked, Observer, Outcome, Setup};
use crate::sample::{self, Advance, Disturbances, JointLoop, JointState, One};

impl Checked {
    /// [`simulate`] of the checked run.
    pub fn simulate<O: Observer>(&self, observer: &mut O) -> Outcome {
        simulate(self.setup(), self.law(), observer)
            .expect("a checked run passes the checks simulate makes")
    }
}

/// Runs one closed loop, in the order of docs/spec.md §4 at each `t_k = k Ts` (see
/// [`crate::Coupled::simulate`] for the steps, which a run of one joint shares):
/// measure, control, limit and delay, report, advance the plant, test for divergence.
///
/// The loop is compiled for each instruction set and runs on the best one the processor has
/// (the numbers are the same on all: no reordering, and a fused multiply-add only where the
/// source asks for one, correctly rounded everywhere).
pub fn simulate<O: Observer>(
    setup: &Setup,
    law: &Law,
    observer: &mut O,
) -> Result<Outcome, SimError> {
    pulp::Arch::new().dispatch(Simulate {
        setup,
        law,
        observer,
    })
}

/// [`simulate`] as an operation for [`pulp::Arch::dispatch`].
struct Simulate<'a, O> {
    setup: &'a Setup,
    law: &'a Law,
    observer: &'a mut O,
}

impl<O: Observer> pulp::WithSimd for Simulate<'_, O> {
    type Output = Result<Outcome, SimError>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Self::Output {
        simulate_here(self.setup, self.law, self.observer)
    }
}

#[inline(always)]
fn simulate_here<O: Observer>(
    setup: &Setup,
    law: &Law,
    observer: &mut O,
) -> Result<Outcome, SimError> {
    let mut live = JointState::start(setup, law, setup.disturbance.signal(setup.ts))?;
    let mut joint = [JointLoop::new(setup, law, &mut live)];
    let mut stepper = setup
        .integrator
        .start_for(&setup.plant, setup.ts, &setup.disturbance)?;
    let mut plant = Alone {
        plant: &setup.plant,
        stepper: &mut stepper,
    };
    let outcomes = sample::run(
        &mut plant,
        [0.0; 4],
        &mut joint,
        (setup.samples, setup.ts),
        &mut One(observer),
        1,
    );
    Ok(outcomes[0])
}

/// The plant of a run of one joint, with its integrator.
pub(crate) struct Alone<'p> {
    pub(crate) plant: &'p Plant,
    pub(crate) stepper: &'p mut Stepper,
}

impl Advance<f64> for Alone<'_> {
    type State = [f64; 4];

    #[inline(always)]
    fn outputs(&self, x: &[f64; 4], _joint: usize) -> [f64; 4] {
        self.plant.outputs(x)
    }

    #[inline(always)]
    fn advance<D: Disturbances<f64> + ?Sized>(
        &mut self,
        x: &mut [f64; 4],
        t: f64,
        u: &[f64],
        d: &D,
    ) {
        self.stepper.advance(self.plant, x, t, u[0], d.signal(0));
    }

    #[inline(always)]
    fn within_limit(&self, x: &[f64; 4]) -> f64 {
        sample::within_limit(x)
    }
}
