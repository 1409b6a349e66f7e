//! From a parsed scenario to the simulator's typed objects, validating every value and naming
//! its key path.

use crate::error::LabError;
use crate::scenario::*;
use crate::seeds::{Purpose, stream};
use rand::RngExt;
use supertwist_core::{
    AdaptiveLaws, ConfigError, ModelController, Network, NominalModel, RbfController, Switching,
};
use supertwist_sim::{
    Disturbance, FlexibleJointParams, Integrator, Law, Plant, PlantVariant, Reference,
    SecondOrderParams, Sensor, Setup, SimError, Tone, Variation, VelocityModel,
};

/// The most samples one run may have.
pub const MAX_SAMPLES: usize = 100_000_000;

/// One closed-loop run: a controller on a joint.
#[derive(Clone, Debug)]
pub struct Job {
    /// Joint number (1-based).
    pub joint: usize,
    /// The joint's display name.
    pub joint_name: String,
    /// `sta`, `smc`, `rbf-sta` or `rbf-smc`.
    pub controller: &'static str,
    /// Display label.
    pub label: String,
    /// Plant, sensor, reference, …
    pub setup: Setup,
    /// The controller.
    pub law: Law,
}

/// What a study may change in a joint before it is built (SPEC §6 Monte Carlo): the drawn
/// variation and initial weights; `None` keeps the scenario's.
#[derive(Clone, Debug, Default)]
pub struct Draw {
    /// Replaces the joint's variation.
    pub variation: Option<Variation>,
}

struct Ctx<'a> {
    origin: &'a str,
}

impl Ctx<'_> {
    fn invalid(&self, path: impl Into<String>, message: impl Into<String>) -> LabError {
        LabError::Invalid {
            origin: self.origin.to_string(),
            path: path.into(),
            message: message.into(),
        }
    }

    /// A simulator error under the key-path prefix `prefix`.
    fn sim(&self, prefix: &str, e: SimError) -> LabError {
        match e {
            SimError::Invalid { parameter, allowed } => {
                self.invalid(format!("{prefix}{parameter}"), allowed)
            }
            SimError::Core(c) => self.core(prefix, c),
        }
    }

    /// A core builder error under `prefix`, mapping the parameter to its key.
    fn core(&self, prefix: &str, e: ConfigError) -> LabError {
        let key = match e.parameter() {
            "Ts" => return self.invalid("ts", e.to_string()),
            p @ ("eta_w" | "eta_b" | "eta_c" | "width_min" | "sigma" | "center_bound"
            | "widths" | "weights" | "centers" | "neurons" | "center span") => {
                format!("rbf.{}", p.replace(' ', "_"))
            }
            "widths - width_min" => {
                return self.invalid(
                    format!("{prefix}rbf.widths"),
                    "every initial width must be at least width_min",
                );
            }
            p => p.to_string(),
        };
        self.invalid(format!("{prefix}{key}"), e.to_string())
    }
}

fn check(ctx: &Ctx, path: &str, x: f64, ok: bool, allowed: &str) -> Result<f64, LabError> {
    if x.is_finite() && ok {
        Ok(x)
    } else {
        Err(ctx.invalid(path, format!("must be {allowed}, got {x}")))
    }
}

fn reference(ctx: &Ctx, path: &str, r: &ReferenceSpec) -> Result<Reference, LabError> {
    let amp = |a: f64| {
        check(
            ctx,
            &format!("{path}.amplitude_deg"),
            a,
            true,
            "a finite number",
        )
    };
    let freq = |f: f64| check(ctx, &format!("{path}.frequency_hz"), f, f > 0.0, "> 0");
    Ok(match *r {
        ReferenceSpec::Square {
            amplitude_deg,
            frequency_hz,
        } => Reference::Square {
            amplitude: amp(amplitude_deg)?.to_radians(),
            frequency: freq(frequency_hz)?,
        },
        ReferenceSpec::Step { amplitude_deg } => Reference::Step {
            amplitude: amp(amplitude_deg)?.to_radians(),
        },
        ReferenceSpec::Sine {
            amplitude_deg,
            frequency_hz,
        } => Reference::Sine {
            amplitude: amp(amplitude_deg)?.to_radians(),
            frequency: freq(frequency_hz)?,
        },
    })
}

/// The nominal plant (what controllers know), the true plant, and the controllers' model.
fn plant(
    ctx: &Ctx,
    p: &str,
    joint: usize,
    spec: &JointSpec,
    draw: &Draw,
) -> Result<(Plant, NominalModel), LabError> {
    let v = &spec.variation;
    let rel = |name: &str, x: Option<f64>| -> Result<f64, LabError> {
        let x = x.unwrap_or(0.0);
        check(
            ctx,
            &format!("{p}.variation.{name}"),
            x,
            x > -1.0,
            "a finite number > -1",
        )
    };
    match spec.plant {
        PlantSpec::FlexibleJoint {
            variant,
            motor_inertia,
            motor_damping,
            link_inertia,
            link_damping,
            stiffness,
            motor_coulomb,
        } => {
            for (name, x) in [("mass", v.mass), ("damping", v.damping)] {
                if x.is_some() {
                    return Err(ctx.invalid(
                        format!("{p}.variation.{name}"),
                        "not a parameter of a flexible-joint plant (allowed: motor_inertia, \
                         motor_damping, link_inertia, link_damping, stiffness)",
                    ));
                }
            }
            let nominal = FlexibleJointParams {
                motor_inertia,
                motor_damping,
                link_inertia,
                link_damping,
                stiffness,
            };
            let variation = match draw.variation {
                Some(v) => v,
                None => Variation {
                    motor_inertia: rel("motor_inertia", v.motor_inertia)?,
                    motor_damping: rel("motor_damping", v.motor_damping)?,
                    link_inertia: rel("link_inertia", v.link_inertia)?,
                    link_damping: rel("link_damping", v.link_damping)?,
                    stiffness: rel("stiffness", v.stiffness)?,
                },
            };
            let variant = match variant {
                VariantSpec::Corrected => PlantVariant::Corrected,
                VariantSpec::PaperEq51 => PlantVariant::PaperEq51,
                VariantSpec::PaperEq53 => PlantVariant::PaperEq53,
                VariantSpec::Paper => match joint {
                    1 => PlantVariant::PaperEq51,
                    2 => PlantVariant::PaperEq53,
                    _ => {
                        return Err(ctx.invalid(
                            format!("{p}.plant.variant"),
                            "'paper' exists for joints 1 and 2 only (the paper prints one form \
                             each); use 'paper-eq5.1' or 'paper-eq5.3' for other joints",
                        ));
                    }
                },
            };
            let model = nominal
                .nominal_model()
                .map_err(|e| ctx.sim(&format!("{p}.plant."), e))?;
            let truth = Plant::flexible_joint(nominal, variant, motor_coulomb)
                .and_then(|_| {
                    Plant::flexible_joint(nominal.varied(&variation), variant, motor_coulomb)
                })
                .map_err(|e| ctx.sim(&format!("{p}.plant."), e))?;
            Ok((truth, model))
        }
        PlantSpec::SecondOrder {
            mass,
            damping,
            stiffness,
        } => {
            for (name, x) in [
                ("motor_inertia", v.motor_inertia),
                ("motor_damping", v.motor_damping),
                ("link_inertia", v.link_inertia),
                ("link_damping", v.link_damping),
            ] {
                if x.is_some() {
                    return Err(ctx.invalid(
                        format!("{p}.variation.{name}"),
                        "not a parameter of a second-order plant (allowed: mass, damping, \
                         stiffness)",
                    ));
                }
            }
            let nominal = SecondOrderParams {
                mass,
                damping,
                stiffness,
            };
            let model = nominal
                .nominal_model()
                .map_err(|e| ctx.sim(&format!("{p}.plant."), e))?;
            let truth = SecondOrderParams {
                mass: mass * (1.0 + rel("mass", v.mass)?),
                damping: damping * (1.0 + rel("damping", v.damping)?),
                stiffness: stiffness * (1.0 + rel("stiffness", v.stiffness)?),
            };
            let truth =
                Plant::second_order(truth).map_err(|e| ctx.sim(&format!("{p}.plant."), e))?;
            Ok((truth, model))
        }
    }
}

fn disturbance(
    ctx: &Ctx,
    p: &str,
    d: &DisturbanceSpec,
    seed: u64,
) -> Result<Disturbance, LabError> {
    Ok(match d {
        DisturbanceSpec::None => Disturbance::None,
        DisturbanceSpec::Multisine {
            amplitudes,
            frequencies_hz,
            phases,
        } => {
            let n = amplitudes.len();
            if frequencies_hz.len() != n {
                return Err(ctx.invalid(
                    format!("{p}.disturbance.frequencies_hz"),
                    format!(
                        "needs one entry per amplitude ({n}), got {}",
                        frequencies_hz.len()
                    ),
                ));
            }
            if !phases.is_empty() && phases.len() != n {
                return Err(ctx.invalid(
                    format!("{p}.disturbance.phases"),
                    format!(
                        "needs one entry per amplitude ({n}) or none, got {}",
                        phases.len()
                    ),
                ));
            }
            Disturbance::Multisine(
                (0..n)
                    .map(|i| Tone {
                        amplitude: amplitudes[i],
                        frequency: frequencies_hz[i],
                        phase: phases.get(i).copied().unwrap_or(0.0),
                    })
                    .collect(),
            )
        }
        DisturbanceSpec::Random { std, cutoff_hz } => Disturbance::Random {
            std: *std,
            cutoff_hz: *cutoff_hz,
            seed,
        },
    })
}

fn sensor(s: &SensorSpec) -> Sensor {
    match *s {
        SensorSpec::Ideal => Sensor::Ideal,
        SensorSpec::Encoder {
            counts_per_rev,
            velocity,
        } => Sensor::Encoder {
            counts_per_rev,
            velocity: match velocity {
                VelocitySpec::FilteredDifference { cutoff_hz } => {
                    VelocityModel::FilteredDifference { cutoff_hz }
                }
                VelocitySpec::Levant { lipschitz } => VelocityModel::Levant { lipschitz },
            },
        },
    }
}

fn network(
    ctx: &Ctx,
    p: &str,
    rbf: &RbfSpec,
    random: &[f64],
) -> Result<Network<Vec<f64>>, LabError> {
    let n = rbf.neurons;
    if n == 0 || n > 4096 {
        return Err(ctx.invalid(
            format!("{p}rbf.neurons"),
            format!("must be 1 to 4096, got {n}"),
        ));
    }
    let weights = match &rbf.weights {
        WeightsSpec::List(w) => {
            if w.len() != n {
                return Err(ctx.invalid(
                    format!("{p}rbf.weights"),
                    format!("needs one value per neuron ({n}), got {}", w.len()),
                ));
            }
            w.clone()
        }
        WeightsSpec::Random { random: scale } => {
            check(
                ctx,
                &format!("{p}rbf.weights.random"),
                *scale,
                true,
                "a finite number",
            )?;
            random[..n].iter().map(|u| scale * u).collect()
        }
    };
    if rbf.widths.is_none() {
        let w = rbf.width;
        check(
            ctx,
            &format!("{p}rbf.width"),
            w,
            w > 0.0,
            "a finite number > 0",
        )?;
    }
    if rbf.centers.is_none() {
        let s = rbf.center_span;
        check(
            ctx,
            &format!("{p}rbf.center_span"),
            s,
            s >= 0.0,
            "a finite number >= 0",
        )?;
    }
    let grid = Network::try_grid(
        weights.clone(),
        rbf.width.max(f64::MIN_POSITIVE),
        rbf.center_span,
    )
    .map_err(|e| ctx.core(p, e))?;
    let widths = match &rbf.widths {
        Some(w) if w.len() != n => {
            return Err(ctx.invalid(
                format!("{p}rbf.widths"),
                format!("needs one value per neuron ({n}), got {}", w.len()),
            ));
        }
        Some(w) => w.clone(),
        None => grid.widths,
    };
    let centers = match &rbf.centers {
        Some(c) => {
            for (i, c) in c.iter().enumerate() {
                if c.len() != n {
                    return Err(ctx.invalid(
                        format!("{p}rbf.centers[{i}]"),
                        format!("needs one value per neuron ({n}), got {}", c.len()),
                    ));
                }
            }
            c.clone()
        }
        None => grid.centers,
    };
    Network::try_new(weights, widths, centers).map_err(|e| ctx.core(p, e))
}

fn law(
    ctx: &Ctx,
    p: &str,
    c: &ControllerSpec,
    model: NominalModel,
    ts: f64,
    random: &[f64],
) -> Result<Law, LabError> {
    let core = |e: ConfigError| ctx.core(p, e);
    Ok(match c {
        ControllerSpec::Sta {
            k,
            lambda1,
            lambda2,
            model: m,
            ..
        } => {
            let sw = Switching::super_twisting(*lambda1, *lambda2).map_err(core)?;
            model_law(*k, sw, model, *m, ts).map_err(core)?
        }
        ControllerSpec::Smc {
            k, gain, model: m, ..
        } => {
            let sw = Switching::first_order(*gain).map_err(core)?;
            model_law(*k, sw, model, *m, ts).map_err(core)?
        }
        ControllerSpec::RbfSta {
            k,
            lambda1,
            lambda2,
            rbf,
            ..
        } => {
            let sw = Switching::super_twisting(*lambda1, *lambda2).map_err(core)?;
            rbf_law(ctx, p, *k, sw, model, rbf, ts, random)?
        }
        ControllerSpec::RbfSmc { k, gain, rbf, .. } => {
            let sw = Switching::first_order(*gain).map_err(core)?;
            rbf_law(ctx, p, *k, sw, model, rbf, ts, random)?
        }
    })
}

fn model_law(
    k: f64,
    sw: Switching,
    model: NominalModel,
    use_model: ModelSpec,
    ts: f64,
) -> Result<Law, ConfigError> {
    let c = ModelController::try_new(k, sw, model, ts)?;
    Ok(Law::Model(match use_model {
        ModelSpec::Nominal => c,
        ModelSpec::None => c.model_free(),
    }))
}

fn rbf_law(
    ctx: &Ctx,
    p: &str,
    k: f64,
    sw: Switching,
    model: NominalModel,
    rbf: &RbfSpec,
    ts: f64,
    random: &[f64],
) -> Result<Law, LabError> {
    let net = network(ctx, p, rbf, random)?;
    let laws = AdaptiveLaws {
        eta_w: rbf.adapt_weights.then_some(rbf.eta_w),
        eta_b: rbf.adapt_widths.then_some(rbf.eta_b),
        eta_c: rbf.adapt_centers.then_some(rbf.eta_c),
        width_min: rbf.width_min,
        sigma: rbf.sigma,
        center_bound: rbf.center_bound,
    };
    // Learning rates are checked even when their law is off: a typo should not hide.
    for (name, eta) in [
        ("eta_w", rbf.eta_w),
        ("eta_b", rbf.eta_b),
        ("eta_c", rbf.eta_c),
    ] {
        check(
            ctx,
            &format!("{p}rbf.{name}"),
            eta,
            eta > 0.0,
            "a finite number > 0",
        )?;
    }
    let c = RbfController::try_new(k, sw, model, laws, net, ts).map_err(|e| ctx.core(p, e))?;
    Ok(Law::Rbf(c))
}

/// Builds every run of `scenario` for study run `run` (0 for a plain scenario). `origin`
/// names the file in errors; `draw` replaces what a study draws per joint.
pub fn build(
    scenario: &Scenario,
    origin: &str,
    run: u64,
    draws: &[Draw],
) -> Result<Vec<Job>, LabError> {
    let ctx = Ctx { origin };
    let ts = check(
        &ctx,
        "ts",
        scenario.ts,
        scenario.ts > 0.0,
        "a finite number > 0 (s)",
    )?;
    let duration = check(
        &ctx,
        "duration",
        scenario.duration,
        scenario.duration > 0.0,
        "a finite number > 0 (s)",
    )?;
    let samples = (duration / ts).round();
    if samples < 1.0 || samples > MAX_SAMPLES as f64 {
        return Err(ctx.invalid(
            "duration",
            format!(
                "duration / ts must round to 1 .. {MAX_SAMPLES} samples, got {samples} \
                 (duration {duration} s, ts {ts} s)"
            ),
        ));
    }
    let samples = samples as usize;
    let integ = &scenario.integrator;
    let integrator = match integ.kind {
        IntegratorKindSpec::Rk4 => Integrator::rk4(integ.substeps),
        IntegratorKindSpec::Exact => Integrator::exact(integ.substeps),
        IntegratorKindSpec::Dopri5 => Integrator::dopri5(integ.rtol, integ.atol),
    };
    if scenario.joints.is_empty() {
        return Err(ctx.invalid("joints", "needs at least one [[joints]] entry"));
    }
    let default_reference = reference(&ctx, "reference", &scenario.reference)?;
    let mut jobs = Vec::new();
    for (ji, spec) in scenario.joints.iter().enumerate() {
        let p = format!("joints[{ji}]");
        let joint = ji + 1;
        let draw = draws.get(ji).cloned().unwrap_or_default();
        let (truth, model) = plant(&ctx, &p, joint, spec, &draw)?;
        let reference = match &spec.reference {
            Some(r) => reference(&ctx, &format!("{p}.reference"), r)?,
            None => default_reference,
        };
        let dist = disturbance(
            &ctx,
            &p,
            &spec.disturbance,
            stream(scenario.seed, run, ji, Purpose::Disturbance).random::<u64>(),
        )?;
        if let Some(limit) = spec.torque_limit {
            check(
                &ctx,
                &format!("{p}.torque_limit"),
                limit,
                limit > 0.0,
                "a finite number > 0 (N m)",
            )?;
        }
        let setup = Setup {
            ts,
            samples,
            plant: truth,
            integrator,
            reference,
            disturbance: dist,
            sensor: sensor(&spec.sensor),
            torque_limit: spec.torque_limit,
            delay_samples: spec.delay_samples as usize,
        };
        setup.validate().map_err(|e| {
            let prefix = match e.parameter() {
                "substeps" | "rtol" | "atol" => "integrator.".to_string(),
                "integrator" => String::new(),
                "counts_per_rev" => format!("{p}.sensor."),
                "cutoff_hz"
                    if matches!(spec.sensor, SensorSpec::Encoder { .. })
                        && !matches!(spec.disturbance, DisturbanceSpec::Random { .. }) =>
                {
                    format!("{p}.sensor.velocity.")
                }
                "lipschitz" => format!("{p}.sensor.velocity."),
                "amplitude" | "frequency_hz" | "phase" | "std" | "cutoff_hz" => {
                    format!("{p}.disturbance.")
                }
                _ => format!("{p}."),
            };
            ctx.sim(&prefix, e)
        })?;
        let most = spec
            .controllers
            .iter()
            .filter_map(|c| match c {
                ControllerSpec::RbfSta { rbf, .. } | ControllerSpec::RbfSmc { rbf, .. } => {
                    Some(rbf.neurons.min(4096))
                }
                _ => None,
            })
            .max()
            .unwrap_or(0);
        let mut rng = stream(scenario.seed, run, ji, Purpose::Weights);
        let random: Vec<f64> = (0..most).map(|_| rng.random::<f64>()).collect();
        if spec.controllers.is_empty() {
            return Err(ctx.invalid(format!("{p}.controllers"), "needs at least one controller"));
        }
        for (ci, c) in spec.controllers.iter().enumerate() {
            let cp = format!("{p}.controllers[{ci}].");
            let law = law(&ctx, &cp, c, model, ts, &random)?;
            jobs.push(Job {
                joint,
                joint_name: spec
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("joint {joint}")),
                controller: c.kind(),
                label: c.label(),
                setup: setup.clone(),
                law,
            });
        }
    }
    Ok(jobs)
}
