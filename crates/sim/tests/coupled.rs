//! Coupled runs: one plant, a controller per joint. Without coupling the robot is the two
//! joints of the decoupled model; a state-space plant with a joint's matrices is that joint;
//! the integrators agree; what cannot run is refused by name.

use supertwist_core::{AdaptiveLaws, ModelController, Network, RbfController, Switching};
use supertwist_sim::{
    Checked, Coupled, Disturbance, Dynamics, FlexibleJointParams, Integrator, JointOutputs, Law,
    LawState, Observer, Outcome, Plant, PlantVariant, Record, Reference, Sensor, Setup, Signal,
    StateSpace, Tone, TwoLink, TwoLinkParams, VelocityModel,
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

const PAPER: [FlexibleJointParams; 2] = [
    FlexibleJointParams::PAPER_JOINT1,
    FlexibleJointParams::PAPER_JOINT2,
];

/// The paper's STA on joint `j` (0-based) tracking the ±20° square wave for `samples` at 1 ms,
/// with a disturbance.
fn joint(j: usize, samples: usize, disturbance: Disturbance) -> Checked {
    let p = PAPER[j];
    let setup = Setup {
        ts: 1e-3,
        samples,
        plant: Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap(),
        integrator: Integrator::rk4(10),
        reference: Reference::Square {
            amplitude: 20f64.to_radians(),
            frequency: 0.25,
        },
        disturbance,
        sensor: Sensor::Ideal,
        torque_limit: None,
        delay_samples: 0,
    };
    let gains = [(50.0, 300.0), (40.0, 200.0)][j];
    let law = Law::Model(
        ModelController::try_new(
            10.0,
            Switching::super_twisting(gains.0, gains.1).unwrap(),
            p.nominal_model().unwrap(),
            1e-3,
        )
        .unwrap(),
    );
    Checked::new(setup, law).unwrap()
}

fn tones() -> Disturbance {
    Disturbance::Multisine(vec![Tone {
        amplitude: 0.3,
        frequency: 1.5,
        phase: 0.2,
    }])
}

fn run_coupled<P: Dynamics>(run: &Coupled<P>) -> Vec<Log> {
    let mut logs: Vec<Log> = run.joints().iter().map(|_| Log::default()).collect();
    let mut observers: Vec<&mut dyn Observer> =
        logs.iter_mut().map(|l| l as &mut dyn Observer).collect();
    run.simulate(&mut observers);
    logs
}

fn alone(c: &Checked) -> Log {
    let mut log = Log::default();
    c.simulate(&mut log);
    log
}

/// The largest difference in the motor angle between two logs of one length.
fn largest_gap(a: &Log, b: &Log) -> f64 {
    assert_eq!(a.records.len(), b.records.len());
    a.records
        .iter()
        .zip(&b.records)
        .map(|(x, y)| (x.x[0] - y.x[0]).abs().max((x.u - y.u).abs() * 1e-3))
        .fold(0.0, f64::max)
}

#[test]
fn the_robot_without_coupling_is_the_two_joints_of_the_decoupled_model() {
    let joints = vec![joint(0, 4000, tones()), joint(1, 4000, Disturbance::None)];
    let robot = TwoLink::new(TwoLinkParams::paper(0.0188, 0.0)).unwrap();
    let logs = run_coupled(&Coupled::new(robot, Integrator::rk4(10), joints.clone()).unwrap());
    for (j, log) in logs.iter().enumerate() {
        let gap = largest_gap(log, &alone(&joints[j]));
        assert!(gap < 1e-9, "joint {}: {gap:e}", j + 1);
        assert_eq!(log.finished.unwrap().diverged, None);
    }
    // With the coupling, the joints feel each other: the same runs differ by far more.
    let robot = TwoLink::new(TwoLinkParams::paper(0.0188, 1.0)).unwrap();
    let logs = run_coupled(&Coupled::new(robot, Integrator::rk4(10), joints.clone()).unwrap());
    let gap = largest_gap(&logs[0], &alone(&joints[0]));
    assert!(gap > 1e-4, "the coupling moved joint 1 by {gap:e} only");
}

/// `(A, B)` of a flexible joint as [`Plant::flexible_joint`] builds it.
fn joint_matrices(p: FlexibleJointParams) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let plant = Plant::flexible_joint(p, PlantVariant::Corrected, 0.0).unwrap();
    let (a, b) = plant.linear().unwrap();
    (
        a.iter().map(|r| r.to_vec()).collect(),
        b.iter().map(|&x| vec![x]).collect(),
    )
}

const JOINT: JointOutputs = JointOutputs {
    motor_angle: 0,
    motor_rate: 1,
    link_angle: 2,
    link_rate: 3,
};

#[test]
fn a_state_space_plant_of_a_joints_matrices_runs_as_that_joint() {
    let (a, b) = joint_matrices(PAPER[0]);
    for (integrator, disturbance) in [
        (Integrator::rk4(10), Disturbance::None),
        (Integrator::rk4(10), tones()),
        (Integrator::exact(1), Disturbance::None),
        (Integrator::exact(4), tones()),
        (Integrator::dopri5(1e-10, 1e-13), tones()),
    ] {
        let mut run = joint(0, 3000, disturbance);
        let (mut setup, law) = run.into_parts();
        setup.integrator = integrator;
        run = Checked::new(setup, law).unwrap();
        let plant = StateSpace::new(&a, &b, vec![JOINT]).unwrap();
        let logs = run_coupled(&Coupled::new(plant, integrator, vec![run.clone()]).unwrap());
        let gap = largest_gap(&logs[0], &alone(&run));
        assert!(gap < 1e-10, "{integrator:?}: {gap:e}");
    }
}

#[test]
fn the_integrators_agree_on_the_coupled_robot() {
    let robot = TwoLink::new(TwoLinkParams::paper(0.03, 1.0)).unwrap();
    let joints = || vec![joint(0, 2000, tones()), joint(1, 2000, tones())];
    let fine = run_coupled(&Coupled::new(robot, Integrator::rk4(10), joints()).unwrap());
    let adaptive =
        run_coupled(&Coupled::new(robot, Integrator::dopri5(1e-11, 1e-13), joints()).unwrap());
    for j in 0..2 {
        let gap = largest_gap(&fine[j], &adaptive[j]);
        assert!(gap < 1e-8, "joint {}: {gap:e}", j + 1);
    }
}

#[test]
fn a_joint_left_unwatched_changes_nothing() {
    let robot = TwoLink::new(TwoLinkParams::paper(0.0188, 1.0)).unwrap();
    let run = Coupled::new(
        robot,
        Integrator::rk4(10),
        vec![joint(0, 1500, tones()), joint(1, 1500, Disturbance::None)],
    )
    .unwrap();
    let both = run_coupled(&run);
    let mut log = Log::default();
    let mut unwatched = ();
    run.simulate(&mut [&mut unwatched, &mut log]);
    assert_eq!(log.records, both[1].records);
}

#[test]
fn what_a_coupled_run_cannot_do_is_refused_by_name() {
    let robot = TwoLink::new(TwoLinkParams::paper(0.0188, 1.0)).unwrap();
    let one = Coupled::new(
        robot,
        Integrator::rk4(10),
        vec![joint(0, 10, Disturbance::None)],
    );
    assert_eq!(one.unwrap_err().parameter(), "joints");
    let exact = Coupled::new(
        robot,
        Integrator::exact(1),
        vec![
            joint(0, 10, Disturbance::None),
            joint(1, 10, Disturbance::None),
        ],
    );
    assert_eq!(exact.unwrap_err().parameter(), "integrator");
    let lengths = Coupled::new(
        robot,
        Integrator::rk4(10),
        vec![
            joint(0, 10, Disturbance::None),
            joint(1, 11, Disturbance::None),
        ],
    );
    assert_eq!(lengths.unwrap_err().parameter(), "ts");
}

#[test]
fn a_coupled_run_that_diverges_ends_for_every_joint_at_one_time() {
    // A negative-stiffness chain: unstable whatever the controllers do with 1 mN m.
    let a = vec![
        vec![0.0, 1.0, 0.0, 0.0],
        vec![50.0, 0.0, 0.0, 0.0],
        vec![0.0, 0.0, 0.0, 1.0],
        vec![0.0, 0.0, 50.0, 0.0],
    ];
    let b = vec![
        vec![0.0, 0.0],
        vec![1.0, 0.0],
        vec![0.0, 0.0],
        vec![0.0, 1.0],
    ];
    let rigid = |o: usize| JointOutputs {
        motor_angle: o,
        motor_rate: o + 1,
        link_angle: o,
        link_rate: o + 1,
    };
    let plant = StateSpace::new(&a, &b, vec![rigid(0), rigid(2)]).unwrap();
    let mut joints = vec![
        joint(0, 20_000, Disturbance::None),
        joint(1, 20_000, Disturbance::None),
    ];
    for j in &mut joints {
        let (mut setup, law) = j.clone().into_parts();
        setup.torque_limit = Some(1e-3);
        *j = Checked::new(setup, law).unwrap();
    }
    let logs = run_coupled(&Coupled::new(plant, Integrator::rk4(4), joints).unwrap());
    let ends: Vec<Outcome> = logs.iter().map(|l| l.finished.unwrap()).collect();
    assert_eq!(ends[0], ends[1]);
    let t = ends[0].diverged.expect("diverged");
    assert!(t > 0.0 && t < 20.0, "{t}");
    assert!(
        logs[0]
            .records
            .iter()
            .all(|r| r.x.iter().all(|v| v.is_finite()))
    );
}

/// An RBF law (super-twisting or first-order switching) on joint `j`'s nominal model.
fn rbf_law(j: usize, super_twisting: bool) -> Law {
    let p = PAPER[j];
    let switching = if super_twisting {
        Switching::super_twisting(1.0, 110.0).unwrap()
    } else {
        Switching::first_order(15.0).unwrap()
    };
    Law::Rbf(
        RbfController::try_new(
            10.0,
            switching,
            p.nominal_model().unwrap(),
            AdaptiveLaws::paper(0.01, 0.001, 0.001),
            Network::try_grid(vec![0.05; 9], 5.0, 0.4).unwrap(),
            1e-3,
        )
        .unwrap(),
    )
}

/// Every record of a log, as exact text (the same bits give the same text, NaN included).
fn exact(log: &Log) -> Vec<String> {
    log.records.iter().map(|r| format!("{r:?}")).collect()
}

/// Runs `runs` side by side and each alone; each joint of each run gives the same records,
/// bit for bit, and the same end.
fn lanes_equal_alone<P: Dynamics + PartialEq>(runs: &[Coupled<P>]) {
    let mut logs: Vec<Vec<Log>> = runs
        .iter()
        .map(|r| r.joints().iter().map(|_| Log::default()).collect())
        .collect();
    let mut observers: Vec<Vec<&mut dyn Observer>> = logs
        .iter_mut()
        .map(|l| l.iter_mut().map(|l| l as &mut dyn Observer).collect())
        .collect();
    let mut lanes: Vec<&mut [&mut dyn Observer]> =
        observers.iter_mut().map(|o| o.as_mut_slice()).collect();
    let refs: Vec<&Coupled<P>> = runs.iter().collect();
    let outcomes = Coupled::simulate_lanes(&refs, &mut lanes).expect("the runs share lanes");
    for (i, run) in runs.iter().enumerate() {
        let alone = run_coupled(run);
        for (j, (side, alone)) in logs[i].iter().zip(&alone).enumerate() {
            assert_eq!(side.finished, alone.finished, "run {i}, joint {j}");
            assert_eq!(side.finished, Some(outcomes[i]), "run {i}, joint {j}");
            assert!(!alone.records.is_empty());
            let (side, alone) = (exact(side), exact(alone));
            let first = side.iter().zip(&alone).position(|(a, b)| a != b);
            assert_eq!(side.len(), alone.len(), "run {i}, joint {j}");
            assert!(
                first.is_none(),
                "run {i}, joint {j}: sample {first:?} differs"
            );
        }
    }
}

#[test]
fn coupled_runs_side_by_side_give_each_run_its_numbers_alone() {
    // The paper's three controllers on the robot, as `paper-coupled` runs them, one a lane;
    // the third with a torque limit and a delay of its own and a random disturbance.
    let robot = TwoLink::new(TwoLinkParams::paper(0.01875, 1.0)).unwrap();
    let with = |j: usize, law: Option<Law>, limit: Option<f64>, delay: usize| {
        let (mut setup, sta) = joint(j, 3000, tones()).into_parts();
        setup.torque_limit = limit;
        setup.delay_samples = delay;
        setup.sensor = Sensor::Encoder {
            counts_per_rev: 4096,
            velocity: VelocityModel::FilteredDifference { cutoff_hz: 50.0 },
        };
        Checked::new(setup, law.unwrap_or(sta)).unwrap()
    };
    let runs: Vec<Coupled<TwoLink>> = [
        (None, None, 0),
        (Some(false), None, 0),
        (Some(true), Some(2.0), 2),
    ]
    .into_iter()
    .map(|(rbf, limit, delay)| {
        let joints = (0..2)
            .map(|j| with(j, rbf.map(|st| rbf_law(j, st)), limit, delay))
            .collect();
        Coupled::new(robot, Integrator::rk4(10), joints).unwrap()
    })
    .collect();
    lanes_equal_alone(&runs);
    // Four, the most a batch holds.
    let four: Vec<_> = runs.iter().chain(&runs[..1]).cloned().collect();
    lanes_equal_alone(&four);
}

#[test]
fn a_lane_that_diverges_leaves_the_others_running() {
    // On the robot: the paper's STA in one lane; in two others, joint 1 driven open-loop by
    // a torque step large enough to spin its motor past the divergence limit, switched on at
    // two times. Side by side, each run ends as it does alone.
    let robot = TwoLink::new(TwoLinkParams::paper(0.01875, 1.0)).unwrap();
    let driven = |start: Option<f64>| {
        let joints = (0..2)
            .map(|j| {
                let c = joint(j, 3000, tones());
                match (j, start) {
                    (0, Some(start)) => {
                        let (setup, _) = c.into_parts();
                        let signal = Signal::Step {
                            amplitude: 1e8,
                            offset: 0.0,
                            start,
                        };
                        Checked::new(
                            setup,
                            Law::OpenLoop {
                                signal,
                                slope: 10.0,
                            },
                        )
                        .unwrap()
                    }
                    _ => c,
                }
            })
            .collect();
        Coupled::new(robot, Integrator::rk4(10), joints).unwrap()
    };
    let runs = vec![driven(Some(0.5)), driven(None), driven(Some(1.2))];
    let ends: Vec<Outcome> = runs
        .iter()
        .map(|r| run_coupled(r)[0].finished.unwrap())
        .collect();
    let (first, last) = (ends[0].diverged.unwrap(), ends[2].diverged.unwrap());
    assert!(0.5 < first && first < last && last < 3.0, "{ends:?}");
    assert_eq!(ends[1].diverged, None, "{:?}", ends[1]);
    lanes_equal_alone(&runs);
}

#[test]
fn runs_that_cannot_share_lanes_are_told_apart() {
    let robot = |a3: f64| TwoLink::new(TwoLinkParams::paper(a3, 1.0)).unwrap();
    let run = |a3: f64, integrator: Integrator, disturbance: Disturbance| {
        let joints = (0..2).map(|j| joint(j, 100, disturbance.clone())).collect();
        Coupled::new(robot(a3), integrator, joints).unwrap()
    };
    let base = run(0.01875, Integrator::rk4(10), tones());
    assert!(base.share_lanes(&run(0.01875, Integrator::rk4(10), tones())));
    // Another plant, integrator or set of tones: not in one batch.
    assert!(!base.share_lanes(&run(0.01, Integrator::rk4(10), tones())));
    assert!(!base.share_lanes(&run(0.01875, Integrator::rk4(5), tones())));
    let dopri = Integrator::dopri5(1e-8, 1e-10);
    assert!(!run(0.01875, dopri, tones()).share_lanes(&run(0.01875, dopri, tones())));
    let other = Disturbance::Multisine(vec![Tone {
        amplitude: 0.3,
        frequency: 2.5,
        phase: 0.2,
    }]);
    assert!(!base.share_lanes(&run(0.01875, Integrator::rk4(10), other)));
    let runs = [&base, &run(0.01, Integrator::rk4(10), tones())];
    let mut a: Vec<()> = vec![(); 2];
    let mut b: Vec<()> = vec![(); 2];
    let mut oa: Vec<&mut dyn Observer> = a.iter_mut().map(|u| u as &mut dyn Observer).collect();
    let mut ob: Vec<&mut dyn Observer> = b.iter_mut().map(|u| u as &mut dyn Observer).collect();
    assert!(Coupled::simulate_lanes(&runs, &mut [&mut oa[..], &mut ob[..]]).is_none());
}
