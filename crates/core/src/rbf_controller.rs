use crate::error::{ConfigError, non_negative, positive};
use crate::math::exp_neg_of;
use crate::{
    Controller, Input, Lanes, Network, Neurons, NominalModel, Output, Real, SILENT_ACTIVATION,
    Sample, Step, Switching,
};

/// The adaptive laws of the RBF controllers (paper 4.13–4.15), each switchable, plus the
/// safeguards the paper lacks.
///
/// Learning rates `eta_*` divide the gradients (`W_j' = -(1/eta_w) zeta phi_j`), so a smaller
/// `eta` adapts faster. `None` switches a law off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptiveLaws {
    /// Weight law (4.13): `W_j' = -(1/eta_w) zeta phi_j - sigma W_j`.
    pub eta_w: Option<f64>,
    /// Width law (4.14): `b_j' = -(1/eta_b) zeta W_j phi_j |x - c_j|² / b_j³`.
    pub eta_b: Option<f64>,
    /// Center law (4.15): `c_ij' = -(1/eta_c) zeta W_j phi_j (x_i - c_ij) / b_j²`.
    pub eta_c: Option<f64>,
    /// Projection floor: after each update `b_j = max(b_j, width_min)`.
    pub width_min: f64,
    /// Leakage `sigma` (1/s) of the weight law; 0 is the paper's law.
    pub sigma: f64,
    /// If set, every center is clamped to `[-center_bound, center_bound]` after each update.
    pub center_bound: Option<f64>,
}

impl AdaptiveLaws {
    /// The paper's three laws, all on, with the default width floor 1e-3 and no leakage.
    pub fn paper(eta_w: f64, eta_b: f64, eta_c: f64) -> Self {
        AdaptiveLaws {
            eta_w: Some(eta_w),
            eta_b: Some(eta_b),
            eta_c: Some(eta_c),
            ..Self::frozen()
        }
    }

    /// No adaptation: a fixed network.
    pub fn frozen() -> Self {
        AdaptiveLaws {
            eta_w: None,
            eta_b: None,
            eta_c: None,
            width_min: 1e-3,
            sigma: 0.0,
            center_bound: None,
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        for (name, eta) in [
            ("eta_w", self.eta_w),
            ("eta_b", self.eta_b),
            ("eta_c", self.eta_c),
        ] {
            if let Some(eta) = eta {
                positive(name, eta)?;
            }
        }
        positive("width_min", self.width_min)?;
        non_negative("sigma", self.sigma)?;
        if let Some(bound) = self.center_bound {
            positive("center_bound", bound)?;
        }
        Ok(())
    }
}

/// RBF-network sliding-mode control, the paper's method (eq. 4.1) and its baseline:
///
/// `u = (1/g_n) (-f_hat + r_ddot + k e_dot + u_swi)`, `f_hat = W^T phi([e, e_dot])`,
///
/// with super-twisting switching for `rbf-sta` and first-order switching for `rbf-smc`, and the
/// network adapted online by [`AdaptiveLaws`] (forward Euler at `Ts`, all from this sample's
/// values, then the width projection and center clamp). `k` in 1/s; `u` in N·m.
///
/// `S` is the per-neuron storage: `[f64; N]` for a fixed neuron count, `Vec<f64>` (feature
/// `alloc`) for one chosen at run time.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfController<S> {
    law: RbfLaw,
    laws: AdaptiveLaws,
    initial: Network<S>,
}

/// The arithmetic of an [`RbfController`]'s update: its gains as the update uses them, in
/// number type `T` (`f64`, or [`Lanes`] for a batch of runs, see [`RbfLaw::gather`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RbfLaw<T = f64> {
    k: T,
    switching: Switching<T>,
    inertia: T,
    ts: T,
    /// `Ts / eta` of the weight, width and center laws (0 when off).
    gain_w: T,
    gain_b: T,
    gain_c: T,
    /// `Ts sigma` (0 when the weight law is off).
    leak: T,
    width_min: T,
    center_bound: Option<T>,
}

/// Neurons per block of the update's passes (stack arrays; any count of neurons works).
const BLOCK: usize = 16;

/// `rbf-sta`: an [`RbfController`] with super-twisting switching.
pub type RbfSta<S> = RbfController<S>;
/// `rbf-smc`: an [`RbfController`] with first-order switching.
pub type RbfSmc<S> = RbfController<S>;

/// What an RBF controller carries from sample to sample.
#[derive(Clone, Debug, PartialEq)]
pub struct RbfState<S> {
    /// Super-twisting integral `v` (0 for first-order switching).
    pub v: f64,
    /// The network as adapted so far.
    pub net: Network<S>,
}

impl<S: Neurons> RbfState<S> {
    /// Every value finite and within `±limit`.
    pub fn is_bounded(&self, limit: f64) -> bool {
        self.v.abs() <= limit && self.net.is_bounded(limit)
    }
}

impl<S: Neurons> RbfController<S> {
    /// Builds the controller: `k > 0`, `ts > 0`, learning rates > 0, `width_min > 0`, and
    /// initial widths at or above `width_min`.
    pub fn try_new(
        k: f64,
        switching: Switching,
        model: NominalModel,
        laws: AdaptiveLaws,
        initial: Network<S>,
        ts: f64,
    ) -> Result<Self, ConfigError> {
        switching.validate()?;
        laws.validate()?;
        let initial = Network::try_new(initial.weights, initial.widths, initial.centers)?;
        if initial.min_width() < laws.width_min {
            return Err(ConfigError::NotPositive("widths - width_min"));
        }
        let ts = positive("Ts", ts)?;
        let gain = |eta: Option<f64>| eta.map_or(0.0, |eta| ts / eta);
        Ok(RbfController {
            law: RbfLaw {
                k: positive("k", k)?,
                switching,
                inertia: positive("inertia", model.inertia())?,
                ts,
                gain_w: gain(laws.eta_w),
                gain_b: gain(laws.eta_b),
                gain_c: gain(laws.eta_c),
                leak: if laws.eta_w.is_some() {
                    ts * laws.sigma
                } else {
                    0.0
                },
                width_min: laws.width_min,
                center_bound: laws.center_bound,
            },
            laws,
            initial,
        })
    }

    /// The update's arithmetic and gains.
    pub fn law(&self) -> &RbfLaw {
        &self.law
    }

    /// The network at `t = 0`.
    pub fn initial_network(&self) -> &Network<S> {
        &self.initial
    }

    /// The adaptive laws.
    pub fn laws(&self) -> &AdaptiveLaws {
        &self.laws
    }

    /// The switching law.
    pub fn switching(&self) -> Switching {
        self.law.switching
    }
}

impl RbfLaw {
    /// The laws of `N` runs in lanes, if they are of one shape (switching family, center
    /// clamp on or off).
    pub fn gather<const N: usize>(laws: [&Self; N]) -> Option<RbfLaw<Lanes<N>>> {
        let first = laws.first()?;
        if laws
            .iter()
            .any(|l| l.center_bound.is_some() != first.center_bound.is_some())
        {
            return None;
        }
        let lane = |f: fn(&Self) -> f64| Lanes::from_fn(|i| f(laws[i]));
        Some(RbfLaw {
            k: lane(|l| l.k),
            switching: Switching::gather(laws.map(|l| &l.switching))?,
            inertia: lane(|l| l.inertia),
            ts: lane(|l| l.ts),
            gain_w: lane(|l| l.gain_w),
            gain_b: lane(|l| l.gain_b),
            gain_c: lane(|l| l.gain_c),
            leak: lane(|l| l.leak),
            width_min: lane(|l| l.width_min),
            center_bound: first
                .center_bound
                .map(|_| Lanes::from_fn(|i| laws[i].center_bound.unwrap_or(0.0))),
        })
    }
}

impl<T: Real> RbfLaw<T> {
    /// One sample of [`Controller::update`] in number type `T`: `phi_j` and `f_hat` from the
    /// current parameters, `u`, then `v` and each neuron's parameters (`w`, `b`, `c0`, `c1`,
    /// of one length) advanced from its own current values. The laws of neuron `j` need only
    /// `zeta`, `x` and neuron `j`, so the neurons are processed in blocks with stack scratch
    /// only.
    #[inline(always)]
    pub fn step(&self, v: &mut T, [w, b, c0, c1]: [&mut [T]; 4], s: &Input<T>) -> Step<T> {
        let (e, e_dot) = s.errors();
        let zeta = e_dot + self.k * e;
        let (gw, gb, gc) = (self.gain_w * zeta, self.gain_b * zeta, self.gain_c * zeta);
        let (width_min, leak) = (self.width_min, self.leak);
        let zero = T::splat(0.0);
        let mut f_hat = zero;
        let mut max_phi = zero;
        let mut width_projections = zero;
        // Blocks of neurons in three plain passes (distances, exponentials, laws): each pass is
        // a loop of independent, branch-free neurons that the compiler vectorizes.
        let n = w.len();
        let mut start = 0;
        while start < n {
            // In lanes, one neuron at a time: each value already fills a vector, and a loop
            // over neurons would only be vectorized again with shuffles between lanes.
            let m = (n - start).min(if T::LANES > 1 { 1 } else { BLOCK });
            let (w, b) = (&mut w[start..start + m], &mut b[start..start + m]);
            let (c0, c1) = (&mut c0[start..start + m], &mut c1[start..start + m]);
            let mut d0 = [zero; BLOCK];
            let mut d1 = [zero; BLOCK];
            let mut d2 = [zero; BLOCK];
            let mut inv_b = [zero; BLOCK];
            let mut phi = [zero; BLOCK];
            let mut projected = [zero; BLOCK];
            for j in 0..m {
                d0[j] = e - c0[j];
                d1[j] = e_dot - c1[j];
                d2[j] = d0[j] * d0[j] + d1[j] * d1[j];
                inv_b[j] = T::splat(1.0) / b[j];
                phi[j] = T::splat(-0.5) * d2[j] * (inv_b[j] * inv_b[j]);
            }
            for p in phi[..m].iter_mut() {
                *p = exp_neg_of(*p);
            }
            // The sums stay in neuron order (a float reduction is never reordered), in a loop
            // of their own so that the laws' loop below has no reduction and vectorizes.
            for j in 0..m {
                f_hat = f_hat + w[j] * phi[j];
                max_phi = max_phi.max(phi[j]);
            }
            for j in 0..m {
                let w_old = w[j];
                // Forward Euler of 4.13-4.15, every right-hand side from this sample's values.
                w[j] = w_old - gw * phi[j] - leak * w_old;
                let pull = w_old * phi[j] * (inv_b[j] * inv_b[j]);
                let b_new = b[j] - gb * pull * d2[j] * inv_b[j];
                projected[j] = b_new.lt_flag(width_min);
                b[j] = b_new.max(width_min);
                c0[j] = c0[j] - gc * pull * d0[j];
                c1[j] = c1[j] - gc * pull * d1[j];
            }
            for p in &projected[..m] {
                width_projections = width_projections + *p;
            }
            if let Some(bound) = self.center_bound {
                for c in c0.iter_mut().chain(c1.iter_mut()) {
                    *c = c.clamp(-bound, bound);
                }
            }
            start += m;
        }
        let u_swi = self.switching.term(zeta, *v);
        let u = self.inertia * (-f_hat + s.r_ddot + self.k * e_dot + u_swi);
        *v = self.switching.integrate(*v, zeta, self.ts);
        Step {
            u,
            e,
            e_dot,
            zeta,
            f_hat,
            width_projections,
            silent: max_phi.lt_flag(T::splat(SILENT_ACTIVATION)),
        }
    }
}

impl<S: Neurons> Controller for RbfController<S> {
    type State = RbfState<S>;

    fn initial_state(&self) -> RbfState<S> {
        RbfState {
            v: 0.0,
            net: self.initial.clone(),
        }
    }

    /// [`RbfLaw::step`] on this state's network.
    #[inline(always)]
    fn update(&self, state: &mut RbfState<S>, s: &Sample) -> Output {
        let net = &mut state.net;
        let [c0, c1] = &mut net.centers;
        let params = [
            net.weights.as_mut(),
            net.widths.as_mut(),
            c0.as_mut(),
            c1.as_mut(),
        ];
        self.law.step(&mut state.v, params, &s.input()).output()
    }

    fn slope(&self) -> f64 {
        self.law.k
    }
}
