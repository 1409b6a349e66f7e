//! Scenarios with a `[plant]` all the joints belong to: the coupled robot gives back the
//! paper's decoupled numbers without coupling, runs each coupled run once whatever path runs
//! it, studies it reproducibly, and refuses what cannot run at its key path; a state-space
//! plant runs from its matrices.

use supertwist_lab::metrics::Metrics;
use supertwist_lab::run::build::build_one;
use supertwist_lab::study::Study;
use supertwist_lab::{BUILTINS, RunResult, apply_overrides, build, builtin, parse_scenario};
use supertwist_lab::{run_all, run_job};

fn text(name: &str) -> &'static str {
    BUILTINS.iter().find(|b| b.name == name).unwrap().toml
}

fn close(a: &Metrics, b: &Metrics, rel: f64) -> Result<(), String> {
    for ((key, x), (_, y)) in a.entries().into_iter().zip(b.entries()) {
        if (x - y).abs() > rel * x.abs().max(y.abs()).max(1e-300) {
            return Err(format!("{key}: {x} against {y}"));
        }
    }
    Ok(())
}

fn metrics(r: &RunResult) -> &Metrics {
    r.metrics.as_ref().expect("finished")
}

#[test]
fn the_robot_without_coupling_gives_the_papers_numbers() {
    let decoupled = run_all(
        &build(&builtin("paper").unwrap(), "paper", 0, &[]).unwrap(),
        false,
        0,
    );
    let t = apply_overrides(text("paper-coupled"), "t", &["plant.coupling=0".into()]).unwrap();
    let s = parse_scenario(&t, "t").unwrap();
    let coupled = run_all(&build(&s, "t", 0, &[]).unwrap(), false, 0);
    assert_eq!(coupled.len(), decoupled.len());
    for (c, d) in coupled.iter().zip(&decoupled) {
        assert_eq!((c.joint, c.controller), (d.joint, d.controller));
        // The sign() of the switching laws turns round-off into differences that stay small
        // on 20 s; a coupling of 1 moves these metrics by percent or more.
        close(metrics(c), metrics(d), 1e-6)
            .unwrap_or_else(|e| panic!("joint {} {}: {e}", c.joint, c.label));
    }
    let full = run_all(
        &build(&builtin("paper-coupled").unwrap(), "paper-coupled", 0, &[]).unwrap(),
        false,
        0,
    );
    let moved = full
        .iter()
        .zip(&decoupled)
        .filter(|(f, d)| close(metrics(f), metrics(d), 1e-2).is_err())
        .count();
    assert!(moved >= 4, "the coupling moved only {moved} of 6 runs");
}

#[test]
fn every_path_runs_a_coupled_run_as_one_job_does() {
    let s = builtin("paper-coupled").unwrap();
    let jobs = build(&s, "paper-coupled", 0, &[]).unwrap();
    assert_eq!(jobs.len(), 6);
    // The i-th controller of each joint run together, one coupled run per controller.
    for (a, b) in jobs[..3].iter().zip(&jobs[3..]) {
        let (sa, sb) = (a.shared().unwrap(), b.shared().unwrap());
        assert!(sa.same_run(sb));
        assert_eq!((sa.joint(), sb.joint()), (0, 1));
        assert_eq!(a.controller, b.controller);
    }
    assert!(
        !jobs[0]
            .shared()
            .unwrap()
            .same_run(jobs[1].shared().unwrap())
    );
    let lanes = run_all(&jobs, false, 1);
    let kept = run_all(&jobs, true, 2);
    for ((job, l), k) in jobs.iter().zip(&lanes).zip(&kept) {
        let alone = run_job(job, false);
        assert_eq!(
            l.metrics, alone.metrics,
            "joint {} {}",
            job.joint, job.label
        );
        assert_eq!(
            k.metrics, alone.metrics,
            "joint {} {}",
            job.joint, job.label
        );
        assert_eq!(
            k.trajectory.as_ref().map(Vec::len),
            Some(20_000),
            "trajectories kept"
        );
    }
    // One controller built alone (as a tune builds its candidates) is the scenario's job.
    for (i, job) in jobs.iter().enumerate() {
        let (j, c) = (i / 3, i % 3);
        let one = build_one(
            &s,
            "paper-coupled",
            0,
            &[],
            j,
            c,
            &s.joints[j].controllers[c],
        );
        assert_eq!(format!("{:?}", one.unwrap()), format!("{job:?}"));
    }
}

/// `paper-robustness` with the coupled robot under it, 1 s long.
fn coupled_study_text(extra: &str) -> String {
    let t = apply_overrides(text("paper-robustness"), "t", &["duration=1.0".into()]).unwrap();
    format!("{t}\n[plant]\nkind = \"two-link-flexible\"\na3 = 0.01875\n{extra}")
}

#[test]
fn a_study_of_the_coupled_robot_is_the_same_whatever_the_threads() {
    let s = parse_scenario(&coupled_study_text(""), "t").unwrap();
    let study = Study::new(&s, "t", Some(6), None, false).unwrap();
    let runs: Vec<u64> = (0..6).collect();
    let one = study.execute(&runs, 1, &|| {}, &|| false).unwrap();
    let two = study.execute(&runs, 2, &|| {}, &|| false).unwrap();
    assert_eq!(one.len(), 6 * 6);
    assert_eq!(format!("{one:?}"), format!("{two:?}"));
    // The draws vary the robot's joints: the runs differ.
    assert_ne!(one[0].metrics, one[6].metrics);
    let subset = coupled_study_text("").replace("[study]", "[study]\njoints = [1]");
    let s = parse_scenario(&subset, "t").unwrap();
    let e = Study::new(&s, "t", Some(2), None, false).unwrap_err();
    assert!(e.to_string().contains("study.joints"), "{e}");
}

#[test]
fn what_the_coupled_robot_cannot_run_is_refused_at_its_key() {
    let base = text("paper-coupled");
    let cases = [
        ("\na3 = 0.01875", "\na3 = 0.06", "plant.a3"),
        ("\na3 = 0.01875", "\na3 = -0.01", "plant.a3"),
        ("coupling = 1.0", "coupling = 1.5", "plant.coupling"),
        ("q2_ref_deg = 90.0", "q2_ref_deg = inf", "plant.q2_ref_deg"),
        ("kind = \"rk4\"", "kind = \"exact\"", "integrator.kind"),
        ("\na3 = 0.01875", "\na3 = 0.01875\nA = [[1.0]]", "plant.A"),
        (
            "variant = \"corrected\"",
            "variant = \"paper\"",
            "joints[0].plant.variant",
        ),
        (
            "stiffness = 9.0",
            "stiffness = 9.0\nmotor_coulomb = 0.1",
            "joints[0].plant.motor_coulomb",
        ),
    ];
    for (from, to, path) in cases {
        assert!(base.contains(from), "{from}");
        expect_refused(&base.replacen(from, to, 1), path);
    }
    // One joint, or joints with different numbers of controllers, cannot share the robot.
    let one_joint = &base[..base.find("joint 2\n").expect("a joint 2 heading")];
    expect_refused(one_joint, "joints:");
    let last = base.rfind("[[joints.controllers]]").unwrap();
    expect_refused(&base[..last], "joints[1].controllers");
}

fn expect_refused(text: &str, path: &str) {
    let err = parse_scenario(text, "c.toml")
        .and_then(|s| build(&s, "c.toml", 0, &[]).map(drop))
        .expect_err(path);
    let msg = err.to_string();
    assert!(err.is_usage(), "{msg}");
    assert!(
        msg.starts_with(&format!("c.toml: {path}")),
        "'{msg}' should name {path}"
    );
    assert!(!msg.contains('\n'), "one line: {msg}");
}

#[test]
fn a_state_space_plant_runs_from_its_matrices() {
    let s = builtin("three-inertia-chain").unwrap();
    let results = run_all(&build(&s, "three-inertia-chain", 0, &[]).unwrap(), false, 0);
    for r in &results {
        assert!(r.outcome.diverged.is_none(), "{}", r.label);
        // The motor follows the ±20° square wave to within a fraction of a degree.
        let m = metrics(r);
        assert!(m.steady_state_error_deg < 0.5, "{}: {m:?}", r.label);
    }
    // Its matrices, checked at their key paths.
    let base = text("three-inertia-chain");
    let cases = [
        (
            "B = [[0.0], [250.0], [0.0], [0.0], [0.0], [0.0]]",
            "B = [[0.0], [250.0], [0.0], [0.0], [0.0]]",
            "plant.B",
        ),
        (
            "B = [[0.0], [250.0], [0.0], [0.0], [0.0], [0.0]]",
            "B = [[0.0, 1.0], [250.0], [0.0], [0.0], [0.0], [0.0]]",
            "plant.B",
        ),
        (
            "[0.0,     1.0,    0.0,     0.0,  0.0,     0.0],",
            "[0.0, 1.0],",
            "plant.A",
        ),
        (
            "[0.0,     1.0,    0.0,     0.0,  0.0,     0.0],",
            "[0.0, nan, 0.0, 0.0, 0.0, 0.0],",
            "plant.A",
        ),
        (
            "link_angle = [4]",
            "link_angle = [6]",
            "plant.link_angle[0]",
        ),
        (
            "motor_rate = [1]",
            "motor_rate = [1, 2]",
            "plant.motor_rate",
        ),
        ("motor_angle = [0]", "#", "plant.motor_angle"),
        (
            "stiffness = 4.0",
            "stiffness = 4.0\n[joints.variation]\nmotor_inertia = 0.1",
            "joints[0].variation.motor_inertia",
        ),
        (
            "[plant]\nkind = \"state-space\"",
            "[plant]\nkind = \"state-space\"\na3 = 0.1",
            "plant.a3",
        ),
    ];
    for (from, to, path) in cases {
        assert!(base.contains(from), "{from}");
        expect_refused(&base.replacen(from, to, 1), path);
    }
}
