//! The one error type of this crate.

use std::path::PathBuf;

use evsim_vehicle::{FieldError, VehicleError};

/// Everything that can go wrong while setting up or running a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A file (vehicle, parameter, scenario, cycle, output) could not be read or written, is
    /// malformed, or holds a value that is not usable: the shared file-level error.
    #[error(transparent)]
    File(#[from] VehicleError),
    /// A `--set key=value` override sets a value that is not valid.
    #[error("--set {assignment}: {reason}")]
    Override {
        /// The assignment as given.
        assignment: String,
        /// Why it fails.
        reason: String,
    },
    /// A `--set key=value` override names a key the scenario does not have (an unknown field,
    /// an index past a list's end, a part that is not a table or a list).
    #[error("--set {assignment}: {reason}")]
    OverrideKey {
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
        Self::File(e.in_file(file))
    }

    /// An invalid value in `file`.
    pub fn invalid(
        file: impl Into<PathBuf>,
        field: impl Into<String>,
        value: impl ToString,
        reason: impl Into<String>,
    ) -> Self {
        Self::field(file, FieldError::new(field, value, reason))
    }

    /// `file` could not be read.
    pub fn io(file: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::File(VehicleError::Io {
            file: file.into(),
            source,
        })
    }

    /// `file` could not be written.
    pub fn write(file: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::File(VehicleError::Write {
            file: file.into(),
            source,
        })
    }

    /// `file` is malformed: one line saying where and what.
    pub fn parse(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::File(VehicleError::Parse {
            file: file.into(),
            message: message.into(),
        })
    }
}
