//! Model files (`models/*.toml`): parsing, validation, and the numeric tree they describe.
//!
//! The format is documented in `docs/model-format.md`. A [`Model`] keeps every numeric field
//! symbolic ([`Scalar`]: a literal or a parameter), so that one file serves the parametric code,
//! the fixed code and Newton-Euler at any parameter values; [`Model::mechanism`] and
//! [`Model::drivetrain`] resolve it to numbers and check the physics.
//!
//! Architecture invariant: this module shares no code with the Python deriver; the two parse the
//! same format independently and the tests hold them to the same answers.

use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use sha2::{Digest, Sha256};
use toml::Table;

mod numeric;
mod parse;
mod raw;

pub use crate::input::InputError;
pub use parse::{STRATEGIES, is_reserved, rpy_matrix};

/// A numeric field of a model: a literal (folded into generated code) or a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scalar {
    /// A number written in the file.
    Literal(f64),
    /// Index into [`Model::parameters`].
    Parameter(usize),
}

/// A named parameter with its default value.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    pub name: String,
    pub default: f64,
}

/// The base body 0 and its prescribed motion.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseSpec {
    /// Axes (0 = x, 1 = y, 2 = z) of `ᴳT⁰ = R_{s1}(a1) R_{s2}(a2) R_{s3}(a3)`, (2.11).
    pub sequence: [usize; 3],
    /// Names of `a1, a2, a3` (the thesis: δ, ψ, γ).
    pub angles: [String; 3],
    /// `g`, m/s².
    pub gravity: Scalar,
}

/// How a body moves relative to its parent (`joint.type`, docs/model-format.md "Joints").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// Turns by the coordinate (rad) about the axis.
    Revolute,
    /// Slides by the coordinate (m) along the axis.
    Prismatic,
    /// No coordinate: welded to the parent (merged into the nearest moving ancestor by
    /// [`Model::mechanism`]).
    Fixed,
}

impl JointType {
    /// The name in model files.
    pub fn name(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
        }
    }
}

/// One body of the tree, as written (symbolic).
#[derive(Clone, Debug, PartialEq)]
pub struct BodySpec {
    pub name: String,
    /// `None` for a child of the base, else the index of a body listed earlier.
    pub parent: Option<usize>,
    /// A massless frame has mass, centre of mass and inertia all zero.
    pub massless: bool,
    pub mass: Scalar,
    /// Centre of mass in the body frame.
    pub com: [Scalar; 3],
    /// Inertia about the centre of mass, body frame: `xx, yy, zz, xy, xz, yz`.
    pub inertia: [Scalar; 6],
    /// The joint coordinate's name (`None` for a fixed joint).
    pub coordinate: Option<String>,
    pub joint_type: JointType,
    /// Unit joint axis in the joint frame (= the child frame's components); zero if fixed.
    pub axis: [f64; 3],
    /// Joint point in parent-frame components.
    pub origin: [Scalar; 3],
    /// `ᵖR_joint` (joint-frame components to parent-frame components), rows; `None`: identity.
    pub rotation: Option<[[f64; 3]; 3]>,
}

impl BodySpec {
    /// The joint axis in the parent's frame, `ᵖR_joint e`.
    pub fn axis_in_parent(&self) -> [f64; 3] {
        match &self.rotation {
            None => self.axis,
            Some(r) => std::array::from_fn(|i| (0..3).map(|j| r[i][j] * self.axis[j]).sum()),
        }
    }
}

/// A DC motor, (2.59)-(2.69), (2.142)-(2.145).
#[derive(Clone, Debug, PartialEq)]
pub struct MotorSpec {
    pub name: String,
    pub joint: usize,
    pub resistance: Scalar,
    pub inductance: Scalar,
    pub torque_constant: Scalar,
    pub back_emf_constant: Scalar,
    pub current_limit: Option<Scalar>,
    pub voltage_limit: Option<Scalar>,
}

/// A flexible gear with damping and backlash, (2.74)-(2.93).
#[derive(Clone, Debug, PartialEq)]
pub struct GearSpec {
    pub name: String,
    pub rotor: usize,
    pub load: usize,
    pub ratio: Scalar,
    pub stiffness: Scalar,
    pub damping: Scalar,
    pub backlash: Scalar,
}

/// Viscous and dry friction on one joint, (2.94)-(2.106).
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionSpec {
    pub joint: usize,
    pub viscous: Scalar,
    pub dynamic: Scalar,
    pub static_max: Scalar,
    pub stick_velocity: Option<Scalar>,
    pub numerical_damping: Scalar,
}

/// An elastic joint, flexible-manipulator paper (4.5).
#[derive(Clone, Debug, PartialEq)]
pub struct SpringSpec {
    pub joint: usize,
    pub stiffness: Scalar,
    pub rest: Scalar,
}

/// A point of a body where a scenario may apply an external force and moment (`[[load_points]]`,
/// docs/model-format.md; the flexible-manipulator paper's terminal frame, (1.18)).
#[derive(Clone, Debug, PartialEq)]
pub struct LoadPointSpec {
    pub name: String,
    /// Index of the body (= of its coordinate).
    pub body: usize,
    /// The point in the body frame, from the body-frame origin, m.
    pub position: [Scalar; 3],
}

/// A parsed and validated model file.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub description: String,
    /// Derivation route asked of the deriver: `lagrange`, `newton-euler` or `auto`.
    pub strategy: String,
    /// Whether the deriver also emits the exact first derivatives of `f` and `J a`
    /// (`derivatives = true`, `docs/model-format.md`); the runtime only records it.
    pub derivatives: bool,
    /// The file as given (used in every error message).
    pub source: PathBuf,
    /// Hex SHA-256 of the file's bytes (the generated code records it).
    pub sha256: String,
    pub parameters: Vec<Parameter>,
    pub base: BaseSpec,
    pub bodies: Vec<BodySpec>,
    pub motors: Vec<MotorSpec>,
    pub gears: Vec<GearSpec>,
    pub friction: Vec<FrictionSpec>,
    pub springs: Vec<SpringSpec>,
    /// Where scenarios may apply external loads (`[[load_points]]`), in file order.
    pub load_points: Vec<LoadPointSpec>,
}

/// A rigid body with numbers: the numeric tree that Newton-Euler walks, one body per
/// coordinate (fixed joints merged away, [`Model::mechanism`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    pub name: String,
    pub parent: Option<usize>,
    /// [`JointType::Revolute`] or [`JointType::Prismatic`].
    pub joint: JointType,
    /// Unit joint axis, joint-frame (= body-frame) components.
    pub axis: Vector3<f64>,
    /// Joint point in the parent frame, m.
    pub origin: Vector3<f64>,
    /// `ᵖR_joint`: the fixed rotation of the joint frame (parent-frame components of its axes),
    /// applied before the joint's motion; `None`: the identity.
    pub rotation: Option<Matrix3<f64>>,
    /// kg (0 for a massless frame).
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass in the body frame, kg m².
    pub inertia: Matrix3<f64>,
}

/// The mechanism at given parameter values.
#[derive(Clone, Debug, PartialEq)]
pub struct Mechanism {
    pub gravity: f64,
    pub base_sequence: [usize; 3],
    pub bodies: Vec<RigidBody>,
    /// The load points with numbers, in file order.
    pub load_points: Vec<LoadPoint>,
    /// The frames of the bodies on fixed joints (welded away from `bodies`), in file order.
    pub frames: Vec<WeldedFrame>,
}

/// The frame of a body on a fixed joint, placed on the moving body it was merged into.
#[derive(Clone, Debug, PartialEq)]
pub struct WeldedFrame {
    pub name: String,
    /// The moving body (index into [`Mechanism::bodies`]); `None`: welded to the base.
    pub body: Option<usize>,
    /// The frame's axes in that body's frame (in frame 0 for the base).
    pub rotation: Matrix3<f64>,
    /// The frame's origin in that body's frame, m (from point a for the base).
    pub origin: Vector3<f64>,
}

/// A load point with numbers; see [`LoadPointSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct LoadPoint {
    pub name: String,
    /// Index of the body it belongs to.
    pub body: usize,
    /// The point in the body frame, m.
    pub position: Vector3<f64>,
}

/// DC motor with numbers; see [`MotorSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Motor {
    pub name: String,
    /// Coordinate index of the rotor.
    pub joint: usize,
    /// `R`, Ω.
    pub resistance: f64,
    /// `L`, H.
    pub inductance: f64,
    /// `k_torque`, N m/A (2.59).
    pub torque_constant: f64,
    /// `k_fcm`, V s/rad (2.61).
    pub back_emf_constant: f64,
    /// `i_L`, A (2.63); `None`: no limiter.
    pub current_limit: Option<f64>,
    /// `u_max`, V (2.142); `None`: no saturation.
    pub voltage_limit: Option<f64>,
}

/// Gear with numbers; see [`GearSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Gear {
    pub name: String,
    pub rotor: usize,
    pub load: usize,
    /// `N = θ_rotor / θ_load` (2.74).
    pub ratio: f64,
    /// `k_s`, N m/rad (2.77).
    pub stiffness: f64,
    /// `c_s`, N m s/rad (2.77).
    pub damping: f64,
    /// `η`, rad (2.81).
    pub backlash: f64,
}

/// Friction on one joint with numbers; see [`FrictionSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct JointFriction {
    pub joint: usize,
    /// `c`, N m s/rad (2.94).
    pub viscous: f64,
    /// `T_din`, N m (2.98).
    pub dynamic: f64,
    /// `T_max`, N m (2.99); 0: no dry friction.
    pub static_max: f64,
    /// `ω_min`, rad/s (section 2.4.4); 0 when the joint has no dry friction.
    pub stick_velocity: f64,
    /// `μ` (2.104).
    pub numerical_damping: f64,
}

/// Elastic joint with numbers; see [`SpringSpec`].
#[derive(Clone, Debug, PartialEq)]
pub struct Spring {
    pub joint: usize,
    /// `k`, N m/rad.
    pub stiffness: f64,
    /// rad.
    pub rest: f64,
}

/// The drivetrain at given parameter values.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Drivetrain {
    pub motors: Vec<Motor>,
    pub gears: Vec<Gear>,
    pub friction: Vec<JointFriction>,
    pub springs: Vec<Spring>,
}

const DEFAULT_NUMERICAL_DAMPING: f64 = 0.5;
const TRIANGLE_SLACK: f64 = 1e-9;

impl Model {
    /// Reads, parses and validates a model file (parameters at their defaults).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Model, InputError> {
        let path = path.as_ref();
        let text = crate::input::read_input_text(path)?;
        Model::from_toml_str(&text, path)
    }

    /// Parses and validates model text; `path` is used in messages and recorded as the source.
    pub fn from_toml_str(text: &str, path: impl AsRef<Path>) -> Result<Model, InputError> {
        let path = path.as_ref();
        let table = Model::parse_document(text, path)?;
        Model::from_document(table, path, sha256_hex(text.as_bytes()))
            .map_err(|e| e.located_in(&path.display().to_string(), text))
    }

    /// The TOML document of model text, or its syntax error.
    pub(crate) fn parse_document(text: &str, path: &Path) -> Result<Table, InputError> {
        text.parse().map_err(|e: toml::de::Error| {
            let mut error = InputError::new(
                path.display().to_string(),
                "(syntax)",
                "-",
                e.to_string().trim().replace('\n', " "),
            );
            error.location = e
                .span()
                .map(|span| crate::input::location_of(text, span.start));
            error
        })
    }

    /// Builds and validates a model from its TOML document; `sha256` is recorded as its hash.
    pub(crate) fn from_document(
        table: Table,
        path: &Path,
        sha256: String,
    ) -> Result<Model, InputError> {
        let mut model = parse::model(table, &path.display().to_string())?;
        model.source = path.to_path_buf();
        model.sha256 = sha256;
        let values = model.default_values();
        model.mechanism(&values)?;
        model.drivetrain(&values)?;
        Ok(model)
    }

    /// Number of generalized coordinates (the joints that are not fixed).
    pub fn dof(&self) -> usize {
        self.bodies
            .iter()
            .filter(|b| b.coordinate.is_some())
            .count()
    }

    /// Coordinate names in state order.
    pub fn coordinates(&self) -> Vec<&str> {
        self.bodies
            .iter()
            .filter_map(|b| b.coordinate.as_deref())
            .collect()
    }

    /// Index of a coordinate by name.
    pub fn coordinate_index(&self, name: &str) -> Option<usize> {
        self.coordinates().iter().position(|c| *c == name)
    }

    /// The body index of each coordinate, in state order.
    pub fn coordinate_bodies(&self) -> Vec<usize> {
        (0..self.bodies.len())
            .filter(|&k| self.bodies[k].coordinate.is_some())
            .collect()
    }

    /// Index of a parameter by name.
    pub fn parameter_index(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// Default values of all parameters, in file order.
    pub fn default_values(&self) -> Vec<f64> {
        self.parameters.iter().map(|p| p.default).collect()
    }

    /// Indices of the parameters that the mechanism (base and bodies) uses, in file order: the
    /// inputs of the parametric generated code.
    pub fn mechanism_parameters(&self) -> Vec<usize> {
        let mut used = vec![false; self.parameters.len()];
        let mut mark = |s: &Scalar| {
            if let Scalar::Parameter(i) = s {
                used[*i] = true;
            }
        };
        mark(&self.base.gravity);
        for b in &self.bodies {
            if !b.massless {
                mark(&b.mass);
                b.com.iter().for_each(&mut mark);
                b.inertia.iter().for_each(&mut mark);
            }
            b.origin.iter().for_each(&mut mark);
        }
        for p in &self.load_points {
            p.position.iter().for_each(&mut mark);
        }
        (0..used.len()).filter(|&i| used[i]).collect()
    }

    /// Changes a parameter's default (a scenario override) and re-validates the model.
    pub fn set_parameter(&mut self, name: &str, value: f64) -> Result<(), InputError> {
        let file = self.source.display().to_string();
        let Some(i) = self.parameter_index(name) else {
            return Err(InputError::new(
                file,
                format!("parameters.{name}"),
                format!("{value}"),
                "no parameter of that name in the model",
            ));
        };
        if !value.is_finite() {
            return Err(InputError::new(
                file,
                format!("parameters.{name}"),
                format!("{value}"),
                "must be finite",
            ));
        }
        self.parameters[i].default = value;
        let values = self.default_values();
        self.mechanism(&values)?;
        self.drivetrain(&values)?;
        Ok(())
    }
}

/// Hex SHA-256 of bytes (the model hash recorded in the IR and the generated code).
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

impl fmt::Display for Scalar {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Scalar::Literal(x) => write!(f, "{x}"),
            Scalar::Parameter(i) => write!(f, "parameter #{i}"),
        }
    }
}
