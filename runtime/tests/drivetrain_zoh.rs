//! Zero-order hold with delay (section 2.5 (i)-(v)) and the control-period check.

mod drivetrain_support;

use drivetrain_support::*;
use eomgen_runtime::drivetrain::{ZeroOrderHold, steps_per_control_period};
use eomgen_runtime::model::Drivetrain;

#[test]
fn hold_returns_the_output_of_delay_periods_earlier() {
    // controller output at sample k: y_k = 1 + k; with one period of delay the voltage applied on
    // [t_k, t_k + Δt) is y_{k−1}, and 0 on the first period
    let mut zoh = ZeroOrderHold::thesis(1);
    for k in 0..5 {
        let applied = zoh.push(&[1.0 + k as f64])[0];
        assert_eq!(applied, if k == 0 { 0.0 } else { k as f64 });
    }
    let mut zoh = ZeroOrderHold::new(2, 2, &[0.5, -0.5]);
    let got: Vec<Vec<f64>> = (0..4)
        .map(|k| zoh.push(&[k as f64, -(k as f64)]).to_vec())
        .collect();
    assert_eq!(
        got,
        vec![
            vec![0.5, -0.5],
            vec![0.5, -0.5],
            vec![0.0, 0.0],
            vec![1.0, -1.0]
        ]
    );
    let mut zoh = ZeroOrderHold::new(1, 0, &[0.0]);
    assert_eq!(zoh.push(&[3.0]), &[3.0]);
}

/// A motor with k_fcm = 0 on a joint: `L di/dt = u − R i` is exact per period with u held:
/// `i_{k+1} = u_k/R + (i_k − u_k/R) e^{−R Δt/L}`. The controller computes `y_k = 1 + k` volts at
/// t_k; under the thesis's hold `u_k = y_{k−1}` (`u_0 = 0`). The integrated currents at the sample
/// instants must follow this delayed recursion, and not the undelayed one (`u_k = y_k`).
#[test]
fn one_period_delay_is_exact_at_the_sample_instants() {
    let mut m = motor(0, None);
    m.back_emf_constant = 0.0;
    let (r, l) = (m.resistance, m.inductance);
    let mut sys = system(
        ConstantMassMatrix::diagonal(&[1e-3]),
        Drivetrain {
            motors: vec![m],
            ..Default::default()
        },
        no_torque(),
    );
    let (period, h) = (1e-3, 1e-5);
    let steps = steps_per_control_period(period, h).unwrap();
    assert_eq!(steps, 100);
    let mut zoh = ZeroOrderHold::thesis(1);
    let mut x = sys.initial_state(&[0.0], &[0.0]);
    let decay = (-r * period / l).exp();
    let (mut delayed, mut undelayed) = (0.0_f64, 0.0_f64);
    let mut rk = Rk4::new(x.len());
    for k in 0..20 {
        assert!(
            (x[2] - delayed).abs() < 1e-9,
            "i(t_{k}) = {} vs delayed recursion {delayed}",
            x[2]
        );
        if k > 1 {
            assert!(
                (x[2] - undelayed).abs() > 1e-2,
                "indistinguishable from no delay at k = {k}"
            );
        }
        let y = 1.0 + k as f64;
        let u = zoh.push(&[y])[0];
        sys.set_voltages(&[u]);
        for s in 0..steps {
            let t = (k * steps + s) as f64 * h;
            eomgen_runtime::SwitchedSystem::update_modes(&mut sys, t, &mut x);
            rk.step(&mut sys, t, &mut x, h).unwrap();
        }
        delayed = u / r + (delayed - u / r) * decay;
        undelayed = y / r + (undelayed - y / r) * decay;
    }
}

#[test]
fn control_period_must_be_a_whole_number_of_steps() {
    assert_eq!(steps_per_control_period(0.01, 0.001).unwrap(), 10);
    let e = steps_per_control_period(1e-3, 3e-4)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("0.001") && e.contains("0.0003") && e.contains("not a whole number"),
        "{e}"
    );
    let e = steps_per_control_period(1e-3, 2e-3)
        .unwrap_err()
        .to_string();
    assert!(e.contains("larger than the control period"), "{e}");
    assert!(steps_per_control_period(f64::NAN, 1e-3).is_err());
}
