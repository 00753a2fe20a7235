//! Counting and logging the mode switches of a run: a wrapper around the [`DriveSystem`] that the
//! integrator sees, comparing the modes after every `update_modes` with the previous ones.
//!
//! Under the `located` policy the integrator calls `update_modes` at the located crossing itself,
//! so the logged time is the switch time to the event tolerance, for every kind: stick and slip,
//! breakaway, contact entry and separation, limiter entry and exit. Under `thesis` it is the start
//! of the first step after the crossing (contact and limiter are then decided inside the step, from
//! the state; breakaways are not logged).

use crate::drivetrain::{DriveSystem, Modes};
use crate::dynamics::Dynamics;
use crate::integrate::SwitchingPolicy;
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
    /// A stuck dry-friction joint breaking away, `|T_outros| > T_max` (2.99) (`to` = 1), or
    /// held again while still stuck (`to` = 0); `element` is the coordinate index.
    Breakaway,
}

impl SwitchKind {
    /// The output column prefix of this kind: `stuck`, `saturated`, `contact` (`breakaway`
    /// names no column).
    pub fn column_prefix(self) -> &'static str {
        match self {
            SwitchKind::Stuck => "stuck",
            SwitchKind::CurrentLimit => "saturated",
            SwitchKind::Contact => "contact",
            SwitchKind::Breakaway => "breakaway",
        }
    }

    /// What a switch of this kind to the mode `to` is: `stick`, `slip`, `breakaway`, `held`,
    /// `contact entry`, `separation`, `limiter entry`, `limiter exit`.
    pub fn description(self, to: f64) -> &'static str {
        match (self, to == 0.0) {
            (SwitchKind::Stuck, false) => "stick",
            (SwitchKind::Stuck, true) => "slip",
            (SwitchKind::Breakaway, false) => "breakaway",
            (SwitchKind::Breakaway, true) => "held",
            (SwitchKind::Contact, false) => "contact entry",
            (SwitchKind::Contact, true) => "separation",
            (SwitchKind::CurrentLimit, false) => "limiter entry",
            (SwitchKind::CurrentLimit, true) => "limiter exit",
        }
    }

    /// The state quantity a record of this kind carries: the joint rate (stuck), `T_outros`
    /// (breakaway), the backlash angle `θ_b` (contact), the current (limiter).
    pub fn state_name(self) -> &'static str {
        match self {
            SwitchKind::Stuck => "rate",
            SwitchKind::Breakaway => "T_outros",
            SwitchKind::Contact => "theta_b",
            SwitchKind::CurrentLimit => "current",
        }
    }
}

/// One mode switch: when, which element, the new mode as written in its output column
/// (`stuck` 1/0, `saturated` +1/−1/0, `contact` 0/+1/−1/2, breakaway 1/0), and the element's
/// state there ([`SwitchKind::state_name`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchRecord {
    /// s.
    pub time: f64,
    pub kind: SwitchKind,
    pub element: usize,
    pub to: f64,
    /// The element's state quantity at the switch (rad/s, N m, rad or A).
    pub state: f64,
}

/// Switch counts per kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SwitchCounts {
    pub stuck: u64,
    pub current_limit: u64,
    pub contact: u64,
    pub breakaway: u64,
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

    /// Compares `modes` (just decided at `t`) with the previous ones, counting and logging
    /// changes; `state(kind, element)` gives the element's state quantity.
    pub fn observe(&mut self, t: f64, modes: &Modes, state: impl Fn(SwitchKind, usize) -> f64) {
        let mut log = |kind: SwitchKind, element: usize, to: f64| {
            let record = SwitchRecord {
                time: t,
                kind,
                element,
                to,
                state: state(kind, element),
            };
            let counts = &mut self.counts;
            *match kind {
                SwitchKind::Stuck => &mut counts.stuck,
                SwitchKind::CurrentLimit => &mut counts.current_limit,
                SwitchKind::Contact => &mut counts.contact,
                SwitchKind::Breakaway => &mut counts.breakaway,
            } += 1;
            if self.records.len() < self.records.capacity() {
                self.records.push(record);
            } else {
                self.dropped += 1;
            }
        };
        let previous = &mut self.previous;
        for j in 0..modes.stuck.len() {
            if modes.stuck[j] != previous.stuck[j] {
                log(SwitchKind::Stuck, j, f64::from(u8::from(modes.stuck[j])));
                previous.stuck[j] = modes.stuck[j];
            }
            let away = modes.breaking_away[j];
            if away != previous.breaking_away[j] {
                // leaving the stuck set clears the flag: the stuck record says it
                if modes.stuck[j] {
                    log(SwitchKind::Breakaway, j, f64::from(u8::from(away)));
                }
                previous.breaking_away[j] = away;
            }
        }
        for k in 0..modes.saturation.len() {
            if modes.saturation[k] != previous.saturation[k] {
                log(SwitchKind::CurrentLimit, k, modes.saturation[k].sign());
                previous.saturation[k] = modes.saturation[k];
            }
        }
        for k in 0..modes.contact.len() {
            if modes.contact[k] != previous.contact[k] {
                log(SwitchKind::Contact, k, modes.contact[k].code());
                previous.contact[k] = modes.contact[k];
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
            let system = &*self.system;
            let layout = system.layout();
            self.log
                .observe(t, system.modes(), |kind, element| match kind {
                    SwitchKind::Stuck => x[layout.rate(element)],
                    SwitchKind::Breakaway => system.last_other_torque(element),
                    SwitchKind::Contact => x[layout.backlash_angle(element)],
                    SwitchKind::CurrentLimit => x[layout.current(element)],
                });
        }
        update
    }
    fn event_count(&self) -> usize {
        self.system.event_count()
    }
    fn events(&mut self, t: f64, x: &[f64], g: &mut [f64]) {
        self.system.events(t, x, g)
    }
    fn set_switching_policy(&mut self, policy: SwitchingPolicy) {
        self.system.set_switching_policy(policy)
    }
}
