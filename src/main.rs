//! `evsim`: the command-line front end. Every command is a thin layer over the library crates.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use evsim_sim::app::run_headless;
use evsim_sim::output::{Summary, TimeSeriesWriter};
use evsim_sim::world::settled_wheel_loads_n;
use evsim_sim::{Scenario, SimError, Simulation};
use evsim_vehicle::VehicleModel;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "evsim",
    version,
    about = "Headless 3D simulator for multi-motor EVs and their energy management"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load and validate a vehicle; print its mass, COG, wheels and static wheel loads.
    Vehicle {
        /// The URDF file.
        urdf: PathBuf,
        /// The parameter file (default: beside the URDF, extension .toml).
        #[arg(long)]
        params: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run one scenario headless; write DIR/timeseries.csv and DIR/summary.json.
    Run {
        /// The scenario TOML file.
        scenario: PathBuf,
        /// Output folder (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Override a scenario value, e.g. `--set controller.kind=coast` (TOML value syntax).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
}

#[derive(Debug, thiserror::Error)]
enum CliError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Vehicle(#[from] evsim_vehicle::VehicleError),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Vehicle { urdf, params, json } => vehicle(&urdf, params.as_deref(), json),
        Command::Run {
            scenario,
            out,
            overrides,
            quiet,
        } => run_scenario(&scenario, &out, &overrides, quiet).map(|summary| {
            println!(
                "{}: {:.2} Wh over {:.1} m in {:.1} s (real-time factor {:.0}); wrote {}",
                summary.scenario,
                summary.energy_wh,
                summary.distance_m,
                summary.duration_s,
                summary.real_time_factor,
                out.display()
            );
        }),
    }
}

fn vehicle(urdf: &Path, params: Option<&Path>, json: bool) -> Result<(), CliError> {
    let model = VehicleModel::load(urdf, params)?;
    let statics = model.static_wheel_loads_n();
    let settled = settled_wheel_loads_n(&model, 0.001, 3.0, 0.8);
    let cog = model.cog_cs();
    let wheels: Vec<serde_json::Value> = model
        .wheels
        .iter()
        .zip(statics.iter().zip(&settled))
        .map(|(w, (zs, zp))| {
            serde_json::json!({
                "number": w.number,
                "joint": w.joint,
                "steer_joint": w.steer_joint,
                "radius_m": w.radius_m,
                "centre_cs_m": [w.centre_cs.x, w.centre_cs.y, w.centre_cs.z],
                "gear_ratio": w.gear_ratio,
                "motor": w.motor.as_ref().map(|(name, _)| name),
                "tyre": w.tyre_name,
                "wheel_inertia_kgm2": w.wheel_inertia_kgm2,
                "spin_inertia_kgm2": w.spin_inertia_kgm2(),
                "equivalent_inertia_kgm2": w.motor.as_ref().map(|_| w.equivalent_inertia_kgm2()),
                "static_load_statics_n": zs,
                "static_load_physics_n": zp,
            })
        })
        .collect();
    if json {
        let doc = serde_json::json!({
            "name": model.name,
            "urdf": model.urdf_path,
            "params": model.params_path,
            "total_mass_kg": model.total_mass_kg(),
            "cog_cs_m": [cog.x, cog.y, cog.z],
            "cog_height_m": model.cog_height_m(),
            "wheels": wheels,
        });
        println!("{doc:#}");
        return Ok(());
    }
    println!(
        "vehicle {} ({}, {})",
        model.name,
        model.urdf_path.display(),
        model.params_path.display()
    );
    println!("  total mass        {:.3} kg", model.total_mass_kg());
    println!(
        "  COG (chassis)     x {:+.4} m, y {:+.4} m, z {:+.4} m; {:.4} m above ground",
        cog.x,
        cog.y,
        cog.z,
        model.cog_height_m()
    );
    println!(
        "  wheel  joint        r [m]   centre (chassis) [m]        motor   G       J_w+G²J_m   Z statics  Z physics [N]"
    );
    for (w, (zs, zp)) in model.wheels.iter().zip(statics.iter().zip(&settled)) {
        println!(
            "  {:<5}  {:<11}  {:.3}   ({:+.3}, {:+.3}, {:+.3})   {:<6}  {:<6.3}  {:>8.4}    {:>8.1}   {:>8.1}",
            w.number,
            w.joint,
            w.radius_m,
            w.centre_cs.x,
            w.centre_cs.y,
            w.centre_cs.z,
            w.motor.as_ref().map_or("-", |(n, _)| n.as_str()),
            w.gear_ratio,
            w.spin_inertia_kgm2(),
            zs,
            zp
        );
    }
    Ok(())
}

fn run_scenario(
    file: &Path,
    out: &Path,
    overrides: &[String],
    quiet: bool,
) -> Result<Summary, CliError> {
    let scenario = Scenario::load(file, overrides)?;
    let sim = Simulation::new(&scenario)?;
    std::fs::create_dir_all(out).map_err(|source| CliError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let every = (scenario.scenario.log_every_s / scenario.scenario.control_period_s).round() as u64;
    let log = TimeSeriesWriter::create(&out.join("timeseries.csv"), sim.model.wheels.len(), every)?;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(sim.steps_total())
    };
    bar.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_message(scenario.name.clone());
    let started = Instant::now();
    let sim = run_headless(sim, Some(log), 1000, |done| bar.set_position(done))?;
    bar.finish_and_clear();
    let summary = Summary::of(&sim, &scenario.name, started.elapsed().as_secs_f64());
    summary.write(&out.join("summary.json"))?;
    Ok(summary)
}
