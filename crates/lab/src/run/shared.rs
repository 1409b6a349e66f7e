//! A `[plant]` that every joint belongs to: the coupled two-link robot or a state-space
//! model, built from the scenario and checked key by key.

use super::ctx::Ctx;
use crate::error::LabError;
use crate::scenario::*;
use std::sync::Arc;
use supertwist_sim::core::Real;
use supertwist_sim::{
    Checked, Coupled, Dynamics, FlexibleJointParams, Integrator, JointOutputs, Plant, PlantVariant,
    SimError, Stages, StateSpace, TwoLink, TwoLinkParams,
};

/// A plant of several joints that a scenario can name.
#[derive(Clone, Debug, PartialEq)]
pub enum SharedPlant {
    /// `two-link-flexible`.
    TwoLink(TwoLink),
    /// `state-space`.
    StateSpace(StateSpace),
}

impl Dynamics for SharedPlant {
    fn states(&self) -> usize {
        match self {
            SharedPlant::TwoLink(p) => p.states(),
            SharedPlant::StateSpace(p) => p.states(),
        }
    }

    fn joints(&self) -> usize {
        match self {
            SharedPlant::TwoLink(p) => p.joints(),
            SharedPlant::StateSpace(p) => p.joints(),
        }
    }

    #[inline(always)]
    fn deriv<T: Real>(&self, x: &[T], tau: &[T], dx: &mut [T]) {
        match self {
            SharedPlant::TwoLink(p) => Dynamics::deriv(p, x, tau, dx),
            SharedPlant::StateSpace(p) => p.deriv(x, tau, dx),
        }
    }

    #[inline(always)]
    fn stages<T: Real>(&self) -> impl Stages<T> {
        match self {
            SharedPlant::TwoLink(p) => SharedStages::TwoLink(p.stages()),
            SharedPlant::StateSpace(p) => SharedStages::StateSpace(p.stages()),
        }
    }

    #[inline(always)]
    fn joint_state<T: Copy>(&self, x: &[T], joint: usize) -> [T; 4] {
        match self {
            SharedPlant::TwoLink(p) => p.joint_state(x, joint),
            SharedPlant::StateSpace(p) => p.joint_state(x, joint),
        }
    }

    fn linear(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        match self {
            SharedPlant::TwoLink(p) => p.linear(),
            SharedPlant::StateSpace(p) => p.linear(),
        }
    }
}

/// [`SharedPlant`]'s [`Dynamics::stages`]: its plant's.
enum SharedStages<A, B> {
    TwoLink(A),
    StateSpace(B),
}

impl<T, A: Stages<T>, B: Stages<T>> Stages<T> for SharedStages<A, B> {
    #[inline(always)]
    fn deriv(&mut self, x: &[T], tau: &[T], dx: &mut [T]) {
        match self {
            SharedStages::TwoLink(s) => s.deriv(x, tau, dx),
            SharedStages::StateSpace(s) => s.deriv(x, tau, dx),
        }
    }
}

/// A job's place in a coupled run: the run, shared by the jobs of its joints, and the index
/// of the job's joint in it.
#[derive(Clone, Debug)]
pub struct Shared {
    run: Arc<Coupled<SharedPlant>>,
    joint: usize,
}

impl Shared {
    /// The coupled run.
    pub fn run(&self) -> &Coupled<SharedPlant> {
        &self.run
    }

    /// The index of this job's joint in it.
    pub fn joint(&self) -> usize {
        self.joint
    }

    /// Whether `other` is a joint of the same run.
    pub fn same_run(&self, other: &Shared) -> bool {
        Arc::ptr_eq(&self.run, &other.run)
    }
}

/// The value of `[plant].a3` with which the built-in coupled scenarios run (kg·m²): link 2 a
/// uniform bar of 0.5 kg and 0.25 m (then `a2 = m2 l2² / 3 = 0.0104`, Table 1's 0.0107) on a
/// link 1 of 0.3 m, `a3 = m2 l1 l2 / 2`. The paper does not give its robot's masses and
/// lengths; this is an assumption, and a key.
pub const PLAUSIBLE_A3: f64 = 0.5 * 0.3 * 0.25 / 2.0;

/// The coupled runs of every joint's runs (`per_joint[j]` those of joint `j`, controller by
/// controller) on the plant of `spec`: the `i`-th controller of every joint run together.
/// `shares[j][i]` is the place of joint `j`'s `i`-th run.
pub(super) fn couple(
    ctx: &Ctx,
    spec: &SharedPlantSpec,
    integrator: Integrator,
    per_joint: &[Vec<&Checked>],
) -> Result<Vec<Vec<Shared>>, LabError> {
    let truths: Vec<Plant> = per_joint
        .iter()
        .map(|runs| runs.first().map(|r| r.setup().plant))
        .collect::<Option<_>>()
        .ok_or_else(|| ctx.invalid("joints", "every joint needs a controller"))?;
    let plant = shared_plant(ctx, spec, &truths)?;
    let n = per_joint[0].len();
    for (ji, runs) in per_joint.iter().enumerate() {
        if runs.len() != n {
            return Err(ctx.invalid(
                format!("joints[{ji}].controllers"),
                format!(
                    "a [plant] of kind '{}' runs the i-th controller of every joint together: \
                     joint 1 has {n} controllers, this joint {}",
                    kind_name(spec.kind),
                    runs.len()
                ),
            ));
        }
    }
    let mut shares: Vec<Vec<Shared>> = per_joint.iter().map(|_| Vec::new()).collect();
    for i in 0..n {
        let runs = per_joint.iter().map(|runs| runs[i].clone()).collect();
        let run =
            Coupled::new(plant.clone(), integrator, runs).map_err(|e| match e.parameter() {
                "integrator" => ctx.invalid(
                    "integrator.kind",
                    format!(
                        "'exact' needs a linear plant, and a [plant] of kind '{}' is not: use rk4 \
                     or dopri5",
                        kind_name(spec.kind)
                    ),
                ),
                _ => ctx.sim("plant.", e),
            })?;
        let run = Arc::new(run);
        for (ji, share) in shares.iter_mut().enumerate() {
            share.push(Shared {
                run: run.clone(),
                joint: ji,
            });
        }
    }
    Ok(shares)
}

fn kind_name(kind: SharedPlantKind) -> &'static str {
    match kind {
        SharedPlantKind::TwoLinkFlexible => "two-link-flexible",
        SharedPlantKind::StateSpace => "state-space",
    }
}

/// The plant of `[plant]`, `truths` being each joint's own true plant (its table and
/// variation).
fn shared_plant(
    ctx: &Ctx,
    spec: &SharedPlantSpec,
    truths: &[Plant],
) -> Result<SharedPlant, LabError> {
    let kind = kind_name(spec.kind);
    match spec.kind {
        SharedPlantKind::TwoLinkFlexible => {
            ctx.unused(
                "plant",
                &[
                    ("A", spec.a.is_some()),
                    ("B", spec.b.is_some()),
                    ("motor_angle", spec.motor_angle.is_some()),
                    ("motor_rate", spec.motor_rate.is_some()),
                    ("link_angle", spec.link_angle.is_some()),
                    ("link_rate", spec.link_rate.is_some()),
                ],
                kind,
                "kind, a3, coupling, q2_ref_deg",
            )?;
            two_link(ctx, spec, truths).map(SharedPlant::TwoLink)
        }
        SharedPlantKind::StateSpace => {
            ctx.unused(
                "plant",
                &[
                    ("a3", spec.a3.is_some()),
                    ("coupling", spec.coupling.is_some()),
                    ("q2_ref_deg", spec.q2_ref_deg.is_some()),
                ],
                kind,
                "kind, A, B, motor_angle, motor_rate, link_angle, link_rate",
            )?;
            state_space(ctx, spec, truths.len()).map(SharedPlant::StateSpace)
        }
    }
}

/// The coupled robot of the two joints' true parameters and `[plant]`'s `a3`, coupling and
/// reference configuration.
fn two_link(ctx: &Ctx, spec: &SharedPlantSpec, truths: &[Plant]) -> Result<TwoLink, LabError> {
    if truths.len() != 2 {
        return Err(ctx.invalid(
            "joints",
            format!(
                "a [plant] of kind 'two-link-flexible' has 2 joints; the scenario has {}",
                truths.len()
            ),
        ));
    }
    let mut joints = [FlexibleJointParams::PAPER_JOINT1; 2];
    for (ji, truth) in truths.iter().enumerate() {
        let p = format!("joints[{ji}].plant");
        let Some((params, variant)) = truth.flexible_joint_params() else {
            return Err(ctx.invalid(
                format!("{p}.kind"),
                "must be 'flexible-joint' on a [plant] of kind 'two-link-flexible'",
            ));
        };
        if variant != PlantVariant::Corrected {
            return Err(ctx.invalid(
                format!("{p}.variant"),
                "must be 'corrected' on a [plant] of kind 'two-link-flexible' (the printed \
                 forms are not a robot's physics)",
            ));
        }
        if truth.linear().is_none() {
            return Err(ctx.invalid(
                format!("{p}.motor_coulomb"),
                "is not modelled on a [plant] of kind 'two-link-flexible': leave it out or 0",
            ));
        }
        joints[ji] = params;
    }
    let a3 = ctx.required("plant", "a3", spec.a3, "two-link-flexible")?;
    let q2_ref = spec.q2_ref_deg.unwrap_or(90.0);
    ctx.number("plant.q2_ref_deg", q2_ref, true, "a finite angle (degrees)")?;
    let params = TwoLinkParams {
        q2_ref: q2_ref.to_radians(),
        ..TwoLinkParams::of_joints(joints, a3, spec.coupling.unwrap_or(1.0))
    };
    TwoLink::new(params).map_err(|e: SimError| ctx.sim("plant.", e))
}

/// `x' = A x + B τ` of `[plant]` for `joints` joints, each sensor's state checked.
fn state_space(ctx: &Ctx, spec: &SharedPlantSpec, joints: usize) -> Result<StateSpace, LabError> {
    let kind = "state-space";
    let a = ctx.required("plant", "A", spec.a.as_ref(), kind)?;
    let b = ctx.required("plant", "B", spec.b.as_ref(), kind)?;
    let n = a.len();
    let states = |key: &str, list: Option<&Vec<usize>>| -> Result<Option<Vec<usize>>, LabError> {
        let Some(list) = list else { return Ok(None) };
        if list.len() != joints {
            return Err(ctx.invalid(
                format!("plant.{key}"),
                format!(
                    "needs one state index per joint ({joints}), got {}",
                    list.len()
                ),
            ));
        }
        for (j, &s) in list.iter().enumerate() {
            if s >= n {
                return Err(ctx.invalid(
                    format!("plant.{key}[{j}]"),
                    format!(
                        "must be a state of A: 0 to {}, got {s}",
                        n.saturating_sub(1)
                    ),
                ));
            }
        }
        Ok(Some(list.clone()))
    };
    let angle = states("motor_angle", spec.motor_angle.as_ref())?;
    let angle = ctx.required("plant", "motor_angle", angle, kind)?;
    let rate = states("motor_rate", spec.motor_rate.as_ref())?;
    let rate = ctx.required("plant", "motor_rate", rate, kind)?;
    let link_angle = states("link_angle", spec.link_angle.as_ref())?.unwrap_or(angle.clone());
    let link_rate = states("link_rate", spec.link_rate.as_ref())?.unwrap_or(rate.clone());
    let outputs = (0..joints)
        .map(|j| JointOutputs {
            motor_angle: angle[j],
            motor_rate: rate[j],
            link_angle: link_angle[j],
            link_rate: link_rate[j],
        })
        .collect();
    StateSpace::new(a, b, outputs).map_err(|e| ctx.sim("plant.", e))
}
