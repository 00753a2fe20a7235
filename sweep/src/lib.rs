//! Sweeps of eomgen scenarios: many runs of one scenario with varied fields (Monte Carlo draws,
//! grid axes), a row of metrics per run, the table written as Apache Parquet and CSV.
//!
//! The crate knows scenarios (`eomgen-runtime`) but not how a scenario is run on a backend: that
//! is the root crate's [`Simulator`] implementation. Data flows one way: the sweep file
//! ([`spec`]) gives the samples ([`sample`]), each sample a scenario built with overrides, each run
//! streams its rows into a [`metrics::MetricSink`], and the rows of the table ([`table`]) are
//! collected by [`execute`] on a rayon pool.

pub mod distribution;
pub mod execute;
pub mod metrics;
pub mod sample;
pub mod spec;
pub mod table;

use std::fmt;

/// The Arrow and Parquet crates of the table, for readers of it (tests, tools).
pub use arrow_array;
pub use arrow_schema;
pub use parquet;

pub use execute::{
    Description, Prepared, RowSink, RunError, SetupError, Simulator, prepare,
    prepare_from_first_sample, run_samples,
};
pub use metrics::MetricLayout;
pub use spec::Sweep;
pub use table::{Row, Status};

/// A bad sweep file or sample: names the file, the field, the value and the reason (exit 2).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct SweepError {
    pub file: String,
    pub field: String,
    pub value: String,
    pub reason: String,
}

impl SweepError {
    pub fn new(file: &str, field: &str, value: &str, reason: impl Into<String>) -> SweepError {
        SweepError {
            file: file.into(),
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}: {} = {}: {}",
            self.file, self.field, self.value, self.reason
        )
    }
}
