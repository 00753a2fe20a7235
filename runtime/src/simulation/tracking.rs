//! Tracking error statistics of the controlled axes: `e = r − q` at every control sample.

/// RMS and largest absolute tracking error of one axis.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrackingError {
    /// The controlled coordinate (the reference's name).
    pub name: String,
    /// Its coordinate index.
    pub coordinate: usize,
    /// `sqrt(mean e²)` over the control samples, rad.
    pub rms: f64,
    /// `max |e|` over the control samples, rad.
    pub max_abs: f64,
    /// Time of the largest error, s.
    pub time_of_max: f64,
    sum_of_squares: f64,
    samples: u64,
}

impl TrackingError {
    pub(super) fn new(name: String, coordinate: usize) -> TrackingError {
        TrackingError {
            name,
            coordinate,
            ..TrackingError::default()
        }
    }

    /// Adds the error `e` sampled at `t`.
    pub(super) fn add(&mut self, t: f64, e: f64) {
        self.sum_of_squares += e * e;
        self.samples += 1;
        self.rms = (self.sum_of_squares / self.samples as f64).sqrt();
        if e.abs() > self.max_abs {
            self.max_abs = e.abs();
            self.time_of_max = t;
        }
    }

    /// Number of samples taken.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}
