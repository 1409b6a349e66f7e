//! The tables the command line prints.

use std::fmt::Write;
use supertwist_lab::RunResult;
use supertwist_lab::metrics::Metric;
use supertwist_lab::study::Summary;
use supertwist_lab::text::format_value;
use supertwist_lab::tune::TuneResult;
use supertwist_lab::verify::{Check, Status};

/// Columns of the terminal table: key, heading, decimals in scientific notation or fixed.
const COLUMNS: [(Metric, &str); 7] = [
    (Metric::Ise, "ISE"),
    (Metric::Mse, "MSE"),
    (Metric::ControlEffort, "effort"),
    (Metric::ChatteringAmplitude, "chatter"),
    (Metric::SteadyStateErrorDeg, "ss err deg"),
    (Metric::MaxAbsU, "max|u|"),
    (Metric::SlidingSup, "sup|zeta|"),
];

/// A fixed-width table of the main metrics, one line per run.
pub fn metrics_table(results: &[RunResult]) -> String {
    let mut out = String::new();
    let _ = write!(out, "{:<8} {:<18}", "joint", "controller");
    for (_, h) in COLUMNS {
        let _ = write!(out, " {h:>11}");
    }
    out.push('\n');
    for r in results {
        let _ = write!(out, "{:<8} {:<18}", r.joint, r.label);
        match (&r.metrics, r.outcome.diverged) {
            (_, Some(t)) => {
                let _ = write!(out, " diverged at t = {t:.3} s");
            }
            (Some(m), None) => {
                for (metric, _) in COLUMNS {
                    let _ = write!(out, " {:>11}", format_value(m.value(metric)));
                }
            }
            (None, None) => {
                let _ = write!(out, " no metrics");
            }
        }
        out.push('\n');
    }
    for r in results {
        let not_finite = supertwist_lab::results::run::not_finite_metrics(r);
        if !not_finite.is_empty() {
            let _ = writeln!(
                out,
                "joint {} {}: {} not finite (null in metrics.json): the run stayed below the \
                 divergence limit, but these sums overflowed or their window was never reached",
                r.joint,
                r.label,
                not_finite.join(", ")
            );
        }
    }
    out
}

/// The verification, one check at a time and nothing cut: its group, verdict and name, then
/// what was measured against what theory predicts, then what it shows (the qualifications
/// report.md gives, such as a bound held only on the known part of V(0)).
pub fn verify_table(checks: &[Check]) -> String {
    let mut out = String::new();
    for c in checks {
        let status = match c.status {
            Status::Pass => "pass",
            Status::Fail => "FAIL",
            Status::Info => "info",
        };
        let _ = writeln!(out, "{:<2} {status:<4}  {}", c.group, c.name);
        let _ = writeln!(
            out,
            "         measured {}; expected {}",
            c.measured, c.expected
        );
        if !c.detail.is_empty() {
            let _ = writeln!(out, "         {}", c.detail);
        }
    }
    out
}

/// A study's main lines: per controller and joint its runs, divergences and MSE.
pub fn study_lines(summary: &Summary) -> String {
    let mut out = String::new();
    for g in &summary.groups {
        let mse = g
            .metrics
            .iter()
            .find(|(k, _)| k == "mse")
            .and_then(|(_, s)| s.as_ref());
        let _ = write!(
            out,
            "joint {} {:<18} runs {:>6}  diverged {:>4}  mse mean {}  median {}",
            g.joint,
            g.label,
            g.runs,
            g.diverged.len(),
            mse.map_or("—".into(), |s| format_value(s.mean)),
            mse.map_or("—".into(), |s| format_value(s.median)),
        );
        if !g.far_out.is_empty() {
            let _ = write!(
                out,
                "  ran away {} (finished, ISE beyond P75 + 3 IQR)",
                g.far_out.len()
            );
        }
        out.push('\n');
    }
    out
}

/// A tune's result: per tuned controller and joint its cost before and after, and the values.
pub fn tune_lines(result: &TuneResult) -> String {
    let mut out = String::new();
    for t in &result.targets {
        let params: Vec<String> = t
            .target
            .params
            .iter()
            .zip(&t.best().values)
            .map(|(p, v)| format!("{} {}", p.key, format_value(*v)))
            .collect();
        let _ = writeln!(
            out,
            "joint {} {:<10} cost {} -> {}  ({})",
            t.target.joint,
            t.target.label,
            format_value(t.start().cost),
            format_value(t.best().cost),
            params.join(", ")
        );
    }
    out
}
