//! Counting and logging the mode switches of a run: a wrapper around the [`DriveSystem`] that the
//! integrator sees, comparing the modes after every `update_modes` with the previous ones.
//!
//! Under the `located` policy the integrator calls `update_modes` at the located crossing itself,
//! so the logged time is the switch time to the event tolerance; under `thesis` it is the start of
//! the first step after the crossing.

use crate::drivetrain::{DriveSystem, Modes};
use crate::dynamics::Dynamics;
use crate::system::{ModeUpdate, OdeSystem, RhsError, SwitchedSystem};

/// Which switching element changed mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwitchKind {
    /// A dry-friction joint stuck or slipping (section 2.4.4); `element` is the coordinate index.
    Stuck,
    /// A motor's current limiter (2.63)-(2.69); `element` is the motor index.
    CurrentLimit,
    /// A gear's backlash contact side (2.81); `element` is the gear index.
    Contact,
}

impl SwitchKind {
    /// The output column prefix of this kind: `stuck`, `saturated`, `contact`.
    pub fn column_prefix(self) -> &'static str {
        match self {
            SwitchKind::Stuck => "stuck",
            SwitchKind::CurrentLimit => "saturated",
            SwitchKind::Contact => "contact",
        }
    }
}

/// One mode switch: when, which element, and the new mode as written in its output column
/// (`stuck` 1/0, `saturated` +1/−1/0, `contact` 0/+1/−1/2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchRecord {
    /// s.
    pub time: f64,
    pub kind: SwitchKind,
    pub element: usize,
    pub to: f64,
}

/// Switch counts per kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SwitchCounts {
    pub stuck: u64,
    pub current_limit: u64,
    pub contact: u64,
}

/// Counts every mode change and keeps the first `capacity` of them (preallocated: no allocation
/// per step).
#[derive(Clone, Debug)]
pub struct SwitchLog {
    previous: Modes,
    pub counts: SwitchCounts,
    pub records: Vec<SwitchRecord>,
    /// Switches not kept because the log was full.
    pub dropped: u64,
}

impl SwitchLog {
    /// A log starting from `modes`, keeping at most `capacity` records.
    pub fn new(modes: &Modes, capacity: usize) -> SwitchLog {
        SwitchLog {
            previous: modes.clone(),
            counts: SwitchCounts::default(),
            records: Vec::with_capacity(capacity),
            dropped: 0,
        }
    }

    fn push(&mut self, record: SwitchRecord) {
        if self.records.len() < self.records.capacity() {
            self.records.push(record);
        } else {
            self.dropped += 1;
        }
    }

    /// Compares `modes` (just decided at `t`) with the previous ones, counting and logging changes.
    pub fn observe(&mut self, t: f64, modes: &Modes) {
        for j in 0..modes.stuck.len() {
            if modes.stuck[j] != self.previous.stuck[j] {
                self.counts.stuck += 1;
                self.push(SwitchRecord {
                    time: t,
                    kind: SwitchKind::Stuck,
                    element: j,
                    to: if modes.stuck[j] { 1.0 } else { 0.0 },
                });
                self.previous.stuck[j] = modes.stuck[j];
            }
        }
        for k in 0..modes.saturation.len() {
            if modes.saturation[k] != self.previous.saturation[k] {
                self.counts.current_limit += 1;
                self.push(SwitchRecord {
                    time: t,
                    kind: SwitchKind::CurrentLimit,
                    element: k,
                    to: modes.saturation[k].sign(),
                });
                self.previous.saturation[k] = modes.saturation[k];
            }
        }
        for k in 0..modes.contact.len() {
            if modes.contact[k] != self.previous.contact[k] {
                self.counts.contact += 1;
                self.push(SwitchRecord {
                    time: t,
                    kind: SwitchKind::Contact,
                    element: k,
                    to: modes.contact[k].code(),
                });
                self.previous.contact[k] = modes.contact[k];
            }
        }
    }
}

/// The drive system as the integrator sees it during a run: every `update_modes` is logged.
pub(super) struct Logged<'a, D: Dynamics> {
    pub system: &'a mut DriveSystem<D>,
    pub log: &'a mut SwitchLog,
}

impl<D: Dynamics> OdeSystem for Logged<'_, D> {
    fn dimension(&self) -> usize {
        self.system.dimension()
    }
    fn second_order_dimension(&self) -> usize {
        self.system.second_order_dimension()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dx: &mut [f64]) -> Result<(), RhsError> {
        self.system.derivative(t, x, dx)
    }
}

impl<D: Dynamics> SwitchedSystem for Logged<'_, D> {
    fn update_modes(&mut self, t: f64, x: &mut [f64]) -> ModeUpdate {
        let update = self.system.update_modes(t, x);
        if update.switches > 0 {
            self.log.observe(t, self.system.modes());
        }
        update
    }
    fn event_count(&self) -> usize {
        self.system.event_count()
    }
    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64]) {
        self.system.events(t, x, g)
    }
}
