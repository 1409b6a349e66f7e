//! The workflows behind `supertwist`'s commands, as functions a program calls: the binary maps
//! its arguments onto these options and prints what they return, and a user's own Rust code
//! (or the Python package) calls the same functions.
//!
//! Each workflow has two steps. `plan_*` reads and checks everything that can be wrong with
//! the request (the scenario, the options, the memory it needs, a folder to resume) and returns
//! a plan; the plan's `execute` then cannot fail for any reason the plan could have caught. A
//! caller sizes its progress bar from the plan and claims its output folder in between, so that
//! nothing is simulated before everything is known to be in order.
//!
//! Writing the results into folders (with their reports) is `supertwist-report`'s
//! `folders`; [`crate::results`] writes the data files alone.

use crate::compare::{self, Comparison};
use crate::run::build::{Job, build};
use crate::run::{RunResult, Workers, check_memory, run_all_in};
use crate::scenario::Scenario;
use crate::scenario::load::parse_scenario;
use crate::scenario::source::Source;
use crate::sensitivity::{self, Sensitivity};
use crate::study::{Study, StudyMeta, StudyRow, Summary, shard_runs, summarize};
use crate::tune::{Tune, TuneResult, tuned_scenario};
use crate::{LabError, results};
use std::path::Path;

/// What a workflow reports while it works, and how it is told to stop.
#[derive(Clone, Copy)]
pub struct Progress<'a> {
    /// Called after each finished run (or evaluation, for a tune).
    pub done: &'a (dyn Fn() + Sync),
    /// Asked between pieces of work; `true` ends the workflow early with what is finished
    /// (a study or a tune; a run and a comparison finish what they began).
    pub stop: &'a (dyn Fn() -> bool + Sync),
}

impl Progress<'_> {
    /// Reports nothing, never stops.
    pub const SILENT: Progress<'static> = Progress {
        done: &|| {},
        stop: &|| false,
    };
}

impl std::fmt::Debug for Progress<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Progress")
    }
}

/// How to run a scenario.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Keep every sample (for the CSVs and the report's figures); without, metrics only.
    pub trajectories: bool,
    /// Also run the sensitivity sweeps, where the scenario is shaped like the paper's.
    pub sensitivity: bool,
    /// Worker threads (0: every core).
    pub threads: usize,
}

/// A scenario's runs, built and checked: see [`plan_run`].
#[derive(Debug)]
pub struct RunPlan {
    jobs: Vec<Job>,
    sweeps: sensitivity::Plan,
    options: RunOptions,
}

/// What a run returns.
#[derive(Debug)]
pub struct RunOutcome {
    /// One per controller and joint, in the scenario's order.
    pub results: Vec<RunResult>,
    /// The sweeps, where they were asked for and apply.
    pub sensitivity: Option<Sensitivity>,
}

/// Builds every run of `src` and checks that they fit in memory.
pub fn plan_run(src: &Source, options: RunOptions) -> Result<RunPlan, LabError> {
    let jobs = build(&src.spec, &src.origin, 0, &[])?;
    check_memory(&jobs, options.trajectories, &src.shown)?;
    let sweeps = if options.sensitivity && sensitivity::is_paper_shaped(&src.spec) {
        sensitivity::plan(&src.spec, &src.origin)?
    } else {
        vec![]
    };
    Ok(RunPlan {
        jobs,
        sweeps,
        options,
    })
}

impl RunPlan {
    /// The runs, as built.
    pub fn jobs(&self) -> &[Job] {
        &self.jobs
    }

    /// How many runs [`RunPlan::execute`] makes, the sweeps' included.
    pub fn runs(&self) -> usize {
        self.jobs.len() + sensitivity::count(&self.sweeps)
    }

    /// Runs everything; `progress.done` after each run.
    pub fn execute(self, progress: Progress) -> RunOutcome {
        let pool = Workers::new(self.options.threads);
        let results = run_all_in(&pool, &self.jobs, self.options.trajectories, progress.done);
        let sensitivity = (!self.sweeps.is_empty())
            .then(|| sensitivity::run_in(&pool, self.sweeps, progress.done));
        RunOutcome {
            results,
            sensitivity,
        }
    }
}

/// Every run of `src`, metrics only, on every core.
pub fn run(src: &Source) -> Result<RunOutcome, LabError> {
    Ok(plan_run(src, RunOptions::default())?.execute(Progress::SILENT))
}

/// How to run a study.
#[derive(Clone, Copy, Debug)]
pub struct StudyOptions {
    /// Runs (default: the scenario's `study.runs`).
    pub runs: Option<u64>,
    /// Seed (default: the scenario's `study.seed`).
    pub seed: Option<u64>,
    /// The corners of the variation box instead of random draws.
    pub vertices: bool,
    /// Only shard `i` of `k`: runs `i, i + k, …`.
    pub shard: Option<(u64, u64)>,
    /// Four runs at a time in SIMD lanes (the same numbers as one by one).
    pub lanes: bool,
    /// Worker threads (0: every core).
    pub threads: usize,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            runs: None,
            seed: None,
            vertices: false,
            shard: None,
            lanes: true,
            threads: 0,
        }
    }
}

/// A study, checked, with the runs still to do: see [`plan_study`].
#[derive(Debug)]
pub struct StudyPlan {
    /// The study.
    pub study: Study,
    done: Vec<StudyRow>,
    todo: Vec<u64>,
    options: StudyOptions,
}

/// What a study returns.
#[derive(Debug)]
pub struct StudyOutcome {
    /// What it is and which runs it holds (`study.json`).
    pub meta: StudyMeta,
    /// Every row, in run order.
    pub rows: Vec<StudyRow>,
    /// Runs made by this call (not those resumed from a folder).
    pub ran: usize,
    /// Runs of the whole study, or of its shard.
    pub expected: usize,
}

impl StudyOutcome {
    /// Whether every run of the study (or shard) is in it.
    pub fn complete(&self) -> bool {
        self.meta.completed.len() == self.expected
    }
}

/// Checks the study of `src`'s `[study]` section; with `resume`, a folder holding part of
/// this study whose finished runs are kept (refused if it holds another study).
pub fn plan_study(
    src: &Source,
    options: StudyOptions,
    resume: Option<&Path>,
) -> Result<StudyPlan, LabError> {
    let mut study = Study::new(
        &src.spec,
        &src.origin,
        options.runs,
        options.seed,
        options.vertices,
    )?;
    study.batched = options.lanes;
    let (done, todo) = match resume {
        Some(dir) => results::study::pending(dir, &study, options.shard)?,
        None => (vec![], shard_runs(study.runs, options.shard)),
    };
    Ok(StudyPlan {
        study,
        done,
        todo,
        options,
    })
}

impl StudyPlan {
    /// The same plan resuming from `dir`, a folder holding part of this study: its finished
    /// runs are kept and only the others made (refused if it holds another study).
    pub fn resume(mut self, dir: &Path) -> Result<StudyPlan, LabError> {
        (self.done, self.todo) = results::study::pending(dir, &self.study, self.options.shard)?;
        Ok(self)
    }

    /// Runs still to do.
    pub fn todo(&self) -> usize {
        self.todo.len()
    }

    /// Makes the runs still to do, stopping early when `progress.stop` says so.
    pub fn execute(self, progress: Progress) -> Result<StudyOutcome, LabError> {
        let new = self.study.execute(
            &self.todo,
            self.options.threads,
            progress.done,
            progress.stop,
        )?;
        let mut ran: Vec<u64> = new.iter().map(|r| r.run).collect();
        ran.dedup();
        let mut rows = self.done;
        rows.extend(new);
        rows.sort_by_key(|r| r.run);
        let mut completed: Vec<u64> = rows.iter().map(|r| r.run).collect();
        completed.dedup();
        Ok(StudyOutcome {
            meta: self.study.meta(completed, self.options.shard),
            rows,
            ran: ran.len(),
            expected: shard_runs(self.study.runs, self.options.shard).len(),
        })
    }
}

/// How to tune.
#[derive(Clone, Copy, Debug, Default)]
pub struct TuneOptions {
    /// Evaluations per tuned controller and joint (default: the scenario's `tune.budget`).
    pub budget: Option<u64>,
    /// Seed of the optimizer and the tuning plants (default: the scenario's `tune.seed`).
    pub seed: Option<u64>,
    /// Worker threads (0: every core); the result does not depend on it.
    pub threads: usize,
}

/// A tune, checked, with the evaluations of an interrupted run of it: see [`plan_tune`].
#[derive(Debug)]
pub struct TunePlan {
    /// The tune.
    pub tune: Tune,
    recorded: Vec<Vec<crate::tune::Evaluation>>,
    options: TuneOptions,
}

/// Checks the tune of `src`'s `[tune]` section; with `resume`, a folder of a stopped run of
/// this tune whose evaluations are replayed instead of simulated (refused if it holds another
/// tune; a folder without a tune in it resumes nothing).
pub fn plan_tune(
    src: &Source,
    options: TuneOptions,
    resume: Option<&Path>,
) -> Result<TunePlan, LabError> {
    let plan = TunePlan {
        tune: Tune::new(&src.spec, &src.origin, options.budget, options.seed)?,
        recorded: vec![],
        options,
    };
    match resume {
        Some(dir) => plan.resume(dir),
        None => Ok(plan),
    }
}

impl TunePlan {
    /// The same plan resuming from `dir`: the evaluations a stopped run of this tune recorded
    /// there are replayed instead of simulated (refused if it holds another tune; a folder
    /// without a tune in it resumes nothing).
    pub fn resume(mut self, dir: &Path) -> Result<TunePlan, LabError> {
        if dir.join(results::tune::TUNE_MARKER).is_file() {
            self.recorded = results::tune::read_history(dir, &self.tune)?;
        }
        Ok(self)
    }

    /// Evaluations of the whole tune.
    pub fn evaluations(&self) -> usize {
        self.tune.targets.len() * self.tune.budget as usize
    }

    /// Tunes, stopping before a generation when `progress.stop` says so (the result then says
    /// it is not complete). Fails only when the folder resumed from holds evaluations the
    /// replay does not propose again (it was edited).
    pub fn execute(self, progress: Progress) -> Result<TuneResult, LabError> {
        self.tune.run_with(
            self.options.threads,
            progress.done,
            progress.stop,
            &self.recorded,
        )
    }
}

/// A comparison, checked: see [`plan_compare`].
#[derive(Debug)]
pub struct ComparePlan {
    tune: Tune,
    runs: u64,
    baseline: String,
    options: TuneOptions,
}

/// What a comparison returns.
#[derive(Debug)]
pub struct CompareOutcome {
    /// The tunes.
    pub tune: TuneResult,
    /// The scenario with the tuned values, as text (`tuned.toml`).
    pub tuned_text: String,
    /// The same, parsed.
    pub tuned: Scenario,
    /// The study of every version of every controller.
    pub meta: StudyMeta,
    /// Its rows.
    pub rows: Vec<StudyRow>,
    /// Its statistics.
    pub summary: Summary,
    /// Who wins, by how much, with what confidence.
    pub comparison: Comparison,
    /// The tuned scenario's own run, with trajectories.
    pub tuned_runs: Vec<RunResult>,
    /// Runs of the study.
    pub study_runs: u64,
    /// Versions of controllers compared.
    pub versions: usize,
}

/// Checks the tune and the study a comparison of `src` makes (`runs`: the study's runs,
/// default the `[study]` section's).
pub fn plan_compare(
    src: &Source,
    options: TuneOptions,
    runs: Option<u64>,
) -> Result<ComparePlan, LabError> {
    let tune = Tune::new(&src.spec, &src.origin, options.budget, options.seed)?;
    let baseline = src
        .spec
        .tune
        .as_ref()
        .and_then(|t| t.baseline.clone())
        .unwrap_or_else(|| "given".into());
    // Check the study before spending the tune's time.
    let probe = compare::study_of(&src.spec, &src.origin, runs, None)?;
    Ok(ComparePlan {
        tune,
        runs: probe.runs,
        baseline,
        options,
    })
}

impl ComparePlan {
    /// Evaluations of the tunes.
    pub fn evaluations(&self) -> usize {
        self.tune.targets.len() * self.tune.budget as usize
    }

    /// Runs of the study.
    pub fn study_runs(&self) -> u64 {
        self.runs
    }

    /// Tunes every controller (`tuning.done` after each evaluation), studies the tuned
    /// versions beside the given ones (`study.done` after each run) and runs the tuned
    /// scenario once with trajectories.
    pub fn execute(
        self,
        src: &Source,
        tuning: Progress,
        study: Progress,
    ) -> Result<CompareOutcome, LabError> {
        let origin = &src.origin;
        let result = self.tune.run(self.options.threads, tuning.done);
        let tuned_text = tuned_scenario(&src.text, origin, &result)?;
        let tuned = parse_scenario(&tuned_text, &format!("{origin} (tuned)"))?;
        let both = compare::combined(&src.spec, &tuned, &result, &self.baseline);
        let st = compare::study_of(&both, origin, Some(self.runs), None)?;
        let all = shard_runs(st.runs, None);
        let rows = st.execute(&all, self.options.threads, study.done, &|| false)?;
        let meta = st.meta(all, None);
        let summary = summarize(meta.clone(), &rows);
        let comparison = compare::compare(&result, &src.spec, &self.baseline, &meta, &rows);
        let jobs = build(&tuned, origin, 0, &[])?;
        let tuned_runs = run_all_in(&Workers::new(self.options.threads), &jobs, true, &|| {});
        Ok(CompareOutcome {
            versions: both.joints.iter().map(|j| j.controllers.len()).sum(),
            study_runs: st.runs,
            tune: result,
            tuned_text,
            tuned,
            meta,
            rows,
            summary,
            comparison,
            tuned_runs,
        })
    }
}

/// Joins the shard folders of one study into the unsplit study's meta and rows (refused for
/// shards of different studies, overlapping shards and missing runs).
pub fn merge(dirs: &[&Path]) -> Result<(StudyMeta, Vec<StudyRow>), LabError> {
    results::study::merge(dirs)
}

pub use crate::verify::{Effort, run_checks as verify};
