//! Outputs of the commands: the output plan (checks, staging, the final renames), the CSV of a
//! run, the JSON summary, the plots, the progress bar.
//!
//! Every file is written to a temporary file in its target folder and renamed at the end
//! ([`OutputPlan`]), so a failed or interrupted run never leaves a half-written file under the
//! final name.

mod csv;
mod manipulator_figures;
mod plan;
mod plot;
mod progress;
mod summary;
mod sweep_plot;
mod xy_plot;

pub use csv::{CsvWriter, format_number, partial_path};
pub use manipulator_figures::ManipulatorRecord;
pub use plan::{Format, OutputPathError, OutputPlan, Slot, StagedFile, Staging, write_one};
pub use plot::{ModeBand, Panel, PlotData, Series, plot_run, plot_run_into};
pub use progress::{Progress, SampleProgress};
pub use summary::{write_summary, write_summary_into};
pub use sweep_plot::{plot_sweep, plot_sweep_into};
pub use xy_plot::{XyPanel, XySeries, plot_xy, plot_xy_into};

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
