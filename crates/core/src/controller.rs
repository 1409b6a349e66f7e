use crate::{Float, Real};

/// What the sensors give the controller at one sample: angles in rad, rate in rad/s.
///
/// For a `second-order` plant `theta` is the position `x` and `phi` is unused. `T` is the
/// controller's precision, `f64` or `f32`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measured<T = f64> {
    /// Motor-side angle `theta` (rad).
    pub theta: T,
    /// Its rate `theta_dot` (rad/s), measured or estimated.
    pub theta_dot: T,
    /// Link angle `phi` (rad).
    pub phi: T,
}

/// One sample's input to a controller: the reference with its derivatives and the measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample<T = f64> {
    /// Reference `r` (rad).
    pub r: T,
    /// `r_dot` (rad/s).
    pub r_dot: T,
    /// `r_ddot` (rad/s²).
    pub r_ddot: T,
    /// What the sensors read.
    pub y: Measured<T>,
}

impl<T: Float> Sample<T> {
    /// A constant reference `r` (zero derivatives).
    pub fn regulate(r: T, y: Measured<T>) -> Self {
        Sample {
            r,
            r_dot: T::splat(0.0),
            r_ddot: T::splat(0.0),
            y,
        }
    }

    /// Tracking error `e = r - theta` and its rate `e_dot = r_dot - theta_dot` (paper 2.2).
    #[inline(always)]
    pub fn errors(&self) -> (T, T) {
        (self.r - self.y.theta, self.r_dot - self.y.theta_dot)
    }

    /// The same sample in precision `U`, each value rounded to the nearest (what a
    /// single-precision controller reads from a double-precision simulator).
    #[inline(always)]
    pub fn cast<U: Float>(&self) -> Sample<U> {
        let c = |x: T| U::splat(x.lane(0));
        Sample {
            r: c(self.r),
            r_dot: c(self.r_dot),
            r_ddot: c(self.r_ddot),
            y: Measured {
                theta: c(self.y.theta),
                theta_dot: c(self.y.theta_dot),
                phi: c(self.y.phi),
            },
        }
    }

    /// The sample's values as the controllers' arithmetic takes them.
    #[inline(always)]
    pub fn input(&self) -> Input<T> {
        Input {
            r: self.r,
            r_dot: self.r_dot,
            r_ddot: self.r_ddot,
            theta: self.y.theta,
            theta_dot: self.y.theta_dot,
            phi: self.y.phi,
        }
    }
}

/// One sample's reference and measurement in number type `T`: `f64` for one run,
/// [`crate::Lanes`] for a batch of runs (then lane `i` is run `i`'s [`Sample`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Input<T> {
    /// `r` (rad).
    pub r: T,
    /// `r_dot` (rad/s).
    pub r_dot: T,
    /// `r_ddot` (rad/s²).
    pub r_ddot: T,
    /// Measured `theta` (rad).
    pub theta: T,
    /// Measured or estimated `theta_dot` (rad/s).
    pub theta_dot: T,
    /// Measured `phi` (rad).
    pub phi: T,
}

impl<T: Real> Input<T> {
    /// `e = r - theta`, `e_dot = r_dot - theta_dot`.
    #[inline(always)]
    pub fn errors(&self) -> (T, T) {
        (self.r - self.theta, self.r_dot - self.theta_dot)
    }
}

/// What a controller's arithmetic gives for one sample in number type `T`; for `f64`,
/// [`Step::output`] is the [`Output`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step<T> {
    /// `u` (N·m).
    pub u: T,
    /// `e` (rad).
    pub e: T,
    /// `e_dot` (rad/s).
    pub e_dot: T,
    /// `zeta` (rad/s).
    pub zeta: T,
    /// The estimate of `f` (rad/s²).
    pub f_hat: T,
    /// Widths the projection clamped, as a count.
    pub width_projections: T,
    /// 1.0 if every activation was below [`crate::SILENT_ACTIVATION`], else 0.0.
    pub silent: T,
}

impl<T: Float> Step<T> {
    /// The [`Output`] of this step.
    #[inline(always)]
    pub fn output(&self) -> Output<T> {
        Output {
            u: self.u,
            e: self.e,
            e_dot: self.e_dot,
            zeta: self.zeta,
            f_hat: self.f_hat,
            width_projections: self.width_projections.lane(0) as u32,
            silent: self.silent.lane(0) != 0.0,
        }
    }
}

/// What a controller computed at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Output<T = f64> {
    /// Commanded torque `u` (N·m), before any actuator limit.
    pub u: T,
    /// Tracking error `e` (rad) from the measured signals.
    pub e: T,
    /// `e_dot` (rad/s) from the measured signals.
    pub e_dot: T,
    /// Sliding variable `zeta = e_dot + k e` (rad/s, paper 2.3).
    pub zeta: T,
    /// The controller's estimate of `f` (rad/s²): the RBF output `f_hat`, the nominal model
    /// `f_n` for model-based laws, 0 for model-free ones.
    pub f_hat: T,
    /// How many widths the projection `b_j >= width_min` clamped in this sample's update.
    pub width_projections: u32,
    /// Every RBF activation was below [`crate::SILENT_ACTIVATION`] (false for non-RBF laws).
    pub silent: bool,
}

impl<T: Float> Output<T> {
    /// The same output in precision `U` (exact from `f32` to `f64`).
    #[inline(always)]
    pub fn cast<U: Float>(&self) -> Output<U> {
        let c = |x: T| U::splat(x.lane(0));
        Output {
            u: c(self.u),
            e: c(self.e),
            e_dot: c(self.e_dot),
            zeta: c(self.zeta),
            f_hat: c(self.f_hat),
            width_projections: self.width_projections,
            silent: self.silent,
        }
    }
}

/// A sampled controller: configuration is `&self`, the evolving state is `&mut Self::State`.
///
/// `update` is the whole of one sample (docs/spec.md §4 steps 2–4): it computes `u_k` from the
/// current state, then advances the state (integral term, adaptive laws) by one sample period.
/// It never fails and never allocates. `T` is the precision it computes in: `f64`, or `f32`
/// for a board's single-precision FPU (see [`crate::ModelController::to_f32`] and
/// [`crate::RbfController::to_f32`]).
///
/// ```
/// use supertwist_core::{Controller, Measured, ModelController, NominalModel, Sample, SmcGains};
///
/// let smc = ModelController::smc(SmcGains { k: 10.0, gain: 15.0 },
///                                NominalModel::double_integrator(1.0).unwrap(), 1e-3).unwrap();
/// let mut s = smc.initial_state();
/// let out = smc.update(&mut s, &Sample::regulate(-1.0, Measured::default()));
/// assert_eq!(out.u, -15.0); // (1/g)(k e_dot + K sign(zeta)), e_dot = 0, zeta = -10
/// # assert_eq!(out.zeta, -10.0);
/// ```
pub trait Controller<T: Float = f64> {
    /// What evolves from sample to sample.
    type State;
    /// The state at `t = 0`.
    fn initial_state(&self) -> Self::State;
    /// One sample: `u_k` from the current state, then the state advanced to `k + 1`.
    fn update(&self, state: &mut Self::State, sample: &Sample<T>) -> Output<T>;
    /// The sliding-surface slope `k` (1/s).
    fn slope(&self) -> f64;
}
