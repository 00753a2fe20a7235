//! Outputs of `eomgen simulate`: the CSV of the run, the JSON summary, the plot, the progress bar.
//!
//! Every file is written to a temporary file in its target folder and renamed at the end, so a
//! failed or interrupted run never leaves a half-written file under the final name.

mod atomic;
mod csv;
mod plot;
mod progress;
mod summary;
mod xy_plot;
mod manipulator_figures;

pub use atomic::AtomicFile;
pub use csv::{format_number, partial_path, CsvWriter};
pub use plot::{plot_run, ModeBand, Panel, PlotData, Series};
pub use progress::Progress;
pub use summary::write_summary;
pub use xy_plot::{plot_xy, XyPanel, XySeries};
pub use manipulator_figures::ManipulatorRecord;

/// A failed output: names the file and the cause.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {reason}")]
pub struct OutputError {
    pub file: String,
    pub reason: String,
}

impl OutputError {
    pub(crate) fn new(path: &std::path::Path, reason: impl std::fmt::Display) -> OutputError {
        OutputError { file: path.display().to_string(), reason: reason.to_string() }
    }
}
