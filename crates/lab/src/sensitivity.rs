//! What moves the paper's conclusions: the same scenario re-run with one choice changed at a
//! time (the sliding slope `k`, which adaptive laws run, the sensor, a computation delay).

use crate::error::LabError;
use crate::metrics::Metrics;
use crate::run::build::{Job, build};
use crate::run::shared::PLAUSIBLE_A3;
use crate::run::{Workers, run_all_in};
use crate::scenario::*;
use crate::text::format_value;
use serde::{Deserialize, Serialize};
use supertwist_sim::TwoLinkParams;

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
    let mut sweeps = vec![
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
    ];
    sweeps.extend(coupling_sweeps(base));
    sweeps
}

/// For a scenario of two flexible joints (decoupled, or already the coupled robot): the
/// same runs on the coupled robot, its coupling scale from 0 (the paper's model) to 1, and
/// its `a3` from 0 to near the largest that keeps `M(q)` positive definite.
fn coupling_sweeps(base: &Scenario) -> Vec<(Sweep, Vec<Scenario>)> {
    let robot_joints = base.joints.len() == 2
        && base.joints.iter().all(|j| {
            j.plant.kind == PlantKind::FlexibleJoint
                && j.plant.variant.unwrap_or_default() == VariantSpec::Corrected
                && j.plant.motor_coulomb.unwrap_or(0.0) == 0.0
                && j.controllers.len() == base.joints[0].controllers.len()
        });
    let plant = match &base.plant {
        None => SharedPlantSpec {
            kind: SharedPlantKind::TwoLinkFlexible,
            a3: Some(PLAUSIBLE_A3),
            coupling: Some(1.0),
            q2_ref_deg: None,
            a: None,
            b: None,
            motor_angle: None,
            motor_rate: None,
            link_angle: None,
            link_rate: None,
        },
        Some(p) if p.kind == SharedPlantKind::TwoLinkFlexible => p.clone(),
        Some(_) => return vec![],
    };
    let Some(largest) = largest_a3(base, &plant).filter(|_| robot_joints) else {
        return vec![];
    };
    let a3 = plant.a3.unwrap_or(PLAUSIBLE_A3);
    let on_robot = |a3: f64, coupling: f64| {
        let mut s = base.clone();
        s.plant = Some(SharedPlantSpec {
            a3: Some(a3),
            coupling: Some(coupling),
            ..plant.clone()
        });
        s
    };
    let couplings = [0.0, 0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|&c| {
            let label = match c {
                0.0 => "0 (paper's model)".to_string(),
                1.0 => "1 (the robot)".to_string(),
                c => format!("{c}"),
            };
            (label, on_robot(a3, c))
        })
        .collect();
    let a3s = [0.0, 0.25, 0.5, 0.75, 0.95]
        .iter()
        .map(|&share| {
            let label = format!("{} ({:.0} %)", format_value(share * largest), share * 100.0);
            (label, on_robot(share * largest, 1.0))
        })
        .collect();
    vec![
        sweep(
            base,
            ("coupling", "Coupling of the two links"),
            &format!(
                "The paper designs and simulates each joint alone; on the arm the joints move each other through \
                 the inertia matrix M(q) and the Coriolis and centrifugal terms. Their scale from 0 (the paper's \
                 decoupled model) to 1 (the robot), a3 = {} kg m².",
                format_value(a3)
            ),
            couplings,
        ),
        sweep(
            base,
            ("a3", "Coupling inertia a3 = m2 l1 d2 (kg m²)"),
            &format!(
                "The paper does not give its links' masses and lengths. a3 from 0 to 95 % of {} kg m², the \
                 largest for which M(q) stays positive definite with these link inertias, at full coupling.",
                format_value(largest)
            ),
            a3s,
        ),
    ]
}

/// The largest `a3` for the true link inertias of `base`'s two joints at `plant`'s reference
/// configuration and full coupling, if they are valid numbers.
fn largest_a3(base: &Scenario, plant: &SharedPlantSpec) -> Option<f64> {
    let inertia = |j: &JointSpec| -> Option<f64> {
        let jl = j.plant.link_inertia? * (1.0 + j.variation.link_inertia.unwrap_or(0.0));
        (jl.is_finite() && jl > 0.0).then_some(jl)
    };
    let params = TwoLinkParams {
        link_inertia: [inertia(&base.joints[0])?, inertia(&base.joints[1])?],
        q2_ref: plant.q2_ref_deg.unwrap_or(90.0).to_radians(),
        ..TwoLinkParams::paper(0.0, 1.0)
    };
    let largest = params.max_a3();
    largest.is_finite().then_some(largest)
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
