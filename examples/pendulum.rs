//! A plant of your own, in Rust, driven by the paper's controllers.
//!
//! The paper's joint 2 turned to lift its link in a vertical plane: a flexible joint whose
//! link is a pendulum under gravity (Spong's single-link flexible arm),
//!
//! ```text
//! Jm θ̈ + Bm θ̇ + Ks (θ − q) = u + L
//! Jl q̈ + Bl q̇ + m g d sin q + Ks (q − θ) = 0
//! ```
//!
//! which supertwist does not ship. Everything but the plant comes from a scenario (the
//! reference, sample time, sensor, controllers and their gains, the controllers' model: the
//! joint without gravity); the plant is [`GravityJoint`], an implementation of
//! [`Dynamics`]. Each controller runs on the arm with and without gravity, and the example
//! prints the metrics `supertwist run` computes, by the same code.
//!
//! Run it with `cargo run --release --example pendulum`.

use std::error::Error;
use supertwist_lab::run::Recorder;
use supertwist_lab::sim::core::Real;
use supertwist_lab::sim::{Coupled, Dynamics, Observer};
use supertwist_lab::{build, parse_scenario};

/// A flexible joint lifting a pendulum: state `[θ, θ̇, q, q̇]` (motor, link).
#[derive(Clone, Debug)]
struct GravityJoint {
    /// `Jm` (kg·m²).
    motor_inertia: f64,
    /// `Bm` (N·m·s/rad).
    motor_damping: f64,
    /// `Jl` (kg·m²), the link about its joint.
    link_inertia: f64,
    /// `Bl` (N·m·s/rad).
    link_damping: f64,
    /// `Ks` (N·m/rad).
    stiffness: f64,
    /// `m g d` (N·m): the link's weight times the distance of its center of mass.
    gravity_torque: f64,
}

impl Dynamics for GravityJoint {
    fn states(&self) -> usize {
        4
    }

    fn joints(&self) -> usize {
        1
    }

    fn deriv<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T]) {
        let c = T::splat;
        let (theta, theta_dot, q, q_dot) = (x[0], x[1], x[2], x[3]);
        let spring = c(self.stiffness) * (theta - q);
        dx[0] = theta_dot;
        dx[1] = (tau[0] - c(self.motor_damping) * theta_dot - spring) / c(self.motor_inertia);
        dx[2] = q_dot;
        dx[3] = (spring
            - c(self.link_damping) * q_dot
            - c(self.gravity_torque) * q.map_lanes(f64::sin))
            / c(self.link_inertia);
    }

    fn joint_state<T: Copy>(&self, x: &[T], _joint: usize) -> [T; 4] {
        [x[0], x[1], x[2], x[3]]
    }
}

/// The reference, sensor and controllers, as a scenario file gives them: the paper's joint 2
/// and its gains, tracking ±20° at 0.1 Hz. The `[joints.plant]` table is what the
/// controllers know (the joint without gravity); the true plant is [`GravityJoint`].
const SCENARIO: &str = r#"
name = "pendulum"
duration = 20.0
ts = 0.001

[reference]
kind = "square"
amplitude_deg = 20.0
frequency_hz = 0.1

[[joints]]
name = "pendulum"

[joints.plant]
kind = "flexible-joint"
motor_inertia = 0.0035
motor_damping = 0.5
link_inertia = 0.0107
link_damping = 0.0282
stiffness = 4.0

[joints.sensor]
kind = "encoder"
counts_per_rev = 4096
velocity = { kind = "filtered-difference", cutoff_hz = 50.0 }

[[joints.controllers]]
kind = "sta"
lambda1 = 100.0
lambda2 = 350.0

[[joints.controllers]]
kind = "rbf-sta"
lambda1 = 10.0
lambda2 = 110.0
[joints.controllers.rbf]
weights = [0.08147, 0.09058, 0.01270, 0.09134, 0.06324, 0.00975, 0.02785, 0.05469, 0.09575]
eta_w = 0.001
eta_b = 0.01
eta_c = 0.01
"#;

fn main() -> Result<(), Box<dyn Error>> {
    let scenario = parse_scenario(SCENARIO, "the pendulum example")?;
    let jobs = build(&scenario, "the pendulum example", 0, &[])?;
    let arm = |gravity_torque| GravityJoint {
        motor_inertia: 0.0035,
        motor_damping: 0.5,
        link_inertia: 0.0107,
        link_damping: 0.0282,
        stiffness: 4.0,
        gravity_torque,
    };
    // m g d = 0.2 kg · 9.81 m/s² · 0.1 m: at 20° the link's weight pulls with 0.067 N·m,
    // what the controllers' model does not know.
    let arms = [
        ("without gravity", arm(0.0)),
        ("with gravity", arm(0.2 * 9.81 * 0.1)),
    ];
    let mut columns = vec![];
    for job in &jobs {
        for (name, plant) in &arms {
            let run = Coupled::new(
                plant.clone(),
                job.setup().integrator,
                vec![job.run().clone()],
            )?;
            let mut recorder = Recorder::new(false);
            let outcome = run.simulate(&mut [&mut recorder as &mut dyn Observer]);
            let finished = recorder.finish(&outcome);
            let label = format!("{} {name}", job.label);
            match (outcome.diverged, finished.metrics) {
                (None, Some(m)) => columns.push((label, m)),
                (Some(t), _) => println!("{label}: diverged at {t} s"),
                (None, None) => println!("{label}: no metrics"),
            }
        }
    }
    let Some((_, first)) = columns.first() else {
        return Ok(());
    };
    print!("{:<26}", "metric");
    for (label, _) in &columns {
        print!("{label:>26}");
    }
    println!();
    for (i, (key, _)) in first.entries().iter().enumerate() {
        print!("{key:<26}");
        for (_, m) in &columns {
            print!("{:>26.6e}", m.entries()[i].1);
        }
        println!();
    }
    Ok(())
}
