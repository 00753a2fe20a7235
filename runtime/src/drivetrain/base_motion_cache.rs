//! A two-entry memo of the base motion, keyed on the exact time.
//!
//! The base motion is a pure function of time (sums of sines, splines: [`BaseMotionSource`]), and
//! the integrators ask for it at few distinct instants: RK4 evaluates at `t`, `t + h/2` (twice)
//! and `t + h`, and `t + h` is the next step's `t` (and the instant at which outputs and events
//! are evaluated). Remembering the last two instants therefore halves the evaluations of RK4 and
//! returns bit-identical values, since a hit is only an exact match of the time's bits.

use crate::dynamics::BaseMotion;
use crate::inputs::BaseMotionSource;

/// The last two `(t, base motion)` pairs; the older one is replaced on a miss.
#[derive(Clone, Debug)]
pub struct BaseMotionCache {
    /// `to_bits` of the times; `None` while a slot is empty.
    times: [Option<u64>; 2],
    motions: [BaseMotion; 2],
    /// The slot the next miss overwrites.
    older: usize,
}

impl Default for BaseMotionCache {
    fn default() -> BaseMotionCache {
        BaseMotionCache {
            times: [None; 2],
            motions: [BaseMotion::FIXED; 2],
            older: 0,
        }
    }
}

impl BaseMotionCache {
    /// `source.base_motion(t)`, evaluated only when `t` is neither of the last two times asked.
    pub fn get(&mut self, source: &dyn BaseMotionSource, t: f64) -> &BaseMotion {
        let key = Some(t.to_bits());
        if let Some(k) = self.times.iter().position(|&s| s == key) {
            return &self.motions[k];
        }
        let k = self.older;
        self.motions[k] = source.base_motion(t);
        self.times[k] = key;
        self.older = 1 - k;
        &self.motions[k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A base whose first angle is `t`, counting its evaluations.
    struct Counting(AtomicUsize);

    impl BaseMotionSource for Counting {
        fn base_motion(&self, t: f64) -> BaseMotion {
            self.0.fetch_add(1, Ordering::Relaxed);
            BaseMotion {
                angles: [t, 0.0, 0.0],
                ..BaseMotion::FIXED
            }
        }
    }

    #[test]
    fn an_rk4_pattern_evaluates_each_instant_once() {
        let source = Counting(AtomicUsize::new(0));
        let mut cache = BaseMotionCache::default();
        let h = 0.25;
        // two RK4 steps: t, t+h/2, t+h/2, t+h, then from t+h
        for t in [0.0, 0.125, 0.125, h, h, 0.375, 0.375, 2.0 * h] {
            assert_eq!(cache.get(&source, t).angles[0], t);
        }
        assert_eq!(
            source.0.load(Ordering::Relaxed),
            5,
            "0, 0.125, 0.25, 0.375, 0.5"
        );
        // an older instant than the last two is evaluated again, and gives its own value
        assert_eq!(cache.get(&source, 0.0).angles[0], 0.0);
        assert_eq!(source.0.load(Ordering::Relaxed), 6);
        // −0 and +0 are different keys (exact bits) but both correct
        assert_eq!(cache.get(&source, -0.0).angles[0], 0.0);
    }
}
