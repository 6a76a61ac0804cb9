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

/// Longest chain of `extends` files followed; a longer one is taken for a cycle.
const MAX_EXTENDS_DEPTH: usize = 8;

fn read_table(path: &Path) -> Result<(String, toml::Table), VehicleError> {
    let text = std::fs::read_to_string(path).map_err(|source| VehicleError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let table = toml::from_str(&text).map_err(|e| VehicleError::Parse {
        file: path.to_path_buf(),
        message: toml_error_message(&text, &e),
    })?;
    Ok((text, table))
}

/// `table`, read from `path`, merged over the file its top-level `extends` key names (relative
/// to `path`), recursively.
fn with_bases(
    path: &Path,
    mut table: toml::Table,
    depth: usize,
) -> Result<toml::Table, VehicleError> {
    let Some(base) = table.remove("extends") else {
        return Ok(table);
    };
    let invalid = |reason: &str| VehicleError::Invalid {
        file: path.to_path_buf(),
        field: "extends".into(),
        value: base.to_string(),
        reason: reason.into(),
    };
    let Some(name) = base.as_str() else {
        return Err(invalid("must be the file name of another parameter file"));
    };
    if depth >= MAX_EXTENDS_DEPTH {
        return Err(invalid(
            "the chain of `extends` files is too deep (a cycle?)",
        ));
    }
    let base_path = path.parent().unwrap_or(Path::new(".")).join(name);
    let (_, base_table) = read_table(&base_path)?;
    let mut merged = with_bases(&base_path, base_table, depth + 1)?;
    merge_tables(&mut merged, table);
    Ok(merged)
}

/// Merges `top` over `base`: tables merge key by key; values and arrays (such as `wheels`) are
/// replaced whole.
fn merge_tables(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => merge_tables(b, t),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl VehicleParams {
    /// Reads and validates a parameter file, after merging it over the file its `extends` key
    /// names (if any: tables merge key by key, anything else is replaced) and applying
    /// `key=value` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, VehicleError> {
        let (text, table) = read_table(path)?;
        let parse_err = |message: String| VehicleError::Parse {
            file: path.to_path_buf(),
            message,
        };
        let params: Self = if overrides.is_empty() && !table.contains_key("extends") {
            // Deserialised from the text itself, so that errors carry line numbers.
            toml::from_str(&text).map_err(|e| parse_err(toml_error_message(&text, &e)))?
        } else {
            let mut table = with_bases(path, table, 0)?;
            for assignment in overrides {
                crate::apply_toml_override(&mut table, assignment)
                    .map_err(|reason| parse_err(format!("override `{assignment}`: {reason}")))?;
            }
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    parse_err(format!(
                        "after `extends` and overrides {overrides:?}: {}",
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

#[cfg(test)]
mod tests {
    use super::*;

    fn models() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
    }

    /// Writes `text` to a fresh file in the system's temp dir and returns its path.
    fn temp_file(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("evsim-params-{}", std::process::id()));
        if let Err(e) = std::fs::create_dir_all(&dir) {
            panic!("{e}");
        }
        let path = dir.join(name);
        if let Err(e) = std::fs::write(&path, text) {
            panic!("{e}");
        }
        path
    }

    fn load(path: &Path, overrides: &[String]) -> VehicleParams {
        VehicleParams::load(path, overrides).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn extends_merges_tables_and_replaces_the_wheel_list() {
        let base = load(&models().join("three_wheel_ev.toml"), &[]);
        let four = load(&models().join("four_wheel_ev.toml"), &[]);
        assert_eq!(four.wheels.len(), 4);
        assert_eq!(four.wheels[3].joint, "spin_rr");
        assert_eq!((&four.motors, &four.tyres), (&base.motors, &base.tyres));
        assert_eq!((four.aero, &four.battery), (base.aero, &base.battery));

        // One field of a table replaced, the rest of the table kept; overrides apply last.
        let base_path = models().join("three_wheel_ev.toml");
        let text = format!(
            "extends = {:?}\n[battery]\ncapacity_ah = 80.0\n",
            base_path.display().to_string()
        );
        let derived = temp_file("derived.toml", &text);
        let p = load(&derived, &["battery.initial_soc=0.5".into()]);
        assert_eq!(p.battery.capacity_ah, 80.0);
        assert_eq!(p.battery.initial_soc, 0.5);
        assert_eq!(
            p.battery.internal_resistance_ohm,
            base.battery.internal_resistance_ohm
        );
        assert_eq!(p.wheels, base.wheels);
    }

    #[test]
    fn a_bad_or_cyclic_extends_names_the_file_and_the_field() {
        let cyclic = temp_file("cyclic.toml", "extends = \"cyclic.toml\"\n");
        let message = match VehicleParams::load(&cyclic, &[]) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("a cycle was accepted"),
        };
        assert!(
            message.contains("cyclic.toml") && message.contains("`extends`"),
            "{message}"
        );
        let number = temp_file("number.toml", "extends = 3\n");
        assert!(VehicleParams::load(&number, &[]).is_err());
        let missing = temp_file("missing.toml", "extends = \"nowhere.toml\"\n");
        let message = match VehicleParams::load(&missing, &[]) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("a missing base was accepted"),
        };
        assert!(message.contains("nowhere.toml"), "{message}");
    }
}
