//! The paper's robot as it is: a serial two-link arm in the horizontal plane whose joints
//! couple through the link inertia matrix and the Coriolis and centrifugal terms (Spong's
//! reduced flexible-joint model in relative joint coordinates, no gravity).
//!
//! Motors, `i = 1, 2`:
//!
//! ```text
//! Jm_i θ̈_i + Bm_i θ̇_i + Ks_i (θ_i − q_i) = τ_i          (τ_i = u_i + L_i)
//! ```
//!
//! Links:
//!
//! ```text
//! M(q) q̈ + C(q, q̇) q̇ + Bl q̇ + Ks (q − θ) = 0
//! M(q) = [[a1 + 2 a3 cos q2, a2 + a3 cos q2], [a2 + a3 cos q2, a2]]
//! C(q, q̇) = a3 sin q2 · [[−q̇2, −(q̇1 + q̇2)], [q̇1, 0]]
//! ```
//!
//! `a2` is link 2's inertia about its joint: Table 1's `Jl` of joint 2. `a1 + 2 a3 cos q2` is
//! the inertia about joint 1 of everything beyond it. Table 1's `Jl` of joint 1 is taken as
//! its value at a stated configuration `q2_ref` (by default π/2, where it is the mean over a
//! turn of `q2`), so `a1 = Jl1 − 2 a3 cos q2_ref`. `a3 = m2 l1 d2` is not public: a parameter.
//!
//! The paper's decoupled model keeps `M = diag(Jl1, Jl2)` and no `C`. The `coupling` scale `s`
//! goes from it (`s = 0`, the two flexible joints of [`crate::Plant::flexible_joint`]) to the
//! physical robot (`s = 1`):
//!
//! ```text
//! M_s(q) = diag(Jl1, Jl2) + s (M(q) − diag(Jl1, Jl2)),    C_s = s C
//! ```
//!
//! `M_s` depends on `q2` as `s` times `M` does, so `C_s` is its Coriolis matrix: the
//! undamped, unforced robot conserves its energy for every `s` (a test).

use crate::dynamics::{Dynamics, Stages};
use crate::error::{SimError, non_negative, positive};
use supertwist_core::Real;

/// The parameters of the coupled robot, joint 1 first.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoLinkParams {
    /// `Jm_i` (kg·m²).
    pub motor_inertia: [f64; 2],
    /// `Bm_i` (N·m·s/rad).
    pub motor_damping: [f64; 2],
    /// Table 1's `Jl_i` (kg·m²): joint 1's about joint 1 at `q2 = q2_ref`, joint 2's `a2`.
    pub link_inertia: [f64; 2],
    /// `Bl_i` (N·m·s/rad).
    pub link_damping: [f64; 2],
    /// `Ks_i` (N·m/rad).
    pub stiffness: [f64; 2],
    /// `a3 = m2 l1 d2` (kg·m²), at least 0.
    pub a3: f64,
    /// The configuration at which `Jl_1` is the inertia about joint 1 (rad).
    pub q2_ref: f64,
    /// The scale `s` of the coupling terms: 0 is the paper's decoupled model, 1 the robot.
    pub coupling: f64,
}

impl TwoLinkParams {
    /// Table 1's joints, with `a3` and the coupling scale given.
    pub fn paper(a3: f64, coupling: f64) -> Self {
        use crate::FlexibleJointParams as F;
        Self::of_joints([F::PAPER_JOINT1, F::PAPER_JOINT2], a3, coupling)
    }

    /// The robot of two flexible joints' parameters (joint 1 first), with `a3` and the
    /// coupling scale given and `q2_ref = π/2`.
    pub fn of_joints(joints: [crate::FlexibleJointParams; 2], a3: f64, coupling: f64) -> Self {
        let [j1, j2] = joints;
        TwoLinkParams {
            motor_inertia: [j1.motor_inertia, j2.motor_inertia],
            motor_damping: [j1.motor_damping, j2.motor_damping],
            link_inertia: [j1.link_inertia, j2.link_inertia],
            link_damping: [j1.link_damping, j2.link_damping],
            stiffness: [j1.stiffness, j2.stiffness],
            a3,
            q2_ref: std::f64::consts::FRAC_PI_2,
            coupling,
        }
    }

    /// Whether `M_s(q)` is positive definite for every `q2`. `M_s,11` is linear and `det M_s`
    /// concave in `cos q2`, so both are smallest at `cos q2 = ±1`.
    fn definite(&self) -> bool {
        [-1.0, 1.0].iter().all(|&c| {
            let m = mass_matrix(self, c);
            m[0][0] > 0.0 && m[0][0] * m[1][1] - m[0][1] * m[1][0] > 0.0
        })
    }

    /// The largest `a3` for which `M_s(q)` stays positive definite for every `q2` (the others
    /// as given), to 1e-12 relative.
    pub fn max_a3(&self) -> f64 {
        let with = |a3: f64| TwoLinkParams { a3, ..*self };
        if self.coupling == 0.0 {
            // Without coupling no a3 enters M: every value is admissible.
            return f64::INFINITY;
        }
        // With any coupling s > 0 the entry M_11 at cos q2 = −1 or 1 falls by 2 s a3 per unit
        // of a3, so some a3 breaks definiteness: double until one does.
        let (mut lo, mut hi) = (0.0, self.link_inertia[0].max(self.link_inertia[1]));
        while with(hi).definite() {
            (lo, hi) = (hi, 2.0 * hi);
        }
        while hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            if with(mid).definite() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

/// `M_s` as affine functions of `cos q2`, `M_11 = m11.0 + m11.1 cos q2` and
/// `M_12 = m12.0 + m12.1 cos q2` (`M_22 = a2`), their coefficients computed once.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Mass {
    m11: (f64, f64),
    m12: (f64, f64),
    m22: f64,
}

impl Mass {
    fn of(p: &TwoLinkParams) -> Self {
        let s = p.coupling;
        let [j1, a2] = p.link_inertia;
        // M11 = Jl1 + s (a1 + 2 a3 c − Jl1) with a1 = Jl1 − 2 a3 cos q2_ref.
        let k = s * 2.0 * p.a3;
        Mass {
            m11: (j1 - k * p.q2_ref.cos(), k),
            m12: (s * a2, s * p.a3),
            m22: a2,
        }
    }

    /// `M_s` at `cos q2 = c`.
    fn at(&self, c: f64) -> [[f64; 2]; 2] {
        let m11 = self.m11.1.mul_add(c, self.m11.0);
        let m12 = self.m12.1.mul_add(c, self.m12.0);
        [[m11, m12], [m12, self.m22]]
    }
}

/// `M_s` at `cos q2 = c`.
fn mass_matrix(p: &TwoLinkParams, c: f64) -> [[f64; 2]; 2] {
    Mass::of(p).at(c)
}

/// The coupled two-link robot, its parameters checked: see the [module](self).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoLink {
    p: TwoLinkParams,
    /// `M_s`'s coefficients in `cos q2`.
    mass: Mass,
    /// `1 / Jm_i`, so that a derivative takes one division (by `det M_s`), not four.
    inv_motor_inertia: [f64; 2],
}

impl TwoLink {
    /// The robot of `p`: inertias and stiffnesses finite and `> 0`, dampings and `a3` finite
    /// and `>= 0`, `coupling` in `[0, 1]`, and `M_s(q)` positive definite for every `q2`.
    pub fn new(p: TwoLinkParams) -> Result<Self, SimError> {
        for i in 0..2 {
            positive("motor_inertia", p.motor_inertia[i])?;
            positive("link_inertia", p.link_inertia[i])?;
            positive("stiffness", p.stiffness[i])?;
            non_negative("motor_damping", p.motor_damping[i])?;
            non_negative("link_damping", p.link_damping[i])?;
        }
        non_negative("a3", p.a3)?;
        if !p.q2_ref.is_finite() {
            return Err(SimError::invalid("q2_ref", "a finite angle (rad)"));
        }
        if !(0.0..=1.0).contains(&p.coupling) {
            return Err(SimError::invalid(
                "coupling",
                format!(
                    "a number from 0 (decoupled) to 1 (the robot), got {}",
                    crate::Number(p.coupling)
                ),
            ));
        }
        if !p.definite() {
            return Err(SimError::invalid(
                "a3",
                format!(
                    "at most {:.6} kg m² with these link inertias and coupling {}: beyond, the \
                     inertia matrix M(q) is not positive definite for every q2 (got {})",
                    p.max_a3(),
                    crate::Number(p.coupling),
                    crate::Number(p.a3)
                ),
            ));
        }
        Ok(TwoLink {
            p,
            mass: Mass::of(&p),
            inv_motor_inertia: p.motor_inertia.map(|j| 1.0 / j),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &TwoLinkParams {
        &self.p
    }

    /// `M_s(q)` at link 2's angle `q2`.
    pub fn mass_matrix(&self, q2: f64) -> [[f64; 2]; 2] {
        self.mass.at(q2.cos())
    }

    /// `x' = f(x, τ)` with `x = [θ1, θ̇1, q1, q̇1, θ2, θ̇2, q2, q̇2]` (each joint as
    /// [`crate::Plant::flexible_joint`] orders it) and `τ` the motor torques (N·m).
    pub fn deriv(&self, x: &[f64; 8], tau: [f64; 2]) -> [f64; 8] {
        let mut dx = [0.0; 8];
        Dynamics::deriv(self, x, &tau, &mut dx);
        dx
    }

    /// Stored energy (J): `Σ ½ Jm_i θ̇_i² + ½ q̇ᵀ M_s(q) q̇ + Σ ½ Ks_i (θ_i − q_i)²`.
    pub fn energy(&self, x: &[f64; 8]) -> f64 {
        let p = &self.p;
        let m = self.mass_matrix(x[6]);
        let (q1d, q2d) = (x[3], x[7]);
        let links = 0.5 * (m[0][0] * q1d * q1d + 2.0 * m[0][1] * q1d * q2d + m[1][1] * q2d * q2d);
        let motors = 0.5 * (p.motor_inertia[0] * x[1] * x[1] + p.motor_inertia[1] * x[5] * x[5]);
        let springs =
            0.5 * (p.stiffness[0] * (x[0] - x[2]).powi(2) + p.stiffness[1] * (x[4] - x[6]).powi(2));
        links + motors + springs
    }

    /// The power the dampers take out (W): `Σ Bm_i θ̇_i² + Σ Bl_i q̇_i²`.
    pub fn dissipation(&self, x: &[f64; 8]) -> f64 {
        let p = &self.p;
        p.motor_damping[0] * x[1] * x[1]
            + p.motor_damping[1] * x[5] * x[5]
            + p.link_damping[0] * x[3] * x[3]
            + p.link_damping[1] * x[7] * x[7]
    }
}

impl Dynamics for TwoLink {
    fn states(&self) -> usize {
        8
    }

    fn joints(&self) -> usize {
        2
    }

    #[inline(always)]
    fn deriv<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T]) {
        self.deriv_with(x, tau, dx, supertwist_core::sin_cos_of(x[6]));
    }

    /// `sin q2` and `cos q2` at the first stage taken, carried to the later ones by angle
    /// addition (the simulator takes one `stages` a sample: its 40 RK4 stages span some 1e-3
    /// rad in the paper's runs): a fifth of the work of a fresh `sin_cos_of`, and the same
    /// values to within 8e-16.
    #[inline(always)]
    fn stages<T: Real>(&self) -> impl Stages<T> {
        let zero = T::splat(0.0);
        RobotStages {
            robot: self,
            anchored: false,
            anchor: (zero, (zero, zero)),
        }
    }

    fn joint_state<T: Copy>(&self, x: &[T], joint: usize) -> [T; 4] {
        let o = 4 * joint;
        [x[o], x[o + 1], x[o + 2], x[o + 3]]
    }
}

/// The robot's [`Dynamics::stages`]: `sin q2` and `cos q2` carried by angle addition from an
/// anchor, the first stage's `q2`, to every later stage within
/// [`supertwist_core::SIN_COS_NEAR`] of it (the stages of a sample, 1 ms, span some 1e-3 rad
/// in the paper's runs); a stage beyond is computed afresh and becomes the anchor, lane by
/// lane ([`supertwist_core::sin_cos_carried`]). A fifth of the work of a fresh
/// `sin_cos_of`, a third of its chain, and the same values to within 8e-16: every stage is
/// carried from an anchor computed afresh, so nothing accumulates.
struct RobotStages<'a, T> {
    robot: &'a TwoLink,
    /// Whether a stage has been taken (and `anchor` is set).
    anchored: bool,
    /// `q2` and `(sin q2, cos q2)` at the anchor.
    anchor: (T, (T, T)),
}

impl<T: Real> Stages<T> for RobotStages<'_, T> {
    #[inline(always)]
    fn deriv(&mut self, x: &[T], tau: &[T], dx: &mut [T]) {
        let q2 = x[6];
        let trig = if self.anchored {
            supertwist_core::sin_cos_carried(q2, &mut self.anchor)
        } else {
            let trig = supertwist_core::sin_cos_of(q2);
            (self.anchored, self.anchor) = (true, (q2, trig));
            trig
        };
        self.robot.deriv_with(x, tau, dx, trig);
    }
}

impl TwoLink {
    /// [`Dynamics::deriv`] with `(sin q2, cos q2)` given.
    #[inline(always)]
    fn deriv_with<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T], (sin, cos): (T, T)) {
        let (x, tau): (&[T; 8], &[T; 2]) = (
            x.try_into().expect("8 states"),
            tau.try_into().expect("2 torques"),
        );
        let dx: &mut [T; 8] = dx.try_into().expect("8 derivatives");
        let p = &self.p;
        let c = |v: f64| T::splat(v);
        let (theta, theta_dot) = ([x[0], x[4]], [x[1], x[5]]);
        let (q, q_dot) = ([x[2], x[6]], [x[3], x[7]]);
        let motor = |i: usize| {
            (tau[i] - c(p.motor_damping[i]) * theta_dot[i] - c(p.stiffness[i]) * (theta[i] - q[i]))
                * c(self.inv_motor_inertia[i])
        };
        // C_s q̇ = s a3 sin q2 [−q̇2 q̇1 − (q̇1 + q̇2) q̇2, q̇1²].
        let h = c(self.mass.m12.1) * sin;
        let c_qdot = [
            h * (-q_dot[1] * q_dot[0] - (q_dot[0] + q_dot[1]) * q_dot[1]),
            h * q_dot[0] * q_dot[0],
        ];
        let rhs = |i: usize| {
            -c_qdot[i] - c(p.link_damping[i]) * q_dot[i] - c(p.stiffness[i]) * (q[i] - theta[i])
        };
        // M_s at cos q2, as `Mass::at` computes it, and M_s⁻¹ r by Cramer's rule.
        let Mass { m11, m12, m22 } = self.mass;
        let m11 = c(m11.1).mul_add(cos, c(m11.0));
        let m12 = c(m12.1).mul_add(cos, c(m12.0));
        let m22 = c(m22);
        let (r1, r2) = (rhs(0), rhs(1));
        let inv_det = c(1.0) / (m11 * m22 - m12 * m12);
        dx[0] = theta_dot[0];
        dx[1] = motor(0);
        dx[2] = q_dot[0];
        dx[3] = (m22 * r1 - m12 * r2) * inv_det;
        dx[4] = theta_dot[1];
        dx[5] = motor(1);
        dx[6] = q_dot[1];
        dx[7] = (m11 * r2 - m12 * r1) * inv_det;
    }
}
