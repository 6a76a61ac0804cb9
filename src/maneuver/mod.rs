//! The manoeuvre library (`evsim maneuver NAME`): the standard lateral-dynamics tests, each
//! built as one or more ordinary scenarios from the vehicle's geometry and run through the
//! usual runner, so every run leaves its `scenario.toml` (rerunnable with `evsim run`),
//! time series and `summary.json`. The metrics are plain functions of the logged time
//! series ([`metrics`]); the manoeuvre writes them to `maneuver.json` with its figure.
//!
//! - `constant-radius`: ISO 4138 steady-state circular driving, constant-radius method with
//!   discrete speeds.
//! - `step-steer`: ISO 7401 step steer input.
//! - `double-lane-change`: ISO 3888-2 obstacle avoidance track.
//! - `sine-with-dwell`: FMVSS 126 (49 CFR 571.126) sine with dwell.
//! - `straight-braking`: full braking in a straight line on a uniform high and a low μ, with
//!   and without ABS (stopping distance, MFDD, ABS efficiency, locked wheels).
//! - `mu-split-braking`: ISO 14512 straight-line braking with the left wheels on high and the
//!   right on low friction: full braking on the friction brakes, with and without ABS, with and
//!   without a lane-keeping driver.
//! - `tip-over`: a slow steer ramp at constant speed to wheel lift and rollover.
//! - `bump`: a half-sine bump at speed, and the body's free decay after it (sprung vehicles).
//! - `rough-road`: an ISO 8608 road of a class at speed: ISO 2631-1 weighted body acceleration,
//!   dynamic wheel loads, wheel lift (sprung vehicles).

pub mod metrics;
mod ride;
pub mod track;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use evsim_sim::SimError;
use evsim_vehicle::VehicleModel;
use indicatif::ProgressBar;
use plotters::prelude::SeriesLabelPosition;
use serde_json::{Value, json};

use crate::AppError;
use crate::plots::{Curve, Panel, draw_panels};
use crate::runner::{RunSpec, run_one};
use crate::series::Series;
use metrics::{SteadyTurn, Xy};

/// Longest run a manoeuvre builds, s of simulated time.
const MAX_RUN_S: f64 = 3600.0;

/// Standard gravity for the "g" of FMVSS 126's 0.3 g, m/s².
const G_MPS2: f64 = 9.80665;
/// Road friction of every manoeuvre unless set (`--set friction.mu=...`): the paper's dry road.
const DRY_MU: f64 = 0.807;

/// The manoeuvres.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Maneuver {
    /// ISO 4138 constant radius.
    ConstantRadius,
    /// ISO 7401 step steer.
    StepSteer,
    /// ISO 3888-2 double lane change.
    DoubleLaneChange,
    /// FMVSS 126 sine with dwell.
    SineWithDwell,
    /// Full braking on uniform μ.
    StraightBraking,
    /// Braking on μ-split.
    MuSplitBraking,
    /// Steer ramp to rollover.
    TipOver,
    /// A half-sine bump at speed (sprung vehicles).
    Bump,
    /// An ISO 8608 rough road at speed (sprung vehicles).
    RoughRoad,
}

/// Every manoeuvre with its command-line name.
pub const MANEUVERS: [(&str, Maneuver); 9] = [
    ("constant-radius", Maneuver::ConstantRadius),
    ("step-steer", Maneuver::StepSteer),
    ("double-lane-change", Maneuver::DoubleLaneChange),
    ("sine-with-dwell", Maneuver::SineWithDwell),
    ("straight-braking", Maneuver::StraightBraking),
    ("mu-split-braking", Maneuver::MuSplitBraking),
    ("tip-over", Maneuver::TipOver),
    ("bump", Maneuver::Bump),
    ("rough-road", Maneuver::RoughRoad),
];

/// A manoeuvre parameter settable with `--set NAME=VALUE`.
struct Param {
    name: &'static str,
    /// `None`: derived from the vehicle (see `doc`).
    default: Option<f64>,
    doc: &'static str,
}

const fn param(name: &'static str, default: f64, doc: &'static str) -> Param {
    Param {
        name,
        default: Some(default),
        doc,
    }
}

const fn derived(name: &'static str, doc: &'static str) -> Param {
    Param {
        name,
        default: None,
        doc,
    }
}

const CONSTANT_RADIUS: &[Param] = &[
    param("radius_m", 40.0, "circle radius (ISO 4138: 40 m)"),
    param(
        "ay_step_mps2",
        0.25,
        "lateral-acceleration step between speeds",
    ),
    param("max_ay_mps2", 15.0, "highest lateral acceleration tried"),
    param("ramp_s", 2.0, "time from one speed to the next"),
    param("settle_s", 4.0, "time to settle at each speed"),
    param("average_s", 2.0, "averaging window after settling"),
    param(
        "max_lateral_error_m",
        0.5,
        "the limit: the driver holds the circle no closer than this",
    ),
];
const STEP_STEER: &[Param] = &[
    derived(
        "amplitude_rad",
        "road-wheel step; default for target_ay_mps2 on the kinematic estimate a_y = v² δ / L",
    ),
    param(
        "target_ay_mps2",
        1.5,
        "steady a_y the default amplitude aims at",
    ),
    param("step_time_s", 1.0, "time of the step"),
    param("duration_s", 6.0, "run length"),
    param("steady_s", 1.5, "steady window at the end of the run"),
];
const DOUBLE_LANE_CHANGE: &[Param] = &[
    derived(
        "tyre_width_m",
        "tyre width for the footprint; default the wheel link's cylinder length in the URDF",
    ),
    param("run_up_m", 15.0, "straight before the entry lane"),
    param(
        "speed_min_mps",
        5.0,
        "lower end of the passing-speed search",
    ),
    param(
        "speed_max_mps",
        35.0,
        "upper end of the passing-speed search",
    ),
    param(
        "speed_tolerance_mps",
        0.5,
        "the search stops at this bracket",
    ),
];
const SINE_WITH_DWELL: &[Param] = &[
    param("frequency_hz", 0.7, "sine frequency (FMVSS 126: 0.7 Hz)"),
    param(
        "dwell_s",
        0.5,
        "dwell at the second peak (FMVSS 126: 500 ms)",
    ),
    param(
        "amplitude_factor",
        6.5,
        "largest amplitude of the series 1.5, 2.0, ... times the reference angle (FMVSS 126: 6.5)",
    ),
    derived(
        "amplitude_rad",
        "road-wheel amplitude; default amplitude_factor times the angle for 0.3 g",
    ),
    param(
        "ramp_rate_radps",
        0.0157,
        "road-wheel rate of the slowly increasing steer (FMVSS 126: 13.5 °/s at the handwheel, here over the default ratio 15)",
    ),
];
const STRAIGHT_BRAKING: &[Param] = &[
    param("mu", 0.9, "road friction of the high-μ runs"),
    param("mu_low", 0.3, "road friction of the low-μ runs"),
    param(
        "pedal",
        1.0,
        "brake pedal in (0, 1]: 1 is the brakes' full pressure (full braking)",
    ),
    param("pedal_rise_s", 0.1, "time the pedal takes to reach `pedal`"),
    param("brake_time_s", 0.5, "time the pedal starts to move"),
];
const MU_SPLIT_BRAKING: &[Param] = &[
    param("mu_high", 0.9, "friction on the left"),
    param("mu_low", 0.1, "friction on the right"),
    param(
        "split_y_m",
        -0.1,
        "the split line's offset from the centreline, left positive (the Table A1 rear wheel runs at y = 0)",
    ),
    param(
        "pedal",
        1.0,
        "brake pedal in (0, 1]: 1 is the brakes' full pressure (ISO 14512: to the ABS or locking limit)",
    ),
    param("pedal_rise_s", 0.1, "time the pedal takes to reach `pedal`"),
    param("brake_time_s", 0.5, "time the pedal starts to move"),
    param(
        "yaw_window_s",
        0.2,
        "window after the brake onset over which the initial yaw acceleration is averaged",
    ),
];
const TIP_OVER: &[Param] = &[
    param(
        "ay_rate_mps2_per_s",
        0.5,
        "steer ramp rate as kinematic lateral acceleration v² δ̇ / L",
    ),
    param("ramp_start_s", 1.0, "time the ramp starts"),
    param(
        "max_kinematic_ay_mps2",
        20.0,
        "the ramp ends at this kinematic a_y (then the angle is held)",
    ),
];

impl Maneuver {
    /// From its command-line name.
    pub fn from_name(name: &str) -> Result<Self, AppError> {
        MANEUVERS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, m)| *m)
            .ok_or_else(|| {
                let names: Vec<&str> = MANEUVERS.iter().map(|(n, _)| *n).collect();
                AppError::Usage(format!(
                    "unknown manoeuvre `{name}`: one of {}",
                    names.join(", ")
                ))
            })
    }

    /// Its command-line name.
    pub fn name(self) -> &'static str {
        MANEUVERS
            .iter()
            .find(|(_, m)| *m == self)
            .map_or("", |(n, _)| *n)
    }

    fn standard(self) -> &'static str {
        match self {
            Self::ConstantRadius => "ISO 4138 (constant radius, discrete speeds)",
            Self::StepSteer => "ISO 7401 (step steer)",
            Self::DoubleLaneChange => "ISO 3888-2 (obstacle avoidance)",
            Self::SineWithDwell => "FMVSS 126 (sine with dwell)",
            Self::StraightBraking => {
                "straight-line full braking (stopping distance, after ISO 21994)"
            }
            Self::MuSplitBraking => "ISO 14512 (straight-line braking on μ-split)",
            Self::TipOver => "quasi-steady steer ramp to rollover",
            Self::Bump => "half-sine bump and free decay",
            Self::RoughRoad => "ISO 8608 road, ISO 2631-1 weighted acceleration",
        }
    }

    fn params(self) -> &'static [Param] {
        match self {
            Self::ConstantRadius => CONSTANT_RADIUS,
            Self::StepSteer => STEP_STEER,
            Self::DoubleLaneChange => DOUBLE_LANE_CHANGE,
            Self::SineWithDwell => SINE_WITH_DWELL,
            Self::StraightBraking => STRAIGHT_BRAKING,
            Self::MuSplitBraking => MU_SPLIT_BRAKING,
            Self::TipOver => TIP_OVER,
            Self::Bump => ride::BUMP,
            Self::RoughRoad => ride::ROUGH_ROAD,
        }
    }

    /// Default speed, m/s.
    fn default_speed_mps(self) -> f64 {
        match self {
            // ISO 4138 steps the speed; this is unused.
            Self::ConstantRadius => 0.0,
            Self::StepSteer | Self::MuSplitBraking => 20.0,
            // ISO 21994: 100 km/h.
            Self::StraightBraking => 100.0 / 3.6,
            // ISO 3888-2 and FMVSS 126: 80 km/h.
            Self::DoubleLaneChange | Self::SineWithDwell => 80.0 / 3.6,
            Self::TipOver => 15.0,
            Self::Bump => 10.0,
            Self::RoughRoad => 20.0,
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct Request {
    /// The manoeuvre.
    pub maneuver: Maneuver,
    /// Output folder (prepared by the caller).
    pub out: PathBuf,
    /// The vehicle URDF.
    pub vehicle: PathBuf,
    /// Its parameter file (default beside it).
    pub params: Option<PathBuf>,
    /// The speed, m/s (default per manoeuvre; not for `constant-radius`).
    pub speed_mps: Option<f64>,
    /// `key=value`: a manoeuvre parameter, or else a scenario override as for `evsim run`.
    pub sets: Vec<String>,
}

/// A manoeuvre being run: the request resolved against the vehicle.
struct Ctx {
    maneuver: Maneuver,
    out: PathBuf,
    vehicle: PathBuf,
    params_file: Option<PathBuf>,
    /// Scenario overrides, applied to every run.
    overrides: Vec<String>,
    values: BTreeMap<&'static str, f64>,
    speed_mps: f64,
    model: VehicleModel,
    runs: Vec<Value>,
}

/// A finished run.
struct RunData {
    series: Series,
    /// Why it left physics, if it did (rollover, runaway wheel): the summary says more.
    stop_reason: Option<String>,
}

impl RunData {
    fn col(&self, name: &str) -> Result<&[f64], AppError> {
        self.series.col(name)
    }

    /// The mean road-wheel angle of the steered wheels at each sample, rad.
    fn steer(&self, model: &VehicleModel) -> Result<Vec<f64>, AppError> {
        let cols = model
            .wheels
            .iter()
            .filter(|w| w.steer_joint.is_some())
            .map(|w| self.col(&format!("steer{}_rad", w.number)))
            .collect::<Result<Vec<_>, _>>()?;
        let n = cols.len().max(1) as f64;
        Ok((0..cols.first().map_or(0, |c| c.len()))
            .map(|k| cols.iter().map(|c| c[k]).sum::<f64>() / n)
            .collect())
    }
}

fn absolute(path: &Path) -> Result<PathBuf, AppError> {
    std::fs::canonicalize(path).map_err(AppError::io(path))
}

fn toml_str(path: &Path) -> String {
    toml::Value::String(path.to_string_lossy().into_owned()).to_string()
}

impl Ctx {
    fn new(req: &Request) -> Result<Self, AppError> {
        let vehicle = absolute(&req.vehicle)?;
        let params_file = req.params.as_deref().map(absolute).transpose()?;
        let model = VehicleModel::load(&vehicle, params_file.as_deref())?;
        if req.maneuver != Maneuver::StraightBraking
            && !model.wheels.iter().any(|w| w.steer_joint.is_some())
        {
            return Err(AppError::Usage(format!(
                "{}: no wheel has a steer_joint, and the manoeuvre {} steers",
                vehicle.display(),
                req.maneuver.name()
            )));
        }
        let specs = req.maneuver.params();
        let mut values: BTreeMap<&'static str, f64> = specs
            .iter()
            .filter_map(|p| p.default.map(|d| (p.name, d)))
            .collect();
        let mut overrides = Vec::new();
        for set in &req.sets {
            let Some((key, value)) = set.split_once('=') else {
                return Err(AppError::Usage(format!("--set {set}: expected KEY=VALUE")));
            };
            let key = key.trim();
            match specs.iter().find(|p| p.name == key) {
                Some(p) => {
                    let v: f64 = value.trim().parse().map_err(|_| {
                        AppError::Usage(format!("--set {set}: {key} must be a number"))
                    })?;
                    if !(v.is_finite() && (v > 0.0 || key == "split_y_m"))
                        || (key == "pedal" && v > 1.0)
                    {
                        return Err(AppError::Usage(format!(
                            "--set {set}: {key} must be a finite number > 0{}",
                            if key == "pedal" { " and at most 1" } else { "" }
                        )));
                    }
                    values.insert(p.name, v);
                }
                None if !key.contains('.') && !SCENARIO_KEYS.contains(&key) => {
                    let names: Vec<String> = specs
                        .iter()
                        .map(|p| format!("{} ({})", p.name, p.doc))
                        .collect();
                    return Err(AppError::Usage(format!(
                        "--set {set}: `{key}` is neither a parameter of {} nor a scenario key; its parameters: {}",
                        req.maneuver.name(),
                        names.join("; ")
                    )));
                }
                None => overrides.push(set.clone()),
            }
        }
        let speed_mps = req
            .speed_mps
            .unwrap_or_else(|| req.maneuver.default_speed_mps());
        if req.maneuver == Maneuver::ConstantRadius && req.speed_mps.is_some() {
            return Err(AppError::Usage(
                "--speed-mps: constant-radius steps the speed itself (set ay_step_mps2 and max_ay_mps2)".into(),
            ));
        }
        if !(speed_mps.is_finite() && (speed_mps > 0.0 || req.maneuver == Maneuver::ConstantRadius))
        {
            return Err(AppError::Usage(format!(
                "--speed-mps {speed_mps}: must be a finite number > 0"
            )));
        }
        Ok(Self {
            maneuver: req.maneuver,
            out: req.out.clone(),
            vehicle,
            params_file,
            overrides,
            values,
            speed_mps,
            model,
            runs: Vec::new(),
        })
    }

    fn p(&self, name: &str) -> f64 {
        self.values.get(name).copied().unwrap_or(f64::NAN)
    }

    fn wheelbase_m(&self) -> f64 {
        self.model.axle_geometry().wheelbase_m
    }

    /// A scenario: the vehicle, `duration_s`, a start at `speed` and the tables in `body`
    /// (which must give `[reference]` and `[controller]`; `[friction]` defaults to the dry
    /// road unless `body` has one).
    fn scenario(&self, duration_s: f64, speed: f64, body: &str) -> Result<String, AppError> {
        self.bounded(duration_s, "the parameters")?;
        let sets: String = self
            .overrides
            .iter()
            .map(|o| format!(" --set '{o}'"))
            .collect();
        let mut s = format!(
            "# Generated by `evsim maneuver {}` ({}); rerun with\n# `evsim run scenario.toml{sets}`.\nvehicle = {}\n",
            self.maneuver.name(),
            self.maneuver.standard(),
            toml_str(&self.vehicle)
        );
        if let Some(p) = &self.params_file {
            let _ = writeln!(s, "params = {}", toml_str(p));
        }
        let _ = writeln!(s, "duration_s = {duration_s}\ninitial_speed_mps = {speed}");
        if !body.contains("[friction]") {
            let _ = writeln!(s, "\n[friction]\nmu = {DRY_MU}");
        }
        Ok(s + body)
    }

    /// Runs a scenario in `out/sub` (or `out` itself), with extra files beside it. A run that
    /// leaves physics is returned with its reason; any other failure is an error.
    fn run(
        &mut self,
        sub: Option<&str>,
        scenario: String,
        files: &[(&str, String)],
    ) -> Result<RunData, AppError> {
        let dir = sub.map_or_else(|| self.out.clone(), |s| self.out.join(s));
        std::fs::create_dir_all(&dir).map_err(AppError::io(&dir))?;
        let file = dir.join("scenario.toml");
        for (name, text) in std::iter::once(&("scenario.toml", scenario)).chain(files) {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(AppError::io(&path))?;
        }
        let label = sub.unwrap_or(self.maneuver.name()).to_string();
        let spec = RunSpec {
            scenario: file,
            overrides: self.overrides.clone(),
            out: dir.clone(),
            label: label.clone(),
        };
        let stop_reason = match run_one(&spec, &ProgressBar::hidden(), &|_| {}) {
            Ok(_) => None,
            Err(AppError::Sim(e @ SimError::Diverged { .. })) => Some(e.to_string()),
            Err(e) => return Err(e),
        };
        eprintln!(
            "{}: {label}: {}",
            self.maneuver.name(),
            stop_reason.as_deref().unwrap_or("complete")
        );
        let series = Series::read(&crate::series::file_in(&dir)?)?;
        self.runs.push(json!({
            "folder": sub.unwrap_or("."),
            "status": if stop_reason.is_some() { "diverged" } else { "complete" },
            "stop_reason": stop_reason,
        }));
        Ok(RunData {
            series,
            stop_reason,
        })
    }

    /// Refuses parameters that would ask for a run longer than [`MAX_RUN_S`] (a `--set` value
    /// off by orders of magnitude), naming them.
    fn bounded(&self, duration_s: f64, what: &str) -> Result<(), AppError> {
        if duration_s.is_finite() && duration_s <= MAX_RUN_S {
            return Ok(());
        }
        Err(AppError::Usage(format!(
            "{}: {what} ask for a run of {duration_s:.3e} s, more than {MAX_RUN_S} s: check the --set values",
            self.maneuver.name()
        )))
    }

    /// As [`Self::physical`], but a rollover passes: where a manoeuvre measures the limit, the
    /// rollover is its result (the simulator's rollover check stops the run with a reason that
    /// says "rollover"; any other divergence is an error).
    fn physical_unless_rollover(&self, run: &RunData, what: &str) -> Result<(), AppError> {
        match &run.stop_reason {
            Some(reason) if reason.contains("rollover") => Ok(()),
            _ => self.physical(run, what),
        }
    }

    /// An error for a run that left physics where the manoeuvre does not measure that.
    fn physical(&self, run: &RunData, what: &str) -> Result<(), AppError> {
        match &run.stop_reason {
            None => Ok(()),
            Some(reason) => Err(AppError::Usage(format!(
                "{}: {what}: {reason} (not what this manoeuvre measures; see its summary.json)",
                self.maneuver.name()
            ))),
        }
    }
}

/// Top-level scenario keys (a `--set` of any other key without a dot is a mistyped manoeuvre
/// parameter).
const SCENARIO_KEYS: [&str; 22] = [
    "name",
    "vehicle",
    "params",
    "vehicle_overrides",
    "package_path",
    "control_period_s",
    "duration_s",
    "log_every_s",
    "log_format",
    "payload_kg",
    "initial_speed_mps",
    "reference",
    "friction",
    "controller",
    "physics",
    "path",
    "start",
    "surface",
    "driver",
    "steering",
    "braking",
    "road",
];

/// A manoeuvre checked against its vehicle and parameters, ready to run.
pub struct Prepared(Ctx);

/// Checks a request (the vehicle loads and steers, every `--set` is known) before anything is
/// written.
pub fn prepare(req: &Request) -> Result<Prepared, AppError> {
    Ctx::new(req).map(Prepared)
}

impl Prepared {
    /// Runs the manoeuvre into its output folder (which the caller prepared): its runs, figure
    /// and `maneuver.json`. Returns the document written to `maneuver.json`.
    pub fn run(self) -> Result<Value, AppError> {
        run(self.0)
    }
}

fn run(mut ctx: Ctx) -> Result<Value, AppError> {
    let ctx = &mut ctx;
    let metrics = match ctx.maneuver {
        Maneuver::ConstantRadius => constant_radius(ctx)?,
        Maneuver::StepSteer => step_steer(ctx)?,
        Maneuver::DoubleLaneChange => double_lane_change(ctx)?,
        Maneuver::SineWithDwell => sine_with_dwell(ctx)?,
        Maneuver::StraightBraking => straight_braking(ctx)?,
        Maneuver::MuSplitBraking => mu_split_braking(ctx)?,
        Maneuver::TipOver => tip_over(ctx)?,
        Maneuver::Bump => ride::bump(ctx)?,
        Maneuver::RoughRoad => ride::rough_road(ctx)?,
    };
    let doc = json!({
        "maneuver": ctx.maneuver.name(),
        "standard": ctx.maneuver.standard(),
        "vehicle": ctx.vehicle,
        "speed_mps": (ctx.maneuver != Maneuver::ConstantRadius).then_some(ctx.speed_mps),
        "parameters": ctx.values,
        "overrides": ctx.overrides,
        "metrics": metrics,
        "runs": ctx.runs,
    });
    let path = ctx.out.join("maneuver.json");
    let text = serde_json::to_string_pretty(&doc).map_err(|e| AppError::Internal(e.to_string()))?;
    std::fs::write(&path, text + "\n").map_err(AppError::io(&path))?;
    Ok(doc)
}

fn curve(label: &str, x: &[f64], y: &[f64]) -> Curve {
    Curve {
        label: label.to_string(),
        x: x.to_vec(),
        y: y.to_vec(),
    }
}

fn panel(title: &str, x_label: &str, y_label: &str, curves: Vec<Curve>) -> Panel {
    Panel {
        title: title.to_string(),
        x_label: x_label.to_string(),
        y_label: y_label.to_string(),
        curves,
        markers: Vec::new(),
        legend: Some(SeriesLabelPosition::LowerRight),
    }
}

/// `p` with its legend at `at` (where its data leave room).
fn legend_at(p: Panel, at: SeriesLabelPosition) -> Panel {
    Panel {
        legend: Some(at),
        ..p
    }
}

fn figure(ctx: &Ctx, columns: usize, title: &str, panels: Vec<Panel>) -> Result<(), AppError> {
    let stem = ctx.out.join(ctx.maneuver.name().replace('-', "_"));
    draw_panels(&stem, title, columns, panels).map(|_| ())
}

fn missing(ctx: &Ctx, what: &str) -> AppError {
    AppError::Usage(format!("{}: {what}", ctx.maneuver.name()))
}

fn open_loop_driver() -> &'static str {
    "\n[driver]\nkind = \"open_loop\"\nfile = \"steer.csv\"\ninput = \"road_wheel\"\n"
}

fn steer_csv(points: &[(f64, f64)]) -> String {
    let mut s = String::from("time_s,steer_rad\n");
    for (t, d) in points {
        let _ = writeln!(s, "{t},{d}");
    }
    s
}

fn held_speed(speed: f64) -> String {
    format!("\n[reference]\npoints = [[0.0, {speed}]]\n\n[controller]\nkind = \"speed_pi\"\n")
}

/// ISO 4138, constant radius with discrete speeds, in one run: a Stanley driver on the circle
/// and a speed staircase (speeds `ay_step_mps2` of lateral acceleration v²/R apart, each reached
/// in `ramp_s` and held `settle_s` + `average_s`), each speed's steady point the mean over its
/// last `average_s`. The limit is the first speed at which the driver cannot hold the circle
/// within `max_lateral_error_m`, the yaw rate does not settle (its standard deviation over the
/// window above 5 % of its mean) or the run leaves physics (a rollover).
fn constant_radius(ctx: &mut Ctx) -> Result<Value, AppError> {
    let (radius, step, max_ay) = (
        ctx.p("radius_m"),
        ctx.p("ay_step_mps2"),
        ctx.p("max_ay_mps2"),
    );
    let (ramp_s, settle, average, max_e) = (
        ctx.p("ramp_s"),
        ctx.p("settle_s"),
        ctx.p("average_s"),
        ctx.p("max_lateral_error_m"),
    );
    let l = ctx.wheelbase_m();
    ctx.bounded(
        (max_ay / step).ceil() * (ramp_s + settle + average),
        "ay_step_mps2, max_ay_mps2, ramp_s, settle_s and average_s",
    )?;
    let speeds: Vec<f64> = (1..)
        .map(|k| k as f64 * step)
        .take_while(|ay| *ay <= max_ay + 1e-9)
        .map(|ay| (ay * radius).sqrt())
        .collect();
    if speeds.is_empty() {
        return Err(missing(ctx, "ay_step_mps2 must not exceed max_ay_mps2"));
    }
    // Hold k: reached at start_k, averaged over [start_k + settle, start_k + settle + average].
    let hold = settle + average;
    let starts: Vec<f64> = (0..speeds.len())
        .map(|k| k as f64 * (hold + ramp_s))
        .collect();
    let mut points = Vec::new();
    for (v, t) in speeds.iter().zip(&starts) {
        points.push(format!("[{t}, {v}]"));
        points.push(format!("[{}, {v}]", t + hold));
    }
    let duration = starts.last().map_or(hold, |t| t + hold);
    let distance: f64 = duration * speeds.last().copied().unwrap_or(1.0) + 10.0;
    let lap = 2.0 * std::f64::consts::PI * radius;
    // One lap takes at least 2π R / v: as many laps as seconds at most.
    ctx.bounded(
        distance / lap,
        "radius_m (laps of the circle, counted as seconds)",
    )?;
    let laps = (distance / lap).ceil() as usize;
    let segments =
        vec![format!("{{ type = \"arc\", length_m = {lap}, radius_m = {radius} }}"); laps];
    let body = format!(
        "\n[reference]\npoints = [{}]\n\n[controller]\nkind = \"speed_pi\"\n\n[path]\nsegments = [{}]\n\n[driver]\nkind = \"stanley\"\n",
        points.join(", "),
        segments.join(", ")
    );
    let scenario = ctx.scenario(duration, speeds.first().copied().unwrap_or(0.0), &body)?;
    let run = ctx.run(None, scenario, &[])?;
    // A driven wheel that lifts off in the turn and spins up under the speed controller's
    // torque ends the series at its limit, as a rollover does (the limit says which).
    if !run
        .stop_reason
        .as_ref()
        .is_some_and(|r| r.contains("ran away"))
    {
        ctx.physical_unless_rollover(&run, "the speed steps")?;
    }
    let t = run.col("t_s")?;
    let t_end = t.last().copied().unwrap_or(0.0);
    let speed: Vec<f64> = run
        .col("vx_mps")?
        .iter()
        .zip(run.col("vy_mps")?)
        .map(|(x, y)| x.hypot(*y))
        .collect();
    let r = run.col("yaw_rate_radps")?;
    let ay = run.col("ay_mps2")?;
    let e = run.col("lateral_error_m")?;
    let steer = run.steer(&ctx.model)?;
    // Roll and each axle's lateral load-transfer moment Σ −y_i Z_i (positive to the right,
    // the outside of a left turn), for the roll gradient and the front share.
    let roll = run.col("roll_rad")?;
    let front = ctx.model.front_wheels();
    let mut transfer = [vec![0.0; t.len()], vec![0.0; t.len()]];
    for (i, w) in ctx.model.wheels.iter().enumerate() {
        let z = run.col(&format!("fz{}_n", w.number))?;
        let axle = &mut transfer[usize::from(!front[i])];
        for (m, z) in axle.iter_mut().zip(z) {
            *m -= w.centre_cs.y * z;
        }
    }
    let mut rolls: Vec<(f64, f64, f64)> = Vec::new();
    let mut turns: Vec<SteadyTurn> = Vec::new();
    let mut limit: Option<Value> = None;
    for (v, start) in speeds.iter().zip(&starts) {
        let (from, to) = (start + settle, start + hold);
        let window = |y: &[f64]| metrics::mean_over(t, y, from, to);
        let reason = if to > t_end + 1e-9 {
            Some(
                run.stop_reason
                    .clone()
                    .unwrap_or_else(|| "the run ended".into()),
            )
        } else {
            let (Some(v_m), Some(r_m), Some(ay_m), Some(d_m)) =
                (window(&speed), window(r), window(ay), window(&steer))
            else {
                return Err(missing(
                    ctx,
                    "no samples in an averaging window: log more often",
                ));
            };
            let e_max = t
                .iter()
                .zip(e)
                .filter(|(ti, _)| (*start..=to).contains(*ti))
                .map(|(_, e)| e.abs())
                .fold(0.0, f64::max);
            let r_sq: Vec<f64> = r.iter().map(|x| (x - r_m).powi(2)).collect();
            let r_std = window(&r_sq).unwrap_or(0.0).sqrt();
            if e_max > max_e {
                Some(format!(
                    "the driver could not hold the circle: lateral error {e_max:.2} m > {max_e} m"
                ))
            } else if r_std > 0.05 * r_m.abs() {
                Some(format!(
                    "the yaw rate did not settle: standard deviation {r_std:.3} rad/s, mean {r_m:.3} rad/s"
                ))
            } else {
                turns.push(SteadyTurn::new(v_m, r_m, ay_m, d_m, l));
                let (roll_m, front_m, rear_m) = (
                    window(roll).unwrap_or(0.0),
                    window(&transfer[0]).unwrap_or(0.0),
                    window(&transfer[1]).unwrap_or(0.0),
                );
                rolls.push((ay_m, roll_m, front_m / (front_m + rear_m)));
                None
            }
        };
        if let Some(reason) = reason {
            limit = Some(json!({"speed_mps": v, "t_s": start, "reason": reason}));
            break;
        }
    }
    // ISO 4138's 0.25–1 m/s², widened a little: a speed step aimed at an end lands beside it.
    let window = metrics::gradient_window(0.25, 1.0);
    let fit = metrics::understeer_gradient(&turns, window);
    let gradient = fit.map(|(k, _)| k);
    // Roll per lateral acceleration, and the front axle's share of the load-transfer moment,
    // over the same window.
    let in_window: Vec<&(f64, f64, f64)> = rolls
        .iter()
        .filter(|(ay, _, _)| (window[0]..=window[1]).contains(&ay.abs()))
        .collect();
    let roll_points: Vec<(f64, f64)> = in_window.iter().map(|(ay, r, _)| (*ay, *r)).collect();
    let roll_gradient = metrics::least_squares_line(&roll_points).map(|(k, _)| k);
    let front_share = (!in_window.is_empty())
        .then(|| in_window.iter().map(|(_, _, f)| f).sum::<f64>() / in_window.len() as f64);
    let held = turns.last().map(|p| p.ay_mps2);
    let kinematic = l / radius;
    let ay: Vec<f64> = turns.iter().map(|p| p.ay_mps2).collect();
    let deg = |x: f64| x.to_degrees();
    let delta: Vec<f64> = turns.iter().map(|p| deg(p.road_wheel_angle_rad)).collect();
    let mut p = panel(
        &format!(
            "R = {radius} m: understeer gradient {}",
            gradient.map_or("n/a".into(), |k| format!("{:.3} mrad/(m/s²)", k * 1e3))
        ),
        "lateral acceleration a_y [m/s²]",
        "mean front road-wheel angle δ [°]",
        vec![curve(
            "kinematic δ = L/R",
            &[0.0, ay.iter().copied().fold(1.0, f64::max)],
            &[deg(kinematic); 2],
        )],
    );
    p.markers.push(curve("measured (steady)", &ay, &delta));
    p.legend = Some(SeriesLabelPosition::UpperLeft);
    figure(ctx, 1, "ISO 4138 constant radius", vec![p])?;
    Ok(json!({
        "understeer_gradient_rad_per_mps2": gradient,
        "gradient_points": fit.map_or(0, |(_, n)| n),
        "roll_gradient_rad_per_mps2": roll_gradient,
        "front_load_transfer_share": front_share,
        "gradient_ay_range_mps2": window,
        "wheelbase_m": l,
        "kinematic_steer_rad": kinematic,
        "max_steady_ay_mps2": held,
        "limit": limit,
        "table": turns,
    }))
}

/// ISO 7401 step steer: a road-wheel step (through the steering actuator) at `step_time_s`,
/// the speed held; the steady state is the mean over the last `steady_s`.
fn step_steer(ctx: &mut Ctx) -> Result<Value, AppError> {
    let v = ctx.speed_mps;
    let l = ctx.wheelbase_m();
    let amplitude = ctx
        .values
        .get("amplitude_rad")
        .copied()
        .unwrap_or(ctx.p("target_ay_mps2") * l / (v * v));
    let (t_step, duration) = (ctx.p("step_time_s"), ctx.p("duration_s"));
    let steady_from = duration - ctx.p("steady_s");
    if steady_from <= t_step {
        return Err(missing(
            ctx,
            "steady_s must end after the step: duration_s - steady_s > step_time_s",
        ));
    }
    let csv = steer_csv(&[(0.0, 0.0), (t_step, 0.0), (t_step + 0.001, amplitude)]);
    let body = held_speed(v) + open_loop_driver();
    let scenario = ctx.scenario(duration, v, &body)?;
    let run = ctx.run(None, scenario, &[("steer.csv", csv)])?;
    ctx.physical(&run, "the step steer")?;
    let t = run.col("t_s")?;
    let steer = run.steer(&ctx.model)?;
    let r = run.col("yaw_rate_radps")?;
    let ay = run.col("ay_mps2")?;
    let m = metrics::step_response(t, &steer, r, steady_from)
        .ok_or_else(|| missing(ctx, "the yaw rate never reached 90 % of its steady value"))?;
    let speed = metrics::mean_over(t, run.col("vx_mps")?, steady_from, duration);
    let ay_ss = metrics::mean_over(t, ay, steady_from, duration);
    let scaled: Vec<f64> = steer.iter().map(|d| d * m.yaw_rate_gain_per_s).collect();
    figure(
        ctx,
        1,
        &format!("ISO 7401 step steer at {v:.1} m/s"),
        vec![
            panel(
                &format!(
                    "gain {:.2} 1/s, response time {:.3} s, overshoot {:.1} %",
                    m.yaw_rate_gain_per_s,
                    m.response_time_s,
                    m.overshoot * 100.0
                ),
                "time [s]",
                "yaw rate [rad/s]",
                vec![
                    curve("yaw rate r", t, r),
                    curve("road-wheel angle δ × steady gain", t, &scaled),
                ],
            ),
            panel(
                "lateral acceleration",
                "time [s]",
                "a_y [m/s²]",
                vec![curve("a_y at the COG", t, ay)],
            ),
        ],
    )?;
    Ok(json!({
        "yaw_rate_gain_per_s": m.yaw_rate_gain_per_s,
        "response_time_s": m.response_time_s,
        "peak_response_time_s": m.peak_response_time_s,
        "overshoot": m.overshoot,
        "steady_steer_rad": m.steady_steer_rad,
        "steady_yaw_rate_radps": m.steady_yaw_rate_radps,
        "steady_ay_mps2": ay_ss,
        "steady_speed_mps": speed,
        "kinematic_yaw_rate_gain_per_s": speed.map(|v| v / l),
        "commanded_step_rad": amplitude,
    }))
}

/// The width over the tyres and the body-frame footprint (about the COG): every wheel's contact
/// point ± half the tyre width across, their convex hull.
fn footprint(ctx: &Ctx, tyre_width_m: f64) -> (f64, Vec<Xy>) {
    let cog = ctx.model.cog_cs();
    let points: Vec<Xy> = ctx
        .model
        .wheels
        .iter()
        .flat_map(|w| {
            let (x, y) = (w.centre_cs.x - cog.x, w.centre_cs.y - cog.y);
            [[x, y + 0.5 * tyre_width_m], [x, y - 0.5 * tyre_width_m]]
        })
        .collect();
    let ys = points.iter().map(|p| p[1]);
    let width = ys.clone().fold(f64::NEG_INFINITY, f64::max) - ys.fold(f64::INFINITY, f64::min);
    (width, metrics::convex_hull(&points))
}

/// The tyre width: the length of the first cylinder among each wheel link's collision, then
/// visual, shapes in the URDF (the widest wheel's).
fn urdf_tyre_width_m(ctx: &Ctx) -> Result<f64, AppError> {
    use evsim_vehicle::urdf::Geometry;
    let robot = evsim_vehicle::read_urdf(&ctx.vehicle)?;
    ctx.model
        .wheels
        .iter()
        .filter_map(|w| {
            let link = robot.link(&ctx.model.links[w.link].name)?;
            link.collisions.iter().chain(&link.visuals).find_map(|s| match s.geometry {
                Geometry::Cylinder { length_m, .. } => Some(length_m),
                _ => None,
            })
        })
        .reduce(f64::max)
        .ok_or_else(|| {
            missing(
                ctx,
                "the URDF's wheel links have no cylinder to take the tyre width from: give --set tyre_width_m=...",
            )
        })
}

/// ISO 3888-2 double lane change: the track for the vehicle's width over the tyres, a Stanley
/// driver on the lanes' centre line, the motors off from the start (the standard releases the
/// throttle at the entry). A cone is hit when its base centre lies inside the footprint (the
/// contact points ± half the tyre width, rigid with the chassis; steer ignored) at a logged
/// sample. The passing speed is searched by bisection, assuming that a speed passes when every
/// lower one does.
fn double_lane_change(ctx: &mut Ctx) -> Result<Value, AppError> {
    let tyre_width = match ctx.values.get("tyre_width_m") {
        Some(w) => *w,
        None => urdf_tyre_width_m(ctx)?,
    };
    let (width, hull) = footprint(ctx, tyre_width);
    let track = track::Track::iso_3888_2(width);
    let cones = track.cones();
    let run_up = ctx.p("run_up_m");
    let exit = track.lanes[2].x_end_m + 20.0;
    let path = track.centreline(-run_up, exit, 0.5);
    let mut path_csv = String::from("x_m,y_m\n");
    for [x, y] in &path {
        let _ = writeln!(path_csv, "{x},{y}");
    }
    let setup = LaneChangeSetup {
        run_up_m: run_up,
        exit_m: exit,
        path_csv,
        hull: hull.clone(),
        cones: cones.clone(),
    };
    let mut attempts: Vec<Attempt> = Vec::new();
    let attempt = |ctx: &mut Ctx, attempts: &mut Vec<Attempt>, v: f64| {
        lane_change_attempt(ctx, attempts, &setup, v)
    };
    let passes = |a: &Attempt| a.cones_hit == 0 && a.stop_reason.is_none();
    let nominal = attempt(ctx, &mut attempts, ctx.speed_mps)?;
    let (mut lo, mut hi) = (ctx.p("speed_min_mps"), ctx.p("speed_max_mps"));
    let tol = ctx.p("speed_tolerance_mps");
    let i_lo = attempt(ctx, &mut attempts, lo)?;
    let (max_passing, capped) = if !passes(&attempts[i_lo]) {
        (None, false)
    } else {
        let i_hi = attempt(ctx, &mut attempts, hi)?;
        if passes(&attempts[i_hi]) {
            (Some(i_hi), true)
        } else {
            let mut best = i_lo;
            while hi - lo > tol {
                let mid = 0.5 * (lo + hi);
                let i = attempt(ctx, &mut attempts, mid)?;
                if passes(&attempts[i]) {
                    lo = mid;
                    best = i;
                } else {
                    hi = mid;
                }
            }
            (Some(best), false)
        }
    };
    let a = &attempts[nominal];
    let outcome = |a: &Attempt| match &a.stop_reason {
        Some(r) if r.contains("rollover") => format!("{} cones hit, rolled over", a.cones_hit),
        Some(_) => format!("{} cones hit, left physics", a.cones_hit),
        None => format!("{} cones hit", a.cones_hit),
    };
    let mut plot = panel(
        &format!(
            "{:.1} m/s: {}; highest pass {}",
            a.speed_mps,
            outcome(a),
            max_passing.map_or("none".into(), |i| format!(
                "{:.1} m/s",
                attempts[i].speed_mps
            ))
        ),
        "x [m]",
        "y [m]",
        vec![
            curve(
                "path",
                &path.iter().map(|p| p[0]).collect::<Vec<_>>(),
                &path.iter().map(|p| p[1]).collect::<Vec<_>>(),
            ),
            curve(
                &format!("COG {:.1} m/s", a.speed_mps),
                &a.poses.iter().map(|p| p.0).collect::<Vec<_>>(),
                &a.poses.iter().map(|p| p.1).collect::<Vec<_>>(),
            ),
        ],
    );
    if let Some(b) = max_passing.map(|i| &attempts[i])
        && b.speed_mps != a.speed_mps
    {
        plot.curves.push(curve(
            &format!("COG {:.1} m/s (highest pass)", b.speed_mps),
            &b.poses.iter().map(|p| p.0).collect::<Vec<_>>(),
            &b.poses.iter().map(|p| p.1).collect::<Vec<_>>(),
        ));
    }
    let pick = |hit: bool| -> (Vec<f64>, Vec<f64>) {
        cones
            .iter()
            .zip(&a.hit)
            .filter(|(_, h)| **h == hit)
            .map(|(c, _)| (c[0], c[1]))
            .unzip()
    };
    let (cx, cy) = pick(false);
    plot.markers.push(curve("cone", &cx, &cy));
    let (hx, hy) = pick(true);
    if !hx.is_empty() {
        plot.markers
            .push(curve(&format!("hit at {:.1} m/s", a.speed_mps), &hx, &hy));
    }
    plot.legend = Some(SeriesLabelPosition::UpperLeft);
    figure(ctx, 1, "ISO 3888-2 double lane change", vec![plot])?;
    let search: Vec<Value> = attempts
        .iter()
        .map(|a| {
            json!({"speed_mps": a.speed_mps, "cones_hit": a.cones_hit, "stop_reason": a.stop_reason, "passed": passes(a)})
        })
        .collect();
    Ok(json!({
        "cones_hit": a.cones_hit,
        "physical": a.stop_reason.is_none(),
        "max_passing_speed_mps": max_passing.map(|i| attempts[i].speed_mps),
        "max_passing_speed_is_search_maximum": capped,
        "vehicle_width_m": width,
        "tyre_width_m": tyre_width,
        "footprint_m": hull,
        "lanes": track.lanes,
        "cones_m": cones,
        "search": search,
    }))
}

/// What every double-lane-change run shares.
struct LaneChangeSetup {
    run_up_m: f64,
    exit_m: f64,
    path_csv: String,
    hull: Vec<Xy>,
    cones: Vec<Xy>,
}

/// One double-lane-change run.
struct Attempt {
    speed_mps: f64,
    cones_hit: usize,
    hit: Vec<bool>,
    stop_reason: Option<String>,
    poses: Vec<(f64, f64, f64)>,
}

/// Runs the double lane change at `v` (rounded to 0.01 m/s) unless that speed was run;
/// returns its index in `attempts`.
fn lane_change_attempt(
    ctx: &mut Ctx,
    attempts: &mut Vec<Attempt>,
    setup: &LaneChangeSetup,
    v: f64,
) -> Result<usize, AppError> {
    let v = (v * 100.0).round() / 100.0;
    if let Some(i) = attempts.iter().position(|a| a.speed_mps == v) {
        return Ok(i);
    }
    let body = format!(
        "\n[reference]\npoints = [[0.0, {v}]]\n\n[controller]\nkind = \"coast\"\n\n\
         [path]\npoints_file = \"path.csv\"\nsmoothing_half_width_points = 0\n\n\
         [driver]\nkind = \"stanley\"\n"
    );
    let scenario = ctx.scenario((setup.run_up_m + setup.exit_m) / v + 1.0, v, &body)?;
    let run = ctx.run(
        Some(&format!("v_{v:05.2}_mps")),
        scenario,
        &[("path.csv", setup.path_csv.clone())],
    )?;
    ctx.physical_unless_rollover(&run, &format!("the attempt at {v:.2} m/s"))?;
    // The COG starts at the path's start, x = −run_up: x_m is the displacement from there.
    let poses: Vec<(f64, f64, f64)> = run
        .col("x_m")?
        .iter()
        .zip(run.col("y_m")?)
        .zip(run.col("yaw_rad")?)
        .map(|((x, y), yaw)| (x - setup.run_up_m, *y, *yaw))
        .collect();
    let hit = metrics::cones_hit(&setup.hull, &poses, &setup.cones);
    attempts.push(Attempt {
        speed_mps: v,
        cones_hit: hit.iter().filter(|h| **h).count(),
        hit,
        stop_reason: run.stop_reason,
        poses,
    });
    Ok(attempts.len() - 1)
}

/// A steer ramp from `t0` at `rate` (rad/s) for `duration` s, as schedule points.
fn ramp(t0: f64, rate: f64, duration: f64) -> Vec<(f64, f64)> {
    vec![(0.0, 0.0), (t0, 0.0), (duration, rate * (duration - t0))]
}

/// FMVSS 126 sine with dwell. First a slowly increasing steer at the same speed (the speed
/// held) gives the reference angle δ_ref, the measured front road-wheel angle at which a_y
/// first reaches 0.3 g, or 3/4 of the ramp's peak a_y if the vehicle cannot reach 0.3 g (the
/// manoeuvre then says so). Then FMVSS 126's series of sines with dwell, amplitudes 1.5 δ_ref,
/// 2.0 δ_ref, ... up to `amplitude_factor` δ_ref (or the one `amplitude_rad`), each a run of
/// its own with the motors off from the start (the standard's released throttle), steering to
/// the left first at 1 s. A rollover ends the series and is reported (a tall narrow vehicle
/// tips before it spins); any other exit from physics is an error. FMVSS 126 gives its angles
/// at the handwheel; ours are road-wheel angles.
fn sine_with_dwell(ctx: &mut Ctx) -> Result<Value, AppError> {
    let v = ctx.speed_mps;
    let (f, dwell) = (ctx.p("frequency_hz"), ctx.p("dwell_s"));
    let l = ctx.wheelbase_m();
    let rate = ctx.p("ramp_rate_radps");
    let target = 0.3 * G_MPS2;
    // Ramp to twice the kinematic angle of 0.5 g (room for understeer).
    let t0 = 1.0;
    let sis_duration = t0 + 2.0 * 0.5 * G_MPS2 * l / (v * v) / rate;
    let (reference, reference_ay, sis_peak_ay) = match ctx.values.get("amplitude_rad") {
        Some(_) => (None, None, None),
        None => {
            let body = held_speed(v) + open_loop_driver();
            let scenario = ctx.scenario(sis_duration, v, &body)?;
            let csv = steer_csv(&ramp(t0, rate, sis_duration));
            let run = ctx.run(
                Some("slowly_increasing_steer"),
                scenario,
                &[("steer.csv", csv)],
            )?;
            ctx.physical(&run, "the slowly increasing steer")?;
            let t = run.col("t_s")?;
            let ay = run.col("ay_mps2")?;
            let steer = run.steer(&ctx.model)?;
            let peak = ay.iter().copied().fold(0.0, f64::max);
            let level = target.min(0.75 * peak);
            let at = metrics::first_reaching(t, ay, level, t0).ok_or_else(|| {
                missing(
                    ctx,
                    "the slowly increasing steer gave no lateral acceleration",
                )
            })?;
            (metrics::interp(t, &steer, at), Some(level), Some(peak))
        }
    };
    // FMVSS 126's series: 1.5 δ_ref, then steps of 0.5 δ_ref up to amplitude_factor δ_ref;
    // or the one amplitude given.
    let amplitudes: Vec<(Option<f64>, f64)> = match (ctx.values.get("amplitude_rad"), reference) {
        (Some(a), _) => vec![(None, *a)],
        (None, Some(r)) => {
            let top = ctx.p("amplitude_factor");
            (0..)
                .map(|k| 1.5 + 0.5 * k as f64)
                .take_while(|f| *f <= top + 1e-9)
                .map(|f| (Some(f), f * r))
                .collect()
        }
        (None, None) => return Err(missing(ctx, "no reference angle")),
    };
    if amplitudes.is_empty() {
        return Err(missing(
            ctx,
            "amplitude_factor must be at least 1.5, FMVSS 126's first amplitude",
        ));
    }
    let steer_s = metrics::sine_with_dwell_duration_s(f, dwell);
    ctx.bounded(steer_s, "frequency_hz and dwell_s")?;
    let timing = DwellTiming {
        t0,
        steer_s,
        frequency_hz: f,
        dwell_s: dwell,
    };
    let off = dwell_series(ctx, &amplitudes, &timing, false)?;
    // With friction brakes, the same series again with ESC on (FMVSS 126 tests a vehicle
    // with its ESC; both are shown).
    let on = match ctx.model.brakes {
        Some(_) => Some(dwell_series(ctx, &amplitudes, &timing, true)?),
        None => None,
    };
    let mut panels = Vec::new();
    let runs: Vec<(&str, &DwellSeries)> = std::iter::once(("ESC off", &off))
        .chain(on.as_ref().map(|s| ("ESC on", s)))
        .collect();
    let last_runs: Vec<(String, &RunData, f64)> = runs
        .iter()
        .filter_map(|(label, s)| {
            s.last.as_ref().map(|(run, amplitude)| {
                let ended = if run.stop_reason.is_some() {
                    " (rolled over)"
                } else {
                    ""
                };
                (
                    format!("{label}, {:.2}°{ended}", amplitude.to_degrees()),
                    run,
                    *amplitude,
                )
            })
        })
        .collect();
    if !last_runs.is_empty() {
        let mut steer = Vec::new();
        let mut yaw = Vec::new();
        let mut lateral = Vec::new();
        for (label, run, _) in &last_runs {
            let t = run.col("t_s")?;
            let y = run.col("y_m")?;
            let y0 = metrics::interp(t, y, t0).unwrap_or(0.0);
            let deg: Vec<f64> = run
                .steer(&ctx.model)?
                .iter()
                .map(|d| d.to_degrees())
                .collect();
            let dy: Vec<f64> = y.iter().map(|v| v - y0).collect();
            steer.push(curve(label, t, &deg));
            yaw.push(curve(label, t, run.col("yaw_rate_radps")?));
            lateral.push(curve(label, t, &dy));
        }
        panels = vec![
            legend_at(
                panel(
                    "road-wheel angle (largest amplitude run)",
                    "time [s]",
                    "mean front road-wheel angle δ [°]",
                    steer,
                ),
                SeriesLabelPosition::UpperRight,
            ),
            legend_at(
                panel("yaw rate", "time [s]", "yaw rate r [rad/s]", yaw),
                SeriesLabelPosition::UpperRight,
            ),
            legend_at(
                panel(
                    "lateral displacement of the COG",
                    "time [s]",
                    "y − y(BOS) [m]",
                    lateral,
                ),
                SeriesLabelPosition::UpperLeft,
            ),
        ];
    }
    if !panels.is_empty() {
        figure(
            ctx,
            1,
            &format!("FMVSS 126 sine with dwell, {v:.1} m/s"),
            panels,
        )?;
    }
    let worst = off.series.last().cloned();
    Ok(json!({
        "largest_amplitude_run": worst,
        "series": off.series,
        "series_ended_by": off.ended,
        "fmvss126_yaw_ratio_limits_met": off.all_met(),
        "with_esc": on.as_ref().map(|s| json!({
            "largest_amplitude_run": s.series.last(),
            "series": s.series,
            "series_ended_by": s.ended,
            "fmvss126_yaw_ratio_limits_met": s.all_met(),
        })),
        "reference_angle_rad": reference,
        "reference_ay_mps2": reference_ay,
        "reference_is_0_3_g": reference_ay.map(|a| a >= target),
        "slowly_increasing_steer_peak_ay_mps2": sis_peak_ay,
        "beginning_of_steer_s": t0,
        "end_of_steer_s": t0 + steer_s,
    }))
}

/// When and how the sine with dwell steers.
struct DwellTiming {
    /// Beginning of steer, s.
    t0: f64,
    /// Length of the steer, s.
    steer_s: f64,
    frequency_hz: f64,
    dwell_s: f64,
}

/// One FMVSS 126 series: each amplitude's metrics, what ended it early, its last run.
struct DwellSeries {
    series: Vec<Value>,
    ended: Option<String>,
    last: Option<(RunData, f64)>,
}

impl DwellSeries {
    /// Whether every run of the series met both yaw-rate-ratio limits (None: no run).
    fn all_met(&self) -> Option<bool> {
        (!self.series.is_empty()).then(|| {
            self.series
                .iter()
                .all(|r| r["fmvss126_yaw_ratio_limits_met"] == json!(true))
        })
    }
}

/// Runs the sine with dwell at each amplitude (coasting, FMVSS 126's released throttle), with
/// ESC on or off, until one leaves physics (a rollover ends the series). A run whose yaw rate
/// never reverses (the vehicle ploughs on) has no peak to take the ratios of: reported so,
/// with the limits not met.
fn dwell_series(
    ctx: &mut Ctx,
    amplitudes: &[(Option<f64>, f64)],
    timing: &DwellTiming,
    esc: bool,
) -> Result<DwellSeries, AppError> {
    let v = ctx.speed_mps;
    let DwellTiming {
        t0,
        steer_s,
        frequency_hz: f,
        dwell_s: dwell,
    } = *timing;
    let end_of_steer = t0 + steer_s;
    let duration = end_of_steer + 2.0;
    // The steer crosses zero into its second half-wave (the reversal) half a period in.
    let reversal = t0 + 0.5 / f;
    let mut out = DwellSeries {
        series: Vec::new(),
        ended: None,
        last: None,
    };
    for &(factor, amplitude) in amplitudes {
        let n = (steer_s / 0.005).ceil() as usize;
        let mut points = vec![(0.0, 0.0)];
        points.extend((0..=n).map(|k| {
            let s = steer_s * k as f64 / n as f64;
            (t0 + s, metrics::sine_with_dwell_rad(s, amplitude, f, dwell))
        }));
        let esc_table = if esc {
            "\n[braking.esc]\nenabled = true\n"
        } else {
            ""
        };
        let body = format!(
            "\n[reference]\npoints = [[0.0, {v}]]\n\n[controller]\nkind = \"coast\"\n{}{esc_table}",
            open_loop_driver()
        );
        let scenario = ctx.scenario(duration, v, &body)?;
        let name = format!(
            "sine_with_dwell{}{}",
            factor.map_or(String::new(), |f| format!("_{f:.1}")),
            if esc { "_esc" } else { "" }
        );
        let run = ctx.run(Some(&name), scenario, &[("steer.csv", steer_csv(&points))])?;
        if let Some(reason) = &run.stop_reason {
            ctx.physical_unless_rollover(&run, &name)?;
            out.ended = Some(format!("{name}: {reason}"));
            out.last = Some((run, amplitude));
            break;
        }
        let t = run.col("t_s")?;
        let r = run.col("yaw_rate_radps")?;
        let y = run.col("y_m")?;
        // The second half-wave is to the right (negative) for a first steer to the left.
        let sign = -amplitude.signum();
        let ratio =
            |after: f64| metrics::yaw_rate_ratio(t, r, reversal, sign, end_of_steer + after);
        let r1 = ratio(1.0);
        let r175 = ratio(1.75).map(|p| p.0);
        let y0 = metrics::interp(t, y, t0);
        let displacement = metrics::interp(t, y, t0 + 1.07).zip(y0).map(|(a, b)| a - b);
        out.series.push(json!({
            "amplitude_factor": factor,
            "amplitude_rad": amplitude,
            "esc": esc,
            "yaw_rate_ratio_1_0_s": r1.map(|p| p.0),
            "yaw_rate_ratio_1_75_s": r175,
            "peak_yaw_rate_radps": r1.map(|p| p.1),
            "no_yaw_rate_reversal": r1.is_none(),
            "lateral_displacement_m": displacement,
            "fmvss126_yaw_ratio_limits_met": r1.is_some_and(|p| p.0.abs() <= 0.35)
                && r175.is_some_and(|x| x.abs() <= 0.20),
        }));
        out.last = Some((run, amplitude));
    }
    Ok(out)
}

/// `[braking]` with the pedal rising linearly from `brake_time_s` to `pedal` in `pedal_rise_s`,
/// ABS on or off.
fn pedal_braking(ctx: &Ctx, abs: bool) -> String {
    let (tb, rise, pedal) = (ctx.p("brake_time_s"), ctx.p("pedal_rise_s"), ctx.p("pedal"));
    format!(
        "\n[braking]\npedal = [[0.0, 0.0], [{tb}, 0.0], [{}, {pedal}]]\n\n[braking.abs]\nenabled = {abs}\n",
        tb + rise
    )
}

/// A run long enough to stop from `v` at half of μ g, after `brake_time_s` (a run that does
/// not is reported as `did_not_stop`).
fn braking_duration_s(ctx: &Ctx, v: f64, mu: f64) -> f64 {
    ctx.p("brake_time_s") + ctx.p("pedal_rise_s") + v / (mu.max(0.05) * G_MPS2 / 2.0) + 1.5
}

/// Speed below which a braked vehicle counts as stopped, m/s.
const STOPPED_MPS: f64 = 0.1;
/// A wheel counts as locked while r ω is below this share of the vehicle speed (a slip beyond
/// −95 %) for at least [`LOCKED_MIN_S`].
const LOCKED_SPEED_SHARE: f64 = 0.05;
/// See [`LOCKED_SPEED_SHARE`], s.
const LOCKED_MIN_S: f64 = 0.1;

/// What every braking run reports: how it ended; from the brake onset `onset_s` the stopping
/// distance (to the first sample below [`STOPPED_MPS`]), the time to stop, the MFDD (UN ECE
/// R13-H), the peak |slip| of each wheel and the wheels that locked (r ω below 5 % of the speed
/// for 0.1 s), both while the speed is above 10 % of its value at the onset (the MFDD's window
/// end; ABS lets go near standstill), the friction-brake and regenerated energy. A run that left physics,
/// or that spun (|heading error| beyond 90°), gets its status and no metrics.
fn braking_metrics(ctx: &Ctx, run: &RunData, onset_s: f64) -> Result<Value, AppError> {
    let t = run.col("t_s")?;
    let heading = run.col("heading_error_rad")?;
    let max_heading = heading.iter().map(|h| h.abs()).fold(0.0, f64::max);
    let spun = metrics::first_spun(heading);
    if let Some(reason) = &run.stop_reason {
        let status = if reason.contains("rollover") || reason.contains("pitch-over") {
            "rollover"
        } else {
            "diverged"
        };
        return Ok(json!({ "status": status, "stop_reason": reason }));
    }
    if let Some(i) = spun {
        return Ok(json!({
            "status": "spin",
            "stop_reason": format!("spun: heading error beyond 90° from t = {:.3} s", t[i]),
            "max_abs_heading_error_rad": max_heading,
        }));
    }
    let (vx, s_m) = (run.col("vx_mps")?, run.col("s_m")?);
    let stop = (0..t.len()).find(|&i| t[i] >= onset_s && vx[i] < STOPPED_MPS);
    let s0 = metrics::interp(t, s_m, onset_s);
    let min_speed = 0.1 * metrics::interp(t, vx, onset_s).unwrap_or(0.0);
    let mut peak_slip = serde_json::Map::new();
    let mut locked = Vec::new();
    for w in &ctx.model.wheels {
        let n = w.number;
        let slip = run.col(&format!("lambda{n}"))?;
        let omega = run.col(&format!("omega_w{n}_radps"))?;
        let moving = |i: usize| t[i] >= onset_s && vx[i] >= min_speed;
        let peak = (0..t.len())
            .filter(|&i| moving(i))
            .map(|i| slip[i].abs())
            .fold(0.0, f64::max);
        peak_slip.insert(n.to_string(), json!(peak));
        let mut since: Option<f64> = None;
        for i in 0..t.len() {
            let is_locked = moving(i) && (w.radius_m * omega[i]).abs() < LOCKED_SPEED_SHARE * vx[i];
            match (is_locked, since) {
                (true, None) => since = Some(t[i]),
                (false, _) => since = None,
                _ => {}
            }
            if let Some(t0) = since
                && t[i] - t0 >= LOCKED_MIN_S
            {
                locked.push(json!({ "wheel": n, "from_s": t0 }));
                break;
            }
        }
    }
    let last = |name: &str| run.series.col(name).ok().and_then(|c| c.last().copied());
    let mfdd = metrics::mean_fully_developed_deceleration(t, vx, s_m, onset_s);
    // Pitch per deceleration: the mean pitch (nose down) over the MFDD window, 0.8 v₀ to
    // 0.1 v₀, less the pitch at the onset, over the MFDD.
    let pitch = run.col("pitch_rad")?;
    let v0 = metrics::interp(t, vx, onset_s).unwrap_or(0.0);
    let in_window: Vec<f64> = (0..t.len())
        .filter(|&i| t[i] >= onset_s && vx[i] <= 0.8 * v0 && vx[i] >= 0.1 * v0)
        .map(|i| pitch[i])
        .collect();
    let pitch_gradient = mfdd
        .zip(metrics::interp(t, pitch, onset_s))
        .and_then(|(d, p0)| {
            (!in_window.is_empty() && d > 0.0)
                .then(|| (in_window.iter().sum::<f64>() / in_window.len() as f64 - p0) / d)
        });
    Ok(json!({
        "status": if stop.is_some() { "complete" } else { "did_not_stop" },
        "pitch_gradient_rad_per_mps2": pitch_gradient,
        "brake_onset_s": onset_s,
        "speed_at_onset_mps": metrics::interp(t, vx, onset_s),
        "stopping_distance_m": stop.zip(s0).map(|(i, s0)| s_m[i] - s0),
        "time_to_stop_s": stop.map(|i| t[i] - onset_s),
        "mean_deceleration_mps2": mfdd,
        "peak_slip": peak_slip,
        "locked_wheels": locked,
        "max_abs_heading_error_rad": max_heading,
        "friction_brake_energy_wh": last("e_brake_wh"),
        "regen_energy_wh": last("e_regen_wh"),
    }))
}

/// Full braking in a straight line from the speed on a uniform μ (`mu`, and `mu_low`), with
/// ABS and without: the pedal rises to `pedal` from `brake_time_s` in `pedal_rise_s` and the
/// motors coast (only the friction brakes act), as in a stopping-distance test. The ABS
/// efficiency is the MFDD over μ g, and without the drag's share (its mean over the MFDD
/// window over the mass), which on a low μ is not small.
fn straight_braking(ctx: &mut Ctx) -> Result<Value, AppError> {
    let v = ctx.speed_mps;
    let tb = ctx.p("brake_time_s");
    let mut results = serde_json::Map::new();
    let mut speed_curves = Vec::new();
    let mut slip_curves = Vec::new();
    for (surface, mu) in [("high_mu", ctx.p("mu")), ("low_mu", ctx.p("mu_low"))] {
        for abs in [true, false] {
            let name = format!("{surface}_{}", if abs { "abs" } else { "no_abs" });
            let body = format!(
                "\n[reference]\npoints = [[0.0, {v}]]\n\n[controller]\nkind = \"coast\"\n\n[friction]\nmu = {mu}\n{}",
                pedal_braking(ctx, abs)
            );
            let scenario = ctx.scenario(braking_duration_s(ctx, v, mu), v, &body)?;
            let run = ctx.run(Some(&name), scenario, &[])?;
            let mut m = braking_metrics(ctx, &run, tb)?;
            let mfdd = m["mean_deceleration_mps2"].as_f64();
            // The drag's share of the MFDD: its mean over the window, where v² falls about
            // linearly in distance, at v² = (v_b² + v_e²)/2 with v_b = 0.8 v₀, v_e = 0.1 v₀.
            let v_mean = m["speed_at_onset_mps"]
                .as_f64()
                .map(|v0| v0 * ((0.64 + 0.01) / 2.0f64).sqrt());
            let drag = v_mean.map(|v| ctx.model.aero.drag_force_n(v) / ctx.model.total_mass_kg());
            let mu_g = mu * ctx.model.gravity_mps2;
            m["mu"] = json!(mu);
            m["abs"] = json!(abs);
            m["abs_efficiency"] = json!(mfdd.map(|d| d / mu_g));
            m["mean_drag_deceleration_mps2"] = json!(drag);
            m["abs_efficiency_without_drag"] = json!(mfdd.zip(drag).map(|(d, a)| (d - a) / mu_g));
            if run.stop_reason.is_none() {
                let t = run.col("t_s")?;
                speed_curves.push(curve(&name, t, run.col("vx_mps")?));
                if surface == "high_mu" && abs {
                    // Up to the stop: at rest eq. (6)'s slip is dominated by ε.
                    let end = m["time_to_stop_s"]
                        .as_f64()
                        .map_or(t.len(), |ts| t.partition_point(|x| *x <= tb + ts));
                    for w in &ctx.model.wheels {
                        let n = w.number;
                        slip_curves.push(curve(
                            &format!("wheel {n}"),
                            &t[..end],
                            &run.col(&format!("lambda{n}"))?[..end],
                        ));
                    }
                }
            }
            results.insert(name, m);
        }
    }
    let mut panels = vec![legend_at(
        panel(
            &format!("speed (pedal {} from {tb} s)", ctx.p("pedal")),
            "time [s]",
            "speed v_x [m/s]",
            speed_curves,
        ),
        SeriesLabelPosition::UpperRight,
    )];
    if !slip_curves.is_empty() {
        panels.push(panel(
            &format!("slip with ABS, μ = {}", ctx.p("mu")),
            "time [s]",
            "slip ratio λ",
            slip_curves,
        ));
    }
    figure(
        ctx,
        1,
        &format!("straight-line full braking from {v:.1} m/s"),
        panels,
    )?;
    Ok(Value::Object(results))
}

/// ISO 14512 on μ-split: full braking (the pedal to `pedal`, by default the brakes' full
/// pressure, so that the wheels reach the ABS or locking limit) in a straight line, μ_high to
/// the left of the line y = `split_y_m` and μ_low to its right, with ABS and without, with a
/// lane-keeping driver and with the steering held straight. Before the pedal the speed PI
/// holds the speed; with the pedal down the motors do not drive.
///
/// The initial yaw acceleration is the mean over `yaw_window_s` from the brake onset, the
/// first sample at which the friction-brake torque Σ τ_b exceeds the drive torque Σ G T_m; it
/// is set beside M_z / I_z, the mean over the same window of the yaw moment of the logged
/// longitudinal tyre forces (M_z = −Σ y_i F_x,i, y_i from the COG) and of all the tyre forces
/// (+ Σ x_i F_y,i + Σ M_z,i) over the yaw inertia, and the largest 20 ms mean yaw acceleration
/// in the half second after onset beside the ideal peak-braking value Σ y_i μ_i Z_i / I_z
/// (each wheel braking at its road's friction limit under its static load; for a symmetric
/// four-wheel car (t/2)(μ_high − μ_low) Z_side / I_z).
fn mu_split_braking(ctx: &mut Ctx) -> Result<Value, AppError> {
    let v = ctx.speed_mps;
    let (tb, window) = (ctx.p("brake_time_s"), ctx.p("yaw_window_s"));
    let friction = format!(
        "\n[friction]\nmu = {}\n[[friction.windows]]\nregion = {{ half_plane = {{ point_m = [0.0, {}], normal = [0.0, -1.0] }} }}\nmu = {}\n",
        ctx.p("mu_high"),
        ctx.p("split_y_m"),
        ctx.p("mu_low")
    );
    let cog = ctx.model.cog_cs();
    let y: Vec<f64> = ctx
        .model
        .wheels
        .iter()
        .map(|w| w.centre_cs.y - cog.y)
        .collect();
    let x: Vec<f64> = ctx
        .model
        .wheels
        .iter()
        .map(|w| w.centre_cs.x - cog.x)
        .collect();
    let statics = ctx.model.static_wheel_loads_n();
    let iz = ctx.model.yaw_inertia_kgm2();
    let mut results = serde_json::Map::new();
    let mut panels_r = Vec::new();
    let mut panels_e = Vec::new();
    for abs in [true, false] {
        for (driver_name, driver) in [
            ("lane_keeping", "\n[driver]\nkind = \"lane_keeping\"\n"),
            ("no_driver", ""),
        ] {
            let name = format!("{}_{driver_name}", if abs { "abs" } else { "no_abs" });
            let body = format!(
                "{}{friction}{driver}{}",
                held_speed(v),
                pedal_braking(ctx, abs)
            );
            let duration = braking_duration_s(ctx, v, 0.5 * (ctx.p("mu_high") + ctx.p("mu_low")));
            let scenario = ctx.scenario(duration, v, &body)?;
            let run = ctx.run(Some(&name), scenario, &[])?;
            let t = run.col("t_s")?;
            // The brake onset: friction-brake torque above the drive torque.
            let column_sum = |names: &dyn Fn(usize) -> String, scale: &dyn Fn(usize) -> f64| {
                let cols: Vec<(&[f64], f64)> = ctx
                    .model
                    .wheels
                    .iter()
                    .enumerate()
                    .filter_map(|(i, w)| {
                        run.series.col(&names(w.number)).ok().map(|c| (c, scale(i)))
                    })
                    .collect();
                (0..t.len())
                    .map(|k| cols.iter().map(|(c, g)| c[k] * g).sum::<f64>())
                    .collect::<Vec<f64>>()
            };
            let brake = column_sum(&|n| format!("tb{n}_nm"), &|_| 1.0);
            let drive = column_sum(&|n| format!("torque_m{n}_nm"), &|i| {
                ctx.model.wheels[i].gear_ratio
            });
            let onset = (0..t.len())
                .find(|&k| t[k] >= tb && brake[k] > drive[k])
                .map_or(tb, |k| t[k]);
            let mut m = braking_metrics(ctx, &run, onset)?;
            m["abs"] = json!(abs);
            m["driver"] = json!(driver_name);
            if run.stop_reason.is_none() && m["status"] != "spin" {
                let r = run.col("yaw_rate_radps")?;
                let fx_moment = column_sum(&|n| format!("fx{n}_n"), &|i| -y[i]);
                let fy_moment = column_sum(&|n| format!("fy{n}_n"), &|i| x[i]);
                let aligning = column_sum(&|n| format!("mz{n}_nm"), &|_| 1.0);
                let tyre_moment: Vec<f64> = (0..t.len())
                    .map(|k| fx_moment[k] + fy_moment[k] + aligning[k])
                    .collect();
                // The largest mean yaw acceleration over 20 ms in the half second after onset.
                let peak_accel = (0..t.len())
                    .filter(|&k| t[k] >= onset && t[k] + 0.02 <= onset + 0.5)
                    .filter_map(|k| metrics::mean_rate(t, r, t[k], 0.02))
                    .fold(f64::NEG_INFINITY, f64::max);
                let mu_at_onset: Vec<f64> = ctx
                    .model
                    .wheels
                    .iter()
                    .map(|w| {
                        run.col(&format!("mu{}", w.number))
                            .ok()
                            .and_then(|c| metrics::interp(t, c, onset))
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                let ideal: f64 = (0..y.len())
                    .map(|i| y[i] * mu_at_onset[i] * statics[i])
                    .sum();
                let e = run.col("lateral_error_m")?;
                let steer = run.col("steer_cmd_rad")?;
                m["initial_yaw_acceleration_radps2"] =
                    json!(metrics::mean_rate(t, r, onset, window));
                let over_iz = |moment: &[f64]| {
                    metrics::mean_over(t, moment, onset, onset + window).map(|mz| mz / iz)
                };
                m["mz_longitudinal_over_iz_radps2"] = json!(over_iz(&fx_moment));
                m["mz_tyres_over_iz_radps2"] = json!(over_iz(&tyre_moment));
                m["peak_yaw_acceleration_radps2"] =
                    json!(peak_accel.is_finite().then_some(peak_accel));
                m["ideal_peak_yaw_acceleration_radps2"] = json!(ideal / iz);
                m["peak_yaw_rate_radps"] = json!(r.iter().map(|x| x.abs()).fold(0.0, f64::max));
                m["max_lateral_deviation_m"] = json!(e.iter().map(|x| x.abs()).fold(0.0, f64::max));
                m["max_steer_rad"] = json!(steer.iter().map(|x| x.abs()).fold(0.0, f64::max));
                m["final_yaw_rad"] = json!(run.col("yaw_rad")?.last());
                panels_r.push(curve(&name, t, r));
                panels_e.push(curve(&name, t, e));
            } else if run.stop_reason.is_none() {
                // A spun run, drawn up to its spin.
                let end = metrics::first_spun(run.col("heading_error_rad")?).unwrap_or(t.len());
                let label = format!("{name} (spun at {:.2} s)", t[end.min(t.len() - 1)]);
                let (r, e) = (run.col("yaw_rate_radps")?, run.col("lateral_error_m")?);
                panels_r.push(curve(&label, &t[..end], &r[..end]));
                panels_e.push(curve(&label, &t[..end], &e[..end]));
            }
            results.insert(name, m);
        }
    }
    figure(
        ctx,
        1,
        &format!(
            "μ-split braking from {v:.1} m/s (μ {} left, {} right), pedal {}",
            ctx.p("mu_high"),
            ctx.p("mu_low"),
            ctx.p("pedal")
        ),
        vec![
            legend_at(
                panel(
                    &format!("yaw rate (pedal from {tb} s)"),
                    "time [s]",
                    "yaw rate [rad/s]",
                    panels_r,
                ),
                SeriesLabelPosition::UpperRight,
            ),
            legend_at(
                panel(
                    "lateral deviation from the straight line (left positive)",
                    "time [s]",
                    "lateral deviation [m]",
                    panels_e,
                ),
                SeriesLabelPosition::UpperLeft,
            ),
        ],
    )?;
    results.insert("yaw_acceleration_window_s".into(), json!(window));
    Ok(Value::Object(results))
}

/// A slow road-wheel ramp at constant speed (held) to wheel lift and rollover. The ramp's rate
/// is given as a kinematic lateral-acceleration rate (v² δ̇ / L), so it is quasi-steady at any
/// speed. Rollover is the expected end, and the result; the run ending otherwise is reported
/// as "no rollover" with the highest lateral acceleration reached.
fn tip_over(ctx: &mut Ctx) -> Result<Value, AppError> {
    let v = ctx.speed_mps;
    let l = ctx.wheelbase_m();
    let rate = ctx.p("ay_rate_mps2_per_s") * l / (v * v);
    let t0 = ctx.p("ramp_start_s");
    let duration = t0 + ctx.p("max_kinematic_ay_mps2") / ctx.p("ay_rate_mps2_per_s");
    ctx.bounded(duration, "max_kinematic_ay_mps2 and ay_rate_mps2_per_s")?;
    let body = held_speed(v) + open_loop_driver();
    let scenario = ctx.scenario(duration, v, &body)?;
    let run = ctx.run(
        None,
        scenario,
        &[("steer.csv", steer_csv(&ramp(t0, rate, duration)))],
    )?;
    ctx.physical_unless_rollover(&run, "the steer ramp")?;
    let t = run.col("t_s")?;
    let ay = run.col("ay_mps2")?;
    // The inner wheels of a left turn are on the left.
    let inner: Vec<&evsim_vehicle::model::WheelModel> = ctx
        .model
        .wheels
        .iter()
        .filter(|w| w.centre_cs.y > ctx.model.cog_cs().y + 1e-9)
        .collect();
    let mut lift: Option<(f64, usize, usize)> = None;
    let mut loads = Vec::new();
    for w in &inner {
        let fz = run.col(&format!("fz{}_n", w.number))?;
        if let Some((tl, i)) = metrics::first_unloaded(t, fz)
            && lift.is_none_or(|(t_best, _, _)| tl < t_best)
        {
            lift = Some((tl, i, w.number));
        }
    }
    for w in &ctx.model.wheels {
        loads.push(curve(
            &format!("F_z{}", w.number),
            t,
            run.col(&format!("fz{}_n", w.number))?,
        ));
    }
    let summary_path = ctx.out.join("summary.json");
    let summary: Value = std::fs::read_to_string(&summary_path)
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or(Value::Null);
    let ay_lift = lift.map(|(_, i, _)| ay[i]);
    // The steady-state formulas use V r; at the lift the two differ by v̇_y (the sideslip grows).
    let (vx, vy, r) = (
        run.col("vx_mps")?,
        run.col("vy_mps")?,
        run.col("yaw_rate_radps")?,
    );
    let centripetal_lift = lift.map(|(_, i, _)| vx[i].hypot(vy[i]) * r[i]);
    let ay_max = ay.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let roll: Vec<f64> = run
        .col("roll_rad")?
        .iter()
        .map(|r| r.to_degrees())
        .collect();
    figure(
        ctx,
        1,
        &format!("Tip-over: steer ramp at {v:.1} m/s"),
        vec![
            panel(
                &format!(
                    "inner wheel lift at a_y = {}; {}",
                    ay_lift.map_or("n/a".into(), |a| format!("{a:.2} m/s²")),
                    if run.stop_reason.is_some() {
                        "rollover"
                    } else {
                        "no rollover"
                    }
                ),
                "time [s]",
                "a_y [m/s²]",
                vec![curve("a_y at the COG", t, ay)],
            ),
            legend_at(
                panel("wheel loads", "time [s]", "F_z [N]", loads),
                SeriesLabelPosition::UpperLeft,
            ),
            panel(
                "roll",
                "time [s]",
                "roll [°]",
                vec![curve("roll relative to the road", t, &roll)],
            ),
        ],
    )?;
    Ok(json!({
        "ay_at_wheel_lift_mps2": ay_lift,
        "centripetal_ay_at_wheel_lift_mps2": centripetal_lift,
        "wheel_lift": lift.map(|(tl, _, n)| json!({"t_s": tl, "wheel": n})),
        "rollover": run.stop_reason.is_some(),
        "rollover_event": summary.get("rollover"),
        "stop_reason": run.stop_reason,
        "max_ay_mps2": ay_max,
        "steer_rate_radps": rate,
    }))
}

#[cfg(test)]
mod tests {
    use super::SCENARIO_KEYS;

    #[test]
    fn the_scenario_keys_are_the_scenario_files_fields() {
        // serde names every field it expects when it meets one it does not know.
        let err = match toml::from_str::<evsim_sim::Scenario>("zzz_not_a_field = 1") {
            Err(e) => e.to_string(),
            Ok(_) => String::new(),
        };
        let (_, expected) = err.split_once("expected one of").unwrap_or_default();
        let mut fields: Vec<&str> = expected
            .split(',')
            .map(|f| f.trim().trim_matches('`'))
            .filter(|f| !f.is_empty())
            .collect();
        let mut keys = SCENARIO_KEYS.to_vec();
        fields.sort_unstable();
        keys.sort_unstable();
        assert_eq!(fields, keys, "{err}");
    }
}
