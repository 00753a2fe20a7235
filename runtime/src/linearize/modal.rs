//! Poles of a linear model: eigenvalues of `A` with natural frequency and damping ratio, each
//! pole's participation factors (which states it lives in), and the poles that carry a name:
//! each motor's electrical pole and each gear's resonance (docs/linearize.md, "Poles").

use nalgebra::{Complex, DMatrix};

use super::LinearModel;
use crate::drivetrain::StateLayout;
use crate::model::Drivetrain;

/// One eigenvalue `λ` of `A`.
#[derive(Clone, Debug, PartialEq)]
pub struct Pole {
    pub value: Complex<f64>,
    /// `ω_n = |λ|`, rad/s.
    pub natural_frequency: f64,
    /// `ζ = −Re λ / |λ|`; `None` for `λ = 0`.
    pub damping_ratio: Option<f64>,
    /// Per state: `|wᵢ vᵢ| / Σ |wⱼ vⱼ|` with `v`, `w` the right and left eigenvectors
    /// (scale-free: a current and an angle compare).
    pub participation: Vec<f64>,
}

/// A pole that the report names.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedPole {
    /// `electrical pole of motor M`, `resonance of gear g`.
    pub name: String,
    /// Index into the poles.
    pub pole: usize,
}

/// The eigenvalues of `a`, sorted by natural frequency (then by imaginary part), with their
/// participation factors.
pub fn poles(a: &DMatrix<f64>) -> Vec<Pole> {
    let mut values: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    values.sort_by(|x, y| x.norm().total_cmp(&y.norm()).then(x.im.total_cmp(&y.im)));
    values
        .into_iter()
        .map(|value| {
            let natural_frequency = value.norm();
            let damping_ratio = (natural_frequency > 0.0).then(|| -value.re / natural_frequency);
            Pole {
                value,
                natural_frequency,
                damping_ratio,
                participation: participation(a, value),
            }
        })
        .collect()
}

/// Participation factors of the eigenvalue `λ`: the right and left null vectors of `A − λI`
/// from its singular value decomposition (the smallest singular value's vectors).
fn participation(a: &DMatrix<f64>, lambda: Complex<f64>) -> Vec<f64> {
    let n = a.nrows();
    let shifted = DMatrix::from_fn(n, n, |i, j| {
        Complex::new(a[(i, j)], 0.0)
            - if i == j {
                lambda
            } else {
                Complex::new(0.0, 0.0)
            }
    });
    let svd = shifted.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return vec![0.0; n];
    };
    let k = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))
        .map_or(0, |(k, _)| k);
    // right eigenvector v = conj(row k of Vᴴ), left eigenvector w = column k of U
    let p: Vec<f64> = (0..n)
        .map(|i| (u[(i, k)].conj() * v_t[(k, i)].conj()).norm())
        .collect();
    let total: f64 = p.iter().sum();
    p.into_iter()
        .map(|x| x / total.max(f64::MIN_POSITIVE))
        .collect()
}

/// The electrical pole of each motor (the pole with the largest participation of its current)
/// and the resonance of each gear (among the oscillatory poles, `Im λ > 0`, the one with the
/// largest participation of the gear's rotor and load angles and rates), each pole named once.
pub fn named_poles(model: &LinearModel, drivetrain: &Drivetrain, poles: &[Pole]) -> Vec<NamedPole> {
    let state = |name: &str| model.state_names.iter().position(|s| s == name);
    let mut taken = vec![false; poles.len()];
    let mut named = Vec::new();
    let mut pick = |label: String, states: &[usize], oscillatory: bool, named: &mut Vec<_>| {
        let best = (0..poles.len())
            .filter(|&k| !taken[k] && (!oscillatory || poles[k].value.im > 0.0))
            .map(|k| {
                (
                    k,
                    states
                        .iter()
                        .map(|&s| poles[k].participation[s])
                        .sum::<f64>(),
                )
            })
            .filter(|&(_, p)| p > 0.0)
            .max_by(|x, y| x.1.total_cmp(&y.1));
        if let Some((k, _)) = best {
            taken[k] = true;
            named.push(NamedPole {
                name: label,
                pole: k,
            });
        }
    };
    for motor in &drivetrain.motors {
        if let Some(s) = state(&format!("i_{}", motor.name)) {
            pick(
                format!("electrical pole of motor {}", motor.name),
                &[s],
                false,
                &mut named,
            );
        }
    }
    let (motors, gears) = (drivetrain.motors.len(), drivetrain.gears.len());
    let n = (model.state_names.len() - motors - gears) / 2;
    let layout = StateLayout::new(n, motors, gears);
    for gear in &drivetrain.gears {
        let states = [
            layout.position(gear.rotor),
            layout.rate(gear.rotor),
            layout.position(gear.load),
            layout.rate(gear.load),
        ];
        pick(
            format!("resonance of gear {}", gear.name),
            &states,
            true,
            &mut named,
        );
    }
    named
}

/// `√(k_s (1/(N² J_rr) + 1/J_ll))`, rad/s: the undamped two-inertia frequency of a gear from
/// the diagonal of `J` (rotor and load each alone on the shaft spring), the reference the
/// resonance is compared with.
pub fn two_inertia_frequency(drivetrain: &Drivetrain, mass_matrix: &DMatrix<f64>) -> Vec<f64> {
    drivetrain
        .gears
        .iter()
        .map(|g| {
            let (jr, jl) = (
                mass_matrix[(g.rotor, g.rotor)],
                mass_matrix[(g.load, g.load)],
            );
            (g.stiffness * (1.0 / (g.ratio * g.ratio * jr) + 1.0 / jl)).sqrt()
        })
        .collect()
}
