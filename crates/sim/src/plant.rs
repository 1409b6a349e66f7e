use crate::error::{SimError, finite, non_negative, positive};
use supertwist_core::NominalModel;

/// Table 1's five parameters of one flexible joint (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlexibleJointParams {
    /// `Jm` (kg·m²).
    pub motor_inertia: f64,
    /// `Bm` (N·m·s/rad).
    pub motor_damping: f64,
    /// `Jl` (kg·m²).
    pub link_inertia: f64,
    /// `Bl` (N·m·s/rad).
    pub link_damping: f64,
    /// `Ks` (N·m/rad).
    pub stiffness: f64,
}

impl FlexibleJointParams {
    /// Table 1, joint 1.
    pub const PAPER_JOINT1: Self = FlexibleJointParams {
        motor_inertia: 0.0637,
        motor_damping: 4.5,
        link_inertia: 0.2304,
        link_damping: 0.0704,
        stiffness: 9.0,
    };
    /// Table 1, joint 2.
    pub const PAPER_JOINT2: Self = FlexibleJointParams {
        motor_inertia: 0.0035,
        motor_damping: 0.5,
        link_inertia: 0.0107,
        link_damping: 0.0282,
        stiffness: 4.0,
    };

    /// `p_true = p_nominal (1 + v_p)` for each parameter.
    pub fn varied(&self, v: &Variation) -> Self {
        FlexibleJointParams {
            motor_inertia: self.motor_inertia * (1.0 + v.motor_inertia),
            motor_damping: self.motor_damping * (1.0 + v.motor_damping),
            link_inertia: self.link_inertia * (1.0 + v.link_inertia),
            link_damping: self.link_damping * (1.0 + v.link_damping),
            stiffness: self.stiffness * (1.0 + v.stiffness),
        }
    }

    /// The controllers' model: the corrected motor equation with these values.
    pub fn nominal_model(&self) -> Result<NominalModel, SimError> {
        Ok(NominalModel::flexible_joint(
            self.motor_inertia,
            self.motor_damping,
            self.stiffness,
        )?)
    }

    fn validate(&self) -> Result<(), SimError> {
        positive("motor_inertia", self.motor_inertia)?;
        positive("link_inertia", self.link_inertia)?;
        positive("stiffness", self.stiffness)?;
        non_negative("motor_damping", self.motor_damping)?;
        non_negative("link_damping", self.link_damping)?;
        Ok(())
    }
}

/// `m x_ddot + c x_dot + s x = u + L`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SecondOrderParams {
    /// `m` (> 0).
    pub mass: f64,
    /// `c`.
    pub damping: f64,
    /// `s`.
    pub stiffness: f64,
}

impl SecondOrderParams {
    /// The controllers' model with these values.
    pub fn nominal_model(&self) -> Result<NominalModel, SimError> {
        Ok(NominalModel::second_order(
            self.mass,
            self.damping,
            self.stiffness,
        )?)
    }
}

/// Relative variation `v_p` of each flexible-joint parameter (`-0.2` is 20 % below nominal).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Variation {
    /// Of `Jm`.
    pub motor_inertia: f64,
    /// Of `Bm`.
    pub motor_damping: f64,
    /// Of `Jl`.
    pub link_inertia: f64,
    /// Of `Bl`.
    pub link_damping: f64,
    /// Of `Ks`.
    pub stiffness: f64,
}

impl Variation {
    /// The five values in the order of Table 1: `Jm, Bm, Jl, Bl, Ks`.
    pub fn to_array(&self) -> [f64; 5] {
        [
            self.motor_inertia,
            self.motor_damping,
            self.link_inertia,
            self.link_damping,
            self.stiffness,
        ]
    }

    /// From `[Jm, Bm, Jl, Bl, Ks]`.
    pub fn from_array(v: [f64; 5]) -> Self {
        Variation {
            motor_inertia: v[0],
            motor_damping: v[1],
            link_inertia: v[2],
            link_damping: v[3],
            stiffness: v[4],
        }
    }
}

/// Which equations of the flexible joint run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlantVariant {
    /// docs/spec.md §1: the physically consistent model (energy-conserving without damping).
    Corrected,
    /// Paper (5.1)/(5.2) as printed: the link is damped with the motor rate `theta_dot`.
    PaperEq51,
    /// Paper (5.3)/(5.4) as printed: the link angle's spring term on the motor side is divided
    /// by the link inertia `Jl` instead of `Jm`.
    PaperEq53,
}

/// A plant ready to integrate: `x' = A x + B (u + L) - friction(x)`, state
/// `x = [theta, theta_dot, phi, phi_dot]` (a `second-order` plant uses `[x, x_dot]` and leaves
/// the last two at zero; its `phi` reads as `x`, a rigid link).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    kind: PlantKind,
    /// Row-major `A`, 4×4.
    a: [[f64; 4]; 4],
    /// `B` (input on the motor side).
    b: [f64; 4],
    /// Coulomb friction as an acceleration: `motor_coulomb / Jm` (rad/s²).
    coulomb: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum PlantKind {
    FlexibleJoint(FlexibleJointParams, PlantVariant),
    SecondOrder(SecondOrderParams),
}

/// Velocity scale of the smooth Coulomb model `tanh(theta_dot / 0.001)` (rad/s).
pub const COULOMB_VELOCITY: f64 = 1e-3;

impl Plant {
    /// A flexible joint with the given true parameters, equations and motor Coulomb torque
    /// (N·m, 0 for none).
    pub fn flexible_joint(
        p: FlexibleJointParams,
        variant: PlantVariant,
        motor_coulomb: f64,
    ) -> Result<Self, SimError> {
        p.validate()?;
        non_negative("motor_coulomb", motor_coulomb)?;
        let FlexibleJointParams {
            motor_inertia: jm,
            motor_damping: bm,
            link_inertia: jl,
            link_damping: bl,
            stiffness: ks,
        } = p;
        // Motor row: theta_ddot = (-Ks theta + Ks phi - Bm theta_dot + tau) / Jm.
        let mut motor = [-ks / jm, -bm / jm, ks / jm, 0.0];
        // Link row: phi_ddot = (Ks theta - Ks phi - Bl phi_dot) / Jl.
        let mut link = [ks / jl, 0.0, -ks / jl, -bl / jl];
        match variant {
            PlantVariant::Corrected => {}
            PlantVariant::PaperEq51 => {
                link[1] = -bl / jl;
                link[3] = 0.0;
            }
            PlantVariant::PaperEq53 => motor[2] = ks / jl,
        }
        Ok(Plant {
            kind: PlantKind::FlexibleJoint(p, variant),
            a: [[0.0, 1.0, 0.0, 0.0], motor, [0.0, 0.0, 0.0, 1.0], link],
            b: [0.0, 1.0 / jm, 0.0, 0.0],
            coulomb: motor_coulomb / jm,
        })
    }

    /// `m x_ddot + c x_dot + s x = u + L`.
    pub fn second_order(p: SecondOrderParams) -> Result<Self, SimError> {
        positive("mass", p.mass)?;
        finite("damping", p.damping)?;
        finite("stiffness", p.stiffness)?;
        let mut a = [[0.0; 4]; 4];
        a[0][1] = 1.0;
        a[1] = [-p.stiffness / p.mass, -p.damping / p.mass, 0.0, 0.0];
        Ok(Plant {
            kind: PlantKind::SecondOrder(p),
            a,
            b: [0.0, 1.0 / p.mass, 0.0, 0.0],
            coulomb: 0.0,
        })
    }

    /// `x' = f(x, tau)` with `tau = u + L` (N·m).
    #[inline(always)]
    pub fn deriv(&self, x: &[f64; 4], tau: f64) -> [f64; 4] {
        let a = &self.a;
        let row = |i: usize| a[i][0] * x[0] + a[i][1] * x[1] + a[i][2] * x[2] + a[i][3] * x[3];
        let mut motor = row(1) + self.b[1] * tau;
        if self.coulomb != 0.0 {
            motor -= self.coulomb * (x[1] / COULOMB_VELOCITY).tanh();
        }
        [x[1], motor, x[3], row(3)]
    }

    /// The linear part `(A, B)`, or `None` when Coulomb friction makes the plant nonlinear.
    pub fn linear(&self) -> Option<([[f64; 4]; 4], [f64; 4])> {
        (self.coulomb == 0.0).then_some((self.a, self.b))
    }

    /// Number of states that move (4 for a flexible joint, 2 for a `second-order` plant).
    pub fn dim(&self) -> usize {
        match self.kind {
            PlantKind::FlexibleJoint(..) => 4,
            PlantKind::SecondOrder(_) => 2,
        }
    }

    /// `[theta, theta_dot, phi, phi_dot]` of a state (a `second-order` plant's link is rigid).
    #[inline(always)]
    pub fn outputs<T: Copy>(&self, x: &[T; 4]) -> [T; 4] {
        match self.kind {
            PlantKind::FlexibleJoint(..) => *x,
            PlantKind::SecondOrder(_) => [x[0], x[1], x[0], x[1]],
        }
    }

    /// Stored energy `½Jm θ'² + ½Jl φ'² + ½Ks(θ−φ)²` (J) of a flexible joint, or
    /// `½m x'² + ½s x²` of a second-order plant.
    pub fn energy(&self, x: &[f64; 4]) -> f64 {
        match self.kind {
            PlantKind::FlexibleJoint(p, _) => {
                0.5 * p.motor_inertia * x[1] * x[1]
                    + 0.5 * p.link_inertia * x[3] * x[3]
                    + 0.5 * p.stiffness * (x[0] - x[2]).powi(2)
            }
            PlantKind::SecondOrder(p) => {
                0.5 * p.mass * x[1] * x[1] + 0.5 * p.stiffness * x[0] * x[0]
            }
        }
    }

    /// The flexible-joint parameters and equations, if this is one.
    pub fn flexible_joint_params(&self) -> Option<(FlexibleJointParams, PlantVariant)> {
        match self.kind {
            PlantKind::FlexibleJoint(p, v) => Some((p, v)),
            PlantKind::SecondOrder(_) => None,
        }
    }
}

/// A plant of one joint is a [`crate::Dynamics`] too, with the same arithmetic as
/// [`Plant::deriv`]: it runs under [`crate::Coupled`] and [`crate::rk4`] like any other.
impl crate::dynamics::Dynamics for Plant {
    fn states(&self) -> usize {
        4
    }

    fn joints(&self) -> usize {
        1
    }

    #[inline(always)]
    fn deriv<T: supertwist_core::Real>(&self, x: &[T], tau: &[T], dx: &mut [T]) {
        let c = T::splat;
        let a = &self.a;
        let row = |i: usize| {
            c(a[i][0]) * x[0] + c(a[i][1]) * x[1] + c(a[i][2]) * x[2] + c(a[i][3]) * x[3]
        };
        let mut motor = row(1) + c(self.b[1]) * tau[0];
        if self.coulomb != 0.0 {
            let slip = (x[1] / c(COULOMB_VELOCITY)).map_lanes(f64::tanh);
            motor = motor - c(self.coulomb) * slip;
        }
        dx[0] = x[1];
        dx[1] = motor;
        dx[2] = x[3];
        dx[3] = row(3);
    }

    fn joint_state<T: Copy>(&self, x: &[T], _joint: usize) -> [T; 4] {
        self.outputs(&[x[0], x[1], x[2], x[3]])
    }

    fn linear(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Plant::linear(self).map(|(a, b)| (a.concat(), b.to_vec()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_plant_is_a_double_integrator_without_spring_or_damper() {
        let p = Plant::second_order(SecondOrderParams {
            mass: 2.0,
            damping: 0.0,
            stiffness: 0.0,
        })
        .unwrap();
        assert_eq!(p.deriv(&[1.0, 3.0, 0.0, 0.0], 4.0), [3.0, 2.0, 0.0, 0.0]);
        assert_eq!(p.outputs(&[1.0, 3.0, 0.0, 0.0]), [1.0, 3.0, 1.0, 3.0]);
    }

    #[test]
    fn printed_variants_differ_from_the_corrected_plant_only_where_the_paper_misprints() {
        let p = FlexibleJointParams::PAPER_JOINT2;
        let x = [0.3, -1.0, 0.1, 2.0];
        let c = Plant::flexible_joint(p, PlantVariant::Corrected, 0.0)
            .unwrap()
            .deriv(&x, 0.5);
        let e51 = Plant::flexible_joint(p, PlantVariant::PaperEq51, 0.0)
            .unwrap()
            .deriv(&x, 0.5);
        let e53 = Plant::flexible_joint(p, PlantVariant::PaperEq53, 0.0)
            .unwrap()
            .deriv(&x, 0.5);
        assert_eq!(c[1], e51[1]);
        let want51 = (p.stiffness * (x[0] - x[2]) - p.link_damping * x[1]) / p.link_inertia;
        assert!((e51[3] - want51).abs() < 1e-12 * want51.abs());
        assert_eq!(c[3], e53[3]);
        let want = -p.stiffness / p.motor_inertia * x[0] + p.stiffness / p.link_inertia * x[2]
            - p.motor_damping / p.motor_inertia * x[1]
            + 0.5 / p.motor_inertia;
        assert!((e53[1] - want).abs() < 1e-12 * want.abs());
    }

    #[test]
    fn a_joint_as_dynamics_computes_what_deriv_does() {
        use crate::dynamics::Dynamics;
        let x = [0.3, -1.0, 0.1, 2.0];
        for coulomb in [0.0, 0.2] {
            let p = Plant::flexible_joint(
                FlexibleJointParams::PAPER_JOINT2,
                PlantVariant::Corrected,
                coulomb,
            )
            .unwrap();
            let mut dx = [0.0; 4];
            Dynamics::deriv(&p, &x, &[0.5], &mut dx);
            assert_eq!(dx, p.deriv(&x, 0.5));
            assert_eq!(Dynamics::linear(&p).is_some(), coulomb == 0.0);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = FlexibleJointParams::PAPER_JOINT1;
        p.link_inertia = 0.0;
        let e = Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap_err();
        assert_eq!(e.parameter(), "link_inertia");
        p = FlexibleJointParams::PAPER_JOINT1;
        p.stiffness = f64::NAN;
        let e = Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap_err();
        assert_eq!(e.parameter(), "stiffness");
    }
}
