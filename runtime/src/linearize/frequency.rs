//! Frequency response of a linear model: `G(jω) = C (jωI − A)⁻¹ B + D` on a log grid.

use nalgebra::{Complex, DMatrix};

use super::{LinearModel, LinearizeError};

/// `count` frequencies from `low` to `high` (rad/s), evenly spaced in `log ω`.
pub fn log_grid(low: f64, high: f64, count: usize) -> Vec<f64> {
    let (a, b) = (low.ln(), high.ln());
    let last = (count.max(2) - 1) as f64;
    (0..count.max(2))
        .map(|k| (a + (b - a) * k as f64 / last).exp())
        .collect()
}

/// A grid around the poles: from a tenth of the slowest nonzero natural frequency to ten
/// times the fastest (1 rad/s either way when all poles are at 0), `count` points.
pub fn grid_around(natural_frequencies: &[f64], count: usize) -> Vec<f64> {
    let nonzero = natural_frequencies.iter().copied().filter(|w| *w > 1e-9);
    let low = nonzero.clone().fold(f64::INFINITY, f64::min);
    let high = nonzero.fold(0.0, f64::max);
    if high == 0.0 {
        return log_grid(0.1, 10.0, count);
    }
    log_grid(low / 10.0, high * 10.0, count)
}

/// `G(jω)` at each frequency: `response[k]` is the outputs × inputs matrix at `frequencies[k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrequencyResponse {
    /// rad/s.
    pub frequencies: Vec<f64>,
    pub response: Vec<DMatrix<Complex<f64>>>,
}

impl FrequencyResponse {
    /// `20 log10 |G|` of output `o`, input `i`, dB.
    pub fn magnitude_db(&self, o: usize, i: usize) -> Vec<f64> {
        self.response
            .iter()
            .map(|g| 20.0 * g[(o, i)].norm().log10())
            .collect()
    }

    /// The phase of output `o`, input `i`, degrees, unwrapped along the grid (no jump of more
    /// than 180° between neighbours), starting in (−180°, 180°].
    pub fn phase_deg(&self, o: usize, i: usize) -> Vec<f64> {
        let mut out: Vec<f64> = Vec::with_capacity(self.response.len());
        for g in &self.response {
            let mut p = g[(o, i)].arg().to_degrees();
            if let Some(&prev) = out.last() {
                p += 360.0 * ((prev - p) / 360.0).round();
            }
            out.push(p);
        }
        out
    }
}

/// Steps of iterative refinement after the LU solve.
const REFINEMENT_STEPS: usize = 2;

/// `M X = B` by LU with partial pivoting and [`REFINEMENT_STEPS`] steps of iterative refinement
/// in working precision (`X += M⁻¹ (B − M X)`). Plain elimination is accurate relative to the
/// largest entry of each solution column, and a load angle far above its resonance is many
/// orders below the current in the same column; refinement makes the solve componentwise
/// backward stable (Skeel, "Iterative refinement implies numerical stability for Gaussian
/// elimination", Math. Comp. 35, 1980), so each entry is accurate relative to itself.
fn refined_solve(
    m: &DMatrix<Complex<f64>>,
    b: &DMatrix<Complex<f64>>,
) -> Option<DMatrix<Complex<f64>>> {
    let lu = m.clone().lu();
    let mut x = lu.solve(b)?;
    for _ in 0..REFINEMENT_STEPS {
        let residual = b - m * &x;
        x += lu.solve(&residual)?;
    }
    Some(x)
}

/// `C (jωI − A)⁻¹ B + D` at every frequency of `frequencies` (rad/s), by an LU solve per
/// frequency. A frequency at a pole on the imaginary axis is refused.
pub fn frequency_response(
    model: &LinearModel,
    frequencies: &[f64],
) -> Result<FrequencyResponse, LinearizeError> {
    let n = model.a.nrows();
    let complex = |m: &DMatrix<f64>| m.map(|v| Complex::new(v, 0.0));
    let (a, b, c, d) = (
        complex(&model.a),
        complex(&model.b),
        complex(&model.c),
        complex(&model.d),
    );
    let mut response = Vec::with_capacity(frequencies.len());
    for &w in frequencies {
        let shifted = DMatrix::from_fn(n, n, |i, j| {
            let diagonal = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            diagonal - a[(i, j)]
        });
        let x = refined_solve(&shifted, &b).ok_or_else(|| {
            LinearizeError::Singular(format!("jωI − A at ω = {w} rad/s (a pole on the axis)"))
        })?;
        response.push(&c * x + &d);
    }
    Ok(FrequencyResponse {
        frequencies: frequencies.to_vec(),
        response,
    })
}
