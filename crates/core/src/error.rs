use core::fmt;

/// A parameter a builder refused, by name. `Copy`, so it costs nothing on a board.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConfigError {
    /// The parameter is NaN or infinite.
    NonFinite(&'static str),
    /// The parameter must be strictly positive.
    NotPositive(&'static str),
    /// The parameter must be zero or positive.
    Negative(&'static str),
    /// A network with no neurons.
    NoNeurons,
    /// The arrays of one network differ in length.
    LengthMismatch(&'static str),
    /// A filter corner at or above the Nyquist frequency `1/(2 Ts)`.
    AboveNyquist(&'static str),
    /// An initial width of the network below the adaptive laws' floor `width_min`.
    WidthBelowFloor,
}

impl ConfigError {
    /// The parameter the error names.
    pub fn parameter(&self) -> &'static str {
        match *self {
            ConfigError::NonFinite(p)
            | ConfigError::NotPositive(p)
            | ConfigError::Negative(p)
            | ConfigError::LengthMismatch(p)
            | ConfigError::AboveNyquist(p) => p,
            ConfigError::NoNeurons => "neurons",
            ConfigError::WidthBelowFloor => "widths",
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ConfigError::NonFinite(p) => write!(f, "{p} must be a finite number"),
            ConfigError::NotPositive(p) => write!(f, "{p} must be > 0"),
            ConfigError::Negative(p) => write!(f, "{p} must be >= 0"),
            ConfigError::NoNeurons => write!(f, "the network needs at least one neuron"),
            ConfigError::LengthMismatch(p) => {
                write!(f, "{p} must have one entry per neuron")
            }
            ConfigError::AboveNyquist(p) => {
                write!(f, "{p} must lie below the Nyquist frequency 1/(2 Ts)")
            }
            ConfigError::WidthBelowFloor => {
                write!(f, "every initial width must be at least width_min")
            }
        }
    }
}

impl core::error::Error for ConfigError {}

/// Checks shared by every builder.
pub(crate) fn finite(name: &'static str, x: f64) -> Result<f64, ConfigError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ConfigError::NonFinite(name))
    }
}

pub(crate) fn positive(name: &'static str, x: f64) -> Result<f64, ConfigError> {
    if finite(name, x)? > 0.0 {
        Ok(x)
    } else {
        Err(ConfigError::NotPositive(name))
    }
}

pub(crate) fn non_negative(name: &'static str, x: f64) -> Result<f64, ConfigError> {
    if finite(name, x)? >= 0.0 {
        Ok(x)
    } else {
        Err(ConfigError::Negative(name))
    }
}
