//! A study's folder: `runs.csv` (one row per controller, joint and run), `study.json` (what
//! the study is), `summary.json` (its statistics); reading them back, resuming and merging shards.

#[cfg(feature = "parquet")]
pub mod parquet;

use crate::LabError;
use crate::metrics::Metrics;
use crate::scenario::ControllerKind;
use crate::study::{PARAMETERS, Study, StudyMeta, StudyRow, Summary, shard_runs, summarize};
use std::path::Path;

/// The `runs.csv` header.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = ["run", "seed", "joint", "controller", "label"]
        .map(String::from)
        .to_vec();
    h.extend(PARAMETERS.iter().map(|p| format!("v_{p}")));
    h.extend(Metrics::KEYS.iter().map(|k| k.to_string()));
    h.extend(["diverged", "diverged_time"].map(String::from));
    h
}

fn write_csv(path: &Path, rows: &[StudyRow]) -> Result<(), LabError> {
    let err = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    w.write_record(csv_header()).map_err(err)?;
    for r in rows {
        let mut rec = vec![
            r.run.to_string(),
            r.seed.to_string(),
            r.joint.to_string(),
            r.controller.to_string(),
            r.label.clone(),
        ];
        rec.extend(r.variation.iter().map(|v| v.to_string()));
        match &r.metrics {
            Some(m) => rec.extend(m.entries().iter().map(|(_, v)| {
                if v.is_finite() {
                    v.to_string()
                } else {
                    String::new()
                }
            })),
            None => rec.extend(Metrics::KEYS.iter().map(|_| String::new())),
        }
        rec.push(r.diverged_time.is_some().to_string());
        rec.push(r.diverged_time.map_or(String::new(), |t| t.to_string()));
        w.write_record(rec).map_err(err)?;
    }
    w.flush().map_err(LabError::io(path))
}

fn read_csv(path: &Path) -> Result<Vec<StudyRow>, LabError> {
    let err = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut r = csv::Reader::from_path(path).map_err(err)?;
    let mut rows = vec![];
    for rec in r.records() {
        let rec = rec.map_err(err)?;
        // Columns as `csv_header` lays them out.
        let first_metric = 5 + PARAMETERS.len();
        let metric_cols = first_metric..first_metric + Metrics::KEYS.len();
        let diverged_time = metric_cols.end + 1;
        let f = |i: usize| rec.get(i).unwrap_or("").parse::<f64>().unwrap_or(f64::NAN);
        // A run that diverged has no metrics; one that did not has each, an empty field
        // (a metric that was not finite) read as NaN.
        let diverged = rec.get(metric_cols.end) == Some("true");
        let metrics =
            (!diverged).then(|| Metrics::from_values(std::array::from_fn(|k| f(first_metric + k))));
        rows.push(StudyRow {
            run: rec.get(0).unwrap_or("0").parse().unwrap_or(0),
            seed: rec.get(1).unwrap_or("0").parse().unwrap_or(0),
            joint: rec.get(2).unwrap_or("0").parse().unwrap_or(0),
            controller: rec
                .get(3)
                .and_then(ControllerKind::from_name)
                .ok_or_else(|| LabError::Refused {
                    path: path.to_path_buf(),
                    message: format!(
                        "row {}: '{}' is not a controller kind",
                        rows.len() + 1,
                        rec.get(3).unwrap_or("")
                    ),
                })?,
            label: rec.get(4).unwrap_or("").to_string(),
            variation: std::array::from_fn(|p| f(5 + p)),
            metrics,
            diverged_time: rec.get(diverged_time).and_then(|s| s.parse().ok()),
        });
    }
    Ok(rows)
}

/// Writes a study's files into `dir`: `runs.csv` (and `runs.parquet` with the `parquet`
/// feature), `study.json` and `summary.json`; returns the summary.
pub fn write(dir: &Path, meta: StudyMeta, rows: &[StudyRow]) -> Result<Summary, LabError> {
    let summary = summarize(meta, rows);
    write_csv(&dir.join("runs.csv"), rows)?;
    #[cfg(feature = "parquet")]
    {
        let p = dir.join("runs.parquet");
        parquet::write(&p, rows).map_err(|e| LabError::io(&p)(std::io::Error::other(e)))?;
    }
    let put = |name: &str, text: String| {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(LabError::io(&p))
    };
    put(
        "study.json",
        serde_json::to_string_pretty(&summary.study).expect("serializes") + "\n",
    )?;
    put(
        "summary.json",
        serde_json::to_string_pretty(&summary).expect("serializes") + "\n",
    )?;
    Ok(summary)
}

/// Reads a study directory back (`study.json` and `runs.csv`).
pub fn read(dir: &Path) -> Result<(StudyMeta, Vec<StudyRow>), LabError> {
    let p = dir.join("study.json");
    let text = std::fs::read_to_string(&p).map_err(LabError::io(&p))?;
    let meta: StudyMeta = serde_json::from_str(&text).map_err(|e| LabError::Refused {
        path: p.clone(),
        message: format!("is not a study description: {e}"),
    })?;
    Ok((meta, read_csv(&dir.join("runs.csv"))?))
}

/// Joins shard directories into the result of the unsplit study. Refuses shards of
/// different studies, overlapping shards and missing runs.
pub fn merge(dirs: &[&Path]) -> Result<(StudyMeta, Vec<StudyRow>), LabError> {
    let refuse = |p: &Path, m: String| LabError::Refused {
        path: p.to_path_buf(),
        message: m,
    };
    let mut parts = vec![];
    for d in dirs {
        parts.push((d, read(d)?));
    }
    let Some((first_dir, (first, _))) = parts.first() else {
        return Err(LabError::Invalid {
            origin: "merge".into(),
            path: "DIR".into(),
            message: "needs at least one study directory".into(),
        });
    };
    let mut seen = std::collections::BTreeSet::new();
    let mut rows = vec![];
    for (d, (m, r)) in &parts {
        if m.fingerprint != first.fingerprint || m.seed != first.seed || m.runs != first.runs {
            return Err(refuse(
                d,
                format!(
                    "is a shard of another study (scenario or settings differ from {})",
                    first_dir.display()
                ),
            ));
        }
        for run in &m.completed {
            if !seen.insert(*run) {
                return Err(refuse(
                    d,
                    format!("overlaps another shard: run {run} is in both"),
                ));
            }
        }
        rows.extend(r.iter().cloned());
    }
    let missing: Vec<u64> = (0..first.runs).filter(|r| !seen.contains(r)).collect();
    if !missing.is_empty() {
        return Err(refuse(
            first_dir,
            format!(
                "the shards miss {} of {} runs (first missing: {})",
                missing.len(),
                first.runs,
                missing[0]
            ),
        ));
    }
    rows.sort_by_key(|r| r.run);
    // Within a run, keep the scenario's order of joints and controllers (stable sort).
    let meta = StudyMeta {
        shard: None,
        completed: (0..first.runs).collect(),
        ..first.clone()
    };
    Ok((meta, rows))
}

/// What is left of a study in `dir`: the rows it already holds and the runs still to do.
/// Refuses a directory that holds another study (or another shard of this one).
pub fn pending(
    dir: &Path,
    study: &Study,
    shard: Option<(u64, u64)>,
) -> Result<(Vec<StudyRow>, Vec<u64>), LabError> {
    let mut todo = shard_runs(study.runs, shard);
    if !dir.join("study.json").is_file() {
        return Ok((vec![], todo));
    }
    let (meta, rows) = read(dir)?;
    if meta.fingerprint != study.fingerprint || meta.shard != shard {
        return Err(LabError::Refused {
            path: dir.to_path_buf(),
            message: "holds another study (scenario, settings or shard differ): cannot resume it"
                .into(),
        });
    }
    todo.retain(|r| !meta.completed.contains(r));
    Ok((rows, todo))
}
