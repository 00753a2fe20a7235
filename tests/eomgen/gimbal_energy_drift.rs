//! Energy drift of every integrator on the conservative gimbal (generated code, no friction, no
//! drivetrain, no input, fixed base): over a fixed horizon a method of order p has an energy
//! error O(h^p), so halving h divides the drift by about 2^p. The absolute levels asserted are
//! those measured when the test was written, with a margin of about 3.

use eomgen_generated::gimbal_fixed::GimbalFixed;
use eomgen_runtime::integrate::problems::UnforcedMechanism;
use eomgen_runtime::integrate::{
    AdaptiveOptions, Integrator, IntervalSettings, Method, Stats, Unswitched,
};
use eomgen_runtime::{BaseMotion, Emitted};

/// A large motion of all four joints: the frames swing through ±0.6 rad, the rotors spin.
const X0: [f64; 8] = [0.2, 1.0, -0.3, 0.5, 1.5, 30.0, -2.0, 20.0];
const HORIZON: f64 = 2.0;

/// Largest |E(t) − E(0)| over the horizon, and the energy scale E(0).
fn drift(method: Method, h: f64) -> (f64, f64) {
    let mut sys = Unswitched(UnforcedMechanism::new(
        Emitted::<_, 4>(GimbalFixed),
        BaseMotion::FIXED,
    ));
    let mut probe = UnforcedMechanism::new(Emitted::<_, 4>(GimbalFixed), BaseMotion::FIXED);
    let mut x = X0.to_vec();
    let e0 = probe.energy(&x);
    let mut integrator = Integrator::new(method, x.len(), 0).unwrap();
    let mut worst: f64 = 0.0;
    integrator
        .integrate(
            &mut sys,
            IntervalSettings::new(0.0, HORIZON, h),
            &mut x,
            &mut Stats::default(),
            |step| {
                let x = step.x;
                worst = worst.max((probe.energy(x) - e0).abs());
            },
        )
        .unwrap();
    (worst, e0.abs())
}

#[test]
fn energy_drift_of_each_method_on_the_conservative_gimbal() {
    // (method, h, order p, bound on the drift relative to E(0)); measured at h: 4.5e-4, 2.3e-4,
    // 6.5e-7, 3.8e-9, 7.4e-11 with observed orders 1.00, 1.00, 1.97, 4.30, 10.56
    for (method, h, p, bound) in [
        (Method::Euler, 1e-4, 1.0, 1.5e-3),
        (Method::ConstantAcceleration, 1e-4, 1.0, 7e-4),
        (Method::Heun, 2e-3, 2.0, 2e-6),
        (Method::Rk4, 1e-2, 4.0, 1.2e-8),
        (Method::Rk10, 0.08, 10.0, 2.5e-10),
    ] {
        let (d1, e0) = drift(method.clone(), h);
        let (d2, _) = drift(method.clone(), h / 2.0);
        let observed = (d1 / d2).log2();
        eprintln!(
            "{}: relative drift {:.3e} (h = {h}), {:.3e} (h/2), order {observed:.2}",
            method.name(),
            d1 / e0,
            d2 / e0
        );
        assert!(
            d1 / e0 < bound,
            "{}: relative drift {:e} over {bound:e}",
            method.name(),
            d1 / e0
        );
        assert!(
            (observed - p).abs() < 0.35 * p.max(1.0),
            "{}: drift order {observed:.2}, expected {p}",
            method.name()
        );
    }
    // measured 2.4e-11
    let (d, e0) = drift(
        Method::DormandPrince5(AdaptiveOptions::uniform(1e-10, 1e-10)),
        1e-3,
    );
    eprintln!("dopri5 (tol 1e-10): relative drift {:.3e}", d / e0);
    assert!(d / e0 < 1e-9, "dopri5 relative drift {:e}", d / e0);
}
