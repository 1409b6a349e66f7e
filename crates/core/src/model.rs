use crate::error::{ConfigError, finite, positive, single};
use crate::{Input, Lanes, Measured, Real};

/// The controller's own model of `theta_ddot = f + g u` with nominal parameters (docs/spec.md §1).
///
/// Whatever plant really runs, model-based controllers use this corrected formula with the
/// nominal values they were given; RBF controllers use only its input gain `g`. The values are
/// `f64`, [`Lanes`] of them for a batch of runs, or `f32` ([`NominalModel::to_f32`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NominalModel<T = f64> {
    /// `f = (-Ks (theta - phi) - Bm theta_dot) / Jm`, `g = 1/Jm` (paper 5.1 corrected).
    FlexibleJoint {
        /// `Jm` (kg·m²).
        motor_inertia: T,
        /// `Bm` (N·m·s/rad).
        motor_damping: T,
        /// `Ks` (N·m/rad).
        stiffness: T,
    },
    /// `f = (-c x_dot - s x) / m`, `g = 1/m`.
    SecondOrder {
        /// `m` (kg, or kg·m²).
        mass: T,
        /// `c` (N·s/m).
        damping: T,
        /// `s` (N/m).
        stiffness: T,
    },
}

impl NominalModel {
    /// The motor side of a flexible joint.
    pub fn flexible_joint(
        motor_inertia: f64,
        motor_damping: f64,
        stiffness: f64,
    ) -> Result<Self, ConfigError> {
        Ok(NominalModel::FlexibleJoint {
            motor_inertia: positive("motor_inertia", motor_inertia)?,
            motor_damping: finite("motor_damping", motor_damping)?,
            stiffness: finite("stiffness", stiffness)?,
        })
    }

    /// `m x_ddot + c x_dot + s x = u`.
    pub fn second_order(mass: f64, damping: f64, stiffness: f64) -> Result<Self, ConfigError> {
        Ok(NominalModel::SecondOrder {
            mass: positive("mass", mass)?,
            damping: finite("damping", damping)?,
            stiffness: finite("stiffness", stiffness)?,
        })
    }

    /// `m x_ddot = u`.
    pub fn double_integrator(mass: f64) -> Result<Self, ConfigError> {
        Self::second_order(mass, 0.0, 0.0)
    }

    /// The drift `f` (rad/s²) at the measured state.
    #[inline(always)]
    pub fn f(&self, y: &Measured) -> f64 {
        self.drift(&Input {
            r: 0.0,
            r_dot: 0.0,
            r_ddot: 0.0,
            theta: y.theta,
            theta_dot: y.theta_dot,
            phi: y.phi,
        })
    }

    /// The input gain `g` (1/(kg·m²)).
    #[inline(always)]
    pub fn g(&self) -> f64 {
        1.0 / self.inertia()
    }

    /// The same model in `f32`, for a single-precision controller.
    pub fn to_f32(&self) -> Result<NominalModel<f32>, ConfigError> {
        Ok(match *self {
            NominalModel::FlexibleJoint {
                motor_inertia,
                motor_damping,
                stiffness,
            } => NominalModel::FlexibleJoint {
                motor_inertia: single("motor_inertia", motor_inertia)?,
                motor_damping: single("motor_damping", motor_damping)?,
                stiffness: single("stiffness", stiffness)?,
            },
            NominalModel::SecondOrder {
                mass,
                damping,
                stiffness,
            } => NominalModel::SecondOrder {
                mass: single("mass", mass)?,
                damping: single("damping", damping)?,
                stiffness: single("stiffness", stiffness)?,
            },
        })
    }

    /// The models of `N` runs in lanes, if they are all of one kind.
    pub fn gather<const N: usize>(models: [&Self; N]) -> Option<NominalModel<Lanes<N>>> {
        let first = **models.first()?;
        let mut p = [[0.0; N]; 3];
        for (i, m) in models.iter().enumerate() {
            [p[0][i], p[1][i], p[2][i]] = match (first, **m) {
                (
                    NominalModel::FlexibleJoint { .. },
                    NominalModel::FlexibleJoint {
                        motor_inertia,
                        motor_damping,
                        stiffness,
                    },
                ) => [motor_inertia, motor_damping, stiffness],
                (
                    NominalModel::SecondOrder { .. },
                    NominalModel::SecondOrder {
                        mass,
                        damping,
                        stiffness,
                    },
                ) => [mass, damping, stiffness],
                _ => return None,
            };
        }
        let [a, b, c] = p.map(Lanes);
        Some(match first {
            NominalModel::FlexibleJoint { .. } => NominalModel::FlexibleJoint {
                motor_inertia: a,
                motor_damping: b,
                stiffness: c,
            },
            NominalModel::SecondOrder { .. } => NominalModel::SecondOrder {
                mass: a,
                damping: b,
                stiffness: c,
            },
        })
    }
}

impl<T: Real> NominalModel<T> {
    /// The drift `f` (rad/s²) at the measured state of `y`.
    #[inline(always)]
    pub fn drift(&self, y: &Input<T>) -> T {
        match *self {
            NominalModel::FlexibleJoint {
                motor_inertia,
                motor_damping,
                stiffness,
            } => (-stiffness * (y.theta - y.phi) - motor_damping * y.theta_dot) / motor_inertia,
            NominalModel::SecondOrder {
                mass,
                damping,
                stiffness,
            } => (-damping * y.theta_dot - stiffness * y.theta) / mass,
        }
    }

    /// `1/g`: the inertia the control law multiplies by.
    #[inline(always)]
    pub fn inertia(&self) -> T {
        match *self {
            NominalModel::FlexibleJoint { motor_inertia, .. } => motor_inertia,
            NominalModel::SecondOrder { mass, .. } => mass,
        }
    }
}
