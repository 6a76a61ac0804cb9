//! Scenario files: which vehicle, what speed reference, what road, which controller.
//! Paths inside a scenario are relative to the scenario file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use evsim_control::ControllerConfig;
use evsim_control::driver::{DriverConfig, SteerSchedule};
use evsim_control::steering::SteeringConfig;
use evsim_road::{PathConfig, Region};
use evsim_vehicle::error::{check_non_negative, check_positive};
use evsim_vehicle::{FieldError, VehicleError};

use crate::error::SimError;
use crate::world::{PhysicsSettings, Surface};

/// Longest control period (and physics step), s. Over the first 200 s of Test 2 (the EMS
/// with S3) 2 and 5 ms give the energy of 1 ms to 0.05 %; at 10 ms the loop loses stability
/// and the vehicle rolls over at 11.6 s, and at 50 ms a run gave 9604 Wh.
pub const MAX_CONTROL_PERIOD_S: f64 = 0.005;
/// Shortest control period, s (a million steps per 10 s simulated).
pub const MIN_CONTROL_PERIOD_S: f64 = 1e-5;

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
    /// Folders searched first for the URDF's `package://` meshes, relative to the scenario file
    /// (then `ROS_PACKAGE_PATH` and the URDF's own folders).
    #[serde(default)]
    pub package_path: Vec<PathBuf>,
    /// Control period, which is also the physics step, s (default 0.001, the paper's).
    #[serde(default = "default_period")]
    pub control_period_s: f64,
    /// Simulated duration, s (default: the end of the speed reference).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Time-series logging interval, s (default 0.01). Energy is integrated every step anyway.
    #[serde(default = "default_log_every")]
    pub log_every_s: f64,
    /// Time-series file format: `"csv.gz"` (default), `"csv"` or `"parquet"`.
    #[serde(default)]
    pub log_format: crate::output::SeriesFormat,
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
    /// The reference path (default: the world x axis when `[start]` is given; else the line
    /// along +x through the COG of the vehicle placed with its chassis frame at the origin).
    #[serde(default)]
    pub path: Option<PathConfig>,
    /// Where on the path the vehicle starts (default: the path's start, on it, along it).
    #[serde(default)]
    pub start: Option<StartConfig>,
    /// The road plane: grade and cross slope (default flat).
    #[serde(default)]
    pub surface: Surface,
    /// The driver that steers (default: none, the steering stays at zero).
    #[serde(default)]
    pub driver: Option<DriverConfig>,
    /// The steering system between the driver and the steer joints (ratio, actuator,
    /// Ackermann; defaults in [`SteeringConfig`]).
    #[serde(default)]
    pub steering: SteeringConfig,
    /// Braking beyond the motors: blending, the brake pedal, ABS and ESC. Absent: the paper's
    /// motors-only braking, and no braking columns; present (even empty), the run logs its
    /// regenerated and friction-brake energy.
    #[serde(default)]
    pub braking: Option<evsim_control::braking::BrakingConfig>,
    /// What lies on the road plane: obstacles, an ISO 8608 random road, a heightfield (CSV or
    /// OpenCRG). Absent: the plane alone.
    #[serde(default)]
    pub road: Option<evsim_road::profile::RoadConfig>,
}

/// `[start]`: the COG's start on the path.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartConfig {
    /// Arc length along the path, m (default 0).
    #[serde(default)]
    pub s_m: f64,
    /// Offset to the left of the path, m (default 0).
    #[serde(default)]
    pub lateral_offset_m: f64,
    /// Heading relative to the path's, rad, positive to the left (default 0).
    #[serde(default)]
    pub heading_offset_rad: f64,
}

/// Explicit `(t_s, v_mps)` points, a drive cycle, or a speed profile along the path.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    /// Piecewise-linear points `[[t_s, v_mps], ...]`, strictly increasing in time.
    #[serde(default)]
    pub points: Option<Vec<[f64; 2]>>,
    /// Piecewise-linear speed over the distance travelled along the path from the start,
    /// `[[s_m, v_mps], ...]`, strictly increasing in s (needs `duration_s`).
    #[serde(default)]
    pub along_path: Option<Vec<[f64; 2]>>,
    /// A built-in cycle name (`nedc`, `wltc_3b`, `udds`, `hwfet`, `us06`, `wmtc_all`) or the path
    /// of a CSV file with header `time_s,speed_mps`.
    #[serde(default)]
    pub cycle: Option<String>,
    /// What the driver follows of a reference in time (`points` or `cycle`): `"speed"` (default,
    /// the paper's: v_ref = v(t), so a vehicle that slipped stays behind the trace) or
    /// `"position"` (the trace's position: v_ref = v(t) + k (x(t) − s), clamped to
    /// ±`max_catch_up_mps` and to ≥ 0, with x(t) the trace's distance and s the distance
    /// travelled along the path, so the driver catches up after slip as a person would).
    #[serde(default)]
    pub follow: Follow,
    /// Catch-up gain k of `follow = "position"`, 1/s (default 0.2: a distance error closes
    /// with a 5 s time constant).
    #[serde(default = "default_catch_up_gain")]
    pub catch_up_gain_per_s: f64,
    /// Largest speed correction of `follow = "position"`, m/s (default 3).
    #[serde(default = "default_max_catch_up")]
    pub max_catch_up_mps: f64,
}

/// What a driver follows of a reference in time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Follow {
    /// The trace's speed v(t).
    #[default]
    Speed,
    /// The trace's position x(t), through v(t) and a bounded correction.
    Position,
}

fn default_catch_up_gain() -> f64 {
    0.2
}

fn default_max_catch_up() -> f64 {
    3.0
}

/// Base friction plus windows in time, in world x, in arc length along the path, or over a
/// region of the road surface; a later window wins.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionConfig {
    /// Friction everywhere outside the windows.
    pub mu: f64,
    /// Windows with another friction.
    #[serde(default)]
    pub windows: Vec<FrictionWindow>,
}

/// One window: where every condition it gives holds, μ is its `mu`. Conditions:
/// `[start_s, end_s)` in time; `[start_m, end_m)` in world x of the contact point (so the front
/// wheels reach a patch before the rear one); `[start_path_m, end_path_m)` in arc length of the
/// contact point along the path; `region`, a half-plane, rectangle or polygon in world (x, y).
/// At least one condition is needed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Start arc length along the path, m.
    #[serde(default)]
    pub start_path_m: Option<f64>,
    /// End arc length along the path, m.
    #[serde(default)]
    pub end_path_m: Option<f64>,
    /// A region of the road surface, e.g. `{ half_plane = { point_m = [0, 0], normal = [0, -1] } }`
    /// (the right half: μ-split), `{ rectangle = { min_m = [x, y], max_m = [x, y] } }` or
    /// `{ polygon = { vertices_m = [[x, y], ...] } }`.
    #[serde(default)]
    pub region: Option<Region>,
    /// Friction inside the window.
    pub mu: f64,
}

/// The compiled friction map.
#[derive(Debug, Clone, PartialEq)]
pub struct FrictionMap {
    base: f64,
    windows: Vec<CompiledWindow>,
}

#[derive(Debug, Clone, PartialEq)]
struct CompiledWindow {
    time_s: Option<(f64, f64)>,
    x_m: Option<(f64, f64)>,
    path_m: Option<(f64, f64)>,
    region: Option<Region>,
    mu: f64,
}

/// Where a contact is, for the friction map.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RoadPoint {
    /// Time, s.
    pub t_s: f64,
    /// World x, m.
    pub x_m: f64,
    /// World y, m.
    pub y_m: f64,
    /// Arc length along the path, m.
    pub s_m: f64,
}

impl FrictionMap {
    /// μ at a road point: the last window that contains it, else the base.
    pub fn mu_at(&self, p: RoadPoint) -> f64 {
        let inside =
            |span: Option<(f64, f64)>, v: f64| span.is_none_or(|(a, b)| (a..b).contains(&v));
        self.windows
            .iter()
            .rev()
            .find(|w| {
                inside(w.time_s, p.t_s)
                    && inside(w.x_m, p.x_m)
                    && inside(w.path_m, p.s_m)
                    && w.region.as_ref().is_none_or(|r| r.contains(p.x_m, p.y_m))
            })
            .map_or(self.base, |w| w.mu)
    }
}

impl FrictionConfig {
    fn compile(&self, file: &Path) -> Result<FrictionMap, SimError> {
        let check_mu = |field: &str, mu: f64| {
            check_non_negative(field, mu).map_err(|e| SimError::field(file, e))
        };
        check_mu("friction.mu", self.mu)?;
        let mut windows = Vec::with_capacity(self.windows.len());
        for (i, w) in self.windows.iter().enumerate() {
            let at = format!("friction.windows[{}]", i + 1);
            check_mu(&format!("{at}.mu"), w.mu)?;
            let span =
                |start: Option<f64>, end: Option<f64>, names: (&str, &str)| match (start, end) {
                    (None, None) => Ok(None),
                    (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a < b => {
                        Ok(Some((a, b)))
                    }
                    (Some(a), Some(b)) => Err(SimError::invalid(
                        file,
                        format!("{at}.{}", names.0),
                        format!("[{a}, {b})"),
                        format!("needs finite {} < {}", names.0, names.1),
                    )),
                    _ => Err(SimError::invalid(
                        file,
                        format!("{at}.{}", if start.is_some() { names.1 } else { names.0 }),
                        "missing",
                        format!("give both {} and {}", names.0, names.1),
                    )),
                };
            if let Some(region) = &w.region {
                region
                    .validate(&format!("{at}.region"))
                    .map_err(|e| SimError::field(file, e))?;
            }
            let compiled = CompiledWindow {
                time_s: span(w.start_s, w.end_s, ("start_s", "end_s"))?,
                x_m: span(w.start_m, w.end_m, ("start_m", "end_m"))?,
                path_m: span(w.start_path_m, w.end_path_m, ("start_path_m", "end_path_m"))?,
                region: w.region.clone(),
                mu: w.mu,
            };
            if compiled.time_s.is_none()
                && compiled.x_m.is_none()
                && compiled.path_m.is_none()
                && compiled.region.is_none()
            {
                return Err(SimError::invalid(
                    file,
                    at,
                    format!("mu = {}", w.mu),
                    "give a time span (start_s, end_s), an x span (start_m, end_m), a path span (start_path_m, end_path_m) or a region",
                ));
            }
            windows.push(compiled);
        }
        Ok(FrictionMap {
            base: self.mu,
            windows,
        })
    }
}

/// A piecewise-linear speed reference.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedReference {
    points: Vec<(f64, f64)>,
    /// ∫ v dt from the first point to each point (exact for the piecewise-linear trace).
    cumulative_m: Vec<f64>,
}

impl SpeedReference {
    /// From points strictly increasing in time; `source` names the origin in errors.
    pub fn new(points: Vec<(f64, f64)>, source: &Path, field: &str) -> Result<Self, SimError> {
        // The abscissa is time (s) or distance along the path (m).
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
                    "the first coordinate (time or distance) must increase strictly",
                ));
            }
        }
        let mut cumulative_m = Vec::with_capacity(points.len());
        let mut x = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                let q = points[i - 1];
                x += 0.5 * (q.1 + p.1) * (p.0 - q.0);
            }
            cumulative_m.push(x);
        }
        Ok(Self {
            points,
            cumulative_m,
        })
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

    /// Distance covered by following the reference exactly from its first point to `t_s`, m
    /// (the speed held constant outside the points, as [`Self::speed_at`]).
    pub fn distance_at(&self, t_s: f64) -> f64 {
        let i = self.points.partition_point(|(t, _)| *t <= t_s);
        if i == 0 {
            return self.points[0].1 * (t_s - self.points[0].0);
        }
        let (t0, v0) = self.points[i - 1];
        let v = self.speed_at(t_s);
        self.cumulative_m[i - 1] + 0.5 * (v0 + v) * (t_s - t0)
    }

    /// Highest speed of the points, m/s.
    pub fn max_speed_mps(&self) -> f64 {
        self.points.iter().map(|p| p.1).fold(0.0, f64::max)
    }

    /// Time of the last point, s.
    pub fn end_s(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.0)
    }

    /// Distance covered by following the reference exactly, m.
    pub fn distance_m(&self) -> f64 {
        self.cumulative_m.last().copied().unwrap_or(0.0)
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
    let parse = |message: String| SimError::parse(file.to_path_buf(), message);
    let rows = evsim_road::table::parse_pairs(text, ["time_s", "speed_mps"]).map_err(parse)?;
    evsim_road::table::check_increasing(&rows, "time_s").map_err(parse)?;
    if let Some((n, _, v)) = rows.iter().find(|r| r.2 < 0.0) {
        return Err(parse(format!(
            "line {n}: speed_mps must be >= 0, found {v}"
        )));
    }
    SpeedReference::new(rows.iter().map(|r| (r.1, r.2)).collect(), file, "rows")
}

/// The compiled speed reference: over time, or over the distance along the path.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// v_ref(t).
    Time(SpeedReference),
    /// v_ref(s − s_start), the speed profile of a driver along the path.
    AlongPath(SpeedReference),
    /// The trace's position: v(t) + k (x(t) − s), within ±`max_correction_mps` and ≥ 0.
    Position {
        /// The trace in time.
        trace: SpeedReference,
        /// The trace's distance at t = 0, where the run starts, m.
        start_m: f64,
        /// k, 1/s.
        gain_per_s: f64,
        /// Largest correction, m/s.
        max_correction_mps: f64,
    },
}

impl Reference {
    /// v_ref at time `t_s` with `travelled_m` covered along the path since the start, m/s.
    pub fn speed_at(&self, t_s: f64, travelled_m: f64) -> f64 {
        match self {
            Self::Time(r) => r.speed_at(t_s),
            Self::AlongPath(r) => r.speed_at(travelled_m),
            Self::Position {
                trace,
                start_m,
                gain_per_s,
                max_correction_mps,
            } => {
                let behind_m = trace.distance_at(t_s) - start_m - travelled_m;
                let correction =
                    (gain_per_s * behind_m).clamp(-max_correction_mps, *max_correction_mps);
                (trace.speed_at(t_s) + correction).max(0.0)
            }
        }
    }

    /// The reference in time, if it is one (`Time` or `Position`).
    pub fn in_time(&self) -> Option<&SpeedReference> {
        match self {
            Self::Time(r) | Self::Position { trace: r, .. } => Some(r),
            Self::AlongPath(_) => None,
        }
    }
}

impl ReferenceConfig {
    fn compile(&self, file: &Path, dir: &Path) -> Result<Reference, SimError> {
        if let Some(points) = &self.along_path {
            if self.points.is_some() || self.cycle.is_some() {
                return Err(SimError::invalid(
                    file,
                    "reference.along_path",
                    format!("{points:?}"),
                    "give exactly one of `points`, `cycle` or `along_path`",
                ));
            }
            if self.follow != Follow::Speed {
                return Err(SimError::invalid(
                    file,
                    "reference.follow",
                    "\"position\"",
                    "a speed profile along the path has no position in time to follow",
                ));
            }
            return SpeedReference::new(
                points.iter().map(|p| (p[0], p[1])).collect(),
                file,
                "reference.along_path",
            )
            .map(Reference::AlongPath);
        }
        let trace = self.compile_in_time(file, dir)?;
        Ok(match self.follow {
            Follow::Speed => Reference::Time(trace),
            Follow::Position => {
                for (field, v) in [
                    ("reference.catch_up_gain_per_s", self.catch_up_gain_per_s),
                    ("reference.max_catch_up_mps", self.max_catch_up_mps),
                ] {
                    check_positive(field, v).map_err(|e| SimError::field(file, e))?;
                }
                Reference::Position {
                    start_m: trace.distance_at(0.0),
                    trace,
                    gain_per_s: self.catch_up_gain_per_s,
                    max_correction_mps: self.max_catch_up_mps,
                }
            }
        })
    }

    fn compile_in_time(&self, file: &Path, dir: &Path) -> Result<SpeedReference, SimError> {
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
                        SimError::io(path.clone(), source)
                    }
                })?;
                parse_cycle(&text, &path)
            }
            _ => Err(SimError::invalid(
                file,
                "reference",
                "",
                "give exactly one of `points`, `cycle` or `along_path`",
            )),
        }
    }
}

/// `vehicle_overrides.KEY=VALUE` as the parameter-file override `KEY = VALUE`, so that `--set`
/// and sweeps (grids, cases and sampled ranges) reach single parameter values.
fn vehicle_override(assignment: &str) -> Option<String> {
    let (key, value) = assignment.split_once('=')?;
    let param = key.trim().strip_prefix("vehicle_overrides.")?;
    Some(format!("{param} = {}", value.trim()))
}

/// Reads a file a scenario refers to.
fn read(path: &Path) -> Result<String, SimError> {
    std::fs::read_to_string(path).map_err(|source| SimError::io(path.to_path_buf(), source))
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
    /// Resolved `package_path` folders.
    pub package_paths: Vec<PathBuf>,
    /// Speed reference.
    pub reference: Reference,
    /// Friction map.
    pub friction: FrictionMap,
    /// The path, if the scenario gives one (else the simulation lays a straight line through
    /// the start).
    pub path: Option<evsim_road::Path>,
    /// The open-loop steering schedule of a `kind = "open_loop"` driver.
    pub steer_schedule: Option<SteerSchedule>,
    /// Duration, s.
    pub duration_s: f64,
    /// Suspicious but valid values, one line each (the CLI prints them as warnings).
    pub warnings: Vec<String>,
    /// The compiled road profile of `[road]`, if any.
    pub road: Option<std::sync::Arc<evsim_road::profile::RoadProfile>>,
}

impl Scenario {
    /// Reads a scenario file and applies `key=value` overrides (TOML values; dotted keys).
    pub fn load(file: &Path, overrides: &[String]) -> Result<ResolvedScenario, SimError> {
        let text = std::fs::read_to_string(file)
            .map_err(|source| SimError::io(file.to_path_buf(), source))?;
        Self::from_str_at(&text, file, overrides)
    }

    /// Parses scenario text as if read from `file` (paths resolve against its folder).
    pub fn from_str_at(
        text: &str,
        file: &Path,
        overrides: &[String],
    ) -> Result<ResolvedScenario, SimError> {
        let parse_err = |message: String| SimError::parse(file.to_path_buf(), message);
        // The file alone first, so that its own errors carry their line.
        let mut scenario: Scenario = toml::from_str(text)
            .map_err(|e| parse_err(evsim_vehicle::toml_error_message(text, &e)))?;
        if !overrides.is_empty() {
            let mut table: toml::Table = toml::from_str(text)
                .map_err(|e| parse_err(evsim_vehicle::toml_error_message(text, &e)))?;
            // One at a time, so that a bad value is blamed on the override that set it.
            for assignment in overrides {
                let blame = |reason: String| SimError::Override {
                    assignment: assignment.clone(),
                    reason,
                };
                let blame_key = |reason: String| SimError::OverrideKey {
                    assignment: assignment.clone(),
                    reason,
                };
                replace_controller_rule(&mut table, assignment);
                if let Some(param) = vehicle_override(assignment) {
                    // `vehicle_overrides.KEY=VALUE`: one more override of the parameter file.
                    let list = table
                        .entry("vehicle_overrides")
                        .or_insert_with(|| toml::Value::Array(Vec::new()))
                        .as_array_mut()
                        .ok_or_else(|| blame_key("`vehicle_overrides` is not a list".into()))?;
                    list.push(toml::Value::String(param));
                } else {
                    evsim_vehicle::apply_toml_override(&mut table, assignment)
                        .map_err(blame_key)?;
                }
                scenario = toml::Value::Table(table.clone()).try_into().map_err(
                    |e: toml::de::Error| {
                        let reason = e.message().replace('\n', " ");
                        if reason.contains("unknown field") {
                            blame_key(reason)
                        } else {
                            blame(reason)
                        }
                    },
                )?;
            }
        }
        scenario.resolve(file).map_err(|e| {
            if let SimError::File(VehicleError::Invalid {
                field,
                value,
                reason,
                ..
            }) = &e
                && let Some(assignment) =
                    evsim_vehicle::override_setting(overrides, field).or_else(|| {
                        // A check across fields: the override of the field its reason names.
                        overrides.iter().rev().map(String::as_str).find(|a| {
                            let key = a.split('=').next().unwrap_or("").trim();
                            !key.is_empty() && reason.contains(key)
                        })
                    })
            {
                return SimError::Override {
                    assignment: assignment.to_string(),
                    reason: format!("field `{field}` = {value}: {reason}"),
                };
            }
            e
        })
    }

    fn resolve(self, file: &Path) -> Result<ResolvedScenario, SimError> {
        let dir = file.parent().unwrap_or(Path::new("."));
        let positive =
            |field: &str, v: f64| check_positive(field, v).map_err(|e| SimError::field(file, e));
        positive("control_period_s", self.control_period_s)?;
        if !(MIN_CONTROL_PERIOD_S..=MAX_CONTROL_PERIOD_S).contains(&self.control_period_s) {
            return Err(SimError::invalid(
                file,
                "control_period_s",
                self.control_period_s,
                format!(
                    "must lie in [{MIN_CONTROL_PERIOD_S}, {MAX_CONTROL_PERIOD_S}] s: it is also the physics step, and the tyre, joint, wheel-spin and control dynamics need at most 5 ms"
                ),
            ));
        }
        positive("log_every_s", self.log_every_s)?;
        if self.log_every_s < self.control_period_s {
            return Err(SimError::invalid(
                file,
                "log_every_s",
                self.log_every_s,
                "must be >= control_period_s",
            ));
        }
        check_non_negative("payload_kg", self.payload_kg).map_err(|e| SimError::field(file, e))?;
        if !self.initial_speed_mps.is_finite() {
            return Err(SimError::invalid(
                file,
                "initial_speed_mps",
                self.initial_speed_mps,
                "not finite",
            ));
        }
        let field = |e: FieldError| SimError::field(file, e);
        self.physics.validate().map_err(field)?;
        self.surface.validate().map_err(field)?;
        self.steering.validate().map_err(field)?;
        self.controller.validate().map_err(field)?;
        if let Some(braking) = &self.braking {
            braking.validate().map_err(field)?;
        }
        if let Some(start) = &self.start {
            for (name, v) in [
                ("start.s_m", start.s_m),
                ("start.lateral_offset_m", start.lateral_offset_m),
                ("start.heading_offset_rad", start.heading_offset_rad),
            ] {
                if !v.is_finite() {
                    return Err(SimError::invalid(file, name, v, "not finite"));
                }
            }
        }
        let reference = self.reference.compile(file, dir)?;
        let friction = self.friction.compile(file)?;
        let path = match &self.path {
            None => None,
            Some(config) => {
                let points = match &config.points_file {
                    None => None,
                    Some(p) => {
                        let csv = dir.join(p);
                        let text = read(&csv)?;
                        let points = evsim_road::path::parse_points_csv(&text)
                            .map_err(|message| SimError::parse(csv.clone(), message))?;
                        Some(points)
                    }
                };
                Some(evsim_road::Path::from_config(config, points.as_deref()).map_err(field)?)
            }
        };
        let steer_schedule = match &self.driver {
            Some(DriverConfig::OpenLoop { file: csv, .. }) => {
                let csv = dir.join(csv);
                let text = read(&csv)?;
                Some(
                    SteerSchedule::parse_csv(&text)
                        .map_err(|message| SimError::parse(csv.clone(), message))?,
                )
            }
            _ => None,
        };
        let duration_s = match (reference.in_time(), self.duration_s) {
            (_, Some(d)) => d,
            (Some(r), None) => r.end_s(),
            (None, None) => {
                return Err(SimError::invalid(
                    file,
                    "duration_s",
                    "missing",
                    "a speed profile along the path needs a duration",
                ));
            }
        };
        positive("duration_s", duration_s)?;
        if duration_s / self.control_period_s > MAX_STEPS {
            return Err(SimError::invalid(
                file,
                "duration_s",
                duration_s,
                format!(
                    "{:.1e} steps of {} s would never end (at most {MAX_STEPS:.0e})",
                    duration_s / self.control_period_s,
                    self.control_period_s
                ),
            ));
        }
        if let Reference::AlongPath(r) = &reference
            && r.speed_at(0.0) <= 0.0
            && self.initial_speed_mps == 0.0
        {
            return Err(SimError::invalid(
                file,
                "reference.along_path",
                format!("v = {} m/s at s = 0", r.speed_at(0.0)),
                "a vehicle starting at rest would never move: give a speed > 0 at s = 0 or an initial_speed_mps",
            ));
        }
        let road = match &self.road {
            Some(config) => Some(std::sync::Arc::new(
                evsim_road::profile::RoadProfile::compile(config, dir).map_err(|e| match e {
                    evsim_road::profile::ProfileError::Field(e) => SimError::field(file, e),
                    evsim_road::profile::ProfileError::File { file, message } => {
                        SimError::parse(file, message)
                    }
                })?,
            )),
            None => None,
        };
        let warnings = self.warnings(&reference, duration_s);
        let name = self.name.clone().unwrap_or_else(|| {
            file.file_stem()
                .map_or("scenario".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(ResolvedScenario {
            file: file.to_path_buf(),
            name,
            urdf: dir.join(&self.vehicle),
            params: self.params.as_ref().map(|p| dir.join(p)),
            package_paths: self.package_path.iter().map(|p| dir.join(p)).collect(),
            reference,
            friction,
            path,
            steer_schedule,
            duration_s,
            warnings,
            road,
            scenario: self,
        })
    }

    /// Suspicious but valid values, one line each.
    fn warnings(&self, reference: &Reference, duration_s: f64) -> Vec<String> {
        let mut out = Vec::new();
        let mus = std::iter::once(("friction.mu".to_string(), self.friction.mu)).chain(
            self.friction
                .windows
                .iter()
                .enumerate()
                .map(|(i, w)| (format!("friction.windows[{}].mu", i + 1), w.mu)),
        );
        for (field, mu) in mus {
            if mu > SUSPICIOUS_MU {
                out.push(format!(
                    "{field} = {mu}: above {SUSPICIOUS_MU}, more than any tyre on any road gives"
                ));
            }
        }
        let rc = &self.reference;
        if rc.follow == Follow::Speed
            && (rc.catch_up_gain_per_s != default_catch_up_gain()
                || rc.max_catch_up_mps != default_max_catch_up())
        {
            out.push(
                "reference.catch_up_gain_per_s and max_catch_up_mps act only with reference.follow = \"position\"".into(),
            );
        }
        if let Some(r) = reference.in_time() {
            let top = r.max_speed_mps();
            if top > SUSPICIOUS_SPEED_MPS {
                out.push(format!(
                    "reference: top speed {top} m/s ({:.0} km/h): are the speeds in km/h?",
                    top * 3.6
                ));
            }
        }
        let periods = self.log_every_s / self.control_period_s;
        if (periods - periods.round()).abs() > 1e-9 * periods {
            out.push(format!(
                "log_every_s = {} is not a multiple of control_period_s = {}: logged every {} periods ({} s)",
                self.log_every_s,
                self.control_period_s,
                periods.round(),
                periods.round() * self.control_period_s
            ));
        }
        if self.driver.is_none() && self.steering != SteeringConfig::default() {
            out.push("[steering] has no effect without a [driver]".to_string());
        }
        if self.physics.steering == Some(crate::world::SteeringJoints::Servo)
            && self.physics.solver_iterations() == 1
        {
            out.push(
                "physics.steering = \"servo\" with 1 solver iteration: the knuckle joints give way (a steady turn 0.8 % wider than with 4); set physics.solver_iterations = 4".to_string(),
            );
        }
        let steps = duration_s / self.control_period_s;
        if steps > SUSPICIOUS_STEPS {
            out.push(format!(
                "duration_s = {duration_s}: {steps:.1e} steps, days of wall time at a few µs each"
            ));
        }
        out
    }
}

/// An override of `controller.method` replaces the file's `controller.strategy` and the other
/// way round (a controller takes one of the two), so that one scenario runs under either, e.g.
/// `--set controller.strategy='"s2a"'` on a file that says `method = "m4"`.
fn replace_controller_rule(table: &mut toml::Table, assignment: &str) {
    let key = assignment.split('=').next().unwrap_or("").trim();
    let other = match key {
        "controller.method" => "strategy",
        "controller.strategy" => "method",
        _ => return,
    };
    if let Some(controller) = table
        .get_mut("controller")
        .and_then(toml::Value::as_table_mut)
    {
        controller.remove(other);
    }
}

/// Road friction above this is suspicious (dry asphalt gives about 1.0–1.2).
const SUSPICIOUS_MU: f64 = 1.5;
/// A reference faster than this looks like km/h in an m/s column, m/s (252 km/h).
const SUSPICIOUS_SPEED_MPS: f64 = 70.0;
/// A run of more steps than this will take days, steps.
const SUSPICIOUS_STEPS: f64 = 1e10;
/// A run of more steps than this would take years: refused, steps.
const MAX_STEPS: f64 = 1e12;

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> PathBuf {
        PathBuf::from("test.toml")
    }

    fn reference_of(extra: &str) -> Result<Reference, SimError> {
        let text = format!(
            "vehicle = \"v.urdf\"\n[reference]\npoints = [[0.0, 0.0], [10.0, 10.0], [20.0, 10.0]]\n{extra}\n[friction]\nmu = 0.8\n[controller]\nkind = \"speed_pi\"\n"
        );
        Scenario::from_str_at(&text, &file(), &[]).map(|s| s.reference)
    }

    #[test]
    fn a_dotted_vehicle_override_adds_one_parameter_override() {
        let text = "vehicle = \"v.urdf\"\nvehicle_overrides = [\"payload_kg = 1\"]\n[reference]\npoints = [[0.0, 0.0], [1.0, 1.0]]\n[friction]\nmu = 0.8\n[controller]\nkind = \"speed_pi\"\n";
        let set = |o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| s.to_string()).collect();
            Scenario::from_str_at(text, &file(), &o)
                .unwrap_or_else(|e| panic!("{e}"))
                .scenario
                .vehicle_overrides
        };
        assert_eq!(
            set(&["vehicle_overrides.aero.drag_coefficient=0.45"]),
            ["payload_kg = 1", "aero.drag_coefficient = 0.45"]
        );
        // The whole list is still replaced by its own key.
        assert_eq!(
            set(&["vehicle_overrides=[\"a.b = 2\"]", "vehicle_overrides.c=3"]),
            ["a.b = 2", "c = 3"]
        );
    }

    #[test]
    fn the_traces_distance_is_the_integral_of_its_speed() {
        let r = SpeedReference::new(
            vec![(0.0, 0.0), (10.0, 10.0), (20.0, 10.0)],
            &file(),
            "points",
        )
        .unwrap_or_else(|e| panic!("{e}"));
        // ½·10·10 by 10 s, then 10 m/s; held beyond the last point.
        for (t, x) in [
            (-1.0, 0.0),
            (0.0, 0.0),
            (5.0, 12.5),
            (10.0, 50.0),
            (15.0, 100.0),
            (25.0, 200.0),
        ] {
            assert!(
                (r.distance_at(t) - x).abs() < 1e-12,
                "x({t}) = {}",
                r.distance_at(t)
            );
        }
        assert_eq!(r.distance_m(), 150.0);
    }

    #[test]
    fn following_the_position_catches_up_within_its_bounds() {
        let r = reference_of("follow = \"position\"").unwrap_or_else(|e| panic!("{e}"));
        // At 15 s the trace is at 100 m going 10 m/s: 10 m behind, k = 0.2, +2 m/s.
        assert!((r.speed_at(15.0, 90.0) - 12.0).abs() < 1e-12);
        // Far behind: the correction is clamped to 3 m/s; ahead: slower, never negative.
        assert!((r.speed_at(15.0, 0.0) - 13.0).abs() < 1e-12);
        assert!((r.speed_at(15.0, 105.0) - 9.0).abs() < 1e-12);
        assert_eq!(r.speed_at(0.0, 5.0), 0.0);
        // On the trace, the trace's speed, as with the default.
        let speed = reference_of("").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(r.speed_at(15.0, 100.0), speed.speed_at(15.0, 100.0));
        assert_eq!(speed.speed_at(15.0, 0.0), 10.0);
    }

    #[test]
    fn following_the_position_is_refused_where_it_means_nothing() {
        let e = reference_of("follow = \"position\"\ncatch_up_gain_per_s = 0.0")
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("reference.catch_up_gain_per_s"), "{e}");
        let text = "vehicle = \"v.urdf\"\nduration_s = 5.0\n[reference]\nalong_path = [[0.0, 1.0], [10.0, 2.0]]\nfollow = \"position\"\n[friction]\nmu = 0.8\n[controller]\nkind = \"speed_pi\"\n";
        let e = Scenario::from_str_at(text, &file(), &[])
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("reference.follow"), "{e}");
        // Catch-up settings without `follow = "position"` do nothing, and say so.
        let text = "vehicle = \"v.urdf\"\n[reference]\npoints = [[0.0, 0.0], [1.0, 1.0]]\ncatch_up_gain_per_s = 1.0\n[friction]\nmu = 0.8\n[controller]\nkind = \"speed_pi\"\n";
        let s = Scenario::from_str_at(text, &file(), &[]).unwrap_or_else(|e| panic!("{e}"));
        assert!(
            s.warnings.iter().any(|w| w.contains("reference.follow")),
            "{:?}",
            s.warnings
        );
    }

    #[test]
    fn a_method_override_replaces_the_files_strategy_and_back() {
        use evsim_control::ems_controller::{Method, Strategy};
        let text = "vehicle = \"v.urdf\"\n[reference]\npoints = [[0.0, 0.0], [1.0, 1.0]]\n[friction]\nmu = 0.8\n\
                    [controller]\nkind = \"ems\"\nmethod = \"m4\"\n";
        let rules = |overrides: &[&str]| {
            let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
            let s = match Scenario::from_str_at(text, &file(), &overrides) {
                Ok(s) => s,
                Err(e) => panic!("{e}"),
            };
            match s.scenario.controller {
                ControllerConfig::Ems(ems) => (ems.method, ems.strategy),
                other => panic!("{other:?}"),
            }
        };
        assert_eq!(rules(&[]), (Some(Method::M4), None));
        assert_eq!(
            rules(&["controller.strategy=\"s2a\""]),
            (None, Some(Strategy::S2a))
        );
        assert_eq!(
            rules(&["controller.strategy=\"s2a\"", "controller.method=\"m1\""]),
            (Some(Method::M1), None)
        );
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
        let at = |t_s: f64, x_m: f64| {
            f.mu_at(RoadPoint {
                t_s,
                x_m,
                ..RoadPoint::default()
            })
        };
        assert_eq!(at(5.0, 0.0), 0.8);
        assert_eq!(at(10.0, 0.0), 0.25);
        assert_eq!(at(19.999, 0.0), 0.25);
        assert_eq!(at(20.0, 0.0), 0.8);
        assert_eq!(at(5.0, 120.0), 0.1);
        // Both windows apply: the later one wins.
        assert_eq!(at(15.0, 120.0), 0.1);
        for bad in [
            "mu = 0.8\n[[windows]]\nstart_s = 1.0\nend_m = 2.0\nmu = 0.1\n",
            "mu = 0.8\n[[windows]]\nmu = 0.1\n",
            "mu = 0.8\n[[windows]]\nstart_path_m = 3.0\nend_path_m = 2.0\nmu = 0.1\n",
        ] {
            let bad: FrictionConfig = match toml::from_str(bad) {
                Ok(c) => c,
                Err(e) => panic!("{e}"),
            };
            assert!(bad.compile(&file()).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn friction_regions_and_path_windows_combine() {
        // mu-split: the right half (y < 0) icy, and a patch along the path on top of it, only
        // during the first 10 s.
        let cfg: FrictionConfig = match toml::from_str(
            "mu = 0.9\n[[windows]]\nregion = { half_plane = { point_m = [0.0, 0.0], normal = [0.0, -1.0] } }\nmu = 0.1\n\
             [[windows]]\nstart_path_m = 50.0\nend_path_m = 60.0\nend_s = 10.0\nstart_s = 0.0\nmu = 0.5\n",
        ) {
            Ok(c) => c,
            Err(e) => panic!("{e}"),
        };
        let f = match cfg.compile(&file()) {
            Ok(f) => f,
            Err(e) => panic!("{e}"),
        };
        let at = |t_s: f64, y_m: f64, s_m: f64| {
            f.mu_at(RoadPoint {
                t_s,
                x_m: 0.0,
                y_m,
                s_m,
            })
        };
        assert_eq!(at(0.0, 0.5, 0.0), 0.9);
        assert_eq!(at(0.0, -0.5, 0.0), 0.1);
        assert_eq!(at(5.0, -0.5, 55.0), 0.5);
        assert_eq!(at(5.0, 0.5, 55.0), 0.5);
        assert_eq!(at(15.0, -0.5, 55.0), 0.1);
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
