//! The page of a comparison: who wins, by how much, with what confidence.

use super::study::MAIN_METRICS;
use super::write_page;
use crate::document::Block;
use crate::figure::Figure;
use std::path::Path;
use supertwist_lab::LabError;
use supertwist_lab::compare::{Comparison, Verdict, metric_names};
use supertwist_lab::study::{Stats, StudyRow, Summary};
use supertwist_lab::text::format_value;
use supertwist_lab::tune::TuneResult;

/// `report.md`, `report.html` and the figures of a comparison, into `dir`: the tunes'
/// convergence and the study's figures.
pub fn write(
    dir: &Path,
    c: &Comparison,
    result: &TuneResult,
    summary: &Summary,
    rows: &[StudyRow],
) -> Result<(), LabError> {
    let mut figs: Vec<Figure> = vec![super::tune::convergence_figure(result)];
    figs.extend(super::study::figures(summary, rows));
    write_page(dir, "report.md", &document(c, result), &figs)
}

fn ci(s: &Stats) -> String {
    format!("{} {}", format_value(s.mean), s.interval_text())
}

/// The report of a comparison.
pub fn document(c: &Comparison, result: &TuneResult) -> Vec<Block> {
    let mut b = vec![
        Block::Heading(1, format!("supertwist compare: {}", c.scenario)),
        Block::Para(format!(
            "Every controller was tuned by CMA-ES with the same budget ({} evaluations per controller and joint) and the same cost, \
             `{}`, averaged over {} drawn plant(s) (seed {}). Then all versions ran a robustness study of {} runs (seed {}) on plants \
             the tune never saw, every version meeting the same drawn plant, disturbance and initial weights in each run. \
             \"{}\" are the file's own gains. Means are over the runs that did not diverge, with 95 % intervals (Student's t, mean ± t s/√n); \
             comparisons use the paired difference per run.",
            c.budget, c.cost, c.tune_plants, c.tune_seed, c.runs, c.study_seed, c.baseline
        )),
        Block::Heading(2, "Who wins".into()),
    ];
    let mut findings: Vec<String> = c.verdicts.iter().map(verdict).collect();
    if findings.is_empty() {
        findings.push("Fewer than two tuned controllers share a joint: nothing to rank.".into());
    }
    b.push(Block::List(findings));
    b.push(Block::Heading(
        2,
        format!("Tuned against {} gains", c.baseline),
    ));
    b.push(tuned_table(c, result));
    b.push(Block::Heading(
        2,
        format!("Table 2, as distributions over {} runs", c.runs),
    ));
    b.push(distributions_table(c));
    b.push(Block::Figure(
        "tune_convergence".into(),
        "The tunes: best cost so far against evaluations, on the tuning plants.".into(),
    ));
    for k in MAIN_METRICS {
        b.push(Block::Figure(
            format!("study_{k}"),
            format!(
                "{k} over the study's runs, every version (whiskers P5–P95, box P25–P75, median)."
            ),
        ));
    }
    b.push(Block::Para(
        "The study itself (every metric, paired differences of every pair) is in `study/summary.md`; the tunes (history, best \
         parameters, the tuned scenario) in `tune/`; the tuned scenario's own run, with the report's figures, in `tuned-run/report.html`."
            .into(),
    ));
    b
}

/// One verdict as a sentence: who has the lowest mean, and whom it is told apart from.
fn verdict(v: &Verdict) -> String {
    let shown: Vec<&(String, f64, Option<[f64; 2]>, bool)> =
        v.against.iter().filter(|a| a.3).collect();
    let not: Vec<&(String, f64, Option<[f64; 2]>, bool)> =
        v.against.iter().filter(|a| !a.3).collect();
    let mut s = format!(
        "joint {}, `{}`: tuned {} has the lowest mean",
        v.joint, v.metric, v.lowest
    );
    if !shown.is_empty() {
        s += &format!(
            "; lower than {} (paired differences {})",
            shown
                .iter()
                .map(|a| a.0.as_str())
                .collect::<Vec<_>>()
                .join(" and "),
            shown
                .iter()
                .map(|a| match a.2 {
                    Some([lo, hi]) => format!(
                        "{} [{}, {}]",
                        format_value(a.1),
                        format_value(lo),
                        format_value(hi)
                    ),
                    None => format_value(a.1),
                })
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if !not.is_empty() {
        s += &format!(
            "; not told apart from {} (intervals {})",
            not.iter()
                .map(|a| a.0.as_str())
                .collect::<Vec<_>>()
                .join(" and "),
            not.iter()
                .map(|a| match a.2 {
                    Some([lo, hi]) => {
                        format!("[{}, {}] hold 0", format_value(lo), format_value(hi))
                    }
                    None => "none: one run".into(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    s + "."
}

/// Each tuned controller: its parameters and cost before and after, and the study's paired
/// difference of cost.
fn tuned_table(c: &Comparison, result: &TuneResult) -> Block {
    let rows = result
        .targets
        .iter()
        .map(|t| {
            let cost_d = c
                .improvements
                .iter()
                .find(|i| i.0 == t.target.joint && i.1 == t.target.label && i.2 == "cost")
                .and_then(|i| i.3.as_ref());
            vec![
                t.target.joint.to_string(),
                t.target.label.clone(),
                t.target
                    .params
                    .iter()
                    .zip(&t.start().values)
                    .zip(&t.best().values)
                    .map(|((p, a), b)| format!("{} {} → {}", p.key, format_value(*a), p.show(*b)))
                    .collect::<Vec<_>>()
                    .join(", "),
                format!(
                    "{} → {}",
                    format_value(t.start().cost),
                    format_value(t.best().cost)
                ),
                cost_d.map_or("—".into(), |d| {
                    format!(
                        "{} {}{}",
                        format_value(d.mean),
                        d.interval_text(),
                        if d.below_zero() {
                            ": tuned lower"
                        } else if d.above_zero() {
                            ": tuned higher"
                        } else {
                            ": not told apart"
                        }
                    )
                }),
            ]
        })
        .collect();
    Block::Table(
        [
            "joint".to_string(),
            "controller".to_string(),
            format!("parameters ({} → tuned)", c.baseline),
            format!("tune cost ({} → tuned, tuning plants)", c.baseline),
            format!("study cost, tuned − {} (paired, unseen plants)", c.baseline),
        ]
        .to_vec(),
        rows,
    )
}

/// Every version's metrics over the study's runs, with 95 % intervals.
fn distributions_table(c: &Comparison) -> Block {
    let mut header: Vec<String> = ["joint", "controller", "diverged"]
        .map(String::from)
        .to_vec();
    header.extend(metric_names().iter().map(|k| k.to_string()));
    let rows = c
        .entries
        .iter()
        .map(|e| {
            let mut r = vec![e.joint.to_string(), e.label.clone(), e.diverged.to_string()];
            r.extend(metric_names().iter().map(|k| {
                e.metrics
                    .get(*k)
                    .and_then(|s| s.as_ref())
                    .map_or("—".into(), ci)
            }));
            r
        })
        .collect();
    Block::Table(header, rows)
}
