//! The parameter file that sits beside a URDF (`models/<name>.toml`): what URDF cannot say.
//! Every field carries its unit in its name; unknown fields are an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use evsim_tyre::TyreParams;
use serde::{Deserialize, Serialize};

use crate::battery::BatteryParams;
use crate::brake::BrakeParams;
use crate::error::{FieldError, VehicleError, check_non_negative, check_positive};
use crate::motor::PmsmParams;
use crate::suspension::SuspensionParams;

fn default_gravity() -> f64 {
    9.81
}

/// Which axis of the URDF's root link points forward (REP 103 says +x).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum ForwardAxis {
    /// The root link's +x (REP 103).
    #[default]
    #[serde(rename = "+x")]
    PlusX,
    /// Its −x.
    #[serde(rename = "-x")]
    MinusX,
    /// Its +y.
    #[serde(rename = "+y")]
    PlusY,
    /// Its −y.
    #[serde(rename = "-y")]
    MinusY,
}

impl ForwardAxis {
    /// Yaw of the root link's frame in the chassis frame (whose +x is forward), rad.
    pub fn root_yaw_rad(self) -> f64 {
        use std::f64::consts::{FRAC_PI_2, PI};
        match self {
            Self::PlusX => 0.0,
            Self::MinusX => PI,
            Self::PlusY => -FRAC_PI_2,
            Self::MinusY => FRAC_PI_2,
        }
    }

    /// As written in a parameter file.
    pub fn name(self) -> &'static str {
        match self {
            Self::PlusX => "+x",
            Self::MinusX => "-x",
            Self::PlusY => "+y",
            Self::MinusY => "-y",
        }
    }
}

/// The whole parameter file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Gravitational acceleration, m/s² (default 9.81), along −z.
    #[serde(default = "default_gravity")]
    pub gravity_mps2: f64,
    /// The root link's axis that points forward: `"+x"` (default, REP 103), `"-x"`, `"+y"`,
    /// `"-y"`. The chassis frame is the root link's turned so that this axis is its +x.
    #[serde(default)]
    pub forward_axis: ForwardAxis,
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
    /// Friction brakes (none: only the motors brake, as in the paper).
    #[serde(default)]
    pub brakes: Option<BrakeParams>,
    /// Suspension designs by name, each holding the wheels its `joints` name (none: every
    /// wheel is rigid on the chassis, as in the paper's model).
    #[serde(default)]
    pub suspension: BTreeMap<String, SuspensionParams>,
    /// Notes from reading the tyres' `.tir` files (ignored sections), each naming its file.
    #[serde(skip)]
    pub notes: Vec<String>,
}

/// One wheel: which URDF joints it is, and what drives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelParams {
    /// Name of the URDF `continuous` joint the wheel spins on.
    pub joint: String,
    /// Name of the URDF steering joint above it (`revolute`, or `continuous` with limits), if
    /// any (turned by a driver; rigid at 0 without one).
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
    /// Wheel radius r in m; default: from the wheel link's cylinder, sphere or mesh.
    #[serde(default)]
    pub radius_m: Option<f64>,
    /// This wheel's brake torque per pressure, N m/bar (default: `[brakes]`'s front or rear
    /// gain, by the wheel's side of the COG).
    #[serde(default)]
    pub brake_torque_per_bar_nm: Option<f64>,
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

/// One parameter file as written, before merging.
struct Layer {
    path: PathBuf,
    text: String,
    table: toml::Table,
}

impl Layer {
    fn read(path: &Path) -> Result<Self, VehicleError> {
        let text = std::fs::read_to_string(path).map_err(|source| VehicleError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let table = toml::from_str(&text).map_err(|e| VehicleError::Parse {
            file: path.to_path_buf(),
            message: toml_error_message(&text, &e),
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
            table,
        })
    }
}

/// The files a parameter file is made of: itself, then the file its top-level `extends` key
/// names (relative to it), then that file's, and so on.
fn layers(top: Layer) -> Result<Vec<Layer>, VehicleError> {
    let mut layers = vec![top];
    let mut seen = Vec::new();
    loop {
        let current = &layers[layers.len() - 1];
        seen.push(std::fs::canonicalize(&current.path).unwrap_or_else(|_| current.path.clone()));
        let Some(base) = current.table.get("extends") else {
            return Ok(layers);
        };
        let invalid = |reason: String| VehicleError::Invalid {
            file: current.path.clone(),
            field: "extends".into(),
            value: base.to_string(),
            reason,
        };
        let Some(name) = base.as_str() else {
            return Err(invalid(
                "must be the file name of another parameter file".into(),
            ));
        };
        let base_path = current.path.parent().unwrap_or(Path::new(".")).join(name);
        let canonical = std::fs::canonicalize(&base_path)
            .map_err(|e| invalid(format!("cannot read {}: {e}", base_path.display())))?;
        if seen.contains(&canonical) {
            return Err(invalid(format!(
                "{} is already in the chain of extended files (a cycle)",
                base_path.display()
            )));
        }
        layers.push(Layer::read(&base_path)?);
    }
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

/// Whether a table sets the value at a dotted field path (`battery.capacity_ah`,
/// `wheels[2].motor`): true once the path reaches a value that is not a table.
fn sets(table: &toml::Table, field: &str) -> bool {
    let mut node = table;
    for part in field.split('.') {
        let key = part.split('[').next().unwrap_or(part);
        match node.get(key) {
            Some(toml::Value::Table(t)) => node = t,
            Some(_) => return true,
            None => return false,
        }
    }
    true
}

/// Whether a parameter file's table names a `.tir` file for one of its tyres.
fn names_tir(table: &toml::Table) -> bool {
    table
        .get("tyres")
        .and_then(toml::Value::as_table)
        .is_some_and(|tyres| {
            tyres
                .values()
                .any(|t| t.as_table().is_some_and(|t| t.contains_key("tir")))
        })
}

/// Reads the `.tir` file of every `[tyres.NAME]` with a `tir` key into its `magic_formula`
/// table (see [`TyreParams`]). The path is relative to the parameter file that names it (the
/// first file given when an override set it). Records (tyre name, file) in `files` and the
/// reader's notes in `notes`.
fn read_tir_files(
    merged: &mut toml::Table,
    layers: &[Layer],
    files: &mut Vec<(String, PathBuf)>,
    notes: &mut Vec<String>,
) -> Result<(), VehicleError> {
    let Some(tyres) = merged.get_mut("tyres").and_then(toml::Value::as_table_mut) else {
        return Ok(());
    };
    for (name, tyre) in tyres.iter_mut() {
        let Some(tyre) = tyre.as_table_mut() else {
            continue;
        };
        let Some(tir) = tyre.get("tir") else {
            continue;
        };
        let field = format!("tyres.{name}.tir");
        let holder = layers
            .iter()
            .find(|l| sets(&l.table, &field))
            .unwrap_or(&layers[0]);
        let invalid = |reason: String| VehicleError::Invalid {
            file: holder.path.clone(),
            field: field.clone(),
            value: tir.to_string(),
            reason,
        };
        let Some(relative) = tir.as_str() else {
            return Err(invalid("must be the file name of a .tir file".into()));
        };
        if tyre.contains_key("magic_formula") {
            return Err(invalid(
                "give `tir` or inline `magic_formula` coefficients, not both".into(),
            ));
        }
        let file = holder
            .path
            .parent()
            .unwrap_or(Path::new("."))
            .join(relative);
        let text = std::fs::read_to_string(&file).map_err(|source| VehicleError::Io {
            file: file.clone(),
            source,
        })?;
        let (coefficients, tir_notes) =
            evsim_tyre::MfCoefficients::from_tir(&text).map_err(|e| VehicleError::Parse {
                file: file.clone(),
                message: format!("{e} (the tyre `{name}`)"),
            })?;
        let value = toml::Value::try_from(&coefficients).map_err(|e| VehicleError::Parse {
            file: file.clone(),
            message: e.to_string(),
        })?;
        tyre.insert("magic_formula".into(), value);
        let mut tir_notes = tir_notes;
        if tyre.get("symmetric").and_then(toml::Value::as_bool) != Some(true) {
            // The file's TYRESIDE is not mirrored for the other side of the vehicle.
            tir_notes.push(format!(
                "the tyre `{name}` applies the file's left-right asymmetric terms (conicity, ply steer) unmirrored to every wheel, so a vehicle with it on both sides pulls; `symmetric = true` drops them"
            ));
        }
        for note in tir_notes {
            let note = format!("{}: {note}", file.display());
            if !notes.contains(&note) {
                notes.push(note);
            }
        }
        files.push((name.clone(), file));
    }
    Ok(())
}

impl VehicleParams {
    /// Reads and validates a parameter file, after merging it over the file its `extends` key
    /// names (if any: tables merge key by key, anything else is replaced) and applying
    /// `key=value` overrides, then reading the tyres' `.tir` files. An error names the file of
    /// the chain (or the `.tir` file) the offending value is in.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Self, VehicleError> {
        let top = Layer::read(path)?;
        let parse_err = |message: String| VehicleError::Parse {
            file: path.to_path_buf(),
            message,
        };
        if overrides.is_empty() && !top.table.contains_key("extends") && !names_tir(&top.table) {
            // Deserialised from the text itself, so that errors carry line numbers.
            let params: Self = toml::from_str(&top.text)
                .map_err(|e| parse_err(toml_error_message(&top.text, &e)))?;
            params.validate().map_err(|e| e.in_file(path))?;
            return Ok(params);
        }
        let layers = layers(top)?;
        let mut merged = toml::Table::new();
        for layer in layers.iter().rev() {
            merge_tables(&mut merged, layer.table.clone());
        }
        merged.remove("extends");
        let mut notes = Vec::new();
        let mut tir_files = Vec::new();
        for assignment in overrides {
            if assignment.split('=').next().map(str::trim) == Some("extends") {
                return Err(parse_err(format!(
                    "override `{assignment}`: `extends` can only be given in the file"
                )));
            }
            crate::apply_toml_override(&mut merged, assignment)
                .map_err(|reason| parse_err(format!("override `{assignment}`: {reason}")))?;
        }
        read_tir_files(&mut merged, &layers, &mut tir_files, &mut notes)?;
        let mut params: Self =
            toml::Value::Table(merged)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    let message = e.message().replace('\n', " ");
                    // A file whose own text fails with the same message holds the error: report it
                    // there, with its line (missing fields are expected in a file that extends another).
                    layers
                        .iter()
                        .find_map(|l| match toml::from_str::<Self>(&l.text) {
                            Err(own) if own.message().replace('\n', " ") == message => {
                                Some(VehicleError::Parse {
                                    file: l.path.clone(),
                                    message: toml_error_message(&l.text, &own),
                                })
                            }
                            _ => None,
                        })
                        .unwrap_or_else(|| {
                            let files: Vec<String> = layers
                                .iter()
                                .map(|l| l.path.display().to_string())
                                .collect();
                            let with = if overrides.is_empty() {
                                String::new()
                            } else {
                                format!(" and the overrides {overrides:?}")
                            };
                            parse_err(format!(
                                "{message} (after merging {}{with})",
                                files.join(" over ")
                            ))
                        })
                })?;
        params.notes = notes;
        params.validate().map_err(|e| {
            // A coefficient of a `.tir` file: that file.
            if let Some((_, tir)) = tir_files
                .iter()
                .find(|(name, _)| e.field.starts_with(&format!("tyres.{name}.magic_formula")))
            {
                return e.in_file(tir);
            }
            if let Some(assignment) = crate::override_setting(overrides, &e.field) {
                return VehicleError::Override {
                    assignment: assignment.to_string(),
                    reason: e.to_string(),
                };
            }
            let file = layers
                .iter()
                .find(|l| sets(&l.table, &e.field))
                .map_or(path, |l| l.path.as_path());
            e.in_file(file)
        })?;
        Ok(params)
    }

    /// Checks every value and every cross-reference between tables.
    pub fn validate(&self) -> Result<(), FieldError> {
        check_positive("gravity_mps2", self.gravity_mps2)?;
        if let Some(b) = &self.brakes {
            b.validate()?;
        }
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
            tyre.validate(&prefix)?;
        }
        for (i, w) in self.wheels.iter().enumerate() {
            let at = format!("wheels[{}]", i + 1);
            check_positive(&format!("{at}.gear_ratio"), w.gear_ratio)?;
            if let Some(r) = w.radius_m {
                check_positive(&format!("{at}.radius_m"), r)?;
            }
            if let Some(g) = w.brake_torque_per_bar_nm {
                if self.brakes.is_none() {
                    return Err(FieldError::new(
                        format!("{at}.brake_torque_per_bar_nm"),
                        g,
                        "there is no [brakes] table for it to refine",
                    ));
                }
                check_positive(&format!("{at}.brake_torque_per_bar_nm"), g)?;
            }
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
        self.validate_suspension()?;
        self.aero.validate()?;
        self.battery.validate().map_err(|e| e.prefixed("battery"))
    }
}

impl VehicleParams {
    /// Each `[suspension.NAME]`'s values, and that no joint is in two groups.
    fn validate_suspension(&self) -> Result<(), FieldError> {
        let mut seen: Vec<&str> = Vec::new();
        for (name, s) in &self.suspension {
            s.validate(name)?;
            for joint in &s.joints {
                // Whether it names a wheel or a URDF joint is checked against the URDF.
                if seen.contains(&joint.as_str()) {
                    return Err(FieldError::new(
                        format!("suspension.{name}.joints"),
                        format!("\"{joint}\""),
                        "the wheel is already in another suspension group",
                    ));
                }
                seen.push(joint);
            }
        }
        Ok(())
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

    fn models() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
    }

    /// A fresh folder in the system's temp dir, removed when dropped.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(name: &str) -> Self {
            let dir = std::env::temp_dir().join(format!("evsim-{name}-{}", std::process::id()));
            if let Err(e) = std::fs::create_dir_all(&dir) {
                panic!("{e}");
            }
            Self(dir)
        }

        fn file(&self, name: &str, text: &str) -> PathBuf {
            let path = self.0.join(name);
            if let Err(e) = std::fs::write(&path, text) {
                panic!("{e}");
            }
            path
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn load(path: &Path, overrides: &[String]) -> VehicleParams {
        VehicleParams::load(path, overrides).unwrap_or_else(|e| panic!("{e}"))
    }

    fn error(path: &Path) -> String {
        match VehicleParams::load(path, &[]) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{} was accepted", path.display()),
        }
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
        let dir = TempDir::new("extends");
        let text = format!(
            "extends = {:?}\n[battery]\ncapacity_ah = 80.0\n",
            models().join("three_wheel_ev.toml").display().to_string()
        );
        let derived = dir.file("derived.toml", &text);
        let p = load(&derived, &["battery.initial_soc=0.5".into()]);
        assert_eq!(p.battery.capacity_ah, 80.0);
        assert_eq!(p.battery.initial_soc, 0.5);
        assert_eq!(
            p.battery.internal_resistance_ohm,
            base.battery.internal_resistance_ohm
        );
        assert_eq!(p.wheels, base.wheels);
        assert!(VehicleParams::load(&derived, &["extends=\"x.toml\"".into()]).is_err());
    }

    #[test]
    fn extends_errors_name_the_file_that_holds_the_value() {
        let dir = TempDir::new("extends-errors");
        let good = std::fs::read_to_string(models().join("three_wheel_ev.toml"))
            .unwrap_or_else(|e| panic!("{e}"));
        dir.file(
            "bad_value.toml",
            &good.replace("capacity_ah = 60.0", "capacity_ah = -60.0"),
        );
        dir.file(
            "typo.toml",
            &good.replace("capacity_ah = 60.0", "capacty_ah = 60.0"),
        );
        dir.file("good.toml", &good);
        let cases = [
            // A bad value or an unknown field in the base file: the base file, with the line.
            (
                "extends = \"bad_value.toml\"\n",
                "bad_value.toml: field `battery.capacity_ah` = -60",
            ),
            ("extends = \"typo.toml\"\n", "unknown field `capacty_ah`"),
            // The same in the derived file: the derived file.
            (
                "extends = \"good.toml\"\n[battery]\ncapacity_ah = \"x\"\n",
                "derived.toml: line 3, column 15: invalid type",
            ),
            (
                "extends = \"good.toml\"\n[battery]\ncapacity_ah = -1.0\n",
                "derived.toml: field `battery.capacity_ah` = -1",
            ),
            // A bad `extends` itself: the file that says it.
            (
                "extends = \"nowhere.toml\"\n",
                "derived.toml: field `extends` = \"nowhere.toml\": cannot read",
            ),
            (
                "extends = \"derived.toml\"\n",
                "derived.toml: field `extends` = \"derived.toml\"",
            ),
            ("extends = 3\n", "derived.toml: field `extends` = 3"),
        ];
        for (text, expected) in cases {
            let message = error(&dir.file("derived.toml", text));
            assert!(message.contains(expected), "{text}: {message}");
        }
        let message = error(&dir.file("derived.toml", "extends = \"typo.toml\"\n"));
        assert!(message.contains("typo.toml: line "), "{message}");
    }

    #[test]
    fn the_magic_formula_preset_reads_its_tir_file() {
        let p = load(&models().join("three_wheel_ev_mf.toml"), &[]);
        let base = load(&models().join("three_wheel_ev.toml"), &[]);
        assert_eq!(
            (p.aero, &p.battery, &p.motors),
            (base.aero, &base.battery, &base.motors)
        );
        let tyre = |name: &str| match &p.tyres[name].curves {
            evsim_tyre::TyreCurves::MagicFormula(mf) => mf.as_ref().clone(),
            other => panic!("{other:?}"),
        };
        let (front, rear) = (tyre("mf_front"), tyre("mf_rear"));
        assert_eq!(
            front.source.as_deref(),
            Some("tyres/chrono_mf_185_80R14.tir")
        );
        assert_eq!(front.coefficients.scaling.lfzo, 0.27);
        assert_eq!(rear.coefficients.scaling.lfzo, 0.6);
        assert_eq!(front.coefficients.unloaded_radius_m, 0.27);
        assert_eq!(front.coefficients.lateral.pky1, -12.536);
        assert_eq!(front.coefficients.lateral.phy1, 0.0);
        // One note per ignored section of the file, not one per tyre that reads it.
        assert_eq!(p.notes.len(), 4, "{:?}", p.notes);
        assert!(p.notes[0].contains("chrono_mf_185_80R14.tir: section ["));
        // The evsim-side fields keep the paper tyre's values.
        let paper = &base.tyres["road"];
        assert_eq!(
            p.tyres["mf_front"].radial_stiffness_n_per_m,
            paper.radial_stiffness_n_per_m
        );
        // Understeer: per N of static load (front 1038.8 N, rear 1355.8 N) the rear tyre is
        // stiffer in cornering than the front one.
        let per_load =
            |name: &str, z: f64| p.tyres[name].cornering_stiffness_n_per_rad(z, 0.807) / z;
        let (f, r) = (per_load("mf_front", 1038.8), per_load("mf_rear", 1355.8));
        assert!(f > 11.0 && f < 13.0 && r > 14.5 && r < 16.0, "{f} {r}");
        // The paper's tyre: exactly B C = 13 per rad of μ Z on every wheel (neutral steer).
        assert_eq!(paper.cornering_stiffness_n_per_rad(1000.0, 1.0), 13_000.0);
    }

    #[test]
    fn tir_errors_name_the_file_and_the_coefficient() {
        let dir = TempDir::new("tir");
        let tir = std::fs::read_to_string(models().join("tyres/chrono_mf_185_80R14.tir"))
            .unwrap_or_else(|e| panic!("{e}"));
        std::fs::create_dir_all(dir.0.join("sub")).unwrap_or_else(|e| panic!("{e}"));
        dir.file("sub/good.tir", &tir);
        dir.file("sub/no_pky2.tir", &tir.replace("PKY2 ", "PKY9 "));
        dir.file("sub/mm.tir", &tir.replace("'meter'", "'mm'"));
        dir.file("sub/bad_pky1.tir", &tir.replace("-12.536", "12.536"));
        let base = models().join("three_wheel_ev_mf.toml");
        let derived = |tir: &str| {
            format!(
                "extends = {:?}\n[tyres.mf_front]\ntir = {tir:?}\n",
                base.display().to_string()
            )
        };
        // Relative to the file that names it.
        let ok = dir.file("sub/derived.toml", &derived("good.tir"));
        let p = load(&ok, &["tyres.mf_rear.mu_nominal=0.9".into()]);
        assert!(
            p.notes.iter().any(|n| n.contains("sub/good.tir")),
            "{:?}",
            p.notes
        );
        let cases = [
            (
                "no_pky2.tir",
                "no_pky2.tir: [LATERAL_COEFFICIENTS] PKY2: missing",
            ),
            ("mm.tir", "mm.tir: [UNITS] LENGTH: 'mm' is not supported"),
            (
                "bad_pky1.tir",
                "bad_pky1.tir: field `tyres.mf_front.magic_formula.lateral.PKY1` = 12.536",
            ),
            ("nowhere.tir", "nowhere.tir: cannot read file"),
        ];
        for (file, expected) in cases {
            let message = error(&dir.file("sub/derived.toml", &derived(file)));
            assert!(message.contains(expected), "{file}: {message}");
        }
        let both = format!(
            "{}[tyres.mf_front.magic_formula]\nfnomin_n = 1.0\n",
            derived("good.tir")
        );
        let message = error(&dir.file("sub/derived.toml", &both));
        assert!(message.contains("not both"), "{message}");
    }
}
