//! Robustness studies: many runs of one scenario, each with its own drawn plant, random
//! disturbance and initial weights, every controller of a run meeting the same draws (common
//! random numbers). Run `i` draws from generators seeded by `(seed, i)` alone, so the results
//! are the same for any thread count and any split into shards, which `merge` joins.

use crate::build::{Draw, Job, build, share_disturbances};
use crate::error::LabError;
use crate::figures::{BoxStat, Figure, PALETTE, Panel, Series};
use crate::metrics::{Metrics, percentile};
use crate::report::Block;
use crate::runner::{RunResult, parallel_map, run_jobs_batched};
use crate::scenario::*;
use crate::seeds::{Purpose, stream};
use crate::table::format_value;
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::path::Path;
use supertwist_sim::LANES;
use supertwist_sim::Variation;

/// The five varied parameters, in Table 1's order.
pub const PARAMETERS: [&str; 5] = [
    "motor_inertia",
    "motor_damping",
    "link_inertia",
    "link_damping",
    "stiffness",
];

/// What a study is: the scenario with the study's replacements, and how to draw run `i`.
#[derive(Clone, Debug)]
pub struct Study {
    /// The scenario as each run builds it (before the per-run variation).
    pub scenario: Scenario,
    /// Where it came from.
    pub origin: String,
    /// Half-ranges per parameter.
    pub ranges: [f64; 5],
    /// Runs in the whole study.
    pub runs: u64,
    /// Seed.
    pub seed: u64,
    /// Corners of the variation box instead of random draws.
    pub vertices: bool,
    /// Original number of each participating joint.
    pub joint_numbers: Vec<usize>,
    /// Fingerprint of the scenario and settings (shards of one study share it).
    pub fingerprint: String,
    /// Runs advance [`LANES`] at a time in SIMD lanes (the default; the numbers are the same
    /// as one by one, which `false` does, for comparison).
    pub batched: bool,
}

/// One controller on one joint in one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyRow {
    /// Run index.
    pub run: u64,
    /// Study seed.
    pub seed: u64,
    /// Joint number.
    pub joint: usize,
    /// Controller kind.
    pub controller: String,
    /// Label.
    pub label: String,
    /// The drawn relative variations, Table 1's order.
    pub variation: [f64; 5],
    /// `None` if the run diverged.
    pub metrics: Option<Metrics>,
    /// When it diverged.
    pub diverged_time: Option<f64>,
}

/// FNV-1a, 64 bits: a fingerprint that is the same on every platform and release.
pub(crate) fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn invalid(origin: &str, path: &str, message: impl Into<String>) -> LabError {
    LabError::Invalid {
        origin: origin.to_string(),
        path: path.to_string(),
        message: message.into(),
    }
}

impl Study {
    /// Prepares the study of `scenario`'s `[study]` section, with command-line overrides.
    pub fn new(
        scenario: &Scenario,
        origin: &str,
        runs: Option<u64>,
        seed: Option<u64>,
        vertices: bool,
    ) -> Result<Self, LabError> {
        let spec = scenario
            .study
            .clone()
            .ok_or_else(|| invalid(origin, "study", "the scenario has no [study] section"))?;
        let v = &spec.variation;
        let ranges = [
            v.motor_inertia,
            v.motor_damping,
            v.link_inertia,
            v.link_damping,
            v.stiffness,
        ]
        .map(|r| r.unwrap_or(0.0));
        for (name, r) in PARAMETERS.iter().zip(ranges) {
            if !(r.is_finite() && (0.0..1.0).contains(&r)) {
                return Err(invalid(
                    origin,
                    &format!("study.variation.{name}"),
                    format!("must be in [0, 1), got {r}"),
                ));
            }
        }
        if v.mass.is_some() || v.damping.is_some() {
            return Err(invalid(
                origin,
                "study.variation",
                "studies vary the five flexible-joint parameters only",
            ));
        }
        // Errors name what the user wrote: the flag, or the file's key.
        let runs_key = if runs.is_some() {
            "--runs"
        } else {
            "study.runs"
        };
        let runs = if vertices {
            32
        } else {
            runs.or(spec.runs).unwrap_or(100)
        };
        if runs == 0 {
            return Err(invalid(origin, runs_key, "must be at least 1"));
        }
        let seed = seed.or(spec.seed).unwrap_or(scenario.seed);
        let mut s = scenario.clone();
        s.seed = seed;
        let wanted_joints = spec
            .joints
            .clone()
            .unwrap_or_else(|| (1..=s.joints.len()).collect());
        for &j in &wanted_joints {
            if j == 0 || j > s.joints.len() {
                return Err(invalid(
                    origin,
                    "study.joints",
                    format!("joint {j} does not exist (1 to {})", s.joints.len()),
                ));
            }
        }
        let mut joint_numbers = vec![];
        let mut joints = vec![];
        for (i, mut j) in std::mem::take(&mut s.joints).into_iter().enumerate() {
            if !wanted_joints.contains(&(i + 1)) {
                continue;
            }
            if let Some(names) = &spec.controllers {
                j.controllers
                    .retain(|c| names.iter().any(|n| n == c.kind.name() || *n == c.label()));
            }
            if j.controllers.is_empty() {
                continue;
            }
            if let Some(scale) = spec.random_weights {
                for c in &mut j.controllers {
                    if let Some(r) = &mut c.rbf {
                        r.weights = WeightsSpec::Random(scale);
                    }
                }
            }
            if let Some(d) = &spec.disturbance {
                let k = joints.len();
                let std = match d.std.len() {
                    1 => d.std[0],
                    n if n == wanted_joints.len() => d.std[k],
                    n => {
                        return Err(invalid(
                            origin,
                            "study.disturbance.std",
                            format!(
                                "needs one value, or one per joint taking part ({}), got {n}",
                                wanted_joints.len()
                            ),
                        ));
                    }
                };
                j.disturbance = DisturbanceSpec {
                    kind: DisturbanceKind::Random,
                    std: Some(std),
                    cutoff_hz: Some(d.cutoff_hz),
                    ..DisturbanceSpec::default()
                };
            }
            if !matches!(j.plant.kind, PlantKind::FlexibleJoint) {
                return Err(invalid(
                    origin,
                    &format!("joints[{i}].plant.kind"),
                    "studies vary flexible-joint plants only",
                ));
            }
            joint_numbers.push(i + 1);
            joints.push(j);
        }
        if joints.is_empty() {
            return Err(invalid(
                origin,
                "study.controllers",
                "no controller of the scenario takes part",
            ));
        }
        s.joints = joints;
        s.study = None;
        // Validate once: a bad value is an error before any run.
        let jobs = build(&s, origin, 0, &[])?;
        // Every row is kept until the study is written: refuse, before any run, more rows
        // than half the machine's memory holds (some 240 bytes a row, 2 x 3 rows a run).
        let per_run = jobs.len() as u64 * (std::mem::size_of::<StudyRow>() as u64 + 48);
        let limit = crate::runner::memory_limit();
        if runs.saturating_mul(per_run) > limit {
            return Err(invalid(
                origin,
                runs_key,
                format!(
                    "{runs} runs would hold about {} of results in memory, more than the {} \
                     allowed (half of this machine's memory): at most {} runs here",
                    crate::runner::format_bytes(runs.saturating_mul(per_run)),
                    crate::runner::format_bytes(limit),
                    limit / per_run
                ),
            ));
        }
        let text = toml::to_string(&s).expect("a scenario serializes");
        let fingerprint = format!(
            "{:016x}",
            fnv1a(format!("{text}|{ranges:?}|{seed}|{runs}|{vertices}").as_bytes())
        );
        Ok(Study {
            scenario: s,
            origin: origin.to_string(),
            ranges,
            runs,
            seed,
            vertices,
            joint_numbers,
            fingerprint,
            batched: true,
        })
    }

    /// The variation of run `run` on participating joint `k`.
    pub fn variation(&self, run: u64, k: usize) -> [f64; 5] {
        if self.vertices {
            return std::array::from_fn(|p| {
                if run >> p & 1 == 1 {
                    self.ranges[p]
                } else {
                    -self.ranges[p]
                }
            });
        }
        let mut rng = stream(self.seed, run, k, Purpose::Variation);
        self.ranges.map(|r| r * (2.0 * rng.random::<f64>() - 1.0))
    }

    /// What a directory holding `completed` runs of this study (or of its shard) says.
    pub fn meta(&self, completed: Vec<u64>, shard: Option<(u64, u64)>) -> StudyMeta {
        StudyMeta {
            scenario: self.scenario.name.clone(),
            fingerprint: self.fingerprint.clone(),
            seed: self.seed,
            runs: self.runs,
            vertices: self.vertices,
            shard,
            completed,
            ranges: self.ranges,
        }
    }

    /// What run `run` draws, per participating joint.
    pub fn draws(&self, run: u64) -> Vec<Draw> {
        (0..self.scenario.joints.len())
            .map(|k| Draw {
                variation: Some(Variation::from_array(self.variation(run, k))),
            })
            .collect()
    }

    /// The jobs of run `run`, each joint's random disturbance drawn once for all its
    /// controllers.
    pub fn jobs(&self, run: u64) -> Result<Vec<Job>, LabError> {
        let mut jobs = build(&self.scenario, &self.origin, run, &self.draws(run))?;
        share_disturbances(&mut jobs);
        Ok(jobs)
    }

    /// Runs the given run indices on `threads` threads (0: all cores); rows in run order,
    /// then the scenario's order of joints and controllers. `stop` ends the study early:
    /// the runs finished by then are returned, complete.
    pub fn execute(
        &self,
        runs: &[u64],
        threads: usize,
        done: &(dyn Fn() + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Vec<StudyRow> {
        // Runs go in groups of LANES: job j of every run of a group is one batch. Once
        // `stop` says so, the groups not yet begun return nothing.
        let group = if self.batched { LANES } else { 1 };
        let groups: Vec<&[u64]> = runs.chunks(group).collect();
        let per_group = parallel_map(groups.len(), threads, &|g, ws| {
            if stop() {
                return None;
            }
            let jobs: Vec<Vec<Job>> = groups[g]
                .iter()
                .map(|&run| self.jobs(run).expect("validated when the study was made"))
                .collect();
            let mut results: Vec<Vec<RunResult>> = jobs.iter().map(|_| Vec::new()).collect();
            for j in 0..jobs[0].len() {
                let batch: Vec<&Job> = jobs.iter().map(|run| &run[j]).collect();
                for (r, result) in run_jobs_batched(&batch, ws).into_iter().enumerate() {
                    results[r].push(result);
                }
            }
            let rows: Vec<StudyRow> = groups[g]
                .iter()
                .zip(&results)
                .flat_map(|(&run, results)| {
                    done();
                    results.iter().map(move |r| {
                        let k = r.joint - 1;
                        StudyRow {
                            run,
                            seed: self.seed,
                            joint: self.joint_numbers[k],
                            controller: r.controller.to_string(),
                            label: r.label.clone(),
                            variation: self.variation(run, k),
                            metrics: r.metrics,
                            diverged_time: r.outcome.diverged,
                        }
                    })
                })
                .collect();
            Some(rows)
        });
        per_group.into_iter().flatten().flatten().collect()
    }
}

/// Which runs shard `i` of `k` makes: every `k`-th run from `i`.
pub fn shard_runs(runs: u64, shard: Option<(u64, u64)>) -> Vec<u64> {
    match shard {
        Some((i, k)) => (i..runs).step_by(k as usize).collect(),
        None => (0..runs).collect(),
    }
}

/// The `runs.csv` header.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = ["run", "seed", "joint", "controller", "label"]
        .map(String::from)
        .to_vec();
    h.extend(PARAMETERS.iter().map(|p| format!("v_{p}")));
    h.extend(Metrics::KEYS.iter().map(|k| k.to_string()));
    h.extend(["diverged", "diverged_time"].map(String::from));
    h
}

fn write_csv(path: &Path, rows: &[StudyRow]) -> Result<(), LabError> {
    let err = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    w.write_record(csv_header()).map_err(err)?;
    for r in rows {
        let mut rec = vec![
            r.run.to_string(),
            r.seed.to_string(),
            r.joint.to_string(),
            r.controller.clone(),
            r.label.clone(),
        ];
        rec.extend(r.variation.iter().map(|v| v.to_string()));
        match &r.metrics {
            Some(m) => rec.extend(m.entries().iter().map(|(_, v)| {
                if v.is_finite() {
                    v.to_string()
                } else {
                    String::new()
                }
            })),
            None => rec.extend(Metrics::KEYS.iter().map(|_| String::new())),
        }
        rec.push(r.diverged_time.is_some().to_string());
        rec.push(r.diverged_time.map_or(String::new(), |t| t.to_string()));
        w.write_record(rec).map_err(err)?;
    }
    w.flush().map_err(LabError::io(path))
}

fn read_csv(path: &Path) -> Result<Vec<StudyRow>, LabError> {
    let err = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut r = csv::Reader::from_path(path).map_err(err)?;
    let mut rows = vec![];
    for rec in r.records() {
        let rec = rec.map_err(err)?;
        // Columns as `csv_header` lays them out.
        let first_metric = 5 + PARAMETERS.len();
        let metric_cols = first_metric..first_metric + Metrics::KEYS.len();
        let diverged_time = metric_cols.end + 1;
        let f = |i: usize| rec.get(i).unwrap_or("").parse::<f64>().unwrap_or(f64::NAN);
        // A run that diverged has no metrics; one that did not has each, an empty field
        // (a metric that was not finite) read as NaN.
        let diverged = rec.get(metric_cols.end) == Some("true");
        let metrics =
            (!diverged).then(|| Metrics::from_values(std::array::from_fn(|k| f(first_metric + k))));
        rows.push(StudyRow {
            run: rec.get(0).unwrap_or("0").parse().unwrap_or(0),
            seed: rec.get(1).unwrap_or("0").parse().unwrap_or(0),
            joint: rec.get(2).unwrap_or("0").parse().unwrap_or(0),
            controller: rec.get(3).unwrap_or("").to_string(),
            label: rec.get(4).unwrap_or("").to_string(),
            variation: std::array::from_fn(|p| f(5 + p)),
            metrics,
            diverged_time: rec.get(diverged_time).and_then(|s| s.parse().ok()),
        });
    }
    Ok(rows)
}

/// What a study directory says about itself (`study.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyMeta {
    /// Scenario name.
    pub scenario: String,
    /// Fingerprint of scenario and settings.
    pub fingerprint: String,
    /// Seed.
    pub seed: u64,
    /// Runs of the whole study.
    pub runs: u64,
    /// Vertex study.
    pub vertices: bool,
    /// `(i, k)` if this is a shard.
    pub shard: Option<(u64, u64)>,
    /// The run indices this directory holds.
    pub completed: Vec<u64>,
    /// Half-ranges.
    pub ranges: [f64; 5],
}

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
    /// (`mean ± t s/√n`). `None` where there is no interval to give: one run, or the fixed
    /// corners of a vertex study, which are not a random sample.
    pub ci95: Option<[f64; 2]>,
}

impl Stats {
    /// `[lo, hi]` of the 95 % interval, or why there is none.
    pub fn interval_text(&self) -> String {
        match self.ci95 {
            Some([lo, hi]) => format!("[{}, {}]", format_value(lo), format_value(hi)),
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
    let ci95 = (interval && n > 1).then(|| {
        let half = t_975(n - 1) * std / (n as f64).sqrt();
        [mean - half, mean + half]
    });
    s.sort_by(f64::total_cmp);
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
    pub controller: String,
    /// Runs.
    pub runs: usize,
    /// Runs that diverged (not averaged in).
    pub diverged: Vec<u64>,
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

/// Summarizes rows.
pub fn summarize(meta: StudyMeta, rows: &[StudyRow]) -> Summary {
    let mut keys: Vec<(usize, String, String)> = vec![];
    for r in rows {
        let k = (r.joint, r.label.clone(), r.controller.clone());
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
            let metrics = Metrics::KEYS
                .iter()
                .map(|k| {
                    let v: Vec<f64> = mine
                        .iter()
                        .filter_map(|r| r.metrics.and_then(|m| m.get(k)))
                        .collect();
                    (k.to_string(), stats(&v, !meta.vertices))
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
                controller: controller.clone(),
                runs: mine.len(),
                diverged,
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

/// Metrics shown in `summary.md` and the figures.
pub const MAIN_METRICS: [&str; 6] = [
    "mse",
    "control_effort",
    "chattering_amplitude",
    "steady_state_error_deg",
    "max_abs_u",
    "sliding_sup",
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
                "Intervals are 95 % for the mean, Student's t with n − 1 degrees of freedom (mean ± t s/√n); one run has none."
            }
        )),
    ];
    for key in MAIN_METRICS {
        b.push(Block::Heading(2, key.to_string()));
        let rows = summary
            .groups
            .iter()
            .map(|g| {
                let s = g
                    .metrics
                    .iter()
                    .find(|(k, _)| k == key)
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
                        .find(|w| w.0 == key)
                        .map_or(String::new(), |w| format!("corner {}", w.1)),
                ]
            })
            .collect();
        b.push(Block::Table(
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
        ));
        let pairs: Vec<Vec<String>> = summary
            .paired
            .iter()
            .filter(|p| p.metric == key)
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
        if !pairs.is_empty() {
            b.push(Block::Table(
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
            ));
        }
        b.push(Block::Figure(format!("study_{key}"), format!("{key}: distribution per controller and joint (whiskers P5–P95, box P25–P75, median).")));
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
    b
}

/// The study's figures: per main metric a box plot per controller and joint, and a scatter.
pub fn figures(summary: &Summary, rows: &[StudyRow]) -> Vec<Figure> {
    let mut kinds: Vec<&str> = vec![];
    for g in &summary.groups {
        if !kinds.contains(&g.controller.as_str()) {
            kinds.push(&g.controller);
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
                    let s = g.metrics.iter().find(|(k, _)| k == key)?.1.clone()?;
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
                    y_label: key.replace('_', " "),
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

/// Writes a study into `dir`: `runs.csv`, `study.json`, `summary.json`, `summary.md`,
/// `report.html` and the figures.
pub fn write_into(dir: &Path, meta: StudyMeta, rows: &[StudyRow]) -> Result<Summary, LabError> {
    let summary = summarize(meta, rows);
    write_csv(&dir.join("runs.csv"), rows)?;
    #[cfg(feature = "parquet")]
    {
        let p = dir.join("runs.parquet");
        crate::parquet_out::write(&p, rows)
            .map_err(|e| LabError::io(&p)(std::io::Error::other(e)))?;
    }
    let put = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(LabError::io(&p))
    };
    put(
        "study.json",
        serde_json::to_string_pretty(&summary.study).expect("serializes") + "\n",
    )?;
    put(
        "summary.json",
        serde_json::to_string_pretty(&summary).expect("serializes") + "\n",
    )?;
    crate::report::write_page(
        dir,
        "summary.md",
        &document(&summary),
        &figures(&summary, rows),
    )?;
    Ok(summary)
}

/// [`write_into`] a claimed destination, which it replaces atomically.
pub fn write(
    dest: crate::folder::Destination,
    meta: StudyMeta,
    rows: &[StudyRow],
) -> Result<Summary, LabError> {
    let mut summary = None;
    dest.write(|tmp| {
        summary = Some(write_into(tmp, meta, rows)?);
        Ok(())
    })?;
    Ok(summary.expect("written"))
}

/// Reads a study directory back (`study.json` and `runs.csv`).
pub fn read(dir: &Path) -> Result<(StudyMeta, Vec<StudyRow>), LabError> {
    let p = dir.join("study.json");
    let text = std::fs::read_to_string(&p).map_err(LabError::io(&p))?;
    let meta: StudyMeta = serde_json::from_str(&text).map_err(|e| LabError::Refused {
        path: p.clone(),
        message: format!("is not a study description: {e}"),
    })?;
    Ok((meta, read_csv(&dir.join("runs.csv"))?))
}

/// Joins shard directories into the result of the unsplit study. Refuses shards of
/// different studies, overlapping shards and missing runs.
pub fn merge(dirs: &[&Path]) -> Result<(StudyMeta, Vec<StudyRow>), LabError> {
    let refuse = |p: &Path, m: String| LabError::Refused {
        path: p.to_path_buf(),
        message: m,
    };
    let mut parts = vec![];
    for d in dirs {
        parts.push((d, read(d)?));
    }
    let Some((first_dir, (first, _))) = parts.first() else {
        return Err(LabError::Invalid {
            origin: "merge".into(),
            path: "DIR".into(),
            message: "needs at least one study directory".into(),
        });
    };
    let mut seen = std::collections::BTreeSet::new();
    let mut rows = vec![];
    for (d, (m, r)) in &parts {
        if m.fingerprint != first.fingerprint || m.seed != first.seed || m.runs != first.runs {
            return Err(refuse(
                d,
                format!(
                    "is a shard of another study (scenario or settings differ from {})",
                    first_dir.display()
                ),
            ));
        }
        for run in &m.completed {
            if !seen.insert(*run) {
                return Err(refuse(
                    d,
                    format!("overlaps another shard: run {run} is in both"),
                ));
            }
        }
        rows.extend(r.iter().cloned());
    }
    let missing: Vec<u64> = (0..first.runs).filter(|r| !seen.contains(r)).collect();
    if !missing.is_empty() {
        return Err(refuse(
            first_dir,
            format!(
                "the shards miss {} of {} runs (first missing: {})",
                missing.len(),
                first.runs,
                missing[0]
            ),
        ));
    }
    rows.sort_by_key(|r| r.run);
    // Within a run, keep the scenario's order of joints and controllers (stable sort).
    let meta = StudyMeta {
        shard: None,
        completed: (0..first.runs).collect(),
        ..first.clone()
    };
    Ok((meta, rows))
}

/// What is left of a study in `dir`: the rows it already holds and the runs still to do.
/// Refuses a directory that holds another study (or another shard of this one).
pub fn pending(
    dir: &Path,
    study: &Study,
    shard: Option<(u64, u64)>,
) -> Result<(Vec<StudyRow>, Vec<u64>), LabError> {
    let mut todo = shard_runs(study.runs, shard);
    if !dir.join("study.json").is_file() {
        return Ok((vec![], todo));
    }
    let (meta, rows) = read(dir)?;
    if meta.fingerprint != study.fingerprint || meta.shard != shard {
        return Err(LabError::Refused {
            path: dir.to_path_buf(),
            message: "holds another study (scenario, settings or shard differ): cannot resume it"
                .into(),
        });
    }
    todo.retain(|r| !meta.completed.contains(r));
    Ok((rows, todo))
}
