//! Independent runs advanced together, one per SIMD lane.
//!
//! [`simulate_batch`] runs up to [`LANES`] closed loops of one shape (see [`share_lanes`]:
//! the same controller type, sensor, disturbance kind, reference, sample time and length)
//! with their own numbers (plants, gains, initial weights, disturbance seeds) in [`Lanes`].
//! The controllers' and the plant's arithmetic is the very source of the single run, written
//! over [`Real`], so each lane computes what [`simulate`] computes for its run, operation for
//! operation: a run's numbers do not depend on the batch or the lane it lands in.

use crate::disturbance::{Disturbance, DisturbanceSignal};
use crate::error::SimError;
use crate::integrator::{Affine, IntegratorKind};
use crate::law::{Law, LawState};
use crate::reference::Reference;
use crate::run::{Checked, DIVERGENCE_LIMIT, Observer, Outcome, Record, Setup};
use crate::sample::{self, Advance, Disturbances, Joint, LANES, LaneValues, Sampled, Watch};
use crate::sensor::{Sensor, SensorState, VelocityModel, quantize};
use crate::simulate::simulate;
use supertwist_core::{
    FilteredDifference, FilteredDifferenceState, Input, Lanes, ModelController, RbfLaw, Real, Step,
};

type L = LaneValues;

/// The controllers of a batch, in lanes.
enum Laws {
    Model(ModelController<L>),
    Rbf(RbfLaw<L>),
}

/// The sensors of a batch, in lanes.
enum Sensors {
    Ideal,
    Filtered(L, FilteredDifference<L>, FilteredDifferenceState<L>),
}

/// A batch: its plants' maps of a sample, and its one joint, in lanes.
struct Batch<'a, 'r> {
    affine: Affine<L>,
    joint: BatchJoint<'a, 'r>,
}

impl<'a, 'r> Batch<'a, 'r> {
    /// The lanes of `runs` (exactly `LANES` of them), or `None` if they differ in shape.
    fn gather(runs: &'a [(&'r Setup, &'r Law)]) -> Result<Option<Self>, SimError> {
        let (first, first_law) = runs[0];
        if !runs.iter().all(|run| share_lanes(runs[0], *run)) {
            return Ok(None);
        }
        let setups: Vec<&Setup> = runs.iter().map(|(s, _)| *s).collect();
        let mut maps = Vec::with_capacity(LANES);
        for s in &setups {
            let stepper = s.integrator.start_for(&s.plant, s.ts, &s.disturbance)?;
            let tones = match &s.disturbance {
                Disturbance::Multisine(t) => t.as_slice(),
                _ => &[],
            };
            match stepper.affine(tones) {
                Some(a) => maps.push(a.clone()),
                None => return Ok(None),
            }
        }
        let Some(affine) = Affine::gather(core::array::from_fn(|i| &maps[i])) else {
            return Ok(None);
        };
        let mut sensors = Vec::with_capacity(LANES);
        for s in &setups {
            sensors.push(s.sensor.start(s.ts)?);
        }
        let sensors = match sensors.as_slice() {
            all if all.iter().all(|s| matches!(s, SensorState::Ideal)) => Sensors::Ideal,
            all if all.iter().all(|s| matches!(s, SensorState::Filtered(..))) => {
                let part = |i: usize| match &all[i] {
                    SensorState::Filtered(q, f, _) => (*q, f),
                    _ => unreachable!("all filtered"),
                };
                let filter = FilteredDifference::gather(core::array::from_fn(|i| part(i).1));
                Sensors::Filtered(Lanes::from_fn(|i| part(i).0), filter, filter.start())
            }
            _ => return Ok(None),
        };
        // `share_lanes` held for every run: one law type, one neuron count, one shape.
        let (laws, net) = match first_law {
            Law::Model(_) => {
                let c = |i: usize| match runs[i].1 {
                    Law::Model(c) => c,
                    _ => unreachable!("share_lanes: one law type"),
                };
                let Some(c) = ModelController::gather(core::array::from_fn(c)) else {
                    return Ok(None);
                };
                (Laws::Model(c), [vec![], vec![], vec![], vec![]])
            }
            Law::Rbf(_) => {
                let c = |i: usize| match runs[i].1 {
                    Law::Rbf(c) => c,
                    _ => unreachable!("share_lanes: one law type"),
                };
                let Some(law) = RbfLaw::gather(core::array::from_fn(|i| c(i).law())) else {
                    return Ok(None);
                };
                let nets: [_; LANES] = core::array::from_fn(|i| c(i).initial_network());
                let column = |part: usize| -> Vec<L> {
                    (0..nets[0].len())
                        .map(|j| {
                            Lanes::from_fn(|i| {
                                let net = nets[i];
                                [&net.weights, &net.widths, &net.centers[0], &net.centers[1]][part]
                                    [j]
                            })
                        })
                        .collect()
                };
                (Laws::Rbf(law), [column(0), column(1), column(2), column(3)])
            }
            // Lanes are f64; an f32 law runs on its own.
            Law::OpenLoop { .. } | Law::ModelF32(_) | Law::RbfF32(_) => return Ok(None),
        };
        Ok(Some(Batch {
            affine,
            joint: BatchJoint {
                laws,
                sensors,
                limit: first
                    .torque_limit
                    .map(|_| Lanes::from_fn(|i| setups[i].torque_limit.unwrap_or(0.0))),
                v: L::splat(0.0),
                net,
                disturbances: setups.iter().map(|s| s.disturbance.signal(s.ts)).collect(),
                play: Play::of(&first.disturbance, setups.iter().map(|s| &s.disturbance)),
                k: 0,
                runs,
                states: runs.iter().map(|(_, l)| l.initial_state()).collect(),
            },
        }))
    }
}

/// Whether two runs can share a batch of lanes ([`simulate_lanes`]): one shape, whatever
/// their numbers (plants, gains, initial weights, seeds).
pub fn share_lanes((a, law_a): (&Setup, &Law), (b, law_b): (&Setup, &Law)) -> bool {
    let lanes_integrator = |s: &Setup| {
        matches!(
            s.integrator.kind,
            IntegratorKind::Rk4 | IntegratorKind::Exact
        ) && s.plant.linear().is_some()
    };
    // Ideal sensors, or encoders with a filtered difference (their counts may differ).
    let sensors = matches!(
        (&a.sensor, &b.sensor),
        (Sensor::Ideal, Sensor::Ideal)
            | (
                Sensor::Encoder {
                    velocity: VelocityModel::FilteredDifference { .. },
                    ..
                },
                Sensor::Encoder {
                    velocity: VelocityModel::FilteredDifference { .. },
                    ..
                },
            )
    );
    let laws = match (law_a, law_b) {
        (Law::Model(x), Law::Model(y)) => ModelController::gather([x, y]).is_some(),
        (Law::Rbf(x), Law::Rbf(y)) => {
            x.initial_network().len() == y.initial_network().len()
                && RbfLaw::gather([x.law(), y.law()]).is_some()
        }
        _ => false,
    };
    laws && a.ts == b.ts
        && a.samples == b.samples
        && a.reference == b.reference
        && a.delay_samples == 0
        && b.delay_samples == 0
        && a.torque_limit.is_some() == b.torque_limit.is_some()
        && a.plant.outputs(&[0.0, 1.0, 2.0, 3.0]) == b.plant.outputs(&[0.0, 1.0, 2.0, 3.0])
        && same_disturbance_kind(&a.disturbance, &b.disturbance)
        && lanes_integrator(a)
        && lanes_integrator(b)
        && sensors
}

pub(crate) fn same_disturbance_kind(a: &Disturbance, b: &Disturbance) -> bool {
    match (a, b) {
        (Disturbance::None, Disturbance::None) => true,
        (Disturbance::Random { .. }, Disturbance::Random { .. }) => true,
        (Disturbance::Recorded(_), Disturbance::Recorded(_)) => true,
        // The tones' phases are evaluated once per sample for all lanes.
        (Disturbance::Multisine(x), Disturbance::Multisine(y)) => x == y,
        _ => false,
    }
}

/// One sample of a batch, every lane at once: [`Record`] in lanes.
#[derive(Clone, Copy, Debug)]
pub struct LaneRecord<'a> {
    /// Sample index `k`.
    pub k: usize,
    /// `t_k = k Ts` (s).
    pub t: f64,
    /// `r, r_dot, r_ddot` at `t_k` (the same in every lane).
    pub reference: (f64, f64, f64),
    /// Index of the reference segment of `t_k`.
    pub segment: u64,
    /// Time since that segment started (s).
    pub since_segment: f64,
    /// True `[theta, theta_dot, phi, phi_dot]`.
    pub x: [L; 4],
    /// What the sensors gave the controllers: `theta, theta_dot, phi`.
    pub y: [L; 3],
    /// What the controllers computed.
    pub out: Step<L>,
    /// The torque applied over `[t_k, t_k+1)` (N·m).
    pub u: L,
    /// `L(t_k)` (N·m).
    pub disturbance: L,
    /// The lanes still running; a lane is observed up to and including the sample at which
    /// it diverged, as [`simulate`] observes a run.
    pub active: &'a [bool; LANES],
}

/// Watches a batch, all lanes at once; the lane-level counterpart of [`Observer`].
pub trait LaneObserver {
    /// Before the first sample, for each lane holding a run.
    fn observe_init(&mut self, _lane: usize, _setup: &Setup, _law: &Law) {}
    /// After each sample's control computation; `states` are the lanes' controller states
    /// if [`Self::needs_state`] says they are read, else left as they began.
    fn observe_samples(&mut self, _record: &LaneRecord<'_>, _states: &[LawState]) {}
    /// When lane `lane` ends, with its controller's final state.
    fn observe_final(&mut self, _lane: usize, _outcome: &Outcome, _state: &LawState) {}
    /// Whether `observe_samples` reads `states`.
    fn needs_state(&self) -> bool {
        false
    }
}

/// One [`Observer`] per lane, each fed its own run's [`Record`].
struct EachLane<'o, O>(&'o mut [O]);

impl<O: Observer> LaneObserver for EachLane<'_, O> {
    fn observe_init(&mut self, lane: usize, setup: &Setup, law: &Law) {
        self.0[lane].observe_init(setup, law);
    }

    #[inline(always)]
    fn observe_samples(&mut self, r: &LaneRecord<'_>, states: &[LawState]) {
        for (i, observer) in self.0.iter_mut().enumerate() {
            if !r.active[i] {
                continue;
            }
            let shared = Record {
                k: r.k,
                t: r.t,
                reference: r.reference,
                segment: r.segment,
                since_segment: r.since_segment,
                ..Default::default()
            };
            let record = sample::lane_record(shared, (&r.x, &r.y, &r.out), (r.u, r.disturbance), i);
            observer.observe_sample(&record, &states[i]);
        }
    }

    fn observe_final(&mut self, lane: usize, outcome: &Outcome, state: &LawState) {
        self.0[lane].observe_final(outcome, state);
    }

    fn needs_state(&self) -> bool {
        self.0.iter().any(|o| o.needs_state())
    }
}

/// Runs 2 to [`LANES`] runs of one shape together in SIMD lanes, reporting to one
/// [`LaneObserver`] (lane `i` is `runs[i]`): `Ok(None)` if they do not share a shape (see
/// [`simulate_batch`]). Each lane's numbers are those of [`simulate`] on its run.
pub fn simulate_lanes<B: LaneObserver>(
    runs: &[(&Setup, &Law)],
    observer: &mut B,
) -> Result<Option<Vec<Outcome>>, SimError> {
    assert!(
        (2..=LANES).contains(&runs.len()),
        "2 to {LANES} runs per batch"
    );
    for (setup, law) in runs {
        setup.validate_with(law)?;
    }
    // A short batch fills its lanes with copies of its first run, never observed.
    let full: Vec<(&Setup, &Law)> = (0..LANES)
        .map(|i| runs.get(i).copied().unwrap_or(runs[0]))
        .collect();
    let Some(batch) = Batch::gather(&full)? else {
        return Ok(None);
    };
    Ok(Some(pulp::Arch::new().dispatch(RunBatch {
        batch,
        real: runs.len(),
        observer,
    })))
}

/// Runs each `(setup, law)` of `runs` and reports to its own observer, as [`simulate`] would
/// one by one, with the same numbers: in batches of [`LANES`] runs in SIMD lanes where the
/// runs share one shape (same controller type and neuron count, sensor model, disturbance
/// kind, reference, sample time and length, no delay, a linear plant integrated by RK4 or
/// `exact`), else one by one (and a lone run on its own). Outcomes in the order of `runs`.
pub fn simulate_batch<O: Observer>(
    runs: &[(&Setup, &Law)],
    observers: &mut [O],
) -> Result<Vec<Outcome>, SimError> {
    assert_eq!(runs.len(), observers.len(), "one observer per run");
    let mut outcomes = Vec::with_capacity(runs.len());
    for (chunk, obs) in runs.chunks(LANES).zip(observers.chunks_mut(LANES)) {
        let batched = if chunk.len() > 1 {
            simulate_lanes(chunk, &mut EachLane(obs))?
        } else {
            None
        };
        match batched {
            Some(done) => outcomes.extend(done),
            None => {
                for ((setup, law), o) in chunk.iter().zip(obs.iter_mut()) {
                    outcomes.push(simulate(setup, law, o)?);
                }
            }
        }
    }
    Ok(outcomes)
}

/// [`simulate_lanes`] of checked runs.
pub fn simulate_checked_lanes<B: LaneObserver>(
    runs: &[&Checked],
    observer: &mut B,
) -> Option<Vec<Outcome>> {
    let pairs: Vec<(&Setup, &Law)> = runs.iter().map(|c| (c.setup(), c.law())).collect();
    simulate_lanes(&pairs, observer).expect("checked runs pass the checks simulate_lanes makes")
}

/// [`simulate_batch`] of checked runs.
pub fn simulate_checked_batch<O: Observer>(runs: &[&Checked], observers: &mut [O]) -> Vec<Outcome> {
    let pairs: Vec<(&Setup, &Law)> = runs.iter().map(|c| (c.setup(), c.law())).collect();
    simulate_batch(&pairs, observers).expect("checked runs pass the checks simulate_batch makes")
}

/// How a batch's disturbance is played out, sample by sample (the lanes share its kind).
enum Play<'r> {
    /// None: 0 at every sample.
    Zero,
    /// One multisine, the same tones in every lane: evaluated once for all.
    Tones,
    /// A random disturbance per lane, drawn as the run goes.
    Drawn,
    /// Recorded values, read.
    Read(Vec<&'r [f64]>),
}

impl<'r> Play<'r> {
    fn of(kind: &Disturbance, sources: impl Iterator<Item = &'r Disturbance>) -> Self {
        match kind {
            Disturbance::None => Play::Zero,
            Disturbance::Multisine(_) => Play::Tones,
            Disturbance::Random { .. } => Play::Drawn,
            Disturbance::Recorded(_) => Play::Read(
                sources
                    .filter_map(|s| match s {
                        Disturbance::Recorded(values) => Some(&values[..]),
                        _ => None,
                    })
                    .collect(),
            ),
        }
    }
}

/// [`run_batch`] as an operation that [`pulp::Arch::dispatch`] compiles for each instruction
/// set and runs on the best one the processor has (a closure would not be inlined there).
struct RunBatch<'b, 'r, B> {
    batch: Batch<'b, 'r>,
    real: usize,
    observer: &'b mut B,
}

impl<B: LaneObserver> pulp::WithSimd for RunBatch<'_, '_, B> {
    type Output = Vec<Outcome>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Vec<Outcome> {
        run_batch(self.batch, self.real, self.observer)
    }
}

/// The one loop of [`crate::sample`] over the lanes: the same steps in the same order as
/// [`simulate`], each lane leaving the batch (watched final, then never again) at its own
/// divergence.
#[inline(always)]
fn run_batch<B: LaneObserver>(batch: Batch, real: usize, observer: &mut B) -> Vec<Outcome> {
    let Batch { affine, joint } = batch;
    let setup = joint.runs[0].0;
    let mut watch = LaneWatch {
        keep_states: observer.needs_state(),
        states: joint.states.clone(),
        observer,
    };
    let mut plant = BatchPlant {
        setup,
        held: joint.disturbances[0].is_held(),
        affine: &affine,
    };
    sample::run(
        &mut plant,
        [L::splat(0.0); 4],
        &mut [joint],
        (setup.samples, setup.ts),
        &mut watch,
        real,
    )
}

/// The plant of a batch: each lane's affine map of a whole sample.
struct BatchPlant<'a> {
    setup: &'a Setup,
    /// Whether the disturbance is held over a sample (else its tones enter the map).
    held: bool,
    affine: &'a Affine<L>,
}

impl Advance<L> for BatchPlant<'_> {
    type State = [L; 4];

    #[inline(always)]
    fn outputs(&self, x: &[L; 4], _joint: usize) -> [L; 4] {
        self.setup.plant.outputs(x)
    }

    #[inline(always)]
    fn advance<D: Disturbances<L> + ?Sized>(&mut self, x: &mut [L; 4], _t: f64, u: &[L], d: &D) {
        let tau = if self.held { u[0] + d.held(0) } else { u[0] };
        let (tones, phases) = d.signal(0).tones();
        self.affine.advance(x, tau, tones, phases);
    }

    #[inline(always)]
    fn within_limit(&self, x: &[L; 4]) -> L {
        sample::within_limit(x)
    }
}

/// The one joint of a batch, every lane's controller, sensor and disturbance in lanes.
struct BatchJoint<'a, 'r> {
    laws: Laws,
    sensors: Sensors,
    limit: Option<L>,
    /// Super-twisting integral `v` of each lane.
    v: L,
    /// Weights, widths and both centers of the RBF networks, neuron by neuron.
    net: [Vec<L>; 4],
    /// Each lane's own disturbance (its random generator lives there).
    disturbances: Vec<DisturbanceSignal<'r>>,
    play: Play<'r>,
    /// The sample being taken.
    k: usize,
    runs: &'a [(&'r Setup, &'r Law)],
    /// Each lane's controller state, written from the lanes when read.
    states: Vec<LawState>,
}

impl Joint<L> for BatchJoint<'_, '_> {
    #[inline(always)]
    fn reference(&self) -> &Reference {
        &self.runs[0].0.reference
    }

    #[inline(always)]
    fn begin_disturbance(&mut self, k: usize) {
        self.k = k;
        match self.play {
            Play::Tones => self.disturbances[0].begin_sample(k),
            Play::Drawn => {
                for d in self.disturbances.iter_mut() {
                    d.begin_sample(k);
                }
            }
            Play::Zero | Play::Read(_) => {}
        }
    }

    #[inline(always)]
    fn measure(&mut self, outputs: &[L; 4]) -> [L; 3] {
        match &mut self.sensors {
            Sensors::Ideal => [outputs[0], outputs[1], outputs[2]],
            Sensors::Filtered(q, f, s) => {
                let theta = quantize(outputs[0], *q);
                [theta, f.step(s, theta), quantize(outputs[2], *q)]
            }
        }
    }

    #[inline(always)]
    fn control(&mut self, (r, r_dot, r_ddot): (f64, f64, f64), y: &[L; 3], _t: f64) -> Step<L> {
        let input = Input {
            r: L::splat(r),
            r_dot: L::splat(r_dot),
            r_ddot: L::splat(r_ddot),
            theta: y[0],
            theta_dot: y[1],
            phi: y[2],
        };
        match &self.laws {
            Laws::Model(c) => c.step(&mut self.v, &input),
            Laws::Rbf(law) => {
                let [w, wb, c0, c1] = &mut self.net;
                law.step(&mut self.v, [w, wb, c0, c1], &input)
            }
        }
    }

    #[inline(always)]
    fn actuate(&mut self, _k: usize, u: L) -> L {
        match self.limit {
            Some(limit) => u.clamp(-limit, limit),
            None => u,
        }
    }

    #[inline(always)]
    fn disturbance_at_sample(&self) -> L {
        match &self.play {
            Play::Zero => L::splat(0.0),
            Play::Tones => L::splat(self.disturbances[0].at_sample()),
            Play::Drawn => L::from_fn(|i| self.disturbances[i].at_sample()),
            Play::Read(values) => L::from_fn(|i| values[i][self.k]),
        }
    }

    #[inline(always)]
    fn signal(&self) -> &DisturbanceSignal<'_> {
        &self.disturbances[0]
    }

    #[inline(always)]
    fn bounded(&self, u: L) -> L {
        // `0·u` is NaN where `u` is not finite; the magnitudes' sum clears a lane in two
        // operations a value, the values one by one only where it does not.
        let mut sums = [
            u * L::splat(0.0) + self.v.abs(),
            L::splat(0.0),
            L::splat(0.0),
            L::splat(0.0),
        ];
        for part in &self.net {
            let (whole, rest) = part.as_chunks::<4>();
            for four in whole {
                for (s, p) in sums.iter_mut().zip(four) {
                    *s = *s + p.abs();
                }
            }
            for (s, p) in sums.iter_mut().zip(rest) {
                *s = *s + p.abs();
            }
        }
        let quick = ((sums[0] + sums[1]) + (sums[2] + sums[3])).within_flag(DIVERGENCE_LIMIT);
        if (0..LANES).all(|i| quick.lane(i) != 0.0) {
            return quick;
        }
        let mut ok = u.within_flag(f64::MAX) * self.v.within_flag(DIVERGENCE_LIMIT);
        for value in self.net.iter().flatten() {
            ok = ok * value.within_flag(DIVERGENCE_LIMIT);
        }
        ok
    }

    #[inline(always)]
    fn state(&mut self, lane: usize) -> &LawState {
        store(self.v, &self.net, lane, &mut self.states[lane]);
        &self.states[lane]
    }

    fn run(&self, lane: usize) -> (&Setup, &Law) {
        self.runs[lane]
    }
}

/// Writes lane `i` of the super-twisting integral `v` and the network `net` into `state`.
fn store(v: L, net: &[Vec<L>; 4], i: usize, state: &mut LawState) {
    match state {
        LawState::Model(s) => s.v = v.lane(i),
        LawState::Rbf(s) => {
            s.v = v.lane(i);
            let [c0, c1] = &mut s.net.centers;
            for (to, from) in [&mut s.net.weights, &mut s.net.widths, c0, c1]
                .into_iter()
                .zip(net)
            {
                for (t, f) in to.iter_mut().zip(from) {
                    *t = f.lane(i);
                }
            }
        }
        LawState::OpenLoop(_) | LawState::ModelF32(_) | LawState::RbfF32(_) => {
            unreachable!("f32 laws never run in lanes")
        }
    }
}

/// A batch's [`LaneObserver`], watching the one loop: each sample as a [`LaneRecord`].
struct LaneWatch<'o, B> {
    observer: &'o mut B,
    /// Whether the observer reads the controller states.
    keep_states: bool,
    /// The lanes' controller states as the observer reads them.
    states: Vec<LawState>,
}

impl<B: LaneObserver> Watch<L> for LaneWatch<'_, B> {
    fn init(&mut self, _joint: usize, lane: usize, setup: &Setup, law: &Law) {
        self.observer.observe_init(lane, setup, law);
    }

    #[inline(always)]
    fn sample<J: Joint<L>>(&mut self, _: usize, r: &Sampled<L>, part: &mut J, active: &[bool]) {
        if self.keep_states {
            for (lane, state) in self.states.iter_mut().enumerate().take(active.len()) {
                state.copy_from(part.state(lane));
            }
        }
        let mut lanes = [false; LANES];
        for (lane, active) in lanes.iter_mut().zip(active) {
            *lane = *active;
        }
        self.observer.observe_samples(
            &LaneRecord {
                k: r.k,
                t: r.t,
                reference: r.reference,
                segment: r.segment,
                since_segment: r.since_segment,
                x: r.x,
                y: r.y,
                out: r.out,
                u: r.u,
                disturbance: r.disturbance,
                active: &lanes,
            },
            &self.states,
        );
    }

    fn finish(&mut self, _joint: usize, lane: usize, outcome: &Outcome, state: &LawState) {
        self.observer.observe_final(lane, outcome, state);
    }
}
