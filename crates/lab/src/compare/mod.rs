//! `supertwist compare`: every controller tuned under the same budget and cost, then a
//! robustness study of the tuned gains beside the file's own, on plants the tune never saw,
//! with every version of every controller meeting the same draws (common random numbers).

use crate::error::LabError;
use crate::scenario::*;
use crate::study::{self, Stats, Study, StudyMeta, StudyRow, stats};

use crate::metrics::Metric;
use crate::tune::{Cost, TuneResult};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The metrics a comparison reads, after the cost: the paper's Table 2 (control effort,
/// ISE, chattering) and the steady-state error.
pub const COMPARED: [Metric; 5] = [
    Metric::ControlEffort,
    Metric::Ise,
    Metric::ChatteringAmplitude,
    Metric::SteadyStateErrorDeg,
    Metric::MaxAbsU,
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
    pub improvements: Vec<Improvement>,
}

/// `(joint, controller, metric, paired difference tuned − baseline)`.
pub type Improvement = (usize, String, String, Option<Stats>);

/// The value of `metric` (or `cost`) in a row; `None` if the run diverged.
fn value(row: &StudyRow, metric: &str, cost: &Cost) -> Option<f64> {
    let m = row.metrics.as_ref()?;
    if metric == "cost" {
        Some(cost.of(m))
    } else {
        m.get(metric)
    }
}

/// `cost`, then [`COMPARED`]: every metric a comparison reads.
pub fn metric_names() -> Vec<&'static str> {
    std::iter::once("cost")
        .chain(COMPARED.map(Metric::name))
        .collect()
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
    let entries = entries(result, original, baseline, rows);
    let verdicts = verdicts(&entries, baseline, rows, &result.cost);
    let improvements = improvements(result, baseline, rows);
    Comparison {
        scenario: original.name.clone(),
        cost: result.cost.text.clone(),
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

/// Every version of every controller of `original`, with its statistics over `rows`.
fn entries(
    result: &TuneResult,
    original: &Scenario,
    baseline: &str,
    rows: &[StudyRow],
) -> Vec<Entry> {
    let cost = &result.cost;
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
                        let v: Vec<f64> = mine.iter().filter_map(|r| value(r, k, cost)).collect();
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
    entries
}

/// Per joint and metric, the tuned version with the lowest mean, and the paired differences
/// to the others.
fn verdicts(entries: &[Entry], baseline: &str, rows: &[StudyRow], cost: &Cost) -> Vec<Verdict> {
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
                    let d = paired(rows, j, &best.label, &e.label, k, cost)?;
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
    verdicts
}

/// Per tuned controller and metric, the paired difference tuned − baseline.
fn improvements(result: &TuneResult, baseline: &str, rows: &[StudyRow]) -> Vec<Improvement> {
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
                    &result.cost,
                ),
            ));
        }
    }
    improvements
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
