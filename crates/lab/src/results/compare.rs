//! A comparison's folder: `compare.json` beside the folders of its tune (`tune/`), study
//! (`study/`) and the tuned scenario's run (`tuned-run/`).

use crate::LabError;
use crate::compare::Comparison;
use std::path::Path;

/// The file that marks a directory as a `supertwist compare` output.
pub const COMPARE_MARKER: &str = "compare.json";

/// Writes `compare.json` into `dir`.
pub fn write(dir: &Path, c: &Comparison) -> Result<(), LabError> {
    let p = dir.join(COMPARE_MARKER);
    let json = serde_json::to_string_pretty(c).expect("serializes") + "\n";
    std::fs::write(&p, json).map_err(LabError::io(&p))
}
