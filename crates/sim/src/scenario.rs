//! Scenario files: which vehicle, what speed reference, what road, which controller.
//! Paths inside a scenario are relative to the scenario file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::controller::ControllerConfig;
use crate::error::SimError;
use crate::world::PhysicsSettings;

fn default_period() -> f64 {
    0.001
}
fn default_log_every() -> f64 {
    0.01
}

/// A scenario as written in its TOML file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Human-readable name (default: the file stem).
    #[serde(default)]
    pub name: Option<String>,
    /// The vehicle URDF, relative to the scenario file.
    pub vehicle: PathBuf,
    /// Its parameter file (default: the URDF path with extension `.toml`).
    #[serde(default)]
    pub params: Option<PathBuf>,
    /// `key=value` overrides of the parameter file, e.g. `"motors.rear.power_limit_w = 13000"`.
    #[serde(default)]
    pub vehicle_overrides: Vec<String>,
    /// Control period, which is also the physics step, s (default 0.001, the paper's).
    #[serde(default = "default_period")]
    pub control_period_s: f64,
    /// Simulated duration, s (default: the end of the speed reference).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Time-series logging interval, s (default 0.01). Energy is integrated every step anyway.
    #[serde(default = "default_log_every")]
    pub log_every_s: f64,
    /// Extra mass at the centre of gravity (driver, cargo), kg (default 0, as Table A1).
    #[serde(default)]
    pub payload_kg: f64,
    /// Initial forward speed with rolling wheels, m/s (default 0).
    #[serde(default)]
    pub initial_speed_mps: f64,
    /// Speed reference v_ref(t).
    pub reference: ReferenceConfig,
    /// Road friction μ.
    pub friction: FrictionConfig,
    /// The controller.
    pub controller: ControllerConfig,
    /// Physics settings.
    #[serde(default)]
    pub physics: PhysicsSettings,
}

/// Either explicit `(t_s, v_mps)` points or a drive cycle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    /// Piecewise-linear points `[[t_s, v_mps], ...]`, strictly increasing in time.
    #[serde(default)]
    pub points: Option<Vec<[f64; 2]>>,
    /// A built-in cycle name (`nedc`, `wltc_3b`, `udds`, `hwfet`, `us06`, `wmtc_all`) or the path
    /// of a CSV file with header `time_s,speed_mps`.
    #[serde(default)]
    pub cycle: Option<String>,
}

/// Base friction plus windows in time or in distance along the road; a later window wins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionConfig {
    /// Friction everywhere outside the windows.
    pub mu: f64,
    /// Windows with another friction.
    #[serde(default)]
    pub windows: Vec<FrictionWindow>,
}

/// One window: `[start_s, end_s)` in time, or `[start_m, end_m)` in road distance (world x of
/// the contact point, so the front wheels reach a patch before the rear one).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionWindow {
    /// Start time, s.
    #[serde(default)]
    pub start_s: Option<f64>,
    /// End time, s.
    #[serde(default)]
    pub end_s: Option<f64>,
    /// Start distance, m.
    #[serde(default)]
    pub start_m: Option<f64>,
    /// End distance, m.
    #[serde(default)]
    pub end_m: Option<f64>,
    /// Friction inside the window.
    pub mu: f64,
}

/// The compiled friction schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionSchedule {
    base: f64,
    windows: Vec<(Span, f64)>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Span {
    Time(f64, f64),
    Distance(f64, f64),
}

impl FrictionSchedule {
    /// μ at time `t_s` for a contact at road distance `x_m`.
    pub fn mu_at(&self, t_s: f64, x_m: f64) -> f64 {
        self.windows
            .iter()
            .rev()
            .find(|(span, _)| match *span {
                Span::Time(a, b) => (a..b).contains(&t_s),
                Span::Distance(a, b) => (a..b).contains(&x_m),
            })
            .map_or(self.base, |(_, mu)| *mu)
    }
}

impl FrictionConfig {
    fn compile(&self, file: &Path) -> Result<FrictionSchedule, SimError> {
        let check_mu = |field: &str, mu: f64| {
            if mu.is_finite() && mu >= 0.0 {
                Ok(())
            } else {
                Err(SimError::invalid(
                    file,
                    field,
                    mu,
                    "must be a finite number >= 0",
                ))
            }
        };
        check_mu("friction.mu", self.mu)?;
        let mut windows = Vec::with_capacity(self.windows.len());
        for (i, w) in self.windows.iter().enumerate() {
            let at = format!("friction.windows[{}]", i + 1);
            check_mu(&format!("{at}.mu"), w.mu)?;
            let span = match (w.start_s, w.end_s, w.start_m, w.end_m) {
                (Some(a), Some(b), None, None) => Span::Time(a, b),
                (None, None, Some(a), Some(b)) => Span::Distance(a, b),
                _ => {
                    return Err(SimError::invalid(
                        file,
                        at,
                        format!("{w:?}"),
                        "give either start_s and end_s, or start_m and end_m",
                    ));
                }
            };
            let (a, b) = match span {
                Span::Time(a, b) | Span::Distance(a, b) => (a, b),
            };
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(SimError::invalid(
                    file,
                    at,
                    format!("[{a}, {b})"),
                    "needs start < end",
                ));
            }
            windows.push((span, w.mu));
        }
        Ok(FrictionSchedule {
            base: self.mu,
            windows,
        })
    }
}

/// A piecewise-linear speed reference.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedReference {
    points: Vec<(f64, f64)>,
}

impl SpeedReference {
    /// From points strictly increasing in time; `source` names the origin in errors.
    pub fn new(points: Vec<(f64, f64)>, source: &Path, field: &str) -> Result<Self, SimError> {
        if points.is_empty() {
            return Err(SimError::invalid(
                source,
                field,
                "[]",
                "needs at least one point",
            ));
        }
        for (i, (t, v)) in points.iter().enumerate() {
            if !(t.is_finite() && v.is_finite()) {
                return Err(SimError::invalid(
                    source,
                    format!("{field}[{}]", i + 1),
                    format!("({t}, {v})"),
                    "not finite",
                ));
            }
            if i > 0 && *t <= points[i - 1].0 {
                return Err(SimError::invalid(
                    source,
                    format!("{field}[{}]", i + 1),
                    format!("({t}, {v})"),
                    "times must increase strictly",
                ));
            }
        }
        Ok(Self { points })
    }

    /// v_ref(t), m/s: linear between points, held constant outside.
    pub fn speed_at(&self, t_s: f64) -> f64 {
        let i = self.points.partition_point(|(t, _)| *t <= t_s);
        if i == 0 {
            return self.points[0].1;
        }
        if i == self.points.len() {
            return self.points[i - 1].1;
        }
        let (t0, v0) = self.points[i - 1];
        let (t1, v1) = self.points[i];
        v0 + (v1 - v0) * (t_s - t0) / (t1 - t0)
    }

    /// Time of the last point, s.
    pub fn end_s(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.0)
    }

    /// Distance covered by following the reference exactly, m.
    pub fn distance_m(&self) -> f64 {
        self.points
            .windows(2)
            .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
            .sum()
    }
}

/// The built-in drive cycles (copied from `../shared/data/cycles`, see `cycles/README.md`).
pub const BUILTIN_CYCLES: [(&str, &str); 6] = [
    ("nedc", include_str!("../../../cycles/nedc.csv")),
    ("wltc_3b", include_str!("../../../cycles/wltc_3b.csv")),
    ("udds", include_str!("../../../cycles/udds.csv")),
    ("hwfet", include_str!("../../../cycles/hwfet.csv")),
    ("us06", include_str!("../../../cycles/us06.csv")),
    ("wmtc_all", include_str!("../../../cycles/wmtc_all.csv")),
];

/// Parses a `time_s,speed_mps` CSV; `file` names it in errors.
pub fn parse_cycle(text: &str, file: &Path) -> Result<SpeedReference, SimError> {
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let header = lines.next().map(|(_, l)| l.trim().replace(' ', ""));
    if header.as_deref() != Some("time_s,speed_mps") {
        return Err(SimError::Parse {
            file: file.to_path_buf(),
            message: format!(
                "line 1: header must be `time_s,speed_mps`, found `{}`",
                header.unwrap_or_default()
            ),
        });
    }
    let mut points = Vec::new();
    for (n, line) in lines {
        let bad = |what: &str| SimError::Parse {
            file: file.to_path_buf(),
            message: format!("line {}: {what}: `{line}`", n + 1),
        };
        let mut fields = line.split(',').map(str::trim);
        let (Some(t), Some(v), None) = (fields.next(), fields.next(), fields.next()) else {
            return Err(bad("expected two fields time_s,speed_mps"));
        };
        let t: f64 = t.parse().map_err(|_| bad("time_s is not a number"))?;
        let v: f64 = v.parse().map_err(|_| bad("speed_mps is not a number"))?;
        if v < 0.0 || !v.is_finite() {
            return Err(bad("speed_mps must be finite and >= 0"));
        }
        if let Some((t_prev, _)) = points.last()
            && t <= *t_prev
        {
            return Err(bad("time_s must increase strictly"));
        }
        points.push((t, v));
    }
    SpeedReference::new(points, file, "rows")
}

impl ReferenceConfig {
    fn compile(&self, file: &Path, dir: &Path) -> Result<SpeedReference, SimError> {
        match (&self.points, &self.cycle) {
            (Some(points), None) => SpeedReference::new(
                points.iter().map(|p| (p[0], p[1])).collect(),
                file,
                "reference.points",
            ),
            (None, Some(name)) => {
                if let Some((_, text)) = BUILTIN_CYCLES.iter().find(|(n, _)| n == name) {
                    return parse_cycle(text, Path::new(&format!("<built-in cycle {name}>")));
                }
                let path = dir.join(name);
                let text = std::fs::read_to_string(&path).map_err(|source| {
                    if source.kind() == std::io::ErrorKind::NotFound {
                        let names: Vec<&str> = BUILTIN_CYCLES.iter().map(|(n, _)| *n).collect();
                        SimError::invalid(
                            file,
                            "reference.cycle",
                            format!("\"{name}\""),
                            format!(
                                "neither a built-in cycle ({}) nor a file ({} not found)",
                                names.join(", "),
                                path.display()
                            ),
                        )
                    } else {
                        SimError::Io {
                            file: path.clone(),
                            source,
                        }
                    }
                })?;
                parse_cycle(&text, &path)
            }
            _ => Err(SimError::invalid(
                file,
                "reference",
                "",
                "give exactly one of `points` or `cycle`",
            )),
        }
    }
}

/// A scenario with its paths resolved and its schedules compiled.
#[derive(Debug, Clone)]
pub struct ResolvedScenario {
    /// The scenario file.
    pub file: PathBuf,
    /// The name.
    pub name: String,
    /// The scenario as read (with overrides applied).
    pub scenario: Scenario,
    /// Resolved URDF path.
    pub urdf: PathBuf,
    /// Resolved parameter path, if given.
    pub params: Option<PathBuf>,
    /// Speed reference.
    pub reference: SpeedReference,
    /// Friction schedule.
    pub friction: FrictionSchedule,
    /// Duration, s.
    pub duration_s: f64,
}

impl Scenario {
    /// Reads a scenario file and applies `key=value` overrides (TOML values; dotted keys).
    pub fn load(file: &Path, overrides: &[String]) -> Result<ResolvedScenario, SimError> {
        let text = std::fs::read_to_string(file).map_err(|source| SimError::Io {
            file: file.to_path_buf(),
            source,
        })?;
        Self::from_str_at(&text, file, overrides)
    }

    /// Parses scenario text as if read from `file` (paths resolve against its folder).
    pub fn from_str_at(
        text: &str,
        file: &Path,
        overrides: &[String],
    ) -> Result<ResolvedScenario, SimError> {
        let parse_err = |message: String| SimError::Parse {
            file: file.to_path_buf(),
            message,
        };
        let scenario: Scenario = if overrides.is_empty() {
            toml::from_str(text)
                .map_err(|e| parse_err(evsim_vehicle::toml_error_message(text, &e)))?
        } else {
            let mut table: toml::Table = toml::from_str(text)
                .map_err(|e| parse_err(evsim_vehicle::toml_error_message(text, &e)))?;
            for assignment in overrides {
                evsim_vehicle::apply_toml_override(&mut table, assignment).map_err(|reason| {
                    SimError::Override {
                        assignment: assignment.clone(),
                        reason,
                    }
                })?;
            }
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| {
                    parse_err(format!("after --set: {}", e.message().replace('\n', " ")))
                })?
        };
        scenario.resolve(file)
    }

    fn resolve(self, file: &Path) -> Result<ResolvedScenario, SimError> {
        let dir = file.parent().unwrap_or(Path::new("."));
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::invalid(
                    file,
                    field,
                    v,
                    "must be a finite number > 0",
                ))
            }
        };
        positive("control_period_s", self.control_period_s)?;
        positive("log_every_s", self.log_every_s)?;
        if self.log_every_s < self.control_period_s {
            return Err(SimError::invalid(
                file,
                "log_every_s",
                self.log_every_s,
                "must be >= control_period_s",
            ));
        }
        if !(self.payload_kg.is_finite() && self.payload_kg >= 0.0) {
            return Err(SimError::invalid(
                file,
                "payload_kg",
                self.payload_kg,
                "must be a finite number >= 0",
            ));
        }
        if !self.initial_speed_mps.is_finite() {
            return Err(SimError::invalid(
                file,
                "initial_speed_mps",
                self.initial_speed_mps,
                "not finite",
            ));
        }
        if self.physics.solver_iterations == Some(0) {
            return Err(SimError::invalid(
                file,
                "physics.solver_iterations",
                0,
                "must be >= 1",
            ));
        }
        if self.physics.substeps == 0 {
            return Err(SimError::invalid(
                file,
                "physics.substeps",
                0,
                "must be >= 1",
            ));
        }
        self.controller.validate(file)?;
        let reference = self.reference.compile(file, dir)?;
        let friction = self.friction.compile(file)?;
        let duration_s = self.duration_s.unwrap_or(reference.end_s());
        positive("duration_s", duration_s)?;
        let name = self.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map_or("scenario".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(ResolvedScenario {
            file: file.to_path_buf(),
            name,
            urdf: dir.join(&self.vehicle),
            params: self.params.as_ref().map(|p| dir.join(p)),
            reference,
            friction,
            duration_s,
            scenario: self,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> PathBuf {
        PathBuf::from("test.toml")
    }

    #[test]
    fn friction_windows_in_time_and_distance_later_wins() {
        let cfg: FrictionConfig = match toml::from_str(
            "mu = 0.8\n[[windows]]\nstart_s = 10.0\nend_s = 20.0\nmu = 0.25\n\
             [[windows]]\nstart_m = 100.0\nend_m = 150.0\nmu = 0.1\n",
        ) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        let f = match cfg.compile(&file()) {
            Ok(f) => f,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(f.mu_at(5.0, 0.0), 0.8);
        assert_eq!(f.mu_at(10.0, 0.0), 0.25);
        assert_eq!(f.mu_at(19.999, 0.0), 0.25);
        assert_eq!(f.mu_at(20.0, 0.0), 0.8);
        assert_eq!(f.mu_at(5.0, 120.0), 0.1);
        // Both windows apply: the later one wins.
        assert_eq!(f.mu_at(15.0, 120.0), 0.1);
        let bad: FrictionConfig =
            match toml::from_str("mu = 0.8\n[[windows]]\nstart_s = 1.0\nend_m = 2.0\nmu = 0.1\n") {
                Ok(c) => c,
                Err(e) => panic!("{e}"),
            };
        assert!(bad.compile(&file()).is_err());
    }

    #[test]
    fn reference_interpolates_and_holds() {
        let r =
            match SpeedReference::new(vec![(0.0, 0.0), (10.0, 10.0), (20.0, 10.0)], &file(), "p") {
                Ok(r) => r,
                Err(e) => panic!("{e}"),
            };
        assert_eq!(r.speed_at(-1.0), 0.0);
        assert!((r.speed_at(2.5) - 2.5).abs() < 1e-12);
        assert_eq!(r.speed_at(15.0), 10.0);
        assert_eq!(r.speed_at(99.0), 10.0);
        assert_eq!(r.end_s(), 20.0);
        assert!((r.distance_m() - 150.0).abs() < 1e-12);
        assert!(SpeedReference::new(vec![(0.0, 0.0), (0.0, 1.0)], &file(), "p").is_err());
    }

    #[test]
    fn builtin_cycles_match_their_documented_length() {
        // cycles/README.md: NEDC 1180 s, 11.03 km, 120 km/h top speed.
        let nedc = match parse_cycle(BUILTIN_CYCLES[0].1, Path::new("nedc")) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        assert_eq!(nedc.end_s(), 1180.0);
        assert!(
            (nedc.distance_m() / 11_030.0 - 1.0).abs() < 0.005,
            "{}",
            nedc.distance_m()
        );
        assert!((nedc.speed_at(1120.0) * 3.6 - 120.0).abs() < 0.01);
        for (name, text) in BUILTIN_CYCLES {
            assert!(parse_cycle(text, Path::new(name)).is_ok(), "{name}");
        }
    }

    #[test]
    fn cycle_rows_are_checked() {
        let err = |text: &str| match parse_cycle(text, Path::new("c.csv")) {
            Ok(_) => String::new(),
            Err(e) => e.to_string(),
        };
        assert!(err("t,v\n0,0\n").contains("header"));
        assert!(err("time_s,speed_mps\n0,0\n1\n").contains("line 3"));
        assert!(err("time_s,speed_mps\n0,0\n0,1\n").contains("increase"));
        assert!(err("time_s,speed_mps\n0,-1\n").contains(">= 0"));
    }
}
