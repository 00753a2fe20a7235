//! The results table: one row per sample — its index, its drawn values, its status, its metrics
//! and its wall time — as an Arrow record batch, written as Apache Parquet or CSV, and read back
//! (for `--resume`).
//!
//! Columns, in order: `index` (u64), one f64 column per varied field named by its path, `status`
//! (`ok`, `blow-up`, `error`), `failure_time_s` (f64, a blow-up's time, else null), `message`
//! (the blow-up's cause or the error, else null), the metrics (f64, null unless `ok`),
//! `wall_time_s`. Rows are sorted by index. The Parquet file's schema metadata carries
//! `eomgen.sweep.sha256` (the sweep file's hash) and `eomgen.sweep.samples` (the sweep's size).

use std::collections::HashMap;
use std::fs::File;
use std::io::Write;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

/// Metadata key of the sweep file's SHA-256.
pub const SHA256_KEY: &str = "eomgen.sweep.sha256";
/// Metadata key of the number of samples of the sweep.
pub const SAMPLES_KEY: &str = "eomgen.sweep.samples";

/// The wall-time column: the one column that differs between two runs of one sweep.
pub const WALL_TIME: &str = "wall_time_s";

/// How a sample's run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Ran to the end.
    Ok,
    /// Stopped by the integrator (non-finite state, singular `J`, …) at `time`.
    BlowUp { time: f64, cause: String },
    /// Could not be run (set-up refused).
    Error(String),
}

impl Status {
    pub fn name(&self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::BlowUp { .. } => "blow-up",
            Status::Error(_) => "error",
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub index: u64,
    /// The drawn values, in the sweep's field order.
    pub values: Vec<f64>,
    pub status: Status,
    /// The metrics in layout order; `None` unless the run completed.
    pub metrics: Vec<Option<f64>>,
    pub wall_time: f64,
}

/// A table that cannot be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("{0}")]
    Arrow(#[from] arrow_schema::ArrowError),
    #[error("{0}")]
    Parquet(#[from] parquet::errors::ParquetError),
    /// The table read back is not one this sweep writes.
    #[error("{0}")]
    Mismatch(String),
}

/// The column names of a sweep's table (fields and metrics), and its identity.
#[derive(Clone, Debug, PartialEq)]
pub struct TableLayout {
    pub fields: Vec<String>,
    pub metrics: Vec<String>,
    pub sweep_sha256: String,
    pub samples: u64,
}

impl TableLayout {
    pub fn schema(&self) -> Schema {
        let f64_column = |name: &str, nullable: bool| Field::new(name, DataType::Float64, nullable);
        let mut columns = vec![Field::new("index", DataType::UInt64, false)];
        columns.extend(self.fields.iter().map(|f| f64_column(f, false)));
        columns.push(Field::new("status", DataType::Utf8, false));
        columns.push(f64_column("failure_time_s", true));
        columns.push(Field::new("message", DataType::Utf8, true));
        columns.extend(self.metrics.iter().map(|m| f64_column(m, true)));
        columns.push(f64_column(WALL_TIME, false));
        let metadata = HashMap::from([
            (SHA256_KEY.to_string(), self.sweep_sha256.clone()),
            (SAMPLES_KEY.to_string(), self.samples.to_string()),
        ]);
        Schema::new_with_metadata(columns, metadata)
    }

    /// The rows as one record batch (in the order given).
    pub fn batch(&self, rows: &[Row]) -> Result<RecordBatch, TableError> {
        let f64s = |get: &dyn Fn(&Row) -> Option<f64>| -> ArrayRef {
            Arc::new(rows.iter().map(get).collect::<Float64Array>())
        };
        let mut columns: Vec<ArrayRef> = vec![Arc::new(
            rows.iter().map(|r| r.index).collect::<UInt64Array>(),
        )];
        for k in 0..self.fields.len() {
            columns.push(f64s(&|r| Some(r.values[k])));
        }
        columns.push(Arc::new(
            rows.iter()
                .map(|r| Some(r.status.name()))
                .collect::<StringArray>(),
        ));
        columns.push(f64s(&|r| match &r.status {
            Status::BlowUp { time, .. } => Some(*time),
            _ => None,
        }));
        columns.push(Arc::new(
            rows.iter()
                .map(|r| match &r.status {
                    Status::Ok => None,
                    Status::BlowUp { cause, .. } => Some(cause.as_str()),
                    Status::Error(e) => Some(e.as_str()),
                })
                .collect::<StringArray>(),
        ));
        for k in 0..self.metrics.len() {
            columns.push(f64s(&|r| r.metrics[k]));
        }
        columns.push(f64s(&|r| Some(r.wall_time)));
        Ok(RecordBatch::try_new(Arc::new(self.schema()), columns)?)
    }

    /// Writes the rows as Parquet to `out`.
    pub fn write_parquet(&self, rows: &[Row], out: impl Write + Send) -> Result<(), TableError> {
        let batch = self.batch(rows)?;
        let mut writer = ArrowWriter::try_new(out, batch.schema(), None)?;
        writer.write(&batch)?;
        writer.close()?;
        Ok(())
    }

    /// Writes the rows as CSV to `out`: a header line, the columns of the Parquet table, numbers
    /// in Rust's shortest round-trip form, empty cells for nulls, text quoted when it must be.
    pub fn write_csv(&self, rows: &[Row], mut out: impl Write) -> Result<(), TableError> {
        let schema = self.schema();
        let header: Vec<String> = schema.fields().iter().map(|f| quoted(f.name())).collect();
        writeln!(out, "{}", header.join(","))?;
        let number = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:?}"));
        for r in rows {
            let mut cells = vec![r.index.to_string()];
            cells.extend(r.values.iter().map(|&v| number(Some(v))));
            cells.push(r.status.name().into());
            let (time, message) = match &r.status {
                Status::Ok => (None, String::new()),
                Status::BlowUp { time, cause } => (Some(*time), quoted(cause)),
                Status::Error(e) => (None, quoted(e)),
            };
            cells.push(number(time));
            cells.push(message);
            cells.extend(r.metrics.iter().map(|&m| number(m)));
            cells.push(number(Some(r.wall_time)));
            writeln!(out, "{}", cells.join(","))?;
        }
        out.flush()?;
        Ok(())
    }

    /// Reads a Parquet table written for this layout; refuses one of another sweep file or with
    /// other columns.
    pub fn read_parquet(&self, path: &Path) -> Result<Vec<Row>, TableError> {
        let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path)?)?;
        let schema = builder.schema().clone();
        let written_by = schema.metadata().get(SHA256_KEY);
        if written_by != Some(&self.sweep_sha256) {
            return Err(TableError::Mismatch(format!(
                "was not written by this sweep file (its {SHA256_KEY} is {}, this file's {}): --resume continues a table of the same sweep file only",
                written_by.map_or("missing", String::as_str),
                self.sweep_sha256
            )));
        }
        let expected = self.schema();
        if schema.fields() != expected.fields() {
            return Err(TableError::Mismatch(
                "has other columns than this sweep writes".into(),
            ));
        }
        let mut rows = Vec::new();
        for batch in builder.build()? {
            rows.extend(self.rows_of(&batch?)?);
        }
        Ok(rows)
    }

    /// The rows of a batch with this layout's schema.
    fn rows_of(&self, batch: &RecordBatch) -> Result<Vec<Row>, TableError> {
        let f64_column = |j: usize| -> Result<&Float64Array, TableError> {
            batch
                .column(j)
                .as_any()
                .downcast_ref::<Float64Array>()
                .ok_or_else(|| TableError::Mismatch(format!("column {j} is not f64")))
        };
        let text = |j: usize| -> Result<&StringArray, TableError> {
            batch
                .column(j)
                .as_any()
                .downcast_ref::<StringArray>()
                .ok_or_else(|| TableError::Mismatch(format!("column {j} is not text")))
        };
        let index = batch
            .column(0)
            .as_any()
            .downcast_ref::<UInt64Array>()
            .ok_or_else(|| TableError::Mismatch("column index is not u64".into()))?;
        let nf = self.fields.len();
        let (status, failure, message) = (text(1 + nf)?, f64_column(2 + nf)?, text(3 + nf)?);
        let first_metric = 4 + nf;
        let wall = f64_column(first_metric + self.metrics.len())?;
        let mut rows = Vec::with_capacity(batch.num_rows());
        for r in 0..batch.num_rows() {
            let values = (0..nf)
                .map(|k| Ok(f64_column(1 + k)?.value(r)))
                .collect::<Result<Vec<f64>, TableError>>()?;
            let metrics = (0..self.metrics.len())
                .map(|k| {
                    let c = f64_column(first_metric + k)?;
                    Ok((!c.is_null(r)).then(|| c.value(r)))
                })
                .collect::<Result<Vec<Option<f64>>, TableError>>()?;
            let said = || message.is_valid(r).then(|| message.value(r).to_string());
            let status = match status.value(r) {
                "ok" => Status::Ok,
                "blow-up" => Status::BlowUp {
                    time: failure.value(r),
                    cause: said().unwrap_or_default(),
                },
                "error" => Status::Error(said().unwrap_or_default()),
                other => {
                    return Err(TableError::Mismatch(format!(
                        "row {r}: unknown status {other:?}"
                    )));
                }
            };
            rows.push(Row {
                index: index.value(r),
                values,
                status,
                metrics,
                wall_time: wall.value(r),
            });
        }
        Ok(rows)
    }
}

/// A CSV cell: as is, or in double quotes (inner quotes doubled) when it holds a comma, a quote
/// or a line break (RFC 4180).
fn quoted(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}
