//! Plants beyond one joint: the [`Dynamics`] a coupled run ([`crate::Coupled`]) integrates,
//! and [`StateSpace`], a linear plant of any order given by its matrices.

use crate::error::SimError;
use supertwist_core::Real;

/// A plant with `n` states and one torque input per joint, written once over the number type
/// (as the controllers are): `f64` for one run, [`supertwist_core::Lanes`] for runs side by
/// side. Implement it for a plant of your own and run it with [`crate::Coupled`].
///
/// ```
/// use supertwist_sim::{Dynamics, core::Real};
///
/// /// A pendulum on a motor through a rigid shaft: `m l² q̈ + b q̇ + m g l sin q = τ`.
/// struct Pendulum { ml2: f64, b: f64, mgl: f64 }
///
/// impl Dynamics for Pendulum {
///     fn states(&self) -> usize { 2 }
///     fn joints(&self) -> usize { 1 }
///     fn deriv<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T]) {
///         let sin = x[0].map_lanes(f64::sin);
///         dx[0] = x[1];
///         dx[1] = (tau[0] - T::splat(self.b) * x[1] - T::splat(self.mgl) * sin)
///             / T::splat(self.ml2);
///     }
///     fn joint_state<T: Copy>(&self, x: &[T], _joint: usize) -> [T; 4] {
///         [x[0], x[1], x[0], x[1]] // rigid: the link angle is the motor angle
///     }
/// }
///
/// let p = Pendulum { ml2: 0.5, b: 0.1, mgl: 2.0 };
/// let mut dx = [0.0; 2];
/// p.deriv(&[0.0, 1.0], &[0.5], &mut dx);
/// assert_eq!(dx, [1.0, (0.5 - 0.1) / 0.5]);
/// ```
pub trait Dynamics {
    /// Number of states `n`.
    fn states(&self) -> usize;
    /// Number of joints, one torque input each.
    fn joints(&self) -> usize;
    /// `dx = f(x, τ)`: `x` has [`Self::states`] values, `τ` one per joint (N·m: the
    /// controller's torque plus the joint's disturbance).
    fn deriv<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T]);
    /// [`Self::deriv`] for the stages of one or more integration steps, which the
    /// integrator calls at each stage in turn (RK4's: each step's start, then its three trial
    /// states; the simulator takes one for each sample's substeps). By default `deriv` itself.
    /// A plant overrides it to carry work from stage to stage: the two-link robot carries
    /// `sin q2` and `cos q2` by angle addition ([`supertwist_core::sin_cos_near`]). Its values
    /// must be `deriv`'s to round-off, wherever each stage is.
    #[inline(always)]
    fn stages<T: Real>(&self) -> impl Stages<T> {
        EachStage(self)
    }
    /// What joint `joint`'s sensors read of the state: `[θ, θ̇, φ, φ̇]`, the motor angle and
    /// rate (what the controller tracks with) and the link angle and rate (what the link
    /// error is taken of; a rigid joint gives the motor's again).
    fn joint_state<T: Copy>(&self, x: &[T], joint: usize) -> [T; 4];
    /// `(A, B)`, row-major `n × n` and `n × joints`, if `f(x, τ) = A x + B τ` exactly: the
    /// loop then advances a whole sample by one precomputed affine map, and `exact`
    /// integration is allowed.
    fn linear(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        None
    }
}

/// The derivative at the stages of one or more integration steps, in turn: what
/// [`Dynamics::stages`] gives.
pub trait Stages<T> {
    /// `dx = f(x, τ)` at the next stage `x`.
    fn deriv(&mut self, x: &[T], tau: &[T], dx: &mut [T]);
}

/// [`Dynamics::stages`] by default: [`Dynamics::deriv`] at every stage.
#[derive(Debug)]
pub struct EachStage<'a, P: ?Sized>(pub &'a P);

impl<T: Real, P: Dynamics + ?Sized> Stages<T> for EachStage<'_, P> {
    #[inline(always)]
    fn deriv(&mut self, x: &[T], tau: &[T], dx: &mut [T]) {
        self.0.deriv(x, tau, dx);
    }
}

/// Which state each sensor of a joint reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct JointOutputs {
    /// The motor angle `θ`.
    pub motor_angle: usize,
    /// Its rate `θ̇`.
    pub motor_rate: usize,
    /// The link angle `φ` (the motor angle for a rigid joint).
    pub link_angle: usize,
    /// Its rate `φ̇`.
    pub link_rate: usize,
}

/// `ẋ = A x + B τ`, any order `n`, one input per joint, with the states each joint's sensors
/// read: a DC motor, a mass-spring chain, an identified model.
#[derive(Clone, Debug, PartialEq)]
pub struct StateSpace {
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    outputs: Vec<JointOutputs>,
}

impl StateSpace {
    /// `A` (`n` rows of `n`), `B` (`n` rows, one column per joint) and each joint's sensed
    /// states. Errors name `A`, `B` or `outputs` (with the row and column in the message).
    pub fn new(
        a: &[Vec<f64>],
        b: &[Vec<f64>],
        outputs: Vec<JointOutputs>,
    ) -> Result<Self, SimError> {
        let n = a.len();
        if n == 0 {
            return Err(SimError::invalid("A", "needs at least one row"));
        }
        for (i, row) in a.iter().enumerate() {
            if row.len() != n {
                return Err(SimError::invalid(
                    "A",
                    format!(
                        "must be square: row {i} has {} entries, A has {n} rows",
                        row.len()
                    ),
                ));
            }
        }
        if b.len() != n {
            return Err(SimError::invalid(
                "B",
                format!("must have a row per state: {} rows, A has {n}", b.len()),
            ));
        }
        let m = outputs.len();
        if m == 0 {
            return Err(SimError::invalid("outputs", "needs at least one joint"));
        }
        for (i, row) in b.iter().enumerate() {
            if row.len() != m {
                return Err(SimError::invalid(
                    "B",
                    format!(
                        "needs a column per joint: row {i} has {} entries, there are {m} joints",
                        row.len()
                    ),
                ));
            }
        }
        for (name, matrix) in [("A", a), ("B", b)] {
            for (i, row) in matrix.iter().enumerate() {
                if let Some(j) = row.iter().position(|v| !v.is_finite()) {
                    return Err(SimError::invalid(
                        name,
                        format!(
                            "every entry must be a finite number: row {i}, column {j} is {}",
                            row[j]
                        ),
                    ));
                }
            }
        }
        for (j, o) in outputs.iter().enumerate() {
            let read = [o.motor_angle, o.motor_rate, o.link_angle, o.link_rate];
            if let Some(&s) = read.iter().find(|&&s| s >= n) {
                return Err(SimError::invalid(
                    "outputs",
                    format!("joint {j} reads state {s}; the states are 0 to {}", n - 1),
                ));
            }
        }
        Ok(StateSpace {
            n,
            a: a.concat(),
            b: b.concat(),
            outputs,
        })
    }

    /// The joints' sensed states.
    pub fn outputs(&self) -> &[JointOutputs] {
        &self.outputs
    }
}

impl Dynamics for StateSpace {
    fn states(&self) -> usize {
        self.n
    }

    fn joints(&self) -> usize {
        self.outputs.len()
    }

    #[inline]
    fn deriv<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T]) {
        let m = self.outputs.len();
        for (i, d) in dx.iter_mut().enumerate().take(self.n) {
            let mut acc = T::splat(0.0);
            for (a, x) in self.a[i * self.n..(i + 1) * self.n].iter().zip(x) {
                acc = acc + T::splat(*a) * *x;
            }
            for (b, t) in self.b[i * m..(i + 1) * m].iter().zip(tau) {
                acc = acc + T::splat(*b) * *t;
            }
            *d = acc;
        }
    }

    fn joint_state<T: Copy>(&self, x: &[T], joint: usize) -> [T; 4] {
        let o = &self.outputs[joint];
        [
            x[o.motor_angle],
            x[o.motor_rate],
            x[o.link_angle],
            x[o.link_rate],
        ]
    }

    fn linear(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((self.a.clone(), self.b.clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outputs(n: usize) -> Vec<JointOutputs> {
        vec![JointOutputs {
            motor_angle: 0,
            motor_rate: 1,
            link_angle: n - 2,
            link_rate: n - 1,
        }]
    }

    #[test]
    fn a_state_space_plant_computes_a_x_plus_b_tau() {
        let p = StateSpace::new(
            &[vec![0.0, 1.0], vec![-2.0, -3.0]],
            &[vec![0.0], vec![4.0]],
            outputs(2),
        )
        .unwrap();
        let mut dx = [0.0; 2];
        p.deriv(&[1.0, 2.0], &[0.5], &mut dx);
        assert_eq!(dx, [2.0, -2.0 - 6.0 + 2.0]);
        assert_eq!(p.joint_state(&[1.0, 2.0], 0), [1.0, 2.0, 1.0, 2.0]);
    }

    #[test]
    fn wrong_shapes_and_values_are_named() {
        let square = StateSpace::new(
            &[vec![0.0, 1.0], vec![0.0]],
            &vec![vec![0.0]; 2],
            outputs(2),
        );
        assert!(square.unwrap_err().to_string().contains("row 1 has 1"));
        let rows = StateSpace::new(&vec![vec![0.0, 1.0]; 2], &[vec![0.0]], outputs(2));
        assert_eq!(rows.unwrap_err().parameter(), "B");
        let nan = StateSpace::new(
            &[vec![0.0, f64::NAN], vec![0.0; 2]],
            &vec![vec![0.0]; 2],
            outputs(2),
        );
        assert!(nan.unwrap_err().to_string().contains("row 0, column 1"));
        let sensor = StateSpace::new(&vec![vec![0.0; 2]; 2], &vec![vec![0.0]; 2], outputs(4));
        let e = sensor.unwrap_err();
        assert_eq!(e.parameter(), "outputs");
        assert!(e.to_string().contains("reads state 2"), "{e}");
    }
}
