//! The order of one sample (docs/spec.md §4), written once for a run of one joint
//! ([`crate::simulate`]) and for a coupled plant with a controller per joint
//! ([`crate::Coupled::simulate`]).

use crate::disturbance::DisturbanceSignal;
use crate::error::SimError;
use crate::law::{Law, LawState};
use crate::run::{DIVERGENCE_LIMIT, Observer, Outcome, Record, Setup};
use crate::sensor::SensorState;
use supertwist_core::Sample;

/// What a joint's part of the loop keeps from sample to sample: its sensor's state, its
/// disturbance being played out, its controller's state and its actuator. It borrows nothing
/// but (for `'d` short of `'static`) its disturbance, so a loop that lives on between calls
/// (an FMU's, [`crate::Live`]) can own it.
#[derive(Clone, Debug)]
pub(crate) struct JointState<'d> {
    sensor: SensorState,
    disturbance: DisturbanceSignal<'d>,
    state: LawState,
    actuator: Actuator,
}

impl<'d> JointState<'d> {
    /// The joint at `t = 0`, its disturbance played from `disturbance` (the setup's own, or
    /// a copy that the state owns); `setup` and `law` checked together.
    pub(crate) fn start(
        setup: &Setup,
        law: &Law,
        disturbance: DisturbanceSignal<'d>,
    ) -> Result<Self, SimError> {
        setup.validate_with(law)?;
        Ok(JointState {
            sensor: setup.sensor.start(setup.ts)?,
            disturbance,
            state: law.initial_state(),
            actuator: Actuator::new(setup.torque_limit, setup.delay_samples),
        })
    }

    /// The controller's state.
    pub(crate) fn law_state(&self) -> &LawState {
        &self.state
    }
}

/// The torque limit and the computation delay between a controller and its plant: a torque
/// computed at sample `k` is limited, then applied `delay` samples later (zero before).
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    limit: Option<f64>,
    /// Torques computed and not yet applied, a ring.
    pending: Vec<f64>,
}

impl Actuator {
    /// A symmetric `limit` (N·m), or none, and `delay` whole samples.
    pub fn new(limit: Option<f64>, delay: usize) -> Self {
        Actuator {
            limit,
            pending: vec![0.0; delay],
        }
    }

    /// The torque applied over `[t_k, t_k+1)` when `u` is computed at sample `k` (samples
    /// counted from 0, one call each).
    #[inline(always)]
    pub fn apply(&mut self, k: usize, u: f64) -> f64 {
        let limited = match self.limit {
            Some(limit) => u.clamp(-limit, limit),
            None => u,
        };
        if self.pending.is_empty() {
            limited
        } else {
            let slot = k % self.pending.len();
            core::mem::replace(&mut self.pending[slot], limited)
        }
    }

    /// A new limit, the torques pending kept.
    pub fn set_limit(&mut self, limit: Option<f64>) {
        self.limit = limit;
    }

    /// Makes this actuator equal to `other`, in its own storage where the delays match (no
    /// allocation).
    pub fn copy_from(&mut self, other: &Actuator) {
        self.limit = other.limit;
        if self.pending.len() == other.pending.len() {
            self.pending.copy_from_slice(&other.pending);
        } else {
            self.pending.clone_from(&other.pending);
        }
    }

    /// Back to `t = 0`: nothing pending.
    pub fn reset(&mut self) {
        self.pending.fill(0.0);
    }
}

/// One joint's part of the loop: its setup and controller, and its state.
pub(crate) struct JointLoop<'a, 'd> {
    setup: &'a Setup,
    law: &'a Law,
    live: &'a mut JointState<'d>,
}

impl<'a, 'd> JointLoop<'a, 'd> {
    /// `live`, the state of the joint run by `setup` and `law`.
    pub(crate) fn new(setup: &'a Setup, law: &'a Law, live: &'a mut JointState<'d>) -> Self {
        JointLoop { setup, law, live }
    }

    /// The disturbance being played out.
    #[inline(always)]
    pub(crate) fn disturbance(&self) -> &DisturbanceSignal<'d> {
        &self.live.disturbance
    }

    /// Steps 1 to 4 of sample `k` at `t_k = t`, the joint's true `[θ, θ̇, φ, φ̇]` being
    /// `outputs`: the disturbance's sample begins; the sensor measures; the reference, the
    /// controller's update; the torque limit and the delay. The record holds the torque
    /// applied over `[t_k, t_k+1)`.
    #[inline(always)]
    fn sample(&mut self, k: usize, t: f64, outputs: [f64; 4]) -> Record {
        let live = &mut *self.live;
        live.disturbance.begin_sample(k);
        let y = live.sensor.measure(&outputs);
        let at = self.setup.reference.sample(t);
        let (r, r_dot, r_ddot) = at.r;
        let out = self.law.update(
            &mut live.state,
            &Sample {
                r,
                r_dot,
                r_ddot,
                y,
            },
            t,
        );
        let u = live.actuator.apply(k, out.u);
        Record {
            k,
            t,
            reference: (r, r_dot, r_ddot),
            segment: at.segment,
            since_segment: at.since_segment,
            x: outputs,
            y,
            out,
            u,
            disturbance: live.disturbance.at_sample(),
        }
    }
}

/// Each joint's disturbance being played out, by joint.
pub(crate) trait Disturbances {
    fn disturbance(&self, joint: usize) -> &DisturbanceSignal<'_>;
}

impl Disturbances for [JointLoop<'_, '_>] {
    #[inline(always)]
    fn disturbance(&self, joint: usize) -> &DisturbanceSignal<'_> {
        self[joint].disturbance()
    }
}

impl Disturbances for [DisturbanceSignal<'_>] {
    #[inline(always)]
    fn disturbance(&self, joint: usize) -> &DisturbanceSignal<'_> {
        &self[joint]
    }
}

/// How the plant of a loop moves between samples.
pub(crate) trait Advance {
    /// The plant's state.
    type State;
    /// Joint `joint`'s true `[θ, θ̇, φ, φ̇]`.
    fn outputs(&self, x: &Self::State, joint: usize) -> [f64; 4];
    /// Step 5: from `t` to `t + Ts` with the torques `u` (one per joint) held and each
    /// joint's disturbance acting.
    fn advance<D: Disturbances + ?Sized>(
        &mut self,
        x: &mut Self::State,
        t: f64,
        u: &[f64],
        disturbances: &D,
    );
    /// Every state value within [`DIVERGENCE_LIMIT`].
    fn within_limit(&self, x: &Self::State) -> bool;
}

/// Who watches each joint of a loop.
pub(crate) trait Watch {
    fn init(&mut self, joint: usize, setup: &Setup, law: &Law);
    fn sample(&mut self, joint: usize, record: &Record, state: &LawState);
    fn finish(&mut self, joint: usize, outcome: &Outcome, state: &LawState);
}

/// One observer, of a run of one joint.
pub(crate) struct One<'o, O>(pub(crate) &'o mut O);

impl<O: Observer> Watch for One<'_, O> {
    #[inline(always)]
    fn init(&mut self, _joint: usize, setup: &Setup, law: &Law) {
        self.0.observe_init(setup, law);
    }
    #[inline(always)]
    fn sample(&mut self, _joint: usize, record: &Record, state: &LawState) {
        self.0.observe_sample(record, state);
    }
    #[inline(always)]
    fn finish(&mut self, _joint: usize, outcome: &Outcome, state: &LawState) {
        self.0.observe_final(outcome, state);
    }
}

/// An observer per joint.
pub(crate) struct Each<'s, 'o>(pub(crate) &'s mut [&'o mut dyn Observer]);

impl Watch for Each<'_, '_> {
    fn init(&mut self, joint: usize, setup: &Setup, law: &Law) {
        self.0[joint].observe_init(setup, law);
    }
    fn sample(&mut self, joint: usize, record: &Record, state: &LawState) {
        self.0[joint].observe_sample(record, state);
    }
    fn finish(&mut self, joint: usize, outcome: &Outcome, state: &LawState) {
        self.0[joint].observe_final(outcome, state);
    }
}

/// The loop of docs/spec.md §4 at each `t_k = k Ts`, for `samples` samples from `x`, one
/// [`step`] each; the run ends at the first sample that fails the divergence test. A coupled
/// plant's joints diverge together: the run ends for all of them at that sample.
#[inline(always)]
pub(crate) fn run<A: Advance, W: Watch>(
    plant: &mut A,
    mut x: A::State,
    joints: &mut [JointLoop],
    (samples, ts): (usize, f64),
    watch: &mut W,
) -> Outcome {
    for (j, joint) in joints.iter().enumerate() {
        watch.init(j, joint.setup, joint.law);
    }
    let mut u = vec![0.0; joints.len()];
    let mut outcome = Outcome {
        samples,
        diverged: None,
    };
    for k in 0..samples {
        if !step(plant, &mut x, joints, (k, ts), &mut u, watch) {
            outcome = Outcome {
                samples: k + 1,
                diverged: Some((k + 1) as f64 * ts),
            };
            break;
        }
    }
    for (j, joint) in joints.iter().enumerate() {
        watch.finish(j, &outcome, &joint.live.state);
    }
    outcome
}

/// Sample `k` at `t_k = k Ts`:
///
/// 1. measure the plant at `t_k`;
/// 2. reference, errors, sliding variable, RBF outputs (inside the controller);
/// 3. `u_k` from the current state, then the torque limit and the delay;
/// 4. report the sample; the controller state has advanced by its own update;
///
/// steps 1 to 4 for each joint in turn (`u` holds the applied torques), then
///
/// 5. hold the applied torques over `[t_k, t_k+1)` and advance the plant;
///
/// then the divergence test on the plant's and every controller's state: `false` if it
/// fails (the run has diverged at `t_k+1`).
#[inline(always)]
pub(crate) fn step<A: Advance, W: Watch>(
    plant: &mut A,
    x: &mut A::State,
    joints: &mut [JointLoop],
    (k, ts): (usize, f64),
    u: &mut [f64],
    watch: &mut W,
) -> bool {
    let t = k as f64 * ts;
    for (j, joint) in joints.iter_mut().enumerate() {
        let record = joint.sample(k, t, plant.outputs(x, j));
        u[j] = record.u;
        watch.sample(j, &record, &joint.live.state);
    }
    plant.advance(x, t, u, &*joints);
    let controllers_ok = joints
        .iter()
        .zip(u.iter())
        .all(|(joint, u)| joint.live.state.is_bounded(DIVERGENCE_LIMIT) && u.is_finite());
    plant.within_limit(x) && controllers_ok
}
