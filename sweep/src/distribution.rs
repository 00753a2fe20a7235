//! The distributions a varied field is drawn from, grid axes, and the random stream of each
//! (sample, field) pair.
//!
//! Reproducibility: the draw of field `path` in sample `i` uses a ChaCha20 generator keyed by
//! SHA-256(sweep seed, path) on stream `i`. It depends on nothing else — not the number of
//! threads, not the order in which samples run, not the other fields — so a sample can be redrawn
//! alone (by `--resume`, or by a Ray worker given a chunk of indices).

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution as _, LogNormal, Normal};
use sha2::{Digest, Sha256};

/// Smallest probability that a truncated normal's interval may have (rejection sampling draws
/// 1 / probability normals per sample on average).
pub const MIN_TRUNCATED_MASS: f64 = 1e-3;

/// Rejections after which a truncated normal gives up (never reached above the minimum mass
/// except with probability below 1e-400).
const MAX_REJECTIONS: u32 = 1_000_000;

/// A distribution of a random field.
#[derive(Clone, Debug, PartialEq)]
pub enum Distribution {
    /// Uniform on `[low, high)`.
    Uniform { low: f64, high: f64 },
    /// Normal with mean and standard deviation.
    Normal { mean: f64, std: f64 },
    /// Normal(mean, std) conditioned on `[low, high]` (rejection sampling).
    TruncatedNormal {
        mean: f64,
        std: f64,
        low: f64,
        high: f64,
    },
    /// `exp(N(ln median, sigma))`: positive, median `median`, `sigma` the std of the logarithm.
    LogNormal { median: f64, sigma: f64 },
    /// One of the listed values, each with the same probability.
    Values(Vec<f64>),
}

impl Distribution {
    /// One draw from `rng`.
    pub fn draw(&self, rng: &mut impl Rng) -> f64 {
        match self {
            Distribution::Uniform { low, high } => low + (high - low) * rng.random::<f64>(),
            Distribution::Normal { mean, std } => normal(*mean, *std).sample(rng),
            Distribution::TruncatedNormal {
                mean,
                std,
                low,
                high,
            } => {
                let n = normal(*mean, *std);
                for _ in 0..MAX_REJECTIONS {
                    let x = n.sample(rng);
                    if (*low..=*high).contains(&x) {
                        return x;
                    }
                }
                // unreachable in practice (the interval's mass is checked); the nearest bound
                mean.clamp(*low, *high)
            }
            Distribution::LogNormal { median, sigma } => LogNormal::new(median.ln(), *sigma)
                .expect("sigma > 0 and finite is checked when the file is read")
                .sample(rng),
            Distribution::Values(values) => values[rng.random_range(0..values.len())],
        }
    }

    /// Probability of `[low, high]` under Normal(mean, std) (for the truncated normal's check).
    pub fn normal_mass(mean: f64, std: f64, low: f64, high: f64) -> f64 {
        let cdf = |x: f64| 0.5 * libm::erfc(-(x - mean) / (std * std::f64::consts::SQRT_2));
        cdf(high) - cdf(low)
    }
}

fn normal(mean: f64, std: f64) -> Normal<f64> {
    Normal::new(mean, std).expect("std > 0 and finite is checked when the file is read")
}

/// A grid axis: every sample of the sweep takes one of these values (the Cartesian product of
/// all axes, each point repeated `samples` times).
#[derive(Clone, Debug, PartialEq)]
pub struct GridAxis {
    pub values: Vec<f64>,
}

impl GridAxis {
    /// `count` evenly spaced values from `start` to `stop`, both included.
    pub fn evenly_spaced(start: f64, stop: f64, count: usize) -> GridAxis {
        let values = if count == 1 {
            vec![start]
        } else {
            (0..count)
                .map(|k| {
                    if k + 1 == count {
                        stop
                    } else {
                        start + (stop - start) * k as f64 / (count - 1) as f64
                    }
                })
                .collect()
        };
        GridAxis { values }
    }
}

/// The random stream of field `path` in sample `index` of a sweep seeded `seed`.
pub fn field_rng(seed: u64, path: &str, index: u64) -> ChaCha20Rng {
    let mut hasher = Sha256::new();
    hasher.update(seed.to_le_bytes());
    hasher.update(path.as_bytes());
    let key: [u8; 32] = hasher.finalize().into();
    let mut rng = ChaCha20Rng::from_seed(key);
    rng.set_stream(index);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_depend_on_seed_path_and_index_only() {
        let d = Distribution::Uniform {
            low: 0.0,
            high: 1.0,
        };
        let a = d.draw(&mut field_rng(7, "model.parameters.m2", 3));
        let b = d.draw(&mut field_rng(7, "model.parameters.m2", 3));
        assert_eq!(a, b);
        assert_ne!(a, d.draw(&mut field_rng(7, "model.parameters.m2", 4)));
        assert_ne!(a, d.draw(&mut field_rng(8, "model.parameters.m2", 3)));
        assert_ne!(a, d.draw(&mut field_rng(7, "model.parameters.m1", 3)));
    }

    #[test]
    fn draws_have_the_distributions_moments_and_bounds() {
        let n = 20_000;
        let mean_of = |d: &Distribution| -> (f64, f64, f64, f64) {
            let xs: Vec<f64> = (0..n).map(|i| d.draw(&mut field_rng(1, "x", i))).collect();
            let m = xs.iter().sum::<f64>() / n as f64;
            let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64;
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (m, v.sqrt(), lo, hi)
        };
        let (m, s, lo, hi) = mean_of(&Distribution::Uniform {
            low: 2.0,
            high: 4.0,
        });
        assert!((m - 3.0).abs() < 0.02 && (s - 2.0 / 12f64.sqrt()).abs() < 0.02);
        assert!(lo >= 2.0 && hi < 4.0);
        let (m, s, ..) = mean_of(&Distribution::Normal {
            mean: -1.0,
            std: 0.5,
        });
        assert!((m + 1.0).abs() < 0.02 && (s - 0.5).abs() < 0.02);
        let (_, _, lo, hi) = mean_of(&Distribution::TruncatedNormal {
            mean: 0.0,
            std: 1.0,
            low: 1.5,
            high: 2.0,
        });
        assert!(lo >= 1.5 && hi <= 2.0 && hi - lo > 0.4);
        let xs: Vec<f64> = (0..n)
            .map(|i| {
                Distribution::LogNormal {
                    median: 2.0,
                    sigma: 0.3,
                }
                .draw(&mut field_rng(1, "x", i))
            })
            .collect();
        let below = xs.iter().filter(|&&x| x < 2.0).count() as f64 / n as f64;
        assert!((below - 0.5).abs() < 0.02 && xs.iter().all(|&x| x > 0.0));
        let listed = Distribution::Values(vec![1.0, 5.0]);
        let ones = (0..n)
            .filter(|&i| listed.draw(&mut field_rng(1, "x", i)) == 1.0)
            .count() as f64;
        assert!((ones / n as f64 - 0.5).abs() < 0.02);
    }

    #[test]
    fn normal_mass_matches_known_values() {
        let m = Distribution::normal_mass(0.0, 1.0, -1.0, 1.0);
        assert!((m - 0.682_689_492_137).abs() < 1e-9);
        assert_eq!(
            GridAxis::evenly_spaced(1.0, 2.0, 3).values,
            vec![1.0, 1.5, 2.0]
        );
    }
}
