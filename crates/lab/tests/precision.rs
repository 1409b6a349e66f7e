//! Controllers in f32 inside the f64 simulator (`--precision both`): on `paper` and
//! `nominal` every f32 twin completes where its f64 controller does, and moves the metrics by
//! no more than the bounds docs/precision.md states for each law.

use supertwist_lab::scenario::ControllerKind;
use supertwist_lab::{PrecisionChoice, RunResult, Source, run_all};

fn both(name: &str) -> Vec<RunResult> {
    let src = Source::builtin(name, &[])
        .unwrap()
        .with_precision(Some(PrecisionChoice::Both))
        .unwrap();
    let jobs = supertwist_lab::build(&src.spec, &src.origin, 0, &[]).unwrap();
    assert_eq!(
        jobs.len(),
        12,
        "{name}: two joints, three controllers, two precisions"
    );
    run_all(&jobs, false, 0)
}

/// `(f32 - f64) / |f64|`.
fn relative(single: f64, double: f64) -> f64 {
    (single - double) / double.abs()
}

#[test]
fn f32_controllers_stay_within_the_stated_bounds_of_f64() {
    for name in ["paper", "nominal"] {
        let results = both(name);
        let mut pairs = 0;
        for single in results.iter().filter(|r| r.label.ends_with(" (f32)")) {
            let label = single.label.trim_end_matches(" (f32)");
            let double = results
                .iter()
                .find(|r| r.joint == single.joint && r.label == label)
                .unwrap_or_else(|| panic!("{name}: no f64 twin of {}", single.label));
            let at = format!("{name}, joint {}, {label}", single.joint);
            let (Some(d), Some(s)) = (&double.metrics, &single.metrics) else {
                panic!(
                    "{at}: a run diverged ({:?}, {:?})",
                    double.outcome, single.outcome
                );
            };
            // Stated in docs/precision.md: STA to 2 % in every tracking and effort metric; the
            // RBF laws' tracking to 10 % (RBF-STA) and 25 % (RBF-SMC, the paper's chattering
            // baseline), their largest torque to 10 %.
            let (tracking, effort) = match single.controller {
                ControllerKind::Sta | ControllerKind::Smc => (0.02, 0.02),
                ControllerKind::RbfSta => (0.10, f64::INFINITY),
                _ => (0.25, f64::INFINITY),
            };
            for (metric, have, want, bound) in [
                ("ise", s.ise, d.ise, tracking),
                ("iae", s.iae, d.iae, tracking),
                ("control_effort", s.control_effort, d.control_effort, effort),
                ("max_abs_u", s.max_abs_u, d.max_abs_u, effort.min(0.10)),
            ] {
                let r = relative(have, want);
                assert!(
                    r.abs() <= bound,
                    "{at}: {metric} {have} in f32 against {want} in f64 ({:+.2} %, bound {} %)",
                    100.0 * r,
                    100.0 * bound
                );
            }
            // The steady-state error of a super-twisting loop is of order Ts² in either
            // precision: f32's rounding of theta (6e-8 rad at 1 rad) stays far below it.
            if single.controller == ControllerKind::Sta {
                assert!(
                    (s.steady_state_error_deg - d.steady_state_error_deg).abs() < 2e-3,
                    "{at}: steady-state error {} against {} degrees",
                    s.steady_state_error_deg,
                    d.steady_state_error_deg
                );
            }
            pairs += 1;
        }
        assert_eq!(pairs, 6, "{name}: every controller has its f32 twin");
    }
}

/// An f32 controller is not its f64 controller: the run's numbers differ (the test above
/// would pass vacuously if `precision` were ignored).
#[test]
fn f32_is_really_computed_in_f32() {
    let results = both("nominal");
    for single in results.iter().filter(|r| r.label.ends_with(" (f32)")) {
        let label = single.label.trim_end_matches(" (f32)");
        let double = results
            .iter()
            .find(|r| r.joint == single.joint && r.label == label)
            .unwrap();
        let (d, s) = (
            double.metrics.as_ref().unwrap(),
            single.metrics.as_ref().unwrap(),
        );
        assert_ne!(
            d.ise.to_bits(),
            s.ise.to_bits(),
            "joint {}, {label}: f32 gave f64's ISE bit for bit",
            single.joint
        );
    }
}

/// Refusals name the key: an open-loop signal has no f32, and a gain beyond f32's range is
/// named with its key path.
#[test]
fn precision_refusals_name_the_key() {
    let src = Source::builtin("paper", &["joints[0].controllers[0].lambda2=1e39".into()])
        .unwrap()
        .with_precision(Some(PrecisionChoice::F32))
        .unwrap();
    let err = supertwist_lab::build(&src.spec, &src.origin, 0, &[])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("joints[0].controllers[0].lambda2") && err.contains("f32"),
        "{err}"
    );
    let src = Source::builtin(
        "open-loop-chirp",
        &["joints[0].controllers[0].precision=\"f32\"".into()],
    )
    .unwrap();
    let err = supertwist_lab::build(&src.spec, &src.origin, 0, &[])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("precision") && err.contains("open-loop"),
        "{err}"
    );
}
