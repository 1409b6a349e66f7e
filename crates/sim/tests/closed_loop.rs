//! The sampled-data loop: order of operations, actuator models, divergence, and the accuracy
//! sliding-mode theory predicts for sampled super-twisting and first-order SMC.

use supertwist_core::{ModelController, NominalModel, Switching};
use supertwist_sim::{
    Disturbance, FlexibleJointParams, Integrator, Law, LawState, Observer, Outcome, Plant,
    PlantVariant, Record, Reference, SecondOrderParams, Sensor, Setup, Tone, simulate,
};

#[derive(Default)]
struct Log {
    records: Vec<Record>,
    finished: Option<Outcome>,
}

impl Observer for Log {
    fn observe_sample(&mut self, r: &Record, _s: &LawState) {
        self.records.push(*r);
    }
    fn observe_final(&mut self, o: &Outcome, _s: &LawState) {
        self.finished = Some(*o);
    }
}

fn joint1_setup(samples: usize) -> Setup {
    Setup {
        ts: 1e-3,
        samples,
        plant: Plant::flexible_joint(
            FlexibleJointParams::PAPER_JOINT1,
            PlantVariant::Corrected,
            0.0,
        )
        .unwrap(),
        integrator: Integrator::rk4(10),
        reference: Reference::Square {
            amplitude: 20f64.to_radians(),
            frequency: 0.1,
        },
        disturbance: Disturbance::None,
        sensor: Sensor::Ideal,
        torque_limit: None,
        delay_samples: 0,
    }
}

fn sta_joint1() -> Law {
    let model = FlexibleJointParams::PAPER_JOINT1.nominal_model().unwrap();
    Law::Model(
        ModelController::try_new(
            10.0,
            Switching::super_twisting(50.0, 300.0).unwrap(),
            model,
            1e-3,
        )
        .unwrap(),
    )
}

fn run(setup: &Setup, law: &Law) -> Log {
    let mut log = Log::default();
    simulate(setup, law, &mut log).unwrap();
    log
}

#[test]
fn first_sample_uses_the_state_before_any_update() {
    let log = run(&joint1_setup(3), &sta_joint1());
    let r0 = &log.records[0];
    // Plant at rest, r = 20°: e = r, e_dot = 0, zeta = k r, v_0 = 0, f_n = 0.
    let r = 20f64.to_radians();
    let want = 0.0637 * 50.0 * (10.0 * r).sqrt();
    assert!((r0.u - want).abs() < 1e-12, "have {} want {want}", r0.u);
    // Second sample adds v_1 = Ts lambda2 sign(zeta_0) = 0.3 (times Jm), on top of the
    // continuous part at the new state.
    assert_eq!(log.records.len(), 3);
    assert_eq!(log.finished.unwrap().samples, 3);
    assert!(log.records[1].x[1] > 0.0, "the plant moved under u_0");
}

#[test]
fn torque_limit_and_delay_act_on_the_applied_torque() {
    let mut setup = joint1_setup(2000);
    setup.torque_limit = Some(2.0);
    setup.delay_samples = 3;
    let log = run(&setup, &sta_joint1());
    for (k, r) in log.records.iter().enumerate() {
        assert!(r.u.abs() <= 2.0);
        let want = if k < 3 {
            0.0
        } else {
            log.records[k - 3].out.u.clamp(-2.0, 2.0)
        };
        assert_eq!(r.u, want, "sample {k}");
    }
    assert!(
        log.records.iter().any(|r| r.out.u.abs() > 2.0),
        "the limit was exercised"
    );
}

#[test]
fn coulomb_friction_holds_the_motor_against_a_small_torque() {
    let mut setup = joint1_setup(1000);
    setup.plant = Plant::flexible_joint(
        FlexibleJointParams::PAPER_JOINT1,
        PlantVariant::Corrected,
        0.5,
    )
    .unwrap();
    // A model-free SMC with K = 0 and a negligible slope on a zero reference commands no
    // torque; a constant disturbance torque below the friction level pushes the motor.
    setup.reference = Reference::Step { amplitude: 0.0 };
    setup.disturbance = Disturbance::Multisine(vec![Tone {
        amplitude: 0.3,
        frequency: 0.0,
        phase: std::f64::consts::FRAC_PI_2,
    }]);
    let model = FlexibleJointParams::PAPER_JOINT1.nominal_model().unwrap();
    let idle = Law::Model(
        ModelController::try_new(1e-9, Switching::first_order(0.0).unwrap(), model, 1e-3)
            .unwrap()
            .model_free(),
    );
    let log = run(&setup, &idle);
    let last = log.records.last().unwrap();
    // 0.3 N·m against 0.5 N·m of Coulomb friction: the motor creeps at most at the tanh
    // band's speed, far slower than without friction.
    assert!(last.x[1].abs() < 1e-3, "theta_dot {}", last.x[1]);
    setup.plant = Plant::flexible_joint(
        FlexibleJointParams::PAPER_JOINT1,
        PlantVariant::Corrected,
        0.0,
    )
    .unwrap();
    let free = run(&setup, &idle);
    assert!(free.records.last().unwrap().x[0].abs() > 20.0 * last.x[0].abs());
}

#[test]
fn a_blowing_up_loop_stops_and_reports_its_time() {
    // Positive feedback through a negative "mass" model: the loop must stop at 1e6.
    let mut setup = joint1_setup(200_000);
    setup.reference = Reference::Step { amplitude: 1.0 };
    setup.plant = Plant::second_order(SecondOrderParams {
        mass: 1.0,
        damping: 0.0,
        stiffness: -400.0,
    })
    .unwrap();
    let law = Law::Model(
        ModelController::try_new(
            1.0,
            Switching::first_order(1.0).unwrap(),
            NominalModel::double_integrator(1.0).unwrap(),
            1e-3,
        )
        .unwrap()
        .model_free(),
    );
    let log = run(&setup, &law);
    let o = log.finished.unwrap();
    let t = o.diverged.expect("diverges");
    assert!(t > 0.0 && t < 200.0);
    assert_eq!(o.samples, log.records.len());
    assert!((t - o.samples as f64 * 1e-3).abs() < 1e-9);
}

/// Steady-state `sup |zeta|` of a model-based law on a double integrator with a `sin t`
/// disturbance (Levant 1993/2007): O(Ts²) for super-twisting, O(Ts) for first-order SMC.
fn sliding_sup(switching: Switching, ts: f64) -> f64 {
    let setup = Setup {
        ts,
        samples: (4.0 / ts).round() as usize,
        plant: Plant::second_order(SecondOrderParams {
            mass: 1.0,
            damping: 0.0,
            stiffness: 0.0,
        })
        .unwrap(),
        integrator: Integrator::rk4(20),
        reference: Reference::Step { amplitude: 0.1 },
        disturbance: Disturbance::Multisine(vec![Tone {
            amplitude: 1.0,
            frequency: 1.0 / (2.0 * std::f64::consts::PI),
            phase: 0.0,
        }]),
        sensor: Sensor::Ideal,
        torque_limit: None,
        delay_samples: 0,
    };
    let law = Law::Model(
        ModelController::try_new(
            5.0,
            switching,
            NominalModel::double_integrator(1.0).unwrap(),
            ts,
        )
        .unwrap(),
    );
    let log = run(&setup, &law);
    log.records
        .iter()
        .filter(|r| r.t >= 2.0)
        .map(|r| r.zeta_true(5.0).abs())
        .fold(0.0, f64::max)
}

fn slope(ts: &[f64], ys: &[f64]) -> f64 {
    let n = ts.len() as f64;
    let xs: Vec<f64> = ts.iter().map(|t| t.ln()).collect();
    let ls: Vec<f64> = ys.iter().map(|y| y.ln()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ls.iter().sum::<f64>() / n);
    xs.iter()
        .zip(&ls)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>()
}

#[test]
fn sampled_super_twisting_slides_to_order_ts_squared_and_smc_to_order_ts() {
    let ts = [2e-3, 1e-3, 5e-4, 2.5e-4];
    let sta: Vec<f64> = ts
        .iter()
        .map(|&t| sliding_sup(Switching::super_twisting(3.0, 4.0).unwrap(), t))
        .collect();
    let smc: Vec<f64> = ts
        .iter()
        .map(|&t| sliding_sup(Switching::first_order(2.0).unwrap(), t))
        .collect();
    let (p_sta, p_smc) = (slope(&ts, &sta), slope(&ts, &smc));
    assert!((1.7..=2.3).contains(&p_sta), "STA slope {p_sta}: {sta:?}");
    assert!((0.8..=1.2).contains(&p_smc), "SMC slope {p_smc}: {smc:?}");
}

/// A checked run is one `simulate` accepts: `Checked::new` refuses what `simulate` would, and
/// a replaced disturbance is checked against the setup's length; the run it gives is
/// `simulate`'s, sample for sample.
#[test]
fn a_checked_run_is_refused_where_simulate_would_be_and_runs_as_simulate_does() {
    use supertwist_sim::{Checked, Disturbance};
    let empty = Setup {
        samples: 0,
        ..joint1_setup(100)
    };
    assert!(Checked::new(empty, sta_joint1()).is_err());
    let mut checked = Checked::new(joint1_setup(100), sta_joint1()).unwrap();
    let short = Disturbance::Recorded(vec![0.0; 99].into());
    assert!(checked.replace_disturbance(short).is_err());
    checked
        .replace_disturbance(Disturbance::Recorded(vec![0.01; 100].into()))
        .unwrap();
    let (setup, law) = checked.clone().into_parts();
    let direct = run(&setup, &law);
    let mut log = Log::default();
    let outcome = checked.simulate(&mut log);
    assert_eq!(outcome.samples, 100);
    assert_eq!(log.records, direct.records);
    assert!(log.records.iter().any(|r| r.u != 0.0));
}
