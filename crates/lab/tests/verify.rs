//! The checks of `supertwist verify`, as integration tests (shorter runs where a check is
//! slow): each measures what sliding-mode theory predicts.

use supertwist_lab::verify::{self, Check, Effort, Status};

fn assert_passes(checks: &[Check], want: usize) {
    assert_eq!(checks.len(), want, "{checks:#?}");
    for c in checks {
        assert_ne!(
            c.status,
            Status::Fail,
            "{}: measured {}, expected {}",
            c.name,
            c.measured,
            c.expected
        );
    }
    assert!(
        checks[0].figure.is_some(),
        "each check group draws a figure"
    );
}

#[test]
fn sliding_accuracy_is_order_ts_squared_for_sta_and_ts_for_smc() {
    assert_passes(&verify::sliding_accuracy(Effort::Quick), 2);
}

#[test]
fn unperturbed_sta_converges_in_finite_time_as_moreno_osorio_bound() {
    assert_passes(&verify::sta_convergence(Effort::Quick), 3);
}

#[test]
fn levant_differentiator_has_its_sampled_and_noisy_accuracy() {
    assert_passes(&verify::levant(Effort::Quick), 3);
}

#[test]
fn plant_oscillates_conserves_energy_and_rk4_has_order_four() {
    assert_passes(&verify::plant(Effort::Quick), 3);
}

/// With leakage (sigma > 0) the weight law is a contraction plus a bounded input, and the
/// bound on |W| is asserted. Without it (the paper's laws) theory bounds nothing: gradient laws
/// without leakage may drift (the classic failure of adaptive control under disturbance), so
/// those four runs are reported and cannot fail.
#[test]
fn leakage_keeps_the_adaptive_parameters_bounded() {
    let checks = verify::drift(Effort::Quick, 0).unwrap();
    assert_passes(&checks, 8);
    assert_eq!(
        checks.iter().filter(|c| c.status == Status::Pass).count(),
        4,
        "the sigma > 0 runs are checked"
    );
}

/// After every square-wave jump (4 per joint in `nominal`'s 20 s), rbf-sta's sliding variable
/// reaches its steady band in finite time, within the first half of the segment, and that band
/// is below a tenth of the jump's |zeta(0)|. The paper's bound (4.23) is reported beside: it
/// needs a term the simulation does not know, which only enlarges it.
#[test]
fn rbf_sta_converges_after_every_jump() {
    let checks = verify::paper_bound(Effort::Quick).unwrap();
    assert_passes(&checks, 8);
    assert!(
        checks.iter().all(|c| c.status == Status::Pass),
        "{checks:#?}"
    );
}

#[test]
fn log_slope_recovers_a_power_law() {
    let xs = [1.0, 2.0, 4.0, 8.0];
    let ys: Vec<f64> = xs.iter().map(|x: &f64| 3.0 * x.powf(1.5)).collect();
    assert!((verify::log_slope(&xs, &ys) - 1.5).abs() < 1e-12);
}
