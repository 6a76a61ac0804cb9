//! `evsim sweep`: many runs of one scenario, varied over a full grid, explicit cases and a
//! Latin hypercube or Sobol' sample, run in parallel, resumable, shardable across a cluster's job array,
//! and gathered in one table (`sweep.csv`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use evsim_sim::scenario::ResolvedScenario;
use evsim_sim::{Scenario, SimError};
use serde::Deserialize;

use crate::provenance::{Provenance, fnv1a64};
use crate::runner::{OUTPUT_MARKER, RunSpec, prepare_out_dir, run_each_with};
use crate::{AppError, sampling};

/// Most runs one spec may expand to (a typo in a grid should not plan a billion runs).
pub const MAX_RUNS: usize = 100_000;

/// A sweep spec (`SPEC.toml`). Keys are the dotted paths of `evsim run --set`; written bare
/// (`friction.mu = [...]`) or quoted (`"friction.mu" = [...]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The base scenario, relative to the spec file.
    pub scenario: PathBuf,
    /// Overrides applied to every run before its varied values (default none).
    #[serde(default)]
    pub set: Vec<String>,
    /// Full factorial: key = list of values (default none).
    #[serde(default)]
    pub grid: toml::Table,
    /// Explicit cases, each a table of key = value (default none).
    #[serde(default)]
    pub case: Vec<toml::Table>,
    /// A Latin hypercube sample (default none).
    #[serde(default)]
    pub sample: Option<SampleSpec>,
}

/// `[sample]`: a Latin hypercube or a Sobol' sample over `[sample.ranges]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleSpec {
    /// `lhs` (default) or `sobol`.
    #[serde(default)]
    pub method: SampleMethod,
    /// Number of samples (>= 1; for Sobol' a power of two keeps its balance).
    pub count: usize,
    /// Seed: the same seed gives the same samples. For Sobol' it draws a digital shift (0: the
    /// plain sequence, which starts at every range's lower end).
    pub seed: u64,
    /// key = [lo, hi]: each key is sampled in [lo, hi).
    pub ranges: toml::Table,
    /// key = "range key": the key takes the value sampled for that key of `ranges` (values the
    /// scenario ties together, such as the two ends of a plateau; default none).
    #[serde(default)]
    pub tied: toml::Table,
}

/// How `[sample]` fills its ranges.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SampleMethod {
    /// Latin hypercube: each range cut into `count` strata, each sampled once
    /// ([`sampling::latin_hypercube`]).
    #[default]
    #[serde(rename = "lhs")]
    LatinHypercube,
    /// Sobol' low-discrepancy sequence, up to [`sampling::SOBOL_MAX_DIMS`] ranges
    /// ([`sampling::sobol`]).
    Sobol,
}

/// One run of a sweep: its id and the varied values, in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Zero-padded index, the run's folder name under `DIR/runs`.
    pub id: String,
    /// `(key, value)` pairs: the case's, then the grid's, then the sample's.
    pub values: Vec<(String, toml::Value)>,
}

impl Point {
    /// The `key=value` overrides of the run.
    pub fn overrides(&self) -> Vec<String> {
        self.values
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect()
    }

    /// What the run is, by what differs: `0003 friction.mu=0.3 controller.strategy=s3`.
    pub fn label(&self) -> String {
        let mut label = self.id.clone();
        for (k, v) in &self.values {
            label.push_str(&format!(" {k}={}", cell(v)));
        }
        label
    }
}

/// A value as a table cell: strings without their quotes.
fn cell(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The leaves of a table as dotted keys (`friction.mu = [..]` is the table `friction`).
fn flatten(prefix: &str, table: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(&key, t, out),
            leaf => out.push((key, leaf.clone())),
        }
    }
}

fn flat(table: &toml::Table) -> Vec<(String, toml::Value)> {
    let mut out = Vec::new();
    flatten("", table, &mut out);
    out
}

/// The points of `sample` over `ranges`, each axis mapped from [0, 1) onto its [lo, hi).
fn sample_points(
    sample: &SampleSpec,
    ranges: &[(String, [f64; 2])],
) -> Result<Vec<Vec<(String, toml::Value)>>, String> {
    let unit = match sample.method {
        SampleMethod::LatinHypercube => {
            sampling::latin_hypercube(ranges.len(), sample.count, sample.seed)
        }
        SampleMethod::Sobol => sampling::sobol(ranges.len(), sample.count, sample.seed)
            .ok_or_else(|| {
                format!(
                    "sample: method = \"sobol\" with {} ranges: at most {} dimensions",
                    ranges.len(),
                    sampling::SOBOL_MAX_DIMS
                )
            })?,
    };
    Ok(unit
        .iter()
        .map(|u| {
            ranges
                .iter()
                .zip(u)
                .map(|((k, [lo, hi]), x)| (k.clone(), toml::Value::Float(lo + (hi - lo) * x)))
                .collect()
        })
        .collect())
}

impl SweepSpec {
    /// Reads and checks a spec file.
    pub fn load(file: &Path) -> Result<Self, AppError> {
        let text = std::fs::read_to_string(file).map_err(AppError::io(file))?;
        let format = |message: String| AppError::Format {
            path: file.to_path_buf(),
            message,
        };
        let spec: Self = toml::from_str(&text)
            .map_err(|e| format(evsim_vehicle::toml_error_message(&text, &e)))?;
        spec.expand().map_err(format)?;
        Ok(spec)
    }

    /// The runs: every case (or the base alone) crossed with every grid point and every
    /// sample, in that nesting (grid keys in alphabetical order, the last varying fastest).
    /// Errors name the field.
    pub fn expand(&self) -> Result<Vec<Point>, String> {
        let mut grid = Vec::new();
        for (key, values) in flat(&self.grid) {
            match values {
                toml::Value::Array(list) if !list.is_empty() => grid.push((key, list)),
                other => {
                    return Err(format!(
                        "grid.{key} = {other}: give a non-empty list of values"
                    ));
                }
            }
        }
        let mut ranges = Vec::new();
        let samples = match &self.sample {
            None => vec![Vec::new()],
            Some(s) => {
                for (key, range) in flat(&s.ranges) {
                    let bounds = range.as_array().and_then(|a| match a.as_slice() {
                        [lo, hi] => Some([number(lo)?, number(hi)?]),
                        _ => None,
                    });
                    match bounds {
                        Some([lo, hi]) if lo.is_finite() && hi.is_finite() && lo < hi => {
                            ranges.push((key, [lo, hi]));
                        }
                        _ => {
                            return Err(format!(
                                "sample.ranges.{key} = {range}: give [lo, hi] with finite lo < hi"
                            ));
                        }
                    }
                }
                if s.count == 0 || ranges.is_empty() {
                    return Err(format!(
                        "sample: count = {} with {} ranges: give count >= 1 and at least one range",
                        s.count,
                        ranges.len()
                    ));
                }
                let mut samples = sample_points(s, &ranges)?;
                let tied = tied_keys(s, &ranges)?;
                for sample in &mut samples {
                    for (key, source) in &tied {
                        let value = sample.iter().find(|(k, _)| k == source).map(|(_, v)| v);
                        if let Some(v) = value.cloned() {
                            sample.push((key.clone(), v));
                        }
                    }
                }
                samples
            }
        };
        // The keys the sample sets, tied ones included (every sample sets the same).
        let sampled: Vec<&String> = samples
            .first()
            .map(|s| s.iter().map(|(k, _)| k).collect())
            .unwrap_or_default();
        let cases: Vec<Vec<(String, toml::Value)>> = if self.case.is_empty() {
            vec![Vec::new()]
        } else {
            self.case.iter().map(flat).collect()
        };
        let grid_points: usize = grid.iter().map(|(_, l)| l.len()).product();
        let total = cases
            .len()
            .saturating_mul(grid_points)
            .saturating_mul(samples.len());
        if total > MAX_RUNS {
            return Err(format!(
                "{total} runs ({} cases x {grid_points} grid points x {} samples): at most {MAX_RUNS}",
                cases.len(),
                samples.len()
            ));
        }
        // A key varied in two sections would be set twice, the later silently winning.
        for (i, case) in cases.iter().enumerate() {
            for (key, _) in case {
                let clash = grid.iter().any(|(k, _)| k == key) || sampled.contains(&key);
                if clash {
                    return Err(format!(
                        "case {}: `{key}` is also varied by [grid] or [sample]",
                        i + 1
                    ));
                }
            }
        }
        if let Some((key, _)) = grid.iter().find(|(k, _)| sampled.contains(&k)) {
            return Err(format!("`{key}` is in both [grid] and [sample]"));
        }
        let width = total.saturating_sub(1).to_string().len().max(4);
        let mut points = Vec::with_capacity(total);
        for case in &cases {
            for g in 0..grid_points {
                // The grid point's index in mixed radix, the last key fastest.
                let mut rest = g;
                let mut chosen = vec![None; grid.len()];
                for (slot, (_, list)) in chosen.iter_mut().zip(&grid).rev() {
                    *slot = Some(list[rest % list.len()].clone());
                    rest /= list.len();
                }
                let grid_values = grid
                    .iter()
                    .zip(chosen)
                    .filter_map(|((k, _), v)| Some((k.clone(), v?)));
                let base: Vec<(String, toml::Value)> =
                    case.iter().cloned().chain(grid_values).collect();
                for sample in &samples {
                    let mut values = base.clone();
                    values.extend(sample.iter().cloned());
                    points.push(Point {
                        id: format!("{:0width$}", points.len()),
                        values,
                    });
                }
            }
        }
        Ok(points)
    }
}

/// The `[sample.tied]` keys with the range key each copies; errors name the field.
fn tied_keys(
    sample: &SampleSpec,
    ranges: &[(String, [f64; 2])],
) -> Result<Vec<(String, String)>, String> {
    flat(&sample.tied)
        .into_iter()
        .map(|(key, source)| {
            let Some(source) = source.as_str() else {
                return Err(format!(
                    "sample.tied.{key} = {source}: give the name of a key of [sample.ranges] in quotes"
                ));
            };
            if ranges.iter().any(|(k, _)| *k == key) {
                return Err(format!(
                    "sample.tied.{key}: the key is also in [sample.ranges]; it is either sampled or tied"
                ));
            }
            if !ranges.iter().any(|(k, _)| k == source) {
                return Err(format!(
                    "sample.tied.{key} = \"{source}\": not a key of [sample.ranges]"
                ));
            }
            Ok((key, source.to_string()))
        })
        .collect()
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

/// Which of the runs this process does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shard {
    /// All of them.
    All,
    /// Run i when i mod `count` = `index` (0-based).
    Part {
        /// This shard, 0..count.
        index: usize,
        /// Number of shards.
        count: usize,
    },
}

impl Shard {
    /// `K/N` (0 <= K < N), or `slurm`: `SLURM_ARRAY_TASK_ID` (less `SLURM_ARRAY_TASK_MIN` if
    /// set, so `--array=1-4` works) of `SLURM_ARRAY_TASK_COUNT`. `env` reads a variable.
    pub fn parse(text: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Self, String> {
        let int = |name: &str, v: &str| {
            v.trim()
                .parse::<usize>()
                .map_err(|_| format!("--shard {text}: {name} = {v:?} is not a whole number >= 0"))
        };
        let (index, count) = if text == "slurm" {
            let var = |name: &str| {
                env(name).ok_or_else(|| {
                    format!("--shard slurm: {name} is not set (not inside a Slurm job array?)")
                })
            };
            let id = int("SLURM_ARRAY_TASK_ID", &var("SLURM_ARRAY_TASK_ID")?)?;
            let count = int("SLURM_ARRAY_TASK_COUNT", &var("SLURM_ARRAY_TASK_COUNT")?)?;
            let min = match env("SLURM_ARRAY_TASK_MIN") {
                Some(m) => int("SLURM_ARRAY_TASK_MIN", &m)?,
                None => 0,
            };
            (id.checked_sub(min).unwrap_or(usize::MAX), count)
        } else {
            let (k, n) = text
                .split_once('/')
                .ok_or_else(|| format!("--shard {text}: give K/N (e.g. 0/4) or slurm"))?;
            (int("K", k)?, int("N", n)?)
        };
        if count == 0 || index >= count {
            return Err(format!(
                "--shard {text}: shard {index} of {count}: need 0 <= K < N"
            ));
        }
        Ok(Self::Part { index, count })
    }

    /// Whether run number `i` is this shard's.
    pub fn has(self, i: usize) -> bool {
        match self {
            Self::All => true,
            Self::Part { index, count } => i % count == index,
        }
    }

    /// The table this shard writes: `sweep.csv`, or `sweep.shard-K-of-N.csv` so that shards
    /// sharing one folder on a cluster's file system do not overwrite each other.
    pub fn table_name(self) -> String {
        match self {
            Self::All => "sweep.csv".into(),
            Self::Part { index, count } => format!("sweep.shard-{index}-of-{count}.csv"),
        }
    }
}

/// Options of [`sweep`].
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Which runs.
    pub shard: Shard,
    /// Rerun every run (unsharded: empty the folder first).
    pub force: bool,
    /// No progress bar and no per-run lines.
    pub quiet: bool,
    /// The runs' time-series format (default: the scenario's `log_format`); not part of the
    /// sweep's identity, so shards may differ in it.
    pub format: Option<evsim_sim::output::SeriesFormat>,
}

/// What a sweep did.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepReport {
    /// Runs of this shard.
    pub selected: usize,
    /// Of them, run now.
    pub ran: usize,
    /// Skipped: complete with unchanged inputs.
    pub skipped: usize,
    /// The runs that are not complete (failed, diverged, interrupted or not run), as
    /// `id (status)`, in id order; the table has their errors.
    pub incomplete: Vec<String>,
    /// The table written (CSV; the Parquet table is its `.parquet` sibling).
    pub table: PathBuf,
}

/// The metrics of `summary.json` in the table, after the status and the error.
const METRICS: [&str; 13] = [
    "energy_wh",
    "battery_energy_wh",
    "distance_m",
    "path_distance_m",
    "wh_per_km",
    "final_soc",
    "mean_abs_slip",
    "max_abs_slip",
    "rms_speed_error_mps",
    "max_lateral_error_m",
    "min_derate_factor",
    "duration_s",
    "wall_time_s",
];

/// Runs the sweep of `spec_file` into `out`.
pub fn sweep(spec_file: &Path, out: &Path, opts: &SweepOptions) -> Result<SweepReport, AppError> {
    let spec = SweepSpec::load(spec_file)?;
    let points = spec.expand().map_err(|message| AppError::Format {
        path: spec_file.to_path_buf(),
        message,
    })?;
    let base = spec_file
        .parent()
        .unwrap_or(Path::new("."))
        .join(&spec.scenario);
    // A base that does not load would fail every run: that is a bad spec.
    Scenario::load(&base, &spec.set).map_err(|e| AppError::Format {
        path: spec_file.to_path_buf(),
        message: format!("scenario {}: {e}", spec.scenario.display()),
    })?;
    let sweep_id = sweep_id(&spec, &points);
    let mut keys: Vec<String> = Vec::new();
    for (k, _) in points.iter().flat_map(|p| &p.values) {
        if !keys.contains(k) {
            keys.push(k.clone());
        }
    }
    let selected: Vec<&Point> = points
        .iter()
        .enumerate()
        .filter(|(i, _)| opts.shard.has(*i))
        .map(|(_, p)| p)
        .collect();
    let specs: Vec<RunSpec> = selected
        .iter()
        .map(|p| RunSpec {
            scenario: base.clone(),
            overrides: spec
                .set
                .iter()
                .cloned()
                .chain(p.overrides())
                .chain(opts.format.map(crate::runner::format_override))
                .collect(),
            out: out.join("runs").join(&p.id),
            label: p.label(),
        })
        .collect();
    // A varied key the scenario does not have fails every run it is in: that is a bad spec.
    // A bad value (a negative friction) fails its run only, which the table records.
    let loaded: Vec<Option<ResolvedScenario>> = specs
        .iter()
        .zip(&selected)
        .map(|(s, p)| match Scenario::load(&s.scenario, &s.overrides) {
            Err(SimError::OverrideKey { assignment, reason }) => Err(AppError::Format {
                path: spec_file.to_path_buf(),
                message: format!("run {}: {assignment}: {reason}", p.id),
            }),
            r => Ok(r.ok()),
        })
        .collect::<Result<_, _>>()?;
    prepare_sweep_dir(out, opts)?;
    let mut to_run = Vec::new();
    for (s, resolved) in specs.iter().zip(&loaded) {
        if !opts.force && resolved.as_ref().is_some_and(|r| is_done(s, r)) {
            continue;
        }
        if s.out.exists() {
            std::fs::remove_dir_all(&s.out).map_err(AppError::io(&s.out))?;
        }
        to_run.push(s.clone());
    }
    let results = run_each_with(&to_run, opts.quiet, false);
    if !opts.quiet {
        for (s, r) in to_run.iter().zip(results.iter().flatten()) {
            match r {
                Ok(sum) => eprintln!(
                    "{}: {:.2} Wh over {:.1} m, final SOC {:.4}",
                    s.label, sum.energy_wh, sum.distance_m, sum.final_soc
                ),
                Err(e) => eprintln!("{}: {e}", s.label),
            }
        }
    }
    // The table says what every run of the shard is now, also after an interruption.
    let table = out.join(opts.shard.table_name());
    let (header, rows, incomplete) = self::table(&sweep_id, &keys, &selected, &specs);
    write_tables(&table, &header, &rows, &TEXT_COLUMNS)?;
    results?;
    Ok(SweepReport {
        selected: specs.len(),
        ran: to_run.len(),
        skipped: specs.len() - to_run.len(),
        incomplete,
        table,
    })
}

/// Creates `out`, or resumes in it if evsim made it; unsharded `--force` empties it first.
fn prepare_sweep_dir(out: &Path, opts: &SweepOptions) -> Result<(), AppError> {
    if opts.force && opts.shard == Shard::All {
        return prepare_out_dir(out, true);
    }
    let non_empty = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
    if non_empty && !out.join(OUTPUT_MARKER).exists() {
        return Err(AppError::Usage(format!(
            "{}: not an evsim output folder (no {OUTPUT_MARKER}), so a sweep will not write into it; choose another folder",
            out.display()
        )));
    }
    match prepare_out_dir(out, false) {
        // Shards of one array share the folder: one of them made it first.
        Err(_) if out.join(OUTPUT_MARKER).exists() => Ok(()),
        other => other,
    }
}

/// The identity of a sweep's run list (the base scenario as the spec names it and every run's
/// overrides), so that `merge` refuses tables of different sweeps.
fn sweep_id(spec: &SweepSpec, points: &[Point]) -> String {
    let mut text = format!("{}\n{}\n", spec.scenario.display(), spec.set.join("\n"));
    for p in points {
        text.push_str(&format!("{} {}\n", p.id, p.overrides().join(" ")));
    }
    fnv1a64(text.as_bytes())
}

/// Whether a run's folder holds a complete run of the same inputs (`r`: the run's scenario as
/// it loads now).
fn is_done(spec: &RunSpec, r: &ResolvedScenario) -> bool {
    let Ok(text) = std::fs::read_to_string(spec.out.join("summary.json")) else {
        return false;
    };
    let Ok(summary) = serde_json::from_str::<serde_json::Value>(&text) else {
        return false;
    };
    let now = Provenance::of(&spec.scenario, &spec.overrides, Some(r))
        .ok()
        .and_then(|p| p.inputs_fnv1a64);
    summary["status"] == "complete"
        && now.is_some()
        && summary["provenance"]["inputs_fnv1a64"].as_str() == now.as_deref()
}

/// The table of the `points` (run in `specs`' folders): its header, its rows, and the runs
/// that did not complete, as `id (status)`.
fn table(
    sweep_id: &str,
    keys: &[String],
    points: &[&Point],
    specs: &[RunSpec],
) -> (Vec<String>, Vec<Vec<String>>, Vec<String>) {
    let header = ["sweep_id", "run_id"]
        .into_iter()
        .map(String::from)
        .chain(keys.iter().cloned())
        .chain(["status", "error"].map(String::from))
        .chain(METRICS.map(String::from))
        .collect();
    let mut incomplete = Vec::new();
    let mut rows = Vec::with_capacity(points.len());
    for (p, s) in points.iter().zip(specs) {
        let summary: serde_json::Value = std::fs::read_to_string(s.out.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        let status = summary["status"].as_str().unwrap_or("not run").to_string();
        if status != "complete" {
            incomplete.push(format!("{} ({status})", p.id));
        }
        let error = summary["error"]
            .as_str()
            .or(summary["stop_reason"].as_str())
            .unwrap_or("")
            .to_string();
        let mut row = vec![sweep_id.to_string(), p.id.clone()];
        for k in keys {
            row.push(
                p.values
                    .iter()
                    .find(|(key, _)| key == k)
                    .map_or(String::new(), |(_, v)| cell(v)),
            );
        }
        row.push(status);
        row.push(error);
        for m in METRICS {
            let v = if m == "wh_per_km" {
                wh_per_km(&summary)
            } else {
                summary[m].as_f64()
            };
            row.push(v.map_or(String::new(), |v| v.to_string()));
        }
        rows.push(row);
    }
    (header, rows, incomplete)
}

/// Energy per distance of a run's summary, Wh/km (none for a run that did not move).
pub fn wh_per_km(summary: &serde_json::Value) -> Option<f64> {
    per_km(
        summary["energy_wh"].as_f64()?,
        summary["distance_m"].as_f64()?,
    )
}

/// `wh` per km over `distance_m` (none for a run that did not move).
pub fn per_km(wh: f64, distance_m: f64) -> Option<f64> {
    (distance_m > 0.0).then(|| wh / (distance_m / 1000.0))
}

/// The sweep table's columns that stay text in Parquet even when their cells look like numbers.
pub const TEXT_COLUMNS: [&str; 4] = ["sweep_id", "run_id", "status", "error"];

/// Writes a table as `csv` and as Parquet beside it (same stem, `.parquet`); returns the
/// Parquet path. In the Parquet file a column is Float64 (empty cells null) when every cell
/// is a number and its name is not one of `text`, else text.
pub fn write_tables(
    csv: &Path,
    header: &[String],
    rows: &[Vec<String>],
    text: &[&str],
) -> Result<PathBuf, AppError> {
    let csv_err = |e: csv::Error| AppError::Io {
        path: csv.to_path_buf(),
        source: std::io::Error::other(e),
    };
    let mut w = csv::Writer::from_path(csv).map_err(csv_err)?;
    w.write_record(header).map_err(csv_err)?;
    for row in rows {
        w.write_record(row).map_err(csv_err)?;
    }
    w.flush().map_err(AppError::io(csv))?;
    let parquet = csv.with_extension("parquet");
    write_parquet(&parquet, header, rows, text)?;
    Ok(parquet)
}

fn write_parquet(
    path: &Path,
    header: &[String],
    rows: &[Vec<String>],
    text: &[&str],
) -> Result<(), AppError> {
    use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray};
    use arrow_schema::{DataType, Field, Schema};
    use std::sync::Arc;
    let mut fields = Vec::with_capacity(header.len());
    let mut columns: Vec<ArrayRef> = Vec::with_capacity(header.len());
    for (j, name) in header.iter().enumerate() {
        let cells = || {
            rows.iter()
                .map(move |r| r.get(j).map_or("", String::as_str))
        };
        let numeric = !text.contains(&name.as_str())
            && cells().all(|c| c.is_empty() || c.parse::<f64>().is_ok());
        if numeric {
            fields.push(Field::new(name, DataType::Float64, true));
            let values: Vec<Option<f64>> = cells().map(|c| c.parse().ok()).collect();
            columns.push(Arc::new(Float64Array::from(values)));
        } else {
            fields.push(Field::new(name, DataType::Utf8, false));
            columns.push(Arc::new(StringArray::from_iter_values(cells())));
        }
    }
    let internal =
        |e: &dyn std::fmt::Display| AppError::Internal(format!("{}: {e}", path.display()));
    let schema = Arc::new(Schema::new(fields));
    let batch = RecordBatch::try_new(schema.clone(), columns).map_err(|e| internal(&e))?;
    let file = std::fs::File::create(path).map_err(AppError::io(path))?;
    let mut w =
        parquet::arrow::ArrowWriter::try_new(file, schema, None).map_err(|e| internal(&e))?;
    w.write(&batch).map_err(|e| internal(&e))?;
    w.close().map_err(|e| internal(&e))?;
    Ok(())
}

/// The tables `input` names: a CSV file, or a folder's shard tables (else its `sweep.csv`).
pub(crate) fn tables_in(input: &Path) -> Result<Vec<PathBuf>, AppError> {
    if !input.is_dir() {
        return Ok(vec![input.to_path_buf()]);
    }
    let mut shards: Vec<PathBuf> = std::fs::read_dir(input)
        .map_err(AppError::io(input))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("sweep.shard-") && n.ends_with(".csv"))
        })
        .collect();
    shards.sort();
    if shards.is_empty() {
        shards.push(input.join("sweep.csv"));
    }
    Ok(shards)
}

/// `evsim sweep merge OUT INPUT...`: joins shard tables into one, sorted by run id, written as
/// `OUT` (CSV) and its `.parquet` sibling; refuses tables of different sweeps and a run in two
/// tables. Returns the number of runs.
pub fn merge(out: &Path, inputs: &[PathBuf]) -> Result<usize, AppError> {
    let (header, rows) = read_tables(inputs)?;
    write_tables(out, &header, &rows, &TEXT_COLUMNS)?;
    Ok(rows.len())
}

/// The rows of the sweep tables `inputs` names (CSV files, or folders' shard tables, else
/// their `sweep.csv`), sorted by run id, with their header; refuses tables of different sweeps
/// and a run in two tables.
pub(crate) fn read_tables(inputs: &[PathBuf]) -> Result<(Vec<String>, Vec<Vec<String>>), AppError> {
    let mut header: Option<(PathBuf, csv::StringRecord)> = None;
    let mut rows: BTreeMap<String, (PathBuf, csv::StringRecord)> = BTreeMap::new();
    let mut id: Option<String> = None;
    for table in inputs
        .iter()
        .map(|i| tables_in(i))
        .collect::<Result<Vec<_>, _>>()?
        .concat()
    {
        let format = |message: String| AppError::Format {
            path: table.clone(),
            message,
        };
        let mut r = csv::Reader::from_path(&table).map_err(|e| match e.kind() {
            csv::ErrorKind::Io(_) => format(format!("cannot read: {e}")),
            _ => format(e.to_string()),
        })?;
        let h = r.headers().map_err(|e| format(e.to_string()))?.clone();
        if h.get(0) != Some("sweep_id") || h.get(1) != Some("run_id") {
            return Err(format(
                "not a sweep table (no sweep_id, run_id columns)".into(),
            ));
        }
        match &header {
            Some((first, h0)) if *h0 != h => {
                return Err(format(format!(
                    "its columns differ from those of {}: not the same sweep",
                    first.display()
                )));
            }
            Some(_) => {}
            None => header = Some((table.clone(), h)),
        }
        for row in r.records() {
            let row = row.map_err(|e| format(e.to_string()))?;
            let (sid, run) = (row.get(0).unwrap_or(""), row.get(1).unwrap_or(""));
            match &id {
                Some(first) if first != sid => {
                    return Err(format(format!(
                        "run {run} is of sweep {sid}, the first table's of {first}: not the same sweep spec (stale shards?)"
                    )));
                }
                Some(_) => {}
                None => id = Some(sid.to_string()),
            }
            if let Some((other, _)) = rows.get(run) {
                return Err(format(format!(
                    "run {run} is also in {}: give each shard's table once",
                    other.display()
                )));
            }
            rows.insert(run.to_string(), (table.clone(), row));
        }
    }
    let Some((_, header)) = header else {
        return Err(AppError::Usage("no sweep tables given".into()));
    };
    let header = header.iter().map(String::from).collect();
    let rows = rows
        .values()
        .map(|(_, r)| r.iter().map(String::from).collect())
        .collect();
    Ok((header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> Result<Vec<Point>, String> {
        let s: SweepSpec = toml::from_str(text).map_err(|e| e.to_string())?;
        s.expand()
    }

    #[test]
    fn a_grid_is_the_full_factorial_with_the_last_key_fastest() {
        // TOML tables are sorted: the keys come in alphabetical order.
        let points = spec(
            "scenario = \"s.toml\"\n[grid]\nfriction.mu = [0.3, 0.8]\n\"controller.kind\" = [\"a\", \"b\", \"c\"]\n",
        )
        .unwrap_or_default();
        assert_eq!(points.len(), 6);
        assert_eq!(points[0].id, "0000");
        assert_eq!(
            points[1].overrides(),
            ["controller.kind=\"a\"", "friction.mu=0.8"]
        );
        assert_eq!(points[3].label(), "0003 controller.kind=b friction.mu=0.8");
    }

    #[test]
    fn a_tied_key_takes_its_range_keys_value() {
        let head = "scenario = \"s.toml\"\n[sample]\ncount = 4\nseed = 3\nranges.\"reference.points[3][2]\" = [10.0, 20.0]\n";
        let points = spec(&format!(
            "{head}tied.\"reference.points[4][2]\" = \"reference.points[3][2]\"\n"
        ))
        .unwrap_or_default();
        assert_eq!(points.len(), 4);
        for p in &points {
            let value = |key: &str| {
                p.values
                    .iter()
                    .find(|(k, _)| k == key)
                    .and_then(|(_, v)| v.as_float())
            };
            let v = value("reference.points[3][2]").unwrap_or(f64::NAN);
            assert!((10.0..20.0).contains(&v), "{p:?}");
            assert_eq!(value("reference.points[4][2]"), Some(v));
        }
        let err = |tail: &str| spec(&format!("{head}{tail}")).err().unwrap_or_default();
        assert!(
            err("tied.a = \"b\"\n").contains("sample.tied.a = \"b\": not a key of [sample.ranges]")
        );
        assert!(err("tied.a = 1\n").contains("give the name of a key"));
        assert!(
            err("tied.\"reference.points[3][2]\" = \"reference.points[3][2]\"\n")
                .contains("also in [sample.ranges]")
        );
        let grid = "[grid]\n\"reference.points[4][2]\" = [1.0]\n";
        let tied = "tied.\"reference.points[4][2]\" = \"reference.points[3][2]\"\n";
        assert!(
            spec(&format!("{head}{tied}{grid}"))
                .err()
                .unwrap_or_default()
                .contains("in both [grid] and [sample]")
        );
    }

    #[test]
    fn cases_cross_the_grid() {
        let points = spec(
            "scenario = \"s.toml\"\n[grid]\nfriction.mu = [0.3, 0.8]\n[[case]]\nduration_s = 5.0\n[[case]]\ncontroller.method = \"m4\"\npayload_kg = 80\n",
        )
        .unwrap_or_default();
        assert_eq!(points.len(), 4);
        assert_eq!(points[0].overrides(), ["duration_s=5.0", "friction.mu=0.3"]);
        assert_eq!(
            points[3].overrides(),
            [
                "controller.method=\"m4\"",
                "payload_kg=80",
                "friction.mu=0.8"
            ]
        );
    }

    #[test]
    fn a_latin_hypercube_has_one_sample_per_stratum_and_is_seeded() {
        let text = "scenario = \"s.toml\"\n[sample]\ncount = 10\nseed = 7\nranges.friction.mu = [0.2, 0.8]\nranges.payload_kg = [0, 100]\n";
        let points = spec(text).unwrap_or_default();
        assert_eq!(points.len(), 10);
        for (k, (key, lo, hi)) in [("friction.mu", 0.2, 0.8), ("payload_kg", 0.0, 100.0)]
            .into_iter()
            .enumerate()
        {
            let mut strata: Vec<usize> = points
                .iter()
                .map(|p| {
                    assert_eq!(p.values[k].0, key);
                    let v = p.values[k].1.as_float().unwrap_or(f64::NAN);
                    assert!((lo..hi).contains(&v), "{key} = {v}");
                    ((v - lo) / (hi - lo) * 10.0) as usize
                })
                .collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..10).collect::<Vec<_>>(), "{key}");
        }
        assert_eq!(spec(text).unwrap_or_default(), points);
        let other = spec(&text.replace("seed = 7", "seed = 8")).unwrap_or_default();
        assert_ne!(other, points);
    }

    #[test]
    fn bad_specs_name_the_field() {
        let err = |text: &str| spec(text).err().unwrap_or_default();
        assert!(
            err("scenario = \"s.toml\"\n[grid]\nfriction.mu = 0.3\n")
                .contains("grid.friction.mu = 0.3")
        );
        assert!(err("scenario = \"s.toml\"\n[grid]\nfriction.mu = []\n").contains("non-empty"));
        assert!(
            err("scenario = \"s.toml\"\n[sample]\ncount = 3\nseed = 1\nranges.x = [2, 1]\n")
                .contains("sample.ranges.x")
        );
        assert!(err("scenario = \"s.toml\"\n[grid]\nx = [1]\n[[case]]\nx = 2\n").contains("`x`"));
        assert!(err("scenario = \"s.toml\"\n[grid]\na = [1, 2]\nb = [1, 2]\n").is_empty());
        assert!(err("scenario = \"s.toml\"\ngrids = 1\n").contains("unknown field"));
    }

    #[test]
    fn shards_partition_the_runs() {
        let env = |name: &str| match name {
            "SLURM_ARRAY_TASK_ID" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_COUNT" => Some("3".to_string()),
            "SLURM_ARRAY_TASK_MIN" => Some("1".to_string()),
            _ => None,
        };
        assert_eq!(
            Shard::parse("slurm", &env),
            Ok(Shard::Part { index: 2, count: 3 })
        );
        assert_eq!(
            Shard::parse("1/4", &|_| None),
            Ok(Shard::Part { index: 1, count: 4 })
        );
        for bad in ["4/4", "1", "a/2", "0/0"] {
            assert!(Shard::parse(bad, &|_| None).is_err(), "{bad}");
        }
        assert!(Shard::parse("slurm", &|_| None).is_err_and(|e| e.contains("SLURM_ARRAY_TASK_ID")));
        let shards: Vec<Shard> = (0..3)
            .map(|index| Shard::Part { index, count: 3 })
            .collect();
        for i in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.has(i)).count(), 1);
        }
    }
}
