//! The metrics as a table for the terminal.

use crate::runner::RunResult;
use std::fmt::Write;

/// Columns of the terminal table: key, heading, decimals in scientific notation or fixed.
const COLUMNS: [(&str, &str); 7] = [
    ("ise", "ISE"),
    ("mse", "MSE"),
    ("control_effort", "effort"),
    ("chattering_amplitude", "chatter"),
    ("steady_state_error_deg", "ss err deg"),
    ("max_abs_u", "max|u|"),
    ("sliding_sup", "sup|zeta|"),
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
                let entries = m.entries();
                for (key, _) in COLUMNS {
                    let v = entries
                        .iter()
                        .find(|(k, _)| *k == key)
                        .map_or(f64::NAN, |e| e.1);
                    let _ = write!(out, " {:>11}", format_value(v));
                }
            }
            (None, None) => {
                let _ = write!(out, " no metrics");
            }
        }
        out.push('\n');
    }
    out
}

/// Four significant digits, fixed where that reads well, scientific otherwise.
pub fn format_value(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (0.01..10_000.0).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.3e}")
    }
}
