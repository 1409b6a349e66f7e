//! What a study's runs say together: statistics per controller and joint, with 95 % intervals
//! of the mean where the runs are a random sample, and paired differences between controllers.

use super::{StudyMeta, StudyRow};
use crate::metrics::{Metrics, percentile};
use crate::text::format_value;
use serde::{Deserialize, Serialize};

/// Statistics of one metric over the runs that did not diverge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Runs counted.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation (n − 1; 0 for one run).
    pub std: f64,
    /// Minimum.
    pub min: f64,
    /// 5th percentile.
    pub p5: f64,
    /// 25th.
    pub p25: f64,
    /// Median.
    pub median: f64,
    /// 75th.
    pub p75: f64,
    /// 95th.
    pub p95: f64,
    /// Maximum.
    pub max: f64,
    /// 95 % confidence interval of the mean, Student's t with n − 1 degrees of freedom
    /// (`mean ± t s/√n`), or a percentile bootstrap's where the t interval would reach
    /// below zero for a quantity that cannot ([`IntervalMethod`]). `None` where there is no
    /// interval to give: one run, or the fixed corners of a vertex study, which are not a
    /// random sample.
    pub ci95: Option<[f64; 2]>,
    /// How `ci95` was made.
    #[serde(default, skip_serializing_if = "IntervalMethod::is_student_t")]
    pub interval: IntervalMethod,
}

/// How a 95 % interval of the mean was made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IntervalMethod {
    /// `mean ± t s/√n`: the sample mean is near normal.
    #[default]
    StudentT,
    /// The 2.5th and 97.5th percentiles of the means of 4000 resamples (Efron's percentile
    /// bootstrap), seeded by the values: for a non-negative quantity whose runs are so skewed
    /// (a few runaway runs) that the t interval reaches below zero. Every resampled mean is a
    /// mean of the quantity's own values, so the interval stays within them.
    Bootstrap,
}

impl IntervalMethod {
    fn is_student_t(&self) -> bool {
        *self == IntervalMethod::StudentT
    }
}

impl Stats {
    /// `[lo, hi]` of the 95 % interval, or why there is none.
    pub fn interval_text(&self) -> String {
        match self.ci95 {
            Some([lo, hi]) => format!(
                "[{}, {}]{}",
                format_value(lo),
                format_value(hi),
                match self.interval {
                    IntervalMethod::StudentT => "",
                    IntervalMethod::Bootstrap => " (bootstrap)",
                }
            ),
            None if self.n < 2 => "— (one run)".into(),
            None => "— (corners)".into(),
        }
    }

    /// Whether the 95 % interval lies below zero (so a difference is shown to be negative).
    pub fn below_zero(&self) -> bool {
        self.ci95.is_some_and(|[_, hi]| hi < 0.0)
    }

    /// Whether it lies above zero.
    pub fn above_zero(&self) -> bool {
        self.ci95.is_some_and(|[lo, _]| lo > 0.0)
    }
}

/// The 97.5 % quantile of Student's t with `dof` degrees of freedom, which makes a two-sided
/// 95 % interval. Exact values (to 15 digits) up to 30 degrees of freedom; beyond, the
/// Cornish–Fisher expansion in 1/ν to the fourth order, within 1e-7 there and closer as ν
/// grows (a test integrates the density to check both).
pub fn t_975(dof: usize) -> f64 {
    const EXACT: [f64; 30] = [
        12.706_204_736_174_7,
        4.302_652_729_749_46,
        3.182_446_305_283_71,
        2.776_445_105_197_79,
        2.570_581_835_636_31,
        2.446_911_851_144_97,
        2.364_624_251_592_78,
        2.306_004_135_204_17,
        2.262_157_162_798_20,
        2.228_138_851_986_27,
        2.200_985_160_091_64,
        2.178_812_829_667_23,
        2.160_368_656_462_79,
        2.144_786_687_917_80,
        2.131_449_545_559_78,
        2.119_905_299_221_25,
        2.109_815_577_833_32,
        2.100_922_040_241_04,
        2.093_024_054_408_31,
        2.085_963_447_265_86,
        2.079_613_844_727_68,
        2.073_873_067_904_03,
        2.068_657_610_419_05,
        2.063_898_561_628_02,
        2.059_538_552_753_30,
        2.055_529_438_642_87,
        2.051_830_516_480_29,
        2.048_407_141_795_25,
        2.045_229_642_132_70,
        2.042_272_456_301_24,
    ];
    assert!(dof >= 1, "Student's t needs at least one degree of freedom");
    if dof <= EXACT.len() {
        return EXACT[dof - 1];
    }
    let z: f64 = 1.959_963_984_540_054;
    let n = dof as f64;
    let (z3, z5, z7, z9) = (z.powi(3), z.powi(5), z.powi(7), z.powi(9));
    z + (z3 + z) / (4.0 * n)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * n * n)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * n.powi(3))
        + (79.0 * z9 + 776.0 * z7 + 1482.0 * z5 - 1920.0 * z3 - 945.0 * z) / (92_160.0 * n.powi(4))
}

/// `None` for an empty sample; non-finite values are not counted. `interval`: whether the
/// values are a random sample, whose mean an interval describes.
pub fn stats(values: &[f64], interval: bool) -> Option<Stats> {
    stats_of(values, interval, false)
}

/// [`stats`] of a quantity that cannot be negative (every metric is such): where the t
/// interval would reach below zero, the percentile bootstrap's is given instead.
pub fn stats_non_negative(values: &[f64], interval: bool) -> Option<Stats> {
    stats_of(values, interval, true)
}

/// The percentile bootstrap's 95 % interval of the mean of `values` (finite, at least two),
/// from 4000 resamples drawn by a generator seeded with the values themselves: the same
/// values give the same interval, in any order of the runs.
fn bootstrap_ci95(sorted: &[f64]) -> [f64; 2] {
    use rand::{RngExt, SeedableRng};
    const RESAMPLES: usize = 4000;
    let seed = sorted.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, v| {
        (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3)
    });
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let n = sorted.len();
    let mut means: Vec<f64> = (0..RESAMPLES)
        .map(|_| (0..n).map(|_| sorted[rng.random_range(0..n)]).sum::<f64>() / n as f64)
        .collect();
    means.sort_by(f64::total_cmp);
    [percentile(&means, 2.5), percentile(&means, 97.5)]
}

fn stats_of(values: &[f64], interval: bool, non_negative: bool) -> Option<Stats> {
    let mut s: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    let n = s.len();
    let mean = s.iter().sum::<f64>() / n as f64;
    let std = if n > 1 {
        (s.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let mut ci95 = (interval && n > 1).then(|| {
        let half = t_975(n - 1) * std / (n as f64).sqrt();
        [mean - half, mean + half]
    });
    s.sort_by(f64::total_cmp);
    let mut method = IntervalMethod::StudentT;
    if non_negative && s[0] >= 0.0 && ci95.is_some_and(|[lo, _]| lo < 0.0) {
        ci95 = Some(bootstrap_ci95(&s));
        method = IntervalMethod::Bootstrap;
    }
    Some(Stats {
        n,
        mean,
        std,
        min: s[0],
        p5: percentile(&s, 5.0),
        p25: percentile(&s, 25.0),
        median: percentile(&s, 50.0),
        p75: percentile(&s, 75.0),
        p95: percentile(&s, 95.0),
        max: s[n - 1],
        ci95,
        interval: method,
    })
}

/// The summary of one controller on one joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    /// Joint.
    pub joint: usize,
    /// Label.
    pub label: String,
    /// Controller kind.
    pub controller: crate::scenario::ControllerKind,
    /// Runs.
    pub runs: usize,
    /// Runs that diverged (not averaged in).
    pub diverged: Vec<u64>,
    /// Runs that finished but ran away, `(run, ISE)`: their ISE beyond Tukey's far-out
    /// fence, `P75 + 3 (P75 − P25)` of the group's finished runs ([`far_out`]). They stayed
    /// below the divergence limit and are averaged in; they are what makes a mean large.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub far_out: Vec<(u64, f64)>,
    /// Per metric.
    pub metrics: Vec<(String, Option<Stats>)>,
    /// Vertex studies: the worst corner per metric, `(run index, value)`.
    pub worst_corner: Vec<(String, u64, f64)>,
}

/// A paired difference `a - b` over the runs where both finished.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Paired {
    /// Joint.
    pub joint: usize,
    /// First controller.
    pub a: String,
    /// Second.
    pub b: String,
    /// Metric.
    pub metric: String,
    /// Statistics of `a - b`.
    pub difference: Option<Stats>,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// About the study.
    pub study: StudyMeta,
    /// Per controller and joint.
    pub groups: Vec<Group>,
    /// Per pair of controllers on a joint.
    pub paired: Vec<Paired>,
}

/// The statistics of `value(a) - value(b)` per run on `joint`, over the runs where both
/// labels have a value (common random numbers make the difference a paired one).
pub fn paired_difference(
    rows: &[StudyRow],
    joint: usize,
    a: &str,
    b: &str,
    value: &dyn Fn(&StudyRow) -> Option<f64>,
    interval: bool,
) -> Option<Stats> {
    let va: std::collections::BTreeMap<u64, f64> = rows
        .iter()
        .filter(|r| r.joint == joint && r.label == a)
        .filter_map(|r| Some((r.run, value(r)?)))
        .collect();
    let d: Vec<f64> = rows
        .iter()
        .filter(|r| r.joint == joint && r.label == b)
        .filter_map(|r| Some(va.get(&r.run)? - value(r)?))
        .collect();
    stats(&d, interval)
}

/// The runs among `rows` (one controller on one joint) whose ISE lies beyond Tukey's far-out
/// fence `P75 + 3 (P75 − P25)` of the finished runs' ISEs: runs that did not diverge but
/// left the reference far behind, as no run near the others did. None below four runs.
pub fn far_out(rows: &[&StudyRow]) -> Vec<(u64, f64)> {
    let ise = |r: &StudyRow| r.metrics.map(|m| m.ise).filter(|v| v.is_finite());
    let mut v: Vec<f64> = rows.iter().filter_map(|r| ise(r)).collect();
    if v.len() < 4 {
        return vec![];
    }
    v.sort_by(f64::total_cmp);
    let (q1, q3) = (percentile(&v, 25.0), percentile(&v, 75.0));
    let fence = q3 + 3.0 * (q3 - q1);
    rows.iter()
        .filter_map(|r| Some((r.run, ise(r).filter(|&x| x > fence)?)))
        .collect()
}

/// Summarizes rows.
pub fn summarize(meta: StudyMeta, rows: &[StudyRow]) -> Summary {
    let mut keys: Vec<(usize, String, crate::scenario::ControllerKind)> = vec![];
    for r in rows {
        let k = (r.joint, r.label.clone(), r.controller);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    let groups: Vec<Group> = keys
        .iter()
        .map(|(j, label, controller)| {
            let mine: Vec<&StudyRow> = rows
                .iter()
                .filter(|r| r.joint == *j && r.label == *label)
                .collect();
            let diverged = mine
                .iter()
                .filter(|r| r.diverged_time.is_some())
                .map(|r| r.run)
                .collect();
            let far_out = far_out(&mine);
            let metrics = Metrics::KEYS
                .iter()
                .map(|k| {
                    let v: Vec<f64> = mine
                        .iter()
                        .filter_map(|r| r.metrics.and_then(|m| m.get(k)))
                        .collect();
                    (k.to_string(), stats_non_negative(&v, !meta.vertices))
                })
                .collect();
            let worst_corner = if meta.vertices {
                Metrics::KEYS
                    .iter()
                    .filter_map(|k| {
                        mine.iter()
                            .map(|r| {
                                (
                                    r.run,
                                    r.metrics.and_then(|m| m.get(k)).unwrap_or(f64::INFINITY),
                                )
                            })
                            .max_by(|a, b| a.1.total_cmp(&b.1))
                            .map(|(run, v)| (k.to_string(), run, v))
                    })
                    .collect()
            } else {
                vec![]
            };
            Group {
                joint: *j,
                label: label.clone(),
                controller: *controller,
                runs: mine.len(),
                diverged,
                far_out,
                metrics,
                worst_corner,
            }
        })
        .collect();
    let mut paired = vec![];
    for (i, a) in keys.iter().enumerate() {
        for b in keys.iter().skip(i + 1).filter(|b| b.0 == a.0) {
            for k in Metrics::KEYS {
                paired.push(Paired {
                    joint: a.0,
                    a: a.1.clone(),
                    b: b.1.clone(),
                    metric: k.to_string(),
                    difference: paired_difference(
                        rows,
                        a.0,
                        &a.1,
                        &b.1,
                        &|r| r.metrics.and_then(|m| m.get(k)),
                        !meta.vertices,
                    ),
                });
            }
        }
    }
    Summary {
        study: meta,
        groups,
        paired,
    }
}
