//! Runs jobs, in parallel, and turns each log into metrics and diagnostics.

pub mod build;
mod ctx;
pub mod shared;

use crate::metrics::{self, Logged, Metrics, RunSums};
use crate::parallel::Pool;
use crate::run::build::Job;
use crate::run::shared::{Shared, SharedPlant};
use serde::Serialize;
use supertwist_core::Real;
use supertwist_sim::{
    Coupled, LANES, LaneObserver, LaneRecord, LaneValues, Law, LawState, Observer, Outcome, Record,
    Setup, share_lanes, simulate_checked_batch, simulate_checked_lanes,
};

/// One trajectory sample, in the CSV's column order (docs/spec.md §7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Row {
    /// Time (s).
    pub t: f64,
    /// `r` (rad).
    pub reference: f64,
    /// True motor angle (rad).
    pub theta: f64,
    /// True motor rate (rad/s).
    pub theta_dot: f64,
    /// True link angle (rad).
    pub phi: f64,
    /// True link rate (rad/s).
    pub phi_dot: f64,
    /// Measured motor angle (rad).
    pub theta_measured: f64,
    /// Measured or estimated motor rate (rad/s).
    pub theta_dot_measured: f64,
    /// Measured link angle (rad).
    pub phi_measured: f64,
    /// The controller's `e` (rad).
    pub e: f64,
    /// The controller's `e_dot` (rad/s).
    pub e_dot: f64,
    /// The controller's `zeta` (rad/s).
    pub zeta: f64,
    /// Applied torque (N·m).
    pub u: f64,
    /// The controller's estimate of `f` (rad/s²).
    pub f_hat: f64,
    /// `L(t)` (N·m).
    pub disturbance: f64,
}

impl Row {
    /// The values in the order of [`CSV_COLUMNS`].
    pub fn values(&self) -> [f64; 15] {
        [
            self.t,
            self.reference,
            self.theta,
            self.theta_dot,
            self.phi,
            self.phi_dot,
            self.theta_measured,
            self.theta_dot_measured,
            self.phi_measured,
            self.e,
            self.e_dot,
            self.zeta,
            self.u,
            self.f_hat,
            self.disturbance,
        ]
    }
}

/// The CSV header, in order.
pub const CSV_COLUMNS: [&str; 15] = [
    "t",
    "reference",
    "theta",
    "theta_dot",
    "phi",
    "phi_dot",
    "theta_measured",
    "theta_dot_measured",
    "phi_measured",
    "e",
    "e_dot",
    "zeta",
    "u",
    "f_hat",
    "disturbance",
];

/// What the RBF controllers did to their networks (docs/spec.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Diagnostics {
    /// Widths clamped by the projection, each neuron at each sample counted.
    pub width_projections: u64,
    /// Time of the first clamp (s), if any.
    pub first_projection_time: Option<f64>,
    /// Smallest width at the end.
    pub min_width: f64,
    /// Largest `|c_ij|` at the end.
    pub max_abs_center: f64,
    /// Share of samples at which every activation was below 1e-6.
    pub dead_fraction: f64,
}

/// The result of one job.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Joint number (1-based).
    pub joint: usize,
    /// Joint name.
    pub joint_name: String,
    /// Controller kind.
    pub controller: crate::scenario::ControllerKind,
    /// Label.
    pub label: String,
    /// How the run ended.
    pub outcome: Outcome,
    /// The metrics; `None` if the run diverged.
    pub metrics: Option<Metrics>,
    /// For RBF controllers.
    pub diagnostics: Option<Diagnostics>,
    /// The trajectory, if it was kept.
    pub trajectory: Option<Vec<Row>>,
    /// Snapshots of an RBF network as it adapts, if the trajectory was kept.
    pub network: Option<NetworkLog>,
}

/// An RBF network over a run: one row per snapshot, `[t, W_1…W_J, b_1…b_J, c_11…c_1J,
/// c_21…c_2J]`. Snapshots every 10 samples, and at every sample of the first 50 ms after a
/// reference jump, where the laws move fastest.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NetworkLog {
    /// Neurons `J`.
    pub neurons: usize,
    /// The rows, each `1 + 4 J` values, one after another.
    pub data: Vec<f64>,
}

impl NetworkLog {
    /// The rows.
    pub fn rows(&self) -> impl Iterator<Item = &[f64]> {
        self.data.chunks_exact(1 + 4 * self.neurons.max(1))
    }

    /// The CSV header for `neurons` neurons.
    pub fn header(neurons: usize) -> Vec<String> {
        let mut h = vec!["t".to_string()];
        for (prefix, _) in [("w", 0), ("b", 1), ("c1_", 2), ("c2_", 3)] {
            h.extend((1..=neurons).map(|j| format!("{prefix}{j}")));
        }
        h
    }
}

/// What a [`Recorder`] hands back.
#[derive(Debug)]
pub struct Finished {
    /// `None` if the run diverged.
    pub metrics: Option<Metrics>,
    /// For RBF controllers.
    pub diagnostics: Option<Diagnostics>,
    /// The trajectory, if kept.
    pub rows: Option<Vec<Row>>,
    /// The network's snapshots, if kept (RBF controllers).
    pub network: Option<NetworkLog>,
}

/// What the metrics need of a run, sample by sample, in `T` (`f64` for one run, lanes for a
/// batch): the run's sums, taken in as it goes, and the signals the steady-state windows are
/// computed from, with the reference segment (shared by the lanes).
#[derive(Debug)]
struct SignalLog<T> {
    sums: RunSums<T>,
    e: Vec<T>,
    zeta: Vec<T>,
    u: Vec<T>,
    segment: Vec<u64>,
}

impl<T: Real> Default for SignalLog<T> {
    fn default() -> Self {
        SignalLog {
            sums: RunSums::new(),
            e: Vec::new(),
            zeta: Vec::new(),
            u: Vec::new(),
            segment: Vec::new(),
        }
    }
}

impl<T: Real> SignalLog<T> {
    /// The signals that differ from run to run (lane to lane).
    fn per_run(&mut self) -> [&mut Vec<T>; 3] {
        [&mut self.e, &mut self.zeta, &mut self.u]
    }

    /// Empties the log, keeping its buffers.
    fn clear(&mut self) {
        self.sums = RunSums::new();
        for v in self.per_run() {
            v.clear();
        }
        self.segment.clear();
    }

    /// Room for `samples` samples, so that logging never allocates.
    fn reserve(&mut self, samples: usize) {
        for v in self.per_run() {
            v.reserve_exact(samples);
        }
        self.segment.reserve_exact(samples);
    }

    /// Takes in one sample: `e`, `zeta`, `u`, `theta_dot`, `r - phi`, the time into the
    /// segment and the segment.
    #[inline(always)]
    fn push(&mut self, [e, zeta, u, theta_dot, link_error]: [T; 5], since: f64, segment: u64) {
        self.sums.add(e, u, theta_dot, link_error, since);
        self.e.push(e);
        self.zeta.push(zeta);
        self.u.push(u);
        self.segment.push(segment);
    }

    /// Samples logged.
    fn len(&self) -> usize {
        self.e.len()
    }

    /// The metrics of the `wanted` lanes.
    fn metrics<const N: usize>(&self, ts: f64, wanted: [bool; N]) -> [Option<Metrics>; N] {
        let logged = Logged {
            ts,
            e: &self.e,
            zeta: &self.zeta,
            u: &self.u,
            segment: &self.segment,
        };
        metrics::compute_from(&self.sums, &logged, wanted)
    }
}

/// Collects what the metrics and the CSV need.
#[derive(Debug, Default)]
pub struct Recorder {
    ts: f64,
    slope: f64,
    log: SignalLog<f64>,
    rbf: bool,
    projections: u64,
    first_projection: Option<f64>,
    silent: u64,
    end_network: Option<(f64, f64)>,
    rows: Option<Vec<Row>>,
    network: Option<NetworkLog>,
}

impl Recorder {
    /// A recorder that keeps the full trajectory too if `keep_rows`.
    pub fn new(keep_rows: bool) -> Self {
        Recorder {
            rows: keep_rows.then(Vec::new),
            network: keep_rows.then(NetworkLog::default),
            ..Default::default()
        }
    }

    /// Empties the recorder for the next run, keeping its buffers (a worker that runs many
    /// jobs then allocates nothing after its first).
    pub fn reuse(&mut self, keep_rows: bool) {
        self.log.clear();
        self.projections = 0;
        self.first_projection = None;
        self.silent = 0;
        self.end_network = None;
        self.rows = keep_rows.then(Vec::new);
        self.network = keep_rows.then(NetworkLog::default);
    }

    /// Metrics and diagnostics of the finished run (metrics `None` if it diverged).
    pub fn finish(&mut self, outcome: &Outcome) -> Finished {
        let n = self.log.len();
        let metrics = (outcome.diverged.is_none() && n > 0)
            .then(|| self.log.metrics(self.ts, [true])[0])
            .flatten();
        // A metric that is not finite (a window the run never reached, say) is written as
        // null on its own; the others stand.
        let diagnostics = self.rbf.then(|| {
            let (min_width, max_abs_center) = self.end_network.unwrap_or((f64::NAN, f64::NAN));
            Diagnostics {
                width_projections: self.projections,
                first_projection_time: self.first_projection,
                min_width,
                max_abs_center,
                dead_fraction: if n == 0 {
                    0.0
                } else {
                    self.silent as f64 / n as f64
                },
            }
        });
        Finished {
            metrics,
            diagnostics,
            rows: self.rows.take(),
            network: if self.rbf { self.network.take() } else { None },
        }
    }
}

impl Observer for Recorder {
    fn observe_init(&mut self, setup: &Setup, law: &Law) {
        self.ts = setup.ts;
        self.slope = law.slope();
        self.rbf = law.neurons() > 0;
        self.log.reserve(setup.samples);
        if let Some(rows) = &mut self.rows {
            rows.reserve_exact(setup.samples);
        }
        if let Some(log) = &mut self.network
            && law.neurons() > 0
        {
            let n = law.neurons();
            log.neurons = n;
            log.data
                .reserve_exact(network_snapshots(setup).saturating_mul(1 + 4 * n));
        }
    }

    #[inline(always)]
    fn observe_sample(&mut self, r: &Record, state: &LawState) {
        self.log.push(
            [
                r.e_true(),
                r.zeta_true(self.slope),
                r.u,
                r.x[1],
                r.reference.0 - r.x[2],
            ],
            r.since_segment,
            r.segment,
        );
        if self.rbf {
            let p = r.out.width_projections as u64;
            if p > 0 && self.first_projection.is_none() {
                self.first_projection = Some(r.t);
            }
            self.projections += p;
            self.silent += r.out.silent as u64;
            if let Some(log) = &mut self.network
                && (r.k.is_multiple_of(10) || r.since_segment < 0.05)
            {
                log.data.push(r.t + self.ts); // the state after this sample's update
                let logged = state.extend_with_network(&mut log.data);
                debug_assert!(logged, "an RBF law's state has its network");
            }
        }
        if let Some(rows) = &mut self.rows {
            rows.push(Row::from(r));
        }
    }

    fn observe_final(&mut self, _outcome: &Outcome, state: &LawState) {
        if let Some(net) = state.network() {
            self.end_network = Some((net.min_width(), net.max_abs_center()));
        }
    }

    /// Only the network snapshots of a kept trajectory read the controller state.
    fn needs_state(&self) -> bool {
        self.network.is_some()
    }
}

/// Records a batch of runs in lanes ([`simulate_lanes`]): what the metrics need, one
/// vector of lanes per sample and signal, the metrics then computed in lanes too. Each run
/// gets the numbers a [`Recorder`] would give it alone.
#[derive(Debug, Default)]
pub struct LaneRecorder {
    ts: f64,
    slope: LaneValues,
    log: SignalLog<LaneValues>,
    rbf: bool,
    projections: LaneValues,
    first_projection: [Option<f64>; LANES],
    silent: LaneValues,
    end_network: [Option<(f64, f64)>; LANES],
}

impl LaneRecorder {
    /// Empties the recorder for the next batch, keeping its buffers.
    fn reuse(&mut self) {
        self.log.clear();
        self.projections = LaneValues::splat(0.0);
        self.first_projection = [None; LANES];
        self.silent = LaneValues::splat(0.0);
        self.end_network = [None; LANES];
    }

    /// The metrics and diagnostics of each lane's run, given how each ended.
    fn finish(&self, outcomes: &[Outcome]) -> Vec<Finished> {
        let wanted: [bool; LANES] =
            core::array::from_fn(|i| outcomes.get(i).is_some_and(|o| o.diverged.is_none()));
        let metrics = (wanted.contains(&true) && self.log.len() > 0)
            .then(|| self.log.metrics(self.ts, wanted));
        outcomes
            .iter()
            .enumerate()
            .map(|(i, outcome)| {
                // A lane is logged up to its last sample, as a run alone is.
                let logged = outcome.samples;
                let diagnostics = self.rbf.then(|| {
                    let (min_width, max_abs_center) =
                        self.end_network[i].unwrap_or((f64::NAN, f64::NAN));
                    Diagnostics {
                        width_projections: self.projections.lane(i) as u64,
                        first_projection_time: self.first_projection[i],
                        min_width,
                        max_abs_center,
                        dead_fraction: if logged == 0 {
                            0.0
                        } else {
                            self.silent.lane(i) / logged as f64
                        },
                    }
                });
                Finished {
                    metrics: metrics.as_ref().and_then(|m| m[i]),
                    diagnostics,
                    rows: None,
                    network: None,
                }
            })
            .collect()
    }
}

impl LaneObserver for LaneRecorder {
    fn observe_init(&mut self, lane: usize, setup: &Setup, law: &Law) {
        self.ts = setup.ts;
        self.slope.0[lane] = law.slope();
        self.rbf = law.neurons() > 0;
        self.log.reserve(setup.samples);
    }

    #[inline(always)]
    fn observe_samples(&mut self, r: &LaneRecord<'_>, _states: &[LawState]) {
        let reference = LaneValues::splat(r.reference.0);
        // As `Record::e_true` and `Record::zeta_true`, lane by lane.
        let e = reference - r.x[0];
        let zeta = LaneValues::splat(r.reference.1) - r.x[1] + self.slope * e;
        self.log.push(
            [e, zeta, r.u, r.x[1], reference - r.x[2]],
            r.since_segment,
            r.segment,
        );
        if self.rbf {
            let active = LaneValues::from_fn(|i| if r.active[i] { 1.0 } else { 0.0 });
            self.projections = self.projections + r.out.width_projections * active;
            self.silent = self.silent + r.out.silent * active;
            // The floor acts at few samples: one comparison of the lanes at the others.
            if r.out.width_projections.0.iter().any(|&p| p > 0.0) {
                for i in 0..LANES {
                    if r.active[i]
                        && self.first_projection[i].is_none()
                        && r.out.width_projections.lane(i) > 0.0
                    {
                        self.first_projection[i] = Some(r.t);
                    }
                }
            }
        }
    }

    fn observe_final(&mut self, lane: usize, _outcome: &Outcome, state: &LawState) {
        if let Some(net) = state.network() {
            self.end_network[lane] = Some((net.min_width(), net.max_abs_center()));
        }
    }
}

/// Runs one job.
pub fn run_job(job: &Job, keep_trajectory: bool) -> RunResult {
    run_job_with(job, keep_trajectory, &mut Recorder::new(keep_trajectory))
}

/// Runs one job with a recorder whose buffers are reused (a joint of a coupled run: the
/// whole run, this joint recorded).
pub fn run_job_with(job: &Job, keep_trajectory: bool, rec: &mut Recorder) -> RunResult {
    rec.reuse(keep_trajectory);
    let outcome = match job.shared() {
        Some(shared) => simulate_shared(shared.run(), &mut [(shared.joint(), rec)]),
        None => job.run().simulate(rec),
    };
    result_of(job, outcome, rec)
}

/// Runs a coupled run once, recording joint `j` to `rec` for each `(j, rec)` of `watched`
/// (the other joints unwatched).
fn simulate_shared(run: &Coupled<SharedPlant>, watched: &mut [(usize, &mut Recorder)]) -> Outcome {
    let mut unwatched: Vec<()> = vec![(); run.joints().len()];
    let mut observers: Vec<&mut dyn Observer> = unwatched
        .iter_mut()
        .map(|u| u as &mut dyn Observer)
        .collect();
    for (j, rec) in watched.iter_mut() {
        observers[*j] = &mut **rec;
    }
    run.simulate(&mut observers)
}

/// Runs the jobs of one to [`LANES`] coupled runs (each job a joint of one of them), each run
/// once, each job with its own recorder: several runs side by side in SIMD lanes where
/// they share lanes ([`Coupled::share_lanes`]; the same numbers as alone), else one by one.
fn run_shared_jobs(jobs: &[&Job], keep_trajectories: bool, ws: &mut Workspace) -> Vec<RunResult> {
    fn shared(job: &Job) -> &Shared {
        job.shared().expect("jobs of coupled runs")
    }
    // The runs in the order of their first job, and each job's run.
    let mut runs: Vec<&Coupled<SharedPlant>> = Vec::new();
    let mut firsts: Vec<&Shared> = Vec::new();
    let of_job: Vec<usize> = jobs
        .iter()
        .map(|job| {
            let s = shared(job);
            firsts
                .iter()
                .position(|r| r.same_run(s))
                .unwrap_or_else(|| {
                    firsts.push(s);
                    runs.push(s.run());
                    runs.len() - 1
                })
        })
        .collect();
    let recs = ws.recorders(jobs.len());
    for rec in recs.iter_mut() {
        rec.reuse(keep_trajectories);
    }
    let outcomes = {
        // Each run's observers, joint by joint: its job's recorder, or none for a joint that
        // no job watches.
        let mut unwatched: Vec<Vec<()>> = runs.iter().map(|c| vec![(); c.joints().len()]).collect();
        let mut watched: Vec<Vec<Option<&mut Recorder>>> = runs
            .iter()
            .map(|c| (0..c.joints().len()).map(|_| None).collect())
            .collect();
        for ((job, rec), &run) in jobs.iter().zip(recs.iter_mut()).zip(&of_job) {
            watched[run][shared(job).joint()] = Some(rec);
        }
        let mut observers: Vec<Vec<&mut dyn Observer>> = watched
            .iter_mut()
            .zip(&mut unwatched)
            .map(|(w, u)| {
                w.iter_mut()
                    .zip(u.iter_mut())
                    .map(|(w, u)| match w {
                        Some(rec) => &mut **rec as &mut dyn Observer,
                        None => u as &mut dyn Observer,
                    })
                    .collect()
            })
            .collect();
        let mut lanes: Vec<&mut [&mut dyn Observer]> =
            observers.iter_mut().map(|o| o.as_mut_slice()).collect();
        let side_by_side = if runs.len() > 1 {
            Coupled::simulate_lanes(&runs, &mut lanes)
        } else {
            None
        };
        side_by_side.unwrap_or_else(|| {
            runs.iter()
                .zip(lanes.iter_mut())
                .map(|(run, observers)| run.simulate(observers))
                .collect()
        })
    };
    jobs.iter()
        .zip(recs.iter_mut())
        .zip(&of_job)
        .map(|((job, rec), &run)| result_of(job, outcomes[run], rec))
        .collect()
}

/// `jobs` in groups that run together: the jobs of one coupled run (simulated once) or, with
/// `coupled_lanes`, of up to [`LANES`] coupled runs that share lanes; the others alone or,
/// with `lanes`, up to [`LANES`] of one shape (in SIMD lanes). Groups in the order of their
/// first job.
fn groups(jobs: &[&Job], lanes: bool, coupled_lanes: bool) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    // The coupled runs of each group, in the order of their first job (none for jobs alone).
    let mut runs: Vec<Vec<&Shared>> = Vec::new();
    for (i, job) in jobs.iter().enumerate() {
        let fits = |g: &Vec<usize>, runs: &Vec<&Shared>| {
            let first = jobs[g[0]];
            match job.shared() {
                // A joint of a run in the group, or of a run that can share its lanes.
                Some(b) => {
                    runs.iter().any(|r| r.same_run(b))
                        || (coupled_lanes
                            && !runs.is_empty()
                            && runs.len() < LANES
                            && runs[0].run().share_lanes(b.run()))
                }
                None => {
                    lanes
                        && first.shared().is_none()
                        && g.len() < LANES
                        && share_lanes((first.setup(), first.law()), (job.setup(), job.law()))
                }
            }
        };
        match groups.iter().zip(&runs).position(|(g, r)| fits(g, r)) {
            Some(n) => {
                groups[n].push(i);
                if let Some(b) = job.shared()
                    && !runs[n].iter().any(|r| r.same_run(b))
                {
                    runs[n].push(b);
                }
            }
            None => {
                groups.push(vec![i]);
                runs.push(job.shared().into_iter().collect());
            }
        }
    }
    groups
}

/// Runs `jobs` in SIMD lanes where they share a shape ([`simulate_batch`]), one by one
/// where not, the joints of one coupled run together (and, with `coupled_lanes`, coupled
/// runs that share lanes side by side), with the workspace's recorders: the same results as
/// [`run_job_with`] on each, in the order of `jobs`.
pub fn run_jobs_batched(jobs: &[&Job], ws: &mut Workspace, coupled_lanes: bool) -> Vec<RunResult> {
    if jobs.iter().all(|j| j.shared().is_none()) {
        return run_alone_batched(jobs, ws);
    }
    let mut out: Vec<(usize, RunResult)> = Vec::with_capacity(jobs.len());
    for g in groups(jobs, true, coupled_lanes) {
        let members: Vec<&Job> = g.iter().map(|&i| jobs[i]).collect();
        let results = if members[0].shared().is_some() {
            run_shared_jobs(&members, false, ws)
        } else {
            run_alone_batched(&members, ws)
        };
        out.extend(g.into_iter().zip(results));
    }
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, r)| r).collect()
}

/// [`run_jobs_batched`] of jobs none of which is part of a coupled run.
fn run_alone_batched(jobs: &[&Job], ws: &mut Workspace) -> Vec<RunResult> {
    let mut results = Vec::with_capacity(jobs.len());
    for chunk in jobs.chunks(LANES) {
        if chunk.len() > 1 {
            ws.lanes.reuse();
            let runs: Vec<_> = chunk.iter().map(|j| j.run()).collect();
            let done = simulate_checked_lanes(&runs, &mut ws.lanes);
            if let Some(outcomes) = done {
                let finished = ws.lanes.finish(&outcomes);
                for ((job, outcome), f) in chunk.iter().zip(outcomes).zip(finished) {
                    results.push(result_from(job, outcome, f));
                }
                continue;
            }
        }
        results.extend(run_jobs_each(chunk, ws));
    }
    results
}

/// [`run_jobs_batched`] with a [`Recorder`] per run (for runs that cannot share lanes).
fn run_jobs_each(jobs: &[&Job], ws: &mut Workspace) -> Vec<RunResult> {
    let recs = ws.recorders(jobs.len());
    for rec in recs.iter_mut() {
        rec.reuse(false);
    }
    let runs: Vec<_> = jobs.iter().map(|j| j.run()).collect();
    let outcomes = simulate_checked_batch(&runs, recs);
    jobs.iter()
        .zip(outcomes)
        .zip(recs.iter_mut())
        .map(|((job, outcome), rec)| result_of(job, outcome, rec))
        .collect()
}

/// The result of `job` from its outcome and its recorder.
fn result_of(job: &Job, outcome: Outcome, rec: &mut Recorder) -> RunResult {
    let finished = rec.finish(&outcome);
    result_from(job, outcome, finished)
}

/// The result of `job` from its outcome and what was recorded.
pub(crate) fn result_from(job: &Job, outcome: Outcome, finished: Finished) -> RunResult {
    let Finished {
        metrics,
        diagnostics,
        rows: trajectory,
        network,
    } = finished;
    RunResult {
        joint: job.joint,
        joint_name: job.joint_name.clone(),
        controller: job.controller,
        label: job.label.clone(),
        outcome,
        metrics,
        diagnostics,
        trajectory,
        network,
    }
}

/// Runs every job on up to `threads` threads (0: all cores); results keep the jobs' order
/// and do not depend on the thread count.
pub fn run_all(jobs: &[Job], keep_trajectories: bool, threads: usize) -> Vec<RunResult> {
    run_all_in(&Workers::new(threads), jobs, keep_trajectories, &|| {})
}

/// [`run_all`] on `pool`'s threads, calling `done` after each finished job (for a progress
/// bar).
pub fn run_all_in(
    pool: &Workers,
    jobs: &[Job],
    keep_trajectories: bool,
    done: &(dyn Fn() + Sync),
) -> Vec<RunResult> {
    let all: Vec<&Job> = jobs.iter().collect();
    // Without trajectories, jobs of one shape share SIMD lanes, up to LANES a batch; the
    // joints of a coupled run are simulated once, together, and coupled runs that share lanes
    // side by side, either way.
    let groups = groups(&all, !keep_trajectories, true);
    let per_group = pool.map(groups.len(), &|g, ws| {
        let batch: Vec<&Job> = groups[g].iter().map(|&i| &jobs[i]).collect();
        let results = match (batch[0].shared(), keep_trajectories) {
            (Some(_), keep) => run_shared_jobs(&batch, keep, ws),
            (None, true) => vec![run_job_with(batch[0], true, ws.recorder())],
            (None, false) => run_alone_batched(&batch, ws),
        };
        for _ in &results {
            done();
        }
        results
    });
    let mut out: Vec<(usize, RunResult)> = groups
        .iter()
        .flatten()
        .copied()
        .zip(per_group.into_iter().flatten())
        .collect();
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, r)| r).collect()
}

/// What a worker thread keeps from one job to the next: recorders whose buffers are reused,
/// so that a worker allocates for its first jobs only.
#[derive(Debug, Default)]
pub struct Workspace {
    recorders: Vec<Recorder>,
    lanes: LaneRecorder,
}

/// Threads with a [`Workspace`] each: what runs many jobs (see [`crate::parallel`]).
pub type Workers = Pool<Workspace>;

impl Workspace {
    /// The first recorder.
    pub fn recorder(&mut self) -> &mut Recorder {
        &mut self.recorders(1)[0]
    }

    /// The first `n` recorders.
    pub fn recorders(&mut self, n: usize) -> &mut [Recorder] {
        while self.recorders.len() < n {
            self.recorders.push(Recorder::new(false));
        }
        &mut self.recorders[..n]
    }
}

/// How many network snapshots a kept trajectory holds: every 10th sample, and every sample
/// of the 50 ms after each jump of the reference; never more than one a sample, however
/// fast the reference jumps.
fn network_snapshots(setup: &Setup) -> usize {
    let end = setup.samples as f64 * setup.ts;
    let segments = usize::try_from(setup.reference.segment(end))
        .unwrap_or(usize::MAX)
        .saturating_add(1);
    let per_jump = (0.05 / setup.ts).ceil() as usize + 1;
    (setup.samples / 10 + 1)
        .saturating_add(segments.saturating_mul(per_jump))
        .min(setup.samples)
}

/// Bytes one run holds: the log the metrics are taken from (`e`, `zeta`, `u` and the
/// segment: 4 values a sample) and, with
/// trajectories, a [`Row`] a sample and the network snapshots ([`network_snapshots`]).
fn bytes_of(job: &Job, keep_trajectories: bool) -> u64 {
    let samples = job.setup().samples as u64;
    let log = samples * 4 * 8;
    if !keep_trajectories {
        return log;
    }
    let network = match job.law().neurons() as u64 {
        0 => 0,
        n => network_snapshots(job.setup()) as u64 * (1 + 4 * n) * 8,
    };
    log + samples * std::mem::size_of::<Row>() as u64 + network
}

/// About how many bytes running `jobs` holds at once: every run's trajectories when they are
/// kept (they are written at the end), or the logs of the runs under way.
pub fn memory_estimate(jobs: &[Job], keep_trajectories: bool) -> u64 {
    let per_job = |j: &Job| bytes_of(j, keep_trajectories);
    if keep_trajectories {
        jobs.iter().map(per_job).sum()
    } else {
        let at_once = std::thread::available_parallelism().map_or(1, |n| n.get()) * LANES;
        let mut sizes: Vec<u64> = jobs.iter().map(per_job).collect();
        sizes.sort_unstable_by(|a, b| b.cmp(a));
        sizes.iter().take(at_once).sum()
    }
}

/// The most memory a run may plan to hold: half of the smallest of what the process may
/// have, 4 GiB where none of it can be read. See [`memory_budget`].
pub fn memory_limit() -> u64 {
    memory_budget().0
}

/// The most memory a run may plan to hold, and what bounds it: half of the smallest of the
/// machine's memory, what the process's address-space and data limits (`ulimit -v`, `-d`)
/// leave of them, and the memory limit of its control group (a container's, a Slurm job's,
/// a systemd unit's), read from `/proc` and `/sys/fs/cgroup`. A run that plans more is
/// refused before it starts, rather than aborting in an allocation.
pub fn memory_budget() -> (u64, &'static str) {
    let read = |path: &str| std::fs::read_to_string(path).ok();
    let mut bounds: Vec<(u64, &'static str)> = vec![];
    if let Some(total) = read("/proc/meminfo").as_deref().and_then(mem_total) {
        bounds.push((total, "this machine's memory"));
    }
    if let (Some(limits), Some(status)) = (read("/proc/self/limits"), read("/proc/self/status")) {
        // Threads reserve address space of their own: a stack and an allocator arena each.
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as u64 + 1;
        let reserve = threads * (64 << 20);
        for (limit, used, what) in [
            (
                "Max address space",
                "VmSize:",
                "the process's address-space limit (ulimit -v)",
            ),
            (
                "Max data size",
                "VmData:",
                "the process's data limit (ulimit -d)",
            ),
        ] {
            if let Some(max) = soft_limit(&limits, limit) {
                let used = status_bytes(&status, used).unwrap_or(0);
                bounds.push((max.saturating_sub(used).saturating_sub(reserve), what));
            }
        }
    }
    if let Some(max) = read("/proc/self/cgroup").and_then(|c| cgroup_limit(&c, read)) {
        bounds.push((max, "the memory limit of this process's control group"));
    }
    bounds
        .into_iter()
        .min_by_key(|b| b.0)
        .map_or((4 << 30, "a default of 4 GiB"), |(b, what)| (b / 2, what))
}

/// `MemTotal` of `/proc/meminfo`, in bytes.
fn mem_total(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// The soft limit named `name` of `/proc/self/limits`, in bytes (`None`: unlimited).
fn soft_limit(limits: &str, name: &str) -> Option<u64> {
    let rest = limits.lines().find_map(|l| l.strip_prefix(name))?;
    rest.split_whitespace().next()?.parse().ok()
}

/// A `VmSize:`-like line of `/proc/self/status`, in bytes.
fn status_bytes(status: &str, key: &str) -> Option<u64> {
    let rest = status.lines().find_map(|l| l.strip_prefix(key))?;
    let kib: u64 = rest.split_whitespace().next()?.parse().ok()?;
    Some(kib.saturating_mul(1024))
}

/// The smallest memory limit of the process's control group and its ancestors, from
/// `/proc/self/cgroup` (`cgroup`) and the files `read` returns: cgroup v2's `memory.max`,
/// or v1's `memory.limit_in_bytes` (whose "unlimited" is a huge number, never the least).
fn cgroup_limit(cgroup: &str, read: impl Fn(&str) -> Option<String>) -> Option<u64> {
    let mut least: Option<u64> = None;
    for line in cgroup.lines() {
        let mut parts = line.splitn(3, ':');
        let (Some(id), Some(controllers), Some(path)) = (parts.next(), parts.next(), parts.next())
        else {
            continue;
        };
        let (root, file) = match (id, controllers) {
            ("0", "") => ("/sys/fs/cgroup", "memory.max"),
            (_, c) if c.split(',').any(|c| c == "memory") => {
                ("/sys/fs/cgroup/memory", "memory.limit_in_bytes")
            }
            _ => continue,
        };
        let mut dir = path.trim_end_matches('/').to_string();
        loop {
            let value = read(&format!("{root}{dir}/{file}"));
            if let Some(v) = value.as_deref().and_then(|v| v.trim().parse::<u64>().ok()) {
                least = Some(least.map_or(v, |l| l.min(v)));
            }
            match dir.rfind('/') {
                Some(i) => dir.truncate(i),
                None => break,
            }
            if dir.is_empty() {
                break;
            }
        }
    }
    least
}

/// `bytes` as a person reads it: `453 MB`, `2.6 GB`.
pub fn format_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    match bytes {
        0..1_000_000 => format!("{:.0} kB", (b / 1e3).max(1.0)),
        1_000_000..1_000_000_000 => format!("{:.0} MB", b / 1e6),
        _ => format!("{:.1} GB", b / 1e9),
    }
}

/// Refuses, before anything runs, a run that would need more memory than
/// [`memory_limit`], naming `duration` (what makes it so) and the estimate.
pub fn check_memory(
    jobs: &[Job],
    keep_trajectories: bool,
    origin: &str,
) -> Result<(), crate::LabError> {
    let need = memory_estimate(jobs, keep_trajectories);
    let (limit, bound) = memory_budget();
    if need <= limit {
        return Ok(());
    }
    let samples = jobs.iter().map(|j| j.setup().samples).max().unwrap_or(0);
    Err(crate::LabError::Invalid {
        origin: origin.to_string(),
        path: "duration".into(),
        message: format!(
            "{} run(s) of {samples} samples would hold about {} in memory, more than the {} \
             allowed, half of {bound}{}; shorten `duration` or lengthen `ts`",
            jobs.len(),
            format_bytes(need),
            format_bytes(limit),
            if keep_trajectories {
                ", since their trajectories are kept for the CSVs and figures; --metrics-only keeps none"
            } else {
                ""
            }
        ),
    })
}

/// About how many bytes the trajectory and network CSVs of `jobs` take on disk: some 300 bytes
/// a sample for a trajectory row, and for an RBF network `1 + 4 J` values of some 19
/// characters every tenth sample (measured on `paper`: 290 and 70 bytes a sample).
pub fn output_estimate(jobs: &[Job]) -> u64 {
    jobs.iter()
        .map(|j| {
            let network = match j.law().neurons() as u64 {
                0 => 0,
                n => (1 + 4 * n) * 2,
            };
            j.setup().samples as u64 * (300 + network)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rows_values_are_its_csv_columns_in_order() {
        let values: [f64; 15] = core::array::from_fn(|i| i as f64 + 0.5);
        let [
            t,
            reference,
            theta,
            theta_dot,
            phi,
            phi_dot,
            tm,
            tdm,
            pm,
            e,
            e_dot,
            zeta,
            u,
            f_hat,
            d,
        ] = values;
        let row = Row {
            t,
            reference,
            theta,
            theta_dot,
            phi,
            phi_dot,
            theta_measured: tm,
            theta_dot_measured: tdm,
            phi_measured: pm,
            e,
            e_dot,
            zeta,
            u,
            f_hat,
            disturbance: d,
        };
        assert_eq!(row.values(), values);
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(vec![]);
        w.write_record(CSV_COLUMNS).unwrap();
        w.serialize(row).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next().unwrap(), CSV_COLUMNS.join(","));
        let written: Vec<f64> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(written, values);
    }

    /// The limits are read as the kernel writes them: `/proc/self/limits`' soft limit in
    /// bytes or "unlimited", `/proc/self/status` in kB, and the least `memory.max` from the
    /// process's group up (cgroup v2), or v1's `memory.limit_in_bytes`.
    #[test]
    fn memory_limits_are_read_from_the_kernels_files() {
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max data size             unlimited            unlimited            bytes     \n\
                      Max address space         4294967296           unlimited            bytes     \n";
        assert_eq!(soft_limit(limits, "Max address space"), Some(4 << 30));
        assert_eq!(soft_limit(limits, "Max data size"), None);
        assert_eq!(
            status_bytes("VmPeak:\t  9 kB\nVmSize:\t  2048 kB\n", "VmSize:"),
            Some(2 << 20)
        );
        assert_eq!(
            mem_total("MemTotal:       24576000 kB\nMemFree: 1 kB\n"),
            Some(24_576_000 * 1024)
        );

        let files = |path: &str| match path {
            "/sys/fs/cgroup/job/step/memory.max" => Some("max\n".to_string()),
            "/sys/fs/cgroup/job/memory.max" => Some("1073741824\n".to_string()),
            "/sys/fs/cgroup/memory/slurm/memory.limit_in_bytes" => Some("536870912\n".to_string()),
            "/sys/fs/cgroup/memory/memory.limit_in_bytes" => {
                Some("9223372036854771712\n".to_string())
            }
            _ => None,
        };
        assert_eq!(cgroup_limit("0::/job/step\n", files), Some(1 << 30));
        assert_eq!(cgroup_limit("0::/\n", files), None);
        assert_eq!(
            cgroup_limit("4:memory:/slurm\n3:cpu,cpuacct:/slurm\n", files),
            Some(512 << 20)
        );
        let (budget, _) = memory_budget();
        assert!(
            budget > 0
                && budget
                    <= mem_total(&std::fs::read_to_string("/proc/meminfo").unwrap()).unwrap() / 2
        );
    }
}
