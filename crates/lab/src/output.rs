//! `metrics.json`, the trajectory CSVs and the scenario, written to a temporary directory and
//! renamed into place at the end, so an interrupted run never leaves a half-written result.

use crate::error::LabError;
use crate::metrics::Metrics;
use crate::runner::{CSV_COLUMNS, NetworkLog, RunResult};
use crate::scenario::Scenario;
use serde_json::{Map, Value, json};
use std::fs;
use std::path::{Path, PathBuf};

/// The file that marks a directory as a supertwist output (so it may be replaced).
pub const MARKER: &str = "metrics.json";

/// The file that marks a directory as a `supertwist verify` output.
pub const VERIFY_MARKER: &str = "verify.json";

/// The files, one per command, that mark a directory as a supertwist output: `paper`/`run`,
/// `verify`, `study`, `tune`, `compare`.
pub const MARKERS: [&str; 5] = [
    MARKER,
    VERIFY_MARKER,
    "study.json",
    crate::tune::TUNE_MARKER,
    crate::compare::COMPARE_MARKER,
];

/// Checks, before any work, that `dir` may be written: absent, empty, a previous supertwist
/// output (replaced), or anything else only with `force`.
pub fn check_destination(dir: &Path, force: bool) -> Result<(), LabError> {
    if !dir.exists() || force {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(LabError::Refused {
            path: dir.to_path_buf(),
            message: "exists and is not a directory".into(),
        });
    }
    let mut entries = fs::read_dir(dir).map_err(LabError::io(dir))?;
    if entries.next().is_none() || MARKERS.iter().any(|m| dir.join(m).is_file()) {
        return Ok(());
    }
    Err(LabError::Refused {
        path: dir.to_path_buf(),
        message: "is a non-empty directory that is not a supertwist output; choose another \
                  --out or pass --force to replace it"
            .into(),
    })
}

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

/// `metrics.json` (SPEC §7), with the CSV name of each run beside its metrics.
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
    // The header is written by hand so its order is SPEC §7's, not the struct's.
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
    fs::write(dir.join(MARKER), json + "\n").map_err(LabError::io(dir.join(MARKER)))
}

/// Fills a new directory at `dir` through `fill`, atomically: everything is written into a
/// temporary sibling, which replaces `dir` only once `fill` has succeeded. A failure leaves
/// `dir` as it was and no temporary behind.
pub fn write_atomically(
    dir: &Path,
    force: bool,
    fill: impl FnOnce(&Path) -> Result<(), LabError>,
) -> Result<(), LabError> {
    check_destination(dir, force)?;
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    fs::create_dir_all(&parent).map_err(LabError::io(&parent))?;
    let name = dir
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy().into_owned());
    let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(LabError::io(&tmp))?;
    }
    fs::create_dir(&tmp).map_err(LabError::io(&tmp))?;
    let written = fill(&tmp).and_then(|()| {
        if dir.exists() {
            if dir.is_dir() {
                fs::remove_dir_all(dir).map_err(LabError::io(dir))?;
            } else {
                fs::remove_file(dir).map_err(LabError::io(dir))?;
            }
        }
        fs::rename(&tmp, dir).map_err(LabError::io(dir))
    });
    if written.is_err() {
        let _ = fs::remove_dir_all(&tmp);
    }
    written
}

/// [`write_results`] through [`write_atomically`].
pub fn write_outputs(
    dir: &Path,
    scenario: &Scenario,
    results: &[RunResult],
    force: bool,
) -> Result<(), LabError> {
    write_atomically(dir, force, |tmp| write_results(tmp, scenario, results))
}
