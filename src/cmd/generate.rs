//! `eomgen generate MODEL`: runs the Python deriver, then the Rust emitter.

use std::path::PathBuf;
use std::process::ExitCode;

use super::CliError;

#[derive(clap::Args)]
pub struct Args {
    /// Model files to derive (default: every file under models/).
    pub models: Vec<PathBuf>,
}

pub fn run(_args: Args) -> Result<ExitCode, CliError> {
    Err(CliError::Failed("generate: the emitter is being built (issue 2)".into()))
}
