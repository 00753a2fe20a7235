//! The discrete PID of one axis, with output limits and anti-windup.
//!
//! At sample k (period `Δt`), with error `e = r − y` and error rate `ė = ṙ − ẏ`:
//!
//! ```text
//! D_k = D_{k−1} + Δt/(T_f + Δt) · (k_d ė_k − D_{k−1})     (first-order filter, backward Euler; T_f = 0: D_k = k_d ė_k)
//! v_k = k_p e_k + I_k + D_k                                (unlimited output)
//! u_k = clamp(v_k, −u_lim, u_lim)
//! I_{k+1} = I_k + k_i e_k Δt                               (forward Euler, subject to anti-windup)
//! ```
//!
//! The derivative is on the *measurement*: `ẏ` is the sampled joint rate itself (a state, so no
//! differencing of angles), and `ṙ` the analytic rate of the reference profile (0 for a step, so a
//! reference step gives no derivative kick). The integral stores `∫ k_i e`, so a gain change does not
//! bump the output.
//!
//! Anti-windup, two choices:
//! - conditional integration (clamping): while the output is limited and `k_i e` has the sign of
//!   `v − u` (it would push further out), the integral is frozen;
//! - back-calculation: `I_{k+1} = I_k + (k_i e_k + (u_k − v_k)/T_t) Δt`, tracking time `T_t`.

/// PID gains and the derivative filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// `k_p`, output unit per rad.
    pub kp: f64,
    /// `k_i`, output unit per (rad s).
    pub ki: f64,
    /// `k_d`, output unit per (rad/s).
    pub kd: f64,
    /// `T_f`, s, time constant of the first-order filter on the derivative term; 0: unfiltered.
    pub derivative_filter: f64,
}

/// How the integral is kept from winding up while the output is limited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AntiWindup {
    /// Freeze the integral while the output is limited and the error pushes further out.
    ConditionalIntegration,
    /// Feed the limited-minus-unlimited output back into the integral with time constant `T_t` (s).
    BackCalculation { tracking_time: f64 },
}

/// A discrete PID controller with a symmetric output limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Pid {
    pub gains: PidGains,
    /// `u_lim` > 0; `f64::INFINITY` for no limit.
    pub output_limit: f64,
    pub anti_windup: AntiWindup,
    /// `Δt`, s.
    pub period: f64,
    integral: f64,
    derivative: f64,
    started: bool,
}

impl Pid {
    /// A PID at rest (zero integral).
    pub fn new(gains: PidGains, output_limit: f64, anti_windup: AntiWindup, period: f64) -> Pid {
        assert!(period > 0.0 && output_limit > 0.0);
        Pid {
            gains,
            output_limit,
            anti_windup,
            period,
            integral: 0.0,
            derivative: 0.0,
            started: false,
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.integral = 0.0;
        self.derivative = 0.0;
        self.started = false;
    }

    /// The integral term `I_k` that the next output will use.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// One sample: the limited output `u_k` from the error `e = r − y` and its rate `ė = ṙ − ẏ`.
    pub fn update(&mut self, error: f64, error_rate: f64) -> f64 {
        let g = self.gains;
        let dt = self.period;
        let raw = g.kd * error_rate;
        // the filter starts at its input: no fictitious transient at the first sample
        self.derivative = if !self.started || g.derivative_filter <= 0.0 {
            raw
        } else {
            self.derivative + dt / (g.derivative_filter + dt) * (raw - self.derivative)
        };
        self.started = true;
        let unlimited = g.kp * error + self.integral + self.derivative;
        let limited = unlimited.clamp(-self.output_limit, self.output_limit);
        let increment = g.ki * error * dt;
        match self.anti_windup {
            AntiWindup::ConditionalIntegration => {
                let excess = unlimited - limited;
                if excess == 0.0 || increment * excess < 0.0 {
                    self.integral += increment;
                }
            }
            AntiWindup::BackCalculation { tracking_time } => {
                self.integral += increment + (limited - unlimited) / tracking_time * dt;
            }
        }
        limited
    }
}
