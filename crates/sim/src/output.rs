//! Output of a run: `timeseries.csv` (one row every `log_every_s`) and `summary.json`.

use std::fmt::Write as _;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::SimError;
use crate::sim::Simulation;

/// Per-wheel columns, `{i}` replaced by the paper's wheel number.
const WHEEL_COLUMNS: [&str; 14] = [
    "mu{i}",
    "omega_w{i}_radps",
    "omega_m{i}_radps",
    "lambda{i}",
    "fz{i}_n",
    "fx{i}_n",
    "torque_m{i}_nm",
    "k{i}",
    "iod{i}_a",
    "id{i}_a",
    "iq{i}_a",
    "p_in{i}_w",
    "p_cu{i}_w",
    "p_fe{i}_w",
];

/// Vehicle-level columns.
const VEHICLE_COLUMNS: [&str; 9] = [
    "t_s",
    "v_ref_mps",
    "vx_mps",
    "ax_mps2",
    "x_m",
    "e_wh",
    "e_batt_wh",
    "soc",
    "pitch_rad",
];

/// The column names for a vehicle with `wheels` wheels.
pub fn columns(wheels: usize) -> Vec<String> {
    let mut out: Vec<String> = VEHICLE_COLUMNS.iter().map(|c| c.to_string()).collect();
    for i in 1..=wheels {
        out.extend(
            WHEEL_COLUMNS
                .iter()
                .map(|c| c.replace("{i}", &i.to_string())),
        );
    }
    out
}

/// Writes `timeseries.csv` rows at a fixed interval of steps.
pub struct TimeSeriesWriter {
    path: PathBuf,
    writer: csv::Writer<BufWriter<File>>,
    every_steps: u64,
    row: Vec<f64>,
    field: String,
}

impl TimeSeriesWriter {
    /// Creates the file and writes the header.
    pub fn create(path: &Path, wheels: usize, every_steps: u64) -> Result<Self, SimError> {
        let file = File::create(path).map_err(|source| SimError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        let mut writer = csv::Writer::from_writer(BufWriter::new(file));
        let header = columns(wheels);
        writer
            .write_record(&header)
            .map_err(|source| SimError::Csv {
                file: path.to_path_buf(),
                source,
            })?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            every_steps: every_steps.max(1),
            row: Vec::with_capacity(header.len()),
            field: String::with_capacity(32),
        })
    }

    /// Writes a row if the simulation is at a logging instant (and always at step 0).
    pub fn maybe_write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        if !sim.steps.is_multiple_of(self.every_steps) {
            return Ok(());
        }
        sample_row(sim, &mut self.row);
        let csv_err = |source| SimError::Csv {
            file: self.path.clone(),
            source,
        };
        for v in &self.row {
            self.field.clear();
            // Shortest representation that reads back to the same f64.
            let _ = write!(self.field, "{v}");
            self.writer.write_field(&self.field).map_err(csv_err)?;
        }
        self.writer
            .write_record(std::iter::empty::<&[u8]>())
            .map_err(csv_err)
    }

    /// Flushes the file.
    pub fn finish(mut self) -> Result<(), SimError> {
        self.writer.flush().map_err(|source| SimError::Io {
            file: self.path.clone(),
            source,
        })
    }
}

/// Fills `row` with the current values in [`columns`] order.
pub fn sample_row(sim: &Simulation, row: &mut Vec<f64>) {
    row.clear();
    row.extend([
        sim.t_s,
        sim.v_ref_mps(),
        sim.vx_mps,
        sim.ax_mps2,
        sim.distance_m(),
        sim.energy_in_j / 3600.0,
        sim.battery.energy_delivered_j / 3600.0,
        sim.battery.soc,
        sim.world.pitch_rad(),
    ]);
    for w in &sim.wheels {
        row.extend([
            w.contact.mu,
            w.state.omega_w_radps,
            w.omega_m_radps,
            w.contact.forces.slip_ratio,
            w.contact.fz_n,
            w.contact.forces.fx_n,
            w.motor.torque_nm,
            w.command.k,
            w.motor.i_od_a,
            w.motor.i_d_a,
            w.motor.i_q_a,
            w.motor.p_in_w,
            w.motor.p_cu_w,
            w.motor.p_fe_w,
        ]);
    }
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Σ∫ p_in dt, Wh (the paper's energy consumption; regeneration counted negative).
    pub energy_wh: f64,
    /// Energy the battery delivered, internal loss included, Wh.
    pub battery_energy_wh: f64,
    /// Final state of charge.
    pub final_soc: f64,
    /// Distance of the COG, m.
    pub distance_m: f64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Control steps.
    pub steps: u64,
    /// Mean |λ| over steps and loaded wheels.
    pub mean_abs_slip: f64,
    /// Max |λ|.
    pub max_abs_slip: f64,
    /// RMS of v_ref − v_x, m/s.
    pub rms_speed_error_mps: f64,
    /// Worst joint anchor separation, m.
    pub max_joint_error_m: f64,
    /// Worst joint axis misalignment, rad.
    pub max_joint_error_rad: f64,
    /// Whether the battery ever hit its power limit.
    pub battery_power_limited: bool,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
    /// Simulated time / wall time.
    pub real_time_factor: f64,
}

impl Summary {
    /// The summary of a simulation that ran for `wall_time_s`.
    pub fn of(sim: &Simulation, name: &str, wall_time_s: f64) -> Self {
        let s = &sim.stats;
        Self {
            scenario: name.to_string(),
            energy_wh: sim.energy_in_j / 3600.0,
            battery_energy_wh: sim.battery.energy_delivered_j / 3600.0,
            final_soc: sim.battery.soc,
            distance_m: sim.distance_m(),
            duration_s: sim.t_s,
            steps: sim.steps,
            mean_abs_slip: if s.slip_count > 0 {
                s.slip_abs_sum / s.slip_count as f64
            } else {
                0.0
            },
            max_abs_slip: s.slip_abs_max,
            rms_speed_error_mps: if sim.t_s > 0.0 {
                (s.speed_error_sq_integral / sim.t_s).sqrt()
            } else {
                0.0
            },
            max_joint_error_m: s.joint_error_max_m,
            max_joint_error_rad: s.joint_error_max_rad,
            battery_power_limited: s.battery_power_limited,
            wall_time_s,
            real_time_factor: if wall_time_s > 0.0 {
                sim.t_s / wall_time_s
            } else {
                f64::INFINITY
            },
        }
    }

    /// Writes it as pretty JSON.
    pub fn write(&self, path: &Path) -> Result<(), SimError> {
        let io = |source| SimError::Io {
            file: path.to_path_buf(),
            source,
        };
        let text = serde_json::to_string_pretty(self).map_err(|e| io(std::io::Error::other(e)))?;
        std::fs::write(path, text + "\n").map_err(io)
    }
}
