//! The scenario file: every setting of an experiment, as a user writes it (TOML).
//!
//! Units are SI except keys ending in `_deg` (degrees) and `_hz` (hertz). Defaults are the
//! paper's where it gives one; see `docs/scenarios.md` for every key.

use serde::{Deserialize, Serialize};

/// A whole experiment.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in `metrics.json`.
    pub name: String,
    /// One line for listings.
    #[serde(default)]
    pub description: String,
    /// Length of the run (s).
    pub duration: f64,
    /// Controller sample time `Ts` (s).
    pub ts: f64,
    /// Seed of every random draw (random disturbances, random initial weights).
    #[serde(default)]
    pub seed: u64,
    /// How the plant is integrated between samples.
    #[serde(default)]
    pub integrator: IntegratorSpec,
    /// The reference every joint follows (unless a joint sets its own).
    pub reference: ReferenceSpec,
    /// The joints, each an independent plant with its own controllers.
    pub joints: Vec<JointSpec>,
}

/// `[integrator]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IntegratorSpec {
    /// `rk4`, `exact` or `dopri5`.
    #[serde(default)]
    pub kind: IntegratorKindSpec,
    /// Substeps per sample (rk4, exact).
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Relative tolerance (dopri5).
    #[serde(default = "default_rtol")]
    pub rtol: f64,
    /// Absolute tolerance (dopri5).
    #[serde(default = "default_atol")]
    pub atol: f64,
}

fn default_substeps() -> u32 {
    10
}
fn default_rtol() -> f64 {
    1e-9
}
fn default_atol() -> f64 {
    1e-12
}

impl Default for IntegratorSpec {
    fn default() -> Self {
        IntegratorSpec {
            kind: IntegratorKindSpec::Rk4,
            substeps: default_substeps(),
            rtol: default_rtol(),
            atol: default_atol(),
        }
    }
}

/// Integrator names.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum IntegratorKindSpec {
    /// Classical RK4.
    #[default]
    Rk4,
    /// Matrix exponential (linear plants).
    Exact,
    /// Adaptive Dormand–Prince 5(4).
    Dopri5,
}

/// `[reference]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// ±amplitude square wave.
    Square {
        /// Amplitude (degrees).
        amplitude_deg: f64,
        /// Frequency (Hz).
        frequency_hz: f64,
    },
    /// Constant.
    Step {
        /// Amplitude (degrees).
        amplitude_deg: f64,
    },
    /// Sine.
    Sine {
        /// Amplitude (degrees).
        amplitude_deg: f64,
        /// Frequency (Hz).
        frequency_hz: f64,
    },
}

/// `[[joints]]`: one plant and the controllers that each drive it in a run of their own.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Display name (default `joint N`).
    #[serde(default)]
    pub name: Option<String>,
    /// Nominal plant: what the controllers know.
    pub plant: PlantSpec,
    /// Relative deviation of the true plant from the nominal one.
    #[serde(default)]
    pub variation: VariationSpec,
    /// Torque disturbance on the motor.
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// What the controllers measure.
    #[serde(default)]
    pub sensor: SensorSpec,
    /// Symmetric torque limit (N·m); none if absent.
    #[serde(default)]
    pub torque_limit: Option<f64>,
    /// Whole samples of computation delay.
    #[serde(default)]
    pub delay_samples: u32,
    /// Overrides the scenario's reference for this joint.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
    /// The controllers; each runs the joint on its own.
    pub controllers: Vec<ControllerSpec>,
}

/// `[joints.plant]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum PlantSpec {
    /// The flexible joint of SPEC §1.
    FlexibleJoint {
        /// Which equations: `corrected` (default), `paper` (as printed, by joint number),
        /// `paper-eq5.1` or `paper-eq5.3`.
        #[serde(default)]
        variant: VariantSpec,
        /// `Jm` (kg·m²).
        motor_inertia: f64,
        /// `Bm` (N·m·s/rad).
        motor_damping: f64,
        /// `Jl` (kg·m²).
        link_inertia: f64,
        /// `Bl` (N·m·s/rad).
        link_damping: f64,
        /// `Ks` (N·m/rad).
        stiffness: f64,
        /// Coulomb friction torque on the motor (N·m), smoothed by `tanh(theta_dot/0.001)`.
        #[serde(default)]
        motor_coulomb: f64,
    },
    /// `m x_ddot + c x_dot + s x = u + L`.
    SecondOrder {
        /// `m`.
        mass: f64,
        /// `c`.
        #[serde(default)]
        damping: f64,
        /// `s`.
        #[serde(default)]
        stiffness: f64,
    },
}

/// Plant equations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
pub enum VariantSpec {
    /// SPEC §1's corrected model.
    #[default]
    #[serde(rename = "corrected")]
    Corrected,
    /// As printed: joint 1 from (5.1)/(5.2), joint 2 from (5.3)/(5.4).
    #[serde(rename = "paper")]
    Paper,
    /// (5.1)/(5.2) as printed, on any joint.
    #[serde(rename = "paper-eq5.1")]
    PaperEq51,
    /// (5.3)/(5.4) as printed, on any joint.
    #[serde(rename = "paper-eq5.3")]
    PaperEq53,
}

/// `[joints.variation]`: `p_true = p_nominal (1 + v)`; keys of the plant kind only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VariationSpec {
    /// Of `Jm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_inertia: Option<f64>,
    /// Of `Bm`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motor_damping: Option<f64>,
    /// Of `Jl`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_inertia: Option<f64>,
    /// Of `Bl`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_damping: Option<f64>,
    /// Of `Ks` or `s`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<f64>,
    /// Of `m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Of `c`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<f64>,
}

/// `[joints.disturbance]`, in N·m.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// None.
    #[default]
    None,
    /// `Σ a_i sin(2π f_i t + p_i)`.
    Multisine {
        /// `a_i` (N·m).
        amplitudes: Vec<f64>,
        /// `f_i` (Hz).
        frequencies_hz: Vec<f64>,
        /// `p_i` (rad); zeros if absent.
        #[serde(default)]
        phases: Vec<f64>,
    },
    /// Low-pass Gaussian, held per sample.
    Random {
        /// Standard deviation (N·m).
        std: f64,
        /// Corner (Hz).
        cutoff_hz: f64,
    },
}

/// `[joints.sensor]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SensorSpec {
    /// The true state.
    #[default]
    Ideal,
    /// Quantized angles and an estimated rate.
    Encoder {
        /// Counts per revolution.
        counts_per_rev: u32,
        /// The rate estimator.
        velocity: VelocitySpec,
    },
}

/// `[joints.sensor.velocity]`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum VelocitySpec {
    /// Low-pass of the backward difference.
    FilteredDifference {
        /// Corner (Hz).
        cutoff_hz: f64,
    },
    /// First-order Levant differentiator.
    Levant {
        /// Bound on the angle's second derivative (rad/s²).
        lipschitz: f64,
    },
}

/// `[[joints.controllers]]`.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ControllerSpec {
    /// Conventional super-twisting (paper 2.7).
    Sta {
        /// Display label (default `STA`).
        #[serde(default)]
        label: Option<String>,
        /// Sliding slope (1/s).
        #[serde(default = "default_k")]
        k: f64,
        /// Continuous gain.
        lambda1: f64,
        /// Integral gain.
        lambda2: f64,
        /// `nominal` compensates `f_n`; `none` is model-free.
        #[serde(default)]
        model: ModelSpec,
    },
    /// First-order SMC.
    Smc {
        /// Display label (default `SMC`).
        #[serde(default)]
        label: Option<String>,
        /// Sliding slope (1/s).
        #[serde(default = "default_k")]
        k: f64,
        /// Switching gain.
        #[serde(rename = "K")]
        gain: f64,
        /// `nominal` or `none`.
        #[serde(default)]
        model: ModelSpec,
    },
    /// The paper's RBF super-twisting (4.1).
    RbfSta {
        /// Display label (default `RBF-STA`).
        #[serde(default)]
        label: Option<String>,
        /// Sliding slope (1/s).
        #[serde(default = "default_k")]
        k: f64,
        /// Continuous gain.
        lambda1: f64,
        /// Integral gain.
        lambda2: f64,
        /// Network and adaptive laws.
        rbf: RbfSpec,
    },
    /// RBF first-order SMC.
    RbfSmc {
        /// Display label (default `RBF-SMC`).
        #[serde(default)]
        label: Option<String>,
        /// Sliding slope (1/s).
        #[serde(default = "default_k")]
        k: f64,
        /// Switching gain.
        #[serde(rename = "K")]
        gain: f64,
        /// Network and adaptive laws.
        rbf: RbfSpec,
    },
}

fn default_k() -> f64 {
    10.0
}

/// Whether a model-based law uses the nominal model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelSpec {
    /// Compensate `f_n`.
    #[default]
    Nominal,
    /// Model-free.
    None,
}

/// `[joints.controllers.rbf]`: the network and its adaptation.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RbfSpec {
    /// Number of neurons `J`.
    #[serde(default = "default_neurons")]
    pub neurons: usize,
    /// Centers evenly over `[-span, span]` on both inputs (ignored if `centers` is given).
    #[serde(default = "default_span")]
    pub center_span: f64,
    /// Explicit centers: `[[c_1j…], [c_2j…]]` for the inputs `e` and `e_dot`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centers: Option<[Vec<f64>; 2]>,
    /// One width for all neurons (ignored if `widths` is given).
    #[serde(default = "default_width")]
    pub width: f64,
    /// Explicit widths.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub widths: Option<Vec<f64>>,
    /// Initial weights: a list, or `{ random = scale }` for `scale * U(0,1)`.
    pub weights: WeightsSpec,
    /// Learning rate of the weights.
    pub eta_w: f64,
    /// Learning rate of the widths.
    pub eta_b: f64,
    /// Learning rate of the centers.
    pub eta_c: f64,
    /// Adapt the weights (4.13).
    #[serde(default = "yes")]
    pub adapt_weights: bool,
    /// Adapt the widths (4.14).
    #[serde(default = "yes")]
    pub adapt_widths: bool,
    /// Adapt the centers (4.15).
    #[serde(default = "yes")]
    pub adapt_centers: bool,
    /// Width projection floor.
    #[serde(default = "default_width_min")]
    pub width_min: f64,
    /// Weight leakage (1/s).
    #[serde(default)]
    pub sigma: f64,
    /// Clamp for every center, none if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_bound: Option<f64>,
}

fn default_neurons() -> usize {
    9
}
fn default_span() -> f64 {
    0.4
}
fn default_width() -> f64 {
    5.0
}
fn default_width_min() -> f64 {
    1e-3
}
fn yes() -> bool {
    true
}

/// Initial weights.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum WeightsSpec {
    /// One value per neuron.
    List(Vec<f64>),
    /// `scale * U(0,1)`, drawn per joint from the scenario's seed (every RBF controller of
    /// the joint gets the same draw).
    Random {
        /// The scale (the paper: 0.1).
        random: f64,
    },
}

impl ControllerSpec {
    /// `sta`, `smc`, `rbf-sta` or `rbf-smc`.
    pub fn kind(&self) -> &'static str {
        match self {
            ControllerSpec::Sta { .. } => "sta",
            ControllerSpec::Smc { .. } => "smc",
            ControllerSpec::RbfSta { .. } => "rbf-sta",
            ControllerSpec::RbfSmc { .. } => "rbf-smc",
        }
    }

    /// The label shown in tables and legends.
    pub fn label(&self) -> String {
        let (label, default) = match self {
            ControllerSpec::Sta { label, model, .. } => (
                label,
                if *model == ModelSpec::None {
                    "STA (model-free)"
                } else {
                    "STA"
                },
            ),
            ControllerSpec::Smc { label, model, .. } => (
                label,
                if *model == ModelSpec::None {
                    "SMC (model-free)"
                } else {
                    "SMC"
                },
            ),
            ControllerSpec::RbfSta { label, .. } => (label, "RBF-STA"),
            ControllerSpec::RbfSmc { label, .. } => (label, "RBF-SMC"),
        };
        label.clone().unwrap_or_else(|| default.to_string())
    }
}
