//! Subcommands and the error type they share.

use std::fmt;
use std::process::ExitCode;

use eomgen_runtime::Backend;

pub mod check;
pub mod compare;
pub mod eval;
pub mod generate;
pub mod import;
pub mod interrupt;
pub mod linearize;
pub mod simulate;
pub mod sweep;

/// A failed command: bad input (exit 2) or a failure while working (exit 1).
#[derive(Debug)]
pub enum CliError {
    /// Bad input: a file, field or argument was refused before any work started. Exit status 2.
    Input(String),
    /// The work itself failed (a blown-up simulation, a failed check, a failed tool). Exit 1.
    Failed(String),
    /// Stopped by SIGINT or SIGTERM. Exit 130 or 143.
    Interrupted {
        signal: interrupt::Signal,
        message: String,
    },
}

impl CliError {
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Input(_) => ExitCode::from(2),
            CliError::Failed(_) => ExitCode::from(1),
            CliError::Interrupted { signal, .. } => ExitCode::from(signal.exit_status()),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Input(m) | CliError::Failed(m) => f.write_str(m),
            CliError::Interrupted { message, .. } => f.write_str(message),
        }
    }
}

impl From<eomgen::output::OutputPathError> for CliError {
    fn from(e: eomgen::output::OutputPathError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl From<eomgen::output::OutputError> for CliError {
    /// A failure to write once the work is done (exit 1).
    fn from(e: eomgen::output::OutputError) -> Self {
        CliError::Failed(e.to_string())
    }
}

/// The parser of a `--backend` that accepts `names` (clap lists them in the help and in its
/// refusals): [`Backend::SIMULATION_NAMES`] or [`Backend::EVALUATOR_NAMES`].
pub fn backend_parser(
    names: &'static [&'static str],
) -> impl clap::builder::TypedValueParser<Value = Backend> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(names)
        .map(|name| name.parse::<Backend>().expect("a name of Backend::NAMES"))
}

impl From<eomgen_runtime::InputError> for CliError {
    fn from(e: eomgen_runtime::InputError) -> Self {
        CliError::Input(e.to_string())
    }
}
