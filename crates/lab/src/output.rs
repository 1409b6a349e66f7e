//! `metrics.json`, the trajectory CSVs and the scenario, written to a temporary directory and
//! renamed into place at the end, so an interrupted run never leaves a half-written result.

use crate::error::LabError;
use crate::metrics::Metrics;
use crate::runner::{CSV_COLUMNS, NetworkLog, RunResult};
use crate::scenario::Scenario;
use serde_json::{Map, Value, json};
use std::fs;
use std::path::Path;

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
pub fn write_results(
    dir: &Path,
    scenario: &Scenario,
    results: &[RunResult],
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
    let json = serde_json::to_string_pretty(&metrics_json(scenario, results, &csv))
        .expect("metrics always serialize");
    let p = dir.join("metrics.json");
    fs::write(&p, json + "\n").map_err(LabError::io(p))
}

/// [`write_results`] into a claimed destination, which it replaces atomically.
pub fn write_outputs(
    dest: crate::folder::Destination,
    scenario: &Scenario,
    results: &[RunResult],
) -> Result<(), LabError> {
    dest.write(|tmp| write_results(tmp, scenario, results))
}
