#![doc = include_str!("../README.md")]
//!
//! # Layout
//!
//! - [`scenario`]: what a scenario file says, parsed and checked, with `--set` overrides and the
//!   built-in scenarios.
//! - [`run`]: a scenario built into simulator runs ([`run::build`]), run and recorded, with
//!   [`metrics`] computed from the records.
//! - [`study`], [`tune`], [`compare`], [`sensitivity`], [`verify`]: the workflows built on runs.
//! - [`results`]: every file a result folder holds, written and read back, and the folder
//!   itself ([`results::folder`]: claiming, stamping, replacing atomically).
//! - [`workflow`]: each command's work as a function with typed options and results: what the
//!   binary, a user's program and the Python package call.
//! - [`parallel`]: the one way work is spread over threads.
//!
//! Nothing here draws or formats a document: that is `supertwist-report`, which depends on
//! this crate and never the reverse.

pub mod compare;
pub mod cosim;
mod error;
pub mod metrics;
pub mod parallel;
pub mod results;
pub mod rig;
pub mod run;
pub mod scenario;
pub mod seeds;
pub mod sensitivity;
pub mod study;
pub mod text;
pub mod tune;
pub mod verify;
pub mod workflow;

pub use error::LabError;
pub use metrics::Metrics;
pub use run::build::{Draw, Job, build};
pub use run::{Diagnostics, Row, RunResult, run_all, run_job};
pub use scenario::Scenario;
pub use scenario::builtin::{BUILTINS, Builtin, builtin};
pub use scenario::load::{PrecisionChoice, apply_overrides, parse_scenario};
pub use scenario::source::Source;
/// The simulator the lab runs (and, as `sim::core`, the controllers): what a program that
/// brings its own plant ([`sim::Dynamics`]) needs beside this crate.
pub use supertwist_sim as sim;
