//! The order of one sample (docs/spec.md §4), written once: for a run of one joint
//! ([`crate::simulate`]), a coupled plant with a controller per joint
//! ([`crate::Coupled::simulate`]), runs side by side in SIMD lanes ([`crate::simulate_lanes`],
//! [`crate::Coupled::simulate_lanes`]) and the loops their callers step ([`crate::Live`]).
//!
//! The loop is generic over its width `V`: `f64` for one run, [`crate::LaneValues`] for
//! runs in lanes. What differs between widths is how a joint's pieces compute ([`Joint`]:
//! its sensor, controller, actuator and disturbance), how the plant moves ([`Advance`]) and
//! who watches ([`Watch`]); [`sample`], [`step`] and [`run`] put them in their order.

use crate::disturbance::DisturbanceSignal;
use crate::error::SimError;
use crate::law::{Law, LawState};
use crate::reference::{Reference, ReferenceSample};
use crate::run::{DIVERGENCE_LIMIT, Observer, Outcome, Record, Setup};
use crate::sensor::SensorState;
use supertwist_core::{Measured, Output, Real, Sample};

/// Runs per batch: four `f64` lanes fill one AVX2 register; on SSE2 a lane pair fills one.
pub const LANES: usize = 4;

/// One value per lane of a batch.
pub type LaneValues = supertwist_core::Lanes<LANES>;

/// The numbers a loop runs on: `f64` for one run, lanes for runs side by side. A width says
/// what its measurements and controller outputs are.
pub(crate) trait Width: Real {
    /// What the sensors give the controllers: `θ, θ̇, φ`.
    type Measured: Copy;
    /// What the controllers compute.
    type Computed: Copy;
    /// The torque `u` of an output.
    fn u(out: &Self::Computed) -> Self;
    /// The values of one run, if this width is one run.
    fn one(values: &[Self]) -> Option<&[f64]>;
    /// [`Width::one`], to write.
    fn one_mut(values: &mut [Self]) -> Option<&mut [f64]>;
}

impl Width for f64 {
    type Measured = Measured;
    type Computed = Output;
    #[inline(always)]
    fn u(out: &Output) -> f64 {
        out.u
    }
    fn one(values: &[f64]) -> Option<&[f64]> {
        Some(values)
    }
    fn one_mut(values: &mut [f64]) -> Option<&mut [f64]> {
        Some(values)
    }
}

impl Width for crate::LaneValues {
    type Measured = [Self; 3];
    type Computed = supertwist_core::Step<Self>;
    #[inline(always)]
    fn u(out: &Self::Computed) -> Self {
        out.u
    }
    fn one(_: &[Self]) -> Option<&[f64]> {
        None
    }
    fn one_mut(_: &mut [Self]) -> Option<&mut [f64]> {
        None
    }
}

/// What one sample of one joint gives its watchers, at width `V`: for `f64`, a [`Record`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Sampled<V: Width> {
    pub(crate) k: usize,
    pub(crate) t: f64,
    pub(crate) reference: (f64, f64, f64),
    pub(crate) segment: u64,
    pub(crate) since_segment: f64,
    pub(crate) x: [V; 4],
    pub(crate) y: V::Measured,
    pub(crate) out: V::Computed,
    pub(crate) u: V,
    pub(crate) disturbance: V,
}

impl<V: Width> Sampled<V> {
    /// A record of the sample's index, time and reference (the same in every lane), the rest
    /// zero.
    #[inline(always)]
    fn shared(&self) -> Record {
        Record {
            k: self.k,
            t: self.t,
            reference: self.reference,
            segment: self.segment,
            since_segment: self.since_segment,
            ..Default::default()
        }
    }
}

impl Sampled<f64> {
    /// The record of a run of one joint.
    #[inline(always)]
    pub(crate) fn record(&self) -> Record {
        Record {
            x: self.x,
            y: self.y,
            out: self.out,
            u: self.u,
            disturbance: self.disturbance,
            ..self.shared()
        }
    }
}

impl Sampled<crate::LaneValues> {
    /// The record of lane `lane`'s run.
    #[inline(always)]
    pub(crate) fn record(&self, lane: usize) -> Record {
        let values = (&self.x, &self.y, &self.out);
        lane_record(self.shared(), values, (self.u, self.disturbance), lane)
    }
}

/// `shared` (the sample's index, time and reference, the same in every lane) with lane
/// `lane`'s values of the plant's outputs, the measurements, the controller's output, the
/// applied torque and the disturbance.
#[inline(always)]
pub(crate) fn lane_record(
    shared: Record,
    (x, y, out): (
        &[crate::LaneValues; 4],
        &[crate::LaneValues; 3],
        &supertwist_core::Step<crate::LaneValues>,
    ),
    (u, disturbance): (crate::LaneValues, crate::LaneValues),
    lane: usize,
) -> Record {
    Record {
        x: x.map(|v| v.lane(lane)),
        y: Measured {
            theta: y[0].lane(lane),
            theta_dot: y[1].lane(lane),
            phi: y[2].lane(lane),
        },
        out: Output {
            u: out.u.lane(lane),
            e: out.e.lane(lane),
            e_dot: out.e_dot.lane(lane),
            zeta: out.zeta.lane(lane),
            f_hat: out.f_hat.lane(lane),
            width_projections: out.width_projections.lane(lane) as u32,
            silent: out.silent.lane(lane) != 0.0,
        },
        u: u.lane(lane),
        disturbance: disturbance.lane(lane),
        ..shared
    }
}

/// One joint's part of the loop at width `V`: the pieces [`sample`] calls, in its order.
pub(crate) trait Joint<V: Width> {
    /// The joint's reference (one for every lane).
    fn reference(&self) -> &Reference;
    /// Its disturbance's sample `k` begins.
    fn begin_disturbance(&mut self, k: usize);
    /// What its sensor reads of the true `[θ, θ̇, φ, φ̇]`.
    fn measure(&mut self, outputs: &[V; 4]) -> V::Measured;
    /// Its controller's update at `t` from the reference and the measurements.
    fn control(&mut self, r: (f64, f64, f64), y: &V::Measured, t: f64) -> V::Computed;
    /// The torque applied over `[t_k, t_k+1)` when `u` is computed at sample `k`: the
    /// torque limit and the delay.
    fn actuate(&mut self, k: usize, u: V) -> V;
    /// Its disturbance at the sample's start, `L(t_k)`.
    fn disturbance_at_sample(&self) -> V;
    /// Its disturbance being played out (of the first lane: the lanes share its kind and
    /// any tones).
    fn signal(&self) -> &DisturbanceSignal<'_>;
    /// 1.0 in each lane whose controller state is within [`DIVERGENCE_LIMIT`] and whose
    /// torque `u` is finite, else 0.0.
    fn bounded(&self, u: V) -> V;
    /// Lane `lane`'s controller state, as a watcher reads it.
    fn state(&mut self, lane: usize) -> &LawState;
    /// Lane `lane`'s setup and law.
    fn run(&self, lane: usize) -> (&Setup, &Law);
}

/// Steps 1 to 4 of sample `k` at `t_k = t` for one joint whose true `[θ, θ̇, φ, φ̇]` are
/// `outputs`: its disturbance's sample begins; the sensor measures; the reference; the
/// controller's update; the torque limit and the delay. The record holds the torque applied
/// over `[t_k, t_k+1)` and the disturbance at `t_k`.
#[inline(always)]
pub(crate) fn sample<V: Width, J: Joint<V>>(
    joint: &mut J,
    k: usize,
    t: f64,
    outputs: [V; 4],
) -> Sampled<V> {
    joint.begin_disturbance(k);
    let y = joint.measure(&outputs);
    let at: ReferenceSample = joint.reference().sample(t);
    let out = joint.control(at.r, &y, t);
    let u = joint.actuate(k, V::u(&out));
    Sampled {
        k,
        t,
        reference: at.r,
        segment: at.segment,
        since_segment: at.since_segment,
        x: outputs,
        y,
        out,
        u,
        disturbance: joint.disturbance_at_sample(),
    }
}

/// Each joint's disturbance as the plant's step reads it, by joint.
pub(crate) trait Disturbances<V> {
    /// Joint `joint`'s disturbance being played out (the first lane's).
    fn signal(&self, joint: usize) -> &DisturbanceSignal<'_>;
    /// Joint `joint`'s `L(t_k)` in each lane.
    fn held(&self, joint: usize) -> V;
}

impl<V: Width, J: Joint<V>> Disturbances<V> for [J] {
    #[inline(always)]
    fn signal(&self, joint: usize) -> &DisturbanceSignal<'_> {
        self[joint].signal()
    }
    #[inline(always)]
    fn held(&self, joint: usize) -> V {
        self[joint].disturbance_at_sample()
    }
}

impl Disturbances<f64> for [DisturbanceSignal<'_>] {
    #[inline(always)]
    fn signal(&self, joint: usize) -> &DisturbanceSignal<'_> {
        &self[joint]
    }
    #[inline(always)]
    fn held(&self, joint: usize) -> f64 {
        self[joint].at_sample()
    }
}

/// How the plant of a loop moves between samples, at width `V`.
pub(crate) trait Advance<V> {
    /// The plant's state.
    type State;
    /// Joint `joint`'s true `[θ, θ̇, φ, φ̇]`.
    fn outputs(&self, x: &Self::State, joint: usize) -> [V; 4];
    /// Step 5: from `t` to `t + Ts` with the torques `u` (one per joint) held and each
    /// joint's disturbance acting.
    fn advance<D: Disturbances<V> + ?Sized>(
        &mut self,
        x: &mut Self::State,
        t: f64,
        u: &[V],
        disturbances: &D,
    );
    /// 1.0 in each lane whose every state value is within [`DIVERGENCE_LIMIT`], else 0.0.
    fn within_limit(&self, x: &Self::State) -> V;
}

/// `Σ |x|` (lane by lane) in four chains: a rounded sum of non-negative terms is at least
/// each term, and a NaN makes it NaN, so a sum within [`DIVERGENCE_LIMIT`] clears every value
/// in two operations a value.
#[inline(always)]
pub(crate) fn magnitude<V: Real>(x: &[V]) -> V {
    let mut sums = [V::splat(0.0); 4];
    let (whole, rest) = x.as_chunks::<4>();
    for four in whole {
        for (s, v) in sums.iter_mut().zip(four) {
            *s = *s + v.abs();
        }
    }
    for (s, v) in sums.iter_mut().zip(rest) {
        *s = *s + v.abs();
    }
    (sums[0] + sums[1]) + (sums[2] + sums[3])
}

/// 1.0 if every value of `x` is within [`DIVERGENCE_LIMIT`] (lane by lane), else 0.0: the
/// [`magnitude`] first, then value by value where it does not clear a lane.
#[inline(always)]
pub(crate) fn within_limit<V: Real>(x: &[V]) -> V {
    let quick = magnitude(x).within_flag(DIVERGENCE_LIMIT);
    if (0..V::LANES).all(|i| quick.lane(i) != 0.0) {
        return quick;
    }
    let mut ok = V::splat(1.0);
    for v in x {
        ok = ok * v.within_flag(DIVERGENCE_LIMIT);
    }
    ok
}

/// Who watches each joint of a loop, at width `V`.
pub(crate) trait Watch<V: Width> {
    /// Before the first sample, lane `lane`'s joint `joint` with its setup and law.
    fn init(&mut self, joint: usize, lane: usize, setup: &Setup, law: &Law);
    /// Joint `joint`'s sample, `active` the lanes still running (a lane is watched up to and
    /// including the sample at which it diverged).
    fn sample<J: Joint<V>>(
        &mut self,
        joint: usize,
        record: &Sampled<V>,
        part: &mut J,
        active: &[bool],
    );
    /// When lane `lane` ends, for joint `joint`, with its controller's final state.
    fn finish(&mut self, joint: usize, lane: usize, outcome: &Outcome, state: &LawState);
}

/// One observer, of a run of one joint.
pub(crate) struct One<'o, O>(pub(crate) &'o mut O);

impl<O: Observer> Watch<f64> for One<'_, O> {
    #[inline(always)]
    fn init(&mut self, _joint: usize, _lane: usize, setup: &Setup, law: &Law) {
        self.0.observe_init(setup, law);
    }
    #[inline(always)]
    fn sample<J: Joint<f64>>(&mut self, _: usize, r: &Sampled<f64>, part: &mut J, _: &[bool]) {
        self.0.observe_sample(&r.record(), part.state(0));
    }
    #[inline(always)]
    fn finish(&mut self, _joint: usize, _lane: usize, outcome: &Outcome, state: &LawState) {
        self.0.observe_final(outcome, state);
    }
}

/// An observer per joint of one run.
pub(crate) struct Each<'s, 'o>(pub(crate) &'s mut [&'o mut dyn Observer]);

impl Watch<f64> for Each<'_, '_> {
    fn init(&mut self, joint: usize, _lane: usize, setup: &Setup, law: &Law) {
        self.0[joint].observe_init(setup, law);
    }
    fn sample<J: Joint<f64>>(&mut self, j: usize, r: &Sampled<f64>, part: &mut J, _: &[bool]) {
        self.0[j].observe_sample(&r.record(), part.state(0));
    }
    fn finish(&mut self, joint: usize, _lane: usize, outcome: &Outcome, state: &LawState) {
        self.0[joint].observe_final(outcome, state);
    }
}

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

/// One joint of one run: its setup and controller, and its state.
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
}

impl JointLoop<'_, '_> {
    /// [`Joint::begin_disturbance`] for a joint whose disturbance has the tones of `like`'s,
    /// which has begun sample `k`: the tones' phases computed once for both.
    #[inline(always)]
    pub(crate) fn begin_disturbance_like(&mut self, k: usize, like: &JointLoop) {
        self.live
            .disturbance
            .begin_sample_like(k, &like.live.disturbance);
    }
}

impl<'d> Joint<f64> for JointLoop<'_, 'd> {
    #[inline(always)]
    fn reference(&self) -> &Reference {
        &self.setup.reference
    }
    #[inline(always)]
    fn begin_disturbance(&mut self, k: usize) {
        self.live.disturbance.begin_sample(k);
    }
    #[inline(always)]
    fn measure(&mut self, outputs: &[f64; 4]) -> Measured {
        self.live.sensor.measure(outputs)
    }
    #[inline(always)]
    fn control(&mut self, (r, r_dot, r_ddot): (f64, f64, f64), y: &Measured, t: f64) -> Output {
        let y = *y;
        self.law.update(
            &mut self.live.state,
            &Sample {
                r,
                r_dot,
                r_ddot,
                y,
            },
            t,
        )
    }
    #[inline(always)]
    fn actuate(&mut self, k: usize, u: f64) -> f64 {
        self.live.actuator.apply(k, u)
    }
    #[inline(always)]
    fn disturbance_at_sample(&self) -> f64 {
        self.live.disturbance.at_sample()
    }
    #[inline(always)]
    fn signal(&self) -> &DisturbanceSignal<'_> {
        &self.live.disturbance
    }
    #[inline(always)]
    fn bounded(&self, u: f64) -> f64 {
        if self.live.state.is_bounded(DIVERGENCE_LIMIT) && u.is_finite() {
            1.0
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn state(&mut self, _lane: usize) -> &LawState {
        &self.live.state
    }
    #[inline(always)]
    fn run(&self, _lane: usize) -> (&Setup, &Law) {
        (self.setup, self.law)
    }
}

/// The loop of docs/spec.md §4 at each `t_k = k Ts`, for `samples` samples from `x`, one
/// [`step`] each, for `lanes` runs side by side (one for `f64`; a batch in lanes may leave
/// lanes unused at its end), their outcomes in lane order. A lane ends at the first sample
/// that fails the divergence test, watched final then never again; the loop ends when every
/// lane has. A coupled plant's joints diverge together: a lane ends for all of them at that
/// sample.
#[inline(always)]
pub(crate) fn run<V: Width, A: Advance<V>, J: Joint<V>, W: Watch<V>>(
    plant: &mut A,
    mut x: A::State,
    joints: &mut [J],
    (samples, ts): (usize, f64),
    watch: &mut W,
    lanes: usize,
) -> Vec<Outcome> {
    for (j, joint) in joints.iter().enumerate() {
        for lane in 0..lanes {
            let (setup, law) = joint.run(lane);
            watch.init(j, lane, setup, law);
        }
    }
    let mut outcomes = vec![
        Outcome {
            samples,
            diverged: None,
        };
        lanes
    ];
    let mut active = [true; crate::LANES];
    let active = &mut active[..lanes];
    let mut u = [V::splat(0.0); 8];
    let mut spilled = Vec::new();
    let u: &mut [V] = if joints.len() <= u.len() {
        &mut u[..joints.len()]
    } else {
        spilled.resize(joints.len(), V::splat(0.0));
        &mut spilled
    };
    for k in 0..samples {
        let ok = step(plant, &mut x, joints, (k, ts), u, active, watch);
        if (0..lanes).all(|lane| ok.lane(lane) != 0.0) {
            continue;
        }
        let mut left = false;
        for lane in 0..lanes {
            if active[lane] && ok.lane(lane) == 0.0 {
                active[lane] = false;
                outcomes[lane] = Outcome {
                    samples: k + 1,
                    diverged: Some((k + 1) as f64 * ts),
                };
                finish(joints, lane, &outcomes[lane], watch);
            }
            left |= active[lane];
        }
        if !left {
            return outcomes;
        }
    }
    for (lane, outcome) in outcomes.iter().enumerate() {
        if active[lane] {
            finish(joints, lane, outcome, watch);
        }
    }
    outcomes
}

/// Lane `lane` ends with `outcome`: each joint's watcher sees its final state.
fn finish<V: Width, J: Joint<V>, W: Watch<V>>(
    joints: &mut [J],
    lane: usize,
    outcome: &Outcome,
    watch: &mut W,
) {
    for (j, joint) in joints.iter_mut().enumerate() {
        watch.finish(j, lane, outcome, joint.state(lane));
    }
}

/// Sample `k` at `t_k = k Ts`:
///
/// 1. measure the plant at `t_k`;
/// 2. reference, errors, sliding variable, RBF outputs (inside the controller);
/// 3. `u_k` from the current state, then the torque limit and the delay;
/// 4. report the sample; the controller state has advanced by its own update;
///
/// steps 1 to 4 for each joint in turn ([`sample`]; `u` holds the applied torques), then
///
/// 5. hold the applied torques over `[t_k, t_k+1)` and advance the plant;
///
/// then the divergence test on the plant's and every controller's state: 1.0 in each lane
/// that passes it, 0.0 where it fails (that lane has diverged at `t_k+1`).
#[inline(always)]
pub(crate) fn step<V: Width, A: Advance<V>, J: Joint<V>, W: Watch<V>>(
    plant: &mut A,
    x: &mut A::State,
    joints: &mut [J],
    (k, ts): (usize, f64),
    u: &mut [V],
    active: &[bool],
    watch: &mut W,
) -> V {
    let t = k as f64 * ts;
    for (j, joint) in joints.iter_mut().enumerate() {
        let record = sample(joint, k, t, plant.outputs(x, j));
        u[j] = record.u;
        watch.sample(j, &record, joint, active);
    }
    plant.advance(x, t, u, &*joints);
    // Loops rather than iterator folds here: a fold's closure may be left out of line, and out
    // of line it would lose the instruction set the loop was dispatched to.
    let mut ok = plant.within_limit(x);
    for (joint, u) in joints.iter().zip(u.iter()) {
        ok = ok * joint.bounded(*u);
    }
    ok
}
