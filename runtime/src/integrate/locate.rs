//! Locating the first sign change of the event functions inside a step: the Illinois variant
//! of regula falsi (M. Dowell, P. Jarratt, "A modified regula falsi method for computing the
//! root of an equation", BIT 11 (1971) 168-174), on whatever gives `g(τ)` for a step fraction
//! `τ ∈ [0, h]` (a re-taken partial step, or the dense output).
//!
//! The bracket `[lo, hi]` keeps the invariant "no event function has changed sign (relative to
//! the start of the step) at `lo`, at least one has at `hi`" (see [`crossed`]). It stops when `hi − lo ≤ tol` and
//! returns `hi`: the first instant known to lie past the crossing, so that the mode decision
//! made there sees the switch.

/// An event function changed sign between `start` and `now`: it is strictly on the other side
/// (a zero is no side: the mode decision at an exact zero is the system's, so a cut is only
/// made where the sign has really changed), or it left an exact zero at the start.
pub fn crossed(start: f64, now: f64) -> bool {
    (start < 0.0 && now > 0.0) || (start > 0.0 && now < 0.0) || (start == 0.0 && now != 0.0)
}

/// Buffers of the event functions at the start and end of the step and inside the bracket.
#[derive(Clone, Debug)]
pub struct EventBuffers {
    /// `g` at the start of the step.
    pub start: Vec<f64>,
    /// `g` at the end of the trial step.
    pub end: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    probe: Vec<f64>,
}

impl EventBuffers {
    /// Buffers for `count` event functions.
    pub fn new(count: usize) -> EventBuffers {
        let v = vec![0.0; count];
        EventBuffers {
            start: v.clone(),
            end: v.clone(),
            lo: v.clone(),
            hi: v.clone(),
            probe: v,
        }
    }

    /// The event function that changed sign over the step, first by linear interpolation, if any.
    pub fn first_crossing(&self) -> Option<usize> {
        earliest(&self.start, &self.start, &self.end)
    }
}

/// Among the functions that changed sign between `start` and `hi`, the one whose linear
/// interpolation between `lo` and `hi` crosses first.
fn earliest(start: &[f64], lo: &[f64], hi: &[f64]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for k in 0..start.len() {
        if crossed(start[k], hi[k]) {
            let denom = lo[k] - hi[k];
            let s = if denom != 0.0 {
                (lo[k] / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            if best.is_none_or(|(_, b)| s < b) {
                best = Some((k, s));
            }
        }
    }
    best.map(|(k, _)| k)
}

/// Result of [`locate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Step fraction just past the first crossing (within `tol` of it).
    pub offset: f64,
    /// Index of the event function that crossed there.
    pub event: usize,
    /// Evaluations of `g` spent.
    pub evaluations: u64,
}

/// Finds the first crossing in `(0, h]`, given `buffers.start = g(0)` and `buffers.end = g(h)`
/// with at least one sign change between them. `eval(τ, g)` writes `g(τ)`.
pub fn locate<E>(
    buffers: &mut EventBuffers,
    h: f64,
    tol: f64,
    mut eval: impl FnMut(f64, &mut [f64]) -> Result<(), E>,
) -> Result<Crossing, E> {
    let EventBuffers {
        start,
        end,
        lo: g_lo,
        hi: g_hi,
        probe,
    } = buffers;
    g_lo.copy_from_slice(start);
    g_hi.copy_from_slice(end);
    let (mut lo, mut hi) = (0.0, h);
    let Some(mut k) = earliest(start, g_lo, g_hi) else {
        return Ok(Crossing {
            offset: h,
            event: 0,
            evaluations: 0,
        });
    };
    // Illinois: the value at the end that stayed put twice in a row is halved.
    let (mut w_lo, mut w_hi) = (g_lo[k], g_hi[k]);
    let mut last_moved = 0i8; // −1: lo moved, +1: hi moved
    let mut evaluations = 0;
    for _ in 0..200 {
        if hi - lo <= tol {
            break;
        }
        let mut c = hi - w_hi * (hi - lo) / (w_hi - w_lo);
        if !(c > lo && c < hi) {
            c = 0.5 * (lo + hi);
        }
        eval(c, probe)?;
        evaluations += 1;
        if let Some(k_new) = earliest(start, g_lo, probe) {
            hi = c;
            std::mem::swap(g_hi, probe);
            if k_new != k {
                k = k_new;
                (w_lo, w_hi) = (g_lo[k], g_hi[k]);
                last_moved = 0;
            } else {
                w_hi = g_hi[k];
                if last_moved == 1 {
                    w_lo *= 0.5;
                }
                last_moved = 1;
            }
        } else {
            lo = c;
            std::mem::swap(g_lo, probe);
            w_lo = g_lo[k];
            if last_moved == -1 {
                w_hi *= 0.5;
            }
            last_moved = -1;
        }
    }
    Ok(Crossing {
        offset: hi,
        event: k,
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two event functions `g0 = τ − 0.3`, `g1 = cos(5τ)` (zero at π/10 ≈ 0.314): the first
    /// crossing is g0's at 0.3, found to the tolerance from the right.
    #[test]
    fn finds_the_first_of_two_crossings() {
        let f = |t: f64, g: &mut [f64]| -> Result<(), ()> {
            g[0] = t - 0.3;
            g[1] = (5.0 * t).cos();
            Ok(())
        };
        let mut b = EventBuffers::new(2);
        f(0.0, &mut b.start).unwrap();
        f(1.0, &mut b.end).unwrap();
        let c = locate(&mut b, 1.0, 1e-12, f).unwrap();
        assert_eq!(c.event, 0);
        assert!(
            c.offset >= 0.3 && c.offset - 0.3 <= 1e-12,
            "offset {}",
            c.offset
        );
        assert!(c.evaluations < 60, "{} evaluations", c.evaluations);

        // Second function alone over [0, 0.5] (cos 2.5 < 0): crossing at π/10.
        let f2 = |t: f64, g: &mut [f64]| -> Result<(), ()> {
            g[0] = 1.0;
            g[1] = (5.0 * t).cos();
            Ok(())
        };
        f2(0.0, &mut b.start).unwrap();
        f2(0.5, &mut b.end).unwrap();
        let c = locate(&mut b, 0.5, 1e-12, f2).unwrap();
        let root = std::f64::consts::PI / 10.0;
        assert_eq!(c.event, 1);
        assert!(
            c.offset >= root - 1e-16 && c.offset - root <= 1e-12,
            "offset {}",
            c.offset
        );
    }
}
