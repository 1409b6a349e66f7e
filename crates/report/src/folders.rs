//! Complete result folders: the engine's data files ([`supertwist_lab::results`]) and this
//! crate's pages, written into a claimed [`Destination`] (which replaces its folder
//! atomically), and the report of a folder made again from its files ([`remake`]).

use crate::pages;
use std::path::Path;
use supertwist_lab::results::folder::{Destination, Kind, Stamp};
use supertwist_lab::sensitivity::Sensitivity;
use supertwist_lab::study::{StudyMeta, StudyRow, Summary};
use supertwist_lab::tune::TuneResult;
use supertwist_lab::verify::Check;
use supertwist_lab::workflow::CompareOutcome;
use supertwist_lab::{LabError, RunResult, Scenario, Source, results};

/// A run's folder: `metrics.json`, `scenario.toml`, the CSVs of the runs that kept their
/// trajectories, `sensitivity.json` if given, and with `report` the figures and the report.
pub fn run(
    dest: Destination,
    scenario: &Scenario,
    runs: &[RunResult],
    sensitivity: Option<&Sensitivity>,
    report: bool,
    threads: usize,
) -> Result<(), LabError> {
    dest.write(|tmp| write_run(tmp, scenario, runs, sensitivity, report, threads))
}

/// [`run`] into a folder being written.
pub fn write_run(
    dir: &Path,
    scenario: &Scenario,
    runs: &[RunResult],
    sensitivity: Option<&Sensitivity>,
    report: bool,
    threads: usize,
) -> Result<(), LabError> {
    results::run::write(dir, scenario, runs, sensitivity)?;
    if report {
        pages::run::write(dir, threads)?;
    }
    Ok(())
}

/// A study's folder: `runs.csv`, `study.json`, `summary.json`, `summary.md`, `report.html`
/// and the figures. Returns the summary.
pub fn study(dest: Destination, meta: StudyMeta, rows: &[StudyRow]) -> Result<Summary, LabError> {
    let mut summary = None;
    dest.write(|tmp| {
        summary = Some(write_study(tmp, meta, rows)?);
        Ok(())
    })?;
    Ok(summary.expect("written when the destination was"))
}

/// [`study`] into a folder being written.
pub fn write_study(dir: &Path, meta: StudyMeta, rows: &[StudyRow]) -> Result<Summary, LabError> {
    let summary = results::study::write(dir, meta, rows)?;
    pages::study::write(dir, &summary, rows)?;
    Ok(summary)
}

/// A tune's folder: `tune.json`, `history.csv`, `best.toml`, `tuned.toml`, `summary.md`,
/// `report.html` and the convergence figure; for a tune that was stopped, what resuming it
/// needs. `text` and `origin` are the scenario's as tuned.
pub fn tune(
    dest: Destination,
    scenario: &Scenario,
    text: &str,
    origin: &str,
    result: &TuneResult,
) -> Result<(), LabError> {
    dest.write(|tmp| write_tune(tmp, scenario, text, origin, result))
}

/// [`tune`] into a folder being written.
pub fn write_tune(
    dir: &Path,
    scenario: &Scenario,
    text: &str,
    origin: &str,
    result: &TuneResult,
) -> Result<(), LabError> {
    results::tune::write(dir, scenario, text, origin, result)?;
    pages::tune::write(dir, result)
}

/// A comparison's folder: `compare.json`, `report.md`, `report.html` and the figures, beside
/// the complete folders of its tune (`tune/`), its study (`study/`) and the tuned scenario's
/// run (`tuned-run/`).
pub fn compare(
    dest: Destination,
    src: &Source,
    c: &CompareOutcome,
    threads: usize,
) -> Result<(), LabError> {
    dest.write(|tmp| {
        let sub = |name: &str| {
            let dir = tmp.join(name);
            std::fs::create_dir_all(&dir).map_err(LabError::io(&dir))?;
            Ok::<_, LabError>(dir)
        };
        write_tune(&sub("tune")?, &src.spec, &src.text, &src.origin, &c.tune)?;
        write_study(&sub("study")?, c.meta.clone(), &c.rows)?;
        write_run(
            &sub("tuned-run")?,
            &c.tuned,
            &c.tuned_runs,
            None,
            true,
            threads,
        )?;
        results::compare::write(tmp, &c.comparison)?;
        pages::compare::write(tmp, &c.comparison, &c.tune, &c.summary, &c.rows)
    })
}

/// A verification's folder: `verify.json`, the figures and `report.md`/`report.html`.
pub fn verify(dest: Destination, checks: &[Check]) -> Result<(), LabError> {
    dest.write(|tmp| {
        results::verify::write(tmp, checks)?;
        pages::verify::write(tmp, checks)
    })
}

/// The files a report writes into a result folder, which [`remake`] replaces; everything else
/// in the folder is what the report is made from.
fn is_report_file(rel: &str) -> bool {
    matches!(rel, "report.md" | "report.html" | "summary.md") || rel.starts_with("figures/")
}

/// Makes the figures and the report of a result folder again from its files, without
/// simulating, and replaces the folder atomically. Refuses a folder supertwist did not stamp,
/// one whose inputs were changed after they were written (the metrics would no longer describe
/// them), and the kinds whose report needs state the folder does not keep.
pub fn remake(dir: &Path, threads: usize) -> Result<(), LabError> {
    let refuse = |message: String| LabError::Refused {
        path: dir.to_path_buf(),
        message,
    };
    let stamp = Stamp::read(dir)?.ok_or_else(|| {
        refuse(
            "is not a supertwist result folder (it has no supertwist.json): `report` remakes \
             the report of a folder written by `run`, `paper` or `study`"
                .into(),
        )
    })?;
    let again = match stamp.origin.kind {
        Kind::Run | Kind::Study => None,
        Kind::Metrics => Some(
            "holds the metrics of a run made with --metrics-only: there are no trajectories to \
             draw; run it again without --metrics-only",
        ),
        Kind::Tune => Some(
            "holds a tune, whose report is drawn from the optimizer's state as it ran, which the \
             folder does not keep; run `supertwist tune` again to remake it",
        ),
        Kind::Compare => Some(
            "holds a comparison, whose report is drawn from the tunes' state as they ran, which \
             the folder does not keep; run `supertwist compare` again to remake it",
        ),
        Kind::Verify => Some(
            "holds a verification, whose figures come from the checks as they ran; run \
             `supertwist verify` again (about 12 s) to remake it",
        ),
        Kind::Fmu => Some("holds FMUs, which have no report: `supertwist fmu` writes them"),
        Kind::Control => Some(
            "holds a controller run against a plant, whose report is its CSV, metrics and \
             lateness figure as written; run `supertwist control` again to remake it",
        ),
    };
    if let Some(message) = again {
        return Err(refuse(message.into()));
    }
    let changed: Vec<String> = stamp
        .changed(dir)
        .into_iter()
        .filter(|f| !is_report_file(f))
        .collect();
    if let Some(f) = changed.first() {
        let rerun = match stamp.origin.kind {
            Kind::Study => format!("supertwist study {}/scenario.toml", dir.display()),
            _ => format!("supertwist run {}/scenario.toml", dir.display()),
        };
        return Err(refuse(format!(
            "'{f}' is not as the run wrote it (changed or removed), so the results in the folder \
             no longer belong together; run the scenario again instead (`{rerun}`){}",
            if changed.len() > 1 {
                format!(", {} more file(s) changed", changed.len() - 1)
            } else {
                String::new()
            }
        )));
    }
    let kind = stamp.origin.kind;
    let dest = Destination::claim(dir, stamp.origin.clone(), false)?;
    dest.write(|tmp| {
        for e in stamp.files.iter().filter(|e| !is_report_file(&e.path)) {
            carry(&dir.join(&e.path), &tmp.join(&e.path))?;
        }
        match kind {
            Kind::Study => {
                let (meta, rows) = results::study::read(tmp)?;
                let summary = supertwist_lab::study::summarize(meta, &rows);
                pages::study::write(tmp, &summary, &rows)
            }
            _ => pages::run::write(tmp, threads),
        }
    })
}

/// `from` at `to`: a hard link where the file system allows it (no copy of large CSVs), a copy
/// where it does not.
fn carry(from: &Path, to: &Path) -> Result<(), LabError> {
    if let Some(parent) = to.parent() {
        std::fs::create_dir_all(parent).map_err(LabError::io(parent))?;
    }
    if std::fs::hard_link(from, to).is_err() {
        std::fs::copy(from, to).map_err(LabError::io(from))?;
    }
    Ok(())
}

/// The folder of a controller run against a plant (`supertwist control`): what `run` writes
/// for its one run (`metrics.json`, `scenario.toml`, the CSV), `control.json` (the mode, the
/// link, why it stopped if it did), `report.md` and `report.html` and, for a timed run,
/// `lateness.csv` and the lateness histogram `figures/lateness.svg`/`.png`.
pub fn control(
    dest: Destination,
    scenario: &Scenario,
    controlled: &supertwist_lab::rig::Controlled,
    about: &serde_json::Value,
) -> Result<(), LabError> {
    dest.write(|dir| {
        results::run::write(
            dir,
            scenario,
            std::slice::from_ref(&controlled.result),
            None,
        )?;
        let path = dir.join("control.json");
        let text = serde_json::to_string_pretty(about).expect("json") + "\n";
        std::fs::write(&path, text).map_err(LabError::io(&path))?;
        if let Some(timing) = &controlled.timing {
            let path = dir.join("lateness.csv");
            let mut text = String::from("deadline,lateness_us\n");
            for (i, l) in timing.lateness_us.iter().enumerate() {
                text += &format!("{i},{l}\n");
            }
            std::fs::write(&path, text).map_err(LabError::io(&path))?;
        }
        let text = |key: &str| about[key].as_str().unwrap_or("").to_string();
        crate::pages::control::write(dir, controlled, &text("mode"), &text("plant"))?;
        Ok(())
    })
}
