//! A progress bar on standard error, only on a terminal and only for runs longer than about 1 s.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Progress of simulated time `0 → duration`. Hidden until 1 s of wall time has passed, and
/// always hidden when standard error is not a terminal (CI, pipes).
pub struct Progress {
    bar: ProgressBar,
    started: Instant,
    shown: bool,
    enabled: bool,
    duration: f64,
}

const SHOW_AFTER: Duration = Duration::from_secs(1);
const TICKS: u64 = 1000;

impl Progress {
    /// A bar for a run of `duration` simulated seconds.
    pub fn new(duration: f64) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(TICKS), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} [{bar:40}] {percent:>3}% t = {msg} s  eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress {
            bar,
            started: Instant::now(),
            shown: false,
            enabled: std::io::stderr().is_terminal(),
            duration,
        }
    }

    /// Reports simulated time `t`. Cheap; call it as often as convenient (e.g. every period).
    pub fn update(&mut self, t: f64) {
        if !self.enabled {
            return;
        }
        if !self.shown {
            if self.started.elapsed() < SHOW_AFTER {
                return;
            }
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        let fraction = (t / self.duration).clamp(0.0, 1.0);
        self.bar.set_position((fraction * TICKS as f64) as u64);
        self.bar.set_message(format!("{t:.3}"));
    }

    /// Removes the bar (if shown).
    pub fn finish(self) {
        if self.shown {
            self.bar.finish_and_clear();
        }
    }
}

/// Progress of a sweep: samples done of `total`, with the rate and the ETA. Shared by the worker
/// threads; hidden when standard error is not a terminal.
pub struct SampleProgress {
    bar: ProgressBar,
}

impl SampleProgress {
    pub fn new(total: u64) -> SampleProgress {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(total), target);
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} [{bar:40}] {pos}/{len} samples  {per_sec}  eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        SampleProgress { bar }
    }

    /// One more sample done (any thread).
    pub fn advance(&self) {
        self.bar.inc(1);
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
