//! `evsim`: the command-line front end. Every command is a thin layer over the library crates.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use evsim::AppError;
use evsim::reproduce::{Options, Which, reproduce};
use evsim::runner::{RunSpec, run_one};
use evsim_ems::gains::AggregatedPlant;
use evsim_ems::inner::{Drive, WheelInput, optimality_grid};
use evsim_ems::outer::OuterGains;
use evsim_ems::passivity::{OuterDesign, Rational, certify, certify_paper};
use evsim_sim::output::{SeriesFormat, Summary};
use evsim_sim::world::settled_wheel_loads_n;
use evsim_vehicle::VehicleModel;
use evsim_vehicle::default_params_path;
use evsim_vehicle::params::ForwardAxis;
use indicatif::ProgressBar;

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
        /// Road friction for the settled loads and the cornering stiffnesses.
        #[arg(long, default_value_t = 0.8)]
        mu: f64,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        /// Print a starter parameter file for the URDF (every placeholder commented with its
        /// rule), e.g. `evsim vehicle X.urdf --template > X.toml`.
        #[arg(long)]
        template: bool,
        /// Template: the top speed the motors, gear and battery are sized for, km/h (default
        /// 120 for 200 kg and more, else 10).
        #[arg(long)]
        top_speed_kmh: Option<f64>,
        /// Template: time from rest to half the top speed at full torque, s (default 5).
        #[arg(long)]
        accel_time_s: Option<f64>,
        /// A folder to search for `package://` meshes (repeatable; before ROS_PACKAGE_PATH and
        /// the URDF's own folders).
        #[arg(long = "package-path", value_name = "DIR")]
        package_paths: Vec<PathBuf>,
        /// Without a parameter file, and for --template: the root link's axis that points
        /// forward (+x, -x, +y, -y; default +x, REP 103). With one, its `forward_axis` is used.
        #[arg(long, default_value = "+x", allow_hyphen_values = true)]
        forward: String,
    },
    /// Power gap between the practical algorithm (29) and the exact problem (23) on the full
    /// cost (22a)–(22c), over a grid of speeds and total wheel torques.
    Optimality {
        /// The URDF file (default: the Table A1 vehicle, models/three_wheel_ev.urdf in the
        /// source tree evsim was built from, whatever the working directory).
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// Road friction for the driving stiffness D_s = μ · (tyre slope at zero slip).
        #[arg(long, default_value_t = 0.807)]
        mu: f64,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Check the outer-layer design procedure of Section IV-C for given gains (Proposition 4:
    /// F stable, C_eq1 passive, C_w and C_equ output strictly passive, LMIs (32a)-(32b)), or for
    /// any proper rational C_w, Q, P_n given as coefficients (highest power first). Exits 0 when
    /// certified, 2 when a condition fails, 1 on bad input.
    Passivity {
        /// Nominal inertia J_n of P_n = 1/(J_n s), kg m².
        #[arg(long, default_value_t = 34.0)]
        jn: f64,
        /// DOB gain K_f of Q = K_f/(τ_f s + 1).
        #[arg(long, default_value_t = 0.8)]
        kf: f64,
        /// Filter time constant τ_f, s.
        #[arg(long, default_value_t = 0.05)]
        tau_f: f64,
        /// Speed-controller gain K_w.
        #[arg(long, default_value_t = 2500.0)]
        kw: f64,
        /// Speed-controller time constant τ_w, s.
        #[arg(long, default_value_t = 0.15)]
        tau_w: f64,
        /// C_w numerator coefficients, e.g. `125,500` (replaces the first-order C_w of (30)).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        cw_num: Option<Vec<f64>>,
        /// C_w denominator coefficients, e.g. `0.15,1`.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        cw_den: Option<Vec<f64>>,
        /// Q numerator coefficients.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q_num: Option<Vec<f64>>,
        /// Q denominator coefficients.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q_den: Option<Vec<f64>>,
        /// P_n numerator coefficients.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        pn_num: Option<Vec<f64>>,
        /// P_n denominator coefficients.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        pn_den: Option<Vec<f64>>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Reproduce the paper's Test 1 (Methods 1-4) and Test 2 (S1-S4) in parallel; write every
    /// run, DIR/report.md, DIR/report.json and the figures (DIR/figures).
    Reproduce {
        /// Which tests.
        #[arg(value_enum, default_value = "all")]
        which: WhichArg,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// The folder with test1.toml, test2.toml and paper.toml (default: scenarios/ in the
        /// source tree evsim was built from, whatever the working directory).
        #[arg(long)]
        scenarios: Option<PathBuf>,
        /// Shortened Test 2 (the first 400 s of the NEDC) for smoke tests.
        #[arg(long)]
        quick: bool,
        /// Also run every method and strategy in full 3D with a lane-keeping driver, on the
        /// test's road and with the low-friction windows under the right front and rear wheels only
        /// (DIR/test1_3d, DIR/test1_3d_split, ...), and report what changes.
        #[arg(long)]
        full_3d: bool,
        /// Also run every method and strategy with the driver following the trace's position
        /// instead of its speed, so that every run covers the same distance (DIR/test1_catch_up,
        /// DIR/test2_catch_up), and decide the claims again.
        #[arg(long)]
        equal_distance: bool,
        #[command(flatten)]
        format: FormatArg,
        /// No progress bars.
        #[arg(long)]
        quiet: bool,
        /// Clear a non-empty output folder first (otherwise it is refused).
        #[arg(long)]
        force: bool,
    },
    /// Measure a full run (default: Test 2's NEDC with S3, the proposed EMS) against the bare
    /// rapier step of the same scene: wall time, real-time factor, µs per step, overhead, peak
    /// memory.
    Bench {
        /// The scenario (default: scenarios/test2.toml in the source tree evsim was built
        /// from, whatever the working directory).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        /// Where the run's time series goes (default: a folder in the system's temp dir).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a standard manoeuvre (constant-radius, step-steer, double-lane-change,
    /// sine-with-dwell, straight-braking, mu-split-braking, tip-over, bump, rough-road); write its runs, its
    /// figure and DIR/maneuver.json with the metrics.
    Maneuver {
        /// The manoeuvre.
        name: String,
        /// Output folder (created if missing; refused if it holds files, unless --force).
        #[arg(long)]
        out: PathBuf,
        /// The URDF file (default: the Table A1 vehicle, models/three_wheel_ev.urdf in the
        /// source tree evsim was built from, whatever the working directory).
        #[arg(long)]
        vehicle: Option<PathBuf>,
        /// The parameter file (default: beside the URDF, extension .toml).
        #[arg(long)]
        params: Option<PathBuf>,
        /// The speed, m/s (default per manoeuvre).
        #[arg(long)]
        speed_mps: Option<f64>,
        /// A manoeuvre parameter (`--set radius_m=30`) or a scenario override as for `run`
        /// (`--set friction.mu=0.5`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        #[command(flatten)]
        format: FormatArg,
        /// Print the metrics as JSON.
        #[arg(long)]
        json: bool,
        /// Clear a non-empty output folder first.
        #[arg(long)]
        force: bool,
    },
    /// Run a scenario over a grid, explicit cases and a Latin hypercube sample of `--set` keys
    /// (SPEC.toml), in parallel and resumable; write DIR/runs/<id>/ and DIR/sweep.csv.
    /// `evsim sweep merge OUT DIR...` joins the tables of shards.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        /// The sweep spec (TOML).
        #[arg(required = true)]
        spec: Option<PathBuf>,
        /// Output folder; rerunning into it skips the runs that are complete with unchanged
        /// inputs.
        #[arg(long, required = true)]
        out: Option<PathBuf>,
        /// Runs at a time (default: one per core).
        #[arg(long)]
        jobs: Option<usize>,
        /// Only the runs i with i mod N = K (`K/N`, 0 <= K < N), or `slurm` for the task of a
        /// Slurm job array (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT).
        #[arg(long)]
        shard: Option<String>,
        #[command(flatten)]
        format: FormatArg,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Rerun every run (without --shard, empty the folder first).
        #[arg(long)]
        force: bool,
    },
    /// Compare runs side by side: run folders, sweep folders or sweep tables. Prints a table
    /// and writes DIR/compare.csv, compare.parquet and the figure compare.png/.svg (energy,
    /// Wh/km, distance, slip index, SOC, battery Wh/km).
    Compare {
        /// Run folders (summary.json), sweep folders (sweep.csv) or sweep tables (CSV).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output folder for the table and the figure.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run one scenario headless; write DIR/timeseries.csv.gz (or .csv, .parquet) and
    /// DIR/summary.json.
    Run {
        /// The scenario TOML file.
        scenario: PathBuf,
        /// Output folder (created if missing; refused if it holds files, unless --force).
        #[arg(long)]
        out: PathBuf,
        /// Override a scenario value, e.g. `--set controller.kind=coast` (TOML value syntax).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        overrides: Vec<String>,
        #[command(flatten)]
        format: FormatArg,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Clear a non-empty output folder first.
        #[arg(long)]
        force: bool,
    },
}

#[derive(Subcommand)]
enum SweepAction {
    /// Join sweep tables (shards' folders or CSV files) into OUT, sorted by run id; tables of
    /// different sweeps are refused.
    Merge {
        /// The merged table (CSV).
        out: PathBuf,
        /// Shard folders (their sweep.shard-*.csv, else sweep.csv) or table files.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
    },
    /// Decide the paper's claims at every point of a sweep of Test 1's methods or Test 2's
    /// strategies, as `evsim reproduce` decides them; write DIR/claims.csv and .parquet.
    Claims {
        /// The sweep's folder (its sweep.csv, or its shards' tables, and runs/).
        dir: PathBuf,
        /// The paper's numbers (default: scenarios/paper.toml in the source tree evsim was
        /// built from, whatever the working directory).
        #[arg(long)]
        paper: Option<PathBuf>,
        /// Also give each claim's share per value of this varied key (e.g. reference.follow).
        #[arg(long, value_name = "KEY")]
        by: Option<String>,
    },
}

/// `--format`, of every command that writes runs.
#[derive(clap::Args)]
struct FormatArg {
    /// Time-series format: csv.gz (the default), csv or parquet (sets `log_format`).
    #[arg(long = "format", value_name = "FORMAT")]
    format: Option<SeriesFormat>,
}

impl FormatArg {
    /// The scenario override it stands for, if given.
    fn as_override(&self) -> Option<String> {
        self.format.map(evsim::runner::format_override)
    }
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum WhichArg {
    Test1,
    Test2,
    All,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let json = cli.command.json();
    // SIGINT stops every run at its next step; each writes its summary and what it logged.
    // Without a handler (it could not be installed) SIGINT kills the process as usual, and
    // the files left are the `.partial` ones.
    // A second SIGINT (a run that does not reach its next step) exits at once.
    let _ = ctrlc::set_handler(|| {
        if evsim_sim::app::interrupt_requested() {
            std::process::exit(130);
        }
        evsim_sim::app::request_interrupt();
    });
    match run(cli) {
        Ok(code) => code,
        Err(AppError::Interrupted) => {
            eprintln!("interrupted: the files written so far are complete up to the last step");
            ExitCode::from(130)
        }
        Err(e) => {
            eprintln!("error: {e}");
            // A script that asked for JSON gets the error as JSON on stdout too.
            if json {
                println!("{}", serde_json::json!({ "error": e.to_string() }));
            }
            ExitCode::FAILURE
        }
    }
}

impl Command {
    /// Whether the command was asked for JSON output.
    fn json(&self) -> bool {
        match self {
            Self::Vehicle { json, .. }
            | Self::Optimality { json, .. }
            | Self::Passivity { json, .. }
            | Self::Bench { json, .. }
            | Self::Maneuver { json, .. } => *json,
            Self::Reproduce { .. }
            | Self::Run { .. }
            | Self::Sweep { .. }
            | Self::Compare { .. } => false,
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode, AppError> {
    if let Command::Passivity {
        jn,
        kf,
        tau_f,
        kw,
        tau_w,
        cw_num,
        cw_den,
        q_num,
        q_den,
        pn_num,
        pn_den,
        json,
    } = cli.command
    {
        let tfs = [
            ("cw", cw_num, cw_den),
            ("q", q_num, q_den),
            ("pn", pn_num, pn_den),
        ];
        return passivity([jn, kf, tau_f, kw, tau_w], tfs, json);
    }
    if let Command::Sweep {
        action: None,
        spec,
        out,
        jobs,
        shard,
        format,
        quiet,
        force,
    } = cli.command
    {
        let (Some(spec), Some(out)) = (spec, out) else {
            return Err(AppError::Usage(
                "sweep: give SPEC.toml and --out DIR".into(),
            ));
        };
        return sweep(
            &spec,
            &out,
            jobs,
            shard.as_deref(),
            format.format,
            quiet,
            force,
        );
    }
    run_command(cli.command).map(|()| ExitCode::SUCCESS)
}

/// A rational function from `--X-num`/`--X-den`, or `default` when neither is given.
fn rational(
    name: &str,
    num: Option<Vec<f64>>,
    den: Option<Vec<f64>>,
    default: &Rational,
) -> Result<Rational, AppError> {
    match (num, den) {
        (None, None) => Ok(default.clone()),
        (Some(n), Some(d)) => Rational::new(n, d)
            .map_err(|e| AppError::Usage(format!("--{name}-num/--{name}-den: {e}"))),
        _ => Err(AppError::Usage(format!(
            "give both --{name}-num and --{name}-den"
        ))),
    }
}

type TfArgs = (&'static str, Option<Vec<f64>>, Option<Vec<f64>>);

fn passivity(gains: [f64; 5], tfs: [TfArgs; 3], json: bool) -> Result<ExitCode, AppError> {
    let [jn, kf, tau_f, kw, tau_w] = gains;
    let custom = tfs.iter().any(|(_, n, d)| n.is_some() || d.is_some());
    let usage = |e: evsim_ems::EmsError| AppError::Usage(e.to_string());
    let certificate = if custom {
        let paper = OuterDesign::paper(jn, kf, tau_f, kw, tau_w).map_err(usage)?;
        let [(_, cn, cd), (_, qn, qd), (_, pn, pd)] = tfs;
        let design = OuterDesign {
            c_w: rational("cw", cn, cd, &paper.c_w)?,
            q: rational("q", qn, qd, &paper.q)?,
            p_n: rational("pn", pn, pd, &paper.p_n)?,
        };
        certify(&design).map_err(usage)?
    } else {
        certify_paper(jn, kf, tau_f, kw, tau_w).map_err(usage)?
    };
    if json {
        let text = serde_json::to_string_pretty(&certificate)
            .map_err(|e| AppError::Internal(e.to_string()))?;
        println!("{text}");
    } else {
        println!("{certificate}");
    }
    Ok(if certificate.certified {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// The Table A1 vehicle's URDF in the source tree, the default of `--vehicle`.
fn builtin_vehicle() -> Result<PathBuf, AppError> {
    evsim::builtin_path("models/three_wheel_ev.urdf", "--vehicle URDF")
}

fn run_command(command: Command) -> Result<(), AppError> {
    match command {
        Command::Passivity { .. } => Ok(()),
        Command::Bench {
            scenario,
            overrides,
            out,
            json,
        } => {
            // Without --out, the run's files go to a temporary folder that is removed after.
            let temporary = out.is_none();
            let out = out.unwrap_or_else(|| {
                std::env::temp_dir().join(format!("evsim-bench-{}", std::process::id()))
            });
            let scenario = match scenario {
                Some(s) => s,
                None => evsim::builtin_path("scenarios/test2.toml", "--scenario FILE")?,
            };
            let r = evsim::bench::bench(&scenario, &overrides, &out);
            if temporary {
                let _ = std::fs::remove_dir_all(&out);
            }
            let r = r?;
            if json {
                let text = serde_json::to_string_pretty(&r)
                    .map_err(|e| AppError::Internal(e.to_string()))?;
                println!("{text}");
            } else {
                println!(
                    "{}: {:.0} s simulated in {} steps",
                    r.scenario, r.simulated_s, r.steps
                );
                println!(
                    "  full run     {:.2} s wall, real-time factor {:.0}, {:.2} µs/step",
                    r.wall_s, r.real_time_factor, r.us_per_step
                );
                if let Some(cpu) = r.cpu_us_per_step {
                    println!("  full run     {cpu:.2} µs/step of CPU time on its thread");
                }
                println!(
                    "  bare rapier  {:.2} µs/step ({} bodies, {} joints, same parameters): overhead {:.2}x",
                    r.bare_rapier_us_per_step, r.bodies, r.joints, r.overhead_ratio
                );
                println!(
                    "  bare rapier with the force API touched every step {:.2} µs/step: overhead {:.2}x",
                    r.bare_rapier_forced_us_per_step, r.overhead_vs_forced_ratio
                );
                if let Some(mb) = r.peak_rss_mb {
                    println!("  peak memory  {mb:.1} MB");
                }
            }
            Ok(())
        }
        Command::Vehicle {
            urdf,
            params,
            mu,
            json,
            template,
            top_speed_kmh,
            accel_time_s,
            package_paths,
            forward,
        } => {
            let forward: ForwardAxis =
                toml::Value::String(forward.clone())
                    .try_into()
                    .map_err(|_| {
                        AppError::Usage(format!("--forward {forward}: one of +x, -x, +y, -y"))
                    })?;
            if template {
                vehicle_template(&urdf, &package_paths, forward, top_speed_kmh, accel_time_s)
            } else if params.is_none() && !default_params_path(&urdf).exists() {
                vehicle_discovery(&urdf, &package_paths, forward, json)
            } else {
                if forward != ForwardAxis::PlusX {
                    eprintln!(
                        "warning: --forward is for a URDF without a parameter file and for --template; the parameter file's forward_axis is used"
                    );
                }
                vehicle(&urdf, params.as_deref(), &package_paths, mu, json)
            }
        }
        Command::Optimality { vehicle, mu, json } => {
            let vehicle = match vehicle {
                Some(v) => v,
                None => builtin_vehicle()?,
            };
            optimality(&vehicle, mu, json)
        }
        Command::Reproduce {
            which,
            out,
            scenarios,
            quick,
            full_3d,
            equal_distance,
            format,
            quiet,
            force,
        } => {
            let scenarios = match scenarios {
                Some(s) => s,
                None => evsim::builtin_path("scenarios", "--scenarios DIR")?,
            };
            // The inputs first: a bad --scenarios must not cost the old results.
            for name in ["test1.toml", "test2.toml", "paper.toml"] {
                let file = scenarios.join(name);
                std::fs::metadata(&file).map_err(AppError::io(&file))?;
            }
            evsim::runner::prepare_out_dir(&out, force)?;
            let which = match which {
                WhichArg::Test1 => Which::Test1,
                WhichArg::Test2 => Which::Test2,
                WhichArg::All => Which::All,
            };
            let opts = Options {
                which,
                quick,
                full_3d,
                equal_distance,
                quiet,
                format: format.format,
            };
            let report = reproduce(&scenarios, &out, &opts)?;
            let reproduced = report.claims.iter().filter(|c| c.reproduced).count();
            let variants = || report.full_3d.iter().chain(&report.catch_up);
            let runs_3d: usize = variants().map(|r| r.runs.len()).sum();
            println!(
                "{} runs in {:.1} s; {reproduced} of {} claims reproduced; wrote {}",
                report.test1.len() + report.test2.len() + runs_3d,
                report.wall_time_s,
                report.claims.len(),
                out.join("report.md").display()
            );
            for r in variants() {
                let spun: Vec<&str> = r
                    .runs
                    .iter()
                    .filter(|run| run.spun_out)
                    .map(|run| run.label.as_str())
                    .collect();
                let held = r.claims.iter().filter(|c| c.reproduced).count();
                println!(
                    "{} {}: {held} of {} claims hold; spun out: {}",
                    r.test,
                    r.variant.title(),
                    r.claims.len(),
                    if spun.is_empty() {
                        "none".to_string()
                    } else {
                        spun.join(", ")
                    }
                );
            }
            Ok(())
        }
        Command::Maneuver {
            name,
            out,
            vehicle,
            params,
            speed_mps,
            mut sets,
            format,
            json,
            force,
        } => {
            sets.extend(format.as_override());
            let maneuver = evsim::maneuver::Maneuver::from_name(&name)?;
            let vehicle = match vehicle {
                Some(v) => v,
                None => builtin_vehicle()?,
            };
            // The inputs first: a bad --set must not cost the old results.
            let prepared = evsim::maneuver::prepare(&evsim::maneuver::Request {
                maneuver,
                out: out.clone(),
                vehicle,
                params,
                speed_mps,
                sets,
            })?;
            evsim::runner::prepare_out_dir(&out, force)?;
            let doc = prepared.run()?;
            if json {
                let text = serde_json::to_string_pretty(&doc)
                    .map_err(|e| AppError::Internal(e.to_string()))?;
                println!("{text}");
            } else {
                println!("{name}: wrote {}", out.join("maneuver.json").display());
            }
            Ok(())
        }
        Command::Sweep {
            action: Some(SweepAction::Merge { out, inputs }),
            ..
        } => {
            let n = evsim::sweep::merge(&out, &inputs)?;
            println!("merged {n} runs into {}", out.display());
            Ok(())
        }
        Command::Sweep {
            action: Some(SweepAction::Claims { dir, paper, by }),
            ..
        } => sweep_claims(&dir, paper, by.as_deref()),
        Command::Sweep { action: None, .. } => Ok(()),
        Command::Compare { inputs, out } => compare(&inputs, &out),
        Command::Run {
            scenario,
            out,
            mut overrides,
            format,
            quiet,
            force,
        } => {
            overrides.extend(format.as_override());
            evsim::runner::prepare_out_dir(&out, force)?;
            run_scenario(&scenario, &out, &overrides, quiet).map(|summary| {
            println!(
                "{}: {:.2} Wh over {:.1} m along the path in {:.1} s (real-time factor {:.0}); wrote {}",
                summary.scenario,
                summary.energy_wh,
                summary.path_distance_m,
                summary.duration_s,
                summary.real_time_factor,
                out.display()
            );
        })
        }
    }
}

/// `evsim vehicle FILE --template`.
fn vehicle_template(
    urdf: &Path,
    package_paths: &[PathBuf],
    forward: ForwardAxis,
    top_speed_kmh: Option<f64>,
    accel_time_s: Option<f64>,
) -> Result<(), AppError> {
    let robot = evsim_vehicle::read_urdf(urdf)?;
    let found = evsim_vehicle::detect::discover(&robot, urdf, package_paths, forward)?;
    let mut targets = evsim::template::Targets::for_mass(found.total_mass_kg);
    for (flag, value, slot) in [
        (
            "--top-speed-kmh",
            top_speed_kmh.map(|v| v / 3.6),
            &mut targets.top_speed_mps,
        ),
        ("--accel-time-s", accel_time_s, &mut targets.accel_time_s),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && v > 0.0) {
                return Err(AppError::Usage(format!(
                    "{flag}: must be a finite number > 0"
                )));
            }
            *slot = v;
        }
    }
    let text = evsim::template::parameter_file(&found, targets).map_err(AppError::Usage)?;
    print!("{text}");
    Ok(())
}

/// `evsim vehicle FILE` without a parameter file: what the URDF alone says.
fn vehicle_discovery(
    urdf: &Path,
    package_paths: &[PathBuf],
    forward: ForwardAxis,
    json: bool,
) -> Result<(), AppError> {
    let robot = evsim_vehicle::read_urdf(urdf)?;
    let d = evsim_vehicle::detect::discover(&robot, urdf, package_paths, forward)?;
    let wheels: Vec<serde_json::Value> = d
        .wheels
        .iter()
        .zip(&d.static_loads_n)
        .map(|(w, z)| {
            serde_json::json!({
                "joint": w.joint,
                "link": w.link,
                "radius_m": w.radius_m,
                "radius_source": w.radius_source,
                "centre_cs_m": [w.centre_cs.x, w.centre_cs.y, w.centre_cs.z],
                "axis_cs": [w.axis_cs.x, w.axis_cs.y, w.axis_cs.z],
                "axis_points_right": w.axis_points_right,
                "driven": w.driven(),
                "steer_joint": w.steer_joint,
                "caster_swivel": w.caster_swivel,
                "mass_kg": w.mass_kg,
                "spin_inertia_kgm2": w.spin_inertia_kgm2,
                "static_load_statics_n": z,
            })
        })
        .collect();
    if json {
        let doc = serde_json::json!({
            "name": d.name,
            "urdf": d.urdf_path,
            "params": null,
            "links": d.links.iter().map(|(n, m, b)| serde_json::json!({"name": n, "mass_kg": m, "body": b})).collect::<Vec<_>>(),
            "total_mass_kg": d.total_mass_kg,
            "cog_cs_m": [d.cog_cs.x, d.cog_cs.y, d.cog_cs.z],
            "wheels": wheels,
            "locked_joints": d.locked.iter().map(|(n, t, why)| serde_json::json!({"joint": n, "type": t.name(), "why": why})).collect::<Vec<_>>(),
            "undecided": d.undecided,
            "urdf_warnings": robot.warnings,
        });
        println!("{doc:#}");
        return Ok(());
    }
    println!(
        "vehicle {} ({}): no parameter file {}; what the URDF alone says",
        d.name,
        d.urdf_path.display(),
        default_params_path(urdf).display()
    );
    println!(
        "  links (mass kg -> the body it is part of once fixed and locked joints are merged):"
    );
    for (name, mass, body) in &d.links {
        println!("    {name:<24} {mass:>10.3}  -> {body}");
    }
    for w in &robot.warnings {
        println!("  urdf warning      {w}");
    }
    println!("  total mass        {:.3} kg", d.total_mass_kg);
    println!(
        "  COG (chassis)     x {:+.4} m, y {:+.4} m, z {:+.4} m",
        d.cog_cs.x, d.cog_cs.y, d.cog_cs.z
    );
    println!("  wheels (front to rear, left first; the template numbers them so):");
    for (i, (w, z)) in d.wheels.iter().zip(&d.static_loads_n).enumerate() {
        println!(
            "    {} {:<20} r {:.4} m ({}), centre ({:+.3}, {:+.3}, {:+.3}) m, axis ({:+.2}, {:+.2}, {:+.2}), {}{}{}, {:.2} kg, J {:.4} kg m², Z statics {:.1} N",
            i + 1,
            w.joint,
            w.radius_m,
            w.radius_source,
            w.centre_cs.x,
            w.centre_cs.y,
            w.centre_cs.z,
            w.axis_cs.x,
            w.axis_cs.y,
            w.axis_cs.z,
            if w.driven() { "driven" } else { "passive" },
            w.steer_joint
                .as_ref()
                .map_or(String::new(), |s| format!(", steered by {s}")),
            if w.axis_points_right {
                ", axis points right (sign taken care of)"
            } else {
                ""
            },
            w.mass_kg,
            w.spin_inertia_kgm2,
            z
        );
    }
    for (name, t, why) in &d.locked {
        println!("  locked at zero    {name} ({}: {why})", t.name());
    }
    for u in &d.undecided {
        println!("  undecided         {u}");
    }
    if d.wheels.len() >= 3 {
        // The same options, so that the template finds what this report found.
        let mut flags = String::new();
        if forward != ForwardAxis::PlusX {
            flags.push_str(&format!(" --forward={}", forward.name()));
        }
        for p in package_paths {
            flags.push_str(&format!(" --package-path {}", p.display()));
        }
        println!(
            "  next: evsim vehicle {}{flags} --template > {}",
            urdf.display(),
            default_params_path(urdf).display()
        );
    }
    Ok(())
}

fn vehicle(
    urdf: &Path,
    params: Option<&Path>,
    package_paths: &[PathBuf],
    mu: f64,
    json: bool,
) -> Result<(), AppError> {
    if !(mu.is_finite() && mu > 0.0) {
        return Err(AppError::Usage(format!(
            "--mu {mu}: must be a finite number > 0"
        )));
    }
    let options = evsim_vehicle::LoadOptions {
        package_paths: package_paths.to_vec(),
        ..Default::default()
    };
    let model = VehicleModel::load_with(urdf, params, &options)?;
    evsim_sim::world::check_stands(&model).map_err(|reason| {
        evsim_vehicle::FieldError::new("settled wheel loads", "at rest on a flat road", reason)
            .in_file(urdf)
    })?;
    let statics = model.static_wheel_loads_n();
    let settled = settled_wheel_loads_n(&model, 0.001, 3.0, mu);
    let cog = model.cog_cs();
    let axles = model.axle_geometry();
    // Cornering stiffness −dF_y/dα at α = 0 and the static load.
    let cornering: Vec<f64> = model
        .wheels
        .iter()
        .zip(&statics)
        .map(|(w, z)| w.tyre.cornering_stiffness_n_per_rad(*z, mu))
        .collect();
    let wheels: Vec<serde_json::Value> = model
        .wheels
        .iter()
        .zip(statics.iter().zip(&settled).zip(&cornering))
        .map(|(w, ((zs, zp), c_alpha))| {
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
                "unsprung_mass_kg": model.unsprung_mass_kg(w.number - 1),
                "tyre_radial_stiffness_n_per_m": w.tyre.radial_stiffness_n_per_m,
                "suspension": model.suspension[w.number - 1].as_ref().map(|s| serde_json::json!({
                    "group": s.group,
                    "kind": s.kind,
                    "urdf_joint": s.urdf_joint,
                    "axis_cs": [s.axis_cs.x, s.axis_cs.y, s.axis_cs.z],
                    "stiffness_n_per_m": s.wheel_rate_n_per_m,
                    // One rate for both directions; null when bump and rebound differ.
                    "damping_n_s_per_m": (s.bump_damping_n_s_per_m == s.rebound_damping_n_s_per_m).then_some(s.bump_damping_n_s_per_m),
                    "damping_bump_n_s_per_m": s.bump_damping_n_s_per_m,
                    "damping_rebound_n_s_per_m": s.rebound_damping_n_s_per_m,
                    "damper_table_at_wheel": s.damper_table,
                    "travel_min_m": s.travel_min_m,
                    "travel_max_m": s.travel_max_m,
                    "motion_ratio": s.motion_ratio,
                    "stop_rate_n_per_m": s.stop_rate_n_per_m,
                    "preload_n": s.preload_n,
                    "preload_from_statics": !s.preload_given,
                })),
                "static_load_statics_n": zs,
                "static_load_physics_n": zp,
                "cornering_stiffness_n_per_rad": c_alpha,
            })
        })
        .collect();
    // The outer-layer gains a scenario without `[controller.gains]` gets on this vehicle, and
    // Proposition 4 for them (the runner refuses gains that fail it).
    let ems = AggregatedPlant::of_vehicle(&model).and_then(|plant| {
        let gains = OuterGains::derived(&plant)?;
        let certificate = gains.require_certified().map(|_| ()).map_err(|e| e.reason);
        Ok((plant, gains, certificate))
    });
    if json {
        let ems_json = match &ems {
            Ok((plant, gains, certificate)) => serde_json::json!({
                "equivalent_inertia_kgm2": plant.inertia_kgm2(),
                "driven_spin_inertia_kgm2": plant.driven_spin_inertia_kgm2(),
                "gain_scale": plant.gain_scale(),
                "default_gains": gains,
                "nominal_loop": gains.nominal_loop(),
                "certified": certificate.is_ok(),
                "certificate_failure": certificate.as_ref().err(),
            }),
            Err(e) => serde_json::json!({ "error": e.to_string() }),
        };
        let doc = serde_json::json!({
            "name": model.name,
            "urdf": model.urdf_path,
            "params": model.params_path,
            "locked_joints": model.locked_joints.iter().map(|(n, t)| serde_json::json!({"joint": n, "type": t.name()})).collect::<Vec<_>>(),
            "urdf_warnings": model.urdf_warnings,
            "tyre_notes": model.tyre_notes,
            "total_mass_kg": model.total_mass_kg(),
            "cog_cs_m": [cog.x, cog.y, cog.z],
            "cog_height_m": model.cog_height_m(),
            "wheelbase_m": axles.wheelbase_m,
            "cog_to_front_axle_m": axles.cog_to_front_axle_m,
            "cog_to_rear_axle_m": axles.cog_to_rear_axle_m,
            "front_track_m": axles.front_track_m,
            "rear_track_m": axles.rear_track_m,
            "yaw_inertia_kgm2": model.yaw_inertia_kgm2(),
            "brakes": model.brakes.as_ref().map(|b| serde_json::json!({
                "max_pressure_bar": b.params.max_pressure_bar,
                "time_constant_s": b.params.time_constant_s,
                "distribution": b.params.distribution,
                "front_share_fixed": b.front_share(&model.front_wheels()),
                "total_capacity_nm": b.total_capacity_nm(),
                "wheels": model.wheels.iter().enumerate().map(|(i, w)| serde_json::json!({
                    "number": w.number,
                    "torque_per_bar_nm": b.torque_per_bar_nm[i],
                    "capacity_nm": b.capacity_nm(i),
                })).collect::<Vec<_>>(),
            })),
            "suspension": model.suspension_summary().map(|sum| {
                let axle = |a: &evsim_vehicle::AxleSuspension| serde_json::json!({
                    "wheels": a.wheels.iter().map(|i| i + 1).collect::<Vec<_>>(),
                    "track_m": a.track_m,
                    "roll_stiffness_n_m_per_rad": a.roll_stiffness_n_m_per_rad,
                    "tyre_roll_stiffness_n_m_per_rad": a.tyre_roll_stiffness_n_m_per_rad,
                    "roll_centre_height_m": a.roll_centre_height_m,
                    "ride_frequency_hz": a.ride_frequency_hz,
                    "unsprung_mass_kg": a.unsprung_mass_kg,
                });
                serde_json::json!({
                    "sprung_mass_kg": sum.sprung_mass_kg,
                    "sprung_cog_height_m": sum.sprung_cog_height_m,
                    "roll_axis_height_at_cog_m": sum.roll_axis_height_at_cog_m,
                    "roll_arm_m": sum.roll_arm_m(),
                    "roll_gradient_rad_per_mps2": sum.roll_gradient_rad_per_mps2(),
                    "front_load_transfer_share": sum.front_load_transfer_share(),
                    "front": axle(&sum.front),
                    "rear": axle(&sum.rear),
                })
            }),
            "anti_roll_bars": model.anti_roll_bars.iter().map(|b| serde_json::json!({
                "wheels": [b.wheels[0] + 1, b.wheels[1] + 1],
                "rate_n_per_m": b.rate_n_per_m,
            })).collect::<Vec<_>>(),
            "mu": mu,
            "wheels": wheels,
            "ems": ems_json,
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
    for w in &model.urdf_warnings {
        println!("  urdf warning      {w}");
    }
    for n in &model.tyre_notes {
        println!("  tyre note         {n}");
    }
    for (name, t) in &model.locked_joints {
        println!(
            "  locked at zero    {name} ({}: no wheel's spin or steering joint)",
            t.name()
        );
    }
    println!("  total mass        {:.3} kg", model.total_mass_kg());
    println!(
        "  COG (chassis)     x {:+.4} m, y {:+.4} m, z {:+.4} m; {:.4} m above ground",
        cog.x,
        cog.y,
        cog.z,
        model.cog_height_m()
    );
    println!(
        "  axles             wheelbase {:.4} m (l_f {:.4}, l_r {:.4}); track front {:.4} m, rear {:.4} m",
        axles.wheelbase_m,
        axles.cog_to_front_axle_m,
        axles.cog_to_rear_axle_m,
        axles.front_track_m,
        axles.rear_track_m
    );
    println!(
        "  yaw inertia       {:.3} kg m² about the COG; cornering stiffnesses at μ = {mu}",
        model.yaw_inertia_kgm2()
    );
    for (w, s) in model.wheels.iter().zip(&model.suspension) {
        let Some(s) = s else { continue };
        println!(
            "  suspension {}      [suspension.{}] strut{}, wheel rate {:.1} N/m, damping {:.1}/{:.1} N s/m (bump/rebound), travel [{}, {}] m, preload {:.1} N{}, unsprung {:.2} kg",
            w.number,
            s.group,
            s.urdf_joint
                .as_ref()
                .map_or(String::new(), |j| format!(" (the URDF's joint {j})")),
            s.wheel_rate_n_per_m,
            s.bump_damping_n_s_per_m,
            s.rebound_damping_n_s_per_m,
            s.travel_min_m,
            s.travel_max_m,
            s.preload_n,
            if s.preload_given {
                " (given: the vehicle does not sit at its design height)"
            } else {
                " (from the statics)"
            },
            model.unsprung_mass_kg(w.number - 1)
        );
    }
    if let Some(sum) = model.suspension_summary() {
        for (name, a) in [("front", &sum.front), ("rear", &sum.rear)] {
            println!(
                "  {name:<5} axle        roll stiffness {:.1} N m/rad (springs and bar), roll centre {:.4} m, ride {:.3} Hz",
                a.roll_stiffness_n_m_per_rad, a.roll_centre_height_m, a.ride_frequency_hz
            );
        }
        println!(
            "  roll              sprung mass {:.2} kg, COG {:.4} m up, roll axis {:.4} m; gradient {:.5} rad per m/s² ({:.2}°/g), front load-transfer share {:.4} (standard formulas, rigid tyres)",
            sum.sprung_mass_kg,
            sum.sprung_cog_height_m,
            sum.roll_axis_height_at_cog_m,
            sum.roll_gradient_rad_per_mps2(),
            sum.roll_gradient_rad_per_mps2().to_degrees() * model.gravity_mps2,
            sum.front_load_transfer_share()
        );
    }
    println!(
        "  wheel  joint        r [m]   centre (chassis) [m]        motor   G       J_w+G²J_m   Z statics  Z physics [N]  C_α [N/rad]"
    );
    for (w, ((zs, zp), c_alpha)) in model
        .wheels
        .iter()
        .zip(statics.iter().zip(&settled).zip(&cornering))
    {
        println!(
            "  {:<5}  {:<11}  {:.3}   ({:+.3}, {:+.3}, {:+.3})   {:<6}  {:<6.3}  {:>8.4}    {:>8.1}   {:>8.1}  {:>10.0}",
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
            zp,
            c_alpha
        );
    }
    match &model.brakes {
        Some(b) => println!(
            "  friction brakes   {:.1} N m in all at {} bar (wheels {}), front share {:.3} when fixed; {:?} distribution, {} s actuator",
            b.total_capacity_nm(),
            b.params.max_pressure_bar,
            model
                .wheels
                .iter()
                .enumerate()
                .map(|(i, w)| format!("{} {:.0} N m", w.number, b.capacity_nm(i)))
                .collect::<Vec<_>>()
                .join(", "),
            b.front_share(&model.front_wheels()),
            b.params.distribution,
            b.params.time_constant_s
        ),
        None => println!(
            "  friction brakes   none: only the motors brake ([brakes] in the parameter file)"
        ),
    }
    match &ems {
        Ok((plant, g, certificate)) => {
            let l = g.nominal_loop();
            let a1 = AggregatedPlant::table_a1();
            println!(
                "  EMS default gains J_n {:.4} kg m², K_f {}, τ_f {} s, K_w {:.2} N m s/rad, τ_w {} s",
                g.j_n_kgm2, g.k_f, g.tau_f_s, g.k_w, g.tau_w_s
            );
            println!(
                "                    the paper's J_n = 34, K_w = 2500 times s = min(J/J_A1, J_d/J_d,A1) = min({:.4}/{:.4}, {:.4}/{:.4}) = {:.4}",
                plant.inertia_kgm2(),
                a1.inertia_kgm2(),
                plant.driven_spin_inertia_kgm2(),
                a1.driven_spin_inertia_kgm2(),
                plant.gain_scale()
            );
            println!(
                "                    (J = m r² + Σ(J_w + G² J_m), J_d the driven wheels' part, at the wheel side)"
            );
            println!(
                "                    nominal loop C_w P_n: crossover {:.1} rad/s, phase margin {:.0}°, ω_n {:.2} rad/s, ζ {:.2}",
                l.crossover_radps, l.phase_margin_deg, l.natural_frequency_radps, l.damping_ratio
            );
            match certificate {
                Ok(()) => println!("                    Proposition 4: certified"),
                Err(e) => println!("                    Proposition 4: NOT certified: {e}"),
            }
        }
        Err(e) => println!("  EMS default gains none: {e}"),
    }
    Ok(())
}

/// Speeds (m/s) and total wheel torques (N m) of the `optimality` grid.
const OPTIMALITY_SPEEDS_MPS: [f64; 7] = [1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0];
const OPTIMALITY_TORQUES_NM: [f64; 7] = [-600.0, -300.0, -100.0, 100.0, 300.0, 600.0, 1000.0];

fn optimality(urdf: &Path, mu: f64, json: bool) -> Result<(), AppError> {
    let model = VehicleModel::load(urdf, None)?;
    if !(mu.is_finite() && mu > 0.0) {
        return Err(AppError::Usage(format!(
            "--mu {mu}: must be a finite number > 0"
        )));
    }
    let driven: Vec<&evsim_vehicle::WheelModel> = model.driven_wheels().collect();
    let drives = Drive::of_vehicle(&model);
    let radius = model.mean_driven_radius_m();
    let statics = model.driven_only(&model.static_wheel_loads_n());
    let transfer = model.driven_only(&model.load_transfer_n_per_mps2());
    let m_eff = model.total_mass_kg()
        + model
            .wheels
            .iter()
            .map(|w| w.spin_inertia_kgm2() / w.radius_m.powi(2))
            .sum::<f64>();
    // Loads at the quasi-steady acceleration that T_a gives against the drag at v_x.
    let wheels_at = |vx: f64, ta: f64| -> Vec<WheelInput> {
        let a = (ta / radius - model.aero.drag_force_n(vx)) / m_eff;
        driven
            .iter()
            .enumerate()
            .map(|(i, w)| {
                let z_n = (statics[i] + transfer[i] * a).max(0.0);
                WheelInput {
                    driving_stiffness: w.tyre.driving_stiffness(z_n, mu),
                    z_n,
                }
            })
            .collect()
    };
    let rows = optimality_grid(
        &drives,
        wheels_at,
        &OPTIMALITY_SPEEDS_MPS,
        &OPTIMALITY_TORQUES_NM,
        radius,
    );
    if json {
        println!(
            "{:#}",
            serde_json::json!({ "vehicle": model.urdf_path, "mu": mu, "rows": rows })
        );
        return Ok(());
    }
    println!(
        "practical algorithm (29) vs exact problem (23), cost (22a)-(22c); {} , mu = {mu}",
        model.urdf_path.display()
    );
    println!(
        "{:>8} {:>8} {:>14} {:>14} {:>10} {:>9}",
        "vx[m/s]", "Ta[N m]", "practical[W]", "exact[W]", "gap[W]", "gap[%]"
    );
    for r in &rows {
        println!(
            "{:>8.1} {:>8.0} {:>14.2} {:>14.2} {:>10.4} {:>9.5}",
            r.vx_mps, r.ta_nm, r.p_practical_w, r.p_exact_w, r.gap_w, r.gap_pct
        );
    }
    let worst = rows.iter().map(|r| r.gap_pct).fold(0.0, f64::max);
    println!("largest gap {worst:.4} %");
    Ok(())
}

/// `evsim sweep SPEC --out DIR ...`.
fn sweep(
    spec: &Path,
    out: &Path,
    jobs: Option<usize>,
    shard: Option<&str>,
    format: Option<SeriesFormat>,
    quiet: bool,
    force: bool,
) -> Result<ExitCode, AppError> {
    use evsim::sweep::{Shard, SweepOptions};
    if let Some(n) = jobs {
        if n == 0 {
            return Err(AppError::Usage("--jobs 0: give at least 1".into()));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| AppError::Internal(format!("--jobs {n}: {e}")))?;
    }
    let shard = match shard {
        None => Shard::All,
        Some(text) => {
            Shard::parse(text, &|name| std::env::var(name).ok()).map_err(AppError::Usage)?
        }
    };
    let r = evsim::sweep::sweep(
        spec,
        out,
        &SweepOptions {
            shard,
            force,
            quiet,
            format,
        },
    )?;
    println!(
        "sweep: {} runs, {} run now, {} skipped (complete, inputs unchanged), {} not complete; wrote {}",
        r.selected,
        r.ran,
        r.skipped,
        r.incomplete.len(),
        r.table.display()
    );
    if r.incomplete.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    // The sweep itself worked, but a job array or a script must see that runs are missing.
    const LISTED: usize = 5;
    let more = r.incomplete.len().saturating_sub(LISTED);
    eprintln!(
        "error: {} of {} runs are not complete (their status and error are in {}): {}{}",
        r.incomplete.len(),
        r.selected,
        r.table.display(),
        r.incomplete[..r.incomplete.len().min(LISTED)].join(", "),
        if more > 0 {
            format!(" and {more} more")
        } else {
            String::new()
        }
    );
    Ok(ExitCode::from(SWEEP_INCOMPLETE))
}

/// `evsim sweep claims DIR`: prints each claim's share of the points where it holds.
fn sweep_claims(dir: &Path, paper: Option<PathBuf>, by: Option<&str>) -> Result<(), AppError> {
    let paper = match paper {
        Some(p) => p,
        None => evsim::builtin_path("scenarios/paper.toml", "--paper FILE")?,
    };
    let paper = evsim::reproduce::PaperValues::load(&paper)?;
    let r = evsim::claims::decide(dir, &paper, by)?;
    let decided = r.points.iter().filter(|p| p.claims.is_ok()).count();
    let what = if r.test == "test1" {
        "method"
    } else {
        "strategy"
    };
    println!(
        "{}: {} points, {decided} with every {what} complete",
        dir.display(),
        r.points.len(),
    );
    if decided == 0 {
        return Err(AppError::Format {
            path: r.table,
            message: format!(
                "no point of the sweep has every {what} complete, so no claim is decided (the table's `not decided because` says why at each)"
            ),
        });
    }
    let mut columns: Vec<(String, Vec<(usize, usize)>)> = vec![("all".into(), r.shares(None))];
    if let Some(k) = r.by {
        for v in r.by_values() {
            columns.push((format!("{}={v}", r.keys[k]), r.shares(Some((k, v)))));
        }
    }
    let texts = r.claim_texts();
    for (name, shares) in &columns {
        println!();
        println!("{name}:");
        for (text, (holds, of)) in texts.iter().zip(shares) {
            println!("  {holds:>4} of {of:<4} {text}");
        }
    }
    println!();
    println!("wrote {} (and .parquet)", r.table.display());
    Ok(())
}

/// The exit status of a sweep that wrote its table but has runs that did not complete.
const SWEEP_INCOMPLETE: u8 = 3;

/// `evsim compare INPUT... --out DIR`.
fn compare(inputs: &[PathBuf], out: &Path) -> Result<(), AppError> {
    let mut entries = Vec::new();
    for input in inputs {
        entries.extend(evsim::compare::entries(input)?);
    }
    let png = evsim::compare::write(&entries, out)?;
    let f = |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
    println!(
        "{:<10} {:>9} {:>10} {:>9} {:>10} {:>8} {:>10}  name",
        "run", "status", "energy_Wh", "Wh/km", "distance_m", "slip", "final_SOC"
    );
    for e in &entries {
        println!(
            "{:<10} {:>9} {:>10} {:>9} {:>10} {:>8} {:>10}  {}",
            e.short,
            e.status,
            f(e.energy_wh, 2),
            f(e.wh_per_km(), 2),
            f(e.distance_m, 1),
            f(e.mean_abs_slip, 4),
            f(e.final_soc, 5),
            e.name
        );
    }
    println!(
        "wrote {} and {}",
        out.join("compare.csv").display(),
        png.display()
    );
    Ok(())
}

fn run_scenario(
    file: &Path,
    out: &Path,
    overrides: &[String],
    quiet: bool,
) -> Result<Summary, AppError> {
    let spec = RunSpec {
        scenario: file.to_path_buf(),
        overrides: overrides.to_vec(),
        out: out.to_path_buf(),
        label: file
            .file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned()),
    };
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    let summary = run_one(&spec, &bar, &|_| {})?;
    bar.finish_and_clear();
    Ok(summary)
}
