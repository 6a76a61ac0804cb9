//! Running one scenario into a folder (its time series, `summary.json`), and many in parallel.

use std::path::{Path, PathBuf};
use std::time::Instant;

use evsim_sim::SimError;
use evsim_sim::app::run_headless;
use evsim_sim::output::{SeriesFormat, Summary, TimeSeriesWriter, write_json};
use evsim_sim::{Scenario, Simulation};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::AppError;
use crate::provenance::{Provenance, RESOLVED_SCENARIO, resolved_toml, run_name};

/// One run: a scenario file, overrides, and the folder it writes.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Scenario file.
    pub scenario: PathBuf,
    /// `key=value` overrides (as `evsim run --set`).
    pub overrides: Vec<String>,
    /// Output folder.
    pub out: PathBuf,
    /// Name shown on the progress bar.
    pub label: String,
}

/// The override that writes a run's time series in `format` (`--format`).
pub fn format_override(format: SeriesFormat) -> String {
    format!("{FORMAT_KEY}=\"{}\"", format.name())
}

/// The scenario key of the time-series format: an output setting, left out of run names.
pub const FORMAT_KEY: &str = "log_format";

/// Steps between progress updates.
const PROGRESS_EVERY_STEPS: u64 = 2000;

fn bar_style() -> ProgressStyle {
    ProgressStyle::with_template("{msg:>18} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
        .unwrap_or_else(|_| ProgressStyle::default_bar())
}

/// Runs `spec` headless; `bar` shows its progress and `on_steps(n)` is told of every `n` steps
/// done (for an overall bar).
pub fn run_one(
    spec: &RunSpec,
    bar: &ProgressBar,
    on_steps: &(dyn Fn(u64) + Sync),
) -> Result<Summary, AppError> {
    let result = run_unchecked(spec, bar, on_steps);
    // A run that could not run, or failed while running, still leaves a summary that says so.
    if let Err(e) = &result
        && !matches!(
            e,
            AppError::Interrupted | AppError::Sim(SimError::Diverged { .. })
        )
        && std::fs::create_dir_all(&spec.out).is_ok()
    {
        let loaded = Scenario::load(&spec.scenario, &spec.overrides).ok();
        // Without the input hashes if a file cannot be read now.
        let provenance = Provenance::of(&spec.scenario, &spec.overrides, loaded.as_ref())
            .or_else(|_| Provenance::of(&spec.scenario, &spec.overrides, None));
        let name = loaded.map_or(spec.label.clone(), |r| run_name(&r.name, &spec.overrides));
        let summary = serde_json::json!({
            "scenario": name,
            "status": "failed",
            "error": e.to_string(),
            "provenance": provenance.ok(),
        });
        let _ = write_json(&spec.out.join("summary.json"), &summary);
    }
    result
}

/// Writes `summary` with its `provenance` to `out/summary.json`.
fn write_summary(out: &Path, summary: &Summary, provenance: &Provenance) -> Result<(), AppError> {
    let path = out.join("summary.json");
    let internal = |e: serde_json::Error| AppError::Internal(format!("{}: {e}", path.display()));
    let mut value = serde_json::to_value(summary).map_err(internal)?;
    if let serde_json::Value::Object(map) = &mut value {
        map.insert(
            "provenance".into(),
            serde_json::to_value(provenance).map_err(internal)?,
        );
    }
    Ok(write_json(&path, &value)?)
}

fn run_unchecked(
    spec: &RunSpec,
    bar: &ProgressBar,
    on_steps: &(dyn Fn(u64) + Sync),
) -> Result<Summary, AppError> {
    let scenario = Scenario::load(&spec.scenario, &spec.overrides)?;
    for warning in &scenario.warnings {
        eprintln!("warning: {}: {warning}", spec.scenario.display());
    }
    let sim = Simulation::new(&scenario)?;
    for warning in &sim.model().urdf_warnings {
        eprintln!("warning: {}: {warning}", sim.model().urdf_path.display());
    }
    for note in &sim.model().tyre_notes {
        eprintln!("note: {note}");
    }
    std::fs::create_dir_all(&spec.out).map_err(AppError::io(&spec.out))?;
    let resolved = resolved_toml(&scenario)?;
    let resolved_path = spec.out.join(RESOLVED_SCENARIO);
    std::fs::write(&resolved_path, &resolved).map_err(AppError::io(&resolved_path))?;
    let provenance = Provenance::of(&spec.scenario, &spec.overrides, Some(&scenario))?;
    let every = (scenario.scenario.log_every_s / scenario.scenario.control_period_s).round() as u64;
    let log = TimeSeriesWriter::create(&spec.out, scenario.scenario.log_format, &sim, every)?;
    bar.set_length(sim.steps_total());
    bar.set_style(bar_style());
    bar.set_message(spec.label.clone());
    let started = Instant::now();
    let mut reported = 0;
    let sim = run_headless(sim, Some(log), PROGRESS_EVERY_STEPS, |done| {
        bar.set_position(done);
        on_steps(done - reported);
        reported = done;
    })?;
    bar.finish();
    // Named by its overrides too: seven strategies of one file are seven runs.
    let name = run_name(&scenario.name, &spec.overrides);
    let summary = Summary::of(&sim, &name, started.elapsed().as_secs_f64());
    write_summary(&spec.out, &summary, &provenance)?;
    // A run that stopped says why in its one error line instead.
    if summary.battery_limited && sim.divergence().is_none() {
        // Not an error (the paper's own NEDC runs hit the pack's V_oc²/(4R)), and the energy
        // books close, but the vehicle did less than its controller asked.
        eprintln!(
            "warning: {}: the motors were derated to the battery's limits for {:.3} s (smallest factor {:.3}): the run did not follow its commands there",
            spec.label, summary.battery_limited_s, summary.min_derate_factor
        );
    }
    match sim.divergence() {
        Some(e) => Err(e.into()),
        None if sim.state().interrupted => Err(AppError::Interrupted),
        None => Ok(summary),
    }
}

/// The file evsim leaves in every output folder it prepares: `--force` clears only folders that
/// hold it, so it can never empty a folder evsim did not make (`--out .` in a source tree).
pub const OUTPUT_MARKER: &str = ".evsim-output";

/// Prepares an output folder: created if missing (with [`OUTPUT_MARKER`]); one that holds
/// files is refused, or with `force` emptied first if evsim made it, so that no stale file
/// stays beside new ones.
pub fn prepare_out_dir(out: &Path, force: bool) -> Result<(), AppError> {
    let non_empty = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
    if non_empty {
        if !force {
            return Err(AppError::Usage(format!(
                "{}: the output folder is not empty; give --force to clear it first",
                out.display()
            )));
        }
        if !out.join(OUTPUT_MARKER).exists() {
            return Err(AppError::Usage(format!(
                "{}: not an evsim output folder (no {OUTPUT_MARKER}), so --force will not empty it; choose another folder",
                out.display()
            )));
        }
        std::fs::remove_dir_all(out).map_err(AppError::io(out))?;
    }
    std::fs::create_dir_all(out).map_err(AppError::io(out))?;
    let marker = out.join(OUTPUT_MARKER);
    std::fs::write(
        &marker,
        "written by evsim: `--force` may empty this folder\n",
    )
    .map_err(AppError::io(&marker))
}

/// Runs every spec, in parallel across the cores (rayon), with one bar per run and an overall
/// bar; the results are in the order of `specs`. `quiet` hides the bars. Fails if any run
/// fails, naming each.
pub fn run_all(specs: &[RunSpec], quiet: bool) -> Result<Vec<Summary>, AppError> {
    let results = run_each(specs, quiet)?;
    check_all(specs, &results)?;
    results.into_iter().collect()
}

/// An error naming every failed run of `results` (those of `specs`), if any failed.
pub fn check_all(specs: &[RunSpec], results: &[Result<Summary, AppError>]) -> Result<(), AppError> {
    let failed: Vec<String> = specs
        .iter()
        .zip(results)
        .filter_map(|(spec, r)| r.as_ref().err().map(|e| format!("{}: {e}", spec.label)))
        .collect();
    match failed.as_slice() {
        [] => Ok(()),
        [one] => Err(AppError::Usage(format!("run {one}"))),
        many => Err(AppError::Usage(format!(
            "{} of {} runs failed (each folder's summary.json says why): {}",
            many.len(),
            specs.len(),
            many.join("; ")
        ))),
    }
}

/// As [`run_all`], but a failed run is its own result and does not fail the others; only an
/// interruption (Ctrl-C) is an error of the whole batch.
pub fn run_each(
    specs: &[RunSpec],
    quiet: bool,
) -> Result<Vec<Result<Summary, AppError>>, AppError> {
    run_each_with(specs, quiet, true)
}

/// As [`run_each`]; `per_run_bars` false shows only the overall bar (a sweep of hundreds).
pub fn run_each_with(
    specs: &[RunSpec],
    quiet: bool,
    per_run_bars: bool,
) -> Result<Vec<Result<Summary, AppError>>, AppError> {
    let multi = if quiet {
        MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden())
    } else {
        MultiProgress::new()
    };
    let overall = multi.add(ProgressBar::new(0));
    overall.set_style(bar_style());
    overall.set_message("all runs");
    // Total steps, known once each run is set up; the overall bar grows as they start.
    let bars: Vec<ProgressBar> = specs
        .iter()
        .map(|_| {
            if per_run_bars {
                multi.add(ProgressBar::new(0))
            } else {
                ProgressBar::hidden()
            }
        })
        .collect();
    let results: Vec<Result<Summary, AppError>> = specs
        .par_iter()
        .zip(bars.par_iter())
        .map(|(spec, bar)| {
            // A scenario that does not load fails in `run_one`, which writes its summary.
            if let Ok(scenario) = Scenario::load(&spec.scenario, &spec.overrides) {
                let steps = scenario.duration_s / scenario.scenario.control_period_s;
                overall.inc_length(steps.round() as u64);
            }
            run_one(spec, bar, &|n| overall.inc(n))
        })
        .collect();
    overall.finish();
    // Every run has finished (or failed) by now.
    if results
        .iter()
        .any(|r| matches!(r, Err(AppError::Interrupted)))
    {
        for (spec, r) in specs.iter().zip(&results) {
            if let Err(e) = r {
                eprintln!("stopped: {}: {e}", spec.label);
            }
        }
        return Err(AppError::Interrupted);
    }
    Ok(results)
}

/// The folder of a run inside `out`.
pub fn run_dir(out: &Path, test: &str, name: &str) -> PathBuf {
    out.join(test).join(name)
}
