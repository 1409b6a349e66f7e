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

/// Joint `j` (0-based) of the paper's robot for a coupled run: its STA, a tone disturbance
/// on joint 1 and a random one on joint 2, an encoder on both.
fn robot_joint(j: usize, samples: usize) -> Checked {
    let (setup, _) = setup(samples, (50.0, 300.0));
    let p = [
        FlexibleJointParams::PAPER_JOINT1,
        FlexibleJointParams::PAPER_JOINT2,
    ][j];
    let setup = Setup {
        plant: Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap(),
        disturbance: if j == 0 {
            Disturbance::Multisine(vec![supertwist_sim::Tone {
                amplitude: 0.3,
                frequency: 1.5,
                phase: 0.2,
            }])
        } else {
            setup.disturbance
        },
        ..setup
    };
    let law = Law::Model(
        ModelController::try_new(
            10.0,
            Switching::super_twisting(50.0, 300.0).unwrap(),
            p.nominal_model().unwrap(),
            1e-3,
        )
        .unwrap(),
    );
    Checked::new(setup, law).unwrap()
}

fn coupled_logs<P: supertwist_sim::Dynamics>(run: &supertwist_sim::Coupled<P>) -> Vec<Log> {
    let mut logs: Vec<Log> = run.joints().iter().map(|_| Log::default()).collect();
    let mut observers: Vec<&mut dyn Observer> =
        logs.iter_mut().map(|l| l as &mut dyn Observer).collect();
    run.simulate(&mut observers);
    logs
}

#[test]
fn a_live_coupled_run_and_its_live_plant_give_the_records_of_the_coupled_simulation() {
    use supertwist_sim::{Coupled, LiveCoupled, LiveCoupledPlant, TwoLink, TwoLinkParams};
    let robot = TwoLink::new(TwoLinkParams::paper(0.0188, 1.0)).unwrap();
    for integrator in [Integrator::rk4(4), Integrator::dopri5(1e-9, 1e-11)] {
        let run = Coupled::new(
            robot,
            integrator,
            vec![robot_joint(0, 1500), robot_joint(1, 1500)],
        )
        .unwrap();
        let logs = coupled_logs(&run);
        let mut live = LiveCoupled::start(run.clone());
        let mut plant = LiveCoupledPlant::start(run.clone()).unwrap();
        let mut states: Vec<LawState> = run
            .joints()
            .iter()
            .map(|c| c.law().initial_state())
            .collect();
        let mut actuators: Vec<Actuator> = run
            .joints()
            .iter()
            .map(|c| Actuator::new(c.setup().torque_limit, c.setup().delay_samples))
            .collect();
        for k in 0..1500 {
            let mut u = [0.0; 2];
            for j in 0..2 {
                let want = &logs[j].records[k];
                assert_eq!(bits(&live.records()[j]), bits(want), "joint {j} sample {k}");
                let c = &run.joints()[j];
                let t = k as f64 * 1e-3;
                let at = c.setup().reference.sample(t);
                let y = plant.measured(j);
                assert_eq!(y, want.y);
                assert_eq!(plant.outputs(j).map(f64::to_bits), want.x.map(f64::to_bits));
                let out = c.law().update(
                    &mut states[j],
                    &Sample {
                        r: at.r.0,
                        r_dot: at.r.1,
                        r_ddot: at.r.2,
                        y,
                    },
                    t,
                );
                u[j] = actuators[j].apply(k, out.u);
                assert_eq!(u[j].to_bits(), want.u.to_bits());
                assert_eq!(plant.disturbance(j).to_bits(), want.disturbance.to_bits());
            }
            let stepped = live.step().map(|_| ());
            assert_eq!(stepped, plant.step(&u));
            if k + 1 < 1500 {
                stepped.unwrap();
            } else {
                assert_eq!(stepped, Err(Stop::Finished));
            }
        }
    }
}
