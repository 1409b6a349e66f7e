//! Loops stepped a sample at a time (what an FMU's `doStep` drives) give the records of
//! `simulate`, bit for bit: the whole run ([`Live`]), and its plant ([`LivePlant`]) with the
//! controller and actuator stepped beside it.

use supertwist_core::{ModelController, NominalModel, Sample, Switching};
use supertwist_sim::{
    Actuator, Checked, Disturbance, FlexibleJointParams, Integrator, Law, LawState, Live,
    LivePlant, Observer, Outcome, Plant, PlantVariant, Record, Reference, SecondOrderParams,
    Sensor, Setup, Stop, VelocityModel, simulate,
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

/// Joint 1 of the paper with every part of the loop that keeps state between samples: an
/// encoder with a filtered difference, a random disturbance, a torque limit and a delay.
fn setup(samples: usize, lambda: (f64, f64)) -> (Setup, Law) {
    let p = FlexibleJointParams::PAPER_JOINT1;
    let setup = Setup {
        ts: 1e-3,
        samples,
        plant: Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap(),
        integrator: Integrator::rk4(4),
        reference: Reference::Square {
            amplitude: 20f64.to_radians(),
            frequency: 0.5,
        },
        disturbance: Disturbance::Random {
            std: 0.05,
            cutoff_hz: 5.0,
            seed: 11,
        },
        sensor: Sensor::Encoder {
            counts_per_rev: 4096,
            velocity: VelocityModel::FilteredDifference { cutoff_hz: 100.0 },
        },
        torque_limit: Some(2.0),
        delay_samples: 1,
    };
    let law = Law::Model(
        ModelController::try_new(
            10.0,
            Switching::super_twisting(lambda.0, lambda.1).unwrap(),
            p.nominal_model().unwrap(),
            1e-3,
        )
        .unwrap(),
    );
    (setup, law)
}

fn bits(r: &Record) -> Vec<u64> {
    let mut v = vec![r.t, r.reference.0, r.u, r.out.u, r.out.zeta, r.disturbance];
    v.extend(r.x);
    v.extend([r.y.theta, r.y.theta_dot, r.y.phi]);
    v.into_iter().map(f64::to_bits).collect()
}

#[test]
fn a_live_run_gives_the_records_of_simulate() {
    let (setup, law) = setup(3000, (50.0, 300.0));
    let mut log = Log::default();
    simulate(&setup, &law, &mut log).unwrap();
    let mut live = Live::start(Checked::new(setup, law).unwrap());
    let mut records = vec![*live.record()];
    loop {
        match live.step() {
            Ok(r) => records.push(*r),
            Err(stop) => {
                assert_eq!(stop, Stop::Finished);
                break;
            }
        }
    }
    assert_eq!(records.len(), log.records.len());
    for (a, b) in records.iter().zip(&log.records) {
        assert_eq!(bits(a), bits(b), "sample {}", a.k);
    }
    // A copy taken midway goes on as the original does (an FMU's saved state).
    let (setup, law) = self::setup(3000, (50.0, 300.0));
    let mut a = Live::start(Checked::new(setup, law).unwrap());
    for _ in 0..1234 {
        a.step().unwrap();
    }
    let mut b = a.clone();
    for _ in 0..500 {
        assert_eq!(bits(a.step().unwrap()), bits(b.step().unwrap()));
    }
}

#[test]
fn a_live_plant_with_the_controller_beside_it_gives_the_records_of_simulate() {
    let (setup, law) = setup(3000, (50.0, 300.0));
    let mut log = Log::default();
    simulate(&setup, &law, &mut log).unwrap();
    let mut plant = LivePlant::start(setup.clone()).unwrap();
    let mut state = law.initial_state();
    let mut actuator = Actuator::new(setup.torque_limit, setup.delay_samples);
    for (k, want) in log.records.iter().enumerate() {
        let t = k as f64 * setup.ts;
        let at = setup.reference.sample(t);
        let y = plant.measured();
        let out = law.update(
            &mut state,
            &Sample {
                r: at.r.0,
                r_dot: at.r.1,
                r_ddot: at.r.2,
                y,
            },
            t,
        );
        let u = actuator.apply(k, out.u);
        assert_eq!(plant.sample(), k);
        assert_eq!(plant.outputs().map(f64::to_bits), want.x.map(f64::to_bits));
        assert_eq!(y, want.y, "sample {k}");
        assert_eq!(u.to_bits(), want.u.to_bits(), "sample {k}");
        assert_eq!(plant.disturbance().to_bits(), want.disturbance.to_bits());
        match plant.step(u) {
            Ok(()) => {}
            Err(stop) => {
                assert_eq!(stop, Stop::Finished);
                assert_eq!(k + 1, log.records.len(), "every sample is measured");
            }
        }
    }
}

#[test]
fn a_live_run_that_diverges_stops_at_the_time_simulate_reports() {
    // An unstable plant (a negative spring) against a weak first-order law: the loop must
    // stop at 1e6.
    let (setup, _) = setup(200_000, (50.0, 300.0));
    let setup = Setup {
        plant: Plant::second_order(SecondOrderParams {
            mass: 1.0,
            damping: 0.0,
            stiffness: -400.0,
        })
        .unwrap(),
        reference: Reference::Step { amplitude: 1.0 },
        torque_limit: None,
        ..setup
    };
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
    let mut log = Log::default();
    let outcome = simulate(&setup, &law, &mut log).unwrap();
    let diverged = outcome.diverged.expect("this loop diverges");
    let mut live = Live::start(Checked::new(setup, law).unwrap());
    let mut taken = 1;
    let stop = loop {
        match live.step() {
            Ok(_) => taken += 1,
            Err(stop) => break stop,
        }
    };
    assert_eq!(stop, Stop::Diverged(diverged));
    assert_eq!(taken, outcome.samples);
    assert_eq!(live.stopped(), Some(Stop::Diverged(diverged)));
}
