//! The model file format as written (`docs/model-format.md`): one struct per table, every key
//! known (`deny_unknown_fields`). Numeric fields stay TOML values here (a number or a parameter
//! name); the resolve functions of the parent module check them and name the parameters.

use serde::Deserialize;
use toml::{Table, Value};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawModel {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub strategy: Option<String>,
    #[serde(default)]
    pub derivatives: bool,
    /// `name = number`, in file order.
    #[serde(default)]
    pub parameters: Table,
    pub base: RawBase,
    #[serde(default)]
    pub bodies: Vec<RawBody>,
    #[serde(default)]
    pub motors: Vec<RawMotor>,
    #[serde(default)]
    pub gears: Vec<RawGear>,
    #[serde(default)]
    pub friction: Vec<RawFriction>,
    #[serde(default)]
    pub springs: Vec<RawSpring>,
    #[serde(default)]
    pub load_points: Vec<RawLoadPoint>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBase {
    pub sequence: Option<Value>,
    pub angles: Option<Value>,
    pub gravity: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBody {
    pub name: String,
    pub parent: String,
    #[serde(default)]
    pub massless: bool,
    pub mass: Option<Value>,
    pub com: Option<Value>,
    pub inertia: Option<RawInertia>,
    pub joint: RawJoint,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawInertia {
    pub xx: Option<Value>,
    pub yy: Option<Value>,
    pub zz: Option<Value>,
    pub xy: Option<Value>,
    pub xz: Option<Value>,
    pub yz: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawJoint {
    /// `"revolute"` (default), `"prismatic"` or `"fixed"`.
    #[serde(rename = "type")]
    pub kind: Option<String>,
    /// Required unless fixed (checked by the resolver, which names the joint type).
    pub coordinate: Option<String>,
    pub axis: Option<Value>,
    pub origin: Option<Value>,
    /// `{ rpy = [r, p, y] }` or `{ quaternion = [w, x, y, z] }`, read by the resolver.
    pub rotation: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMotor {
    pub name: String,
    pub joint: String,
    pub resistance: Value,
    pub inductance: Value,
    pub torque_constant: Value,
    pub back_emf_constant: Value,
    pub current_limit: Option<Value>,
    pub voltage_limit: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGear {
    pub name: String,
    pub rotor: String,
    pub load: String,
    pub ratio: Value,
    pub stiffness: Value,
    pub damping: Option<Value>,
    pub backlash: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFriction {
    pub joint: String,
    pub viscous: Option<Value>,
    pub dynamic: Option<Value>,
    pub static_max: Option<Value>,
    pub stick_velocity: Option<Value>,
    pub numerical_damping: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpring {
    pub joint: String,
    pub stiffness: Value,
    pub rest: Option<Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLoadPoint {
    pub name: String,
    pub body: String,
    pub position: Option<Value>,
}
