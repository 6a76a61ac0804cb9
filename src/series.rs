//! A run's time series (`timeseries.csv.gz`, `.csv` or `.parquet`) read back into columns,
//! for metrics and figures.

use std::io::Read;
use std::path::{Path, PathBuf};

use evsim_sim::output::SeriesFormat;

use crate::AppError;

/// The time-series file of the run in `dir`, whatever its format.
pub fn file_in(dir: &Path) -> Result<PathBuf, AppError> {
    SeriesFormat::ALL
        .iter()
        .map(|f| dir.join(f.file_name()))
        .find(|p| p.is_file())
        .ok_or_else(|| AppError::Format {
            path: dir.to_path_buf(),
            message: format!(
                "no time series in the run folder (none of {})",
                SeriesFormat::ALL.map(SeriesFormat::file_name).join(", ")
            ),
        })
}

/// The CSV text of a time-series file: `.csv.gz` decompressed, any other name as it is.
pub fn text_of(path: &Path) -> Result<String, AppError> {
    let mut file = std::fs::File::open(path).map_err(AppError::io(path))?;
    let mut text = String::new();
    let read = if SeriesFormat::of_path(path) == Some(SeriesFormat::CsvGz) {
        // Every member: a file recompressed by bgzip or pigz, or concatenated, has several.
        flate2::read::MultiGzDecoder::new(file).read_to_string(&mut text)
    } else {
        file.read_to_string(&mut text)
    };
    read.map_err(AppError::io(path))?;
    Ok(text)
}

/// Columns of a time series, by header name, and the file they were read from.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    path: PathBuf,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Series {
    /// Reads a time series: Parquet (`.parquet`), gzip-compressed CSV (`.csv.gz`) or CSV with
    /// one header row and numeric fields (any other name).
    pub fn read(path: &Path) -> Result<Self, AppError> {
        if SeriesFormat::of_path(path) == Some(SeriesFormat::Parquet) {
            let file = std::fs::File::open(path).map_err(AppError::io(path))?;
            return Self::read_parquet(file, path);
        }
        let format = |message: String| AppError::Format {
            path: path.to_path_buf(),
            message,
        };
        let text = text_of(path)?;
        let mut reader = csv::Reader::from_reader(text.as_bytes());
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
        Ok(Self {
            path: path.to_path_buf(),
            names,
            columns,
        })
    }

    /// Reads a Parquet file whose columns are all Float64.
    fn read_parquet(file: std::fs::File, path: &Path) -> Result<Self, AppError> {
        use arrow_array::{Array, Float64Array};
        use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
        let format = |message: String| AppError::Format {
            path: path.to_path_buf(),
            message,
        };
        let builder =
            ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| format(e.to_string()))?;
        let names: Vec<String> = builder
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        let mut columns = vec![Vec::new(); names.len()];
        for batch in builder.build().map_err(|e| format(e.to_string()))? {
            let batch = batch.map_err(|e| format(e.to_string()))?;
            for ((col, array), name) in columns.iter_mut().zip(batch.columns()).zip(&names) {
                let values = array
                    .as_any()
                    .downcast_ref::<Float64Array>()
                    .filter(|a| a.null_count() == 0)
                    .ok_or_else(|| {
                        format(format!(
                            "column `{name}` must be Float64 without nulls; it is {} with {} nulls",
                            array.data_type(),
                            array.null_count()
                        ))
                    })?;
                col.extend_from_slice(values.values());
            }
        }
        Ok(Self {
            path: path.to_path_buf(),
            names,
            columns,
        })
    }

    /// The file it was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The column `name`, or an error naming the file.
    pub fn col(&self, name: &str) -> Result<&[f64], AppError> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
            .ok_or_else(|| AppError::Format {
                path: self.path.clone(),
                message: format!("no column `{name}`"),
            })
    }
}
