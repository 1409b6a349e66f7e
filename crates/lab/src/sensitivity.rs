//! What moves the paper's conclusions: the same scenario re-run with one choice changed at a
//! time (the sliding slope `k`, which adaptive laws run, the sensor, a computation delay).

use crate::error::LabError;
use crate::metrics::Metrics;
use crate::run::build::{Job, build};
use crate::run::{Workers, run_all_in};
use crate::scenario::*;
use serde::{Deserialize, Serialize};

/// One re-run setting and what every controller did in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Setting {
    /// What was changed, e.g. `k = 5`.
    pub label: String,
    /// Whether this is the scenario's own setting.
    pub baseline: bool,
    /// One entry per controller and joint.
    pub runs: Vec<SettingRun>,
}

/// A controller on a joint in one setting.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettingRun {
    /// Joint number.
    pub joint: usize,
    /// Controller kind.
    pub controller: crate::scenario::ControllerKind,
    /// Label.
    pub label: String,
    /// `None` if it diverged.
    pub metrics: Option<Metrics>,
    /// When it diverged.
    pub diverged_time: Option<f64>,
}

/// One choice, varied.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    /// Short key (`k`, `laws`, `sensor`, `delay`).
    pub key: String,
    /// Heading.
    pub title: String,
    /// Why it matters.
    pub why: String,
    /// The settings, in order.
    pub settings: Vec<Setting>,
}

/// Every sweep (`sensitivity.json`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// The sweeps.
    pub sweeps: Vec<Sweep>,
}

/// Whether a scenario has the paper's shape: joints 1 and 2 each with `sta`, `rbf-smc` and
/// `rbf-sta` (the comparison the paper's Table 2 makes).
pub fn is_paper_shaped(s: &Scenario) -> bool {
    s.joints.len() >= 2
        && s.joints[..2].iter().all(|j| {
            [
                ControllerKind::Sta,
                ControllerKind::RbfSmc,
                ControllerKind::RbfSta,
            ]
            .iter()
            .all(|k| j.controllers.iter().any(|c| c.kind == *k))
        })
}

fn each_controller(s: &mut Scenario, f: impl Fn(&mut ControllerSpec)) {
    for j in &mut s.joints {
        for c in &mut j.controllers {
            f(c);
        }
    }
}

/// Whether two scenarios describe the same runs (defaults made explicit: `k` absent is 10).
fn same_runs(a: &Scenario, b: &Scenario) -> bool {
    let normal = |s: &Scenario| {
        let mut s = s.clone();
        each_controller(&mut s, |c| c.k = Some(c.slope()));
        s
    };
    normal(a) == normal(b)
}

/// The variants of `base` that each sweep runs, with their labels.
pub fn variants(base: &Scenario) -> Vec<(Sweep, Vec<Scenario>)> {
    let k = [5.0, 10.0, 20.0]
        .iter()
        .map(|&k| {
            let mut s = base.clone();
            each_controller(&mut s, |c| c.k = Some(k));
            (format!("k = {k}"), s)
        })
        .collect();
    vec![
        sweep(
            base,
            ("k", "Sliding slope k"),
            "The paper does not give k in zeta = e_dot + k e; 10 /s is our assumption.",
            k,
        ),
        sweep(
            base,
            ("laws", "Adaptive laws switched on one by one"),
            "The paper's contribution is adapting widths and centers as well as weights.",
            vec![
                ("weights only".into(), with_laws(base, true, false, false)),
                (
                    "weights + widths".into(),
                    with_laws(base, true, true, false),
                ),
                (
                    "all three (paper)".into(),
                    with_laws(base, true, true, true),
                ),
            ],
        ),
        sweep(
            base,
            ("sensor", "Ideal sensor against the 4096-count encoder"),
            "The paper's rig measures angles with encoders and derives the rates from them.",
            vec![
                ("ideal".into(), with_sensor(base, false)),
                ("encoder 4096".into(), with_sensor(base, true)),
            ],
        ),
        sweep(
            base,
            ("delay", "Computation delay"),
            "A real-time loop often applies u one sample late; the paper does not say.",
            vec![
                ("no delay".into(), with_delay(base, 0)),
                ("one sample".into(), with_delay(base, 1)),
            ],
        ),
    ]
}

/// A sweep of labelled settings, each the scenario to run; the one that runs as `base` does
/// is marked as this run.
fn sweep(
    base: &Scenario,
    (key, title): (&str, &str),
    why: &str,
    settings: Vec<(String, Scenario)>,
) -> (Sweep, Vec<Scenario>) {
    let runs: Vec<Scenario> = settings.iter().map(|(_, s)| s.clone()).collect();
    let settings = settings
        .into_iter()
        .map(|(label, s)| Setting {
            baseline: same_runs(&s, base),
            label,
            runs: vec![],
        })
        .collect();
    (
        Sweep {
            key: key.into(),
            title: title.into(),
            why: why.into(),
            settings,
        },
        runs,
    )
}

/// `base` with the RBF controllers' weight, width and center laws on or off.
fn with_laws(base: &Scenario, w: bool, b: bool, c: bool) -> Scenario {
    let mut s = base.clone();
    each_controller(&mut s, |ctrl| {
        if let Some(r) = &mut ctrl.rbf {
            r.adapt_weights = w;
            r.adapt_widths = b;
            r.adapt_centers = c;
        }
    });
    s
}

/// `base` with ideal sensors, or with an encoder of 4096 counts and a 50 Hz filtered
/// difference where a joint has no encoder.
fn with_sensor(base: &Scenario, encoder: bool) -> Scenario {
    let mut s = base.clone();
    for j in &mut s.joints {
        j.sensor = if encoder {
            match j.sensor.kind {
                SensorKind::Encoder => j.sensor,
                SensorKind::Ideal => SensorSpec {
                    kind: SensorKind::Encoder,
                    counts_per_rev: Some(4096),
                    velocity: Some(VelocitySpec {
                        kind: VelocityKind::FilteredDifference,
                        cutoff_hz: Some(50.0),
                        lipschitz: None,
                    }),
                },
            }
        } else {
            SensorSpec::default()
        };
    }
    s
}

/// `base` with every joint's torque applied `d` samples late.
fn with_delay(base: &Scenario, d: u32) -> Scenario {
    let mut s = base.clone();
    for j in &mut s.joints {
        j.delay_samples = d;
    }
    s
}

/// Every sweep with the jobs of each of its settings.
pub type Plan = Vec<(Sweep, Vec<Vec<Job>>)>;

/// The jobs of every sweep, built up front so a bad variant is an error before any work.
pub fn plan(base: &Scenario, origin: &str) -> Result<Plan, LabError> {
    variants(base)
        .into_iter()
        .map(|(sweep, scenarios)| {
            let jobs = scenarios
                .iter()
                .map(|s| build(s, origin, 0, &[]))
                .collect::<Result<Vec<_>, _>>()?;
            Ok((sweep, jobs))
        })
        .collect()
}

/// Number of runs [`run`] will make.
pub fn count(plan: &Plan) -> usize {
    plan.iter().flat_map(|(_, j)| j.iter().map(Vec::len)).sum()
}

/// Runs a plan (metrics only) on `threads` threads (0: every core).
pub fn run(plan: Plan, threads: usize, done: &(dyn Fn() + Sync)) -> Sensitivity {
    run_in(&Workers::new(threads), plan, done)
}

/// [`run`] on `pool`'s threads.
pub fn run_in(pool: &Workers, plan: Plan, done: &(dyn Fn() + Sync)) -> Sensitivity {
    let mut sweeps = Vec::new();
    for (mut sweep, jobs) in plan {
        for (setting, jobs) in sweep.settings.iter_mut().zip(jobs) {
            let results = run_all_in(pool, &jobs, false, done);
            setting.runs = results
                .into_iter()
                .map(|r| SettingRun {
                    joint: r.joint,
                    controller: r.controller,
                    label: r.label,
                    metrics: r.metrics,
                    diverged_time: r.outcome.diverged,
                })
                .collect();
        }
        sweeps.push(sweep);
    }
    Sensitivity { sweeps }
}
