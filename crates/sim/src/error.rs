//! The one error type of this crate.

use std::path::PathBuf;

use evsim_vehicle::{FieldError, VehicleError};

/// Everything that can go wrong while setting up or running a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// Loading the vehicle failed.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
    /// A file could not be read or written.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A scenario or cycle file is malformed (syntax, unknown field, bad row).
    #[error("{}: {message}", file.display())]
    Parse {
        /// The file.
        file: PathBuf,
        /// One line saying where and what.
        message: String,
    },
    /// A value is present but not usable.
    #[error("{}: field `{field}` = {value}: {reason}", file.display())]
    Invalid {
        /// The file.
        file: PathBuf,
        /// Dotted path of the field.
        field: String,
        /// The offending value.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A `--set key=value` override cannot be applied.
    #[error("--set {assignment}: {reason}")]
    Override {
        /// The assignment as given.
        assignment: String,
        /// Why it fails.
        reason: String,
    },
    /// The run left physics: a non-finite value (it blew up) or a rollover.
    #[error("the run stopped at t = {t_s} s: {what}")]
    Diverged {
        /// Simulated time, s.
        t_s: f64,
        /// Which quantity.
        what: String,
    },
    /// A broken invariant of the runner (a bug, not bad input).
    #[error("internal error: {0}")]
    Internal(String),
    /// Writing CSV output failed.
    #[error("{}: {source}", file.display())]
    Csv {
        /// The file.
        file: PathBuf,
        /// The CSV error.
        source: csv::Error,
    },
}

impl SimError {
    /// A [`FieldError`] found in `file`.
    pub fn field(file: impl Into<PathBuf>, e: FieldError) -> Self {
        Self::Invalid {
            file: file.into(),
            field: e.field,
            value: e.value,
            reason: e.reason,
        }
    }

    /// An [`SimError::Invalid`] for `file`.
    pub fn invalid(
        file: impl Into<PathBuf>,
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            file: file.into(),
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}
