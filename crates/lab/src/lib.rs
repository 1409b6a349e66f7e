#![doc = include_str!("../README.md")]

pub mod build;
mod error;
pub mod metrics;
pub mod output;
pub mod runner;
pub mod scenario;
pub mod seeds;
pub mod table;

pub use build::{Draw, Job, build};
pub use error::LabError;
pub use metrics::Metrics;
pub use runner::{Diagnostics, Row, RunResult, run_all, run_job};
pub use scenario::Scenario;

/// A scenario that ships with supertwist.
#[derive(Clone, Copy, Debug)]
pub struct Builtin {
    /// Its name (`supertwist paper --scenario NAME`).
    pub name: &'static str,
    /// The TOML text, as in `scenarios/NAME.toml`.
    pub toml: &'static str,
}

/// The built-in scenarios (the files under `scenarios/`, compiled in).
pub const BUILTINS: [Builtin; 2] = [
    Builtin {
        name: "paper",
        toml: include_str!("../../../scenarios/paper.toml"),
    },
    Builtin {
        name: "nominal",
        toml: include_str!("../../../scenarios/nominal.toml"),
    },
];

/// Parses a scenario from TOML text; `origin` names the file in errors.
pub fn parse_scenario(text: &str, origin: &str) -> Result<Scenario, LabError> {
    toml::from_str(text).map_err(|e: toml::de::Error| {
        let at = e.span().map(|s| {
            let before = &text[..s.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
            format!(" (line {line}, column {col})")
        });
        LabError::Parse {
            origin: origin.to_string(),
            message: format!("{}{}", e.message().trim(), at.unwrap_or_default()),
        }
    })
}

/// A built-in scenario by name.
pub fn builtin(name: &str) -> Option<Scenario> {
    BUILTINS.iter().find(|b| b.name == name).map(|b| {
        parse_scenario(b.toml, &format!("scenarios/{name}.toml")).expect("built-in scenarios parse")
    })
}
