use super::xml::{Fmi, model_description};
use super::*;
use crate::run::run_job;
use crate::scenario::source::Source;

fn scenario(name: &str, sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Source::builtin(name, &sets).unwrap().spec
}

fn spec(kind: FmuKind, joint: usize, controller: usize, s: &Scenario) -> FmuSpec {
    FmuSpec {
        kind,
        joint,
        controller,
        scenario: s.clone(),
    }
}

fn vr(i: &Instance, name: &str) -> u32 {
    i.description()
        .variables
        .iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
        .vr
}

fn rows_of(s: &Scenario, joint: usize, controller: usize) -> Vec<Row> {
    let jobs = crate::build(s, "test", 0, &[]).unwrap();
    let job = jobs
        .iter()
        .filter(|j| j.joint == joint)
        .nth(controller - 1)
        .unwrap();
    run_job(job, true).trajectory.unwrap()
}

const SHORT: [&str; 1] = ["duration=2.5"];

#[test]
fn the_closed_loop_gives_the_rows_of_the_run() {
    let s = scenario("nominal", &SHORT);
    for c in [1, 3] {
        let want = rows_of(&s, 2, c);
        let mut i = Instance::new(spec(FmuKind::ClosedLoop, 2, c, &s)).unwrap();
        i.exit_initialization().unwrap();
        let outputs: Vec<u32> = i
            .description()
            .variables
            .iter()
            .filter(|v| v.causality == Causality::Output)
            .map(|v| v.vr)
            .collect();
        assert_eq!(outputs.len(), 14);
        for (k, row) in want.iter().enumerate() {
            if k > 0 {
                i.do_step(i.time(), 1e-3).unwrap();
            }
            assert_eq!(i.time(), row.t);
            let got: Vec<f64> = outputs.iter().map(|vr| i.get(*vr).unwrap()).collect();
            let want: Vec<u64> = row.values()[1..].iter().map(|x| x.to_bits()).collect();
            assert_eq!(
                got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                want,
                "sample {k}"
            );
        }
        let end = i.do_step(i.time(), 1e-3).unwrap_err();
        assert!(end.contains("duration ends at t = 2.499"), "{end}");
    }
}

#[test]
fn controller_and_plant_connected_give_the_rows_of_the_run() {
    // Encoder and a delay as well: the sensor lives in the plant FMU, the actuator in the
    // controller FMU.
    let s = scenario("encoder-levant", &SHORT);
    let want = rows_of(&s, 1, 1);
    let mut c = Instance::new(spec(FmuKind::Controller, 1, 1, &s)).unwrap();
    let mut p = Instance::new(spec(FmuKind::Plant, 1, 1, &s)).unwrap();
    c.exit_initialization().unwrap();
    p.exit_initialization().unwrap();
    let wire = [
        ("theta_measured", "theta"),
        ("theta_dot_measured", "theta_dot"),
        ("phi_measured", "phi"),
    ];
    // The run's CSV holds r only: its derivatives from the reference itself.
    let jobs = crate::build(&s, "test", 0, &[]).unwrap();
    let reference = &jobs[0].setup().reference;
    for (k, row) in want.iter().enumerate() {
        c.set(vr(&c, "r"), row.reference).unwrap();
        let at = reference.sample(row.t);
        c.set(vr(&c, "r_dot"), at.r.1).unwrap();
        c.set(vr(&c, "r_ddot"), at.r.2).unwrap();
        for (from, to) in wire {
            let y = p.get(vr(&p, from)).unwrap();
            c.set(vr(&c, to), y).unwrap();
        }
        let u = c.get(vr(&c, "u")).unwrap();
        p.set(vr(&p, "u"), u).unwrap();
        assert_eq!(u.to_bits(), row.u.to_bits(), "sample {k}");
        assert_eq!(
            p.get(vr(&p, "theta")).unwrap().to_bits(),
            row.theta.to_bits()
        );
        assert_eq!(c.get(vr(&c, "zeta")).unwrap().to_bits(), row.zeta.to_bits());
        if k + 1 < want.len() {
            c.do_step(row.t, 1e-3).unwrap();
            p.do_step(row.t, 1e-3).unwrap();
        }
    }
}

/// Under a master that exchanges values only after each step, a controller without direct
/// feedthrough connected to its plant is the run with one more sample of actuator delay, bit
/// for bit: the plant applies over `[t_k+1, t_k+2)` what the controller computed at `t_k`.
#[test]
fn a_delayed_controller_after_each_step_is_the_run_with_one_more_sample_of_delay() {
    let s = scenario("encoder-levant", &SHORT);
    let mut later = s.clone();
    later.joints[0].delay_samples += 1;
    let want = rows_of(&later, 1, 1);
    let mut c = Instance::new(spec(FmuKind::DelayedController, 1, 1, &s)).unwrap();
    let mut p = Instance::new(spec(FmuKind::Plant, 1, 1, &s)).unwrap();
    c.exit_initialization().unwrap();
    p.exit_initialization().unwrap();
    let jobs = crate::build(&s, "test", 0, &[]).unwrap();
    let reference = jobs[0].setup().reference;
    let wire = [
        ("theta_measured", "theta"),
        ("theta_dot_measured", "theta_dot"),
        ("phi_measured", "phi"),
    ];
    // The master's exchange: every input from the outputs as they are after the last step.
    let exchange = |c: &mut Instance, p: &mut Instance, t: f64| {
        let at = reference.sample(t);
        c.set(vr(c, "r"), at.r.0).unwrap();
        c.set(vr(c, "r_dot"), at.r.1).unwrap();
        c.set(vr(c, "r_ddot"), at.r.2).unwrap();
        for (from, to) in wire {
            let y = p.get(vr(p, from)).unwrap();
            c.set(vr(c, to), y).unwrap();
        }
        let u = c.get(vr(c, "u")).unwrap();
        p.set(vr(p, "u"), u).unwrap();
        u
    };
    let mut u = exchange(&mut c, &mut p, 0.0);
    for (k, row) in want.iter().enumerate() {
        assert_eq!(u.to_bits(), row.u.to_bits(), "sample {k}");
        assert_eq!(
            p.get(vr(&p, "theta")).unwrap().to_bits(),
            row.theta.to_bits(),
            "sample {k}"
        );
        if k + 1 < want.len() {
            c.do_step(row.t, 1e-3).unwrap();
            p.do_step(row.t, 1e-3).unwrap();
            u = exchange(&mut c, &mut p, want[k + 1].t);
        }
    }
    // Its outputs depend on no input, and it says so.
    let xml = model_description(c.description(), &c.spec().token(), "m", Fmi::V3);
    let outputs: Vec<&str> = xml.lines().filter(|l| l.contains("<Output ")).collect();
    assert_eq!(outputs.len(), 7);
    let none = "dependencies=\"\"";
    assert!(outputs.iter().all(|l| l.contains(none)), "{xml}");
}

#[test]
fn bad_values_are_refused_by_name_and_change_nothing() {
    let s = scenario("nominal", &SHORT);
    let mut c = Instance::new(spec(FmuKind::Controller, 1, 1, &s)).unwrap();
    let l2 = vr(&c, "lambda2");
    let e = c.set(l2, -1.0).unwrap_err();
    assert!(e.starts_with("lambda2 = -1: "), "{e}");
    assert!(e.contains("lambda2"), "{e}");
    assert_eq!(c.get(l2).unwrap(), 300.0);
    let e = c.set(vr(&c, "theta"), f64::NAN).unwrap_err();
    assert_eq!(e, "theta: must be a finite number, got NaN");
    assert!(c.set(vr(&c, "u"), 1.0).is_err(), "an output");
    assert!(c.set(999, 1.0).unwrap_err().contains("no variable"));
    // A step of the wrong length, or from the wrong time.
    c.exit_initialization().unwrap();
    assert!(c.do_step(0.0, 2e-3).unwrap_err().contains("one sample"));
    assert!(
        c.do_step(0.5, 1e-3)
            .unwrap_err()
            .contains("the model is at t = 0")
    );
    // Tunable during the run; the RBF's initial width is fixed.
    c.set(l2, 250.0).unwrap();
    assert_eq!(c.get(l2).unwrap(), 250.0);
    let mut rbf = Instance::new(spec(FmuKind::Controller, 1, 3, &s)).unwrap();
    rbf.exit_initialization().unwrap();
    assert!(
        rbf.set(vr(&rbf, "width"), 2.0)
            .unwrap_err()
            .contains("fixed parameter")
    );
    rbf.set(vr(&rbf, "eta_w"), 0.02).unwrap();
}

#[test]
fn a_parameter_set_before_initialization_runs_as_the_scenario_with_it() {
    let s = scenario("nominal", &SHORT);
    let changed = scenario(
        "nominal",
        &["duration=2.5", "joints[0].controllers[0].lambda1=40"],
    );
    let want = rows_of(&changed, 1, 1);
    let mut i = Instance::new(spec(FmuKind::ClosedLoop, 1, 1, &s)).unwrap();
    i.set(vr(&i, "lambda1"), 40.0).unwrap();
    i.exit_initialization().unwrap();
    for _ in 0..1000 {
        i.do_step(i.time(), 1e-3).unwrap();
    }
    assert_eq!(
        i.get(vr(&i, "u")).unwrap().to_bits(),
        want[1000].u.to_bits()
    );
    // A copy (an FMU's saved state) goes on as the original.
    let mut copy = i.clone();
    i.do_step(i.time(), 5e-3).unwrap();
    copy.do_step(copy.time(), 5e-3).unwrap();
    assert_eq!(i.get(vr(&i, "u")).unwrap(), want[1005].u);
    assert_eq!(copy.get(vr(&copy, "u")).unwrap(), want[1005].u);
}

#[test]
fn what_has_no_fmu_is_refused_and_said_why_and_a_shared_plant_is_of_every_joint() {
    let coupled = scenario("paper-coupled", &[]);
    let (specs, skipped) = specs_of(&coupled, &FmuKind::ALL);
    assert!(skipped.is_empty(), "{skipped:?}");
    // Three controllers on each of two joints, one plant, three closed loops of both joints.
    assert_eq!(specs.len(), 6 + 1 + 3);
    let one_joint = FmuSpec {
        kind: FmuKind::Plant,
        joint: 1,
        controller: 1,
        scenario: coupled.clone(),
    };
    assert!(refusal(&one_joint).unwrap().contains("share one plant"));
    let open = scenario("open-loop-chirp", &[]);
    let (specs, skipped) = specs_of(&open, &[FmuKind::Controller]);
    assert!(specs.is_empty());
    assert!(skipped[0].why.contains("open-loop"), "{skipped:?}");
    let (specs, _) = specs_of(&open, &FmuKind::ALL);
    assert!(specs.iter().all(|s| s.kind != FmuKind::Controller));
    assert!(!specs.is_empty());
}

#[test]
fn the_model_description_names_every_variable_once_with_its_unit() {
    let s = scenario("nominal", &[]);
    for kind in FmuKind::ALL {
        let i = Instance::new(spec(kind, 1, 3, &s)).unwrap();
        let token = i.spec().token();
        assert_eq!(token.len(), 38);
        for fmi in Fmi::ALL {
            let text = model_description(i.description(), &token, "supertwist", fmi);
            let doc = roxmltree::Document::parse(&text).unwrap();
            let vars: Vec<_> = doc
                .descendants()
                .filter(|n| n.has_tag_name("ScalarVariable") || n.has_tag_name("Float64"))
                .collect();
            let extra = usize::from(fmi == Fmi::V3);
            assert_eq!(vars.len(), i.description().variables.len() + extra);
            let units: Vec<_> = doc
                .descendants()
                .filter(|n| n.has_tag_name("Unit"))
                .map(|n| n.attribute("name").unwrap())
                .collect();
            for v in &i.description().variables {
                if let Some(u) = v.unit {
                    assert!(units.contains(&u), "{u} defined");
                }
            }
            let stop = doc
                .descendants()
                .find(|n| n.has_tag_name("DefaultExperiment"))
                .unwrap()
                .attribute("stopTime")
                .unwrap();
            assert_eq!(stop, "19.999");
        }
    }
    // A different scenario, a different token.
    let a = spec(FmuKind::Plant, 1, 1, &s);
    let b = spec(FmuKind::Plant, 2, 1, &s);
    assert_ne!(a.token(), b.token());
    assert_eq!(FmuSpec::from_toml(&a.to_toml()).unwrap(), a);
}

#[test]
fn a_shared_plants_fmus_give_the_rows_of_its_coupled_run() {
    let s = scenario("paper-coupled", &SHORT);
    let jobs = crate::build(&s, "test", 0, &[]).unwrap();
    let results = crate::run_all(&jobs, true, 1);
    let rows = |joint: usize, c: usize| {
        results
            .iter()
            .filter(|r| r.joint == joint)
            .nth(c - 1)
            .unwrap()
            .trajectory
            .clone()
            .unwrap()
    };
    // The closed loop of both joints with their RBF-STA.
    let mut l = Instance::new(spec(FmuKind::ClosedLoop, 0, 3, &s)).unwrap();
    assert_eq!(
        l.description().csvs,
        ["joint1_rbf-sta.csv", "joint2_rbf-sta.csv"]
    );
    l.exit_initialization().unwrap();
    let want = [rows(1, 3), rows(2, 3)];
    for k in 0..want[0].len() {
        if k > 0 {
            l.do_step(l.time(), 1e-3).unwrap();
        }
        for (j, w) in want.iter().enumerate() {
            let theta = l.get(vr(&l, &format!("joint{}.theta", j + 1))).unwrap();
            let u = l.get(vr(&l, &format!("joint{}.u", j + 1))).unwrap();
            assert_eq!(
                theta.to_bits(),
                w[k].theta.to_bits(),
                "joint {j} sample {k}"
            );
            assert_eq!(u.to_bits(), w[k].u.to_bits(), "joint {j} sample {k}");
        }
    }
    // The plant of both joints, driven by the run's torques, moves as the run did; a3 is a
    // parameter of it.
    let mut p = Instance::new(spec(FmuKind::Plant, 0, 1, &s)).unwrap();
    assert!(p.description().variables.iter().any(|v| v.name == "a3"));
    p.exit_initialization().unwrap();
    let want = [rows(1, 1), rows(2, 1)];
    for k in 0..want[0].len() {
        for (j, w) in want.iter().enumerate() {
            let theta = p.get(vr(&p, &format!("joint{}.theta", j + 1))).unwrap();
            assert_eq!(
                theta.to_bits(),
                w[k].theta.to_bits(),
                "joint {j} sample {k}"
            );
            p.set(vr(&p, &format!("joint{}.u", j + 1)), w[k].u).unwrap();
        }
        if k + 1 < want[0].len() {
            p.do_step(p.time(), 1e-3).unwrap();
        }
    }
}
