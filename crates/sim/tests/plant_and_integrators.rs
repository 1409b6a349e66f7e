//! The integrators against exact solutions, and the plant against the physics it must obey.

use supertwist_sim::{
    Disturbance, FlexibleJointParams, Integrator, Plant, PlantVariant, SecondOrderParams,
};

/// A torque held per sample, varied from sample to sample.
fn torque(k: usize) -> f64 {
    0.8 * (0.37 * k as f64).sin() + 0.3 * (0.05 * k as f64).cos()
}

/// Runs `samples` samples of `ts` with `integrator` and returns the state after each.
fn trajectory(
    plant: &Plant,
    integrator: Integrator,
    ts: f64,
    samples: usize,
    x0: [f64; 4],
) -> Vec<[f64; 4]> {
    let none = Disturbance::None;
    let d = none.signal(ts);
    let mut stepper = integrator.start(plant, ts).unwrap();
    let mut x = x0;
    (0..samples)
        .map(|k| {
            stepper.advance(plant, &mut x, k as f64 * ts, torque(k), &d);
            x
        })
        .collect()
}

fn max_error(a: &[[f64; 4]], b: &[[f64; 4]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(a, b)| (a - b).abs()))
        .fold(0.0, f64::max)
}

fn joint(p: FlexibleJointParams) -> Plant {
    Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap()
}

/// Least-squares slope of log(err) against log(h).
fn order(hs: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

#[test]
fn rk4_converges_with_order_four_to_the_matrix_exponential() {
    for p in [
        FlexibleJointParams::PAPER_JOINT1,
        FlexibleJointParams::PAPER_JOINT2,
    ] {
        let plant = joint(p);
        let ts = 4e-3;
        let exact = trajectory(
            &plant,
            Integrator::exact(1),
            ts,
            500,
            [0.1, 0.0, -0.05, 0.0],
        );
        let substeps = [1u32, 2, 4, 8];
        let errs: Vec<f64> = substeps
            .iter()
            .map(|&n| {
                max_error(
                    &trajectory(&plant, Integrator::rk4(n), ts, 500, [0.1, 0.0, -0.05, 0.0]),
                    &exact,
                )
            })
            .collect();
        let hs: Vec<f64> = substeps.iter().map(|&n| ts / n as f64).collect();
        let slope = order(&hs, &errs);
        assert!(
            (3.7..=4.3).contains(&slope),
            "{p:?}: RK4 order {slope}, errors {errs:?}"
        );
        assert!(errs[3] < 1e-6, "errors {errs:?}");
    }
}

#[test]
fn dormand_prince_meets_its_tolerance_against_the_matrix_exponential() {
    for p in [
        FlexibleJointParams::PAPER_JOINT1,
        FlexibleJointParams::PAPER_JOINT2,
    ] {
        let plant = joint(p);
        let ts = 1e-3;
        let exact = trajectory(&plant, Integrator::exact(1), ts, 2000, [0.0; 4]);
        let scale = exact.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        for (rtol, want) in [(1e-6, 1e-4), (1e-10, 1e-8)] {
            let dp = trajectory(
                &plant,
                Integrator::dopri5(rtol, rtol * 1e-3),
                ts,
                2000,
                [0.0; 4],
            );
            let err = max_error(&dp, &exact) / scale;
            assert!(err < want, "{p:?} rtol {rtol}: relative error {err}");
        }
    }
}

#[test]
fn exact_integrator_matches_the_double_integrators_closed_form() {
    let plant = Plant::second_order(SecondOrderParams {
        mass: 2.0,
        damping: 0.0,
        stiffness: 0.0,
    })
    .unwrap();
    let ts = 1e-2;
    for integrator in [
        Integrator::exact(1),
        Integrator::exact(7),
        Integrator::rk4(1),
    ] {
        let traj = trajectory(&plant, integrator, ts, 300, [0.5, -1.0, 0.0, 0.0]);
        let (mut x, mut v) = (0.5, -1.0);
        for (k, have) in traj.iter().enumerate() {
            let a = torque(k) / 2.0;
            x += v * ts + 0.5 * a * ts * ts;
            v += a * ts;
            assert!(
                (have[0] - x).abs() < 1e-12 && (have[1] - v).abs() < 1e-12,
                "{integrator:?} sample {k}"
            );
        }
    }
}

/// Free, undamped motion of the joint: energy is conserved by the corrected model only.
fn energy_drift(variant: PlantVariant, p: FlexibleJointParams) -> f64 {
    let p = FlexibleJointParams {
        motor_damping: 0.0,
        link_damping: 0.0,
        ..p
    };
    let plant = Plant::flexible_joint(p, variant, 0.0).unwrap();
    let none = Disturbance::None;
    let d = none.signal(1e-3);
    let mut stepper = Integrator::rk4(10).start(&plant, 1e-3).unwrap();
    let mut x = [0.2, 0.0, -0.1, 0.3];
    let e0 = plant.energy(&x);
    let mut worst = 0.0f64;
    for k in 0..5000 {
        stepper.advance(&plant, &mut x, k as f64 * 1e-3, 0.0, &d);
        worst = worst.max((plant.energy(&x) - e0).abs() / e0);
    }
    worst
}

#[test]
fn corrected_plant_conserves_energy_without_damping_and_input() {
    for p in [
        FlexibleJointParams::PAPER_JOINT1,
        FlexibleJointParams::PAPER_JOINT2,
    ] {
        let drift = energy_drift(PlantVariant::Corrected, p);
        assert!(drift < 1e-9, "{p:?}: relative energy drift {drift}");
    }
}

#[test]
fn printed_joint_two_equations_do_not_conserve_energy() {
    let drift = energy_drift(PlantVariant::PaperEq53, FlexibleJointParams::PAPER_JOINT2);
    assert!(
        drift > 0.05,
        "relative energy drift {drift}: the misprint should show"
    );
}

#[test]
fn free_oscillation_has_the_two_mass_frequency() {
    // Undamped joint 1 from a pure spring deflection with zero total momentum: theta - phi
    // oscillates at omega² = Ks (1/Jm + 1/Jl).
    let p = FlexibleJointParams {
        motor_damping: 0.0,
        link_damping: 0.0,
        ..FlexibleJointParams::PAPER_JOINT1
    };
    let plant = Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap();
    let omega = (p.stiffness * (1.0 / p.motor_inertia + 1.0 / p.link_inertia)).sqrt();
    let ts = 1e-4;
    let traj = trajectory_free(
        &plant,
        ts,
        40_000,
        [0.1 * p.link_inertia, 0.0, -0.1 * p.motor_inertia, 0.0],
    );
    // Upward zero crossings of the deflection, interpolated.
    let defl: Vec<f64> = traj.iter().map(|x| x[0] - x[2]).collect();
    let crossings: Vec<f64> = (1..defl.len())
        .filter(|&k| defl[k - 1] < 0.0 && defl[k] >= 0.0)
        .map(|k| (k as f64 - defl[k] / (defl[k] - defl[k - 1])) * ts)
        .collect();
    let period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let have = 2.0 * std::f64::consts::PI / period;
    assert!(
        (have - omega).abs() < 1e-6 * omega,
        "have {have} rad/s, want {omega}"
    );
}

fn trajectory_free(plant: &Plant, ts: f64, samples: usize, x0: [f64; 4]) -> Vec<[f64; 4]> {
    let none = Disturbance::None;
    let d = none.signal(ts);
    let mut stepper = Integrator::exact(1).start(plant, ts).unwrap();
    let mut x = x0;
    (0..samples)
        .map(|k| {
            stepper.advance(plant, &mut x, k as f64 * ts, 0.0, &d);
            x
        })
        .collect()
}

#[test]
fn exact_integrator_refuses_coulomb_friction() {
    let plant = Plant::flexible_joint(
        FlexibleJointParams::PAPER_JOINT1,
        PlantVariant::Corrected,
        0.05,
    )
    .unwrap();
    let e = Integrator::exact(1).start(&plant, 1e-3).unwrap_err();
    assert_eq!(e.parameter(), "integrator");
    assert!(Integrator::rk4(0).start(&plant, 1e-3).is_err());
}

#[test]
fn the_precomputed_sample_map_is_rk4_up_to_rounding() {
    use supertwist_sim::Tone;
    // Prepared for the multisine, RK4 and exact fold every stage time into one affine map per
    // sample; prepared without it, they step substep by substep. Both are the same method.
    let plant = joint(FlexibleJointParams::PAPER_JOINT2);
    let multisine = Disturbance::Multisine(vec![
        Tone {
            amplitude: 0.01,
            frequency: 0.5,
            phase: 0.3,
        },
        Tone {
            amplitude: 0.005,
            frequency: 1.7,
            phase: 0.0,
        },
    ]);
    let ts = 1e-3;
    for integrator in [Integrator::rk4(10), Integrator::exact(10)] {
        let mut fast = integrator.start_for(&plant, ts, &multisine).unwrap();
        let mut plain = integrator.start(&plant, ts).unwrap();
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        let mut d = multisine.signal(ts);
        let mut worst = 0.0f64;
        for k in 0..5000 {
            d.begin_sample(k);
            let t = k as f64 * ts;
            fast.advance(&plant, &mut a, t, torque(k) * 0.05, &d);
            plain.advance(&plant, &mut b, t, torque(k) * 0.05, &d);
            let scale = b.iter().fold(1e-3f64, |m, v| m.max(v.abs()));
            worst = worst.max(
                a.iter()
                    .zip(&b)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max)
                    / scale,
            );
        }
        assert!(worst < 1e-11, "{integrator:?}: relative difference {worst}");
    }
}
