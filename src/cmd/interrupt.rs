//! SIGINT and SIGTERM during a long command (`simulate`, `compare`, `sweep`): the first one sets a
//! flag that the run checks at its next step (an output row; between the runs of `compare`), so
//! the command stops cleanly, removes its temporary files (or writes what its documentation says)
//! and exits with 130 (SIGINT) or 143 (SIGTERM), the shell's `128 + signal`. A second signal
//! ends the process at once with the same status.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use signal_hook::consts::{SIGINT, SIGTERM};

use super::CliError;

/// The signals a command stops on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signal {
    Interrupt,
    Terminate,
}

impl Signal {
    pub fn name(self) -> &'static str {
        match self {
            Signal::Interrupt => "SIGINT",
            Signal::Terminate => "SIGTERM",
        }
    }

    fn number(self) -> i32 {
        match self {
            Signal::Interrupt => SIGINT,
            Signal::Terminate => SIGTERM,
        }
    }

    /// `128 + signal`: 130 for SIGINT, 143 for SIGTERM.
    pub fn exit_status(self) -> u8 {
        (128 + self.number()) as u8
    }
}

/// The stop request of a command: set by the first SIGINT or SIGTERM.
pub struct Interrupt {
    stop: Arc<AtomicBool>,
    received: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers (once per command, before its temporary files are created).
    pub fn install() -> Result<Interrupt, CliError> {
        let stop = Arc::new(AtomicBool::new(false));
        let received = Arc::new(AtomicUsize::new(0));
        for signal in [Signal::Interrupt, Signal::Terminate] {
            let n = signal.number();
            // the shutdown first: it fires only when the flag is already set (a second signal)
            signal_hook::flag::register_conditional_shutdown(
                n,
                i32::from(signal.exit_status()),
                stop.clone(),
            )
            .and_then(|_| signal_hook::flag::register_usize(n, received.clone(), n as usize))
            .and_then(|_| signal_hook::flag::register(n, stop.clone()))
            .map_err(|e| {
                CliError::Failed(format!("cannot install the {} handler: {e}", signal.name()))
            })?;
        }
        Ok(Interrupt { stop, received })
    }

    /// The flag the first signal sets (the sweep's workers poll it).
    pub fn flag(&self) -> &AtomicBool {
        &self.stop
    }

    /// The signal received, if any.
    pub fn received(&self) -> Option<Signal> {
        if !self.stop.load(Ordering::SeqCst) {
            return None;
        }
        match self.received.load(Ordering::SeqCst) as i32 {
            SIGTERM => Some(Signal::Terminate),
            _ => Some(Signal::Interrupt),
        }
    }

    /// An error if a signal was received: `what` says what was left (e.g. "nothing written").
    pub fn check(&self, what: &str) -> Result<(), CliError> {
        match self.received() {
            Some(signal) => Err(CliError::Interrupted {
                signal,
                message: format!("interrupted by {}: {what}", signal.name()),
            }),
            None => Ok(()),
        }
    }
}
