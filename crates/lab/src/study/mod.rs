//! Robustness studies: many runs of one scenario, each with its own drawn plant, random
//! disturbance and initial weights, every controller of a run meeting the same draws (common
//! random numbers). Run `i` draws from generators seeded by `(seed, i)` alone, so the results
//! are the same for any thread count and any split into shards, which `merge` joins.

mod stats;

pub use stats::*;

use crate::error::LabError;
use crate::metrics::Metrics;
use crate::run::build::{Draw, Job, build, share_disturbances};
use crate::run::{RunResult, Workers, run_jobs_batched};
use crate::scenario::*;
use crate::seeds::{Purpose, stream};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use supertwist_sim::LANES;
use supertwist_sim::Number;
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
    pub controller: crate::scenario::ControllerKind,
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
        let ranges = half_ranges(&spec, origin)?;
        check_draws(&spec, origin, scenario.ts)?;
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
        let all = s.joints.len();
        if s.plant.is_some() && spec.joints.as_ref().is_some_and(|j| j.len() != all) {
            return Err(invalid(
                origin,
                "study.joints",
                "must list every joint or be left out: the joints of a [plant] run together",
            ));
        }
        let (joint_numbers, joints) =
            participating_joints(std::mem::take(&mut s.joints), &spec, origin)?;
        if let Some(plant) = &s.plant {
            if joints.len() != all {
                let key = match spec.joints {
                    Some(_) => "study.joints",
                    None => "study.controllers",
                };
                return Err(invalid(
                    origin,
                    key,
                    "must leave every joint taking part: the joints of a [plant] run together",
                ));
            }
            if plant.kind == SharedPlantKind::StateSpace && ranges.iter().any(|&r| r > 0.0) {
                return Err(invalid(
                    origin,
                    "study.variation",
                    "has nothing to vary with a [plant] of kind 'state-space' (its joints' \
                     tables are only the controllers' model): leave it out",
                ));
            }
        }
        s.joints = joints;
        s.study = None;
        // Validate once: a bad value is an error before any run.
        let jobs = build(&s, origin, 0, &[])?;
        rows_fit_in_memory(jobs.len(), runs, origin, runs_key)?;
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
    /// the runs finished by then are returned, complete. A run whose drawn plant cannot be
    /// built is an error naming the key path (every draw keeps the plant's parameters
    /// positive, so this is not expected; it is reported, never a panic).
    pub fn execute(
        &self,
        runs: &[u64],
        threads: usize,
        done: &(dyn Fn() + Sync),
        stop: &(dyn Fn() -> bool + Sync),
    ) -> Result<Vec<StudyRow>, LabError> {
        // Runs go in groups of LANES: job j of every run of a group is one batch. Once
        // `stop` says so, the groups not yet begun return nothing.
        let group = if self.batched { LANES } else { 1 };
        let groups: Vec<&[u64]> = runs.chunks(group).collect();
        let per_group = Workers::new(threads).map(groups.len(), &|g, ws| {
            if stop() {
                return Ok(None);
            }
            let jobs: Vec<Vec<Job>> = groups[g]
                .iter()
                .map(|&run| self.jobs(run))
                .collect::<Result<_, _>>()?;
            let mut results: Vec<Vec<RunResult>> = jobs.iter().map(|_| Vec::new()).collect();
            if jobs[0].iter().any(|job| job.shared().is_some()) {
                // The joints of a coupled plant run together, a run's jobs at once.
                for (run, out) in jobs.iter().zip(&mut results) {
                    *out = run_jobs_batched(&run.iter().collect::<Vec<_>>(), ws, self.batched);
                }
            } else {
                for j in 0..jobs[0].len() {
                    let batch: Vec<&Job> = jobs.iter().map(|run| &run[j]).collect();
                    for (r, result) in run_jobs_batched(&batch, ws, self.batched)
                        .into_iter()
                        .enumerate()
                    {
                        results[r].push(result);
                    }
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
                            controller: r.controller,
                            label: r.label.clone(),
                            variation: self.variation(run, k),
                            metrics: r.metrics,
                            diverged_time: r.outcome.diverged,
                        }
                    })
                })
                .collect();
            Ok(Some(rows))
        });
        let mut rows = vec![];
        for group in per_group {
            rows.extend(group?.into_iter().flatten());
        }
        Ok(rows)
    }
}

/// The half-ranges of the five varied parameters, each in `[0, 1)`.
fn half_ranges(spec: &StudySpec, origin: &str) -> Result<[f64; 5], LabError> {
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
    Ok(ranges)
}

/// Refuses, under the study's own key paths, random weights and a random disturbance that
/// the joints they are put into would refuse under theirs.
fn check_draws(spec: &StudySpec, origin: &str, ts: f64) -> Result<(), LabError> {
    if let Some(scale) = spec.random_weights
        && !scale.is_finite()
    {
        return Err(invalid(
            origin,
            "study.random_weights",
            format!("must be a finite number, got {}", Number(scale)),
        ));
    }
    let Some(d) = &spec.disturbance else {
        return Ok(());
    };
    for (i, &std) in d.std.iter().enumerate() {
        if !(std.is_finite() && std >= 0.0) {
            let path = match d.std.len() {
                1 => "study.disturbance.std".to_string(),
                _ => format!("study.disturbance.std[{i}]"),
            };
            return Err(invalid(
                origin,
                &path,
                format!("must be a finite number >= 0 (N m), got {}", Number(std)),
            ));
        }
    }
    // A bad `ts` is the scenario's own error, said by its checks.
    let nyquist = if ts.is_finite() && ts > 0.0 {
        0.5 / ts
    } else {
        f64::INFINITY
    };
    if !(d.cutoff_hz.is_finite() && d.cutoff_hz > 0.0 && d.cutoff_hz < nyquist) {
        return Err(invalid(
            origin,
            "study.disturbance.cutoff_hz",
            format!(
                "must be a number above 0 and below the Nyquist frequency {nyquist} Hz, got {}",
                Number(d.cutoff_hz)
            ),
        ));
    }
    Ok(())
}

/// The joints taking part (their numbers, and each with the study's controllers, random
/// weights and disturbance put in).
fn participating_joints(
    all: Vec<JointSpec>,
    spec: &StudySpec,
    origin: &str,
) -> Result<(Vec<usize>, Vec<JointSpec>), LabError> {
    let wanted_joints = spec
        .joints
        .clone()
        .unwrap_or_else(|| (1..=all.len()).collect());
    for &j in &wanted_joints {
        if j == 0 || j > all.len() {
            return Err(invalid(
                origin,
                "study.joints",
                format!("joint {j} does not exist (1 to {})", all.len()),
            ));
        }
    }
    let mut joint_numbers = vec![];
    let mut joints = vec![];
    for (i, mut j) in all.into_iter().enumerate() {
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
    Ok((joint_numbers, joints))
}

/// Refuses, before any run, a study whose rows (kept until it is written) would not fit in
/// the memory a run may plan to hold ([`crate::run::memory_budget`]).
fn rows_fit_in_memory(
    jobs_per_run: usize,
    runs: u64,
    origin: &str,
    runs_key: &str,
) -> Result<(), LabError> {
    // Every row is kept until the study is written: refuse, before any run, more rows
    // than the budget holds (some 240 bytes a row, 2 x 3 rows a run).
    let per_run = jobs_per_run as u64 * (std::mem::size_of::<StudyRow>() as u64 + 48);
    let (limit, bound) = crate::run::memory_budget();
    if runs.saturating_mul(per_run) > limit {
        return Err(invalid(
            origin,
            runs_key,
            format!(
                "{runs} runs would hold about {} of results in memory, more than the {} \
                 allowed, half of {bound}: at most {} runs here",
                crate::run::format_bytes(runs.saturating_mul(per_run)),
                crate::run::format_bytes(limit),
                limit / per_run
            ),
        ));
    }
    Ok(())
}

/// Which runs shard `i` of `k` makes: every `k`-th run from `i`.
pub fn shard_runs(runs: u64, shard: Option<(u64, u64)>) -> Vec<u64> {
    match shard {
        Some((i, k)) => (i..runs).step_by(k as usize).collect(),
        None => (0..runs).collect(),
    }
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
