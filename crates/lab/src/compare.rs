//! `supertwist compare`: every controller tuned under the same budget and cost, then a
//! robustness study of the tuned gains beside the file's own, on plants the tune never saw,
//! with every version of every controller meeting the same draws (common random numbers).

use crate::error::LabError;
use crate::figures::Figure;
use crate::report::Block;
use crate::scenario::*;
use crate::study::{self, Stats, Study, StudyMeta, StudyRow, Summary, stats};
use crate::table::format_value;
use crate::tune::{Cost, TuneResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The file that marks a directory as a `supertwist compare` output.
pub const COMPARE_MARKER: &str = "compare.json";

/// The metrics a comparison reads, after the cost: the paper's Table 2 (control effort,
/// ISE, chattering) and the steady-state error.
pub const COMPARED: [&str; 5] = [
    "control_effort",
    "ise",
    "chattering_amplitude",
    "steady_state_error_deg",
    "max_abs_u",
];

/// The label of a controller's version in the comparison.
pub fn version_label(label: &str, version: &str) -> String {
    format!("{label} ({version})")
}

/// The study scenario: on each joint, every tuned controller twice (the file's gains,
/// labelled `baseline`, and the tuned ones), every other controller once.
pub fn combined(
    original: &Scenario,
    tuned: &Scenario,
    result: &TuneResult,
    baseline: &str,
) -> Scenario {
    let mut s = original.clone();
    s.tune = None;
    for (ji, joint) in s.joints.iter_mut().enumerate() {
        let mut controllers = vec![];
        for (ci, c) in original.joints[ji].controllers.iter().enumerate() {
            if !result.tunes(ji + 1, ci) {
                controllers.push(c.clone());
                continue;
            }
            let label = c.label();
            let mut given = c.clone();
            given.label = Some(version_label(&label, baseline));
            let mut better = tuned.joints[ji].controllers[ci].clone();
            better.label = Some(version_label(&label, "tuned"));
            controllers.push(given);
            controllers.push(better);
        }
        joint.controllers = controllers;
    }
    s
}

/// One version of one controller on one joint, over the study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// Joint.
    pub joint: usize,
    /// Label in the study.
    pub label: String,
    /// The controller's own label.
    pub controller: String,
    /// `tuned`, the baseline's name, or `untuned`.
    pub version: String,
    /// Runs that diverged.
    pub diverged: usize,
    /// The cost per run (over the runs that did not diverge), then [`COMPARED`].
    pub metrics: BTreeMap<String, Option<Stats>>,
}

/// A finding: on `joint`, for `metric`, who has the lowest mean and against whom the
/// paired interval shows it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Joint.
    pub joint: usize,
    /// Metric (or `cost`).
    pub metric: String,
    /// The tuned controller with the lowest mean.
    pub lowest: String,
    /// The others: `(label, mean of lowest − other, 95 % interval (none for one run), shown)`.
    pub against: Vec<(String, f64, Option<[f64; 2]>, bool)>,
}

/// `compare.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Scenario.
    pub scenario: String,
    /// Cost.
    pub cost: String,
    /// Budget per controller and joint.
    pub budget: u64,
    /// Tune seed.
    pub tune_seed: u64,
    /// Plants per tune candidate.
    pub tune_plants: u64,
    /// Study runs.
    pub runs: u64,
    /// Study seed.
    pub study_seed: u64,
    /// Name of the file's own gains.
    pub baseline: String,
    /// Per version.
    pub entries: Vec<Entry>,
    /// Among the tuned controllers, per joint and metric.
    pub verdicts: Vec<Verdict>,
    /// Tuned against the file's gains, per controller: `(joint, controller, metric, paired
    /// difference tuned − baseline)`.
    pub improvements: Vec<(usize, String, String, Option<Stats>)>,
}

/// The value of `metric` (or `cost`) in a row; `None` if the run diverged.
fn value(row: &StudyRow, metric: &str, cost: &Cost) -> Option<f64> {
    let m = row.metrics.as_ref()?;
    if metric == "cost" {
        Some(cost.of(m))
    } else {
        m.get(metric)
    }
}

fn metric_names() -> Vec<&'static str> {
    std::iter::once("cost").chain(COMPARED).collect()
}

fn paired(
    rows: &[StudyRow],
    joint: usize,
    a: &str,
    b: &str,
    metric: &str,
    cost: &Cost,
) -> Option<Stats> {
    study::paired_difference(rows, joint, a, b, &|r| value(r, metric, cost), true)
}

/// Reads the study of [`combined`] as a comparison.
pub fn compare(
    result: &TuneResult,
    original: &Scenario,
    baseline: &str,
    meta: &StudyMeta,
    rows: &[StudyRow],
) -> Comparison {
    let cost = Cost::parse(&result.cost, "tune", "tune.cost").expect("parsed when the tune began");
    let mut entries = vec![];
    for (ji, joint) in original.joints.iter().enumerate() {
        for (ci, c) in joint.controllers.iter().enumerate() {
            let label = c.label();
            let versions: Vec<(String, String)> = if result.tunes(ji + 1, ci) {
                vec![
                    (version_label(&label, baseline), baseline.to_string()),
                    (version_label(&label, "tuned"), "tuned".to_string()),
                ]
            } else {
                vec![(label.clone(), "untuned".to_string())]
            };
            for (l, version) in versions {
                let mine: Vec<&StudyRow> = rows
                    .iter()
                    .filter(|r| r.joint == ji + 1 && r.label == l)
                    .collect();
                if mine.is_empty() {
                    continue;
                }
                let metrics = metric_names()
                    .into_iter()
                    .map(|k| {
                        let v: Vec<f64> = mine.iter().filter_map(|r| value(r, k, &cost)).collect();
                        (k.to_string(), stats(&v, true))
                    })
                    .collect();
                entries.push(Entry {
                    joint: ji + 1,
                    label: l,
                    controller: label.clone(),
                    version,
                    diverged: mine.iter().filter(|r| r.diverged_time.is_some()).count(),
                    metrics,
                });
            }
        }
    }
    let mut verdicts = vec![];
    let mut joints: Vec<usize> = entries.iter().map(|e| e.joint).collect();
    joints.dedup();
    for &j in &joints {
        let contenders: Vec<&Entry> = entries
            .iter()
            .filter(|e| e.joint == j && e.version != baseline)
            .collect();
        if contenders.len() < 2 {
            continue;
        }
        for k in metric_names() {
            let mean = |e: &Entry| e.metrics.get(k).and_then(|s| s.as_ref()).map(|s| s.mean);
            let Some(best) = contenders
                .iter()
                .filter(|e| mean(e).is_some())
                .min_by(|a, b| mean(a).unwrap().total_cmp(&mean(b).unwrap()))
            else {
                continue;
            };
            let against = contenders
                .iter()
                .filter(|e| e.label != best.label)
                .filter_map(|e| {
                    let d = paired(rows, j, &best.label, &e.label, k, &cost)?;
                    Some((e.controller.clone(), d.mean, d.ci95, d.below_zero()))
                })
                .collect();
            verdicts.push(Verdict {
                joint: j,
                metric: k.to_string(),
                lowest: best.controller.clone(),
                against,
            });
        }
    }
    let mut improvements = vec![];
    for t in &result.targets {
        let label = &t.target.label;
        for k in metric_names() {
            improvements.push((
                t.target.joint,
                label.clone(),
                k.to_string(),
                paired(
                    rows,
                    t.target.joint,
                    &version_label(label, "tuned"),
                    &version_label(label, baseline),
                    k,
                    &cost,
                ),
            ));
        }
    }
    Comparison {
        scenario: original.name.clone(),
        cost: result.cost.clone(),
        budget: result.budget,
        tune_seed: result.seed,
        tune_plants: result.plants,
        runs: meta.completed.len() as u64,
        study_seed: meta.seed,
        baseline: baseline.to_string(),
        entries,
        verdicts,
        improvements,
    }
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
    let mut findings = vec![];
    for v in &c.verdicts {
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
        findings.push(s + ".");
    }
    if findings.is_empty() {
        findings.push("Fewer than two tuned controllers share a joint: nothing to rank.".into());
    }
    b.push(Block::List(findings));

    b.push(Block::Heading(
        2,
        format!("Tuned against {} gains", c.baseline),
    ));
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
    b.push(Block::Table(
        [
            "joint".to_string(),
            "controller".to_string(),
            format!("parameters ({} → tuned)", c.baseline),
            format!("tune cost ({} → tuned, tuning plants)", c.baseline),
            format!("study cost, tuned − {} (paired, unseen plants)", c.baseline),
        ]
        .to_vec(),
        rows,
    ));

    b.push(Block::Heading(
        2,
        format!("Table 2, as distributions over {} runs", c.runs),
    ));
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
    b.push(Block::Table(header, rows));
    b.push(Block::Figure(
        "tune_convergence".into(),
        "The tunes: best cost so far against evaluations, on the tuning plants.".into(),
    ));
    for k in study::MAIN_METRICS {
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

/// Writes `compare.json`, `report.md`, `report.html` and the figures into `dir`.
pub fn write_into(
    dir: &Path,
    c: &Comparison,
    result: &TuneResult,
    summary: &Summary,
    rows: &[StudyRow],
) -> Result<(), LabError> {
    let put = |name: &str, body: String| {
        let p = dir.join(name);
        std::fs::write(&p, body).map_err(LabError::io(&p))
    };
    put(
        COMPARE_MARKER,
        serde_json::to_string_pretty(c).expect("serializes") + "\n",
    )?;
    let mut figs: Vec<Figure> = vec![crate::tune::convergence_figure(result)];
    figs.extend(study::figures(summary, rows));
    crate::report::write_page(dir, "report.md", &document(c, result), &figs)
}

/// Prepares the study of [`combined`] for `runs` runs (default the `[study]` section's).
pub fn study_of(
    combined: &Scenario,
    origin: &str,
    runs: Option<u64>,
    seed: Option<u64>,
) -> Result<Study, LabError> {
    if combined.study.is_none() {
        return Err(LabError::Invalid {
            origin: origin.to_string(),
            path: "study".into(),
            message: "compare runs a robustness study of the tuned gains: the scenario needs a [study] section".into(),
        });
    }
    Study::new(combined, origin, runs, seed, false)
}
