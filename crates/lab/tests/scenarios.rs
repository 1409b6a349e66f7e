//! The built-in scenarios end to end: every run finishes, every metric is finite, results are
//! reproducible and independent of the thread count, and the outputs follow docs/spec.md §7.

use supertwist_lab::results::run as output;
use supertwist_lab::scenario::ControllerKind;
use supertwist_lab::{BUILTINS, build, builtin, parse_scenario, run_all};

#[test]
fn builtin_scenarios_run_every_pair_without_divergence() {
    for name in ["paper", "nominal"] {
        let b = BUILTINS.iter().find(|b| b.name == name).unwrap();
        let spec = builtin(b.name).unwrap();
        let jobs = build(&spec, b.name, 0, &[]).unwrap();
        assert_eq!(jobs.len(), 6, "{}: two joints × three controllers", b.name);
        let kinds: Vec<_> = jobs.iter().map(|j| (j.joint, j.controller)).collect();
        for joint in [1, 2] {
            for c in [
                ControllerKind::Sta,
                ControllerKind::RbfSmc,
                ControllerKind::RbfSta,
            ] {
                assert!(
                    kinds.contains(&(joint, c)),
                    "{}: missing {c} on joint {joint}",
                    b.name
                );
            }
        }
        let results = run_all(&jobs, false, 0);
        for r in &results {
            assert!(
                r.outcome.diverged.is_none(),
                "{} joint {} {} diverged",
                b.name,
                r.joint,
                r.label
            );
            assert_eq!(r.outcome.samples, 20_000);
            let m = r.metrics.expect("metrics of a finished run");
            for (key, v) in m.entries() {
                assert!(
                    v.is_finite() && v >= 0.0,
                    "{} joint {} {}: {key} = {v}",
                    b.name,
                    r.joint,
                    r.label
                );
            }
            assert_eq!(
                r.diagnostics.is_some(),
                matches!(
                    r.controller,
                    ControllerKind::RbfSta | ControllerKind::RbfSmc
                )
            );
        }
    }
}

#[test]
fn same_scenario_same_metrics_whatever_the_thread_count() {
    let spec = builtin("paper").unwrap();
    let jobs = build(&spec, "paper", 0, &[]).unwrap();
    let one = run_all(&jobs, false, 1);
    let two = run_all(&jobs, false, 2);
    let again = run_all(&jobs, false, 0);
    for ((a, b), c) in one.iter().zip(&two).zip(&again) {
        assert_eq!(a.metrics, b.metrics);
        assert_eq!(a.metrics, c.metrics);
        assert_eq!(a.diagnostics, b.diagnostics);
    }
}

#[test]
fn model_based_sta_tracks_the_nominal_plant_closely() {
    // With the exact model and ideal sensors, STA's steady state is limited only by sampling:
    // the sliding variable stays within a small band and the error well below a degree.
    let spec = builtin("nominal").unwrap();
    let jobs = build(&spec, "nominal", 0, &[]).unwrap();
    for r in run_all(&jobs, false, 0)
        .iter()
        .filter(|r| r.controller == ControllerKind::Sta)
    {
        let m = r.metrics.unwrap();
        assert!(
            m.sliding_sup < 0.01,
            "joint {}: sup |zeta| {}",
            r.joint,
            m.sliding_sup
        );
        assert!(
            m.steady_state_error_deg < 0.01,
            "joint {}: {}",
            r.joint,
            m.steady_state_error_deg
        );
    }
}

#[test]
fn outputs_follow_the_interface() {
    // Removed when the test ends, also when it fails.
    let scratch_dir = tempfile::tempdir().unwrap();
    let dir = scratch_dir.path().join("supertwist-test-out");
    let mut spec = builtin("nominal").unwrap();
    spec.duration = 0.5;
    let jobs = build(&spec, "nominal", 0, &[]).unwrap();
    let results = run_all(&jobs, true, 0);
    let claim = |d: &std::path::Path| {
        use supertwist_lab::results::folder::{Destination, Kind, Origin};
        Destination::claim(d, Origin::new(Kind::Run, "builtin:nominal", &[]), false)
    };
    output::write_folder(claim(&dir).unwrap(), &spec, &results, None).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(json["scenario"], "nominal");
    let runs = json["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 6);
    for run in runs {
        for key in supertwist_lab::Metrics::KEYS {
            assert!(run[key].is_number(), "{key} missing in {run}");
        }
        assert_eq!(run["diverged"], false);
        assert!(run.get("not_finite").is_none(), "every metric is a number");
        let controller = run["controller"].as_str().unwrap();
        assert_eq!(
            run.get("diagnostics").is_some(),
            controller.starts_with("rbf")
        );
        let csv = std::fs::read_to_string(dir.join(run["csv"].as_str().unwrap())).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next().unwrap(),
            "t,reference,theta,theta_dot,phi,phi_dot,theta_measured,theta_dot_measured,phi_measured,e,e_dot,zeta,u,f_hat,disturbance"
        );
        assert_eq!(lines.count(), 500);
    }
    // The scenario written beside the results reads back as the same scenario.
    let back = parse_scenario(
        &std::fs::read_to_string(dir.join("scenario.toml")).unwrap(),
        "x",
    )
    .unwrap();
    assert_eq!(back, spec);
    // An output directory is replaced; a foreign non-empty one is refused.
    output::write_folder(claim(&dir).unwrap(), &spec, &results, None).unwrap();
    let foreign = dir.with_extension("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    assert!(claim(&foreign).is_err());
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn bad_values_name_their_key_path() {
    let base = BUILTINS[0].toml;
    let cases = [
        (
            "motor_inertia = 0.0637",
            "motor_inertia = 0.0",
            "joints[0].plant.motor_inertia",
        ),
        (
            "link_inertia = 0.0107",
            "link_inertia = -1.0",
            "joints[1].plant.link_inertia",
        ),
        ("ts = 0.001", "ts = 0.0", "ts"),
        (
            "lambda2 = 300.0",
            "lambda2 = nan",
            "joints[0].controllers[0].lambda2",
        ),
        (
            "eta_w = 0.01",
            "eta_w = 0.0",
            "joints[0].controllers[1].rbf.eta_w",
        ),
        (
            "width = 5.0",
            "width = 0.0",
            "joints[0].controllers[1].rbf.width:",
        ),
        (
            "neurons = 9",
            "neurons = 0",
            "joints[0].controllers[1].rbf.neurons",
        ),
        (
            "counts_per_rev = 4096",
            "counts_per_rev = 0",
            "joints[0].sensor.counts_per_rev",
        ),
        (
            "cutoff_hz = 50.0",
            "cutoff_hz = 600.0",
            "joints[0].sensor.velocity.cutoff_hz",
        ),
        ("substeps = 10", "substeps = 0", "integrator.substeps"),
        (
            "stiffness = 0.2",
            "stiffness = -1.5",
            "joints[0].variation.stiffness",
        ),
    ];
    for (from, to, path) in cases {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let err = parse_scenario(&text, "paper.toml")
            .and_then(|s| build(&s, "paper.toml", 0, &[]).map(drop))
            .expect_err(to);
        let msg = err.to_string();
        assert!(err.is_usage(), "{msg}");
        assert!(msg.starts_with("paper.toml: "), "{msg}");
        assert!(msg.contains(path), "{to}: '{msg}' should name {path}");
        assert!(!msg.contains('\n'), "one line: {msg}");
    }
}

#[test]
fn a_diverging_run_is_reported_with_its_time_and_null_metrics() {
    // docs/spec.md §6: -20 % on all five parameters makes model-based STA on joint 2 diverge (its
    // nominal cancellation removes more damping and stiffness than the plant has).
    let mut spec = builtin("paper").unwrap();
    for j in &mut spec.joints {
        j.variation = supertwist_lab::scenario::VariationSpec {
            motor_inertia: Some(-0.2),
            motor_damping: Some(-0.2),
            link_inertia: Some(-0.2),
            link_damping: Some(-0.2),
            stiffness: Some(-0.2),
            ..Default::default()
        };
    }
    let jobs = build(&spec, "paper", 0, &[]).unwrap();
    let results = run_all(&jobs, false, 0);
    let sta2 = results
        .iter()
        .find(|r| r.joint == 2 && r.controller == ControllerKind::Sta)
        .unwrap();
    let t = sta2.outcome.diverged.expect("joint 2 STA diverges");
    assert!(t > 0.0 && t < 20.0, "diverged at {t}");
    assert!(sta2.metrics.is_none());
    let json = output::metrics_json(&spec, &results, &output::csv_names(&results));
    let run = json["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["joint"] == 2 && r["controller"] == "sta")
        .unwrap();
    assert_eq!(run["diverged"], true);
    assert_eq!(run["diverged_time"].as_f64(), Some(t));
    assert!(run["ise"].is_null() && run["chattering_amplitude"].is_null());
    let text = serde_json::to_string(&json).unwrap();
    assert!(!text.contains("NaN") && !text.contains("nan"));
}

/// `run_all` without trajectories runs jobs of one shape in SIMD lanes (nominal's four RBF
/// controllers, super-twisting and first-order switching mixed, in one batch): the metrics
/// and diagnostics are those of the runs one by one, to the bit.
#[test]
fn lanes_in_run_all_give_the_numbers_of_one_by_one() {
    for name in ["nominal", "paper"] {
        let mut s = supertwist_lab::builtin(name).unwrap();
        s.duration = 2.0;
        let jobs = supertwist_lab::build(&s, name, 0, &[]).unwrap();
        if name == "nominal" {
            let run = |i: usize| (jobs[i].setup(), jobs[i].law());
            assert!(
                supertwist_sim::share_lanes(run(1), run(5)),
                "RBF-SMC with RBF-STA"
            );
            assert!(
                !supertwist_sim::share_lanes(run(0), run(1)),
                "STA with RBF-SMC"
            );
        }
        let lanes = supertwist_lab::run_all(&jobs, false, 2);
        let mut rec = supertwist_lab::run::Recorder::new(false);
        for (job, lane) in jobs.iter().zip(&lanes) {
            let alone = supertwist_lab::run::run_job_with(job, false, &mut rec);
            assert_eq!(lane.outcome, alone.outcome, "{name} {}", job.label);
            assert_eq!(lane.metrics, alone.metrics, "{name} {}", job.label);
            assert_eq!(lane.diagnostics, alone.diagnostics, "{name} {}", job.label);
        }
    }
}

/// The memory a run is checked against before it starts covers what it keeps: every sample's
/// trajectory row with figures, the log of the runs under way without.
#[test]
fn memory_estimates_cover_what_a_run_keeps() {
    use supertwist_lab::run::{check_memory, memory_estimate, memory_limit};
    let spec = builtin("nominal").unwrap();
    let jobs = build(&spec, "nominal", 0, &[]).unwrap();
    let samples: u64 = jobs.iter().map(|j| j.setup().samples as u64).sum();
    let row = std::mem::size_of::<supertwist_lab::Row>() as u64;
    assert!(memory_estimate(&jobs, true) >= samples * (row + 32));
    assert!(memory_estimate(&jobs, false) >= jobs[0].setup().samples as u64 * 32);
    assert!(memory_estimate(&jobs, false) < memory_estimate(&jobs, true));
    assert!(check_memory(&jobs, true, "nominal").is_ok());
    // Long enough to need more than the limit: refused, naming `duration` (on a machine with
    // so much memory that no run of at most MAX_SAMPLES samples exceeds it, nothing to refuse).
    let mut long = spec.clone();
    let per_sample = memory_estimate(&jobs, true) / jobs[0].setup().samples as u64;
    let samples = (memory_limit() / per_sample + 1) as f64 * 1.01;
    if samples > supertwist_lab::run::build::MAX_SAMPLES as f64 {
        return;
    }
    long.duration = samples * long.ts;
    let jobs = build(&long, "long", 0, &[]).unwrap();
    let err = check_memory(&jobs, true, "long").unwrap_err().to_string();
    assert!(
        err.starts_with("long: duration: ") && err.contains("--metrics-only"),
        "{err}"
    );
}

/// One controller built alone is the job the whole scenario builds at its place (the same
/// plant, draws and initial weights), for a plain scenario and a study's drawn plant.
#[test]
fn a_controller_built_alone_is_the_scenarios_job() {
    use supertwist_lab::run::build::build_one;
    for name in ["paper", "nominal"] {
        let spec = builtin(name).unwrap();
        let all = build(&spec, name, 3, &[]).unwrap();
        let mut i = 0;
        for (j, joint) in spec.joints.iter().enumerate() {
            for (c, ctrl) in joint.controllers.iter().enumerate() {
                let one = build_one(&spec, name, 3, &[], j, c, ctrl).unwrap();
                assert_eq!(
                    format!("{one:?}"),
                    format!("{:?}", all[i]),
                    "{name} joint {j} controller {c}"
                );
                i += 1;
            }
        }
    }
}

/// The library's one-call run gives the metrics the jobs give run one by one, in the
/// scenario's order, and a value that cannot run is the one-line error the command line prints.
#[test]
fn the_workflow_runs_a_scenario_as_its_jobs_do() {
    use supertwist_lab::{Source, workflow};
    let src = Source::builtin("nominal", &[]).unwrap();
    let outcome = workflow::run(&src).unwrap();
    let jobs = build(&src.spec, &src.origin, 0, &[]).unwrap();
    assert_eq!(outcome.results.len(), jobs.len());
    for (r, job) in outcome.results.iter().zip(&jobs) {
        let alone = supertwist_lab::run_job(job, false);
        assert_eq!((r.joint, &r.label), (job.joint, &job.label));
        assert_eq!(r.metrics, alone.metrics, "joint {} {}", r.joint, r.label);
    }
    // Metrics only: no trajectories kept, and nominal is not swept.
    assert!(outcome.results.iter().all(|r| r.trajectory.is_none()));
    assert!(outcome.sensitivity.is_none());
    // A value that parses but cannot run is refused when the run is planned, naming its key.
    let bad = Source::builtin("nominal", &["ts=-1".into()]).unwrap();
    let e = workflow::run(&bad).unwrap_err();
    assert!(e.is_usage(), "{e}");
    assert!(
        e.to_string().starts_with("scenarios/nominal.toml: ts:"),
        "{e}"
    );
}

/// A square reference that jumps at every sample snapshots the network at every sample: what
/// a run keeps is bounded by its samples, whatever the frequency, and the estimate the run is
/// checked against before it starts counts it.
#[test]
fn a_reference_faster_than_the_samples_keeps_no_more_than_its_samples() {
    use supertwist_lab::run::{check_memory, memory_estimate};
    let mut spec = builtin("paper").unwrap();
    spec.duration = 0.5;
    spec.reference.frequency_hz = Some(1e9);
    let jobs = build(&spec, "fast", 0, &[]).unwrap();
    assert!(check_memory(&jobs, true, "fast").is_ok());
    let estimate = memory_estimate(&jobs, true);
    let results = run_all(&jobs, true, 1);
    let mut held = 0;
    for (job, r) in jobs.iter().zip(&results) {
        let samples = job.setup().samples;
        held += samples * (32 + std::mem::size_of::<supertwist_lab::Row>());
        if let Some(net) = &r.network {
            let rows = net.rows().count();
            // 0.05 s after every jump covers every sample: one snapshot a sample, no more.
            assert_eq!(rows, samples, "{}", job.label);
            held += net.data.len() * 8;
        }
    }
    assert!(
        estimate as usize >= held,
        "estimate {estimate} < {held} held"
    );
}

/// A finished run whose sums overflowed says so: the metrics that are not numbers are null
/// and listed under `not_finite`, and the run is not called diverged.
#[test]
fn a_finished_run_with_overflowing_metrics_says_which() {
    let mut spec = builtin("nominal").unwrap();
    spec.duration = 0.05;
    let jobs = build(&spec, "nominal", 0, &[]).unwrap();
    let mut results = run_all(&jobs[..1], false, 1);
    let m = results[0].metrics.as_mut().unwrap();
    m.control_effort = f64::INFINITY;
    m.ise = f64::NAN;
    let names = vec!["r.csv".to_string()];
    let json = output::metrics_json(&spec, &results, &names);
    let run = &json["runs"][0];
    assert_eq!(run["diverged"], false);
    assert!(run["control_effort"].is_null() && run["ise"].is_null());
    assert_eq!(
        run["not_finite"],
        serde_json::json!(["ise", "control_effort"])
    );
    assert!(run["mse"].is_number());
}
