//! A coupled run: one plant of several joints ([`Dynamics`]), a controller per joint, all
//! acting at the same samples.

use crate::LANES;
use crate::disturbance::{Disturbance, DisturbanceSignal};
use crate::dynamics::{Dynamics, Stages};
use crate::error::SimError;
use crate::integrator::{Dopri, Integrator, IntegratorKind, dopri5};
use crate::law::{Law, LawState};
use crate::run::{Checked, Observer, Outcome, Setup};
use crate::sample::{
    self, Advance, Disturbances, Each, Joint, JointLoop, JointState, Sampled, Watch, Width,
};
use nalgebra::DMatrix;
use supertwist_core::{Measured, Real, Step};

/// A plant of several joints with a checked run per joint: each joint's sensor, reference,
/// disturbance, torque limit, delay and controller are those of its [`Checked`] run; its
/// `plant` and `integrator` are not used (a joint's `plant` describes it alone, as a
/// decoupled model would), the coupled plant and `integrator` are.
#[derive(Clone, Debug)]
pub struct Coupled<P> {
    plant: P,
    integrator: Integrator,
    joints: Vec<Checked>,
}

impl<P: Dynamics> Coupled<P> {
    /// `plant` with `joints[j]` the run of its joint `j`: one run per joint, all of one sample
    /// time and length, and an integrator that can run the plant (`exact` needs
    /// [`Dynamics::linear`]).
    pub fn new(plant: P, integrator: Integrator, joints: Vec<Checked>) -> Result<Self, SimError> {
        if plant.states() == 0 {
            return Err(SimError::invalid(
                "states",
                "a plant needs at least one state",
            ));
        }
        if joints.len() != plant.joints() {
            return Err(SimError::invalid(
                "joints",
                format!(
                    "the plant has {} joints: one run each, got {}",
                    plant.joints(),
                    joints.len()
                ),
            ));
        }
        let first = joints[0].setup();
        if joints
            .iter()
            .any(|j| j.setup().ts != first.ts || j.setup().samples != first.samples)
        {
            return Err(SimError::invalid(
                "ts",
                "every joint of a coupled plant runs at one sample time for one length",
            ));
        }
        integrator.check_for(plant.linear().is_some())?;
        Ok(Coupled {
            plant,
            integrator,
            joints,
        })
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The run of each joint.
    pub fn joints(&self) -> &[Checked] {
        &self.joints
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Runs the coupled loop from the zero state, reporting joint `j` to `observers[j]` (one
    /// per joint; `&mut ()` for a joint not watched). At each `t_k = k Ts`, in the order of
    /// docs/spec.md §4:
    ///
    /// 1. measure the plant at `t_k`;
    /// 2. reference, errors, sliding variable, RBF outputs (inside the controller);
    /// 3. `u_k` from the current state, then the torque limit and the delay;
    /// 4. report the sample; the controller state has advanced by its own update;
    ///
    /// steps 1 to 4 for each joint in turn, each controller seeing only its own joint's
    /// measurements; then
    ///
    /// 5. hold every joint's applied torque over `[t_k, t_k+1)` and advance the plant;
    ///
    /// then the divergence test on the plant's and every controller's state. The joints of
    /// one plant diverge together: the run ends for all at that sample, with one outcome.
    ///
    /// Compiled for each instruction set, run on the best the processor has (the numbers
    /// are the same on all).
    pub fn simulate(&self, observers: &mut [&mut dyn Observer]) -> Outcome {
        assert_eq!(observers.len(), self.joints.len(), "one observer per joint");
        pulp::Arch::new().dispatch(SimulateCoupled {
            run: self,
            observers,
        })
    }
}

impl<P> Coupled<P> {
    /// Each joint's loop state at `t = 0`, its disturbance played from its setup's.
    fn start_joints(&self) -> Vec<JointState<'_>> {
        self.joints
            .iter()
            .map(|c| {
                JointState::start(
                    c.setup(),
                    c.law(),
                    c.setup().disturbance.signal(c.setup().ts),
                )
                .expect("a checked run passes the checks the loop makes")
            })
            .collect()
    }
}

impl<P: Dynamics + PartialEq> Coupled<P> {
    /// Whether `self` and `other` can run side by side in SIMD lanes
    /// ([`Coupled::simulate_lanes`]): one plant, one integrator (RK4 or `exact`), one sample
    /// time and length, and for each joint one reference and one kind of disturbance (one
    /// set of tones for a multisine). Their controllers, sensors, torque limits, delays and
    /// disturbance values are each their own.
    pub fn share_lanes(&self, other: &Self) -> bool {
        let (a, b) = (self.joints[0].setup(), other.joints[0].setup());
        self.plant == other.plant
            && self.integrator == other.integrator
            && matches!(
                self.integrator.kind,
                IntegratorKind::Rk4 | IntegratorKind::Exact
            )
            && a.ts == b.ts
            && a.samples == b.samples
            && self.joints.iter().zip(&other.joints).all(|(x, y)| {
                let (x, y) = (x.setup(), y.setup());
                x.reference == y.reference
                    && crate::batch::same_disturbance_kind(&x.disturbance, &y.disturbance)
            })
    }

    /// Runs 2 to [`crate::LANES`] coupled runs that share lanes ([`Coupled::share_lanes`])
    /// side by side: the plant's integration in SIMD lanes, one run a lane, and each lane's
    /// controllers as [`Coupled::simulate`] runs them. Lane `i` reports its joint `j` to
    /// `observers[i][j]`. Each lane's numbers are those of [`Coupled::simulate`] on its run,
    /// operation for operation; `None` if the runs do not share lanes.
    pub fn simulate_lanes(
        runs: &[&Self],
        observers: &mut [&mut [&mut dyn Observer]],
    ) -> Option<Vec<Outcome>> {
        assert!(
            (2..=LANES).contains(&runs.len()),
            "2 to {LANES} runs side by side"
        );
        assert_eq!(observers.len(), runs.len(), "one set of observers per run");
        for (run, o) in runs.iter().zip(observers.iter()) {
            assert_eq!(o.len(), run.joints.len(), "one observer per joint");
        }
        if !runs.iter().all(|r| runs[0].share_lanes(r)) {
            return None;
        }
        Some(pulp::Arch::new().dispatch(SimulateLanes { runs, observers }))
    }
}

/// [`Coupled::simulate_lanes`] as an operation for [`pulp::Arch::dispatch`].
struct SimulateLanes<'a, 's, 'o, 'p, P> {
    runs: &'a [&'a Coupled<P>],
    observers: &'s mut [&'o mut [&'p mut dyn Observer]],
}

impl<P: Dynamics> pulp::WithSimd for SimulateLanes<'_, '_, '_, '_, P> {
    type Output = Vec<Outcome>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Vec<Outcome> {
        let runs = self.runs;
        let mut live: Vec<Vec<JointState>> = runs.iter().map(|run| run.start_joints()).collect();
        // Joint by joint, each a lane per run: every run's joints taken in turn.
        let mut each_run: Vec<_> = runs
            .iter()
            .zip(&mut live)
            .map(|(run, live)| run.joints.iter().zip(live))
            .collect();
        let mut joints: Vec<PerLane> = (0..runs[0].joints.len())
            .map(|_| PerLane {
                lanes: each_run
                    .iter_mut()
                    .map(|joints| {
                        let (c, live) = joints
                            .next()
                            .expect("runs that share lanes: one joint count");
                        JointLoop::new(c.setup(), c.law(), live)
                    })
                    .collect(),
            })
            .collect();
        let run = runs[0];
        let disturbances: Vec<&Disturbance> =
            run.joints.iter().map(|c| &c.setup().disturbance).collect();
        let mut watch = EachLane(self.observers);
        match run.plant.states() {
            4 => lanes_with::<P, [L; 4]>(run, &disturbances, &mut joints, &mut watch, runs.len()),
            8 => lanes_with::<P, [L; 8]>(run, &disturbances, &mut joints, &mut watch, runs.len()),
            _ => lanes_with::<P, Vec<L>>(run, &disturbances, &mut joints, &mut watch, runs.len()),
        }
    }
}

type L = crate::LaneValues;

/// The loop of coupled runs side by side, the plant's state in `X`; `run` stands for all
/// (they share its plant, integrator and disturbance kinds).
#[inline(always)]
fn lanes_with<P: Dynamics, X: Buf<L>>(
    run: &Coupled<P>,
    disturbances: &[&Disturbance],
    joints: &mut [PerLane],
    watch: &mut EachLane,
    real: usize,
) -> Vec<Outcome> {
    let first = run.joints[0].setup();
    let mut integrating: Integrating<L, X> =
        Integrating::start(&run.plant, run.integrator, first.ts, disturbances);
    let mut plant = Moving {
        plant: &run.plant,
        int: &mut integrating,
    };
    sample::run(
        &mut plant,
        X::zeros(run.plant.states()),
        joints,
        (first.samples, first.ts),
        watch,
        real,
    )
}

/// One joint of runs side by side: each lane's sensor, controller, actuator and disturbance
/// its run's own, computed lane by lane as [`Coupled::simulate`] computes them (loops, not
/// closures, which could be left out of line, outside the dispatched instruction set). Lanes
/// past the runs' count hold no run: they are given no torque and never watched.
struct PerLane<'a, 'd> {
    lanes: Vec<JointLoop<'a, 'd>>,
}

impl Joint<L> for PerLane<'_, '_> {
    #[inline(always)]
    fn reference(&self) -> &crate::Reference {
        self.lanes[0].reference()
    }

    #[inline(always)]
    fn begin_disturbance(&mut self, k: usize) {
        let (first, rest) = self.lanes.split_first_mut().expect("a lane at least");
        first.begin_disturbance(k);
        for j in rest {
            j.begin_disturbance_like(k, first);
        }
    }

    #[inline(always)]
    fn measure(&mut self, outputs: &[L; 4]) -> [L; 3] {
        let mut y = [L::splat(0.0); 3];
        for (i, j) in self.lanes.iter_mut().enumerate() {
            let m = j.measure(&outputs.map(|v| v.lane(i)));
            for (y, m) in y.iter_mut().zip([m.theta, m.theta_dot, m.phi]) {
                y.0[i] = m;
            }
        }
        y
    }

    #[inline(always)]
    fn control(&mut self, r: (f64, f64, f64), y: &[L; 3], t: f64) -> Step<L> {
        let mut out = Step {
            u: L::splat(0.0),
            e: L::splat(0.0),
            e_dot: L::splat(0.0),
            zeta: L::splat(0.0),
            f_hat: L::splat(0.0),
            width_projections: L::splat(0.0),
            silent: L::splat(0.0),
        };
        for (i, j) in self.lanes.iter_mut().enumerate() {
            let m = Measured {
                theta: y[0].lane(i),
                theta_dot: y[1].lane(i),
                phi: y[2].lane(i),
            };
            let o = j.control(r, &m, t);
            out.u.0[i] = o.u;
            out.e.0[i] = o.e;
            out.e_dot.0[i] = o.e_dot;
            out.zeta.0[i] = o.zeta;
            out.f_hat.0[i] = o.f_hat;
            out.width_projections.0[i] = f64::from(o.width_projections);
            out.silent.0[i] = if o.silent { 1.0 } else { 0.0 };
        }
        out
    }

    #[inline(always)]
    fn actuate(&mut self, k: usize, u: L) -> L {
        let mut applied = L::splat(0.0);
        for (i, j) in self.lanes.iter_mut().enumerate() {
            applied.0[i] = j.actuate(k, u.lane(i));
        }
        applied
    }

    #[inline(always)]
    fn disturbance_at_sample(&self) -> L {
        let mut d = L::splat(0.0);
        for (i, j) in self.lanes.iter().enumerate() {
            d.0[i] = j.disturbance_at_sample();
        }
        d
    }

    #[inline(always)]
    fn signal(&self) -> &DisturbanceSignal<'_> {
        self.lanes[0].signal()
    }

    #[inline(always)]
    fn bounded(&self, u: L) -> L {
        // Lanes without a run pass (0 would end the batch).
        let mut ok = L::splat(1.0);
        for (i, j) in self.lanes.iter().enumerate() {
            ok.0[i] = j.bounded(u.lane(i));
        }
        ok
    }

    #[inline(always)]
    fn state(&mut self, lane: usize) -> &LawState {
        self.lanes[lane].state(0)
    }

    fn run(&self, lane: usize) -> (&Setup, &Law) {
        self.lanes[lane].run(0)
    }
}

/// An observer per joint of each lane's run, each fed its own run's [`crate::Record`].
struct EachLane<'s, 'o, 'p>(&'s mut [&'o mut [&'p mut dyn Observer]]);

impl Watch<L> for EachLane<'_, '_, '_> {
    fn init(&mut self, joint: usize, lane: usize, setup: &Setup, law: &Law) {
        self.0[lane][joint].observe_init(setup, law);
    }

    #[inline(always)]
    fn sample<J: Joint<L>>(&mut self, joint: usize, r: &Sampled<L>, part: &mut J, active: &[bool]) {
        for (lane, observers) in self.0.iter_mut().enumerate() {
            if active[lane] {
                observers[joint].observe_sample(&r.record(lane), part.state(lane));
            }
        }
    }

    fn finish(&mut self, joint: usize, lane: usize, outcome: &Outcome, state: &LawState) {
        self.0[lane][joint].observe_final(outcome, state);
    }
}

/// [`Coupled::simulate`] as an operation for [`pulp::Arch::dispatch`].
struct SimulateCoupled<'a, 's, 'o, P> {
    run: &'a Coupled<P>,
    observers: &'s mut [&'o mut dyn Observer],
}

impl<P: Dynamics> pulp::WithSimd for SimulateCoupled<'_, '_, '_, P> {
    type Output = Outcome;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) -> Outcome {
        let run = self.run;
        let mut live = run.start_joints();
        let mut joints: Vec<JointLoop> = run
            .joints
            .iter()
            .zip(&mut live)
            .map(|(c, live)| JointLoop::new(c.setup(), c.law(), live))
            .collect();
        let disturbances: Vec<&Disturbance> =
            run.joints.iter().map(|c| &c.setup().disturbance).collect();
        // The robot's eight states (or a joint's four) as an array: the loops compiled for
        // that size.
        match run.plant.states() {
            4 => run_with::<P, [f64; 4]>(run, &disturbances, &mut joints, self.observers),
            8 => run_with::<P, [f64; 8]>(run, &disturbances, &mut joints, self.observers),
            _ => run_with::<P, Vec<f64>>(run, &disturbances, &mut joints, self.observers),
        }
    }
}

/// The loop of a coupled run with its state in `X`.
#[inline(always)]
fn run_with<P: Dynamics, X: Buf<f64>>(
    run: &Coupled<P>,
    disturbances: &[&Disturbance],
    joints: &mut [JointLoop],
    observers: &mut [&mut dyn Observer],
) -> Outcome {
    let first = run.joints[0].setup();
    let mut integrating: Integrating<f64, X> =
        Integrating::start(&run.plant, run.integrator, first.ts, disturbances);
    let mut plant = Moving {
        plant: &run.plant,
        int: &mut integrating,
    };
    let x = X::zeros(run.plant.states());
    let watch = &mut Each(observers);
    sample::run(&mut plant, x, joints, (first.samples, first.ts), watch, 1)[0]
}

/// A plant's state, values `T`: an array where its size is known when compiling (the loops
/// then unroll and check no bounds), else a vector.
pub(crate) trait Buf<T>: AsRef<[T]> + AsMut<[T]> {
    fn zeros(n: usize) -> Self;
}

impl<T: Real, const N: usize> Buf<T> for [T; N] {
    #[inline(always)]
    fn zeros(_n: usize) -> Self {
        [T::splat(0.0); N]
    }
}

impl<T: Real> Buf<T> for Vec<T> {
    fn zeros(n: usize) -> Self {
        vec![T::splat(0.0); n]
    }
}

/// How a coupled plant is advanced over one sample.
#[derive(Clone, Debug)]
enum Method {
    /// A linear plant with held torques (RK4 or `exact`): the whole sample as one affine
    /// map, `x+ = ms x + bu τ` (`ms` row-major `n × n`, `bu` `n × joints`).
    Affine { ms: Vec<f64>, bu: Vec<f64> },
    /// Classical RK4, `substeps` steps of `h`, each disturbance at the stage times.
    Rk4 { substeps: usize, h: f64 },
    /// The matrix exponential per substep (`phi` `n × n`, `gamma` `n × joints`), each
    /// disturbance held over a substep.
    Exact {
        substeps: usize,
        phi: Vec<f64>,
        gamma: Vec<f64>,
    },
    /// Adaptive Dormand–Prince 5(4), its step carried from sample to sample.
    Dopri5 {
        tolerances: (f64, f64),
        h_guess: f64,
        scratch: Dopri,
    },
}

/// A coupled plant during a run: the plant, and its integrator's state and scratch.
pub(crate) struct Moving<'p, P, T, X> {
    pub(crate) plant: &'p P,
    pub(crate) int: &'p mut Integrating<T, X>,
}

/// A coupled plant's integrator during a run, of values `T` (one run, or runs in lanes),
/// states in `X`: what it keeps from sample to sample, owning all of it (a loop stepped by
/// its caller keeps it between calls).
#[derive(Clone, Debug)]
pub(crate) struct Integrating<T, X> {
    method: Method,
    ts: f64,
    /// The torque of each joint at one time (for Dormand–Prince, whose stages fall anywhere).
    tau: Vec<T>,
    /// RK4's stages and trial state, `n` values each.
    stages: [X; 5],
    /// Per joint, for each tone of a multisine in turn, `cos ωτ` at each offset `τ = i h / 2`
    /// into a sample (`i = 0 … 2 substeps`), then `sin ωτ` at each: a tone at a stage time
    /// is then its phase at the sample rotated, `sin(θ_k + ωτ) = sin θ_k cos ωτ + cos θ_k sin
    /// ωτ`, without a sine of a large argument per stage, and every stage at once in vectors.
    rotations: Vec<Vec<f64>>,
    /// A joint's disturbance at each stage of a sample.
    stage_l: Vec<f64>,
    /// The torques of one sample at its stages, `joints` values per stage.
    stage_tau: Vec<T>,
}

/// `l_i += a (sin θ cos ωτ_i + cos θ sin ωτ_i)` at every stage `i`: a tone of amplitude `a`
/// and phase `θ` at the sample, at the stages' offsets `τ_i`. Four stages at a time in
/// whole vectors (a loop over the stages is left scalar), the same operations on each.
#[inline(always)]
fn add_tone(l: &mut [f64], (cos, sin): (&[f64], &[f64]), a: f64, (sn, cs): (f64, f64)) {
    use supertwist_core::Lanes;
    let (l4, l_rest) = l.as_chunks_mut::<4>();
    let (c4, c_rest) = cos.as_chunks::<4>();
    let (s4, s_rest) = sin.as_chunks::<4>();
    let (a4, sn4, cs4) = (Lanes::splat(a), Lanes::splat(sn), Lanes::splat(cs));
    for ((l, c), s) in l4.iter_mut().zip(c4).zip(s4) {
        *l = (Lanes(*l) + a4 * (sn4 * Lanes(*c) + cs4 * Lanes(*s))).0;
    }
    for ((l, &c), &s) in l_rest.iter_mut().zip(c_rest).zip(s_rest) {
        *l += a * (sn * c + cs * s);
    }
}

/// `y += m x` for row-major `m` of `x.len()` columns.
#[inline(always)]
fn matvec_add<T: Real>(m: &[f64], x: &[T], y: &mut [T]) {
    let cols = x.len();
    for (yi, row) in y.iter_mut().zip(m.chunks_exact(cols)) {
        let mut dot = T::splat(-0.0);
        for (a, b) in row.iter().zip(x) {
            dot = dot + T::splat(*a) * *b;
        }
        *yi = *yi + dot;
    }
}

/// `a b` of row-major `a` (`r × k`) and `b` (`k × c`).
fn matmul(a: &[f64], b: &[f64], k: usize, c: usize) -> Vec<f64> {
    let r = a.len() / k;
    let mut out = vec![0.0; r * c];
    for i in 0..r {
        for j in 0..c {
            out[i * c + j] = (0..k).map(|l| a[i * k + l] * b[l * c + j]).sum();
        }
    }
    out
}

impl<T: Width, X: Buf<T>> Integrating<T, X> {
    /// The integrator of `plant` for a run at `ts` with these disturbances, one per joint.
    pub(crate) fn start<P: Dynamics>(
        plant: &P,
        integrator: Integrator,
        ts: f64,
        disturbances: &[&Disturbance],
    ) -> Self {
        let (n, m) = (plant.states(), plant.joints());
        let substeps = integrator.substeps as usize;
        let h = ts / substeps as f64;
        let held = disturbances
            .iter()
            .all(|d| !matches!(d, Disturbance::Multisine(_)));
        let rotations = disturbances
            .iter()
            .map(|d| match d {
                Disturbance::Multisine(tones) => tones
                    .iter()
                    .flat_map(|tone| {
                        let w = 2.0 * core::f64::consts::PI * tone.frequency;
                        let (sin, cos): (Vec<f64>, Vec<f64>) = (0..=2 * substeps)
                            .map(|i| (w * (i as f64 * 0.5 * h)).sin_cos())
                            .unzip();
                        cos.into_iter().chain(sin)
                    })
                    .collect(),
                _ => vec![],
            })
            .collect();
        let mut moving = Integrating {
            method: Method::Rk4 { substeps, h },
            ts,
            tau: vec![T::splat(0.0); m],
            stages: core::array::from_fn(|_| X::zeros(n)),
            rotations,
            stage_l: vec![0.0; 2 * substeps + 1],
            stage_tau: vec![T::splat(0.0); (2 * substeps + 1) * m],
        };
        moving.method = match (integrator.kind, plant.linear()) {
            (IntegratorKind::Rk4, Some(_)) if held => {
                let (sub, g) = rk4_map(plant, h);
                compose(&sub, &g, n, m, substeps)
            }
            (IntegratorKind::Rk4, _) => Method::Rk4 { substeps, h },
            (IntegratorKind::Exact, Some((a, b))) => {
                let (phi, gamma) = exponential(&a, &b, n, m, h);
                if held {
                    compose(&phi, &gamma, n, m, substeps)
                } else {
                    Method::Exact {
                        substeps,
                        phi,
                        gamma,
                    }
                }
            }
            (IntegratorKind::Exact, None) => unreachable!("checked: 'exact' needs a linear plant"),
            (IntegratorKind::Dopri5 { rtol, atol }, _) => Method::Dopri5 {
                tolerances: (rtol, atol),
                h_guess: ts,
                scratch: Dopri::new(n),
            },
        };
        moving
    }
}

/// One RK4 step of `h` with the torques held, as the affine map `(M, G)`: found by stepping
/// the unit states and unit torques (exact: the step is linear in both).
fn rk4_map<P: Dynamics>(plant: &P, h: f64) -> (Vec<f64>, Vec<f64>) {
    let (n, m) = (plant.states(), plant.joints());
    let mut ms = vec![0.0; n * n];
    let mut g = vec![0.0; n * m];
    let mut x = vec![0.0; n];
    let mut stages: [Vec<f64>; 5] = core::array::from_fn(|_| vec![0.0; n]);
    let mut tau = vec![0.0; m];
    for c in 0..n + m {
        x.fill(0.0);
        tau.fill(0.0);
        if c < n {
            x[c] = 1.0;
        } else {
            tau[c - n] = 1.0;
        }
        rk4_step(
            &mut plant.stages(),
            &mut stages,
            &mut x,
            h,
            [&tau, &tau, &tau],
        );
        for r in 0..n {
            if c < n {
                ms[r * n + c] = x[r];
            } else {
                g[r * m + c - n] = x[r];
            }
        }
    }
    (ms, g)
}

/// `substeps` steps of the map `(M, G)` as one: Horner, `ms = M ms`, `bu = M bu + G`.
fn compose(sub: &[f64], g: &[f64], n: usize, m: usize, substeps: usize) -> Method {
    let mut ms = vec![0.0; n * n];
    for i in 0..n {
        ms[i * n + i] = 1.0;
    }
    let mut bu = vec![0.0; n * m];
    for _ in 0..substeps {
        ms = matmul(sub, &ms, n, n);
        bu = matmul(sub, &bu, n, m);
        for (b, gi) in bu.iter_mut().zip(g) {
            *b += gi;
        }
    }
    Method::Affine { ms, bu }
}

/// `steps` classical RK4 steps of `h` of `plant` from `x`, the torques `tau` (one per joint)
/// held: the integrator a coupled run uses between samples, for checks against theory
/// (energy, convergence order) and for users who integrate a plant of their own. Compiled
/// for each instruction set and run on the best the processor has, as the simulator's loops
/// are (the numbers are the same on all); no allocation for a plant of 4 or 8 states. The
/// plant's [`Dynamics::stages`] are taken once for all `steps`.
pub fn rk4<P: Dynamics>(plant: &P, x: &mut [f64], tau: &[f64], h: f64, steps: usize) {
    assert_eq!(x.len(), plant.states(), "one value per state");
    assert_eq!(tau.len(), plant.joints(), "one torque per joint");
    pulp::Arch::new().dispatch(Rk4 {
        plant,
        x,
        tau,
        h,
        steps,
    });
}

/// [`rk4`] as an operation for [`pulp::Arch::dispatch`].
struct Rk4<'a, P> {
    plant: &'a P,
    x: &'a mut [f64],
    tau: &'a [f64],
    h: f64,
    steps: usize,
}

impl<P: Dynamics> pulp::WithSimd for Rk4<'_, P> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        #[inline(always)]
        fn steps<P: Dynamics, X: Buf<f64>>(run: Rk4<'_, P>) {
            let mut stages: [X; 5] = core::array::from_fn(|_| X::zeros(run.x.len()));
            let mut f = run.plant.stages();
            for _ in 0..run.steps {
                rk4_step(&mut f, &mut stages, run.x, run.h, [run.tau; 3]);
            }
        }
        match self.x.len() {
            4 => steps::<P, [f64; 4]>(self),
            8 => steps::<P, [f64; 8]>(self),
            _ => steps::<P, Vec<f64>>(self),
        }
    }
}

/// One classical RK4 step of `h` from `x` with the derivative `f`, `tau` the torques at its
/// start, middle and end (one per joint each); `stages` holds the four slopes and the trial
/// state.
#[inline(always)]
fn rk4_step<T: Real, X: Buf<T>>(
    f: &mut impl Stages<T>,
    stages: &mut [X; 5],
    x: &mut [T],
    h: f64,
    [start, middle, end]: [&[T]; 3],
) {
    let [k1, k2, k3, k4, xs] = stages.each_mut().map(|s| s.as_mut());
    let trial = |xs: &mut [T], x: &[T], a: f64, k: &[T]| {
        for ((s, x), k) in xs.iter_mut().zip(x).zip(k) {
            *s = *x + T::splat(a) * *k;
        }
    };
    f.deriv(x, start, k1);
    trial(xs, x, 0.5 * h, k1);
    f.deriv(xs, middle, k2);
    trial(xs, x, 0.5 * h, k2);
    f.deriv(xs, middle, k3);
    trial(xs, x, h, k3);
    f.deriv(xs, end, k4);
    let (sixth, two) = (T::splat(h / 6.0), T::splat(2.0));
    let slopes = k1.iter().zip(&*k2).zip(&*k3).zip(&*k4);
    for (x, (((k1, k2), k3), k4)) in x.iter_mut().zip(slopes) {
        *x = *x + sixth * (*k1 + two * (*k2 + *k3) + *k4);
    }
}

/// `(Φ, Γ)` with `Φ = exp(A h)`, `Γ = ∫₀ʰ exp(A s) ds B`, from the exponential of the
/// augmented matrix `[[A h, B h], [0, 0]]` (row-major, `n × n` and `n × m`).
fn exponential(a: &[f64], b: &[f64], n: usize, m: usize, h: f64) -> (Vec<f64>, Vec<f64>) {
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    for i in 0..n {
        for j in 0..n {
            aug[(i, j)] = a[i * n + j] * h;
        }
        for j in 0..m {
            aug[(i, n + j)] = b[i * m + j] * h;
        }
    }
    let e = aug.exp();
    let phi = (0..n * n).map(|k| e[(k / n, k % n)]).collect();
    let gamma = (0..n * m).map(|k| e[(k / m, n + k % m)]).collect();
    (phi, gamma)
}

impl<P: Dynamics, T: Width, X: Buf<T>> Advance<T> for Moving<'_, P, T, X> {
    type State = X;

    #[inline(always)]
    fn outputs(&self, x: &X, joint: usize) -> [T; 4] {
        self.plant.joint_state(x.as_ref(), joint)
    }

    #[inline(always)]
    fn advance<D: Disturbances<T> + ?Sized>(&mut self, x: &mut X, t: f64, u: &[T], ds: &D) {
        let x = x.as_mut();
        // The torque of each joint at each stage `i h / 2` into the sample, `m` values a
        // stage: its own, plus its disturbance (held, or its tones rotated from their phases
        // at the sample).
        let m = u.len();
        // The stages this sample's method reads: every half substep for RK4, the substeps'
        // starts for `exact`, the sample's start for the affine map; Dormand–Prince's stage
        // times are its own (below).
        let stages = match &self.int.method {
            Method::Rk4 { .. } => self.int.stage_tau.len() / m,
            Method::Exact { substeps, .. } => 2 * substeps - 1,
            Method::Affine { .. } => 1,
            Method::Dopri5 { .. } => 0,
        };
        for (j, &u) in u.iter().enumerate() {
            let d = ds.signal(j);
            if d.is_held() {
                let held = u + ds.held(j);
                for i in 0..stages {
                    self.int.stage_tau[i * m + j] = held;
                }
                continue;
            }
            // Tone by tone, every stage at once; each stage's sum in the tones' order.
            let (tones, phases) = d.tones();
            let per_tone = self.int.stage_l.len();
            let l = &mut self.int.stage_l[..stages];
            l.fill(-0.0);
            let rotations = self.int.rotations[j].chunks_exact(2 * per_tone);
            for ((tone, &(sn, cs)), rotation) in tones.iter().zip(phases).zip(rotations) {
                let (cos, sin) = rotation.split_at(per_tone);
                add_tone(
                    l,
                    (&cos[..l.len()], &sin[..l.len()]),
                    tone.amplitude,
                    (sn, cs),
                );
            }
            for (i, l) in l.iter().enumerate() {
                self.int.stage_tau[i * m + j] = u + T::splat(*l);
            }
        }
        // The torques at stage `i`, read where they are.
        let stage_tau = &self.int.stage_tau;
        let at_stage = |i: usize| &stage_tau[i * m..(i + 1) * m];
        match &mut self.int.method {
            Method::Affine { ms, bu } => {
                let next = self.int.stages[0].as_mut();
                next.fill(T::splat(0.0));
                matvec_add(ms, x, next);
                matvec_add(bu, at_stage(0), next);
                x.copy_from_slice(next);
            }
            Method::Rk4 { substeps, h } => {
                let (substeps, h) = (*substeps, *h);
                let mut f = self.plant.stages();
                for i in 0..substeps {
                    let tau = [at_stage(2 * i), at_stage(2 * i + 1), at_stage(2 * i + 2)];
                    rk4_step(&mut f, &mut self.int.stages, x, h, tau);
                }
            }
            Method::Exact {
                substeps,
                phi,
                gamma,
            } => {
                for i in 0..*substeps {
                    let next = self.int.stages[0].as_mut();
                    next.fill(T::splat(0.0));
                    matvec_add(phi, x, next);
                    matvec_add(gamma, at_stage(2 * i), next);
                    x.copy_from_slice(next);
                }
            }
            Method::Dopri5 {
                tolerances,
                h_guess,
                scratch,
            } => {
                // One run at a time: Dormand–Prince never runs in lanes.
                let one = "Dormand–Prince runs one run at a time";
                let tau = T::one_mut(&mut self.int.tau).expect(one);
                let (x, u) = (T::one_mut(x).expect(one), T::one(u).expect(one));
                let plant = self.plant;
                let n = x.len();
                // Stage times of an adaptive step are anywhere: each tone evaluated there.
                let at = |s: f64, tau: &mut [f64]| {
                    for (j, (tau, u)) in tau.iter_mut().zip(u).enumerate() {
                        let d = ds.signal(j);
                        *tau = if d.is_held() {
                            u + d.at_sample()
                        } else {
                            u + d.at(s)
                        };
                    }
                };
                dopri5(
                    &mut |x, s, dx| {
                        at(s, tau);
                        plant.deriv(x, tau, dx);
                    },
                    x,
                    n,
                    (t, self.int.ts),
                    *tolerances,
                    h_guess,
                    scratch,
                );
            }
        }
    }

    #[inline(always)]
    fn within_limit(&self, x: &X) -> T {
        sample::within_limit(x.as_ref())
    }
}
