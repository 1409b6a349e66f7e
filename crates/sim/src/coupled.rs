//! A coupled run: one plant of several joints ([`Dynamics`]), a controller per joint, all
//! acting at the same samples.

use crate::disturbance::Disturbance;
use crate::dynamics::Dynamics;
use crate::error::SimError;
use crate::integrator::{Dopri, Integrator, IntegratorKind, dopri5};
use crate::run::{Checked, DIVERGENCE_LIMIT, Observer, Outcome};
use crate::sample::{self, Advance, Disturbances, Each, JointLoop, JointState};
use nalgebra::DMatrix;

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
        let mut live: Vec<JointState> = run
            .joints
            .iter()
            .map(|c| {
                JointState::start(
                    c.setup(),
                    c.law(),
                    c.setup().disturbance.signal(c.setup().ts),
                )
                .expect("a checked run passes the checks the loop makes")
            })
            .collect();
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
fn run_with<P: Dynamics, X: Buf>(
    run: &Coupled<P>,
    disturbances: &[&Disturbance],
    joints: &mut [JointLoop],
    observers: &mut [&mut dyn Observer],
) -> Outcome {
    let first = run.joints[0].setup();
    let mut integrating: Integrating<X> =
        Integrating::start(&run.plant, run.integrator, first.ts, disturbances);
    let mut plant = Moving {
        plant: &run.plant,
        int: &mut integrating,
    };
    let x = X::zeros(run.plant.states());
    sample::run(
        &mut plant,
        x,
        joints,
        (first.samples, first.ts),
        &mut Each(observers),
    )
}

/// A plant's state: an array where its size is known when compiling (the loops then unroll
/// and check no bounds), else a vector.
pub(crate) trait Buf: AsRef<[f64]> + AsMut<[f64]> {
    fn zeros(n: usize) -> Self;
}

impl<const N: usize> Buf for [f64; N] {
    #[inline(always)]
    fn zeros(_n: usize) -> Self {
        [0.0; N]
    }
}

impl Buf for Vec<f64> {
    fn zeros(n: usize) -> Self {
        vec![0.0; n]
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
pub(crate) struct Moving<'p, P, X> {
    pub(crate) plant: &'p P,
    pub(crate) int: &'p mut Integrating<X>,
}

/// A coupled plant's integrator during a run, states in `X`: what it keeps from sample to
/// sample, owning all of it (a loop stepped by its caller keeps it between calls).
#[derive(Clone, Debug)]
pub(crate) struct Integrating<X> {
    method: Method,
    ts: f64,
    /// The torque of each joint at one time.
    tau: Vec<f64>,
    /// RK4's stages and trial state, `n` values each.
    stages: [X; 5],
    /// Per joint and tone of a multisine, `(cos ωτ, sin ωτ)` at the offsets `τ = i h / 2`
    /// into a sample (`i = 0 … 2 substeps`): a tone at a stage time is then its phase at the
    /// sample rotated, `sin(θ_k + ωτ) = sin θ_k cos ωτ + cos θ_k sin ωτ`, without a sine of a
    /// large argument per stage.
    rotations: Vec<Vec<Vec<(f64, f64)>>>,
    /// The torques of one sample at its stages, `joints` values per stage.
    stage_tau: Vec<f64>,
}

/// `y = m x` for row-major `m` of `x.len()` columns.
fn matvec_add(m: &[f64], x: &[f64], y: &mut [f64]) {
    let cols = x.len();
    for (yi, row) in y.iter_mut().zip(m.chunks_exact(cols)) {
        *yi += row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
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

impl<X: Buf> Integrating<X> {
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
                    .map(|tone| {
                        let w = 2.0 * core::f64::consts::PI * tone.frequency;
                        (0..=2 * substeps)
                            .map(|i| {
                                let (sin, cos) = (w * (i as f64 * 0.5 * h)).sin_cos();
                                (cos, sin)
                            })
                            .collect()
                    })
                    .collect(),
                _ => vec![],
            })
            .collect();
        let mut moving = Integrating {
            method: Method::Rk4 { substeps, h },
            ts,
            tau: vec![0.0; m],
            stages: core::array::from_fn(|_| X::zeros(n)),
            rotations,
            stage_tau: vec![0.0; (2 * substeps + 1) * m],
        };
        moving.method = match (integrator.kind, plant.linear()) {
            (IntegratorKind::Rk4, Some(_)) if held => {
                let (sub, g) = moving.rk4_map(plant, h);
                Self::compose(&sub, &g, n, m, substeps)
            }
            (IntegratorKind::Rk4, _) => Method::Rk4 { substeps, h },
            (IntegratorKind::Exact, Some((a, b))) => {
                let (phi, gamma) = exponential(&a, &b, n, m, h);
                if held {
                    Self::compose(&phi, &gamma, n, m, substeps)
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

    /// One RK4 step of `h` with the torques held, as the affine map `(M, G)`: found by
    /// stepping the unit states and unit torques (exact: the step is linear in both).
    fn rk4_map<P: Dynamics>(&mut self, plant: &P, h: f64) -> (Vec<f64>, Vec<f64>) {
        let (n, m) = (plant.states(), plant.joints());
        let mut ms = vec![0.0; n * n];
        let mut g = vec![0.0; n * m];
        let mut x = vec![0.0; n];
        for c in 0..n + m {
            x.fill(0.0);
            self.tau.fill(0.0);
            if c < n {
                x[c] = 1.0;
            } else {
                self.tau[c - n] = 1.0;
            }
            let held = self.tau.clone();
            rk4_step(
                plant,
                (&mut self.stages, &mut self.tau),
                &mut x,
                h,
                &mut |_, out| out.copy_from_slice(&held),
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
}

/// `steps` classical RK4 steps of `h` of `plant` from `x`, the torques `tau` (one per joint)
/// held: the integrator a coupled run uses between samples, for checks against theory
/// (energy, convergence order) and for users who integrate a plant of their own.
pub fn rk4<P: Dynamics>(plant: &P, x: &mut [f64], tau: &[f64], h: f64, steps: usize) {
    assert_eq!(x.len(), plant.states(), "one value per state");
    assert_eq!(tau.len(), plant.joints(), "one torque per joint");
    let mut stages: [Vec<f64>; 5] = core::array::from_fn(|_| vec![0.0; x.len()]);
    let mut held = tau.to_vec();
    for _ in 0..steps {
        rk4_step(plant, (&mut stages, &mut held), x, h, &mut |_, t| {
            t.copy_from_slice(tau)
        });
    }
}

/// One classical RK4 step of `h` from `x`, `torque(s, τ)` writing the torques at the stage
/// `s` (0 start, 1 middle, 2 end); `stages` holds the four slopes and the trial state.
#[inline(always)]
fn rk4_step<P: Dynamics, X: Buf>(
    plant: &P,
    (stages, tau): (&mut [X; 5], &mut [f64]),
    x: &mut [f64],
    h: f64,
    torque: &mut impl FnMut(usize, &mut [f64]),
) {
    let [k1, k2, k3, k4, xs] = stages.each_mut().map(|s| s.as_mut());
    let trial = |xs: &mut [f64], x: &[f64], a: f64, k: &[f64]| {
        for ((s, x), k) in xs.iter_mut().zip(x).zip(k) {
            *s = x + a * k;
        }
    };
    torque(0, tau);
    plant.deriv(x, tau, k1);
    torque(1, tau);
    trial(xs, x, 0.5 * h, k1);
    plant.deriv(xs, tau, k2);
    trial(xs, x, 0.5 * h, k2);
    plant.deriv(xs, tau, k3);
    torque(2, tau);
    trial(xs, x, h, k3);
    plant.deriv(xs, tau, k4);
    for j in 0..x.len() {
        x[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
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

impl<P: Dynamics, X: Buf> Advance for Moving<'_, P, X> {
    type State = X;

    #[inline(always)]
    fn outputs(&self, x: &X, joint: usize) -> [f64; 4] {
        self.plant.joint_state(x.as_ref(), joint)
    }

    #[inline(always)]
    fn advance<D: Disturbances + ?Sized>(&mut self, x: &mut X, t: f64, u: &[f64], ds: &D) {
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
        for (j, u) in u.iter().enumerate() {
            let d = ds.disturbance(j);
            if d.is_held() {
                let held = u + d.at_sample();
                for i in 0..stages {
                    self.int.stage_tau[i * m + j] = held;
                }
                continue;
            }
            let (tones, phases) = d.tones();
            for i in 0..stages {
                let l: f64 = tones
                    .iter()
                    .zip(phases)
                    .zip(&self.int.rotations[j])
                    .map(|((tone, (sn, cs)), rot)| {
                        let (c, s) = rot[i];
                        tone.amplitude * (sn * c + cs * s)
                    })
                    .sum();
                self.int.stage_tau[i * m + j] = u + l;
            }
        }
        let stage_tau = &self.int.stage_tau;
        let at_stage =
            |i: usize, tau: &mut [f64]| tau.copy_from_slice(&stage_tau[i * m..(i + 1) * m]);
        match &mut self.int.method {
            Method::Affine { ms, bu } => {
                at_stage(0, &mut self.int.tau);
                let next = self.int.stages[0].as_mut();
                next.fill(0.0);
                matvec_add(ms, x, next);
                matvec_add(bu, &self.int.tau, next);
                x.copy_from_slice(next);
            }
            Method::Rk4 { substeps, h } => {
                let (substeps, h) = (*substeps, *h);
                for i in 0..substeps {
                    rk4_step(
                        self.plant,
                        (&mut self.int.stages, &mut self.int.tau),
                        x,
                        h,
                        &mut |stage, tau| at_stage(2 * i + stage, tau),
                    );
                }
            }
            Method::Exact {
                substeps,
                phi,
                gamma,
            } => {
                for i in 0..*substeps {
                    at_stage(2 * i, &mut self.int.tau);
                    let next = self.int.stages[0].as_mut();
                    next.fill(0.0);
                    matvec_add(phi, x, next);
                    matvec_add(gamma, &self.int.tau, next);
                    x.copy_from_slice(next);
                }
            }
            Method::Dopri5 {
                tolerances,
                h_guess,
                scratch,
            } => {
                let (plant, tau) = (self.plant, &mut self.int.tau);
                let n = x.len();
                // Stage times of an adaptive step are anywhere: each tone evaluated there.
                let at = |s: f64, tau: &mut [f64]| {
                    for (j, (tau, u)) in tau.iter_mut().zip(u).enumerate() {
                        let d = ds.disturbance(j);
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
    fn within_limit(&self, x: &X) -> bool {
        x.as_ref().iter().all(|v| v.abs() <= DIVERGENCE_LIMIT)
    }
}
