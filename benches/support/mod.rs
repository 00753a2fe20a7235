//! Inputs shared by the benches (`dynamics.rs`, criterion; `interleaved.rs`, the paired-ratio
//! harness): deterministic states with a ship-like moving base, the gimbal's drivetrain and its
//! states near gear contact. Everything is drawn before timing.

#![allow(dead_code)] // each bench binary uses its own subset

use std::path::PathBuf;

use eomgen_codegen::ir::IrFile;
use eomgen_generated as generated;
use eomgen_runtime::drivetrain::DriveSystem;
use eomgen_runtime::{BaseMotion, BaseMotionSource, Emitted, Model, NoTorque};

/// Number of distinct states cycled through in each bench.
pub const STATES: usize = 16;

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn model(name: &str) -> Model {
    let path = root().join("models").join(format!("{name}.toml"));
    Model::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

pub fn ir(module: &str) -> IrFile {
    let path = root().join("generated/ir").join(format!("{module}.json"));
    IrFile::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// splitmix64: deterministic draws without depending on a random crate's API.
pub struct Draw(pub u64);

impl Draw {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        lo + (hi - lo) * ((z >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// One input of `mass_matrix_and_bias`: coordinates, rates, a moving base.
#[derive(Clone, Copy)]
pub struct State<const N: usize> {
    pub q: [f64; N],
    pub qd: [f64; N],
    pub base: BaseMotion,
    pub base_array: [f64; 15],
}

pub fn states<const N: usize>(seed: u64) -> Vec<State<N>> {
    let mut d = Draw(seed);
    (0..STATES)
        .map(|_| {
            let q = std::array::from_fn(|_| d.uniform(-3.0, 3.0));
            let qd = std::array::from_fn(|_| d.uniform(-2.0, 2.0));
            // a ship-like moving base: angles of a few degrees, their rates and accelerations,
            // forward speed and heave of point a
            let base_array: [f64; 15] = std::array::from_fn(|k| match k {
                0..3 => d.uniform(-0.1, 0.1),
                3..9 => d.uniform(-0.3, 0.3),
                9..12 => d.uniform(-4.0, 4.0),
                _ => d.uniform(-2.0, 2.0),
            });
            State {
                q,
                qd,
                base: BaseMotion::from_array(&base_array),
                base_array,
            }
        })
        .collect()
}

/// A ship-like base motion (the shape of `scenarios/gimbal_ship_los.toml`'s: sines on the three
/// angles, forward speed, heave), evaluated per right-hand-side call like a scenario profile.
pub struct ShipBase;

impl BaseMotionSource for ShipBase {
    fn base_motion(&self, t: f64) -> BaseMotion {
        use std::f64::consts::TAU;
        let sine = |amplitude_deg: f64, hz: f64, phase: f64| {
            let (a, w) = (amplitude_deg.to_radians(), TAU * hz);
            let (s, c) = (w * t + phase).sin_cos();
            [a * s, a * w * c, -a * w * w * s]
        };
        let (d, p, g) = (
            sine(3.0, 0.125, 0.0),
            sine(1.5, 0.08, TAU / 4.0),
            sine(5.0, 0.1, 0.0),
        );
        let heave_w = TAU * 0.11;
        let (hs, hc) = (heave_w * t).sin_cos();
        BaseMotion {
            angles: [d[0], p[0], g[0]],
            rates: [d[1], p[1], g[1]],
            accelerations: [d[2], p[2], g[2]],
            velocity: [4.0, 0.0, 0.6 * heave_w * hc],
            acceleration: [0.0, 0.0, -0.6 * heave_w * heave_w * hs],
        }
    }
}

pub type GimbalDrive = DriveSystem<Emitted<generated::gimbal::Gimbal, { generated::gimbal::DOF }>>;

/// The gimbal on generated code with its full drivetrain, fixed voltages.
pub fn gimbal_drive() -> GimbalDrive {
    let m = model("gimbal");
    let dynamics = Emitted(generated::gimbal::Gimbal {
        params: generated::gimbal::Params::default(),
    });
    let mut system = DriveSystem::from_model(
        &m,
        &m.default_values(),
        dynamics,
        Box::new(ShipBase),
        Box::new(NoTorque),
    )
    .unwrap();
    system.set_voltages(&[3.0, -2.0]);
    system
}

/// Drivetrain states `[q, q̇, i, θ_b]` near gear contact; rotor rates below `ω_min = 0.05` rad/s
/// if `stuck` (both rotors then in the stuck set), well above it otherwise.
pub fn drive_states(system: &GimbalDrive, stuck: bool, seed: u64) -> Vec<Vec<f64>> {
    let mut d = Draw(seed);
    (0..STATES)
        .map(|_| {
            let (alpha, beta) = (d.uniform(-0.5, 0.5), d.uniform(-0.5, 0.5));
            // rotor = N · load (N = 40) plus a deflection of the order of the backlash
            let q = [
                alpha,
                40.0 * alpha + d.uniform(-0.05, 0.05),
                beta,
                40.0 * beta + d.uniform(-0.05, 0.05),
            ];
            let rotor_rate = |d: &mut Draw| {
                if stuck {
                    d.uniform(-0.04, 0.04)
                } else {
                    d.uniform(1.0, 20.0)
                }
            };
            let qd = [
                d.uniform(-0.5, 0.5),
                rotor_rate(&mut d),
                d.uniform(-0.5, 0.5),
                rotor_rate(&mut d),
            ];
            let mut x = system.initial_state(&q, &qd);
            x[8] = d.uniform(-1.0, 1.0);
            x[9] = d.uniform(-1.0, 1.0);
            x
        })
        .collect()
}
