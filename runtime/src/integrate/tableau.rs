//! Butcher tableaus of the explicit Runge-Kutta methods, as `'static` data.
//!
//! A tableau `(c, A, b)` defines the step `k_i = F(t + c_i h, x + h Σ_{j<i} a_ij k_j)`,
//! `x_new = x + h Σ_i b_i k_i`. The strictly lower triangle of `A` is stored row by row:
//! `a[i][j]` (j < i) is `a[i (i − 1) / 2 + j]`.

use super::rk10_tableau;

/// An explicit Runge-Kutta method: nodes, coefficients, weights, and its classical order.
#[derive(Clone, Copy, Debug)]
pub struct ButcherTableau {
    /// The method's name, as [`super::Method`] spells it (scenario files, reports).
    pub name: &'static str,
    /// Classical order `p` (global error `O(h^p)`).
    pub order: u32,
    /// Nodes `c_i`, one per stage.
    pub c: &'static [f64],
    /// Strictly lower triangle of `A`, row by row.
    pub a: &'static [f64],
    /// Weights `b_i`.
    pub b: &'static [f64],
}

impl ButcherTableau {
    /// Number of stages `s`.
    pub fn stages(&self) -> usize {
        self.c.len()
    }

    /// Row `i` of `A`: the `i` coefficients `a_i0 … a_i(i−1)`.
    pub fn row(&self, i: usize) -> &'static [f64] {
        let start = i * (i.saturating_sub(1)) / 2;
        &self.a[start..start + i]
    }
}

/// Explicit (forward) Euler: one stage, order 1.
pub const EULER: ButcherTableau = ButcherTableau {
    name: "euler",
    order: 1,
    c: &[0.0],
    a: &[],
    b: &[1.0],
};

/// Heun's method (explicit trapezoidal rule, RK2): two stages, order 2.
pub const HEUN: ButcherTableau = ButcherTableau {
    name: "heun",
    order: 2,
    c: &[0.0, 1.0],
    a: &[1.0],
    b: &[0.5, 0.5],
};

/// The classic fourth-order Runge-Kutta method (Kutta 1901): four stages, order 4.
pub const RK4: ButcherTableau = ButcherTableau {
    name: "rk4",
    order: 4,
    c: &[0.0, 0.5, 0.5, 1.0],
    a: &[0.5, 0.0, 0.5, 0.0, 0.0, 1.0],
    b: &[1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0],
};

/// Hairer's 17-stage method of order 10 (E. Hairer, "A Runge-Kutta Method of Order 10",
/// J. Inst. Maths Applics 21 (1978) 47-59); the "RK10" of the flexible-manipulator paper,
/// section 4.3, ref. \[14\]. Constants generated from `runtime/data/rk10_tableau.toml`.
pub const RK10: ButcherTableau = ButcherTableau {
    name: "rk10",
    order: 10,
    c: &rk10_tableau::C,
    a: &rk10_tableau::A,
    b: &rk10_tableau::B,
};

/// Dormand–Prince 5(4) (J. R. Dormand, P. J. Prince, "A family of embedded Runge-Kutta
/// formulae", J. Comput. Appl. Math. 6 (1980) 19-26; Hairer–Nørsett–Wanner, Solving ODEs I,
/// 2nd ed., section II.5, Table 5.2): seven stages, the seventh is evaluated at the new point
/// (FSAL), so an accepted step costs six evaluations. `b` is the fifth-order solution.
pub const DORMAND_PRINCE_5: ButcherTableau = ButcherTableau {
    name: "dopri5",
    order: 5,
    c: &[0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0],
    a: &[
        1.0 / 5.0,
        3.0 / 40.0,
        9.0 / 40.0,
        44.0 / 45.0,
        -56.0 / 15.0,
        32.0 / 9.0,
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
    b: &[
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
        0.0,
    ],
};

/// Dormand–Prince 5(4): `b − b̂`, the fifth-order minus the embedded fourth-order weights
/// (`b̂ = [5179/57600, 0, 7571/16695, 393/640, −92097/339200, 187/2100, 1/40]`, same sources).
/// `h Σ (b_i − b̂_i) k_i` is the local error estimate.
pub const DORMAND_PRINCE_5_ERROR: [f64; 7] = [
    35.0 / 384.0 - 5179.0 / 57600.0,
    0.0,
    500.0 / 1113.0 - 7571.0 / 16695.0,
    125.0 / 192.0 - 393.0 / 640.0,
    -2187.0 / 6784.0 + 92097.0 / 339200.0,
    11.0 / 84.0 - 187.0 / 2100.0,
    -1.0 / 40.0,
];

/// Coefficients `d_i` of Shampine's fourth-order continuous extension of Dormand–Prince 5(4)
/// (L. F. Shampine, "Some practical Runge-Kutta formulas", Math. Comp. 46 (1986) 135-150; the
/// values used by Hairer's DOPRI5, HNW I section II.6). See `integrate/dormand_prince.rs`.
pub const DORMAND_PRINCE_5_DENSE: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Row sums `Σ_j a_ij = c_i` and `Σ b_i = 1` (consistency) for every tableau.
    #[test]
    fn row_sums_equal_nodes() {
        for t in [EULER, HEUN, RK4, RK10, DORMAND_PRINCE_5] {
            assert_eq!(t.a.len(), t.stages() * (t.stages() - 1) / 2, "{}", t.name);
            assert_eq!(t.b.len(), t.stages(), "{}", t.name);
            for i in 0..t.stages() {
                let s: f64 = t.row(i).iter().sum();
                assert!(
                    (s - t.c[i]).abs() < 1e-14,
                    "{}: row {i} sums to {s}, c = {}",
                    t.name,
                    t.c[i]
                );
            }
            let sb: f64 = t.b.iter().sum();
            assert!((sb - 1.0).abs() < 1e-14, "{}: Σb = {sb}", t.name);
        }
    }

    /// The embedded pair: the error weights sum to 0 (both solutions consistent), and the
    /// fourth-order weights satisfy the order-4 quadrature conditions `Σ b̂_i c_i^{k−1} = 1/k`.
    #[test]
    fn dormand_prince_embedded_weights() {
        let t = DORMAND_PRINCE_5;
        let e: f64 = DORMAND_PRINCE_5_ERROR.iter().sum();
        assert!(e.abs() < 1e-16, "Σ(b − b̂) = {e}");
        for k in 1..=5 {
            let q: f64 = (0..7).map(|i| t.b[i] * t.c[i].powi(k - 1)).sum();
            assert!(
                (q - 1.0 / k as f64).abs() < 1e-15,
                "b: order {k} quadrature {q}"
            );
            let q_hat: f64 = (0..7)
                .map(|i| (t.b[i] - DORMAND_PRINCE_5_ERROR[i]) * t.c[i].powi(k - 1))
                .sum();
            if k <= 4 {
                assert!(
                    (q_hat - 1.0 / k as f64).abs() < 1e-15,
                    "b̂: order {k} quadrature {q_hat}"
                );
            }
        }
        // The seventh row is b itself (FSAL).
        assert_eq!(t.row(6), &t.b[..6]);
    }
}
