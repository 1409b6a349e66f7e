//! Studies: the same numbers for any thread count, any split into shards, and after a resume;
//! vertex studies name their worst corner.

use supertwist_lab::study::{self, Study, StudyMeta, StudyRow};
use supertwist_lab::{apply_overrides, builtin, parse_scenario, results};

fn short_study(runs: u64, vertices: bool) -> Study {
    study_with(runs, vertices, &[])
}

fn study_with(runs: u64, vertices: bool, sets: &[&str]) -> Study {
    let text = supertwist_lab::BUILTINS
        .iter()
        .find(|b| b.name == "paper-robustness")
        .unwrap()
        .toml;
    let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    sets.push("duration=1.0".into());
    let text = apply_overrides(text, "t", &sets).unwrap();
    let s = parse_scenario(&text, "t").unwrap();
    Study::new(
        &s,
        "scenarios/paper-robustness.toml",
        Some(runs),
        None,
        vertices,
    )
    .unwrap()
}

fn meta(st: &Study, rows: &[StudyRow], shard: Option<(u64, u64)>) -> StudyMeta {
    let mut completed: Vec<u64> = rows.iter().map(|r| r.run).collect();
    completed.dedup();
    StudyMeta {
        scenario: "paper-robustness".into(),
        fingerprint: st.fingerprint.clone(),
        seed: st.seed,
        runs: st.runs,
        vertices: st.vertices,
        shard,
        completed,
        ranges: st.ranges,
    }
}

/// A folder of its own for one test, removed also when the test fails.
fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("supertwist-study-{name}-"))
        .tempdir()
        .unwrap()
}

/// Runs in SIMD lanes give bit for bit the numbers of the same runs one by one, whatever
/// batch or lane a run lands in, a short last batch included.
#[test]
fn lanes_give_the_numbers_of_one_by_one() {
    let mut st = short_study(10, false);
    let all: Vec<u64> = (0..10).collect();
    let lanes = st.execute(&all, 2, &|| {}, &|| false).unwrap();
    // Other batches: the runs in another order, so each meets other lane-mates.
    let shuffled = st
        .execute(&[7, 2, 9, 4, 0, 5, 1, 8, 3, 6], 1, &|| {}, &|| false)
        .unwrap();
    st.batched = false;
    let alone = st.execute(&all, 1, &|| {}, &|| false).unwrap();
    assert_eq!(lanes, alone);
    let mut sorted = shuffled.clone();
    sorted.sort_by_key(|r| r.run);
    assert_eq!(sorted, alone);
}

/// The paper's RBF-STA of joint 1 over 0.5 s, with `set` applied to it (a key under
/// `joints[0].controllers[2].rbf`, and its value).
fn joint_one_rbf_sta(set: Option<String>) -> supertwist_lab::Job {
    let text = supertwist_lab::BUILTINS
        .iter()
        .find(|b| b.name == "paper")
        .unwrap()
        .toml;
    let mut sets = vec!["duration=0.5".to_string()];
    sets.extend(set.map(|s| format!("joints[0].controllers[2].rbf.{s}")));
    let s = parse_scenario(&apply_overrides(text, "t", &sets).unwrap(), "t").unwrap();
    supertwist_lab::build(&s, "t", 0, &[]).unwrap().remove(2)
}

/// `jobs` in the lanes of one batch, each lane checked against its job run alone.
fn lanes_as_alone(jobs: &[supertwist_lab::Job]) -> Vec<supertwist_lab::RunResult> {
    use supertwist_lab::run::{Recorder, Workspace, run_job_with, run_jobs_batched};
    let batch: Vec<_> = jobs.iter().collect();
    let lanes = run_jobs_batched(&batch, &mut Workspace::default(), true);
    for (job, lane) in jobs.iter().zip(&lanes) {
        let alone = run_job_with(job, false, &mut Recorder::new(false));
        assert_eq!(lane.outcome, alone.outcome);
        assert_eq!(lane.metrics, alone.metrics);
        assert_eq!(lane.diagnostics, alone.diagnostics);
    }
    lanes
}

/// A lane that diverges leaves its batch at its own time, reported as one by one, and the
/// lanes beside it run on undisturbed.
#[test]
fn a_diverging_lane_leaves_the_batch_alone() {
    // Joint 1's RBF-STA with weight laws from the paper's rate to far too fast: the fastest
    // diverge at the second sample, the others finish.
    let jobs: Vec<_> = ["0.01", "7e-9", "1e-3", "4e-9"]
        .iter()
        .map(|eta| joint_one_rbf_sta(Some(format!("eta_w={eta}"))))
        .collect();
    let lanes = lanes_as_alone(&jobs);
    let diverged = lanes
        .iter()
        .filter(|l| l.outcome.diverged.is_some())
        .count();
    assert_eq!(diverged, 1, "only eta_w = 4e-9 diverges");
    // Where the run one by one stops (measured on this scenario, Ts = 1 ms): the divergence
    // test catches the blow-up after the second sample; the lane must stop at the same time.
    assert_eq!(lanes[3].outcome.diverged, Some(0.002));
}

/// The batch's divergence test first clears a lane by the sum of its magnitudes; a lane whose
/// values add up past the limit, each of them within it, is tested value by value and goes on.
#[test]
fn a_lane_of_large_values_within_the_limit_goes_on() {
    // Centers spread over ±4e5: their magnitudes add up to several times the limit of 1e6.
    let spread = || Some("center_span=4e5".to_string());
    let jobs = [None, spread(), None, spread()].map(joint_one_rbf_sta);
    let lanes = lanes_as_alone(&jobs);
    assert!(lanes.iter().all(|l| l.outcome.diverged.is_none()));
    let spread = lanes[1].diagnostics.as_ref().unwrap().max_abs_center;
    assert!(spread > 3e5 && spread <= 1e6, "{spread}");
}

#[test]
fn results_do_not_depend_on_threads_or_shards() {
    let st = short_study(9, false);
    let all: Vec<u64> = (0..9).collect();
    let one = st.execute(&all, 1, &|| {}, &|| false).unwrap();
    let two = st.execute(&all, 2, &|| {}, &|| false).unwrap();
    assert_eq!(one, two);
    assert_eq!(one.len(), 9 * 6);
    // Common random numbers: every controller of a run met the same plant.
    for run in one.chunks(6) {
        assert!(run[..3].iter().all(|r| r.variation == run[0].variation));
        assert!(run[3..].iter().all(|r| r.variation == run[3].variation));
        assert_ne!(
            run[0].variation, run[3].variation,
            "each joint draws its own plant"
        );
    }
    let scratch: Vec<_> = (0..3).map(|i| tmp(&format!("shard{i}"))).collect();
    let dirs: Vec<_> = scratch.iter().map(|d| d.path().to_path_buf()).collect();
    for (i, d) in dirs.iter().enumerate() {
        let runs = study::shard_runs(9, Some((i as u64, 3)));
        let rows = st.execute(&runs, 2, &|| {}, &|| false).unwrap();
        results::study::write(d, meta(&st, &rows, Some((i as u64, 3))), &rows).unwrap();
    }
    let paths: Vec<&std::path::Path> = dirs.iter().map(|d| d.as_path()).collect();
    let (m, merged) = results::study::merge(&paths).unwrap();
    assert_eq!(merged.len(), one.len());
    // Metrics go through runs.csv: the same to the last digit (shortest round-trip).
    for (a, b) in merged.iter().zip(&one) {
        assert_eq!((a.run, a.joint, &a.label), (b.run, b.joint, &b.label));
        assert_eq!(a.metrics, b.metrics);
        assert_eq!(a.variation, b.variation);
    }
    assert_eq!(m.completed, (0..9).collect::<Vec<_>>());
    // Two shards alone miss runs; a shard twice overlaps.
    assert!(
        results::study::merge(&paths[..2])
            .unwrap_err()
            .to_string()
            .contains("miss")
    );
    assert!(
        results::study::merge(&[paths[0], paths[0], paths[1], paths[2]])
            .unwrap_err()
            .to_string()
            .contains("overlaps")
    );
    // A shard of another study is refused.
    let other = tmp("other");
    let other = other.path().to_path_buf();
    let st2 = Study::new(&st.scenario.clone(), "x", Some(9), Some(99), false);
    assert!(st2.is_err(), "the built scenario has no [study] left");
    let s3 = short_study(9, false);
    let rows = s3.execute(&[0, 3, 6], 1, &|| {}, &|| false).unwrap();
    let mut m3 = meta(&s3, &rows, Some((0, 3)));
    m3.fingerprint = "different".into();
    results::study::write(&other, m3, &rows).unwrap();
    assert!(
        results::study::merge(&[other.as_path(), paths[1], paths[2]])
            .unwrap_err()
            .to_string()
            .contains("another study")
    );
}

#[test]
fn a_resumed_study_equals_an_uninterrupted_one() {
    let st = short_study(8, false);
    let full = st
        .execute(&(0..8).collect::<Vec<_>>(), 2, &|| {}, &|| false)
        .unwrap();
    let dir = tmp("resume");
    let dir = dir.path().to_path_buf();
    // Stop after a few runs, as Ctrl-C would.
    let count = std::sync::atomic::AtomicUsize::new(0);
    let partial = st
        .execute(
            &(0..8).collect::<Vec<_>>(),
            1,
            &|| {
                count.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            },
            &|| count.load(std::sync::atomic::Ordering::SeqCst) >= 3,
        )
        .unwrap();
    assert!(partial.len() < full.len() && !partial.is_empty());
    results::study::write(&dir, meta(&st, &partial, None), &partial).unwrap();
    let (mut rows, todo) = results::study::pending(&dir, &st, None).unwrap();
    assert_eq!(todo.len() + partial.len() / 6, 8);
    rows.extend(st.execute(&todo, 2, &|| {}, &|| false).unwrap());
    rows.sort_by_key(|r| r.run);
    assert_eq!(rows.len(), full.len());
    for (a, b) in rows.iter().zip(&full) {
        assert_eq!((a.run, &a.label, a.metrics), (b.run, &b.label, b.metrics));
    }
}

#[test]
fn vertex_studies_run_the_32_corners_and_name_the_worst() {
    let st = short_study(5, true);
    assert_eq!(st.runs, 32);
    let rows = st
        .execute(&(0..32).collect::<Vec<_>>(), 2, &|| {}, &|| false)
        .unwrap();
    let corners: std::collections::BTreeSet<String> =
        rows.iter().map(|r| format!("{:?}", r.variation)).collect();
    assert_eq!(corners.len(), 32 * 2 / 2, "32 distinct corners");
    assert!(
        rows.iter()
            .all(|r| r.variation.iter().all(|v| v.abs() == 0.2))
    );
    let summary = study::summarize(meta(&st, &rows, None), &rows);
    for g in &summary.groups {
        assert_eq!(g.worst_corner.len(), 16, "a worst corner per metric");
    }
}

#[test]
fn bad_study_settings_are_refused_with_their_key() {
    let base = builtin("paper-robustness").unwrap();
    let mut s = base.clone();
    s.study.as_mut().unwrap().variation.stiffness = Some(1.0);
    let e = Study::new(&s, "f.toml", None, None, false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("study.variation.stiffness") && e.contains("[0, 1)"),
        "{e}"
    );
    let mut s = base.clone();
    s.study.as_mut().unwrap().variation.motor_damping = Some(-0.1);
    assert!(Study::new(&s, "f.toml", None, None, false).is_err());
    let e = Study::new(&base, "f.toml", Some(0), None, false)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--runs"), "{e}");
    assert!(
        Study::new(&builtin("paper").unwrap(), "f.toml", None, None, false)
            .unwrap_err()
            .to_string()
            .contains("[study]")
    );
    // What a study puts into the joints is refused under the study's key, not the joint's.
    let refused = |text: &str| {
        let s = parse_scenario(text, "f.toml").unwrap();
        Study::new(&s, "f.toml", None, None, false)
            .unwrap_err()
            .to_string()
    };
    let file = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios/paper-robustness.toml"),
    )
    .unwrap();
    let with = |sets: &[&str]| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        apply_overrides(&file, "f.toml", &sets).unwrap()
    };
    let e = refused(&with(&["study.disturbance.cutoff_hz=900"]));
    assert!(
        e.starts_with("f.toml: study.disturbance.cutoff_hz: "),
        "{e}"
    );
    let e = refused(&with(&["study.disturbance.std=[0.5, -1]"]));
    assert!(e.starts_with("f.toml: study.disturbance.std[1]: "), "{e}");
    let e = refused(&with(&["study.random_weights=inf"]));
    assert!(e.starts_with("f.toml: study.random_weights: "), "{e}");
    // One value for every joint, as docs/studies.md says.
    let s = parse_scenario(&with(&["study.disturbance.std=0.5"]), "f.toml").unwrap();
    assert_eq!(s.study.unwrap().disturbance.unwrap().std, vec![0.5]);
}

#[test]
fn statistics_of_a_known_sample() {
    let s = study::stats(&[1.0, 2.0, 3.0, 4.0, 5.0], true).unwrap();
    assert_eq!((s.mean, s.median, s.min, s.max), (3.0, 3.0, 1.0, 5.0));
    // The sample variance with n - 1: (4 + 1 + 0 + 1 + 4) / 4 = 2.5.
    assert!((s.std - 2.5f64.sqrt()).abs() < 1e-15);
    // Linear interpolation between order statistics (position p (n - 1)): P5 at 0.2, between
    // 1 and 2, so 1.2; P95 at 3.8, so 4.8.
    assert!((s.p5 - 1.2).abs() < 1e-12 && (s.p95 - 4.8).abs() < 1e-12);
    // Student's t with 4 degrees of freedom, 2.776 (not the normal 1.96).
    let half = 2.776_445_105_197_79 * s.std / 5f64.sqrt();
    let [lo, hi] = s.ci95.unwrap();
    assert!((lo - (3.0 - half)).abs() < 1e-12 && (hi - (3.0 + half)).abs() < 1e-12);
    // One run has no interval, nor a fixed set of corners; non-finite values are not counted.
    assert_eq!(study::stats(&[2.0], true).unwrap().ci95, None);
    assert_eq!(study::stats(&[1.0, 2.0, 3.0], false).unwrap().ci95, None);
    let s = study::stats(&[1.0, f64::NAN, 3.0, f64::INFINITY], true).unwrap();
    assert_eq!((s.n, s.mean), (2, 2.0));
    assert!(study::stats(&[f64::NAN], true).is_none());
}

/// The t quantile against its definition: the density integrated from 0 to `t_975(ν)` is
/// 0.475, for the tabulated degrees of freedom and the expansion beyond them.
#[test]
fn t_quantile_integrates_to_a_two_sided_95_percent() {
    fn lgamma(x: f64) -> f64 {
        // Lanczos (g = 7, n = 9), some 1e-15 relative for x > 0.5.
        const C: [f64; 9] = [
            0.999_999_999_999_809_9,
            676.520_368_121_885_1,
            -1_259.139_216_722_402_8,
            771.323_428_777_653_1,
            -176.615_029_162_140_6,
            12.507_343_278_686_905,
            -0.138_571_095_265_720_12,
            9.984_369_578_019_572e-6,
            1.505_632_735_149_311_6e-7,
        ];
        let x = x - 1.0;
        let t = x + 7.5;
        let s: f64 = C[0] + (1..9).map(|i| C[i] / (x + i as f64)).sum::<f64>();
        0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
    }
    for dof in (1..=40).chain([50, 80, 120, 500, 10_000]) {
        let nu = dof as f64;
        let q = study::t_975(dof);
        let c = (lgamma((nu + 1.0) / 2.0) - lgamma(nu / 2.0)).exp()
            / (nu * std::f64::consts::PI).sqrt();
        let density = |t: f64| c * (1.0 + t * t / nu).powf(-(nu + 1.0) / 2.0);
        // Simpson's rule, 20 000 intervals: error far below the tolerance.
        let n = 20_000;
        let h = q / n as f64;
        let sum: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * density(i as f64 * h)
            })
            .sum();
        let area = sum * h / 3.0;
        assert!(
            (area - 0.475).abs() < 2e-8,
            "dof {dof}: t = {q}, area {area} (want 0.475)"
        );
    }
}

/// A run that did not diverge but has a metric that is not finite keeps its other metrics:
/// `runs.csv` leaves that one field empty, says `diverged = false`, and reads back the same;
/// the summary counts it among the finished runs, not the diverged.
#[test]
fn a_non_finite_metric_is_null_alone_and_the_run_not_diverged() {
    let st = short_study(2, false);
    let mut rows = st.execute(&[0, 1], 1, &|| {}, &|| false).unwrap();
    let m = rows[0].metrics.as_mut().unwrap();
    m.chattering_amplitude = f64::NAN;
    let dir = tmp("nan-metric");
    let dir = dir.path().to_path_buf();
    results::study::write(&dir, meta(&st, &rows, None), &rows).unwrap();
    let csv = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(first[col("chattering_amplitude")], "");
    assert_eq!(first[col("diverged")], "false");
    assert!(first[col("ise")].parse::<f64>().unwrap() > 0.0);
    let (_, back) = results::study::read(&dir).unwrap();
    let m = back[0].metrics.unwrap();
    assert!(m.chattering_amplitude.is_nan() && m.ise == rows[0].metrics.unwrap().ise);
    let summary = study::summarize(meta(&st, &rows, None), &rows);
    let g = &summary.groups[0];
    assert!(g.diverged.is_empty());
    let stat = |k: &str| {
        g.metrics
            .iter()
            .find(|(n, _)| n == k)
            .unwrap()
            .1
            .clone()
            .unwrap()
    };
    assert_eq!(stat("ise").n, 2);
    assert_eq!(stat("chattering_amplitude").n, 1);
}

/// `paper-coupled`'s three coupled runs (six jobs) go side by side in one batch, each job
/// with the numbers of its coupled run alone; `--no-lanes` runs them one by one, to the
/// same numbers.
#[test]
fn coupled_runs_share_lanes_with_the_numbers_of_each_alone() {
    use supertwist_lab::run::{Recorder, Workspace, run_job_with, run_jobs_batched};
    let text = supertwist_lab::BUILTINS
        .iter()
        .find(|b| b.name == "paper-coupled")
        .unwrap()
        .toml;
    let s = parse_scenario(
        &apply_overrides(text, "t", &["duration=1.0".to_string()]).unwrap(),
        "t",
    )
    .unwrap();
    let jobs = supertwist_lab::build(&s, "t", 0, &[]).unwrap();
    assert_eq!(jobs.len(), 6);
    let batch: Vec<_> = jobs.iter().collect();
    let side = run_jobs_batched(&batch, &mut Workspace::default(), true);
    let apart = run_jobs_batched(&batch, &mut Workspace::default(), false);
    for ((job, side), apart) in jobs.iter().zip(&side).zip(&apart) {
        let alone = run_job_with(job, false, &mut Recorder::new(false));
        for r in [side, apart] {
            assert_eq!(r.outcome, alone.outcome);
            assert_eq!(r.metrics, alone.metrics);
            assert_eq!(r.diagnostics, alone.diagnostics);
        }
    }
}

/// A metric skewed by a few runaway runs (ISE 0.14 in 92 runs, 24 to 7.6e5 in 8, as STA's
/// on the robustness study once was) gets an interval that stays within the runs' values,
/// the bootstrap's, said so; the runaway runs are named as such; a symmetric sample keeps
/// Student's t.
#[test]
fn runaway_runs_are_named_and_intervals_respect_the_quantity() {
    let mut ise: Vec<f64> = (0..92).map(|i| 0.14 + 1e-4 * i as f64).collect();
    ise.extend([24.0, 50.0, 500.0, 1e3, 1e4, 1e5, 3e5, 7.6e5]);
    let t = study::stats(&ise, true).unwrap();
    assert!(
        t.ci95.unwrap()[0] < 0.0,
        "the t interval reaches below zero"
    );
    let s = study::stats_non_negative(&ise, true).unwrap();
    let [lo, hi] = s.ci95.unwrap();
    assert_eq!(s.interval, study::IntervalMethod::Bootstrap);
    assert!(
        lo >= s.min && lo < s.mean && s.mean < hi && hi <= s.max,
        "[{lo}, {hi}]"
    );
    assert!(s.interval_text().ends_with("(bootstrap)"));
    // The same values in another order: the same interval.
    let mut shuffled = ise.clone();
    shuffled.reverse();
    assert_eq!(
        study::stats_non_negative(&shuffled, true).unwrap().ci95,
        s.ci95
    );
    // A sample without a runaway keeps the t interval.
    let calm = study::stats_non_negative(&ise[..92], true).unwrap();
    assert_eq!(calm.interval, study::IntervalMethod::StudentT);
    let rows: Vec<StudyRow> = ise
        .iter()
        .enumerate()
        .map(|(run, &v)| StudyRow {
            run: run as u64,
            seed: 1,
            joint: 1,
            controller: supertwist_lab::scenario::ControllerKind::Sta,
            label: "STA".into(),
            variation: [0.0; 5],
            metrics: Some(supertwist_lab::Metrics {
                ise: v,
                ..Default::default()
            }),
            diverged_time: None,
        })
        .collect();
    let refs: Vec<&StudyRow> = rows.iter().collect();
    let far: Vec<u64> = study::far_out(&refs).iter().map(|f| f.0).collect();
    assert_eq!(far, (92..100).collect::<Vec<u64>>());
}
