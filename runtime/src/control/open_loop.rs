//! Open-loop control: a voltage profile per motor.

use super::{Controller, Measurement};
use crate::profiles::Profile;

/// One optional voltage profile per motor (V); a motor without one gets 0 V.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OpenLoop {
    /// Indexed by motor (model order).
    pub voltages: Vec<Option<Profile>>,
}

impl Controller for OpenLoop {
    fn sample(&mut self, m: &Measurement<'_>, out: &mut [f64]) {
        for (k, u) in out.iter_mut().enumerate() {
            *u = match self.voltages.get(k) {
                Some(Some(p)) => p.value(m.t),
                _ => 0.0,
            };
        }
    }
}
