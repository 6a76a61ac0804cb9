//! A `timeseries.csv` read back into columns, for metrics and figures.

use std::path::Path;

use crate::AppError;

/// Columns of a time series, by header name.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Series {
    /// Reads a CSV file with one header row and numeric fields.
    pub fn read(path: &Path) -> Result<Self, AppError> {
        let format = |message: String| AppError::Format {
            path: path.to_path_buf(),
            message,
        };
        let mut reader = csv::Reader::from_path(path).map_err(|e| format(e.to_string()))?;
        let names: Vec<String> = reader
            .headers()
            .map_err(|e| format(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let mut columns = vec![Vec::new(); names.len()];
        for (row, record) in reader.records().enumerate() {
            let record = record.map_err(|e| format(e.to_string()))?;
            for (col, field) in columns.iter_mut().zip(record.iter()) {
                col.push(
                    field.parse().map_err(|_| {
                        format(format!("row {}: `{field}` is not a number", row + 2))
                    })?,
                );
            }
        }
        Ok(Self { names, columns })
    }

    /// The column `name`, or an error naming the file.
    pub fn col(&self, name: &str, path: &Path) -> Result<&[f64], AppError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
            .ok_or_else(|| AppError::Format {
                path: path.to_path_buf(),
                message: format!("no column `{name}`"),
            })
    }
}
