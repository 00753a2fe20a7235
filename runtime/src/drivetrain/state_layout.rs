//! The layout of the drivetrain's state `x = [q, q̇, i, θ_b]` (docs/conventions.md, state order):
//! where each part lies and what each component is called. Every index into such a state is
//! computed here.

use std::ops::Range;

/// The parts of `x = [q (n), q̇ (n), i (one per motor, model order), θ_b (one per gear, model
/// order)]`: their ranges, the index of each component, and its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StateLayout {
    /// Coordinates `n`.
    n: usize,
    motors: usize,
    gears: usize,
}

/// A state split into its parts.
#[derive(Clone, Copy, Debug)]
pub struct StateParts<'a> {
    /// `q`, rad.
    pub q: &'a [f64],
    /// `q̇`, rad/s.
    pub qd: &'a [f64],
    /// Motor currents, A.
    pub currents: &'a [f64],
    /// Backlash angles `θ_b`, rad.
    pub backlash: &'a [f64],
}

impl StateLayout {
    /// The layout for `n` coordinates, `motors` motors and `gears` gears.
    pub const fn new(n: usize, motors: usize, gears: usize) -> StateLayout {
        StateLayout { n, motors, gears }
    }

    /// Coordinates `n`.
    pub const fn dof(&self) -> usize {
        self.n
    }

    /// Motors.
    pub const fn motors(&self) -> usize {
        self.motors
    }

    /// Gears.
    pub const fn gears(&self) -> usize {
        self.gears
    }

    /// Components of the state, `2n + motors + gears`.
    pub const fn dimension(&self) -> usize {
        2 * self.n + self.motors + self.gears
    }

    /// `q`.
    pub const fn positions(&self) -> Range<usize> {
        0..self.n
    }

    /// `q̇`.
    pub const fn rates(&self) -> Range<usize> {
        self.n..2 * self.n
    }

    /// `[q, q̇]`, the mechanism's part.
    pub const fn mechanism(&self) -> Range<usize> {
        0..2 * self.n
    }

    /// The motor currents.
    pub const fn currents(&self) -> Range<usize> {
        2 * self.n..2 * self.n + self.motors
    }

    /// The backlash angles.
    pub const fn backlash_angles(&self) -> Range<usize> {
        2 * self.n + self.motors..self.dimension()
    }

    /// Index of `q_j`.
    pub const fn position(&self, j: usize) -> usize {
        j
    }

    /// Index of `q̇_j`.
    pub const fn rate(&self, j: usize) -> usize {
        self.n + j
    }

    /// Index of motor `k`'s current.
    pub const fn current(&self, k: usize) -> usize {
        2 * self.n + k
    }

    /// Index of gear `k`'s backlash angle.
    pub const fn backlash_angle(&self, k: usize) -> usize {
        2 * self.n + self.motors + k
    }

    /// `x` split into `q`, `q̇`, currents and backlash angles.
    #[inline]
    pub fn parts<'a>(&self, x: &'a [f64]) -> StateParts<'a> {
        StateParts {
            q: &x[self.positions()],
            qd: &x[self.rates()],
            currents: &x[self.currents()],
            backlash: &x[self.backlash_angles()],
        }
    }

    /// The name of every component, as the output columns, scenario files (`[initial]`) and
    /// summaries spell them: `COORD`, `COORD_dot`, `i_MOTOR`, `theta_b_GEAR`. Allocates: build
    /// once.
    pub fn names<'s>(
        &self,
        coordinates: &[String],
        motors: impl IntoIterator<Item = &'s str>,
        gears: impl IntoIterator<Item = &'s str>,
    ) -> Vec<String> {
        assert_eq!(coordinates.len(), self.n, "one name per coordinate");
        let mut names = Vec::with_capacity(self.dimension());
        names.extend(coordinates.iter().cloned());
        names.extend(coordinates.iter().map(|c| format!("{c}_dot")));
        names.extend(motors.into_iter().map(|m| format!("i_{m}")));
        names.extend(gears.into_iter().map(|g| format!("theta_b_{g}")));
        assert_eq!(names.len(), self.dimension(), "one name per motor and gear");
        names
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parts_tile_the_state_in_order() {
        let layout = StateLayout::new(3, 2, 1);
        assert_eq!(layout.dimension(), 9);
        let ranges = [
            layout.positions(),
            layout.rates(),
            layout.currents(),
            layout.backlash_angles(),
        ];
        assert_eq!(ranges, [0..3, 3..6, 6..8, 8..9]);
        assert_eq!(layout.mechanism(), 0..6);
        assert_eq!(
            (layout.position(2), layout.rate(2)),
            (2, 5),
            "q and q̇ of coordinate 2"
        );
        assert_eq!((layout.current(1), layout.backlash_angle(0)), (7, 8));
        let x: Vec<f64> = (0..9).map(f64::from).collect();
        let parts = layout.parts(&x);
        assert_eq!(parts.currents, [6.0, 7.0]);
        assert_eq!(parts.backlash, [8.0]);
        let coordinates = ["a".to_string(), "b".into(), "c".into()];
        let names = layout.names(&coordinates, ["M1", "M2"], ["G"]);
        assert_eq!(
            names,
            [
                "a",
                "b",
                "c",
                "a_dot",
                "b_dot",
                "c_dot",
                "i_M1",
                "i_M2",
                "theta_b_G"
            ]
        );
    }
}
