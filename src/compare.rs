//! `evsim compare`: runs side by side (run folders, or the rows of a sweep's table), as a table
//! and a figure of energy, energy per km, distance, slip and SOC. The per-km columns make runs
//! of different distance comparable (a run that fell behind its cycle on ice used less energy
//! in total but not per km).

use std::path::{Path, PathBuf};

use crate::AppError;
use crate::plots::{BarChart, draw_bar_charts};
use crate::sweep::{read_tables, tables_in, write_tables};

/// One compared run.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Short name for the figure: the run folder's name, or the sweep run's id.
    pub short: String,
    /// What the run was: the summary's run name, or the sweep run's varied values.
    pub name: String,
    /// `complete`, `failed`, ...
    pub status: String,
    /// Σ∫ p_in dt, Wh.
    pub energy_wh: Option<f64>,
    /// Energy the battery delivered, Wh.
    pub battery_energy_wh: Option<f64>,
    /// Distance of the COG, m.
    pub distance_m: Option<f64>,
    /// Mean |λ| over steps and loaded wheels (the slip index).
    pub mean_abs_slip: Option<f64>,
    /// Final state of charge.
    pub final_soc: Option<f64>,
}

impl Entry {
    /// `energy_wh` per km.
    pub fn wh_per_km(&self) -> Option<f64> {
        per_km(self.energy_wh, self.distance_m)
    }

    /// `battery_energy_wh` per km: the battery's state of charge spent per km, as energy.
    pub fn battery_wh_per_km(&self) -> Option<f64> {
        per_km(self.battery_energy_wh, self.distance_m)
    }
}

fn per_km(wh: Option<f64>, distance_m: Option<f64>) -> Option<f64> {
    crate::sweep::per_km(wh?, distance_m?)
}

/// The runs `input` names: a run folder (its `summary.json`), a sweep folder (its `sweep.csv`,
/// or its shards' tables) or a sweep table (CSV).
pub fn entries(input: &Path) -> Result<Vec<Entry>, AppError> {
    let summary = input.join("summary.json");
    if summary.is_file() {
        return Ok(vec![from_summary(input, &summary)?]);
    }
    if !tables_in(input)?.iter().any(|t| t.is_file()) {
        return Err(AppError::Usage(format!(
            "{}: neither a run folder (summary.json), a sweep folder (sweep.csv) nor a sweep table",
            input.display()
        )));
    }
    let (header, rows) = read_tables(&[input.to_path_buf()])?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let Some(status) = col("status") else {
        return Err(AppError::Format {
            path: input.to_path_buf(),
            message: "not a sweep table (no status column)".into(),
        });
    };
    Ok(rows
        .iter()
        .map(|row| {
            let num = |name: &str| col(name).and_then(|j| row.get(j)?.parse::<f64>().ok());
            // The varied values are the columns between the run id and the status.
            let varied: Vec<String> = (2..status)
                .map(|j| format!("{}={}", header[j], row[j]))
                .collect();
            let short = row[1].clone();
            Entry {
                name: if varied.is_empty() {
                    short.clone()
                } else {
                    format!("{short} {}", varied.join(" "))
                },
                short,
                status: row[status].clone(),
                energy_wh: num("energy_wh"),
                battery_energy_wh: num("battery_energy_wh"),
                distance_m: num("distance_m"),
                mean_abs_slip: num("mean_abs_slip"),
                final_soc: num("final_soc"),
            }
        })
        .collect())
}

fn from_summary(dir: &Path, file: &Path) -> Result<Entry, AppError> {
    let text = std::fs::read_to_string(file).map_err(AppError::io(file))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| AppError::Format {
        path: file.to_path_buf(),
        message: e.to_string(),
    })?;
    let short = dir.file_name().map_or(dir.display().to_string(), |n| {
        n.to_string_lossy().into_owned()
    });
    Ok(Entry {
        name: v["scenario"].as_str().unwrap_or(&short).to_string(),
        short,
        status: v["status"].as_str().unwrap_or("unknown").to_string(),
        energy_wh: v["energy_wh"].as_f64(),
        battery_energy_wh: v["battery_energy_wh"].as_f64(),
        distance_m: v["distance_m"].as_f64(),
        mean_abs_slip: v["mean_abs_slip"].as_f64(),
        final_soc: v["final_soc"].as_f64(),
    })
}

/// The columns of the comparison table.
const COLUMNS: [&str; 10] = [
    "run",
    "name",
    "status",
    "energy_wh",
    "wh_per_km",
    "distance_m",
    "mean_abs_slip",
    "final_soc",
    "battery_energy_wh",
    "battery_wh_per_km",
];

/// The table's rows, one per entry, in [`COLUMNS`]' order.
fn rows(entries: &[Entry]) -> Vec<Vec<String>> {
    let f = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    entries
        .iter()
        .map(|e| {
            vec![
                e.short.clone(),
                e.name.clone(),
                e.status.clone(),
                f(e.energy_wh),
                f(e.wh_per_km()),
                f(e.distance_m),
                f(e.mean_abs_slip),
                f(e.final_soc),
                f(e.battery_energy_wh),
                f(e.battery_wh_per_km()),
            ]
        })
        .collect()
}

/// Writes `out/compare.csv` (and `.parquet`) and the figure `out/compare.png`/`.svg`; returns
/// the figure's PNG path.
pub fn write(entries: &[Entry], out: &Path) -> Result<PathBuf, AppError> {
    std::fs::create_dir_all(out).map_err(AppError::io(out))?;
    let header: Vec<String> = COLUMNS.map(String::from).to_vec();
    write_tables(
        &out.join("compare.csv"),
        &header,
        &rows(entries),
        &["run", "name", "status"],
    )?;
    let labels: Vec<String> = entries.iter().map(|e| e.short.clone()).collect();
    let chart = |title: &str, y_label: &str, value: &dyn Fn(&Entry) -> Option<f64>| BarChart {
        title: title.to_string(),
        y_label: y_label.to_string(),
        labels: labels.clone(),
        values: entries
            .iter()
            .map(|e| value(e).unwrap_or(f64::NAN))
            .collect(),
    };
    let charts = vec![
        chart("energy", "energy [Wh]", &|e| e.energy_wh),
        chart("energy per km", "energy per distance [Wh/km]", &|e| {
            e.wh_per_km()
        }),
        chart("distance", "distance [km]", &|e| {
            e.distance_m.map(|d| d / 1000.0)
        }),
        chart("slip index", "mean |slip ratio| [-]", &|e| e.mean_abs_slip),
        chart("final SOC", "state of charge [-]", &|e| e.final_soc),
        chart(
            "battery energy per km",
            "battery energy per distance [Wh/km]",
            &|e| e.battery_wh_per_km(),
        ),
    ];
    draw_bar_charts(&out.join("compare"), "evsim compare", 3, charts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_km_values_divide_by_the_distance_and_need_one() {
        let e = Entry {
            short: "a".into(),
            name: "a".into(),
            status: "complete".into(),
            energy_wh: Some(50.0),
            battery_energy_wh: Some(60.0),
            distance_m: Some(500.0),
            mean_abs_slip: None,
            final_soc: None,
        };
        assert_eq!(e.wh_per_km(), Some(100.0));
        assert_eq!(e.battery_wh_per_km(), Some(120.0));
        let still = Entry {
            distance_m: Some(0.0),
            ..e.clone()
        };
        assert_eq!(still.wh_per_km(), None);
        let row = &rows(&[e])[0];
        assert_eq!(row[4], "100");
        assert_eq!(row[6], "");
    }
}
