//! Tyre model of the evsim simulator (paper Section II-A): the slip ratio of eq. (6), the magic
//! formula of eq. (7), the driving stiffness of eq. (8), plus what a 3D simulator needs beyond
//! the paper: slip angle and lateral force, combined slip, a radial spring-damper and a
//! relaxation-length transient tyre that keeps the wheel-spin dynamics non-stiff near standstill.
//!
//! Pure math: no engine, no IO. SI units throughout; forces in N, slips dimensionless or in rad.

mod magic_formula;
mod params;
mod slip;
mod transient;

pub use magic_formula::MagicFormula;
pub use params::{TyreParams, radial_force};
pub use slip::{driving_stiffness, slip_angle, slip_ratio};
pub use transient::{ContactKinematics, TransientSlip, TyreForces, rolling_resistance_moment_nm};

/// One error type for the crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TyreError {
    /// A parameter failed validation.
    #[error("field `{field}` = {value}: {reason}")]
    Invalid {
        /// Dotted path of the field, e.g. `tyre.longitudinal.b`.
        field: String,
        /// The offending value as formatted by Rust.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// Fails with [`TyreError::Invalid`] for field `prefix.name` unless `ok`.
fn require(ok: bool, prefix: &str, name: &str, value: f64, reason: &str) -> Result<(), TyreError> {
    if ok {
        return Ok(());
    }
    Err(TyreError::Invalid {
        field: field_path(prefix, name),
        value: value.to_string(),
        reason: reason.to_owned(),
    })
}

/// `prefix.name`, or `name` alone for an empty prefix.
fn field_path(prefix: &str, name: &str) -> String {
    if prefix.is_empty() {
        name.to_owned()
    } else {
        format!("{prefix}.{name}")
    }
}
