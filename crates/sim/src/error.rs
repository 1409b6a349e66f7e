use supertwist_core::ConfigError;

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
            format!("must be a finite number > 0, got {x}"),
        ))
    }
}

pub(crate) fn finite(parameter: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(SimError::invalid(
            parameter,
            format!("must be a finite number, got {x}"),
        ))
    }
}

pub(crate) fn non_negative(parameter: &'static str, x: f64) -> Result<f64, SimError> {
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(SimError::invalid(
            parameter,
            format!("must be a finite number >= 0, got {x}"),
        ))
    }
}
