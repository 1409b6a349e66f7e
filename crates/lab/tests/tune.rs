//! Tuning: the tuner finds a known optimum, gives the same result for any thread count, its
//! tuned scenario reproduces the reported cost, and bad `[tune]` settings are errors that
//! name their key.

use supertwist_lab::compare;
use supertwist_lab::study::shard_runs;
use supertwist_lab::tune::{Tune, TuneResult, tuned_scenario};
use supertwist_lab::{BUILTINS, apply_overrides, parse_scenario};

const DOUBLE_INTEGRATOR: &str = include_str!("../../../scenarios/double-integrator.toml");

/// The double integrator's STA alone, its slope `k` tuned for a pure ISE cost.
fn slope_problem(extra: &str) -> String {
    let text = apply_overrides(DOUBLE_INTEGRATOR, "t", &["duration=3.0".into()]).unwrap();
    // The STA alone is tuned; the SMC keeps its gains.
    format!(
        "{text}\n[tune]\ncost = \"ise\"\n{extra}\n[tune.params.sta]\nk = {{ min = 0.5, max = 6.0, scale = \"log\" }}\n"
    )
}

fn fair(sets: &[&str]) -> (String, supertwist_lab::Scenario) {
    let text = BUILTINS
        .iter()
        .find(|b| b.name == "paper-fair")
        .unwrap()
        .toml;
    let mut all: Vec<String> = vec!["duration=2.0".into(), "tune.plants=2".into()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let text = apply_overrides(text, "t", &all).unwrap();
    let s = parse_scenario(&text, "t").unwrap();
    (text, s)
}

#[test]
fn finds_the_best_slope_on_its_bound() {
    let text = slope_problem("");
    let s = parse_scenario(&text, "di").unwrap();
    // On the sliding surface e decays as exp(-k t), so ISE falls with k until reaching the
    // surface (at the fixed lambda1, lambda2) takes longer than sliding saves (near k = 9
    // here); the sweep confirms ISE falls over the whole range before the tuner is asked.
    let t = Tune::new(&s, "di", Some(1), None).unwrap();
    assert_eq!(t.targets.len(), 1, "the STA alone");
    let mut previous = f64::INFINITY;
    for k in [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0] {
        let swept =
            apply_overrides(&text, "di", &[format!("joints[0].controllers[0].k={k}")]).unwrap();
        let st = parse_scenario(&swept, "di").unwrap();
        let cost = Tune::new(&st, "di", Some(1), None)
            .unwrap()
            .run(1, &|| {})
            .targets[0]
            .best()
            .cost;
        assert!(
            cost < previous,
            "ISE must fall with k: {cost} at k = {k}, {previous} before"
        );
        previous = cost;
    }
    let r = Tune::new(&s, "di", Some(40), Some(3))
        .unwrap()
        .run(0, &|| {});
    let best = r.targets[0].best();
    assert_eq!(
        best.values,
        vec![6.0],
        "the optimum is the upper bound, reached exactly"
    );
    assert!((best.cost - previous).abs() <= 1e-12 * previous);
    assert_eq!(r.targets[0].history.len(), 40);
}

#[test]
fn same_seed_same_result_for_any_thread_count() {
    let (_, s) = fair(&["tune.budget=10"]);
    let t = Tune::new(&s, "t", None, None).unwrap();
    assert_eq!(t.plants(), 2);
    let one = t.run(1, &|| {});
    let two = t.run(2, &|| {});
    assert_eq!(one, two);
    let other = Tune::new(&s, "t", None, Some(99)).unwrap().run(2, &|| {});
    assert_ne!(one.targets[0].history, other.targets[0].history);
    for target in &one.targets {
        assert_eq!(target.history.len(), 10);
        // Never worse than the file's own values, which are evaluated first.
        assert!(target.best().cost <= target.start().cost);
    }
}

fn reproduce(text: &str, result: &TuneResult) {
    let tuned = tuned_scenario(text, "t", result).unwrap();
    let s = parse_scenario(&tuned, "tuned").unwrap();
    let again = Tune::new(&s, "tuned", Some(1), None)
        .unwrap()
        .run(0, &|| {});
    for (a, b) in result.targets.iter().zip(&again.targets) {
        assert_eq!(b.start().values, a.best().values);
        assert!(
            (b.start().cost - a.best().cost).abs() <= 1e-12 * a.best().cost.abs(),
            "{}: {} reported, {} from the tuned file",
            a.target.label,
            a.best().cost,
            b.start().cost
        );
    }
}

#[test]
fn the_tuned_scenario_reproduces_the_reported_cost() {
    let (text, s) = fair(&["tune.budget=12", "tune.joints=[2]"]);
    let r = Tune::new(&s, "t", None, None).unwrap().run(0, &|| {});
    assert_eq!(r.targets.len(), 3);
    assert!(r.targets.iter().all(|t| t.target.joint == 2));
    reproduce(&text, &r);
    let di = slope_problem("");
    let s = parse_scenario(&di, "di").unwrap();
    reproduce(
        &di,
        &Tune::new(&s, "di", Some(15), None).unwrap().run(0, &|| {}),
    );
}

#[test]
fn compare_meets_every_version_with_the_same_draws() {
    let (text, s) = fair(&["tune.budget=4", "study.runs=3"]);
    let r = Tune::new(&s, "t", None, None).unwrap().run(0, &|| {});
    let tuned = parse_scenario(&tuned_scenario(&text, "t", &r).unwrap(), "tuned").unwrap();
    let both = compare::combined(&s, &tuned, &r, "paper");
    assert_eq!(both.joints[0].controllers.len(), 6);
    let st = compare::study_of(&both, "t", None, None).unwrap();
    let runs = shard_runs(st.runs, None);
    let rows = st.execute(&runs, 0, &|| {}, &|| false).unwrap();
    assert_eq!(rows.len(), 3 * 12);
    // The two versions of a controller differ only in gains: the same drawn plant.
    for run in 0..3 {
        let of = |label: &str| {
            rows.iter()
                .find(|r| r.run == run && r.joint == 1 && r.label == label)
                .unwrap()
                .variation
        };
        assert_eq!(of("STA (paper)"), of("STA (tuned)"));
        assert_eq!(of("STA (paper)"), of("RBF-STA (tuned)"));
    }
    let c = compare::compare(&r, &s, "paper", &st.meta(runs, None), &rows);
    assert_eq!(c.entries.len(), 12);
    // One verdict per joint and metric (cost and the compared ones).
    assert_eq!(c.verdicts.len(), 2 * (1 + compare::COMPARED.len()));
    for v in &c.verdicts {
        assert_eq!(v.against.len(), 2);
        let lowest = c
            .entries
            .iter()
            .find(|e| e.joint == v.joint && e.controller == v.lowest && e.version == "tuned")
            .unwrap();
        let mean = |e: &compare::Entry| e.metrics[&v.metric].as_ref().unwrap().mean;
        for e in c
            .entries
            .iter()
            .filter(|e| e.joint == v.joint && e.version == "tuned")
        {
            assert!(mean(lowest) <= mean(e));
        }
    }
}

#[test]
fn bad_tune_settings_name_their_key() {
    let cases = [
        (
            "tune.cost=\"ise + mse*ise\"",
            "t: tune.cost: ",
            "two metrics",
        ),
        (
            "tune.cost=\"ise + efort\"",
            "t: tune.cost: ",
            "not a metric",
        ),
        ("tune.budget=0", "t: tune.budget: ", "from 1"),
        ("tune.plants=0", "t: tune.plants: ", "from 1"),
        ("tune.initial_step=2", "t: tune.initial_step: ", "(0, 1]"),
        (
            "tune.params.sta.lamda1={min=1,max=2}",
            "t: tune.params.sta.lamda1: ",
            "did you mean 'lambda1'",
        ),
        (
            "tune.params.sta.K={min=1,max=2}",
            "t: tune.params.sta.K: ",
            "has no 'K'",
        ),
        (
            "tune.params.sta.k={min=0,max=2,scale=\"log\"}",
            "t: tune.params.sta.k.min: ",
            "min > 0",
        ),
        (
            "tune.params.sta.k={min=3,max=2}",
            "t: tune.params.sta.k: ",
            "min < max",
        ),
        (
            "tune.params.lqr.k={min=1,max=2}",
            "t: tune.params.lqr: ",
            "matches no controller",
        ),
        ("tune.joints=[3]", "t: tune.joints: ", "does not exist"),
        (
            "tune.params.rbf-sta.width={min=0.0001,max=2}",
            "t: tune.params.rbf-sta.width: ",
            "does not make a valid controller",
        ),
    ];
    for (set, prefix, needle) in cases {
        let (_, s) = fair(&[set]);
        let e = Tune::new(&s, "t", None, None).unwrap_err();
        let msg = e.to_string();
        assert!(e.is_usage());
        assert!(
            msg.starts_with(prefix) && msg.contains(needle),
            "{set}: {msg}"
        );
    }
    // Drawing plants needs a [study].
    let s = parse_scenario(&slope_problem("plants = 3"), "di").unwrap();
    let msg = Tune::new(&s, "di", None, None).unwrap_err().to_string();
    assert!(
        msg.starts_with("di: tune.plants: ") && msg.contains("[study]"),
        "{msg}"
    );
}

/// A tune stopped part-way (as Ctrl-C or SIGTERM stop it) keeps its whole evaluations, and
/// resumed from its folder ends exactly where the uninterrupted tune does: the optimizer is
/// deterministic and the recorded costs are replayed, not simulated again.
#[test]
fn a_stopped_tune_resumes_to_the_uninterrupted_result() {
    use supertwist_lab::results::folder::{Destination, Kind, Origin};
    use supertwist_lab::results::tune::{read_history, write};
    let (text, s) = fair(&["tune.budget=24"]);
    let t = Tune::new(&s, "t", None, None).unwrap();
    let full = t.run(2, &|| {});
    assert!(full.complete);
    let done = std::sync::atomic::AtomicUsize::new(0);
    let count = || {
        done.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    };
    let stop = || done.load(std::sync::atomic::Ordering::SeqCst) >= 30;
    let part = t.run_with(2, &count, &stop, &[]).unwrap();
    assert!(!part.complete);
    assert!(part.evaluations() >= 30 && part.evaluations() < full.evaluations());
    // Removed when the test ends, also when it fails.
    let scratch_dir = tempfile::tempdir().unwrap();
    let dir = scratch_dir.path().join("supertwist-tune-resume");
    let claim = || Destination::claim(&dir, Origin::new(Kind::Tune, "t", &[]), false).unwrap();
    claim()
        .write(|tmp| write(tmp, &s, &text, "t", &part))
        .unwrap();
    let recorded = read_history(&dir, &t).unwrap();
    assert_eq!(
        recorded.iter().map(Vec::len).sum::<usize>(),
        part.evaluations()
    );
    let resumed = t.run_with(2, &|| {}, &|| false, &recorded).unwrap();
    assert!(resumed.complete);
    assert_eq!(resumed.targets.len(), full.targets.len());
    for (a, b) in resumed.targets.iter().zip(&full.targets) {
        assert_eq!(a.history.len(), b.history.len());
        for (x, y) in a.history.iter().zip(&b.history) {
            assert_eq!(
                (&x.values, x.cost.to_bits(), x.generation),
                (&y.values, y.cost.to_bits(), y.generation)
            );
        }
    }
    // Another tune's folder is refused.
    let (_, other) = fair(&["tune.budget=24", "tune.seed=99"]);
    let o = Tune::new(&other, "t", None, None).unwrap();
    assert!(
        read_history(&dir, &o)
            .unwrap_err()
            .to_string()
            .contains("another tune")
    );
}

/// A stop at any moment, even before the first evaluation ends, keeps what was evaluated
/// (possibly nothing), never panics, and resumes to the uninterrupted result: each stop point
/// from 0 to a few evaluations in is tried.
#[test]
fn a_tune_stopped_before_its_first_evaluations_resumes() {
    use supertwist_lab::results::folder::{Destination, Kind, Origin};
    use supertwist_lab::results::tune::{read_history, write};
    let (text, s) = fair(&["tune.budget=12"]);
    let t = Tune::new(&s, "t", None, None).unwrap();
    let full = t.run(1, &|| {});
    for after in [0, 1, 2, 7] {
        let done = std::sync::atomic::AtomicUsize::new(0);
        let count = || {
            done.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        };
        let stop = || done.load(std::sync::atomic::Ordering::SeqCst) >= after;
        let part = t.run_with(1, &count, &stop, &[]).unwrap();
        assert!(!part.complete, "stopped after {after}");
        assert!(part.evaluations() >= after, "stopped after {after}");
        let scratch_dir = tempfile::tempdir().unwrap();
        let dir = scratch_dir.path().join("stopped");
        Destination::claim(&dir, Origin::new(Kind::Tune, "t", &[]), false)
            .unwrap()
            .write(|tmp| write(tmp, &s, &text, "t", &part))
            .unwrap();
        let recorded = read_history(&dir, &t).unwrap();
        let resumed = t.run_with(1, &|| {}, &|| false, &recorded).unwrap();
        assert!(resumed.complete);
        assert_eq!(resumed.evaluations(), full.evaluations(), "after {after}");
        for (a, b) in resumed.targets.iter().zip(&full.targets) {
            let costs = |h: &[supertwist_lab::tune::Evaluation]| {
                h.iter().map(|e| e.cost.to_bits()).collect::<Vec<_>>()
            };
            assert_eq!(costs(&a.history), costs(&b.history), "after {after}");
        }
    }
}
