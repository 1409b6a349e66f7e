use crate::disturbance::DisturbanceSignal;
use crate::error::{SimError, positive};
use crate::plant::Plant;
use nalgebra::SMatrix;

/// How the plant is advanced over one sample period with the torque held (SPEC §4 step 5).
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

    /// Prepares the integrator for `plant` at sample time `ts`.
    pub fn start(&self, plant: &Plant, ts: f64) -> Result<Stepper, SimError> {
        if self.substeps == 0 {
            return Err(SimError::invalid("substeps", "must be a whole number >= 1"));
        }
        let h = ts / self.substeps as f64;
        let method = match self.kind {
            IntegratorKind::Rk4 => Method::Rk4,
            IntegratorKind::Exact => {
                let (a, b) = plant.linear().ok_or_else(|| {
                    SimError::invalid(
                        "integrator",
                        "'exact' needs a linear plant: set motor_coulomb = 0 or use rk4",
                    )
                })?;
                let (phi, gamma) = discretize(&a, &b, h);
                Method::Exact { phi, gamma }
            }
            IntegratorKind::Dopri5 { rtol, atol } => Method::Dopri5 {
                rtol: positive("rtol", rtol)?,
                atol: positive("atol", atol)?,
                h_guess: ts,
            },
        };
        Ok(Stepper {
            method,
            substeps: self.substeps as usize,
            h,
            ts,
        })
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

#[derive(Clone, Copy, Debug)]
enum Method {
    Rk4,
    Exact { phi: [[f64; 4]; 4], gamma: [f64; 4] },
    Dopri5 { rtol: f64, atol: f64, h_guess: f64 },
}

/// An integrator during one run.
#[derive(Clone, Copy, Debug)]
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
    /// Advances `x` from `t` to `t + Ts` with the torque `u` held and the disturbance `d`.
    #[inline]
    pub fn advance(
        &mut self,
        plant: &Plant,
        x: &mut [f64; 4],
        t: f64,
        u: f64,
        d: &DisturbanceSignal,
    ) {
        match &mut self.method {
            Method::Rk4 => {
                let h = self.h;
                let held = d.is_held().then(|| u + d.at(t));
                for i in 0..self.substeps {
                    let t0 = t + i as f64 * h;
                    let tau = |s: f64| held.unwrap_or_else(|| u + d.at(s));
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
            Method::Exact { phi, gamma } => {
                for i in 0..self.substeps {
                    let tau = u + d.at(t + i as f64 * self.h);
                    let x0 = *x;
                    for r in 0..4 {
                        x[r] = phi[r][0] * x0[0]
                            + phi[r][1] * x0[1]
                            + phi[r][2] * x0[2]
                            + phi[r][3] * x0[3]
                            + gamma[r] * tau;
                    }
                }
            }
            Method::Dopri5 {
                rtol,
                atol,
                h_guess,
            } => dopri5(plant, x, t, self.ts, u, d, *rtol, *atol, h_guess),
        }
    }
}

/// Steps Dormand–Prince may take within one sample before the run is declared diverged.
const MAX_STEPS: usize = 100_000;

/// Dormand–Prince 5(4) (Hairer, Nørsett & Wanner, Table II.5.2) from `t` to `t + span`.
fn dopri5(
    plant: &Plant,
    x: &mut [f64; 4],
    t: f64,
    span: f64,
    u: f64,
    d: &DisturbanceSignal,
    rtol: f64,
    atol: f64,
    h_guess: &mut f64,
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
    let n = plant.dim();
    let end = t + span;
    let mut now = t;
    let mut h = h_guess.min(span);
    let mut k = [[0.0; 4]; 7];
    k[0] = plant.deriv(x, u + d.at(now));
    for _ in 0..MAX_STEPS {
        let remaining = end - now;
        let truncated = h >= remaining * (1.0 - 1e-12);
        let h_step = if truncated { remaining } else { h };
        for s in 1..7 {
            let mut xs = *x;
            for (p, kp) in k.iter().enumerate().take(s) {
                if A[s][p] != 0.0 {
                    xs = axpy(&xs, h_step * A[s][p], kp);
                }
            }
            k[s] = plant.deriv(&xs, u + d.at(now + C[s] * h_step));
        }
        let mut x_new = *x;
        for (p, kp) in k.iter().enumerate().take(6) {
            x_new = axpy(&x_new, h_step * A[6][p], kp);
        }
        let mut err2 = 0.0;
        for i in 0..n {
            let e: f64 = (0..7).map(|p| E[p] * k[p][i]).sum::<f64>() * h_step;
            let scale = atol + rtol * x[i].abs().max(x_new[i].abs());
            err2 += (e / scale).powi(2);
        }
        let err = (err2 / n as f64).sqrt();
        if !err.is_finite() {
            // The state blew up: hand it on, and the loop's divergence test reports it.
            *x = x_new;
            return;
        }
        if err <= 1.0 {
            *x = x_new;
            k[0] = k[6]; // first same as last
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
