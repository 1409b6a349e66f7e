//! The coupled two-link robot held against what its physics says: no coupling is the paper's
//! two decoupled joints, the undamped and unforced robot conserves energy, the energy balance
//! holds at any state, small motions follow the model linearized by hand, an `a3` that
//! makes the inertia matrix indefinite is refused, and the library's RK4 computes what plain
//! code does, to the bit.

use supertwist_sim::{
    Dynamics, FlexibleJointParams, Plant, PlantVariant, Stages, TwoLink, TwoLinkParams,
};

/// One classical Runge–Kutta step of `h` of the robot, the torques held.
fn rk4(robot: &TwoLink, x: &[f64; 8], tau: [f64; 2], h: f64) -> [f64; 8] {
    rk4_of(&|x| robot.deriv(x, tau), x, h)
}

/// One classical Runge–Kutta step of `h` of `x' = f(x)`.
fn rk4_of(f: &dyn Fn(&[f64; 8]) -> [f64; 8], x: &[f64; 8], h: f64) -> [f64; 8] {
    let add = |x: &[f64; 8], k: &[f64; 8], a: f64| std::array::from_fn(|i| x[i] + a * k[i]);
    let k1 = f(x);
    let k2 = f(&add(x, &k1, h / 2.0));
    let k3 = f(&add(x, &k2, h / 2.0));
    let k4 = f(&add(x, &k3, h));
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// A state with every joint moving: angles up to 1.2 rad apart, rates up to 3 rad/s.
const MOVING: [f64; 8] = [0.3, -1.0, 0.1, 2.0, -0.4, 3.0, 1.2, -2.5];

/// The robot of Table 1 with `a3` at `fraction` of the largest value the full coupling
/// admits, and the coupling scaled by `coupling`.
fn robot(fraction: f64, coupling: f64) -> TwoLink {
    let max = TwoLinkParams::paper(0.0, 1.0).max_a3();
    TwoLink::new(TwoLinkParams::paper(fraction * max, coupling)).unwrap()
}

#[test]
fn without_coupling_it_is_the_papers_two_flexible_joints() {
    let r = robot(0.9, 0.0);
    let joints = [
        FlexibleJointParams::PAPER_JOINT1,
        FlexibleJointParams::PAPER_JOINT2,
    ]
    .map(|p| Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap());
    let tau = [0.7, -0.2];
    let d = r.deriv(&MOVING, tau);
    for (i, plant) in joints.iter().enumerate() {
        let x: [f64; 4] = std::array::from_fn(|k| MOVING[4 * i + k]);
        let want = plant.deriv(&x, tau[i]);
        for k in 0..4 {
            let have = d[4 * i + k];
            // To round-off: the plant computes the same terms through its matrix A.
            assert!(
                (have - want[k]).abs() <= 1e-13 * (1.0 + want[k].abs()),
                "joint {} state {k}: {have} against {}",
                i + 1,
                want[k]
            );
        }
    }
}

#[test]
fn undamped_and_unforced_it_conserves_energy() {
    for coupling in [0.5, 1.0] {
        let p = TwoLinkParams {
            motor_damping: [0.0; 2],
            link_damping: [0.0; 2],
            ..*robot(0.9, coupling).params()
        };
        let r = TwoLink::new(p).unwrap();
        let drift = |h: f64| {
            let mut x = MOVING;
            let e0 = r.energy(&x);
            let mut worst = 0.0f64;
            for _ in 0..(1.0 / h).round() as usize {
                x = rk4(&r, &x, [0.0; 2], h);
                worst = worst.max((r.energy(&x) - e0).abs() / e0);
            }
            (worst, x)
        };
        let ((coarse, x), (fine, _)) = (drift(4e-4), drift(2e-4));
        // What drifts is RK4's error alone: small, and falling as a power of the step of at
        // least RK4's order 4 (16 times smaller at half the step; 30 measured here, where part
        // of the leading error cancels over the motion). Steps are long enough that round-off
        // stays below it. A Coriolis term not derived from M would drift whatever the step.
        assert!(
            coarse < 1e-7,
            "coupling {coupling}: relative drift {coarse}"
        );
        let ratio = coarse / fine;
        assert!(
            (12.0..40.0).contains(&ratio),
            "coupling {coupling}: drift {coarse} at h = 0.4 ms, {fine} at 0.2 ms"
        );
        assert!(
            (x[6] - MOVING[6]).abs() > 0.1,
            "the arm moved (q2 went from {} to {})",
            MOVING[6],
            x[6]
        );
    }
}

#[test]
fn the_energy_balance_holds_at_any_state() {
    // dE/dt = τ·θ̇ − Σ Bm θ̇² − Σ Bl q̇², where E changes along x' = f(x, τ); central
    // differences of E along f, at states spread over a turn of q2.
    let r = robot(0.9, 1.0);
    let tau = [0.8, -0.3];
    for k in 0..12 {
        let mut x = MOVING;
        x[6] = -3.0 + 0.5 * k as f64;
        let f = r.deriv(&x, tau);
        let eps = 1e-6;
        let along = |a: f64| r.energy(&std::array::from_fn(|i| x[i] + a * f[i]));
        let de = (along(eps) - along(-eps)) / (2.0 * eps);
        let power = tau[0] * x[1] + tau[1] * x[5] - r.dissipation(&x);
        assert!(
            (de - power).abs() <= 1e-6 * (1.0 + power.abs()),
            "q2 = {}: dE/dt {de} against the power {power}",
            x[6]
        );
    }
}

#[test]
fn small_motions_follow_the_model_linearized_by_hand() {
    // About rest at q = 0: M_s(q) is M_s(0), C_s q̇ is of second order, so
    // q̈ = M_s(0)⁻¹ (−Bl q̇ − Ks (q − θ)) and the motors as before.
    let r = robot(0.9, 1.0);
    let p = *r.params();
    let m = r.mass_matrix(0.0);
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let linear = |x: &[f64; 8]| -> [f64; 8] {
        let (th, thd, q, qd) = ([x[0], x[4]], [x[1], x[5]], [x[2], x[6]], [x[3], x[7]]);
        let rhs: [f64; 2] =
            std::array::from_fn(|i| -p.link_damping[i] * qd[i] - p.stiffness[i] * (q[i] - th[i]));
        let qdd = [
            (m[1][1] * rhs[0] - m[0][1] * rhs[1]) / det,
            (m[0][0] * rhs[1] - m[1][0] * rhs[0]) / det,
        ];
        let motor = |i: usize| {
            (-p.motor_damping[i] * thd[i] - p.stiffness[i] * (th[i] - q[i])) / p.motor_inertia[i]
        };
        [
            thd[0],
            motor(0),
            qd[0],
            qdd[0],
            thd[1],
            motor(1),
            qd[1],
            qdd[1],
        ]
    };
    let error = |amplitude: f64| {
        let x0: [f64; 8] = MOVING.map(|v| v * amplitude);
        let (mut a, mut b) = (x0, x0);
        let h = 1e-4;
        let mut worst = 0.0f64;
        for _ in 0..5_000 {
            a = rk4(&r, &a, [0.0; 2], h);
            b = rk4_of(&linear, &b, h);
            let size = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let diff = a
                .iter()
                .zip(&b)
                .fold(0.0f64, |s, (x, y)| s.max((x - y).abs()));
            worst = worst.max(diff / size);
        }
        worst
    };
    let (e1, e2) = (error(1e-3), error(2e-3));
    // In the horizontal plane the neglected terms are of third order (M(q2) − M(0) goes as
    // q2², C q̇ as q2 q̇²): the relative difference goes as the amplitude squared, four times
    // larger at twice the amplitude.
    assert!(e1 < 1e-3, "relative difference {e1} at amplitude 1e-3");
    let ratio = e2 / e1;
    assert!((3.5..4.5).contains(&ratio), "ratio {ratio} ({e1}, {e2})");
}

#[test]
fn an_a3_that_makes_the_inertia_matrix_indefinite_is_refused() {
    let p = TwoLinkParams::paper(0.0, 1.0);
    let max = p.max_a3();
    // At q2_ref = π/2, a1 = Jl1 and det M = a2 (a1 − a2) − a3² cos² q2: the bound is
    // sqrt(a2 (Jl1 − a2)).
    let [j1, a2] = p.link_inertia;
    assert!(
        (max - (a2 * (j1 - a2)).sqrt()).abs() < 1e-10,
        "max a3 {max}"
    );
    assert!(
        TwoLink::new(TwoLinkParams {
            a3: 0.999 * max,
            ..p
        })
        .is_ok()
    );
    let e = TwoLink::new(TwoLinkParams {
        a3: 1.001 * max,
        ..p
    })
    .unwrap_err();
    assert!(e.to_string().starts_with("a3:"), "{e}");
    // Less coupling admits more, and the bound is still where definiteness ends, also far
    // beyond the link inertias; none admits any.
    assert!(TwoLinkParams { coupling: 0.5, ..p }.max_a3() > max);
    let weak = TwoLinkParams {
        coupling: 0.01,
        ..p
    };
    let weak_max = weak.max_a3();
    assert!(
        weak_max.is_finite() && weak_max > j1,
        "max a3 {weak_max} at coupling 0.01"
    );
    assert!(
        TwoLink::new(TwoLinkParams {
            a3: 0.999 * weak_max,
            ..weak
        })
        .is_ok()
    );
    assert!(
        TwoLink::new(TwoLinkParams {
            a3: 1.001 * weak_max,
            ..weak
        })
        .is_err()
    );
    assert_eq!(TwoLinkParams { coupling: 0.0, ..p }.max_a3(), f64::INFINITY);
    let e = TwoLink::new(TwoLinkParams { coupling: 1.5, ..p }).unwrap_err();
    assert!(e.to_string().starts_with("coupling:"), "{e}");
    let e = TwoLink::new(TwoLinkParams {
        stiffness: [9.0, f64::NAN],
        ..p
    })
    .unwrap_err();
    assert!(e.to_string().starts_with("stiffness:"), "{e}");
}

/// `supertwist_sim::rk4`, dispatched to the best instruction set the processor has, gives the
/// bits of the same classical step written here in plain code (the library's sum
/// `k1 + 2 (k2 + k3) + k4`, the robot's stages called outside any dispatch): no instruction
/// set changes a number, fused multiply-adds included. And the stages, which carry `sin q2`
/// and `cos q2` from stage to stage, give the numbers of a fresh `deriv` at every stage to
/// round-off.
#[test]
fn the_library_rk4_gives_the_bits_of_plain_code() {
    let robot = robot(0.5, 1.0);
    let (tau, h) = ([0.3, -0.1], 1e-4);
    // A step of plain code, the derivative `f` at each stage.
    let step = |x: [f64; 8], f: &mut dyn FnMut(&[f64; 8]) -> [f64; 8]| -> [f64; 8] {
        let trial = |k: &[f64; 8], a: f64| std::array::from_fn(|i| x[i] + a * k[i]);
        let k1 = f(&x);
        let k2 = f(&trial(&k1, 0.5 * h));
        let k3 = f(&trial(&k2, 0.5 * h));
        let k4 = f(&trial(&k3, h));
        std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]))
    };
    let (mut want, mut fresh) = (MOVING, MOVING);
    let mut stages = robot.stages();
    for _ in 0..200 {
        want = step(want, &mut |x| {
            let mut dx = [0.0; 8];
            stages.deriv(x, &tau, &mut dx);
            dx
        });
        fresh = step(fresh, &mut |x| robot.deriv(x, tau));
    }
    let mut have = MOVING;
    supertwist_sim::rk4(&robot, &mut have, &tau, h, 200);
    assert_eq!(have.map(f64::to_bits), want.map(f64::to_bits));
    assert_ne!(have, MOVING, "the robot moved");
    for i in 0..8 {
        assert!(
            (have[i] - fresh[i]).abs() <= 1e-14 * (1.0 + fresh[i].abs()),
            "state {i}: {} carried, {} fresh",
            have[i],
            fresh[i]
        );
    }
}
