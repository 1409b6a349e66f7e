//! The page of a tune: `summary.md` and `report.html`, with the convergence figure.

use super::write_page;
use crate::document::Block;
use crate::figure::{Figure, PALETTE, Panel, Series};
use std::path::Path;
use supertwist_lab::LabError;
use supertwist_lab::text::format_value;
use supertwist_lab::tune::{TargetResult, TuneResult};

/// `summary.md`, `report.html` and the convergence figure of a tune, into `dir`; for a tune
/// that was stopped, a `summary.md` that says how far it got and how to resume it.
pub fn write(dir: &Path, result: &TuneResult) -> Result<(), LabError> {
    if result.complete {
        return write_page(
            dir,
            "summary.md",
            &document(result),
            &[convergence_figure(result)],
        );
    }
    let p = dir.join("summary.md");
    let text = format!(
        "# supertwist tune: {} (stopped)\n\nStopped after {} evaluations of {} controller(s) \
         at up to {} evaluations each. `supertwist tune ... --resume --out DIR` continues it \
         from `history.csv` and ends where an uninterrupted tune would.\n",
        result.scenario,
        result.evaluations(),
        result.targets.len(),
        result.budget
    );
    std::fs::write(&p, text).map_err(LabError::io(&p))
}

/// The convergence figure: best cost so far against evaluations, a panel per joint.
pub fn convergence_figure(result: &TuneResult) -> Figure {
    let mut joints: Vec<usize> = result.targets.iter().map(|t| t.target.joint).collect();
    joints.dedup();
    let panels: Vec<Panel> = joints
        .iter()
        .map(|&j| {
            let mine: Vec<&TargetResult> = result
                .targets
                .iter()
                .filter(|t| t.target.joint == j)
                .collect();
            let positive = mine.iter().all(|t| t.history.iter().all(|e| e.cost > 0.0));
            let series = mine
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    let mut best = f64::INFINITY;
                    let points = t
                        .history
                        .iter()
                        .map(|e| {
                            best = best.min(e.cost);
                            ((e.index + 1) as f64, best)
                        })
                        .collect();
                    Series::line(t.target.label.clone(), points, PALETTE[i % PALETTE.len()])
                })
                .collect();
            Panel {
                title: format!("joint {j}: best cost so far"),
                x_label: "evaluations".into(),
                y_label: "cost".into(),
                series,
                log_y: positive,
                ..Panel::default()
            }
        })
        .collect();
    Figure {
        name: "tune_convergence".into(),
        caption: format!(
            "Best cost so far against evaluations (cost \"{}\", mean over {} plant(s)); evaluation 1 is the file's own values.",
            result.cost, result.plants
        ),
        columns: panels.len().min(2),
        panels,
        ..Figure::single("tune_convergence", "", Panel::default())
    }
}

/// The summary of a tune, as report blocks.
pub fn document(result: &TuneResult) -> Vec<Block> {
    let mut b = vec![
        Block::Heading(1, format!("supertwist tune: {}", result.scenario)),
        Block::Para(format!(
            "CMA-ES with IPOP restarts, {} evaluations per controller (the first is the file's own values), seed {}. A candidate's \
             cost is `{}` averaged over {} plant(s); a diverged run costs {}.",
            result.budget,
            result.seed,
            result.cost,
            result.plants,
            format_value(result.diverged_penalty)
        )),
    ];
    let rows = result
        .targets
        .iter()
        .map(|t| {
            let (s, e) = (t.start(), t.best());
            vec![
                t.target.joint.to_string(),
                t.target.label.clone(),
                format_value(s.cost),
                format_value(e.cost),
                if s.cost > 0.0 {
                    format!("{:.1} %", 100.0 * (1.0 - e.cost / s.cost))
                } else {
                    "—".into()
                },
                format!("{} of {}", e.index + 1, t.history.len()),
                t.history
                    .iter()
                    .filter(|e| e.diverged > 0)
                    .count()
                    .to_string(),
                t.target
                    .params
                    .iter()
                    .zip(&s.values)
                    .zip(&e.values)
                    .map(|((p, a), b)| format!("{} {} → {}", p.key, format_value(*a), p.show(*b)))
                    .collect::<Vec<_>>()
                    .join(", "),
            ]
        })
        .collect();
    b.push(Block::Table(
        [
            "joint",
            "controller",
            "cost, file's values",
            "best cost",
            "lower by",
            "best found at",
            "candidates with a diverged plant",
            "parameters (file → tuned)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    ));
    b.push(Block::Figure(
        "tune_convergence".into(),
        "Best cost so far against evaluations.".into(),
    ));
    b.push(Block::Para(
        "A tuned value marked \"at min\" or \"at max\" lies on its bound: the cost would go lower past it, so the range, not \
         the controller, decided it."
            .into(),
    ));
    b
}
