//! Zero-order hold with a delay of whole control periods (section 2.5, i-v).

/// A ring of `delay` voltage vectors: [`DelayedHold::push`] stores the voltages computed at a
/// sample and returns those to apply until the next sample, computed `delay` periods before. The
/// first `delay` periods apply the initial voltages (0 unless the scenario gives others).
#[derive(Clone, Debug)]
pub struct DelayedHold {
    /// `delay` rows of `motors` voltages, oldest at `next`.
    ring: Vec<f64>,
    motors: usize,
    delay: usize,
    next: usize,
    applied: Vec<f64>,
}

impl DelayedHold {
    /// A hold for `motors` voltages delayed by `delay` periods, pre-filled with `initial`.
    pub fn new(motors: usize, delay: usize, initial: &[f64]) -> DelayedHold {
        assert_eq!(initial.len(), motors);
        let mut ring = Vec::with_capacity(motors * delay);
        for _ in 0..delay {
            ring.extend_from_slice(initial);
        }
        DelayedHold { ring, motors, delay, next: 0, applied: initial.to_vec() }
    }

    /// Stores `computed` (the controller's output at this sample) and returns the voltages to
    /// hold until the next sample. With `delay = 0` that is `computed` itself. Does not allocate.
    pub fn push(&mut self, computed: &[f64]) -> &[f64] {
        assert_eq!(computed.len(), self.motors);
        if self.delay == 0 {
            self.applied.copy_from_slice(computed);
        } else {
            let row = &mut self.ring[self.next * self.motors..(self.next + 1) * self.motors];
            self.applied.copy_from_slice(row);
            row.copy_from_slice(computed);
            self.next = (self.next + 1) % self.delay;
        }
        &self.applied
    }

    /// The voltages being held now.
    pub fn applied(&self) -> &[f64] {
        &self.applied
    }
}
