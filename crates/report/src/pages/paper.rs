//! What the paper prints: Table 2, the steady-state errors of section 5, which figure shows
//! what, and the claims its conclusions make, each tested against our numbers.

use supertwist_lab::metrics::Metrics;
use supertwist_lab::scenario::ControllerKind::{self, RbfSmc, RbfSta, Sta};
use supertwist_lab::text::format_value;

/// The paper's three controllers, as kinds and as the paper names them.
pub const PAPER_KINDS: [(ControllerKind, &str); 3] =
    [(Sta, "STA"), (RbfSmc, "RBF-SMC"), (RbfSta, "RBF-STA")];

/// The paper's Table 2, `(controller, joint, [control effort "J", "ISE", chattering
/// amplitude])`, with the digits the paper prints.
pub const PAPER_TABLE2: [(ControllerKind, usize, [&str; 3]); 6] = [
    (Sta, 1, ["0.2536", "0.0044", "0.1"]),
    (Sta, 2, ["2.1413", "0.0033", "0.3"]),
    (RbfSmc, 1, ["0.7093", "0.0036", "0.2"]),
    (RbfSmc, 2, ["2.5255", "0.0026", "0.17"]),
    (RbfSta, 1, ["0.1588", "0.0036", "0.04"]),
    (RbfSta, 2, ["1.8414", "0.0025", "0.015"]),
];

/// The paper's steady-state errors (section 5), degrees, as it prints them.
pub const PAPER_STEADY_ERROR: [(ControllerKind, usize, &str); 6] = [
    (Sta, 1, "0.41"),
    (Sta, 2, "0.38"),
    (RbfSmc, 1, "0.4"),
    (RbfSmc, 2, "0.39"),
    (RbfSta, 1, "0.4"),
    (RbfSta, 2, "0.38"),
];

/// Table 2's row of `controller` on `joint`, as printed.
pub(crate) fn paper_printed(controller: ControllerKind, joint: usize) -> Option<[&'static str; 3]> {
    PAPER_TABLE2
        .iter()
        .find(|r| r.0 == controller && r.1 == joint)
        .map(|r| r.2)
}

/// Table 2's row of `controller` on `joint`: effort, ISE, chattering amplitude.
pub(crate) fn paper_row(controller: ControllerKind, joint: usize) -> Option<(f64, f64, f64)> {
    let value = |s: &str| s.parse::<f64>().expect("the paper's numbers parse");
    paper_printed(controller, joint).map(|[e, i, c]| (value(e), value(i), value(c)))
}

pub(crate) fn paper_figure(kind: &str, controller: ControllerKind, joint: usize) -> Option<usize> {
    let base = match controller {
        Sta => 0,
        RbfSmc => 2,
        RbfSta => 4,
        _ => return None,
    };
    let first = if kind == "tracking" { 4 } else { 10 };
    (joint == 1 || joint == 2).then_some(first + base + joint - 1)
}

/// One of the paper's conclusions, tested on one joint.
#[derive(Clone, Debug)]
pub struct Claim {
    /// What the paper says.
    pub text: &'static str,
    /// Joint.
    pub joint: usize,
    /// Whether our numbers agree; `None` if a run is missing or diverged.
    pub holds: Option<bool>,
    /// The numbers behind it.
    pub detail: String,
}

/// The paper's claims, checked against `(joint, controller) → metrics`.
pub fn claims(metric: &dyn Fn(usize, ControllerKind) -> Option<Metrics>) -> Vec<Claim> {
    let mut out = vec![];
    for j in [1usize, 2] {
        let get = |kind: ControllerKind, key: &str| metric(j, kind).and_then(|m| m.get(key));
        let values = |key: &str| -> Option<[f64; 3]> {
            Some([get(Sta, key)?, get(RbfSmc, key)?, get(RbfSta, key)?])
        };
        let detail = |key: &str, v: Option<[f64; 3]>| match v {
            Some([a, b, c]) => format!(
                "{key}: STA {}, RBF-SMC {}, RBF-STA {}",
                format_value(a),
                format_value(b),
                format_value(c)
            ),
            None => format!("{key}: a run diverged"),
        };
        let lowest =
            |v: Option<[f64; 3]>, i: usize| v.map(|v| (0..3).all(|k| k == i || v[i] <= v[k]));
        let highest =
            |v: Option<[f64; 3]>, i: usize| v.map(|v| (0..3).all(|k| k == i || v[i] >= v[k]));
        let c = values("chattering_amplitude");
        out.push(Claim {
            text: "RBF-STA has the lowest chattering amplitude",
            joint: j,
            holds: lowest(c, 2),
            detail: detail("chattering_amplitude", c),
        });
        let e = values("control_effort");
        out.push(Claim {
            text: "RBF-STA needs the lowest control effort",
            joint: j,
            holds: lowest(e, 2),
            detail: detail("control_effort", e),
        });
        out.push(Claim {
            text: "RBF-SMC needs the highest control effort",
            joint: j,
            holds: highest(e, 1),
            detail: detail("control_effort", e),
        });
        let s = values("mse");
        out.push(Claim {
            text: "RBF-STA has the lowest ISE",
            joint: j,
            holds: lowest(s, 2),
            detail: detail("mse", s),
        });
        out.push(Claim {
            text: "STA has the highest ISE",
            joint: j,
            holds: highest(s, 0),
            detail: detail("mse", s),
        });
    }
    out
}

pub(crate) fn verdict(h: Option<bool>) -> &'static str {
    match h {
        Some(true) => "agrees",
        Some(false) => "does not agree",
        None => "cannot tell (a run diverged)",
    }
}
