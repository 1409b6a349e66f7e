#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]

#[cfg(feature = "alloc")]
extern crate alloc;

mod controller;
mod error;
mod estimator;
mod lanes;
mod math;
mod model;
mod model_based;
mod rbf;
mod rbf_controller;
mod scalar;
mod switching;

pub use controller::{Controller, Input, Measured, Output, Sample, Step};
pub use error::ConfigError;
pub use estimator::{
    FilteredDifference, FilteredDifferenceState, Levant, LevantState, VelocityEstimator,
};
pub use lanes::{Float, Lanes, Real};
pub use math::{
    EXP_FLOOR, SIN_COS_NEAR, exp_neg, exp_neg_of, sign, sin_cos_carried, sin_cos_near, sin_cos_of,
};
pub use model::NominalModel;
pub use model_based::{ModelController, ModelState};
pub use rbf::{Network, Neurons, SILENT_ACTIVATION};
pub use rbf_controller::{AdaptiveLaws, RbfController, RbfLaw, RbfState};
pub use switching::{SmcGains, StaGains, Switching};
