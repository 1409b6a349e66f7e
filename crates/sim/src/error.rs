use supertwist_core::ConfigError;

/// A number as messages show it: as Rust writes it (the shortest form that reads back to the
/// same value) where that is short, in scientific notation where it would spell out tens or
/// hundreds of digits (`1e300`, not a 1 followed by 300 zeros).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Number(pub f64);

impl std::fmt::Display for Number {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-5..1e16).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

/// A setting the simulator cannot run with, naming the parameter and what is allowed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A parameter outside its allowed range.
    #[error("{parameter}: {allowed}")]
    Invalid {
        /// The parameter, as in the scenario file.
        parameter: &'static str,
        /// What values are allowed.
        allowed: String,
    },
    /// A controller or estimator builder refused a parameter.
    #[error(transparent)]
    Core(#[from] ConfigError),
}

impl SimError {
    pub(crate) fn invalid(parameter: &'static str, allowed: impl Into<String>) -> Self {
        SimError::Invalid {
            parameter,
            allowed: allowed.into(),
        }
    }

    /// The parameter the error is about.
    pub fn parameter(&self) -> &'static str {
        match self {
            SimError::Invalid { parameter, .. } => parameter,
            SimError::Core(e) => e.parameter(),
        }
    }
}

pub(crate) fn positive(parameter: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(SimError::invalid(
            parameter,
            format!("must be a finite number > 0, got {}", Number(x)),
        ))
    }
}

pub(crate) fn finite(parameter: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SimError::invalid(
            parameter,
            format!("must be a finite number, got {}", Number(x)),
        ))
    }
}

pub(crate) fn non_negative(parameter: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(SimError::invalid(
            parameter,
            format!("must be a finite number >= 0, got {}", Number(x)),
        ))
    }
}
