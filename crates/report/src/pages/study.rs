//! The page of a study: `summary.md` and `report.html`, with box plots and a scatter per metric.

use super::write_page;
use crate::document::Block;
use crate::figure::{BoxStat, Figure, PALETTE, Panel, Series};
use std::path::Path;
use supertwist_lab::LabError;
use supertwist_lab::metrics::Metric;
use supertwist_lab::scenario::ControllerKind;
use supertwist_lab::study::{PARAMETERS, Stats, StudyRow, Summary};
use supertwist_lab::text::format_value;

/// `summary.md`, `report.html` and the figures of a study, into `dir`.
pub fn write(dir: &Path, summary: &Summary, rows: &[StudyRow]) -> Result<(), LabError> {
    write_page(
        dir,
        "summary.md",
        &document(summary),
        &figures(summary, rows),
    )
}

/// Metrics shown in `summary.md` and the figures.
pub const MAIN_METRICS: [Metric; 6] = [
    Metric::Mse,
    Metric::ControlEffort,
    Metric::ChatteringAmplitude,
    Metric::SteadyStateErrorDeg,
    Metric::MaxAbsU,
    Metric::SlidingSup,
];

pub fn document(summary: &Summary) -> Vec<Block> {
    let m = &summary.study;
    let mut b = vec![
        Block::Heading(1, format!("supertwist study: {}", m.scenario)),
        Block::Para(format!(
            "{} runs{} of seed {}, each with its own {} variation of the five plant parameters (half-ranges {}), its own random \
             disturbance and initial weights; every controller of a run meets the same draws. Statistics are over the runs that \
             did not diverge; diverged runs are counted and listed, never averaged in. {}",
            m.completed.len(),
            match m.shard {
                Some((i, k)) => format!(" (shard {i} of {k})"),
                None => String::new(),
            },
            m.seed,
            if m.vertices {
                "corner of the box as its"
            } else {
                "uniformly drawn"
            },
            PARAMETERS
                .iter()
                .zip(m.ranges)
                .map(|(p, r)| format!("{p} {r}"))
                .collect::<Vec<_>>()
                .join(", "),
            if m.vertices {
                "The corners are fixed, not a random sample: no confidence interval describes them, and the table gives the \
                 worst corner instead."
            } else {
                "Intervals are 95 % for the mean, Student's t with n − 1 degrees of freedom (mean ± t s/√n); one run has none. \
                 Where a few runaway runs skew a metric so that the t interval would reach below zero, which no metric \
                 can, the interval is the percentile bootstrap's (4000 resamples, marked \"bootstrap\"), which stays within \
                 the runs' own values."
            }
        )),
    ];
    for key in MAIN_METRICS {
        b.push(Block::Heading(2, key.to_string()));
        b.push(stats_table(summary, key));
        b.extend(paired_table(summary, key));
        b.push(Block::Figure(
            format!("study_{key}"),
            format!("{key}: distribution per controller and joint (whiskers P5–P95, box P25–P75, median)."),
        ));
    }
    b.push(Block::Figure(
        "study_scatter".into(),
        "mse of each run against its drawn stiffness variation.".into(),
    ));
    let diverged: Vec<String> = summary
        .groups
        .iter()
        .filter(|g| !g.diverged.is_empty())
        .map(|g| format!("joint {} {}: runs {:?}", g.joint, g.label, g.diverged))
        .collect();
    if !diverged.is_empty() {
        b.push(Block::Heading(2, "Diverged runs".into()));
        b.push(Block::List(diverged));
    }
    let far: Vec<&supertwist_lab::study::Group> = summary
        .groups
        .iter()
        .filter(|g| !g.far_out.is_empty())
        .collect();
    if !far.is_empty() {
        b.push(Block::Heading(2, "Runs that ran away".into()));
        b.push(Block::Para(
            "These runs finished (their state stayed below the divergence limit of 10⁶) but left the reference far \
             behind: their ISE lies beyond Tukey's far-out fence, P75 + 3 (P75 − P25) of their group. They are counted \
             in the statistics above, where they make the mean and the standard deviation large; the median is what \
             the other runs did."
                .into(),
        ));
        b.push(Block::List(
            far.iter()
                .map(|g| {
                    let runs = g.runs - g.diverged.len();
                    let ise = g.far_out.iter().map(|f| f.1);
                    let lo = ise.clone().fold(f64::INFINITY, f64::min);
                    let hi = ise.fold(f64::NEG_INFINITY, f64::max);
                    let which: Vec<u64> = g.far_out.iter().map(|f| f.0).collect();
                    format!(
                        "joint {} {}: {} of {} finished runs, ISE from {} to {}: runs {:?}",
                        g.joint,
                        g.label,
                        g.far_out.len(),
                        runs,
                        format_value(lo),
                        format_value(hi),
                        which
                    )
                })
                .collect(),
        ));
    }
    b
}

/// `key`'s statistics per controller and joint.
fn stats_table(summary: &Summary, key: Metric) -> Block {
    let rows = summary
        .groups
        .iter()
        .map(|g| {
            let s = g
                .metrics
                .iter()
                .find(|(k, _)| k == key.name())
                .and_then(|(_, s)| s.clone());
            let f = |v: Option<f64>| v.map_or("—".into(), format_value);
            vec![
                g.joint.to_string(),
                g.label.clone(),
                s.as_ref().map_or("0".into(), |s| s.n.to_string()),
                g.diverged.len().to_string(),
                f(s.as_ref().map(|s| s.mean)),
                s.as_ref().map_or("—".into(), Stats::interval_text),
                f(s.as_ref().map(|s| s.std)),
                f(s.as_ref().map(|s| s.min)),
                f(s.as_ref().map(|s| s.p5)),
                f(s.as_ref().map(|s| s.median)),
                f(s.as_ref().map(|s| s.p95)),
                f(s.as_ref().map(|s| s.max)),
                g.worst_corner
                    .iter()
                    .find(|w| w.0 == key.name())
                    .map_or(String::new(), |w| format!("corner {}", w.1)),
            ]
        })
        .collect();
    Block::Table(
        [
            "joint",
            "controller",
            "n",
            "diverged",
            "mean",
            "95% CI",
            "std",
            "min",
            "P5",
            "median",
            "P95",
            "max",
            "worst",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    )
}

/// `key`'s paired differences between controllers of a joint, if the study has pairs.
fn paired_table(summary: &Summary, key: Metric) -> Option<Block> {
    let pairs: Vec<Vec<String>> = summary
        .paired
        .iter()
        .filter(|p| p.metric == key.name())
        .map(|p| {
            let d = p.difference.as_ref();
            vec![
                p.joint.to_string(),
                format!("{} − {}", p.a, p.b),
                d.map_or("0".into(), |d| d.n.to_string()),
                d.map_or("—".into(), |d| format_value(d.mean)),
                d.map_or("—".into(), Stats::interval_text),
                d.map_or("—".into(), |d| {
                    if d.below_zero() {
                        format!("{} lower", p.a)
                    } else if d.above_zero() {
                        format!("{} lower", p.b)
                    } else if d.ci95.is_none() {
                        "no verdict without an interval".into()
                    } else {
                        "no difference shown".into()
                    }
                }),
            ]
        })
        .collect();
    (!pairs.is_empty()).then(|| {
        Block::Table(
            [
                "joint",
                "paired difference",
                "n",
                "mean",
                "95% CI",
                "reading",
            ]
            .map(String::from)
            .to_vec(),
            pairs,
        )
    })
}

/// The study's figures: per main metric a box plot per controller and joint, and a scatter.
pub fn figures(summary: &Summary, rows: &[StudyRow]) -> Vec<Figure> {
    let mut kinds: Vec<ControllerKind> = vec![];
    for g in &summary.groups {
        if !kinds.contains(&g.controller) {
            kinds.push(g.controller);
        }
    }
    let mut figs: Vec<Figure> = MAIN_METRICS
        .iter()
        .map(|key| {
            let cats: Vec<String> = summary
                .groups
                .iter()
                .map(|g| format!("{} j{}", g.label, g.joint))
                .collect();
            let boxes = summary
                .groups
                .iter()
                .enumerate()
                .filter_map(|(i, g)| {
                    let s = g.metrics.iter().find(|(k, _)| k == key.name())?.1.clone()?;
                    let positive = s.p5 > 0.0;
                    positive.then_some(BoxStat {
                        x: i as f64,
                        q: [s.p5, s.p25, s.median, s.p75, s.p95],
                        // One color per controller kind, whatever its version or joint.
                        color: PALETTE[kinds.iter().position(|k| *k == g.controller).unwrap_or(0)
                            % PALETTE.len()],
                    })
                })
                .collect();
            // Room for every category's label (about 150 px each).
            let width = (150 * cats.len() as u32).max(1000);
            let mut f = Figure::single(
                format!("study_{key}"),
                format!("{key} per controller and joint"),
                Panel {
                    title: format!("{key} over the study's runs"),
                    x_label: "controller and joint".into(),
                    y_label: key.name().replace('_', " "),
                    boxes,
                    log_y: true,
                    categories: Some(cats),
                    ..Panel::default()
                },
            );
            f.panel_size.0 = width;
            f
        })
        .collect();
    let series = summary
        .groups
        .iter()
        .enumerate()
        .map(|(i, g)| Series {
            scatter: true,
            ..Series::line(
                format!("{} j{}", g.label, g.joint),
                rows.iter()
                    .filter(|r| r.joint == g.joint && r.label == g.label)
                    .filter_map(|r| Some((r.variation[4], r.metrics?.mse)))
                    .collect(),
                PALETTE[i % PALETTE.len()],
            )
        })
        .collect();
    figs.push(Figure::single(
        "study_scatter",
        "mse against the drawn stiffness variation",
        Panel {
            title: "mse of each run against its stiffness variation".into(),
            x_label: "relative variation of Ks".into(),
            y_label: "mse (rad^2)".into(),
            series,
            log_y: true,
            ..Panel::default()
        },
    ));
    figs
}
