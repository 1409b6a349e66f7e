//! Reading an output directory back: `metrics.json`, `scenario.toml`, the CSVs and
//! `sensitivity.json`, so figures and reports can be made again without re-simulating.

use crate::error::LabError;
use crate::load::parse_scenario;
use crate::metrics::Metrics;
use crate::runner::Diagnostics;
use crate::scenario::Scenario;
use crate::sensitivity::Sensitivity;
use std::path::{Path, PathBuf};

/// Columns of a CSV by header name.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    names: Vec<String>,
    data: Vec<Vec<f64>>,
}

impl Columns {
    /// The column `name` (empty if absent).
    pub fn get(&self, name: &str) -> &[f64] {
        self.names
            .iter()
            .position(|n| n == name)
            .map_or(&[], |i| self.data[i].as_slice())
    }

    /// Column names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.data.first().map_or(0, Vec::len)
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Reads a numeric CSV with a header.
    pub fn read(path: &Path) -> Result<Self, LabError> {
        let err = |source| LabError::Csv {
            path: path.to_path_buf(),
            source,
        };
        let mut r = csv::Reader::from_path(path).map_err(err)?;
        let names: Vec<String> = r
            .headers()
            .map_err(err)?
            .iter()
            .map(str::to_string)
            .collect();
        let mut data = vec![Vec::new(); names.len()];
        for rec in r.records() {
            let rec = rec.map_err(err)?;
            for (col, field) in data.iter_mut().zip(rec.iter()) {
                col.push(field.parse().unwrap_or(f64::NAN));
            }
        }
        Ok(Columns { names, data })
    }
}

/// One run as written to disk.
#[derive(Clone, Debug)]
pub struct RunData {
    /// Joint number.
    pub joint: usize,
    /// Joint name.
    pub joint_name: String,
    /// Controller kind.
    pub controller: String,
    /// Label.
    pub label: String,
    /// `None` if it diverged.
    pub metrics: Option<Metrics>,
    /// When it diverged.
    pub diverged_time: Option<f64>,
    /// RBF diagnostics.
    pub diagnostics: Option<Diagnostics>,
    /// The trajectory CSV's file name, if written.
    pub csv: Option<String>,
    /// The trajectory, if written.
    pub trajectory: Option<Columns>,
    /// The network snapshots, if written.
    pub network: Option<Columns>,
}

/// A whole output directory.
#[derive(Clone, Debug)]
pub struct OutputData {
    /// Where it is.
    pub dir: PathBuf,
    /// The scenario that ran.
    pub scenario: Scenario,
    /// `metrics.json` as written.
    pub metrics_json: serde_json::Value,
    /// Every run.
    pub runs: Vec<RunData>,
    /// The sensitivity sweeps, if they ran.
    pub sensitivity: Option<Sensitivity>,
}

fn bad(dir: &Path, message: impl Into<String>) -> LabError {
    LabError::Refused {
        path: dir.to_path_buf(),
        message: message.into(),
    }
}

/// Reads an output directory.
pub fn load(dir: &Path) -> Result<OutputData, LabError> {
    let mpath = dir.join("metrics.json");
    if !mpath.is_file() {
        return Err(bad(
            dir,
            "holds no metrics.json: not a supertwist output directory",
        ));
    }
    let text = std::fs::read_to_string(&mpath).map_err(LabError::io(&mpath))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(&mpath, format!("is not valid JSON: {e}")))?;
    let spath = dir.join("scenario.toml");
    let stext = std::fs::read_to_string(&spath).map_err(LabError::io(&spath))?;
    let scenario = parse_scenario(&stext, &spath.display().to_string())?;
    let mut runs = Vec::new();
    for r in json["runs"]
        .as_array()
        .ok_or_else(|| bad(&mpath, "has no runs"))?
    {
        let csv = r["csv"].as_str().map(str::to_string);
        let trajectory = match &csv {
            Some(name) => Some(Columns::read(&dir.join(name))?),
            None => None,
        };
        let network = match r["network_csv"].as_str() {
            Some(name) => Some(Columns::read(&dir.join(name))?),
            None => None,
        };
        runs.push(RunData {
            joint: r["joint"].as_u64().unwrap_or(0) as usize,
            joint_name: r["joint_name"].as_str().unwrap_or_default().to_string(),
            controller: r["controller"].as_str().unwrap_or_default().to_string(),
            label: r["label"].as_str().unwrap_or_default().to_string(),
            metrics: serde_json::from_value(r.clone()).ok(),
            diverged_time: r["diverged_time"].as_f64(),
            diagnostics: serde_json::from_value(r["diagnostics"].clone()).ok(),
            csv,
            trajectory,
            network,
        });
    }
    let sens = dir.join("sensitivity.json");
    let sensitivity = if sens.is_file() {
        let t = std::fs::read_to_string(&sens).map_err(LabError::io(&sens))?;
        Some(serde_json::from_str(&t).map_err(|e| bad(&sens, format!("is not valid: {e}")))?)
    } else {
        None
    };
    Ok(OutputData {
        dir: dir.to_path_buf(),
        scenario,
        metrics_json: json,
        runs,
        sensitivity,
    })
}
