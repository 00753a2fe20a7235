//! Where the time of a right-hand side goes: every [`SAMPLE_EVERY`]-th evaluation by the
//! integrator is timed whole and in its `J + f` part (the mechanism's [`crate::Dynamics`] call:
//! `mass_matrix_and_bias`, or on the direct route `forward_dynamics`, which replaces it and the
//! solve),
//! so a run's summary can say the time per evaluation and the share of `J + f` in it. The other
//! evaluations are not timed: the clock is read four times per sample, a few hundredths of a
//! percent of a run.

use std::time::{Duration, Instant};

/// One evaluation in this many is timed.
pub const SAMPLE_EVERY: u64 = 32;

/// The timed evaluations of a run so far.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RhsTiming {
    /// Right-hand-side evaluations by the integrator.
    pub evaluations: u64,
    /// Of them, timed.
    pub timed: u64,
    /// Their total time.
    pub total: Duration,
    /// Of it, inside the mechanism's `J + f` call (or the forward dynamics replacing it).
    pub mass_matrix_and_bias: Duration,
}

impl RhsTiming {
    /// Counts an evaluation; its start time when it is one to time.
    pub(super) fn start(&mut self) -> Option<Instant> {
        self.evaluations += 1;
        self.evaluations
            .is_multiple_of(SAMPLE_EVERY)
            .then(Instant::now)
    }

    /// Ends a timed evaluation begun at `start` whose `J + f` took `mass_matrix_and_bias`.
    pub(super) fn finish(&mut self, start: Instant, mass_matrix_and_bias: Duration) {
        self.timed += 1;
        self.total += start.elapsed();
        self.mass_matrix_and_bias += mass_matrix_and_bias;
    }

    /// Mean time of a timed evaluation, s (`None` before the first).
    pub fn seconds_per_evaluation(&self) -> Option<f64> {
        (self.timed > 0).then(|| self.total.as_secs_f64() / self.timed as f64)
    }

    /// The share of `J + f` in the timed evaluations' time, 0–1 (`None` before the first).
    pub fn mass_matrix_and_bias_share(&self) -> Option<f64> {
        (self.timed > 0 && !self.total.is_zero())
            .then(|| self.mass_matrix_and_bias.as_secs_f64() / self.total.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_evaluation_in_sample_every_is_timed() {
        let mut timing = RhsTiming::default();
        let mut started = 0;
        for _ in 0..3 * SAMPLE_EVERY + 1 {
            if let Some(start) = timing.start() {
                started += 1;
                timing.finish(start, Duration::ZERO);
            }
        }
        assert_eq!(
            (timing.evaluations, timing.timed, started),
            (3 * SAMPLE_EVERY + 1, 3, 3)
        );
        assert_eq!(RhsTiming::default().seconds_per_evaluation(), None);
    }

    #[test]
    fn the_share_is_of_the_timed_total() {
        let timing = RhsTiming {
            evaluations: 64,
            timed: 2,
            total: Duration::from_micros(4),
            mass_matrix_and_bias: Duration::from_micros(1),
        };
        assert_eq!(timing.seconds_per_evaluation(), Some(2e-6));
        assert_eq!(timing.mass_matrix_and_bias_share(), Some(0.25));
    }
}
