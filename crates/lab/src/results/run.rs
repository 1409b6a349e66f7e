//! A run's folder: `metrics.json`, the trajectory CSVs (and the networks' CSVs), the scenario
//! and `sensitivity.json`, written into a claimed destination's temporary folder and read back
//! (so that figures and reports can be made again without simulating).

use crate::error::LabError;
use crate::metrics::Metrics;
use crate::run::{CSV_COLUMNS, Diagnostics, NetworkLog, RunResult};
use crate::scenario::load::parse_scenario;
use crate::scenario::{ControllerKind, Scenario};
use crate::sensitivity::Sensitivity;
use serde_json::{Map, Value, json};
use std::fs;
use std::path::{Path, PathBuf};

/// A file name for a run's CSV: `joint1_rbf-sta.csv`.
pub fn csv_name(joint: usize, label: &str) -> String {
    let slug: String = label
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    let slug = slug
        .split('-')
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join("-");
    format!("joint{joint}_{slug}.csv")
}

/// Names of every run's CSV, unique even if labels repeat on a joint.
pub fn csv_names(results: &[RunResult]) -> Vec<String> {
    let mut names: Vec<String> = Vec::with_capacity(results.len());
    for r in results {
        let base = csv_name(r.joint, &r.label);
        let mut name = base.clone();
        let mut i = 2;
        while names.contains(&name) {
            name = base.replace(".csv", &format!("-{i}.csv"));
            i += 1;
        }
        names.push(name);
    }
    names
}

/// The metrics of a finished run that are not finite numbers (none for a diverged run, whose
/// metrics are all null for that reason).
pub fn not_finite_metrics(r: &RunResult) -> Vec<&'static str> {
    match (&r.metrics, r.outcome.diverged) {
        (Some(m), None) => m
            .entries()
            .into_iter()
            .filter(|(_, v)| !v.is_finite())
            .map(|(k, _)| k)
            .collect(),
        _ => vec![],
    }
}

fn number(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

/// `metrics.json` (docs/spec.md §7), with the CSV name of each run beside its metrics.
pub fn metrics_json(scenario: &Scenario, results: &[RunResult], csv: &[String]) -> Value {
    let runs: Vec<Value> = results
        .iter()
        .zip(csv)
        .map(|(r, csv)| {
            let mut m = Map::new();
            m.insert("controller".into(), json!(r.controller));
            m.insert("label".into(), json!(r.label));
            m.insert("joint".into(), json!(r.joint));
            m.insert("joint_name".into(), json!(r.joint_name));
            for key in Metrics::KEYS {
                let v = r
                    .metrics
                    .as_ref()
                    .and_then(|m| m.entries().into_iter().find(|(k, _)| *k == key))
                    .map_or(Value::Null, |(_, v)| number(v));
                m.insert(key.into(), v);
            }
            m.insert("diverged".into(), json!(r.outcome.diverged.is_some()));
            // A run that finished with metrics that are not numbers says which: its sums
            // overflowed (the state stayed below the divergence limit, the squares did not),
            // or a window was never reached. Each is null above.
            let not_finite = not_finite_metrics(r);
            if !not_finite.is_empty() {
                m.insert("not_finite".into(), json!(not_finite));
            }
            m.insert(
                "diverged_time".into(),
                r.outcome.diverged.map_or(Value::Null, number),
            );
            m.insert("samples".into(), json!(r.outcome.samples));
            if let Some(d) = &r.diagnostics {
                m.insert(
                    "diagnostics".into(),
                    json!({
                        "width_projections": d.width_projections,
                        "first_projection_time": d.first_projection_time.map_or(Value::Null, number),
                        "min_width": number(d.min_width),
                        "max_abs_center": number(d.max_abs_center),
                        "dead_fraction": number(d.dead_fraction),
                    }),
                );
            }
            if r.trajectory.is_some() {
                m.insert("csv".into(), json!(csv));
            }
            if r.network.is_some() {
                m.insert("network_csv".into(), json!(network_csv_name(csv)));
            }
            Value::Object(m)
        })
        .collect();
    json!({
        "scenario": scenario.name,
        "description": scenario.description,
        "supertwist_version": env!("CARGO_PKG_VERSION"),
        "runs": runs,
    })
}

fn write_csv(path: &Path, result: &RunResult) -> Result<(), LabError> {
    let err = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    // The header is written by hand so its order is docs/spec.md §7's, not the struct's.
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_path(path)
        .map_err(err)?;
    w.write_record(CSV_COLUMNS).map_err(err)?;
    for row in result.trajectory.iter().flatten() {
        w.serialize(row).map_err(err)?;
    }
    w.flush().map_err(LabError::io(path))?;
    Ok(())
}

/// The name of a run's network CSV beside its trajectory CSV.
pub fn network_csv_name(csv: &str) -> String {
    csv.replace(".csv", "_network.csv")
}

fn write_network(path: &Path, log: &NetworkLog) -> Result<(), LabError> {
    let err = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_path(path)
        .map_err(err)?;
    w.write_record(NetworkLog::header(log.neurons))
        .map_err(err)?;
    for row in log.rows() {
        w.serialize(row).map_err(err)?;
    }
    w.flush().map_err(LabError::io(path))?;
    Ok(())
}

/// Writes the results of a run into `dir`: `metrics.json`, `scenario.toml` and (if the
/// results kept trajectories) one CSV per run and one per RBF network.
pub fn write(
    dir: &Path,
    scenario: &Scenario,
    results: &[RunResult],
    sensitivity: Option<&Sensitivity>,
) -> Result<(), LabError> {
    let csv = csv_names(results);
    for (r, name) in results.iter().zip(&csv) {
        if r.trajectory.is_some() {
            write_csv(&dir.join(name), r)?;
        }
        if let Some(log) = &r.network {
            write_network(&dir.join(network_csv_name(name)), log)?;
        }
    }
    let toml = toml::to_string(scenario).expect("a scenario always serializes");
    fs::write(dir.join("scenario.toml"), toml).map_err(LabError::io(dir.join("scenario.toml")))?;
    if let Some(s) = sensitivity {
        let path = dir.join("sensitivity.json");
        let json = serde_json::to_string_pretty(s).expect("sweeps serialize");
        fs::write(&path, json + "\n").map_err(LabError::io(&path))?;
    }
    let json = serde_json::to_string_pretty(&metrics_json(scenario, results, &csv))
        .expect("metrics always serialize");
    let p = dir.join("metrics.json");
    fs::write(&p, json + "\n").map_err(LabError::io(p))
}

/// [`write`] into a claimed destination, which it replaces atomically: a run's folder
/// without a report (`--metrics-only`, or a caller that draws its own).
pub fn write_folder(
    dest: crate::results::folder::Destination,
    scenario: &Scenario,
    results: &[RunResult],
    sensitivity: Option<&Sensitivity>,
) -> Result<(), LabError> {
    dest.write(|tmp| write(tmp, scenario, results, sensitivity))
}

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
    pub controller: crate::scenario::ControllerKind,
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
    for (i, r) in json["runs"]
        .as_array()
        .ok_or_else(|| bad(&mpath, "has no runs"))?
        .iter()
        .enumerate()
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
            controller: r["controller"]
                .as_str()
                .and_then(ControllerKind::from_name)
                .ok_or_else(|| bad(&mpath, format!("run {i} names no controller kind")))?,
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
