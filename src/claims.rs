//! `evsim sweep claims DIR`: the paper's claims decided at every point of a sweep, by the same
//! functions and criteria as `evsim reproduce`. A point is a set of the sweep's varied values
//! other than the method (`controller.method`, Test 1) or the strategy (`controller.strategy`,
//! Test 2), at which the sweep ran every method or strategy; its claims need all of them.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::AppError;
use crate::reproduce::{
    Claim, METHODS, PaperValues, RunMetrics, STRATEGIES, SummaryNumbers, metrics, test_claims,
};
use crate::series::{Series, file_in};
use crate::sweep::{read_tables, write_tables};

/// The claims at one point of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Its values of the grouping keys, in [`ClaimsReport::keys`] order.
    pub values: Vec<String>,
    /// Its runs' ids, in the order of the methods or strategies.
    pub runs: Vec<String>,
    /// The claims, or why they cannot be decided here (a run missing or not complete).
    pub claims: Result<Vec<Claim>, String>,
}

/// What `evsim sweep claims` found.
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimsReport {
    /// `test1` or `test2`.
    pub test: &'static str,
    /// The sweep's varied keys but the method or strategy: what makes a point.
    pub keys: Vec<String>,
    /// The index in `keys` of the key the shares are also given by (`--by`).
    pub by: Option<usize>,
    /// Every point, in the order of their first run.
    pub points: Vec<Point>,
    /// The table written (CSV; `.parquet` beside it).
    pub table: PathBuf,
}

impl ClaimsReport {
    /// The claims' texts, in the report's order (none if no point could be decided).
    pub fn claim_texts(&self) -> Vec<String> {
        self.points
            .iter()
            .find_map(|p| p.claims.as_ref().ok())
            .map(|c| c.iter().map(|c| c.claim.clone()).collect())
            .unwrap_or_default()
    }

    /// The values of the `by` key, numerically sorted when they are numbers.
    pub fn by_values(&self) -> Vec<&str> {
        let Some(k) = self.by else {
            return Vec::new();
        };
        let mut values: Vec<&str> = self.points.iter().map(|p| p.values[k].as_str()).collect();
        let numbers: Option<Vec<f64>> = values.iter().map(|v| v.parse().ok()).collect();
        if numbers.is_some() {
            values.sort_by(|a, b| {
                let (x, y): (f64, f64) = (a.parse().unwrap_or(0.0), b.parse().unwrap_or(0.0));
                x.total_cmp(&y)
            });
        } else {
            values.sort_unstable();
        }
        values.dedup();
        values
    }

    /// For each claim, (points where it holds, points decided), over the points whose value
    /// of `key` is `value` (all points without a filter).
    pub fn shares(&self, filter: Option<(usize, &str)>) -> Vec<(usize, usize)> {
        let mut shares = vec![(0, 0); self.claim_texts().len()];
        for p in &self.points {
            if filter.is_some_and(|(k, v)| p.values[k] != v) {
                continue;
            }
            if let Ok(claims) = &p.claims {
                for (share, c) in shares.iter_mut().zip(claims) {
                    share.0 += usize::from(c.reproduced);
                    share.1 += 1;
                }
            }
        }
        shares
    }
}

/// Decides the claims at every point of the sweep in `dir` (its `sweep.csv`, or its shards'
/// tables) against `paper`, and writes `dir/claims.csv` and `.parquet`: one row per point with
/// its values, its runs, 1 or 0 per claim (empty where it cannot be decided) and why not.
/// `by` names a varied key to give the shares by; it is checked before any run is read.
pub fn decide(dir: &Path, paper: &PaperValues, by: Option<&str>) -> Result<ClaimsReport, AppError> {
    let format = |message: String| AppError::Format {
        path: dir.to_path_buf(),
        message,
    };
    if !dir.is_dir() {
        return Err(format(
            "not a folder: give the sweep's folder (its table and its runs/)".into(),
        ));
    }
    let (header, rows) = read_tables(&[dir.to_path_buf()])?;
    let status = header
        .iter()
        .position(|h| h == "status")
        .ok_or_else(|| format("the sweep table has no `status` column".into()))?;
    let varied = &header[2..status];
    let (key_column, test, runs): (usize, &'static str, &[(&str, &str)]) = match (
        varied.iter().position(|h| h == "controller.method"),
        varied.iter().position(|h| h == "controller.strategy"),
    ) {
        (Some(k), None) => (k, "test1", &METHODS),
        (None, Some(k)) => (k, "test2", &STRATEGIES),
        _ => {
            return Err(format(
                "the paper's claims compare Test 1's methods or Test 2's strategies at the same point: the sweep must vary exactly one of controller.method and controller.strategy".into(),
            ));
        }
    };
    let keys: Vec<String> = varied
        .iter()
        .enumerate()
        .filter(|(k, _)| *k != key_column)
        .map(|(_, h)| h.clone())
        .collect();
    let by = match by {
        None => None,
        Some(key) if key == varied[key_column] => {
            return Err(AppError::Usage(format!(
                "--by {key}: that is what the claims compare at each point; give one of: {}",
                keys.join(", ")
            )));
        }
        Some(key) => Some(keys.iter().position(|k| k == key).ok_or_else(|| {
            AppError::Usage(format!(
                "--by {key}: not a varied key of the sweep; give one of: {}",
                keys.join(", ")
            ))
        })?),
    };
    // Points in the order of their first run (the table is sorted by run id).
    let mut groups: Vec<(Vec<String>, Vec<&Vec<String>>)> = Vec::new();
    for row in &rows {
        let values: Vec<String> = (0..varied.len())
            .filter(|k| *k != key_column)
            .map(|k| row[2 + k].clone())
            .collect();
        match groups.iter_mut().find(|(v, _)| *v == values) {
            Some((_, members)) => members.push(row),
            None => groups.push((values, vec![row])),
        }
    }
    let points = groups
        .par_iter()
        .map(|(values, members)| {
            let point = |runs, claims| Point {
                values: values.clone(),
                runs,
                claims,
            };
            let mut ids = Vec::new();
            let mut found = Vec::new();
            for &(key, label) in runs {
                let of_key: Vec<&&Vec<String>> = members
                    .iter()
                    .filter(|r| r[2 + key_column] == key)
                    .collect();
                match of_key.as_slice() {
                    [one] if one[status] == "complete" => {
                        ids.push(one[1].clone());
                        found.push((key, label, one[1].clone()));
                    }
                    [one] => {
                        ids.push(one[1].clone());
                        let why = format!("run {} ({key}) is {}", one[1], one[status]);
                        return point(ids, Err(why));
                    }
                    [] => return point(ids, Err(format!("no run of {key}"))),
                    _ => return point(ids, Err(format!("{key} runs more than once"))),
                }
            }
            // A run's files that cannot be read (or disagree) leave its point undecided.
            let claims = claims_at(dir, test, &found, paper).map_err(|e| e.to_string());
            point(ids, claims)
        })
        .collect::<Vec<Point>>();
    let mut decided = points.iter().filter_map(|p| p.claims.as_ref().ok());
    if let Some(first) = decided.next() {
        let texts = |c: &Vec<Claim>| c.iter().map(|c| c.claim.clone()).collect::<Vec<_>>();
        if decided.any(|c| texts(c) != texts(first)) {
            return Err(AppError::Internal(
                "the points' claims differ in their texts".into(),
            ));
        }
    }
    let report = ClaimsReport {
        test,
        keys,
        by,
        points,
        table: dir.join("claims.csv"),
    };
    write_table(&report)?;
    Ok(report)
}

/// The claims of `test` from the runs `found` ((key, label, run id)) of one point.
fn claims_at(
    dir: &Path,
    test: &str,
    found: &[(&str, &str, String)],
    paper: &PaperValues,
) -> Result<Vec<Claim>, AppError> {
    let (window, energies) = if test == "test1" {
        (Some(paper.test1.window_s), &paper.test1.energy_wh)
    } else {
        (None, &paper.test2.energy_wh)
    };
    let mut runs: Vec<RunMetrics> = Vec::with_capacity(found.len());
    let mut data: BTreeMap<String, Series> = BTreeMap::new();
    for (key, label, id) in found {
        let folder = dir.join("runs").join(id);
        let path = folder.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(AppError::io(&path))?;
        let bad = |message: String| AppError::Format {
            path: path.clone(),
            message,
        };
        let summary: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        if summary["status"] != "complete" {
            return Err(bad(format!(
                "the run is {}, not complete",
                summary["status"]
            )));
        }
        let summary: SummaryNumbers =
            serde_json::from_value(summary).map_err(|e| bad(e.to_string()))?;
        let series = Series::read(&file_in(&folder)?)?;
        runs.push(metrics(
            key,
            label,
            &summary,
            &series,
            window,
            energies.get(*key).copied(),
        )?);
        data.insert(key.to_string(), series);
    }
    test_claims(test, &runs, &data, paper)
}

/// `claims.csv` and `.parquet`.
fn write_table(report: &ClaimsReport) -> Result<(), AppError> {
    let texts = report.claim_texts();
    let header: Vec<String> = report
        .keys
        .iter()
        .cloned()
        .chain(["runs".to_string()])
        .chain(texts.iter().cloned())
        .chain(["not decided because".to_string()])
        .collect();
    let rows: Vec<Vec<String>> = report
        .points
        .iter()
        .map(|p| {
            let mut row = p.values.clone();
            row.push(p.runs.join(" "));
            match &p.claims {
                Ok(claims) => {
                    row.extend(claims.iter().map(|c| u8::from(c.reproduced).to_string()));
                    row.push(String::new());
                }
                Err(why) => {
                    row.extend(texts.iter().map(|_| String::new()));
                    row.push(why.clone());
                }
            }
            row
        })
        .collect();
    write_tables(
        &report.table,
        &header,
        &rows,
        &["runs", "not decided because"],
    )
    .map(drop)
}
