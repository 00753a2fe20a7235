//! Outputs of `eomgen simulate`: the CSV of the run, the JSON summary, the plot, the progress bar.
//!
//! Every file is written to a temporary file in its target folder and renamed at the end, so a
//! failed or interrupted run never leaves a half-written file under the final name.

mod atomic;
mod csv;
mod manipulator_figures;
mod plot;
mod progress;
mod summary;
mod sweep_plot;
mod xy_plot;

pub use atomic::AtomicFile;
pub use csv::{CsvWriter, format_number, partial_path};
pub use manipulator_figures::ManipulatorRecord;
pub use plot::{ModeBand, Panel, PlotData, Series, plot_run};
pub use progress::{Progress, SampleProgress};
pub use summary::write_summary;
pub use sweep_plot::plot_sweep;
pub use xy_plot::{XyPanel, XySeries, plot_xy};

/// A failed output: names the file and the cause.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {reason}")]
pub struct OutputError {
    pub file: String,
    pub reason: String,
}

impl OutputError {
    pub(crate) fn new(path: &std::path::Path, reason: impl std::fmt::Display) -> OutputError {
        OutputError {
            file: path.display().to_string(),
            reason: reason.to_string(),
        }
    }
}
