//! The `evsim` application layer: running scenarios into folders (one or many in parallel), the
//! reproduction of the paper's Tests 1 and 2 with its report, and the figures. The physics,
//! models and controllers live in the `evsim-*` crates; this is orchestration and output.

pub mod bench;
pub mod claims;
pub mod compare;
pub mod maneuver;
pub mod plots;
pub mod provenance;
pub mod reproduce;
pub mod runner;
pub mod sampling;
pub mod series;
pub mod sweep;
pub mod template;

/// The one error type of the application layer.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    /// From the simulation crate.
    #[error(transparent)]
    Sim(#[from] evsim_sim::SimError),
    /// From the vehicle crate.
    #[error(transparent)]
    Vehicle(#[from] evsim_vehicle::VehicleError),
    /// A file or folder could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: std::path::PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// A file has the wrong content.
    #[error("{}: {message}", path.display())]
    Format {
        /// The path.
        path: std::path::PathBuf,
        /// What is wrong, in one line.
        message: String,
    },
    /// Drawing a figure failed.
    #[error("{}: {message}", path.display())]
    Plot {
        /// The figure file.
        path: std::path::PathBuf,
        /// The backend's message.
        message: String,
    },
    /// A command-line argument is out of range.
    #[error("{0}")]
    Usage(String),
    /// A broken invariant (a bug, not bad input).
    #[error("internal error: {0}")]
    Internal(String),
    /// The run was interrupted (SIGINT); what it logged until then is in its folder.
    #[error("interrupted")]
    Interrupted,
}

/// The source tree this binary was built from. The built-in models and scenarios are read from
/// it rather than embedded, because scenarios name their vehicle, road, tyre and cycle files by
/// paths relative to themselves and a user edits them in place; this makes the commands'
/// defaults work from any working directory (and for a binary from `cargo install --path .`).
const SOURCE_DIR: &str = env!("CARGO_MANIFEST_DIR");

/// The built-in file or folder `rel` (e.g. `scenarios/test2.toml`) in [`SOURCE_DIR`], or an
/// error naming it and `option`, the argument that replaces it, when that tree is gone.
pub fn builtin_path(rel: &str, option: &str) -> Result<std::path::PathBuf, AppError> {
    let path = std::path::Path::new(SOURCE_DIR).join(rel);
    if path.exists() {
        Ok(path)
    } else {
        Err(AppError::Format {
            path,
            message: format!(
                "the built-in default is missing (evsim reads it from the source tree it was built from, which has moved or been deleted): pass {option}"
            ),
        })
    }
}

impl AppError {
    /// An [`AppError::Io`] for `path`.
    pub fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |source| Self::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_paths_are_found_in_the_source_tree_or_named_with_their_option() {
        let found = builtin_path("scenarios/test2.toml", "--scenario FILE");
        assert!(found.is_ok_and(|p| p.is_absolute() && p.is_file()));
        let message = builtin_path("scenarios/no_such.toml", "--scenario FILE")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(message.contains("no_such.toml"), "{message}");
        assert!(message.contains("pass --scenario FILE"), "{message}");
    }
}
