use crate::Measured;
use crate::error::{ConfigError, finite, positive};

/// The controller's own model of `theta_ddot = f + g u` with nominal parameters (SPEC §1).
///
/// Whatever plant really runs, model-based controllers use this corrected formula with the
/// nominal values they were given; RBF controllers use only its input gain `g`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NominalModel {
    /// `f = (-Ks (theta - phi) - Bm theta_dot) / Jm`, `g = 1/Jm` (paper 5.1 corrected).
    FlexibleJoint {
        /// `Jm` (kg·m²).
        motor_inertia: f64,
        /// `Bm` (N·m·s/rad).
        motor_damping: f64,
        /// `Ks` (N·m/rad).
        stiffness: f64,
    },
    /// `f = (-c x_dot - s x) / m`, `g = 1/m`.
    SecondOrder {
        /// `m` (kg, or kg·m²).
        mass: f64,
        /// `c` (N·s/m).
        damping: f64,
        /// `s` (N/m).
        stiffness: f64,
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

    /// The input gain `g` (1/(kg·m²)).
    #[inline(always)]
    pub fn g(&self) -> f64 {
        1.0 / self.inertia()
    }

    /// `1/g`: the inertia the control law multiplies by.
    #[inline(always)]
    pub fn inertia(&self) -> f64 {
        match *self {
            NominalModel::FlexibleJoint { motor_inertia, .. } => motor_inertia,
            NominalModel::SecondOrder { mass, .. } => mass,
        }
    }
}
