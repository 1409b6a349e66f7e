use std::path::PathBuf;

/// What can go wrong in the lab, each naming where.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A value in a scenario that cannot run, with its key path and what is allowed (a
    /// command-line option names itself as the origin, with no key path to print).
    #[error("{origin}: {}{message}", key_path(path))]
    Invalid {
        /// The file (or built-in scenario) it came from.
        origin: String,
        /// Key path, e.g. `joints[1].controllers[0].rbf.eta_w`.
        path: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// The TOML itself does not parse or does not fit the schema.
    #[error("{origin}: {message}")]
    Parse {
        /// The file.
        origin: String,
        /// The parser's words (with line and column).
        message: String,
    },
    /// Reading or writing a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Writing a CSV.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: csv::Error,
    },
    /// Refused to overwrite a directory that is not a supertwist output.
    #[error("{}: {message}", path.display())]
    Refused {
        /// The directory.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

/// `path: `, or nothing for an empty key path.
fn key_path(path: &str) -> String {
    if path.is_empty() {
        String::new()
    } else {
        format!("{path}: ")
    }
}

impl LabError {
    /// Whether the error lies in what the user gave (exit status 2) rather than the machine.
    pub fn is_usage(&self) -> bool {
        matches!(
            self,
            LabError::Invalid { .. } | LabError::Parse { .. } | LabError::Refused { .. }
        )
    }

    /// The same error with paths inside `from` (a temporary folder) named inside `to` (the
    /// destination the user gave), so that no message names a folder the user never saw.
    pub fn relocated(self, from: &std::path::Path, to: &std::path::Path) -> LabError {
        let mv = |p: PathBuf| match p.strip_prefix(from) {
            Ok(rest) if rest.as_os_str().is_empty() => to.to_path_buf(),
            Ok(rest) => to.join(rest),
            Err(_) => p,
        };
        match self {
            LabError::Io { path, source } => LabError::Io {
                path: mv(path),
                source,
            },
            LabError::Csv { path, source } => LabError::Csv {
                path: mv(path),
                source,
            },
            LabError::Refused { path, message } => LabError::Refused {
                path: mv(path),
                message,
            },
            other => other,
        }
    }

    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> LabError {
        let path = path.into();
        move |source| LabError::Io { path, source }
    }
}
