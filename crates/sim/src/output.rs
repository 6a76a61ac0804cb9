//! Output of a run: its time series (one row every `log_every_s`, as `timeseries.csv.gz`,
//! `timeseries.csv` or `timeseries.parquet`) and `summary.json`.

use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::sim::Simulation;

/// One vehicle-level column of the time series: its name, its unit and how to read it.
pub struct Column {
    /// Header name.
    pub name: &'static str,
    /// Unit (`-` for none).
    pub unit: &'static str,
    /// Its value now.
    pub value: fn(&Simulation) -> f64,
}

/// One per-wheel column: `{i}` in the name is the paper's wheel number.
pub struct WheelColumn {
    /// Header name with `{i}`.
    pub name: &'static str,
    /// Unit (`-` for none).
    pub unit: &'static str,
    /// Whether wheel `i` has this column (e.g. only steered wheels have a steer angle).
    pub applies: fn(&Simulation, usize) -> bool,
    /// Its value for wheel `i` now.
    pub value: fn(&Simulation, usize) -> f64,
}

fn every_wheel(_: &Simulation, _: usize) -> bool {
    true
}

/// Whether wheel `i`'s tyre has an aligning moment (a magic-formula tyre).
fn aligning(sim: &Simulation, i: usize) -> bool {
    matches!(
        sim.model().wheels[i].tyre.curves,
        evsim_tyre::TyreCurves::MagicFormula(_)
    )
}

fn steered(sim: &Simulation, i: usize) -> bool {
    sim.world().is_steerable(i)
}

/// Whether the run logs its braking (the scenario has a `[braking]` table).
fn braked(sim: &Simulation, _: usize) -> bool {
    sim.braking().logged()
}

/// Whether wheel `i` is sprung.
fn sprung(sim: &Simulation, i: usize) -> bool {
    sim.model().suspension[i].is_some()
}

/// The columns of a sprung vehicle's run, after the wheels' (and before braking's).
pub const SUSPENSION_COLUMNS: &[Column] = &[
    Column {
        name: "z_body_m",
        unit: "m",
        value: |s| s.state().chassis.body_z_ws_m,
    },
    Column {
        name: "az_body_mps2",
        unit: "m/s²",
        value: |s| s.state().az_body_mps2,
    },
    Column {
        name: "e_damper_wh",
        unit: "Wh",
        value: |s| s.world().damper_energy_j() / 3600.0,
    },
];

/// The vehicle-level columns, in file order.
pub const COLUMNS: &[Column] = &[
    Column {
        name: "t_s",
        unit: "s",
        value: |s| s.state().t_s,
    },
    Column {
        name: "v_ref_mps",
        unit: "m/s",
        value: |s| s.v_ref_mps(),
    },
    Column {
        name: "vx_mps",
        unit: "m/s",
        value: |s| s.state().vx_mps,
    },
    Column {
        name: "ax_mps2",
        unit: "m/s²",
        value: |s| s.state().ax_mps2,
    },
    Column {
        name: "x_m",
        unit: "m",
        value: |s| s.distance_m(),
    },
    Column {
        name: "e_wh",
        unit: "Wh",
        value: |s| s.state().energy_in_j / 3600.0,
    },
    Column {
        name: "e_batt_wh",
        unit: "Wh",
        value: |s| s.state().battery.energy_delivered_j / 3600.0,
    },
    Column {
        name: "soc",
        unit: "-",
        value: |s| s.state().battery.soc,
    },
    Column {
        name: "i_batt_a",
        unit: "A",
        value: |s| s.state().battery.current_a,
    },
    Column {
        name: "v_batt_v",
        unit: "V",
        value: |s| s.state().battery.terminal_voltage_v,
    },
    Column {
        name: "p_batt_w",
        unit: "W",
        value: |s| s.state().battery.terminal_voltage_v * s.state().battery.current_a,
    },
    Column {
        name: "derate_factor",
        unit: "-",
        value: |s| s.state().derate_factor,
    },
    Column {
        name: "limit_flags",
        unit: "-",
        value: |s| f64::from(limit_flags(s)),
    },
    Column {
        name: "pitch_rad",
        unit: "rad",
        value: |s| s.world().pitch_rad(),
    },
    Column {
        name: "y_m",
        unit: "m",
        value: |s| s.state().chassis.cog_ws[1],
    },
    Column {
        name: "yaw_rad",
        unit: "rad",
        value: |s| s.state().yaw_rad,
    },
    Column {
        name: "yaw_rate_radps",
        unit: "rad/s",
        value: |s| s.state().chassis.yaw_rate_radps,
    },
    Column {
        name: "vy_mps",
        unit: "m/s",
        value: |s| s.state().chassis.vy_mps,
    },
    Column {
        name: "beta_rad",
        unit: "rad",
        value: |s| side_slip_rad(s),
    },
    Column {
        name: "ay_mps2",
        unit: "m/s²",
        value: |s| s.state().ay_mps2,
    },
    Column {
        name: "roll_rad",
        unit: "rad",
        value: |s| s.state().chassis.roll_rad,
    },
    Column {
        name: "s_m",
        unit: "m",
        value: |s| s.state().path.s_m,
    },
    Column {
        name: "lateral_error_m",
        unit: "m",
        value: |s| s.state().path.lateral_error_m,
    },
    Column {
        name: "heading_error_rad",
        unit: "rad",
        value: |s| s.state().path.heading_error_rad,
    },
    Column {
        name: "steer_cmd_rad",
        unit: "rad",
        value: |s| s.state().steer_command_rad,
    },
];

/// The columns of a run with a `[braking]` table, after the wheels' (and before torque
/// vectoring's).
pub const BRAKING_COLUMNS: &[Column] = &[
    Column {
        name: "pedal",
        unit: "-",
        value: |s| s.braking().pedal(),
    },
    Column {
        name: "e_regen_wh",
        unit: "Wh",
        value: |s| s.state().regen_energy_j / 3600.0,
    },
    Column {
        name: "e_brake_wh",
        unit: "Wh",
        value: |s| s.state().friction_brake_energy_j / 3600.0,
    },
    Column {
        name: "esc_r_ref_radps",
        unit: "rad/s",
        value: |s| s.braking().esc.r_ref_radps,
    },
    Column {
        name: "esc_mz_nm",
        unit: "N m",
        value: |s| s.braking().esc.mz_req_nm,
    },
];

/// The columns of a run with torque vectoring, after all the others.
pub const VECTORING_COLUMNS: &[Column] = &[
    Column {
        name: "r_ref_radps",
        unit: "rad/s",
        value: |s| s.controller().vectoring().map_or(0.0, |v| v.r_ref_radps),
    },
    Column {
        name: "mz_req_nm",
        unit: "N m",
        value: |s| s.controller().vectoring().map_or(0.0, |v| v.mz_req_nm),
    },
    Column {
        name: "mz_nm",
        unit: "N m",
        value: direct_yaw_moment_nm,
    },
];

/// The limits that acted in the last step, as the bits of `limit_flags`: 1 a motor's command
/// exceeded its `torque_limit_nm`, 2 its `power_limit_w`, 4 its `current_limit_a`, 8 its
/// `voltage_limit_v` (any driven wheel); 16 the drives were derated to the battery, or the
/// battery clamped the demand. 0: the run followed its commands.
pub fn limit_flags(sim: &Simulation) -> u8 {
    let st = sim.state();
    let motors = st.wheels.iter().fold(0, |bits, w| {
        let l = w.limits;
        bits | u8::from(l.torque)
            | u8::from(l.power) << 1
            | u8::from(l.current) << 2
            | u8::from(l.voltage) << 3
    });
    motors | u8::from(st.derate_factor < 1.0 || st.battery.limited) << 4
}

/// The realised direct yaw moment of the tyres' longitudinal forces about the COG,
/// M_z = −Σ y_i F_x,i over all wheels, N·m: y_i the contact's offset from the COG along the
/// road-plane lateral axis (+ left), F_x,i along the wheel heading. The definition the
/// yaw-constrained Step 3 plans with; the steer angle's part Σ x_i sin δ_i F_x,i is not in it.
pub fn direct_yaw_moment_nm(sim: &Simulation) -> f64 {
    let c = &sim.state().chassis;
    sim.state()
        .wheels
        .iter()
        .map(|w| {
            let y = (w.contact.contact_x_ws_m - c.cog_ws[0]) * c.lateral_axis_ws[0]
                + (w.contact.contact_y_ws_m - c.cog_ws[1]) * c.lateral_axis_ws[1];
            -y * w.contact.forces.fx_n
        })
        .sum()
}

/// The per-wheel columns, in file order (all of wheel 1's, then wheel 2's, ...).
pub const WHEEL_COLUMNS: &[WheelColumn] = &[
    wheel("mu{i}", "-", |s, i| s.state().wheels[i].contact.mu),
    wheel("omega_w{i}_radps", "rad/s", |s, i| {
        s.state().wheels[i].state.omega_w_radps
    }),
    wheel("omega_m{i}_radps", "rad/s", |s, i| {
        s.state().wheels[i].omega_m_radps
    }),
    wheel("lambda{i}", "-", |s, i| {
        s.state().wheels[i].contact.forces.slip_ratio
    }),
    wheel("fz{i}_n", "N", |s, i| s.state().wheels[i].contact.fz_n),
    wheel("fx{i}_n", "N", |s, i| {
        s.state().wheels[i].contact.forces.fx_n
    }),
    wheel("torque_m{i}_nm", "N m", |s, i| {
        s.state().wheels[i].motor.torque_nm
    }),
    wheel("k{i}", "-", |s, i| s.state().wheels[i].command.k),
    wheel("iod{i}_a", "A", |s, i| s.state().wheels[i].motor.i_od_a),
    wheel("id{i}_a", "A", |s, i| s.state().wheels[i].motor.i_d_a),
    wheel("iq{i}_a", "A", |s, i| s.state().wheels[i].motor.i_q_a),
    wheel("p_in{i}_w", "W", |s, i| s.state().wheels[i].motor.p_in_w),
    wheel("p_cu{i}_w", "W", |s, i| s.state().wheels[i].motor.p_cu_w),
    wheel("p_fe{i}_w", "W", |s, i| s.state().wheels[i].motor.p_fe_w),
    wheel("u{i}_v", "V", |s, i| {
        s.state().wheels[i].motor.voltage_magnitude_v()
    }),
    wheel("fy{i}_n", "N", |s, i| {
        s.state().wheels[i].contact.forces.fy_n
    }),
    wheel("alpha{i}_rad", "rad", |s, i| {
        s.state().wheels[i].contact.forces.slip_angle_rad
    }),
    WheelColumn {
        name: "mz{i}_nm",
        unit: "N m",
        applies: aligning,
        value: |s, i| s.state().wheels[i].contact.forces.mz_nm,
    },
    wheel("lift{i}", "-", |s, i| {
        f64::from(u8::from(s.state().wheels[i].lifted()))
    }),
    WheelColumn {
        name: "steer{i}_rad",
        unit: "rad",
        applies: steered,
        value: |s, i| s.state().wheels[i].steer_rad,
    },
    WheelColumn {
        name: "susp{i}_m",
        unit: "m",
        applies: sprung,
        value: |s, i| s.world().suspension_states()[i].travel_m,
    },
    WheelColumn {
        name: "susp{i}_mps",
        unit: "m/s",
        applies: sprung,
        value: |s, i| s.world().suspension_states()[i].rate_mps,
    },
    WheelColumn {
        name: "fs{i}_n",
        unit: "N",
        applies: sprung,
        value: |s, i| s.world().suspension_states()[i].total_n(),
    },
    WheelColumn {
        name: "tb{i}_nm",
        unit: "N m",
        applies: braked,
        value: |s, i| s.state().wheels[i].brake_torque_nm,
    },
    WheelColumn {
        name: "p_brake{i}_w",
        unit: "W",
        applies: braked,
        value: |s, i| s.state().wheels[i].brake_power_w,
    },
    WheelColumn {
        name: "abs{i}",
        unit: "-",
        applies: braked,
        value: |s, i| abs_phase(s, i),
    },
];

/// Wheel i's ABS phase as a number: 0 not limiting, 1 building, 2 holding, 3 releasing.
fn abs_phase(sim: &Simulation, i: usize) -> f64 {
    use evsim_control::braking::AbsPhase;
    let w = sim.braking().abs_wheels()[i];
    match (w.ceiling_nm, w.phase) {
        (None, _) => 0.0,
        (Some(_), AbsPhase::Build) => 1.0,
        (Some(_), AbsPhase::Hold) => 2.0,
        (Some(_), AbsPhase::Release) => 3.0,
    }
}

const fn wheel(
    name: &'static str,
    unit: &'static str,
    value: fn(&Simulation, usize) -> f64,
) -> WheelColumn {
    WheelColumn {
        name,
        unit,
        applies: every_wheel,
        value,
    }
}

/// Side-slip angle β = atan2(v_y, v_x) of the COG, rad (0 below
/// [`crate::sim::BETA_MIN_SPEED_MPS`], where it is undefined).
pub fn side_slip_rad(sim: &Simulation) -> f64 {
    let c = &sim.state().chassis;
    if c.vx_mps.hypot(c.vy_mps) < crate::sim::BETA_MIN_SPEED_MPS {
        0.0
    } else {
        c.vy_mps.atan2(c.vx_mps)
    }
}

/// The columns of a simulation: (name, vehicle column or (wheel column, wheel index)).
fn layout(sim: &Simulation) -> Vec<(String, ColumnRef)> {
    let mut out: Vec<(String, ColumnRef)> = COLUMNS
        .iter()
        .enumerate()
        .map(|(k, c)| (c.name.to_string(), ColumnRef::Vehicle(k)))
        .collect();
    for (i, w) in sim.model().wheels.iter().enumerate() {
        for (k, c) in WHEEL_COLUMNS.iter().enumerate() {
            if (c.applies)(sim, i) {
                out.push((
                    c.name.replace("{i}", &w.number.to_string()),
                    ColumnRef::Wheel(k, i),
                ));
            }
        }
    }
    if sim.model().is_sprung() {
        out.extend(
            SUSPENSION_COLUMNS
                .iter()
                .enumerate()
                .map(|(k, c)| (c.name.to_string(), ColumnRef::Suspension(k))),
        );
    }
    if sim.braking().logged() {
        out.extend(
            BRAKING_COLUMNS
                .iter()
                .enumerate()
                .map(|(k, c)| (c.name.to_string(), ColumnRef::Braking(k))),
        );
    }
    if sim.controller().vectoring().is_some() {
        out.extend(
            VECTORING_COLUMNS
                .iter()
                .enumerate()
                .map(|(k, c)| (c.name.to_string(), ColumnRef::Vectoring(k))),
        );
    }
    out
}

#[derive(Debug, Clone, Copy)]
enum ColumnRef {
    Vehicle(usize),
    Wheel(usize, usize),
    Suspension(usize),
    Braking(usize),
    Vectoring(usize),
}

/// The column names of a simulation's time series.
pub fn columns(sim: &Simulation) -> Vec<String> {
    layout(sim).into_iter().map(|(n, _)| n).collect()
}

/// The file format of a run's time series (the scenario's `log_format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SeriesFormat {
    /// CSV text compressed with gzip (`timeseries.csv.gz`), the default: a quarter of the plain
    /// file's size, and read as it is by pandas, polars and `zcat`.
    #[default]
    #[serde(rename = "csv.gz")]
    CsvGz,
    /// Plain CSV text (`timeseries.csv`).
    #[serde(rename = "csv")]
    Csv,
    /// Apache Parquet (`timeseries.parquet`): every column Float64 at full precision,
    /// byte-stream-split and gzip-compressed, in row groups of [`PARQUET_ROWS_PER_GROUP`] rows.
    #[serde(rename = "parquet")]
    Parquet,
}

impl SeriesFormat {
    /// Every format.
    pub const ALL: [Self; 3] = [Self::CsvGz, Self::Csv, Self::Parquet];

    /// Its name in a scenario and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::CsvGz => "csv.gz",
            Self::Csv => "csv",
            Self::Parquet => "parquet",
        }
    }

    /// The name of a run's time-series file in this format.
    pub fn file_name(self) -> &'static str {
        match self {
            Self::CsvGz => "timeseries.csv.gz",
            Self::Csv => "timeseries.csv",
            Self::Parquet => "timeseries.parquet",
        }
    }

    /// The format of a file by its name's ending (`.csv.gz`, `.csv`, `.parquet`), if any.
    pub fn of_path(path: &Path) -> Option<Self> {
        let name = path.file_name()?.to_str()?;
        [Self::CsvGz, Self::Parquet, Self::Csv]
            .into_iter()
            .find(|f| name.ends_with(&f.file_name()["timeseries".len()..]))
    }
}

impl std::str::FromStr for SeriesFormat {
    type Err = String;

    fn from_str(name: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown time-series format `{name}`; give one of {}",
                    Self::ALL.map(Self::name).join(", ")
                )
            })
    }
}

/// Rows of a Parquet time series per row group (and per batch buffered before it is encoded):
/// 1024 rows of 80 columns are 0.65 MB, so a run's memory stays small however long it is.
pub const PARQUET_ROWS_PER_GROUP: usize = 1024;

/// The text file under a CSV writer: plain, or through a gzip encoder.
enum TextFile {
    Plain(BufWriter<File>),
    Gz(flate2::write::GzEncoder<BufWriter<File>>),
}

impl Write for TextFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Self::Plain(w) => w.write(buf),
            Self::Gz(w) => w.write(buf),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Self::Plain(w) => w.flush(),
            Self::Gz(w) => w.flush(),
        }
    }
}

impl TextFile {
    /// Writes what is buffered (and the gzip trailer).
    fn finish(self) -> std::io::Result<()> {
        match self {
            Self::Plain(mut w) => w.flush(),
            Self::Gz(w) => w.finish()?.flush(),
        }
    }
}

/// A Parquet time series: rows buffered by column, written a row group at a time.
struct ParquetSink {
    writer: ArrowWriter<File>,
    schema: SchemaRef,
    columns: Vec<Vec<f64>>,
}

impl ParquetSink {
    fn create(file: File, header: &[String]) -> Result<Self, parquet::errors::ParquetError> {
        use parquet::basic::{Compression, Encoding, GzipLevel};
        use parquet::file::properties::WriterProperties;
        let schema: SchemaRef = Arc::new(Schema::new(
            header
                .iter()
                .map(|n| Field::new(n, DataType::Float64, false))
                .collect::<Vec<_>>(),
        ));
        // Byte-stream split puts the exponent and high mantissa bytes of neighbouring samples
        // side by side, where gzip finds them alike (a smooth signal in plain encoding barely
        // compresses).
        let properties = WriterProperties::builder()
            .set_dictionary_enabled(false)
            .set_encoding(Encoding::BYTE_STREAM_SPLIT)
            .set_compression(Compression::GZIP(GzipLevel::default()))
            .set_max_row_group_row_count(Some(PARQUET_ROWS_PER_GROUP))
            .build();
        let writer = ArrowWriter::try_new(file, schema.clone(), Some(properties))?;
        Ok(Self {
            writer,
            columns: vec![Vec::with_capacity(PARQUET_ROWS_PER_GROUP); header.len()],
            schema,
        })
    }

    /// Encodes the buffered rows.
    fn write_batch(&mut self) -> Result<(), parquet::errors::ParquetError> {
        if self.columns.first().is_none_or(Vec::is_empty) {
            return Ok(());
        }
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter_mut()
            .map(|c| {
                let values = std::mem::replace(c, Vec::with_capacity(PARQUET_ROWS_PER_GROUP));
                Arc::new(Float64Array::from(values)) as ArrayRef
            })
            .collect();
        let batch = RecordBatch::try_new(self.schema.clone(), arrays)?;
        self.writer.write(&batch)
    }
}

/// Where the rows go. The Parquet writer is not `Sync`, which a bevy resource must be; the
/// mutex makes it so and costs nothing, as the writer only reaches it by `&mut` (`get_mut`).
enum Sink {
    Text(Box<csv::Writer<TextFile>>),
    Parquet(Box<std::sync::Mutex<ParquetSink>>),
}

/// Writes a run's time series (in any [`SeriesFormat`]) at a fixed interval of steps.
pub struct TimeSeriesWriter {
    /// The file being written, renamed to `path` by [`TimeSeriesWriter::finish`].
    partial: PathBuf,
    path: PathBuf,
    /// The step of the last row written.
    last_step: Option<u64>,
    sink: Sink,
    every_steps: u64,
    layout: Vec<ColumnRef>,
    field: String,
    scratch: String,
}

impl TimeSeriesWriter {
    /// Creates `dir`'s time-series file in `format` and writes the header of `sim`'s columns.
    /// It is written as its name + `.partial` and renamed by [`TimeSeriesWriter::finish`], so
    /// a run that was killed never leaves a file that looks finished.
    pub fn create(
        dir: &Path,
        format: SeriesFormat,
        sim: &Simulation,
        every_steps: u64,
    ) -> Result<Self, SimError> {
        let path = dir.join(format.file_name());
        let partial = partial_name(&path);
        let file =
            File::create(&partial).map_err(|source| SimError::write(partial.clone(), source))?;
        let (header, layout): (Vec<String>, Vec<ColumnRef>) = layout(sim).into_iter().unzip();
        let sink = match format {
            SeriesFormat::Csv | SeriesFormat::CsvGz => {
                let file = BufWriter::new(file);
                let text = if format == SeriesFormat::CsvGz {
                    TextFile::Gz(flate2::write::GzEncoder::new(
                        file,
                        flate2::Compression::default(),
                    ))
                } else {
                    TextFile::Plain(file)
                };
                let mut writer = csv::Writer::from_writer(text);
                writer
                    .write_record(&header)
                    .map_err(|source| SimError::Csv {
                        file: path.clone(),
                        source,
                    })?;
                Sink::Text(Box::new(writer))
            }
            SeriesFormat::Parquet => Sink::Parquet(Box::new(std::sync::Mutex::new(
                ParquetSink::create(file, &header).map_err(|e| parquet_error(&path, e))?,
            ))),
        };
        Ok(Self {
            partial,
            path,
            last_step: None,
            sink,
            every_steps: every_steps.max(1),
            layout,
            field: String::with_capacity(32),
            scratch: String::with_capacity(32),
        })
    }

    /// Writes a row if the simulation is at a logging instant (always at step 0), or has just
    /// finished (so a run that stops early logs its last step).
    pub fn maybe_write(&mut self, sim: &Simulation) -> Result<(), SimError> {
        let step = sim.state().steps;
        if (!step.is_multiple_of(self.every_steps) && !sim.finished())
            || self.last_step == Some(step)
        {
            return Ok(());
        }
        self.last_step = Some(step);
        let values = self.layout.iter().map(|c| match *c {
            ColumnRef::Vehicle(k) => (COLUMNS[k].value)(sim),
            ColumnRef::Wheel(k, i) => (WHEEL_COLUMNS[k].value)(sim, i),
            ColumnRef::Suspension(k) => (SUSPENSION_COLUMNS[k].value)(sim),
            ColumnRef::Braking(k) => (BRAKING_COLUMNS[k].value)(sim),
            ColumnRef::Vectoring(k) => (VECTORING_COLUMNS[k].value)(sim),
        });
        match &mut self.sink {
            Sink::Text(writer) => {
                let csv_err = |source| SimError::Csv {
                    file: self.path.clone(),
                    source,
                };
                for v in values {
                    write_value(&mut self.field, &mut self.scratch, v);
                    writer.write_field(&self.field).map_err(csv_err)?;
                }
                writer
                    .write_record(std::iter::empty::<&[u8]>())
                    .map_err(csv_err)
            }
            Sink::Parquet(sink) => {
                let sink = sink
                    .get_mut()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                for (column, v) in sink.columns.iter_mut().zip(values) {
                    column.push(v);
                }
                if sink.columns[0].len() >= PARQUET_ROWS_PER_GROUP {
                    sink.write_batch()
                        .map_err(|e| parquet_error(&self.path, e))?;
                }
                Ok(())
            }
        }
    }

    /// Writes what is buffered, closes the file and gives it its name.
    pub fn finish(self) -> Result<(), SimError> {
        let write_err = |source| SimError::write(self.partial.clone(), source);
        match self.sink {
            Sink::Text(writer) => writer
                .into_inner()
                .map_err(|e| write_err(std::io::Error::other(e.to_string())))?
                .finish()
                .map_err(write_err)?,
            Sink::Parquet(sink) => {
                let mut sink = sink
                    .into_inner()
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
                sink.write_batch()
                    .and_then(|()| sink.writer.close().map(drop))
                    .map_err(|e| parquet_error(&self.path, e))?;
            }
        }
        std::fs::rename(&self.partial, &self.path)
            .map_err(|source| SimError::write(self.path.clone(), source))
    }
}

/// A Parquet writer's error as a write error of `path`.
fn parquet_error(path: &Path, e: parquet::errors::ParquetError) -> SimError {
    SimError::write(path.to_path_buf(), std::io::Error::other(e))
}

/// Significant digits of the values in the CSV time series (enough to round-trip an f32, far
/// below the model's and the solver's accuracy; `summary.json` keeps full precision).
pub const SIGNIFICANT_DIGITS: usize = 9;
/// Decimal places of the values in the CSV time series at most: nothing finer than 10⁻⁹ of the
/// column's SI unit is written, so rounding noise such as 10⁻²⁷ N reads 0.
pub const DECIMAL_PLACES: usize = 9;

/// Writes `v` into `out` rounded to [`SIGNIFICANT_DIGITS`] significant digits and
/// [`DECIMAL_PLACES`] decimals (the coarser binds), in the shorter of plain (`0.00125`) and
/// exponent (`1.25e-7`) notation, with no trailing zeros except that a plain whole number keeps
/// one decimal (`1180.0`, zero of either sign `0.0`), so that every value reads as a float to
/// readers that infer a column's type from its first rows (polars); non-finite values are
/// `NaN`, `inf`, `-inf`. `scratch` is a reused buffer.
fn write_value(out: &mut String, scratch: &mut String, v: f64) {
    out.clear();
    if !v.is_finite() {
        let _ = write!(out, "{v}");
        return;
    }
    scratch.clear();
    // Correctly rounded d.dddddddde±x; its exponent says whether the decimals bind.
    let _ = write!(scratch, "{:.*e}", SIGNIFICANT_DIGITS - 1, v);
    let exponent = |text: &str| {
        text.rsplit_once('e')
            .and_then(|(_, e)| e.parse::<i32>().ok())
            .unwrap_or(0)
    };
    let last_decimal = exponent(scratch) - (SIGNIFICANT_DIGITS as i32 - 1);
    if last_decimal < -(DECIMAL_PLACES as i32) {
        scratch.clear();
        let _ = write!(scratch, "{:.*}", DECIMAL_PLACES, v);
    }
    // Digits without sign, point and exponent, and the exponent of the first one.
    let negative = scratch.starts_with('-');
    let (mantissa, exp_text) = scratch.split_once('e').unwrap_or((scratch.as_str(), ""));
    let (int_part, frac_part) = mantissa
        .trim_start_matches('-')
        .split_once('.')
        .unwrap_or((mantissa.trim_start_matches('-'), ""));
    let all = int_part.bytes().chain(frac_part.bytes());
    let Some(lead) = all.clone().position(|b| b != b'0') else {
        out.push_str("0.0");
        return;
    };
    let first_exp = if exp_text.is_empty() {
        int_part.len() as i32 - 1 - lead as i32
    } else {
        exp_text.parse::<i32>().unwrap_or(0) + int_part.len() as i32 - 1 - lead as i32
    };
    let mut digits: Vec<u8> = all.skip(lead).collect();
    while digits.last() == Some(&b'0') {
        digits.pop();
    }
    let n = digits.len() as i32;
    // Plain: integer digits, then zeros or a point; or 0.000ddd (a whole number's `.0` is
    // not counted, so that the choice is that of the shortest text).
    let plain_len = if first_exp >= n - 1 {
        first_exp + 1
    } else if first_exp >= 0 {
        n + 1
    } else {
        n + 1 - first_exp
    };
    let exp_len = n + i32::from(n > 1) + 1 + format_len(first_exp);
    if negative {
        out.push('-');
    }
    let digit = |k: i32| char::from(digits[k as usize]);
    if plain_len <= exp_len {
        if first_exp >= 0 {
            for k in 0..=first_exp.max(n - 1) {
                if k == first_exp + 1 {
                    out.push('.');
                }
                out.push(if k < n { digit(k) } else { '0' });
            }
            if first_exp >= n - 1 {
                out.push_str(".0");
            }
        } else {
            out.push_str("0.");
            out.extend(std::iter::repeat_n('0', (-first_exp - 1) as usize));
            out.extend((0..n).map(digit));
        }
    } else {
        out.push(digit(0));
        if n > 1 {
            out.push('.');
            out.extend((1..n).map(digit));
        }
        let _ = write!(out, "e{first_exp}");
    }
}

/// Characters of an integer written in decimal.
fn format_len(x: i32) -> i32 {
    let mut len = i32::from(x < 0) + 1;
    let mut rest = x.unsigned_abs() / 10;
    while rest > 0 {
        len += 1;
        rest /= 10;
    }
    len
}

/// An event in `summary.json`.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct EventRecord {
    /// When it first happened, s.
    pub t_s: f64,
    /// The wheel (paper number), if the event is a wheel's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel: Option<usize>,
}

impl From<crate::sim::Event> for EventRecord {
    fn from(e: crate::sim::Event) -> Self {
        Self {
            t_s: e.t_s,
            wheel: e.wheel,
        }
    }
}

/// One driven wheel's motor in `summary.json`: what its commands needed, what it delivered, and
/// how long each of its optional limits was exceeded (0 if never, or if the limit is not set).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MotorSummary {
    /// The wheel (paper number).
    pub wheel: usize,
    /// Largest terminal-voltage magnitude √(U_d² + U_q²) the commands needed (before any
    /// limit), V.
    pub peak_voltage_needed_v: f64,
    /// Largest armature-current magnitude √(I_d² + I_q²) the commands needed, A.
    pub peak_current_needed_a: f64,
    /// Largest terminal-voltage magnitude delivered, V.
    pub peak_voltage_v: f64,
    /// Largest armature-current magnitude delivered, A.
    pub peak_current_a: f64,
    /// Time the command exceeded `torque_limit_nm`, s.
    pub torque_limited_s: f64,
    /// Time it exceeded `power_limit_w`, s.
    pub power_limited_s: f64,
    /// Time it exceeded `current_limit_a`, s.
    pub current_limited_s: f64,
    /// Time it exceeded `voltage_limit_v`, s.
    pub voltage_limited_s: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// `complete`; `interrupted` (SIGINT); or `diverged` when it left physics (see
    /// `stop_reason`). A run that could not run has a summary of its own with `failed`.
    pub status: &'static str,
    /// Why a diverged run ended (a rollover, a runaway wheel, ...), with the time.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stop_reason: Option<String>,
    /// Σ∫ p_in dt, Wh (the paper's energy consumption; regeneration counted negative).
    pub energy_wh: f64,
    /// Energy the battery delivered, internal loss included, Wh.
    pub battery_energy_wh: f64,
    /// Electrical energy the drives fed back, ∫ max(0, −Σ p_in) dt, Wh (runs with a
    /// `[braking]` table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regen_energy_wh: Option<f64>,
    /// Energy the friction brakes dissipated, Wh (runs with a `[braking]` table).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub friction_brake_energy_wh: Option<f64>,
    /// Energy the suspension dampers dissipated, Wh (sprung vehicles).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damper_energy_wh: Option<f64>,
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
    /// Whether the motors were ever derated to the battery's limits.
    pub battery_limited: bool,
    /// Time they were derated, s.
    pub battery_limited_s: f64,
    /// Smallest derating factor on the currents of the drives that drew (or fed) power (1 if
    /// never derated).
    pub min_derate_factor: f64,
    /// Each driven wheel's motor.
    pub motors: Vec<MotorSummary>,
    /// Distance travelled along the path (arc length of the COG's projection), m.
    pub path_distance_m: f64,
    /// Largest |lateral error| from the path, m.
    pub max_lateral_error_m: f64,
    /// Largest |roll| relative to the road, rad.
    pub max_roll_rad: f64,
    /// The first wheel lift (a wheel unloaded for at least 0.05 s), if any.
    pub wheel_lift: Option<EventRecord>,
    /// Rollover (roll beyond 45° relative to the road, or one side's wheels off the ground for
    /// 0.5 s), if any; it ends the run.
    pub rollover: Option<EventRecord>,
    /// Wall-clock time of the run, s.
    pub wall_time_s: f64,
    /// Simulated time / wall time.
    pub real_time_factor: f64,
}

impl Summary {
    /// The summary of a simulation that ran for `wall_time_s`.
    pub fn of(sim: &Simulation, name: &str, wall_time_s: f64) -> Self {
        let st = sim.state();
        let s = &st.stats;
        Self {
            scenario: name.to_string(),
            status: if st.diverged.is_some() {
                "diverged"
            } else if st.interrupted {
                "interrupted"
            } else {
                "complete"
            },
            stop_reason: sim.divergence().map(|e| e.to_string()),
            energy_wh: st.energy_in_j / 3600.0,
            battery_energy_wh: st.battery.energy_delivered_j / 3600.0,
            regen_energy_wh: sim.braking().logged().then_some(st.regen_energy_j / 3600.0),
            friction_brake_energy_wh: sim
                .braking()
                .logged()
                .then_some(st.friction_brake_energy_j / 3600.0),
            damper_energy_wh: sim
                .model()
                .is_sprung()
                .then(|| sim.world().damper_energy_j() / 3600.0),
            final_soc: st.battery.soc,
            distance_m: sim.distance_m(),
            duration_s: st.t_s,
            steps: st.steps,
            mean_abs_slip: if s.slip_count > 0 {
                s.slip_abs_sum / s.slip_count as f64
            } else {
                0.0
            },
            max_abs_slip: s.slip_abs_max,
            rms_speed_error_mps: if st.t_s > 0.0 {
                (s.speed_error_sq_integral / st.t_s).sqrt()
            } else {
                0.0
            },
            max_joint_error_m: s.joint_error_max_m,
            max_joint_error_rad: s.joint_error_max_rad,
            battery_limited: s.battery_limited_s > 0.0,
            battery_limited_s: s.battery_limited_s,
            min_derate_factor: s.derate_factor_min,
            motors: sim
                .model()
                .wheels
                .iter()
                .zip(&s.motors)
                .filter(|(w, _)| w.motor.is_some())
                .map(|(w, m)| MotorSummary {
                    wheel: w.number,
                    peak_voltage_needed_v: m.voltage_needed_max_v,
                    peak_current_needed_a: m.current_needed_max_a,
                    peak_voltage_v: m.voltage_max_v,
                    peak_current_a: m.current_max_a,
                    torque_limited_s: m.torque_limited_s,
                    power_limited_s: m.power_limited_s,
                    current_limited_s: m.current_limited_s,
                    voltage_limited_s: m.voltage_limited_s,
                })
                .collect(),
            path_distance_m: sim.path_travelled_m(),
            max_lateral_error_m: s.lateral_error_max_m,
            max_roll_rad: s.roll_max_rad,
            wheel_lift: st.events.wheel_lift.map(EventRecord::from),
            rollover: st.events.rollover.map(EventRecord::from),
            wall_time_s,
            real_time_factor: if wall_time_s > 0.0 {
                st.t_s / wall_time_s
            } else {
                f64::INFINITY
            },
        }
    }
}

/// `path` with `.partial` appended.
fn partial_name(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// Writes pretty JSON to a temporary file and renames it to `path`.
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<(), SimError> {
    let io = |file: &Path| {
        let file = file.to_path_buf();
        move |source| SimError::write(file, source)
    };
    let partial = partial_name(path);
    let text =
        serde_json::to_string_pretty(value).map_err(|e| io(path)(std::io::Error::other(e)))?;
    std::fs::write(&partial, text + "\n").map_err(io(&partial))?;
    std::fs::rename(&partial, path).map_err(io(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn text(v: f64) -> String {
        let (mut out, mut scratch) = (String::new(), String::new());
        write_value(&mut out, &mut scratch, v);
        out
    }

    #[test]
    fn values_are_written_short_at_nine_digits_and_nine_decimals() {
        let cases = [
            (0.0, "0.0"),
            (-0.0, "0.0"),
            (1.0, "1.0"),
            (-3.0, "-3.0"),
            (-2.5, "-2.5"),
            (100.10000000000001, "100.1"),
            (1180.0, "1180.0"),
            (11800.0, "11800.0"),
            (1_000_000.0, "1e6"),
            (123_456_789_012.0, "123456789000.0"),
            (1038.8485187245194, "1038.84852"),
            (0.8999999999999129, "0.9"),
            (-0.0018459791720300653, "-0.001845979"),
            (0.000012345678, "1.2346e-5"),
            (0.00000123, "1.23e-6"),
            (0.0123456789, "0.012345679"),
            (-4.8828150655587105e-37, "0.0"),
            (4e-10, "0.0"),
            (6e-10, "1e-9"),
            (0.0999999999999, "0.1"),
            (9.9999999996, "10.0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ];
        for (v, want) in cases {
            assert_eq!(text(v), want, "{v:e}");
        }
    }

    #[test]
    fn written_values_read_back_within_the_documented_precision() {
        let mut x = 1.234_567_890_123e-12;
        while x < 1e13 {
            for v in [x, -x, x * 0.987_654_321_987, 7.0 * x] {
                let back: f64 = text(v).parse().unwrap_or(f64::NAN);
                let tol = (0.5e-8 * v.abs()).max(0.5e-9) * (1.0 + 1e-12);
                assert!((back - v).abs() <= tol, "{v:e} -> {}", text(v));
                // Shortest: no trailing zero after a point but a whole number's one, no
                // redundant exponent form; and always a float literal.
                let t = text(v);
                let fraction = t.split_once('.').map(|(_, f)| f);
                assert!(
                    t.contains('e') || fraction.is_some_and(|f| f == "0" || !f.ends_with('0')),
                    "{t}"
                );
            }
            x *= 3.7;
        }
    }
}
