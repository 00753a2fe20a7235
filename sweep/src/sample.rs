//! The samples of a sweep: the values of the varied fields for sample `i`, the scenario they
//! give, and the check of every sample before any run.
//!
//! Sample `i` of a sweep with grid axes `g_1 … g_k` (in field order) and `samples` draws per grid
//! point lies at grid point `p = i / samples` (mixed radix over the axes, the last axis fastest)
//! and is draw `i % samples` there; its random fields come from
//! [`crate::distribution::field_rng`] on stream `i`.

use eomgen_runtime::Scenario;
use eomgen_runtime::scenario::Override;

use crate::SweepError;
use crate::distribution::field_rng;
use crate::spec::{Sweep, Varied};

impl Sweep {
    /// The value of each varied field (in [`Sweep::fields`] order) in sample `index`.
    pub fn sample(&self, index: u64) -> Vec<f64> {
        let mut point = index / self.samples_per_point;
        let mut values = vec![0.0; self.fields.len()];
        // the last grid axis varies fastest
        for (slot, (_, varied)) in values.iter_mut().zip(&self.fields).rev() {
            if let Varied::Grid(axis) = varied {
                let n = axis.values.len() as u64;
                *slot = axis.values[(point % n) as usize];
                point /= n;
            }
        }
        for (slot, (path, varied)) in values.iter_mut().zip(&self.fields) {
            if let Varied::Random(d) = varied {
                *slot = d.draw(&mut field_rng(self.seed, path, index));
            }
        }
        values
    }

    /// The overrides of sample `index` with these values.
    pub fn overrides(&self, values: &[f64]) -> Result<Vec<Override>, SweepError> {
        let varied = self.fields.iter().zip(values).map(|((path, _), &x)| {
            Override::parse(path, toml::Value::Float(x)).map_err(|e| {
                SweepError::new(
                    &self.source.display().to_string(),
                    &format!("vary.{path:?}"),
                    "-",
                    e.reason,
                )
            })
        });
        self.fixed.iter().cloned().map(Ok).chain(varied).collect()
    }

    /// The scenario of sample `index` (drawn values `values`), or why it is refused: the error
    /// names the sample, the field at fault when the scenario's message names one, and its value.
    pub fn scenario(&self, index: u64, values: &[f64]) -> Result<Scenario, SweepError> {
        let overrides = self.overrides(values)?;
        Scenario::from_file_with_overrides(&self.scenario, &overrides)
            .map_err(|e| self.sample_error(index, values, &e.to_string()))
    }

    /// An error of sample `index`: the field whose override the message blames (else every
    /// drawn value), and the message.
    pub fn sample_error(&self, index: u64, values: &[f64], message: &str) -> SweepError {
        let blamed: Vec<usize> = (0..self.fields.len())
            .filter(|&k| message.contains(&format!("override {} =", self.fields[k].0)))
            .collect();
        let shown: Vec<usize> = if blamed.is_empty() {
            (0..self.fields.len()).collect()
        } else {
            blamed
        };
        let field = shown
            .iter()
            .map(|&k| format!("vary.{:?}", self.fields[k].0))
            .collect::<Vec<_>>()
            .join(", ");
        let value = shown
            .iter()
            .map(|&k| format!("{}", values[k]))
            .collect::<Vec<_>>()
            .join(", ");
        SweepError::new(
            &self.source.display().to_string(),
            &format!("sample {index}: {field}"),
            &value,
            message.to_string(),
        )
    }
}
