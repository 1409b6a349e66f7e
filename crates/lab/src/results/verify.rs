//! A verification's folder: `verify.json`, every check with what it measured, what theory
//! predicts and its verdict.

use crate::LabError;
use crate::verify::Check;
use std::path::Path;

/// Writes `verify.json` into `dir`.
pub fn write(dir: &Path, checks: &[Check]) -> Result<(), LabError> {
    let json = serde_json::to_string_pretty(&serde_json::json!({ "verify": checks }))
        .expect("checks serialize");
    let path = dir.join("verify.json");
    std::fs::write(&path, json + "\n").map_err(LabError::io(&path))
}
