//! The parameter file that sits beside a URDF (`models/<name>.toml`): what URDF cannot say.
//! Every field carries its unit in its name; unknown fields are an error.

use std::collections::BTreeMap;
use std::path::Path;

use evsim_tyre::TyreParams;
use serde::{Deserialize, Serialize};

use crate::battery::BatteryParams;
use crate::error::{FieldError, VehicleError, check_non_negative, check_positive};
use crate::motor::PmsmParams;

fn default_gravity() -> f64 {
    9.81
}

/// The whole parameter file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Gravitational acceleration, m/s² (default 9.81), along −z.
    #[serde(default = "default_gravity")]
    pub gravity_mps2: f64,
    /// The wheels, in the paper's numbering: the first entry is wheel 1.
    pub wheels: Vec<WheelParams>,
    /// Motor types by name, referred to by [`WheelParams::motor`].
    #[serde(default)]
    pub motors: BTreeMap<String, PmsmParams>,
    /// Tyre types by name, referred to by [`WheelParams::tyre`].
    pub tyres: BTreeMap<String, TyreParams>,
    /// Aerodynamic drag of eq. (9).
    pub aero: AeroParams,
    /// Traction battery.
    pub battery: BatteryParams,
}

/// One wheel: which URDF joints it is, and what drives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelParams {
    /// Name of the URDF `continuous` (or `revolute`) joint the wheel spins on.
    pub joint: String,
    /// Name of the URDF `revolute` steering joint above it, if any (held at 0 for now).
    #[serde(default)]
    pub steer_joint: Option<String>,
    /// Gear ratio G_i = ω_m / ω_w of eq. (1), dimensionless (default 1).
    #[serde(default = "one")]
    pub gear_ratio: f64,
    /// Name of the motor in `[motors]`; absent for an undriven wheel.
    #[serde(default)]
    pub motor: Option<String>,
    /// Name of the tyre in `[tyres]`.
    pub tyre: String,
}

fn one() -> f64 {
    1.0
}

/// Aerodynamic drag, F = ½ σ C_D A_F v|v| (eq. 9), applied at the centre of gravity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroParams {
    /// Frontal area A_F, m².
    pub frontal_area_m2: f64,
    /// Drag coefficient C_D, dimensionless.
    pub drag_coefficient: f64,
    /// Air density σ, kg/m³.
    pub air_density_kgpm3: f64,
}

impl AeroParams {
    /// The drag force ½ σ C_D A_F v|v|, N, opposing `speed_mps`.
    pub fn drag_force_n(&self, speed_mps: f64) -> f64 {
        0.5 * self.air_density_kgpm3
            * self.drag_coefficient
            * self.frontal_area_m2
            * speed_mps
            * speed_mps.abs()
    }

    fn validate(&self) -> Result<(), FieldError> {
        check_non_negative("aero.frontal_area_m2", self.frontal_area_m2)?;
        check_non_negative("aero.drag_coefficient", self.drag_coefficient)?;
        check_non_negative("aero.air_density_kgpm3", self.air_density_kgpm3)
    }
}

impl VehicleParams {
    /// Reads and validates a parameter file, after applying `key=value` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, VehicleError> {
        let text = std::fs::read_to_string(path).map_err(|source| VehicleError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let parse_err = |message: String| VehicleError::Parse {
            file: path.to_path_buf(),
            message,
        };
        let params: Self = if overrides.is_empty() {
            toml::from_str(&text).map_err(|e| parse_err(toml_error_message(&text, &e)))?
        } else {
            let mut table: toml::Table =
                toml::from_str(&text).map_err(|e| parse_err(toml_error_message(&text, &e)))?;
            for assignment in overrides {
                crate::apply_toml_override(&mut table, assignment)
                    .map_err(|reason| parse_err(format!("override `{assignment}`: {reason}")))?;
            }
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    parse_err(format!(
                        "after overrides {overrides:?}: {}",
                        e.message().replace('\n', " ")
                    ))
                })?
        };
        params.validate().map_err(|e| e.in_file(path))?;
        Ok(params)
    }

    /// Checks every value and every cross-reference between tables.
    pub fn validate(&self) -> Result<(), FieldError> {
        check_positive("gravity_mps2", self.gravity_mps2)?;
        if self.wheels.is_empty() {
            return Err(FieldError::new(
                "wheels",
                "[]",
                "at least one wheel is needed",
            ));
        }
        for (name, motor) in &self.motors {
            motor
                .validate()
                .map_err(|e| e.prefixed(&format!("motors.{name}")))?;
        }
        for (name, tyre) in &self.tyres {
            let prefix = format!("tyres.{name}");
            tyre.validate(&prefix).map_err(|e| match e {
                evsim_tyre::TyreError::Invalid {
                    field,
                    value,
                    reason,
                } => FieldError::new(field, value, reason),
            })?;
        }
        for (i, w) in self.wheels.iter().enumerate() {
            let at = format!("wheels[{}]", i + 1);
            check_positive(&format!("{at}.gear_ratio"), w.gear_ratio)?;
            if let Some(m) = &w.motor
                && !self.motors.contains_key(m)
            {
                return Err(FieldError::new(
                    format!("{at}.motor"),
                    format!("\"{m}\""),
                    format!("no such motor; defined: {}", keys(&self.motors)),
                ));
            }
            if !self.tyres.contains_key(&w.tyre) {
                return Err(FieldError::new(
                    format!("{at}.tyre"),
                    format!("\"{}\"", w.tyre),
                    format!("no such tyre; defined: {}", keys(&self.tyres)),
                ));
            }
            if self.wheels[..i].iter().any(|o| o.joint == w.joint) {
                return Err(FieldError::new(
                    format!("{at}.joint"),
                    format!("\"{}\"", w.joint),
                    "used by two wheels",
                ));
            }
        }
        self.aero.validate()?;
        self.battery.validate()
    }
}

fn keys<V>(map: &BTreeMap<String, V>) -> String {
    if map.is_empty() {
        return "none".into();
    }
    map.keys().cloned().collect::<Vec<_>>().join(", ")
}

/// One line for a TOML error: `line L, column C: message`.
pub fn toml_error_message(text: &str, err: &toml::de::Error) -> String {
    let message = err.message().replace('\n', " ");
    match err.span() {
        Some(span) => {
            let before = &text[..span.start.min(text.len())];
            let line = before.matches('\n').count() + 1;
            let column = before.len() - before.rfind('\n').map_or(0, |p| p + 1) + 1;
            format!("line {line}, column {column}: {message}")
        }
        None => message,
    }
}
