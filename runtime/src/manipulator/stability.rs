//! Where an explicit Runge-Kutta method is stable on the imaginary axis: the largest `y0` with
//! `|R(iy)| ≤ 1` for all `0 < y ≤ y0`, `R` the method's stability function.
//!
//! Applied to `y' = λ y` one step gives `y1 = R(z) y0`, `z = h λ`, with the stage values
//! `Y_i = 1 + z Σ_{j<i} a_ij Y_j` and `R(z) = 1 + z Σ_i b_i Y_i` (Hairer–Wanner, Solving ODEs II,
//! section IV.2). An undamped oscillation of angular frequency ω has `λ = ±iω`, so a fixed step
//! keeps it bounded only for `ω h ≤ y0`. Known values: Euler and Heun 0 (`|R(iy)|² = 1 + y²` and
//! `1 + y⁴/4`: every step amplifies), classic RK4 `2√2` (`|R(iy)|² = 1 − y⁶/72 + y⁸/576`).

use crate::integrate::ButcherTableau;

/// Slack on `|R| ≤ 1` (roundoff of the stage recursion).
const SLACK: f64 = 1e-12;

/// `|R(iy)|` of `tableau`.
pub fn amplification_on_imaginary_axis(tableau: &ButcherTableau, y: f64) -> f64 {
    let s = tableau.stages();
    let mut stages = vec![(0.0f64, 0.0f64); s];
    let (mut re, mut im) = (1.0, 0.0);
    for i in 0..s {
        let (mut sr, mut si) = (0.0, 0.0);
        for (j, &a) in tableau.row(i).iter().enumerate() {
            sr += a * stages[j].0;
            si += a * stages[j].1;
        }
        // Y_i = 1 + i y (sr + i si) = (1 − y si) + i y sr
        stages[i] = (1.0 - y * si, y * sr);
        re += tableau.b[i] * -y * stages[i].1;
        im += tableau.b[i] * y * stages[i].0;
    }
    (re * re + im * im).sqrt()
}

/// The imaginary stability limit `y0` of `tableau`, scanned in steps of `resolution` up to
/// `y_max` (returns `y_max` if stable all the way, 0 if unstable at the first point).
pub fn imaginary_stability_limit(tableau: &ButcherTableau, resolution: f64, y_max: f64) -> f64 {
    let mut y = resolution;
    while y <= y_max {
        if amplification_on_imaginary_axis(tableau, y) > 1.0 + SLACK {
            return y - resolution;
        }
        y += resolution;
    }
    y_max
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::tableau::{EULER, HEUN, RK4};

    #[test]
    fn known_limits() {
        // Euler |R(iy)|² = 1 + y²; Heun 1 + y⁴/4: unstable at once (within the slack for Heun,
        // y⁴/4 > 2e-12 from y ≈ 1.7e-3).
        assert_eq!(imaginary_stability_limit(&EULER, 1e-3, 10.0), 0.0);
        assert!(imaginary_stability_limit(&HEUN, 1e-3, 10.0) <= 2e-3);
        assert!(
            (amplification_on_imaginary_axis(&HEUN, 0.5).powi(2) - (1.0 + 0.5f64.powi(4) / 4.0))
                .abs()
                < 1e-14
        );
        // RK4: 1 − y⁶/72 + y⁸/576 = 1 at y² = 8
        let y0 = imaginary_stability_limit(&RK4, 1e-5, 10.0);
        assert!((y0 - 8f64.sqrt()).abs() < 2e-5, "{y0}");
    }
}
