//! FMUs written as files: each a zip of its `modelDescription.xml`, the library for this
//! platform and its scenario (`resources/model.toml`).

use super::xml::{self, Fmi};
use super::{FmuKind, FmuSpec, Instance};
use crate::error::LabError;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The name of the library inside every FMU (its `modelIdentifier`).
pub const MODEL_IDENTIFIER: &str = "supertwist";

/// One FMU written.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Written {
    /// Its path inside the folder.
    pub file: String,
    /// `2.0` or `3.0`.
    pub fmi_version: &'static str,
    /// Controller, plant or closed loop.
    pub kind: &'static str,
    /// The joint (1-based; 0 for the plant or closed loop of every joint of a shared plant).
    pub joint: usize,
    /// The controller's label (for a plant, that of the run whose plant it is), as
    /// `metrics.json` names it.
    pub controller: String,
    /// The CSVs `supertwist run` writes of that run (one per joint for an FMU of every
    /// joint of a shared plant).
    pub csvs: Vec<String>,
    /// Its GUID or instantiation token.
    pub token: String,
    /// `[name, causality, unit]` of each variable, in value-reference order from 1.
    pub variables: Vec<[String; 3]>,
}

/// The file name of an FMU of `kind` whose run's CSV is `csv`: `joint1_sta_controller.fmu`,
/// `joint1_plant.fmu`.
pub fn file_name(kind: FmuKind, joint: usize, csv: &str) -> String {
    match (kind, joint) {
        (FmuKind::Plant, 0) => "plant.fmu".into(),
        (FmuKind::Plant, _) => format!("joint{joint}_plant.fmu"),
        // Every joint's closed loop: `joints_sta_closed-loop.fmu`.
        (kind, 0) => csv
            .replacen("joint1_", "joints_", 1)
            .replace(".csv", &format!("_{}.fmu", kind.name())),
        (kind, _) => csv.replace(".csv", &format!("_{}.fmu", kind.name())),
    }
}

/// Writes the FMU of every spec for every standard of `fmis` into `dir` (`fmi2/…`,
/// `fmi3/…`) and `fmus.json` listing them, `library` the bytes of the shared library that
/// implements the FMI functions. Each spec is instantiated first, as the library will, so a
/// scenario an FMU could not run is refused before anything is written.
pub fn write_fmus(
    dir: &Path,
    specs: &[FmuSpec],
    fmis: &[Fmi],
    library: &[u8],
) -> Result<Vec<Written>, LabError> {
    let mut written = vec![];
    for fmi in fmis {
        let Some(platform) = fmi.platform_folder() else {
            return Err(LabError::Invalid {
                origin: "--fmi".into(),
                path: fmi.folder().into(),
                message: format!(
                    "the standard names no binary folder for {}-{}",
                    std::env::consts::ARCH,
                    std::env::consts::OS
                ),
            });
        };
        let folder = dir.join(fmi.folder());
        std::fs::create_dir_all(&folder).map_err(LabError::io(&folder))?;
        for spec in specs {
            let instance = Instance::new(spec.clone()).map_err(|message| LabError::Invalid {
                origin: spec.scenario.name.clone(),
                path: format!(
                    "joints[{}].controllers[{}]",
                    spec.joint - 1,
                    spec.controller - 1
                ),
                message: format!("cannot be a {} FMU: {message}", spec.kind.name()),
            })?;
            let description = instance.description();
            let token = spec.token();
            let model = xml::model_description(description, &token, MODEL_IDENTIFIER, *fmi);
            let mut name = file_name(spec.kind, spec.joint, &description.csvs[0]);
            // Two controllers of one label: the second is told apart by its number.
            if written
                .iter()
                .any(|w: &Written| w.file == format!("{}/{name}", fmi.folder()))
            {
                name = name.replace(".fmu", &format!("-{}.fmu", spec.controller));
            }
            let path = folder.join(&name);
            let resources = spec.to_toml();
            let entries: [(String, &[u8], u32); 3] = [
                ("modelDescription.xml".into(), model.as_bytes(), 0o644),
                (
                    format!(
                        "binaries/{platform}/{MODEL_IDENTIFIER}.{}",
                        std::env::consts::DLL_EXTENSION
                    ),
                    library,
                    0o755,
                ),
                ("resources/model.toml".into(), resources.as_bytes(), 0o644),
            ];
            write_zip(&path, &entries)?;
            written.push(Written {
                file: format!("{}/{name}", fmi.folder()),
                fmi_version: match fmi {
                    Fmi::V2 => "2.0",
                    Fmi::V3 => "3.0",
                },
                kind: spec.kind.name(),
                joint: spec.joint,
                controller: description.label.clone(),
                csvs: description.csvs.clone(),
                token,
                variables: description
                    .variables
                    .iter()
                    .map(|v| {
                        [
                            v.name.clone(),
                            match v.causality {
                                super::Causality::Parameter => "parameter",
                                super::Causality::Input => "input",
                                super::Causality::Output => "output",
                            }
                            .to_string(),
                            v.unit.unwrap_or("").to_string(),
                        ]
                    })
                    .collect(),
            });
        }
    }
    let manifest = dir.join("fmus.json");
    let text = serde_json::to_string_pretty(&written).expect("the list serializes");
    std::fs::write(&manifest, text + "\n").map_err(LabError::io(&manifest))?;
    Ok(written)
}

/// A zip of `entries` (name, bytes, Unix mode), deflated, at `path`.
fn write_zip(path: &Path, entries: &[(String, &[u8], u32)]) -> Result<(), LabError> {
    let io = |e: std::io::Error| LabError::Io {
        path: PathBuf::from(path),
        source: e,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut zip = zip::ZipWriter::new(std::io::BufWriter::new(file));
    for (name, bytes, mode) in entries {
        let options = zip::write::SimpleFileOptions::default()
            .compression_method(zip::CompressionMethod::Deflated)
            .unix_permissions(*mode);
        zip.start_file(name.as_str(), options)
            .map_err(|e| io(std::io::Error::other(e)))?;
        zip.write_all(bytes).map_err(io)?;
    }
    let mut out = zip.finish().map_err(|e| io(std::io::Error::other(e)))?;
    out.flush().map_err(io)?;
    Ok(())
}
