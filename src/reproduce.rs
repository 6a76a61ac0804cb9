//! `evsim reproduce`: the paper's Test 1 (Methods 1–4) and Test 2 (Strategies S1–S4) run in
//! parallel, measured, compared with the paper's numbers and claims, written up as
//! `report.md` / `report.json` with the figures.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use evsim_sim::Scenario;
use evsim_sim::sim::SLIP_STATS_MIN_SPEED_MPS;

use crate::AppError;
use crate::runner::{RunSpec, check_all, run_dir, run_each};
use crate::series::Series;

/// Which tests to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// Test 1 only.
    Test1,
    /// Test 2 only.
    Test2,
    /// Both.
    All,
}

/// Test 1's methods and Test 2's strategies: (scenario key, label).
pub const METHODS: [(&str, &str); 4] = [
    ("m1", "Method 1"),
    ("m2", "Method 2"),
    ("m3", "Method 3"),
    ("m4", "Method 4"),
];
/// See [`METHODS`].
pub const STRATEGIES: [(&str, &str); 7] = [
    ("s1a", "S1-A"),
    ("s1b", "S1-B"),
    ("s2a", "S2-A"),
    ("s2b", "S2-B"),
    ("s3", "S3"),
    ("s4a", "S4-A"),
    ("s4b", "S4-B"),
];

/// Simulated duration of Test 2 in `--quick` mode (the first two friction drops), s.
pub const QUICK_TEST2_S: f64 = 400.0;

/// What `evsim reproduce` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// Which tests.
    pub which: Which,
    /// Shortened Test 2 ([`QUICK_TEST2_S`]).
    pub quick: bool,
    /// Also run every method and strategy in full 3D ([`Variant::FULL_3D`]).
    pub full_3d: bool,
    /// Also run every method and strategy with the driver following the trace's position
    /// ([`Variant::CatchUp`]), so that all cover the same distance.
    pub equal_distance: bool,
    /// No progress bars.
    pub quiet: bool,
    /// The runs' time-series format (default: the scenarios' `log_format`).
    pub format: Option<evsim_sim::output::SeriesFormat>,
}

/// How the chassis moves in a run of the paper's tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// As in the paper: the chassis kept in the x–z plane (the scenario files as written).
    Locked,
    /// Full 3D: the lock lifted, a lane-keeping driver holding the straight line.
    Lane,
    /// Full 3D with the lane-keeping driver, and each low-friction window only where
    /// y <= [`SPLIT_BOUNDARY_Y_M`]: under the right front and the rear wheel, while the left
    /// front wheel keeps the high friction (a μ-split during the windows, the smallest
    /// asymmetry the paper's tests meet on a real road).
    LaneSplit,
    /// As in the paper (x–z lock), but the driver follows the trace's position instead of its
    /// speed (`reference.follow = "position"`): a run that slipped catches up, and every run
    /// covers the trace's distance.
    CatchUp,
}

/// Left edge of the low-friction strip of [`Variant::LaneSplit`], m (world y): halfway between
/// the rear wheel's track (y = 0) and the left front wheel's (y = 0.55 m), so that neither
/// crosses it at the lateral deviations the driver allows (< 0.2 m measured).
pub const SPLIT_BOUNDARY_Y_M: f64 = 0.25;

/// A run whose heading left the path's by more than this spun out, rad (about 29°).
pub const SPIN_OUT_HEADING_RAD: f64 = 0.5;

impl Variant {
    /// The variants `--full-3d` adds.
    pub const FULL_3D: [Variant; 2] = [Variant::Lane, Variant::LaneSplit];

    /// The folder of a test's runs: `test1`, `test1_3d`, `test1_3d_split`.
    pub fn folder(self, test: &str) -> String {
        match self {
            Self::Locked => test.to_string(),
            Self::Lane => format!("{test}_3d"),
            Self::LaneSplit => format!("{test}_3d_split"),
            Self::CatchUp => format!("{test}_catch_up"),
        }
    }

    /// A short description for the report.
    pub fn title(self) -> &'static str {
        match self {
            Self::Locked => "x–z lock (as the paper)",
            Self::Lane => "full 3D, lane keeping",
            Self::LaneSplit => "full 3D, lane keeping, μ-split windows",
            Self::CatchUp => "x–z lock, following the trace's position",
        }
    }

    /// The label's suffix of a run in this variant.
    fn suffix(self) -> &'static str {
        match self {
            Self::Locked => "",
            Self::Lane => " 3D",
            Self::LaneSplit => " 3D split",
            Self::CatchUp => " catching up",
        }
    }

    /// The overrides that turn `scenario` (one of the paper's tests) into this variant.
    fn overrides(self, scenario: &Path) -> Result<Vec<String>, AppError> {
        let mut o = Vec::new();
        match self {
            Self::Locked => return Ok(o),
            Self::CatchUp => {
                o.push("reference.follow=\"position\"".to_string());
                return Ok(o);
            }
            Self::Lane | Self::LaneSplit => {}
        }
        o.push("physics.longitudinal_only=false".to_string());
        o.push("driver.kind=\"lane_keeping\"".to_string());
        if self == Self::LaneSplit {
            let resolved = Scenario::load(scenario, &[])?;
            let mut windows = Vec::new();
            for (i, w) in resolved.scenario.friction.windows.iter().enumerate() {
                if w.region.is_some() {
                    return Err(AppError::Format {
                        path: scenario.to_path_buf(),
                        message: format!(
                            "friction.windows[{i}] has a region already; the μ-split variant needs windows without one"
                        ),
                    });
                }
                let mut split = w.clone();
                split.region = Some(evsim_road::Region::HalfPlane {
                    point_m: [0.0, SPLIT_BOUNDARY_Y_M],
                    normal: [0.0, -1.0],
                });
                windows.push(split);
            }
            let value = toml::Value::try_from(&windows)
                .map_err(|e| AppError::Internal(format!("friction windows as TOML: {e}")))?;
            o.push(format!("friction.windows={value}"));
        }
        Ok(o)
    }
}

/// The paper's numbers (`scenarios/paper.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperValues {
    /// Test 1.
    pub test1: PaperTest1,
    /// Test 2.
    pub test2: PaperTest2,
}

/// The paper's Test 1 numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperTest1 {
    /// Window of Fig. 8, s.
    pub window_s: [f64; 2],
    /// Energy per method, Wh.
    pub energy_wh: BTreeMap<String, f64>,
}

/// The paper's Test 2 numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperTest2 {
    /// Reduction of S3 against S1-A, %.
    pub s3_reduction_vs_s1a_pct: f64,
    /// Energy per strategy, Wh.
    pub energy_wh: BTreeMap<String, f64>,
}

impl PaperValues {
    /// Reads the file.
    pub fn load(path: &Path) -> Result<Self, AppError> {
        let text = std::fs::read_to_string(path).map_err(AppError::io(path))?;
        toml::from_str(&text).map_err(|e| AppError::Format {
            path: path.to_path_buf(),
            message: evsim_vehicle::toml_error_message(&text, &e),
        })
    }
}

/// What the report reads from a run's summary: a `Summary` just made, or a `summary.json`
/// read back (its other fields are ignored).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SummaryNumbers {
    /// Σ∫P_in dt, Wh.
    pub energy_wh: f64,
    /// Distance, m.
    pub distance_m: f64,
    /// RMS speed error, m/s.
    pub rms_speed_error_mps: f64,
    /// Final SOC.
    pub final_soc: f64,
    /// Worst joint error, m.
    pub max_joint_error_m: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Simulated time, s (the time series must end there).
    pub duration_s: f64,
}

impl From<&evsim_sim::output::Summary> for SummaryNumbers {
    fn from(s: &evsim_sim::output::Summary) -> Self {
        Self {
            duration_s: s.duration_s,
            energy_wh: s.energy_wh,
            distance_m: s.distance_m,
            rms_speed_error_mps: s.rms_speed_error_mps,
            final_soc: s.final_soc,
            max_joint_error_m: s.max_joint_error_m,
            wall_time_s: s.wall_time_s,
        }
    }
}

/// The measured numbers of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMetrics {
    /// Key (`m1`, `s3`, …).
    pub key: String,
    /// Label (`Method 1`, `S3`, …).
    pub label: String,
    /// Σ∫P_in dt, Wh.
    pub energy_wh: f64,
    /// The paper's energy, Wh.
    pub paper_energy_wh: Option<f64>,
    /// Distance, m.
    pub distance_m: f64,
    /// RMS speed error, m/s.
    pub rms_speed_error_mps: f64,
    /// Final SOC.
    pub final_soc: f64,
    /// Mean of the slip index (33) over the Test 1 window (Test 1 only).
    pub slip_index_mean: Option<f64>,
    /// Max of the slip index (33) over the window.
    pub slip_index_max: Option<f64>,
    /// Max front-wheel slip (wheels 1, 2) in the window.
    pub front_slip_max: Option<f64>,
    /// Max rear-wheel slip (wheel 3) in the window.
    pub rear_slip_max: Option<f64>,
    /// Worst joint error of the run, m.
    pub max_joint_error_m: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
}

/// One claim of the paper, checked against our numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Claim {
    /// The claim as the paper makes it.
    pub claim: String,
    /// How it is decided, with our numbers.
    pub evidence: String,
    /// Whether our numbers reproduce it.
    pub reproduced: bool,
}

/// One run of the paper's tests in full 3D.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run3d {
    /// The measured numbers, when the run completed.
    pub metrics: Option<RunMetrics>,
    /// Key (`m1`, `s3`, …).
    pub key: String,
    /// Label (`Method 1`, `S3`, …).
    pub label: String,
    /// Largest |lateral deviation| from the straight path, m.
    pub max_lateral_error_m: Option<f64>,
    /// Largest |heading error| against the path, rad.
    pub max_heading_error_rad: Option<f64>,
    /// Largest |steering command| (road-wheel angle), rad.
    pub max_steer_rad: Option<f64>,
    /// The run failed, or its heading left the path's by more than [`SPIN_OUT_HEADING_RAD`].
    pub spun_out: bool,
    /// Why the run failed, if it did.
    pub error: Option<String>,
}

/// One test run in one full-3D variant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report3d {
    /// `test1` or `test2`.
    pub test: String,
    /// The variant.
    pub variant: Variant,
    /// Its runs, in the order of [`METHODS`] or [`STRATEGIES`].
    pub runs: Vec<Run3d>,
    /// The paper's claims decided from these runs, as for the locked ones (in the same
    /// order); empty when a run failed.
    pub claims: Vec<Claim>,
}

/// Everything `report.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Shortened runs (`--quick`): not comparable with the paper.
    pub quick: bool,
    /// Test 1 runs.
    pub test1: Vec<RunMetrics>,
    /// Test 2 runs.
    pub test2: Vec<RunMetrics>,
    /// Energy reduction of S3 against S1-A, %.
    pub s3_reduction_vs_s1a_pct: Option<f64>,
    /// The claims.
    pub claims: Vec<Claim>,
    /// The tests in full 3D (`--full-3d`), per test and variant.
    pub full_3d: Vec<Report3d>,
    /// The tests with the driver following the trace's position (`--equal-distance`).
    pub catch_up: Vec<Report3d>,
    /// Wall time of all runs, s.
    pub wall_time_s: f64,
}

/// One planned run of a reproduction.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// `test1` or `test2`.
    pub test: &'static str,
    /// How the chassis moves.
    pub variant: Variant,
    /// Method or strategy key.
    pub key: &'static str,
    /// Its label.
    pub label: &'static str,
    /// The run.
    pub spec: RunSpec,
}

/// The runs of a reproduction: the paper's tests as written, then (with `full_3d`) the same in
/// every variant of [`Variant::FULL_3D`], then (with `equal_distance`) in [`Variant::CatchUp`].
pub fn plan(scenarios: &Path, out: &Path, opts: &Options) -> Result<Vec<Planned>, AppError> {
    let mut variants = vec![Variant::Locked];
    if opts.full_3d {
        variants.extend(Variant::FULL_3D);
    }
    if opts.equal_distance {
        variants.push(Variant::CatchUp);
    }
    let mut planned = Vec::new();
    for variant in variants {
        for (test, runs, setting) in [
            ("test1", &METHODS[..], "controller.method"),
            ("test2", &STRATEGIES[..], "controller.strategy"),
        ] {
            let skip = match opts.which {
                Which::Test1 => test != "test1",
                Which::Test2 => test != "test2",
                Which::All => false,
            };
            if skip {
                continue;
            }
            let scenario = scenarios.join(format!("{test}.toml"));
            let shape = variant.overrides(&scenario)?;
            for &(key, label) in runs {
                let mut overrides = vec![format!("{setting}=\"{key}\"")];
                if opts.quick && test == "test2" {
                    overrides.push(format!("duration_s={QUICK_TEST2_S}"));
                }
                overrides.extend(shape.iter().cloned());
                overrides.extend(opts.format.map(crate::runner::format_override));
                planned.push(Planned {
                    test,
                    variant,
                    key,
                    label,
                    spec: RunSpec {
                        scenario: scenario.clone(),
                        overrides,
                        out: run_dir(out, &variant.folder(test), key),
                        label: format!("{}{} {label}", test_title(test), variant.suffix()),
                    },
                });
            }
        }
    }
    Ok(planned)
}

/// `Test 1` for `test1`.
fn test_title(test: &str) -> String {
    test.replace("test", "Test ")
}

/// Runs the reproduction into `out` and writes the report and the figures.
pub fn reproduce(scenarios: &Path, out: &Path, opts: &Options) -> Result<Report, AppError> {
    let paper = PaperValues::load(&scenarios.join("paper.toml"))?;
    let planned = plan(scenarios, out, opts)?;
    let started = std::time::Instant::now();
    let specs: Vec<RunSpec> = planned.iter().map(|p| p.spec.clone()).collect();
    let results = run_each(&specs, opts.quiet)?;
    let wall_time_s = started.elapsed().as_secs_f64();
    // The paper's runs must all succeed; a run of a variant that fails is a result (it spun out).
    let (locked, variants): (Vec<_>, Vec<_>) = planned
        .iter()
        .zip(results)
        .partition(|(p, _)| p.variant == Variant::Locked);
    let (locked, locked_results): (Vec<&Planned>, Vec<_>) = locked.into_iter().unzip();
    let locked_specs: Vec<RunSpec> = locked.iter().map(|p| p.spec.clone()).collect();
    check_all(&locked_specs, &locked_results)?;

    let mut test1 = Vec::new();
    let mut test2 = Vec::new();
    let mut data: BTreeMap<String, Series> = BTreeMap::new();
    for (p, summary) in locked.iter().zip(locked_results.into_iter().flatten()) {
        let path = crate::series::file_in(&p.spec.out)?;
        let series = Series::read(&path)?;
        let (window, table) = if p.test == "test1" {
            (Some(paper.test1.window_s), &paper.test1.energy_wh)
        } else {
            (None, &paper.test2.energy_wh)
        };
        let m = metrics(
            p.key,
            p.label,
            &(&summary).into(),
            &series,
            window,
            table.get(p.key).copied(),
        )?;
        if p.test == "test1" {
            test1.push(m);
        } else {
            test2.push(m);
        }
        data.insert(p.key.to_string(), series);
    }
    let s3_reduction_vs_s1a_pct = reduction_pct(&test2);
    let mut claims = Vec::new();
    for (test, runs) in [("test1", &test1), ("test2", &test2)] {
        if !runs.is_empty() {
            claims.extend(test_claims(test, runs, &data, &paper)?);
        }
    }
    let (catch_up, full_3d): (Vec<_>, Vec<_>) = variant_reports(&paper, variants)?
        .into_iter()
        .partition(|r| r.variant == Variant::CatchUp);
    let report = Report {
        quick: opts.quick,
        test1,
        test2,
        s3_reduction_vs_s1a_pct,
        claims,
        full_3d,
        catch_up,
        wall_time_s,
    };
    // Wheel surface speeds in Fig. 7 use the vehicle's (first) wheel radius.
    let first = Scenario::load(&planned[0].spec.scenario, &[])?;
    let model = evsim_vehicle::VehicleModel::load(&first.urdf, first.params.as_deref())?;
    let radius_m = model.wheels.first().map_or(1.0, |w| w.radius_m);
    let figures = crate::plots::draw_all(out, &report, &data, paper.test1.window_s, radius_m)?;
    write_report(out, &report, &figures)?;
    Ok(report)
}

/// Energy reduction of S3 against S1-A, %, when both ran.
fn reduction_pct(test2: &[RunMetrics]) -> Option<f64> {
    energy(test2, "s1a")
        .zip(energy(test2, "s3"))
        .map(|(a, s3)| 100.0 * (a - s3) / a)
}

/// The runs of the variants measured and their claims decided, per test and variant.
fn variant_reports(
    paper: &PaperValues,
    runs: Vec<(&Planned, Result<evsim_sim::output::Summary, AppError>)>,
) -> Result<Vec<Report3d>, AppError> {
    let mut reports: Vec<Report3d> = Vec::new();
    let mut data: BTreeMap<(String, Variant), BTreeMap<String, Series>> = BTreeMap::new();
    for (p, result) in runs {
        let mut run = Run3d {
            metrics: None,
            key: p.key.to_string(),
            label: p.label.to_string(),
            max_lateral_error_m: None,
            max_heading_error_rad: None,
            max_steer_rad: None,
            spun_out: true,
            error: None,
        };
        match result {
            Ok(summary) => {
                let path = crate::series::file_in(&p.spec.out)?;
                let series = Series::read(&path)?;
                let window = (p.test == "test1").then_some(paper.test1.window_s);
                run.metrics = Some(metrics(
                    p.key,
                    p.label,
                    &(&summary).into(),
                    &series,
                    window,
                    None,
                )?);
                let max_abs = |col: &str| -> Result<f64, AppError> {
                    Ok(series.col(col)?.iter().fold(0.0_f64, |m, v| m.max(v.abs())))
                };
                let heading = max_abs("heading_error_rad")?;
                run.max_lateral_error_m = Some(max_abs("lateral_error_m")?);
                run.max_heading_error_rad = Some(heading);
                run.max_steer_rad = Some(max_abs("steer_cmd_rad")?);
                run.spun_out = heading > SPIN_OUT_HEADING_RAD;
                data.entry((p.test.to_string(), p.variant))
                    .or_default()
                    .insert(p.key.to_string(), series);
            }
            Err(e) => run.error = Some(e.to_string()),
        }
        match reports
            .iter_mut()
            .find(|r| r.test == p.test && r.variant == p.variant)
        {
            Some(r) => r.runs.push(run),
            None => reports.push(Report3d {
                test: p.test.to_string(),
                variant: p.variant,
                runs: vec![run],
                claims: Vec::new(),
            }),
        }
    }
    for r in &mut reports {
        let Some(runs) = r
            .runs
            .iter()
            .map(|run| run.metrics.clone())
            .collect::<Option<Vec<RunMetrics>>>()
        else {
            continue;
        };
        let series = data
            .remove(&(r.test.clone(), r.variant))
            .unwrap_or_default();
        r.claims = test_claims(&r.test, &runs, &series, paper)?;
    }
    Ok(reports)
}

fn energy(runs: &[RunMetrics], key: &str) -> Option<f64> {
    runs.iter().find(|r| r.key == key).map(|r| r.energy_wh)
}

/// The metrics of run `key` from its summary and its time series; `window` is Test 1's
/// evaluation window (the slip statistics), none for Test 2.
pub fn metrics(
    key: &str,
    label: &str,
    s: &SummaryNumbers,
    series: &Series,
    window: Option<[f64; 2]>,
    paper_energy_wh: Option<f64>,
) -> Result<RunMetrics, AppError> {
    let path = series.path();
    // A time series cut short (or replaced) would decide the claims on part of the run.
    let last_t = series.col("t_s")?.last().copied().unwrap_or(f64::NAN);
    let ends_at_the_end = (last_t - s.duration_s).abs() <= 1e-6 * s.duration_s.max(1.0);
    if !ends_at_the_end {
        return Err(AppError::Format {
            path: path.to_path_buf(),
            message: format!(
                "ends at t = {last_t} s, but the run's summary says it lasted {} s: the time series is incomplete",
                s.duration_s
            ),
        });
    }
    let (mut slip_index_mean, mut slip_index_max, mut front_slip_max, mut rear_slip_max) =
        (None, None, None, None);
    if let Some(w) = window {
        let (_, index) = slip_index_in_window(series, w)?;
        let t = series.col("t_s")?;
        let in_window = |i: &usize| t[*i] >= w[0] && t[*i] <= w[1];
        let max_of = |col: &[f64]| {
            (0..t.len())
                .filter(in_window)
                .map(|i| col[i])
                .fold(f64::NEG_INFINITY, f64::max)
        };
        if !index.is_empty() {
            slip_index_mean = Some(index.iter().sum::<f64>() / index.len() as f64);
            slip_index_max = Some(index.iter().copied().fold(f64::NEG_INFINITY, f64::max));
            front_slip_max =
                Some(max_of(series.col("lambda1")?).max(max_of(series.col("lambda2")?)));
            rear_slip_max = Some(max_of(series.col("lambda3")?));
        }
    }
    Ok(RunMetrics {
        key: key.to_string(),
        label: label.to_string(),
        energy_wh: s.energy_wh,
        paper_energy_wh,
        distance_m: s.distance_m,
        rms_speed_error_mps: s.rms_speed_error_mps,
        final_soc: s.final_soc,
        slip_index_mean,
        slip_index_max,
        front_slip_max,
        rear_slip_max,
        max_joint_error_m: s.max_joint_error_m,
        wall_time_s: s.wall_time_s,
    })
}

fn claim(claim: &str, evidence: String, reproduced: bool) -> Claim {
    Claim {
        claim: claim.to_string(),
        evidence,
        reproduced,
    }
}

fn get<'a>(runs: &'a [RunMetrics], key: &str) -> Result<&'a RunMetrics, AppError> {
    runs.iter()
        .find(|r| r.key == key)
        .ok_or_else(|| AppError::Internal(format!("run `{key}` missing")))
}

/// Logged samples of the window at which the body moves at least
/// [`SLIP_STATS_MIN_SPEED_MPS`] (below it the slip ratio (6) is dominated by ε).
fn window_samples(s: &Series, [t0, t1]: [f64; 2]) -> Result<Vec<usize>, AppError> {
    let t = s.col("t_s")?;
    let v = s.col("vx_mps")?;
    Ok((0..t.len())
        .filter(|i| t[*i] >= t0 && t[*i] <= t1 && v[*i].abs() >= SLIP_STATS_MIN_SPEED_MPS)
        .collect())
}

/// The slip index (33), the mean slip ratio of the wheels, of a run at the samples of
/// [`window_samples`]: (times, index). The report's metrics and Fig. 8 both use it.
pub fn slip_index_in_window(
    s: &Series,
    window: [f64; 2],
) -> Result<(Vec<f64>, Vec<f64>), AppError> {
    let t = s.col("t_s")?;
    let lambdas: Vec<&[f64]> = (1..)
        .map_while(|i| s.col(&format!("lambda{i}")).ok())
        .collect();
    if lambdas.is_empty() {
        return Err(AppError::Format {
            path: s.path().to_path_buf(),
            message: "no column `lambda1`".into(),
        });
    }
    let n = lambdas.len() as f64;
    Ok(window_samples(s, window)?
        .into_iter()
        .map(|i| (t[i], lambdas.iter().map(|l| l[i]).sum::<f64>() / n))
        .unzip())
}

/// The claims of `test` (`test1` or `test2`) decided from its runs: the metrics of every method
/// or strategy, and their time series by key.
pub fn test_claims(
    test: &str,
    runs: &[RunMetrics],
    data: &BTreeMap<String, Series>,
    paper: &PaperValues,
) -> Result<Vec<Claim>, AppError> {
    if test == "test1" {
        test1_claims(runs, data, paper)
    } else {
        test2_claims(runs, data, paper, reduction_pct(runs))
    }
}

/// Test 1's claims from its runs.
fn test1_claims(
    runs: &[RunMetrics],
    data: &BTreeMap<String, Series>,
    paper: &PaperValues,
) -> Result<Vec<Claim>, AppError> {
    let [m1, m2, m3, m4] = ["m1", "m2", "m3", "m4"].map(|k| get(runs, k));
    let (m1, m2, m3, m4) = (m1?, m2?, m3?, m4?);
    let mean = |r: &RunMetrics| r.slip_index_mean.unwrap_or(f64::NAN);
    let mut claims = Vec::new();
    let worst_suppressed = mean(m3).max(mean(m4));
    let least_slipping = mean(m1).min(mean(m2));
    claims.push(claim(
        "Methods 1 and 2 slip seriously when accelerating on the low-friction road; Methods 3 and 4 considerably suppress the slip (Fig. 7, 8)",
        format!(
            "mean slip index (33) in the window: M1 {:.3}, M2 {:.3}, M3 {:.3}, M4 {:.3}; criterion: min(M1, M2) > 2 max(M3, M4)",
            mean(m1), mean(m2), mean(m3), mean(m4)
        ),
        least_slipping > 2.0 * worst_suppressed,
    ));
    let (f2, r2) = (
        m2.front_slip_max.unwrap_or(f64::NAN),
        m2.rear_slip_max.unwrap_or(f64::NAN),
    );
    claims.push(claim(
        "Method 2 (equal ratios) slips mainly at the front wheels",
        format!("max slip in the window: front {f2:.3}, rear {r2:.3}"),
        f2 > r2,
    ));
    let (f1, r1) = (
        m1.front_slip_max.unwrap_or(f64::NAN),
        m1.rear_slip_max.unwrap_or(f64::NAN),
    );
    claims.push(claim(
        "Method 1 (more torque to the rear) slips mainly at the rear wheel",
        format!("max slip in the window: front {f1:.3}, rear {r1:.3}"),
        r1 > f1,
    ));
    let window = paper.test1.window_s;
    let series = |k: &str| -> Result<Vec<f64>, AppError> {
        let s = data
            .get(k)
            .ok_or_else(|| AppError::Internal(format!("series `{k}` missing")))?;
        slip_index_in_window(s, window).map(|(_, index)| index)
    };
    let (s1, s2, s3, s4) = (series("m1")?, series("m2")?, series("m3")?, series("m4")?);
    let n = s1.len().min(s2.len()).min(s3.len()).min(s4.len());
    let larger = (0..n)
        .filter(|i| s1[*i].min(s2[*i]) > s3[*i].max(s4[*i]))
        .count();
    let fraction = larger as f64 / n.max(1) as f64;
    claims.push(claim(
        "In 65.8-69.8 s the average slip ratios of Methods 1 and 2 are always larger than those of Methods 3 and 4 (Fig. 8)",
        format!(
            "larger in {larger} of {n} logged samples ({:.1} %); criterion: at least 95 %",
            100.0 * fraction
        ),
        fraction >= 0.95,
    ));
    claims.push(claim(
        "Method 4's anti-slip performance is almost that of Method 3",
        format!(
            "mean slip index M4 {:.3} vs M3 {:.3}; criterion: M4 <= 1.5 M3",
            mean(m4),
            mean(m3)
        ),
        mean(m4) <= 1.5 * mean(m3),
    ));
    let e = [m1, m2, m3, m4].map(|r| r.energy_wh);
    claims.push(claim(
        "Energy: Method 1 > Method 2 > Method 3 > Method 4; Method 4 is the best (Fig. 9(a))",
        format!(
            "M1 {:.2}, M2 {:.2}, M3 {:.2}, M4 {:.2} Wh; criterion: strictly decreasing",
            e[0], e[1], e[2], e[3]
        ),
        e[0] > e[1] && e[1] > e[2] && e[2] > e[3],
    ));
    Ok(claims)
}

/// Test 2's claims from its runs; `reduction` is S3's against S1-A, %.
fn test2_claims(
    runs: &[RunMetrics],
    data: &BTreeMap<String, Series>,
    paper: &PaperValues,
    reduction: Option<f64>,
) -> Result<Vec<Claim>, AppError> {
    let e = |k: &str| get(runs, k).map(|r| r.energy_wh);
    let mut claims = Vec::new();
    for (a, b, la, lb) in [
        ("s1a", "s1b", "S1-A", "S1-B"),
        ("s2a", "s2b", "S2-A", "S2-B"),
        ("s4a", "s4b", "S4-A", "S4-B"),
    ] {
        let (ea, eb) = (e(a)?, e(b)?);
        claims.push(claim(
            &format!("{lb} (loss-minimising flux current) uses less energy than {la} (I_d = 0)"),
            format!("{lb} {eb:.2} Wh vs {la} {ea:.2} Wh"),
            eb < ea,
        ));
    }
    let s3 = e("s3")?;
    let others: Vec<(String, f64)> = runs
        .iter()
        .filter(|r| r.key != "s3")
        .map(|r| (r.label.clone(), r.energy_wh))
        .collect();
    let best_other = others.iter().map(|(_, v)| *v).fold(f64::INFINITY, f64::min);
    claims.push(claim(
        "S3 (the practical algorithm) uses the least energy of all seven strategies (Fig. 11(a))",
        format!("S3 {s3:.2} Wh; best other {best_other:.2} Wh"),
        s3 < best_other,
    ));
    let mut ours: Vec<(&str, f64)> = runs
        .iter()
        .map(|r| (r.label.as_str(), r.energy_wh))
        .collect();
    ours.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut theirs: Vec<(String, f64)> = STRATEGIES
        .iter()
        .filter_map(|(k, l)| paper.test2.energy_wh.get(*k).map(|v| (l.to_string(), *v)))
        .collect();
    theirs.sort_by(|a, b| b.1.total_cmp(&a.1));
    let rank = |v: &[String]| v.join(" > ");
    let ours_rank: Vec<String> = ours.iter().map(|(l, _)| l.to_string()).collect();
    let theirs_rank: Vec<String> = theirs.iter().map(|(l, _)| l.clone()).collect();
    claims.push(claim(
        "The ranking of the seven strategies by energy is the paper's",
        format!("ours: {}; paper: {}", rank(&ours_rank), rank(&theirs_rank)),
        ours_rank == theirs_rank,
    ));
    if let Some(red) = reduction {
        let target = paper.test2.s3_reduction_vs_s1a_pct;
        claims.push(claim(
            &format!("S3 reduces the energy by {target} % against S1-A"),
            format!("ours {red:.1} %; criterion: within ±25 % of the paper's figure"),
            (red / target - 1.0).abs() <= 0.25,
        ));
    }
    // SOC: S3's curve stays on top (Fig. 11(b)).
    let soc = |k: &str| -> Result<Vec<f64>, AppError> {
        let s = data
            .get(k)
            .ok_or_else(|| AppError::Internal(format!("series `{k}` missing")))?;
        Ok(s.col("soc")?.to_vec())
    };
    let s3_soc = soc("s3")?;
    let mut on_top = 0;
    let others: Vec<&(&str, &str)> = STRATEGIES.iter().filter(|(k, _)| *k != "s3").collect();
    let all: Vec<Vec<f64>> = others
        .iter()
        .map(|(k, _)| soc(k))
        .collect::<Result<_, _>>()?;
    let n = all
        .iter()
        .map(Vec::len)
        .chain([s3_soc.len()])
        .min()
        .unwrap_or(0);
    for i in 0..n {
        if all.iter().all(|o| s3_soc[i] >= o[i] - 1e-9) {
            on_top += 1;
        }
    }
    // The runner-up at the end: the highest final SOC of the others.
    let (next_label, next_soc) = others
        .iter()
        .zip(&all)
        .filter_map(|((_, label), o)| Some((*label, *o.last()?)))
        .fold(("none", f64::NEG_INFINITY), |best, c| {
            if c.1 > best.1 { c } else { best }
        });
    claims.push(claim(
        "Until the end of the NEDC the SOC curve of S3 is the highest (Fig. 11(b))",
        format!(
            "S3's SOC is at least every other strategy's (to 1e-9) in {on_top} of {n} logged samples ({:.1} %); criterion: in every sample; final SOC S3 {:.4}, highest other {next_label} {next_soc:.4}",
            100.0 * on_top as f64 / n.max(1) as f64,
            s3_soc.last().copied().unwrap_or(f64::NAN)
        ),
        on_top == n,
    ));
    Ok(claims)
}

fn write_report(out: &Path, report: &Report, figures: &[PathBuf]) -> Result<(), AppError> {
    let json_path = out.join("report.json");
    let json = serde_json::to_string_pretty(report).map_err(|e| AppError::Format {
        path: json_path.clone(),
        message: e.to_string(),
    })?;
    std::fs::write(&json_path, json + "\n").map_err(AppError::io(&json_path))?;
    let md = report_markdown(report, figures, out);
    let md_path = out.join("report.md");
    std::fs::write(&md_path, md).map_err(AppError::io(&md_path))
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// The Markdown report.
pub fn report_markdown(r: &Report, figures: &[PathBuf], out: &Path) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# evsim: reproduction of Tests 1 and 2\n");
    let _ = writeln!(
        s,
        "Produced by `evsim reproduce`: the Table A1 vehicle in the 3D rapier model, the paper's controller gains (J_n = 34, K_f = 0.8, τ_f = 0.05, K_w = 2500, τ_w = 0.15), 1 ms control period. All runs took {:.1} s of wall time.\n",
        r.wall_time_s
    );
    if r.quick {
        let _ = writeln!(
            s,
            "**Quick mode**: Test 2 stops after {QUICK_TEST2_S} s of the NEDC; its numbers are not comparable with the paper's.\n"
        );
    }
    if !r.test1.is_empty() {
        let _ = writeln!(s, "## Test 1: critical driving (Methods 1–4)\n");
        let _ = writeln!(
            s,
            "| method | energy [Wh] | paper [Wh] | slip index (33), mean in 65.8–69.8 s | max | max front slip | max rear slip | RMS speed error [m/s] | distance [m] |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
        for m in &r.test1 {
            let _ = writeln!(
                s,
                "| {} | {:.2} | {} | {} | {} | {} | {} | {:.3} | {:.1} |",
                m.label,
                m.energy_wh,
                opt(m.paper_energy_wh, 2),
                opt(m.slip_index_mean, 4),
                opt(m.slip_index_max, 4),
                opt(m.front_slip_max, 3),
                opt(m.rear_slip_max, 3),
                m.rms_speed_error_mps,
                m.distance_m
            );
        }
        let _ = writeln!(
            s,
            "\nThe window metrics use the samples at which the body moves at {SLIP_STATS_MIN_SPEED_MPS} m/s or faster (the acceleration starts from rest, and below that speed the slip ratio (6) is dominated by ε). The paper prints no slip-index values (only Fig. 8).\n"
        );
    }
    if !r.test2.is_empty() {
        let _ = writeln!(
            s,
            "## Test 2: NEDC with four low-friction periods (S1–S4)\n"
        );
        let _ = writeln!(
            s,
            "| strategy | energy [Wh] | paper [Wh] | energy per distance [Wh/km] | final SOC | RMS speed error [m/s] | distance [m] |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for m in &r.test2 {
            let _ = writeln!(
                s,
                "| {} | {:.2} | {} | {:.2} | {:.4} | {:.3} | {:.1} |",
                m.label,
                m.energy_wh,
                opt(m.paper_energy_wh, 1),
                m.energy_wh / (m.distance_m / 1000.0),
                m.final_soc,
                m.rms_speed_error_mps,
                m.distance_m
            );
        }
        let _ = writeln!(
            s,
            "\nThe claims use the energy, as the paper does; a strategy that slips more on the icy periods also falls behind the reference and covers less distance, which the per-distance column shows."
        );
        let _ = writeln!(
            s,
            "\nReduction of S3 against S1-A: ours {} %, paper 18.7 %.\n",
            opt(r.s3_reduction_vs_s1a_pct, 1)
        );
    }
    let _ = writeln!(s, "## The paper's claims\n");
    let _ = writeln!(s, "| claim | our numbers | reproduced |");
    let _ = writeln!(s, "|---|---|---|");
    for c in &r.claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            c.claim,
            c.evidence,
            if c.reproduced { "yes" } else { "**no**" }
        );
    }
    if !r.full_3d.is_empty() {
        full_3d_markdown(&mut s, r);
    }
    if !r.catch_up.is_empty() {
        catch_up_markdown(&mut s, r);
    }
    let _ = writeln!(s, "\n## Why our numbers differ from the paper's\n");
    for line in DIFFERENCES {
        let _ = writeln!(s, "- {line}");
    }
    let _ = writeln!(s, "\nNothing was calibrated against the paper's results.\n");
    let _ = writeln!(s, "## Figures\n");
    for f in figures {
        let rel = f.strip_prefix(out).unwrap_or(f);
        let _ = writeln!(s, "![{}]({})\n", rel.display(), rel.display());
    }
    s
}

/// The report's section on the tests in full 3D: each method's numbers locked, in 3D and in 3D
/// on the μ-split, and each claim decided in every variant.
fn full_3d_markdown(s: &mut String, r: &Report) {
    let _ = writeln!(s, "\n## The tests in full 3D\n");
    let _ = writeln!(
        s,
        "The paper's model is longitudinal, and so are the runs above (chassis kept in the x–z plane). Here every run is repeated with the lock lifted and a lane-keeping driver holding the straight line (*3D*), and again with each low-friction window only where y ≤ {SPLIT_BOUNDARY_Y_M} m, under the right front and the rear wheel, while the left front wheel keeps the high friction (*split*: a μ-split during the windows). A run spins out if it fails or its heading leaves the path's by more than {SPIN_OUT_HEADING_RAD} rad. Cells read x–z lock / 3D / split.\n"
    );
    let cell =
        |v: [Option<f64>; 3], digits: usize| -> String { v.map(|x| opt(x, digits)).join(" / ") };
    for test in ["test1", "test2"] {
        let locked = if test == "test1" { &r.test1 } else { &r.test2 };
        let variant = |v: Variant| r.full_3d.iter().find(|x| x.test == test && x.variant == v);
        let (Some(lane), Some(split)) = (variant(Variant::Lane), variant(Variant::LaneSplit))
        else {
            continue;
        };
        let _ = writeln!(
            s,
            "### {}\n\n| {} | energy [Wh] | {} | max lateral deviation [m], 3D / split | max heading error [mrad], 3D / split | spun out |\n|---|---|---|---|---|---|",
            test_title(test),
            if test == "test1" {
                "method"
            } else {
                "strategy"
            },
            if test == "test1" {
                "slip index (33), mean in the window"
            } else {
                "energy per distance [Wh/km]"
            }
        );
        for (i, m) in locked.iter().enumerate() {
            let (a, b) = (lane.runs.get(i), split.runs.get(i));
            let of = |run: Option<&Run3d>, f: &dyn Fn(&RunMetrics) -> Option<f64>| {
                run.and_then(|x| x.metrics.as_ref()).and_then(f)
            };
            let energy = |x: &RunMetrics| Some(x.energy_wh);
            let second = |x: &RunMetrics| {
                if test == "test1" {
                    x.slip_index_mean
                } else {
                    Some(x.energy_wh / (x.distance_m / 1000.0))
                }
            };
            let mrad = |run: Option<&Run3d>| {
                run.and_then(|x| x.max_heading_error_rad)
                    .map(|h| 1000.0 * h)
            };
            let spun: Vec<&str> = [("3D", a), ("split", b)]
                .iter()
                .filter(|(_, x)| x.is_none_or(|x| x.spun_out))
                .map(|(n, _)| *n)
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                m.label,
                cell([energy(m), of(a, &energy), of(b, &energy)], 2),
                cell(
                    [second(m), of(a, &second), of(b, &second)],
                    if test == "test1" { 3 } else { 2 }
                ),
                [a, b]
                    .map(|x| opt(x.and_then(|x| x.max_lateral_error_m), 3))
                    .join(" / "),
                [mrad(a), mrad(b)].map(|x| opt(x, 1)).join(" / "),
                if spun.is_empty() {
                    "no".to_string()
                } else {
                    format!("**{}**", spun.join(", "))
                }
            );
        }
        for run in lane.runs.iter().chain(&split.runs) {
            if let Some(e) = &run.error {
                let _ = writeln!(s, "\n{}: {e}", run.label);
            }
        }
        // The claims by their text: each variant decides the same list as the locked runs.
        let decided = if lane.claims.is_empty() {
            &split.claims
        } else {
            &lane.claims
        };
        if decided.is_empty() {
            let _ = writeln!(s, "\nNo claim decided in 3D: a run of each variant failed.");
            continue;
        }
        let _ = writeln!(s, "\n| claim | x–z lock | 3D | split |\n|---|---|---|---|");
        for c in decided {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} |",
                c.claim,
                verdict(&r.claims, &c.claim),
                verdict(&lane.claims, &c.claim),
                verdict(&split.claims, &c.claim)
            );
        }
        let _ = writeln!(s);
    }
}

/// The verdict on the claim `text` among `claims`, as the report's tables write it; "–" when a
/// run that decides it failed.
fn verdict(claims: &[Claim], text: &str) -> &'static str {
    match claims.iter().find(|c| c.claim == text) {
        Some(c) if c.reproduced => "yes",
        Some(_) => "**no**",
        None => "– (a run failed)",
    }
}

/// The report's section on the tests at equal distance: each run's energy, distance and energy
/// per distance following the trace's speed (as the paper) and its position, and each claim
/// decided both ways.
fn catch_up_markdown(s: &mut String, r: &Report) {
    let _ = writeln!(s, "\n## The tests at equal distance\n");
    let _ = writeln!(
        s,
        "Above, the driver follows the trace's speed, as in the paper: a run that slips on a low-friction window falls behind and never makes the distance up, so runs that slipped more cover less distance and may use less energy for it. Here every run is repeated with the driver following the trace's position instead (`reference.follow = \"position\"`: v_ref = v(t) + k (x(t) − s), k = 0.2 1/s, the correction within ±3 m/s), so that all cover the trace's distance. Cells read following the speed / following the position.\n"
    );
    for test in ["test1", "test2"] {
        let speed = if test == "test1" { &r.test1 } else { &r.test2 };
        let Some(position) = r.catch_up.iter().find(|x| x.test == test) else {
            continue;
        };
        let _ = writeln!(
            s,
            "### {}\n\n| {} | energy [Wh] | distance [m] | energy per distance [Wh/km] |\n|---|---|---|---|",
            test_title(test),
            if test == "test1" {
                "method"
            } else {
                "strategy"
            },
        );
        for (m, run) in speed.iter().zip(&position.runs) {
            let p = run.metrics.as_ref();
            let per_km = |x: &RunMetrics| x.energy_wh / (x.distance_m / 1000.0);
            let _ = writeln!(
                s,
                "| {} | {} / {} | {} / {} | {} / {} |",
                m.label,
                opt(Some(m.energy_wh), 2),
                opt(p.map(|x| x.energy_wh), 2),
                opt(Some(m.distance_m), 1),
                opt(p.map(|x| x.distance_m), 1),
                opt(Some(per_km(m)), 2),
                opt(p.map(per_km), 2),
            );
            if let Some(e) = &run.error {
                let _ = writeln!(s, "\n{}: {e}\n", run.label);
            }
        }
        if position.claims.is_empty() {
            let _ = writeln!(s, "\nNo claim decided at equal distance: a run failed.");
            continue;
        }
        let _ = writeln!(
            s,
            "\n| claim | following the speed | following the position |\n|---|---|---|"
        );
        for c in &position.claims {
            let _ = writeln!(
                s,
                "| {} | {} | {} ({}) |",
                c.claim,
                verdict(&r.claims, &c.claim),
                verdict(&position.claims, &c.claim),
                c.evidence
            );
        }
        let _ = writeln!(s);
    }
}

/// The assumptions behind the differences, listed in the report.
const DIFFERENCES: &[&str] = &[
    "The paper does not print its speed pattern for Test 1 (Fig. 7(a)); ours is designed from the text (`scenarios/test1.toml`): three drops from 0.807 to 0.250 during accelerations, the third inside the 3 m/s² acceleration of 65.8–69.8 s, which starts from rest. Absolute Test 1 energies are therefore not comparable; the orderings and the slip behaviour are.",
    "Test 1 caps every motor's mechanical power at its rating from Section V-A (13 kW rear, 4 kW front). Without any limit (and a pack that could deliver any power) Methods 1 and 2 (no DOB) wind the spinning wheels up to ~10⁴ N m and ~800 rad/s until a wheel runs away; with our pack, the derating to its V_oc²/(4R) ≈ 40 kW holds them back instead. The paper gives no limits, so its simulator must have had some it does not state. Test 2 runs without caps; its motors are derated to the pack for a moment at the end of the last icy period.",
    "The friction periods of Test 2 are not given; ours are four accelerations of the NEDC at μ = 0.1 (`scenarios/test2.toml`).",
    "The magic-formula coefficients are not given; the tyre is Pacejka's typical dry-road shape (B = 10, C = 1.9, E = 0.97), a relaxation-length tyre (0.25 m) with ε = 0.1 m/s.",
    "C_D is not given (0.6 assumed); nor are the front track, the mass split between chassis and wheels, the chassis inertia, the tyre radial stiffness (100 kN/m) or the battery (28s NMC, 60 Ah, 0.08 Ω).",
    "Wheel loads, pitch and load transfer come from the 3D multibody dynamics on tyre springs, not from (a1)/(a2).",
    "Method 3's per-wheel nominal inertias are J_n,i = k_i J_n (the paper cites [23] only).",
    "S1's printed ratios sum to 0.95; they are used as printed for the torques, and the speed is aggregated with k/Σk so the vehicle still follows the reference.",
    "Our tyre is a relaxation-length tyre (0.25 m); its lag σ/v leaves the body-speed loops of Methods 1 and 2 (no DOB) little phase margin at low speed: below about 5 m/s their rear wheel oscillates (slip ±0.4) even on the dry road, which adds to their energy. The DOB loops, which feed back the wheel speeds, do not.",
    "While parked (zero reference, below 0.05 m/s) every EMS holds the vehicle with the motors damping their wheels (50 N m s/rad at the wheel), instead of running the speed loop at standstill.",
    "With the paper's iron-loss model a motor at zero torque still draws ω_e² Ψ_a²/R_c (3.4 kW for the rear motor at 30 m/s); copper and iron losses are about a quarter of our NEDC energy. The paper gives no breakdown of its 969.6–1193 Wh, which are 1.4–1.6 times ours.",
];
