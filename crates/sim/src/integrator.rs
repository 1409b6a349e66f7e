use crate::disturbance::{Disturbance, DisturbanceSignal, Tone};
use crate::error::{SimError, positive};
use crate::plant::Plant;
use nalgebra::SMatrix;
use supertwist_core::{Lanes, Real};

/// How the plant is advanced over one sample period with the torque held (docs/spec.md §4 step 5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegratorKind {
    /// Classical fourth-order Runge–Kutta, `substeps` steps of `Ts/substeps`, the disturbance
    /// evaluated at every stage time.
    Rk4,
    /// The matrix exponential of the linear plant, `substeps` steps with the disturbance held
    /// over each substep. Exact for a held input; refused with Coulomb friction.
    Exact,
    /// Adaptive Dormand–Prince 5(4) over each sample period, restarted at every sample (the
    /// input jumps there), with the step carried over as the next first guess.
    Dopri5 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
    },
}

/// The most substeps per sample.
pub const MAX_SUBSTEPS: u32 = 100_000;

/// An integrator choice with its substep count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Integrator {
    /// Which method.
    pub kind: IntegratorKind,
    /// Substeps per sample (RK4, exact); ignored by Dopri5.
    pub substeps: u32,
}

impl Integrator {
    /// RK4 with `substeps` steps per sample.
    pub fn rk4(substeps: u32) -> Self {
        Integrator {
            kind: IntegratorKind::Rk4,
            substeps,
        }
    }

    /// The matrix exponential with `substeps` disturbance holds per sample.
    pub fn exact(substeps: u32) -> Self {
        Integrator {
            kind: IntegratorKind::Exact,
            substeps,
        }
    }

    /// Dormand–Prince 5(4) with the given tolerances.
    pub fn dopri5(rtol: f64, atol: f64) -> Self {
        Integrator {
            kind: IntegratorKind::Dopri5 { rtol, atol },
            substeps: 1,
        }
    }

    /// Checks that this integrator can run `plant`, without preparing anything.
    pub fn check(&self, plant: &Plant) -> Result<(), SimError> {
        self.check_for(plant.linear().is_some())
    }

    /// Checks that this integrator can run a plant that is linear or not.
    pub(crate) fn check_for(&self, linear: bool) -> Result<(), SimError> {
        if self.substeps == 0 || self.substeps > MAX_SUBSTEPS {
            return Err(SimError::invalid(
                "substeps",
                format!(
                    "must be a whole number from 1 to {MAX_SUBSTEPS}, got {}",
                    self.substeps
                ),
            ));
        }
        match self.kind {
            IntegratorKind::Rk4 => {}
            IntegratorKind::Exact => {
                if !linear {
                    return Err(SimError::invalid(
                        "integrator",
                        "'exact' needs a linear plant: set motor_coulomb = 0 or use rk4",
                    ));
                }
            }
            IntegratorKind::Dopri5 { rtol, atol } => {
                positive("rtol", rtol)?;
                positive("atol", atol)?;
            }
        }
        Ok(())
    }

    /// Prepares the integrator for `plant` at sample time `ts`.
    pub fn start(&self, plant: &Plant, ts: f64) -> Result<Stepper, SimError> {
        self.start_for(plant, ts, &Disturbance::None)
    }

    /// Prepares the integrator for `plant` at sample time `ts`, precomputing what the
    /// disturbance `d` needs. For a linear plant, RK4 with the torque held is a fixed affine
    /// map of the state, the torque and the disturbance at the stage times: the whole sample's
    /// map is computed once here, and a sample costs one 4×4 product (plus one sine per tone).
    pub fn start_for(&self, plant: &Plant, ts: f64, d: &Disturbance) -> Result<Stepper, SimError> {
        self.check(plant)?;
        let n = self.substeps as usize;
        let h = ts / n as f64;
        let tones: &[Tone] = match d {
            Disturbance::Multisine(t) => t,
            _ => &[],
        };
        let method = match self.kind {
            IntegratorKind::Rk4 => Method::Rk4(plant.linear().map(|(a, b)| {
                let sub = rk4_affine(&a, &b, h);
                Affine::compose(&sub, n, h, tones)
            })),
            IntegratorKind::Exact => {
                let (a, b) = plant.linear().expect("checked: the plant is linear");
                let (phi, gamma) = discretize(&a, &b, h);
                let sub = Substep {
                    m: phi,
                    g: [gamma, [0.0; 4], [0.0; 4]],
                };
                Method::Exact {
                    phi,
                    gamma,
                    affine: Affine::compose(&sub, n, h, tones),
                }
            }
            IntegratorKind::Dopri5 { rtol, atol } => Method::Dopri5 {
                rtol,
                atol,
                h_guess: ts,
                scratch: Dopri::new(4),
            },
        };
        Ok(Stepper {
            method,
            substeps: n,
            h,
            ts,
        })
    }
}

/// One substep as an affine map: `x+ = m x + g[0] τ(t) + g[1] τ(t + h/2) + g[2] τ(t + h)`.
#[derive(Clone, Copy, Debug)]
struct Substep {
    m: [[f64; 4]; 4],
    g: [[f64; 4]; 3],
}

/// One classical RK4 step of `x' = A x + b τ` as an affine map, found by applying the step to
/// the unit vectors and unit torques (exact: the step is linear in all of them).
fn rk4_affine(a: &[[f64; 4]; 4], b: &[f64; 4], h: f64) -> Substep {
    let f = |x: &[f64; 4], tau: f64| -> [f64; 4] {
        let mut out = [0.0; 4];
        for i in 0..4 {
            out[i] = a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2] + a[i][3] * x[3] + b[i] * tau;
        }
        out
    };
    let step = |x: [f64; 4], t0: f64, tm: f64, t1: f64| -> [f64; 4] {
        let k1 = f(&x, t0);
        let k2 = f(&axpy(&x, 0.5 * h, &k1), tm);
        let k3 = f(&axpy(&x, 0.5 * h, &k2), tm);
        let k4 = f(&axpy(&x, h, &k3), t1);
        let mut out = x;
        for j in 0..4 {
            out[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
        }
        out
    };
    let mut m = [[0.0; 4]; 4];
    for c in 0..4 {
        let mut e = [0.0; 4];
        e[c] = 1.0;
        let col = step(e, 0.0, 0.0, 0.0);
        for r in 0..4 {
            m[r][c] = col[r];
        }
    }
    let z = [0.0; 4];
    Substep {
        m,
        g: [
            step(z, 1.0, 0.0, 0.0),
            step(z, 0.0, 1.0, 0.0),
            step(z, 0.0, 0.0, 1.0),
        ],
    }
}

fn matmul(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            c[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    c
}

#[inline(always)]
fn matvec<T: Real>(a: &[[T; 4]; 4], x: &[T; 4]) -> [T; 4] {
    [
        a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2] + a[0][3] * x[3],
        a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2] + a[1][3] * x[3],
        a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2] + a[2][3] * x[3],
        a[3][0] * x[0] + a[3][1] * x[1] + a[3][2] * x[2] + a[3][3] * x[3],
    ]
}

/// A whole sample of `n` substeps as one affine map: `x_{k+1} = ms x_k + bu τ` for a torque
/// held over the sample, plus for each tone `a sin(ω t + p)` of a multisine
/// `a (sin θ_k · c + cos θ_k · s)`, `θ_k = ω t_k + p` (the substeps' stage times folded in by
/// `sin(θ + ω τ) = sin θ cos ωτ + cos θ sin ωτ`). In `f64`, or in [`Lanes`] for a batch of
/// runs, each lane its own plant.
#[derive(Clone, Debug)]
pub struct Affine<T = f64> {
    ms: [[T; 4]; 4],
    bu: [T; 4],
    /// `(frequency, c, s)` per tone.
    tones: Vec<(f64, [T; 4], [T; 4])>,
}

impl Affine {
    /// The maps of `N` runs' plants in lanes, if they were prepared for the same tones.
    pub fn gather<const N: usize>(maps: [&Self; N]) -> Option<Affine<Lanes<N>>> {
        let first = maps.first()?;
        let same_tones = |m: &&Self| {
            m.tones.len() == first.tones.len()
                && m.tones.iter().zip(&first.tones).all(|(a, b)| a.0 == b.0)
        };
        if !maps.iter().all(same_tones) {
            return None;
        }
        let lanes = |f: &dyn Fn(&Self) -> [f64; 4]| -> [Lanes<N>; 4] {
            core::array::from_fn(|r| Lanes::from_fn(|i| f(maps[i])[r]))
        };
        Some(Affine {
            ms: core::array::from_fn(|r| lanes(&|m| m.ms[r])),
            bu: lanes(&|m| m.bu),
            tones: (0..first.tones.len())
                .map(|t| {
                    (
                        first.tones[t].0,
                        lanes(&|m| m.tones[t].1),
                        lanes(&|m| m.tones[t].2),
                    )
                })
                .collect(),
        })
    }

    fn compose(sub: &Substep, n: usize, h: f64, tones: &[Tone]) -> Self {
        // Horner over the substeps: after substep i, acc = m acc + (what substep i adds),
        // so no power of m is stored and start-up is O(n) in time and O(1) in memory.
        let add = |acc: &mut [f64; 4], v: &[f64; 4], w: f64| {
            for r in 0..4 {
                acc[r] += v[r] * w;
            }
        };
        let gsum = [0, 1, 2, 3].map(|r| sub.g[0][r] + sub.g[1][r] + sub.g[2][r]);
        let mut ms = [[0.0; 4]; 4];
        for i in 0..4 {
            ms[i][i] = 1.0;
        }
        let mut bu = [0.0; 4];
        for _ in 0..n {
            ms = matmul(&sub.m, &ms);
            bu = matvec(&sub.m, &bu);
            add(&mut bu, &gsum, 1.0);
        }
        let tones = tones
            .iter()
            .map(|t| {
                let w = 2.0 * std::f64::consts::PI * t.frequency;
                let (mut c, mut s) = ([0.0; 4], [0.0; 4]);
                for i in 0..n {
                    c = matvec(&sub.m, &c);
                    s = matvec(&sub.m, &s);
                    let stage = [i as f64 * h, (i as f64 + 0.5) * h, (i as f64 + 1.0) * h];
                    for (g, tau) in sub.g.iter().zip(stage) {
                        let (sn, cs) = (w * tau).sin_cos();
                        add(&mut c, g, cs);
                        add(&mut s, g, sn);
                    }
                }
                (t.frequency, c, s)
            })
            .collect();
        Affine { ms, bu, tones }
    }
}

impl<T: Real> Affine<T> {
    /// Whether this map was prepared for the disturbance's tones.
    fn fits(&self, tones: &[Tone]) -> bool {
        self.tones.len() == tones.len()
            && self
                .tones
                .iter()
                .zip(tones)
                .all(|(a, t)| a.0 == t.frequency)
    }

    /// `x_{k+1}` from `x_k`, the held torque `tau` and the tones' phases at `t_k` (the tones
    /// and their phases are those of every lane).
    #[inline(always)]
    pub fn advance(&self, x: &mut [T; 4], tau: T, tones: &[Tone], phases: &[(f64, f64)]) {
        let mut next = matvec(&self.ms, x);
        for r in 0..4 {
            next[r] = next[r] + self.bu[r] * tau;
        }
        for ((_, c, s), (tone, (sn, cs))) in self.tones.iter().zip(tones.iter().zip(phases)) {
            let (a_s, a_c) = (T::splat(tone.amplitude * sn), T::splat(tone.amplitude * cs));
            for r in 0..4 {
                next[r] = next[r] + (a_s * c[r] + a_c * s[r]);
            }
        }
        *x = next;
    }
}

/// `(Φ, Γ)` with `Φ = exp(A h)`, `Γ = ∫₀ʰ exp(A s) ds B`, from the exponential of the
/// augmented matrix `[[A h, B h], [0, 0]]`.
pub fn discretize(a: &[[f64; 4]; 4], b: &[f64; 4], h: f64) -> ([[f64; 4]; 4], [f64; 4]) {
    let mut m = SMatrix::<f64, 5, 5>::zeros();
    for i in 0..4 {
        for j in 0..4 {
            m[(i, j)] = a[i][j] * h;
        }
        m[(i, 4)] = b[i] * h;
    }
    let e = m.exp();
    let mut phi = [[0.0; 4]; 4];
    let mut gamma = [0.0; 4];
    for i in 0..4 {
        for j in 0..4 {
            phi[i][j] = e[(i, j)];
        }
        gamma[i] = e[(i, 4)];
    }
    (phi, gamma)
}

#[derive(Clone, Debug)]
enum Method {
    /// RK4; with the sample's affine map when the plant is linear.
    Rk4(Option<Affine>),
    /// The matrix exponential per substep, and the sample's affine map.
    Exact {
        phi: [[f64; 4]; 4],
        gamma: [f64; 4],
        affine: Affine,
    },
    Dopri5 {
        rtol: f64,
        atol: f64,
        h_guess: f64,
        scratch: Dopri,
    },
}

/// An integrator during one run.
#[derive(Clone, Debug)]
pub struct Stepper {
    method: Method,
    substeps: usize,
    h: f64,
    ts: f64,
}

#[inline(always)]
fn axpy(x: &[f64; 4], a: f64, k: &[f64; 4]) -> [f64; 4] {
    [
        x[0] + a * k[0],
        x[1] + a * k[1],
        x[2] + a * k[2],
        x[3] + a * k[3],
    ]
}

impl Stepper {
    /// The whole sample's affine map, if the plant is linear, the method is RK4 or `exact`,
    /// and the map was prepared for `tones`.
    pub fn affine(&self, tones: &[Tone]) -> Option<&Affine> {
        match &self.method {
            Method::Rk4(Some(affine)) | Method::Exact { affine, .. } if affine.fits(tones) => {
                Some(affine)
            }
            _ => None,
        }
    }

    /// Advances `x` from `t` (a sample time, after `d.begin_sample`) to `t + Ts` with the
    /// torque `u` held and the disturbance `d`.
    #[inline(always)]
    pub fn advance(
        &mut self,
        plant: &Plant,
        x: &mut [f64; 4],
        t: f64,
        u: f64,
        d: &DisturbanceSignal,
    ) {
        let (tones, phases) = d.tones();
        let held = if d.is_held() { u + d.at_sample() } else { u };
        match &mut self.method {
            Method::Rk4(Some(affine)) | Method::Exact { affine, .. } if affine.fits(tones) => {
                affine.advance(x, held, tones, phases);
            }
            Method::Rk4(_) => {
                let h = self.h;
                for i in 0..self.substeps {
                    let t0 = t + i as f64 * h;
                    let tau = |s: f64| if d.is_held() { held } else { u + d.at(s) };
                    let (tau0, tau_mid, tau1) = (tau(t0), tau(t0 + 0.5 * h), tau(t0 + h));
                    let k1 = plant.deriv(x, tau0);
                    let k2 = plant.deriv(&axpy(x, 0.5 * h, &k1), tau_mid);
                    let k3 = plant.deriv(&axpy(x, 0.5 * h, &k2), tau_mid);
                    let k4 = plant.deriv(&axpy(x, h, &k3), tau1);
                    for j in 0..4 {
                        x[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
                    }
                }
            }
            Method::Exact { phi, gamma, .. } => {
                for i in 0..self.substeps {
                    let tau = if d.is_held() {
                        held
                    } else {
                        u + d.at(t + i as f64 * self.h)
                    };
                    let mut next = matvec(phi, x);
                    for r in 0..4 {
                        next[r] += gamma[r] * tau;
                    }
                    *x = next;
                }
            }
            Method::Dopri5 {
                rtol,
                atol,
                h_guess,
                scratch,
            } => dopri5(
                &mut |x, s, dx| {
                    dx.copy_from_slice(&plant.deriv(x.try_into().unwrap(), u + d.at(s)))
                },
                x,
                plant.dim(),
                (t, self.ts),
                (*rtol, *atol),
                h_guess,
                scratch,
            ),
        }
    }
}

/// Steps Dormand–Prince may take within one sample before the run is declared diverged.
const MAX_STEPS: usize = 100_000;

/// What Dormand–Prince keeps between calls for `n` states: its stages and trial states.
#[derive(Clone, Debug)]
pub(crate) struct Dopri {
    /// The seven stages, `n` values each.
    k: Vec<f64>,
    xs: Vec<f64>,
    x_new: Vec<f64>,
}

impl Dopri {
    pub(crate) fn new(n: usize) -> Self {
        Dopri {
            k: vec![0.0; 7 * n],
            xs: vec![0.0; n],
            x_new: vec![0.0; n],
        }
    }
}

/// Dormand–Prince 5(4) (Hairer, Nørsett & Wanner, Table II.5.2) of `x' = f(x, s)` from `t` to
/// `t + span` (`f(x, s, dx)` writes the derivative at time `s`), the error measured on the
/// first `measured` states (those that move).
#[allow(clippy::too_many_arguments)]
pub(crate) fn dopri5(
    f: &mut impl FnMut(&[f64], f64, &mut [f64]),
    x: &mut [f64],
    measured: usize,
    (t, span): (f64, f64),
    (rtol, atol): (f64, f64),
    h_guess: &mut f64,
    scratch: &mut Dopri,
) {
    const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [
            19372.0 / 6561.0,
            -25360.0 / 2187.0,
            64448.0 / 6561.0,
            -212.0 / 729.0,
            0.0,
            0.0,
        ],
        [
            9017.0 / 3168.0,
            -355.0 / 33.0,
            46732.0 / 5247.0,
            49.0 / 176.0,
            -5103.0 / 18656.0,
            0.0,
        ],
        [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ],
    ];
    // Fifth-order weights minus the embedded fourth-order ones.
    const E: [f64; 7] = [
        71.0 / 57600.0,
        0.0,
        -71.0 / 16695.0,
        71.0 / 1920.0,
        -17253.0 / 339200.0,
        22.0 / 525.0,
        -1.0 / 40.0,
    ];
    let n = x.len();
    let Dopri { k, xs, x_new } = scratch;
    let end = t + span;
    let mut now = t;
    let mut h = h_guess.min(span);
    f(x, now, &mut k[..n]);
    for _ in 0..MAX_STEPS {
        let remaining = end - now;
        let truncated = h >= remaining * (1.0 - 1e-12);
        let h_step = if truncated { remaining } else { h };
        for s in 1..7 {
            xs.copy_from_slice(x);
            for p in 0..s {
                if A[s][p] != 0.0 {
                    let a = h_step * A[s][p];
                    for (v, kp) in xs.iter_mut().zip(&k[p * n..(p + 1) * n]) {
                        *v += a * kp;
                    }
                }
            }
            f(xs, now + C[s] * h_step, &mut k[s * n..(s + 1) * n]);
        }
        x_new.copy_from_slice(x);
        for p in 0..6 {
            let a = h_step * A[6][p];
            for (v, kp) in x_new.iter_mut().zip(&k[p * n..(p + 1) * n]) {
                *v += a * kp;
            }
        }
        let mut err2 = 0.0;
        for i in 0..measured {
            let e: f64 = (0..7).map(|p| E[p] * k[p * n + i]).sum::<f64>() * h_step;
            let scale = atol + rtol * x[i].abs().max(x_new[i].abs());
            err2 += (e / scale).powi(2);
        }
        let err = (err2 / measured as f64).sqrt();
        if !err.is_finite() {
            // The state blew up: hand it on, and the loop's divergence test reports it.
            x.copy_from_slice(x_new);
            return;
        }
        if err <= 1.0 {
            x.copy_from_slice(x_new);
            k.copy_within(6 * n..7 * n, 0); // first same as last
            let grown = h_step
                * if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
            h = if truncated { h.max(grown) } else { grown };
            if truncated {
                *h_guess = h;
                return;
            }
            now += h_step;
        } else {
            h = h_step * (0.9 * err.powf(-0.2)).clamp(0.2, 1.0);
        }
    }
    // Far too many steps for one sample: the problem is not what this integrator is for.
    x[0] = f64::NAN;
}
