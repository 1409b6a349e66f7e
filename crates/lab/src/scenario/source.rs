//! A scenario as a user names it: a file, or a built-in scenario by name when no such file
//! exists, with `--set` overrides applied; read and checked once.

use super::Scenario;
use super::builtin::BUILTINS;
use super::load::{PrecisionChoice, apply_overrides, apply_precision, parse_scenario};
use crate::LabError;
use std::path::Path;

/// A scenario read, overridden and parsed: what every workflow starts from.
#[derive(Clone, Debug)]
pub struct Source {
    /// The TOML text, overrides applied.
    pub text: String,
    /// How errors name it (`scenarios/paper.toml` for a built-in): also what relative paths
    /// inside it are resolved against.
    pub origin: String,
    /// The same, saying so after `--set` (line numbers are those of the rewritten file).
    pub shown: String,
    /// What made a result, for its folder's stamp: the file's absolute path, or
    /// `builtin:NAME`.
    pub key: String,
    /// The overrides: each `--set`, then `--precision NAME` where one was given (what a
    /// result's stamp and default folder tell apart).
    pub sets: Vec<String>,
    /// The scenario.
    pub spec: Scenario,
}

impl Source {
    /// The built-in scenario `name` (refused with the list of names if there is none).
    pub fn builtin(name: &str, sets: &[String]) -> Result<Self, LabError> {
        let Some(b) = BUILTINS.iter().find(|b| b.name == name) else {
            let names: Vec<_> = BUILTINS.iter().map(|b| b.name).collect();
            return Err(LabError::Invalid {
                origin: "--scenario".into(),
                path: name.to_string(),
                message: format!("no such built-in scenario (allowed: {})", names.join(", ")),
            });
        };
        Self::from_text(
            b.toml.to_string(),
            format!("scenarios/{}.toml", b.name),
            format!("builtin:{}", b.name),
            sets,
        )
    }

    /// The scenario file `file`, or the built-in scenario of that name where no such file
    /// exists.
    pub fn open(file: &Path, sets: &[String]) -> Result<Self, LabError> {
        let name = file.to_string_lossy();
        if !file.exists() && BUILTINS.iter().any(|b| b.name == name) {
            return Self::builtin(&name, sets);
        }
        let origin = file.display().to_string();
        let text = read_scenario(file)?;
        let key = std::fs::canonicalize(file).map_or(origin.clone(), |p| p.display().to_string());
        Self::from_text(text, origin, key, sets)
    }

    /// The same scenario with every controller in `choice`'s precision (`--precision`):
    /// the text rewritten, so that the `scenario.toml` a result keeps says what ran.
    pub fn with_precision(self, choice: Option<PrecisionChoice>) -> Result<Self, LabError> {
        let Some(choice) = choice else {
            return Ok(self);
        };
        let shown = format!("{} (with --precision {})", self.shown, choice.name());
        let text = apply_precision(&self.text, &self.shown, choice)?;
        let spec = parse_scenario(&text, &shown)?;
        let mut sets = self.sets;
        sets.push(format!("--precision {}", choice.name()));
        Ok(Source {
            text,
            shown,
            sets,
            spec,
            ..self
        })
    }

    /// A scenario from its TOML `text`, named `origin` in errors and `key` in stamps.
    pub fn from_text(
        text: String,
        origin: String,
        key: String,
        sets: &[String],
    ) -> Result<Self, LabError> {
        let shown = if sets.is_empty() {
            origin.clone()
        } else {
            format!("{origin} (with --set)")
        };
        let text = apply_overrides(&text, &shown, sets)?;
        let spec = parse_scenario(&text, &shown)?;
        Ok(Source {
            text,
            origin,
            shown,
            key,
            sets: sets.to_vec(),
            spec,
        })
    }
}

/// Reads a scenario file: a regular file of valid UTF-8 (a FIFO or a device would block or
/// never end), with the position of the first invalid byte.
fn read_scenario(file: &Path) -> Result<String, LabError> {
    let bad = |message: String| LabError::Parse {
        origin: file.display().to_string(),
        message,
    };
    let meta =
        std::fs::metadata(file).map_err(|e| bad(format!("cannot read the scenario: {e}")))?;
    if !meta.is_file() {
        return Err(bad(
            "is not a regular file: a scenario is a TOML file (a folder, FIFO or device is not read)"
                .into(),
        ));
    }
    if meta.len() > 64 << 20 {
        return Err(bad(format!(
            "is {} bytes long; a scenario file is at most 64 MiB",
            meta.len()
        )));
    }
    let bytes = std::fs::read(file).map_err(|e| bad(format!("cannot read the scenario: {e}")))?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let text = &e.as_bytes()[..at];
        let line = text.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = at - text.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1) + 1;
        bad(format!(
            "is not valid UTF-8: invalid byte 0x{:02x} at line {line}, column {column}",
            e.as_bytes()[at]
        ))
    })
}
