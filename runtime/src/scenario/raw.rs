//! The scenario file format as written (`docs/scenario-format.md`): one struct per table, every
//! key known (`deny_unknown_fields`), numbers finite ([`Number`]). Tables keyed by names of the
//! model (`[initial]`, `[base_motion]`, `[control.pid]`, …) are maps in file order; the resolve
//! functions of [`super::parse`] check those names, the ranges and the cross references.

use indexmap::IndexMap;
use serde::Deserialize;
use serde::de::{self, MapAccess, Visitor};

use crate::drivetrain::AccelerationRoute;
use crate::input::{Number, Whole};
use crate::integrate::{Method, SwitchingPolicy};
use crate::names::Backend;

/// Entries keyed by a name of the model, in file order.
pub(super) type Named<T> = IndexMap<String, T>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScenario {
    #[serde(default)]
    pub description: String,
    pub model: String,
    #[serde(default, deserialize_with = "Backend::deserialize_simulation")]
    pub backend: Backend,
    pub duration: Number,
    #[serde(default)]
    pub parameters: Named<Number>,
    #[serde(default)]
    pub drivetrain: RawDrivetrain,
    #[serde(default)]
    pub initial: Named<Number>,
    #[serde(default)]
    pub base_motion: Named<RawProfile>,
    #[serde(default)]
    pub disturbances: Named<RawProfile>,
    /// `[end_loads.POINT]`: `force_x … moment_z = profile` per load point of the model.
    #[serde(default)]
    pub end_loads: Named<Named<RawProfile>>,
    /// `[joint_control.COORD]`: a torque law toward a trajectory per joint.
    #[serde(default)]
    pub joint_control: Named<RawJointControl>,
    pub control: Option<RawControl>,
    pub integrator: RawIntegrator,
    pub output: Option<RawOutput>,
}

/// `[drivetrain]`: overrides of the model's drivetrain entries, `KIND.NAME.field = number`, by
/// name (motors, gears) or joint (friction, springs); the model's parser checks the fields.
#[derive(Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDrivetrain {
    #[serde(default)]
    pub motors: Named<Named<Number>>,
    #[serde(default)]
    pub gears: Named<Named<Number>>,
    #[serde(default)]
    pub friction: Named<Named<Number>>,
    #[serde(default)]
    pub springs: Named<Named<Number>>,
}

/// A signal of time: a number, or a table with a `kind` and that kind's fields.
pub(super) enum RawProfile {
    Number(f64),
    Table(Box<RawProfileTable>),
}

/// Every field any kind of profile takes; [`super::resolve_profiles`] checks that a table gives
/// only the fields of its kind.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawProfileTable {
    pub kind: String,
    pub value: Option<Number>,
    pub before: Option<Number>,
    pub after: Option<Number>,
    pub time: Option<Number>,
    pub from: Option<Number>,
    pub to: Option<Number>,
    pub start: Option<Number>,
    pub end: Option<Number>,
    pub amplitude: Option<Number>,
    pub frequency: Option<Number>,
    pub phase: Option<Number>,
    pub phase_deg: Option<Number>,
    pub offset: Option<Number>,
    pub rate: Option<Number>,
    pub terms: Option<Vec<RawSineTerm>>,
    pub file: Option<String>,
    pub column: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSineTerm {
    pub amplitude: Number,
    pub frequency: Number,
    pub phase: Option<Number>,
    pub phase_deg: Option<Number>,
}

/// What a profile written as neither a number nor a table is told.
const PROFILE_EXPECTED: &str = "a number or a profile table { kind = \"constant\" | \"step\" | \
                                \"ramp\" | \"sine\" | \"sines\" | \"table\", ... }";

impl<'de> Deserialize<'de> for RawProfile {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<RawProfile, D::Error> {
        struct ProfileVisitor;
        impl<'de> Visitor<'de> for ProfileVisitor {
            type Value = RawProfile;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(PROFILE_EXPECTED)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawProfile, E> {
                Ok(RawProfile::Number(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<RawProfile, E> {
                Ok(RawProfile::Number(v as f64))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawProfile, E> {
                if v.is_finite() {
                    Ok(RawProfile::Number(v))
                } else {
                    Err(E::custom("must be a finite number"))
                }
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<RawProfile, A::Error> {
                let table =
                    RawProfileTable::deserialize(de::value::MapAccessDeserializer::new(map))?;
                Ok(RawProfile::Table(Box::new(table)))
            }
        }
        d.deserialize_any(ProfileVisitor)
    }
}

/// `[control]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawControl {
    pub period: Number,
    pub delay: Option<Whole>,
    #[serde(default)]
    pub initial_voltage: Named<Number>,
    #[serde(default)]
    pub open_loop: Named<RawProfile>,
    #[serde(default)]
    pub pid: Named<RawPid>,
}

/// `[control.pid.COORD]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPid {
    pub kp: Number,
    pub ki: Option<Number>,
    pub kd: Option<Number>,
    pub derivative_filter: Option<Number>,
    pub reference: Option<RawProfile>,
    pub reference_deg: Option<RawProfile>,
    pub output_limit: Option<Number>,
    #[serde(default)]
    pub anti_windup: RawAntiWindup,
    pub tracking_time: Option<Number>,
}

/// `[joint_control.COORD]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawJointControl {
    pub kp: Number,
    pub kd: Option<Number>,
    pub feedforward: Option<Number>,
    pub torque_limit: Option<Number>,
    pub reference: Option<RawProfile>,
    pub reference_deg: Option<RawProfile>,
}

#[derive(Clone, Copy, Default, Deserialize, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum RawAntiWindup {
    #[default]
    Conditional,
    BackCalculation,
}

/// `[integrator]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIntegrator {
    #[serde(default = "default_method")]
    pub method: Method,
    pub step: Number,
    pub relative_tolerance: Option<Number>,
    pub absolute_tolerance: Option<Number>,
    #[serde(default)]
    pub switching: SwitchingPolicy,
    #[serde(default)]
    pub accelerations: AccelerationRoute,
}

/// `[integrator] method` when not given: RK4.
fn default_method() -> Method {
    Method::Rk4
}

/// `[output]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOutput {
    pub decimation: Option<Whole>,
    pub interval: Option<Number>,
}
