//! Model document to [`Model`]: serde reads the format ([`super::raw`]: unknown keys, missing keys
//! and wrong types refused with their path), then one resolve function per section checks names,
//! cross references and numbers (the physics is checked by [`Model::mechanism`] and
//! [`Model::drivetrain`]).

use std::path::PathBuf;

use toml::{Table, Value};

use super::raw::*;
use super::*;
use crate::input::{deserialize_document, quoted, show};

const DOC: &str = "docs/model-format.md";

/// The values of a model's `strategy` (docs/model-format.md): `auto` (the default: the route of
/// fewer operations), the thesis's `lagrange`, the traced `newton-euler`.
pub const STRATEGIES: [&str; 3] = ["auto", "lagrange", "newton-euler"];

/// Largest `|a × b|` of two unit axes that counts as parallel (the sine of the angle between them).
const PARALLEL_AXES_SLACK: f64 = 1e-9;
type R<T> = Result<T, InputError>;

/// Parses a model document (checked by the caller with `mechanism` and `drivetrain`).
pub(super) fn model(doc: Table, file: &str) -> R<Model> {
    let raw: RawModel = deserialize_document(&doc, file, DOC)?;
    let p = Resolver { file: file.into() };
    let name = p.model_name(raw.name)?;
    let strategy = p.strategy(raw.strategy)?;
    let parameters = p.parameters(raw.parameters)?;
    let base = p.base(raw.base, &parameters)?;
    let bodies = p.bodies(raw.bodies, &parameters)?;
    let coordinates: Vec<String> = bodies.iter().filter_map(|b| b.coordinate.clone()).collect();
    let coordinate_bodies: Vec<usize> = (0..bodies.len())
        .filter(|&k| bodies[k].coordinate.is_some())
        .collect();
    let scope = Scope {
        parameters: &parameters,
        coordinates: &coordinates,
        coordinate_bodies: &coordinate_bodies,
        bodies: &bodies,
    };
    let motors = p.motors(raw.motors, &scope)?;
    let gears = p.gears(raw.gears, &scope)?;
    p.distinct_csv_columns(&coordinates, &motors, &gears)?;
    Ok(Model {
        name,
        description: raw.description,
        strategy,
        derivatives: raw.derivatives,
        source: PathBuf::new(),
        sha256: String::new(),
        motors,
        gears,
        friction: p.friction(raw.friction, &scope)?,
        springs: p.springs(raw.springs, &scope)?,
        load_points: p.load_points(raw.load_points, &scope)?,
        parameters,
        base,
        bodies,
    })
}

struct Resolver {
    file: String,
}

/// The names a drivetrain entry may refer to.
struct Scope<'a> {
    parameters: &'a [Parameter],
    coordinates: &'a [String],
    /// The body each coordinate moves (coordinate `k` is body `coordinate_bodies[k]`'s joint).
    coordinate_bodies: &'a [usize],
    bodies: &'a [BodySpec],
}

impl Resolver {
    fn err(
        &self,
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> InputError {
        InputError::new(self.file.clone(), field, value, reason)
    }

    /// Names that become Rust identifiers of the generated crate may not be Rust's keywords or
    /// the crate's own names.
    fn not_reserved(&self, field: &str, name: &str, value: String) -> R<()> {
        if is_reserved(name) {
            return Err(self.err(
                field,
                value,
                "is reserved (a Rust keyword or a name of the generated crate); choose another",
            ));
        }
        Ok(())
    }

    /// A body, coordinate, motor, gear or base-angle name: an identifier (it names CSV columns
    /// and Rust items), not reserved.
    fn check_name(&self, field: &str, name: &str) -> R<()> {
        if !is_identifier(name) {
            return Err(self.err(
                field,
                quoted(name),
                "names must match [A-Za-z_][A-Za-z0-9_]* (they name CSV columns and Rust items)",
            ));
        }
        self.not_reserved(field, name, quoted(name))
    }

    fn model_name(&self, name: String) -> R<String> {
        let valid = name.chars().next().is_some_and(|c| c.is_ascii_lowercase())
            && name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
        if !valid {
            return Err(self.err(
                "name",
                quoted(&name),
                "must match [a-z][a-z0-9_]* (it names a Rust module)",
            ));
        }
        Ok(name)
    }

    fn strategy(&self, strategy: Option<String>) -> R<String> {
        let strategy = strategy.unwrap_or_else(|| "auto".into());
        if !STRATEGIES.contains(&strategy.as_str()) {
            return Err(self.err(
                "strategy",
                quoted(&strategy),
                "must be \"lagrange\", \"newton-euler\" or \"auto\"",
            ));
        }
        Ok(strategy)
    }

    fn parameters(&self, table: Table) -> R<Vec<Parameter>> {
        let mut parameters = Vec::new();
        for (name, v) in table {
            let field = format!("parameters.{name}");
            if !is_identifier(&name) {
                return Err(self.err(
                    field,
                    show(&v),
                    "parameter names must match [A-Za-z_][A-Za-z0-9_]*",
                ));
            }
            self.not_reserved(&field, &name, show(&v))?;
            let default = match v {
                Value::Float(x) if x.is_finite() => x,
                Value::Integer(i) => i as f64,
                other => return Err(self.err(field, show(&other), "expected a finite number")),
            };
            parameters.push(Parameter { name, default });
        }
        Ok(parameters)
    }

    /// A number (a literal) or a parameter name.
    fn scalar(&self, field: &str, v: Value, params: &[Parameter]) -> R<Scalar> {
        match v {
            Value::Float(x) if x.is_finite() => Ok(Scalar::Literal(x)),
            Value::Float(x) => Err(self.err(field, format!("{x}"), "must be finite")),
            Value::Integer(i) => Ok(Scalar::Literal(i as f64)),
            Value::String(name) => params
                .iter()
                .position(|p| p.name == name)
                .map(Scalar::Parameter)
                .ok_or_else(|| {
                    self.err(
                        field,
                        quoted(&name),
                        "no parameter of that name in [parameters]",
                    )
                }),
            other => Err(self.err(field, show(&other), "expected a number or a parameter name")),
        }
    }

    fn optional_scalar(
        &self,
        field: &str,
        v: Option<Value>,
        params: &[Parameter],
    ) -> R<Option<Scalar>> {
        v.map(|v| self.scalar(field, v, params)).transpose()
    }

    fn scalar_or(
        &self,
        field: &str,
        v: Option<Value>,
        params: &[Parameter],
        default: f64,
    ) -> R<Scalar> {
        Ok(self
            .optional_scalar(field, v, params)?
            .unwrap_or(Scalar::Literal(default)))
    }

    /// Three scalars (default zeros).
    fn vec3(&self, field: &str, v: Option<Value>, params: &[Parameter]) -> R<[Scalar; 3]> {
        let zero = Scalar::Literal(0.0);
        match v {
            None => Ok([zero; 3]),
            Some(Value::Array(items)) if items.len() == 3 => {
                let mut out = [zero; 3];
                for (i, v) in items.into_iter().enumerate() {
                    out[i] = self.scalar(&format!("{field}[{i}]"), v, params)?;
                }
                Ok(out)
            }
            Some(other) => Err(self.err(
                field,
                show(&other),
                "expected an array of 3 numbers or parameter names",
            )),
        }
    }

    fn base(&self, raw: RawBase, params: &[Parameter]) -> R<BaseSpec> {
        let sequence = match raw.sequence {
            None => [0, 2, 1],
            Some(v) => self.base_sequence(v)?,
        };
        let angles = match raw.angles {
            None => ["delta", "psi", "gamma"].map(String::from),
            Some(v) => self.base_angles(v)?,
        };
        Ok(BaseSpec {
            sequence,
            angles,
            gravity: self.scalar_or("base.gravity", raw.gravity, params, 9.81)?,
        })
    }

    fn base_sequence(&self, v: Value) -> R<[usize; 3]> {
        let axis = |x: &Value| match x.as_str() {
            Some("x") => Some(0),
            Some("y") => Some(1),
            Some("z") => Some(2),
            _ => None,
        };
        let parsed = match &v {
            Value::Array(a) if a.len() == 3 => a.iter().map(axis).collect::<Option<Vec<usize>>>(),
            _ => None,
        };
        let Some(s) = parsed else {
            return Err(self.err(
                "base.sequence",
                show(&v),
                "expected 3 axis names out of \"x\", \"y\", \"z\"",
            ));
        };
        if s[0] == s[1] || s[1] == s[2] {
            return Err(self.err("base.sequence", show(&v), "adjacent axes must differ"));
        }
        Ok([s[0], s[1], s[2]])
    }

    fn base_angles(&self, v: Value) -> R<[String; 3]> {
        let names: Option<Vec<String>> = match &v {
            Value::Array(a) if a.len() == 3 => {
                a.iter().map(|x| x.as_str().map(String::from)).collect()
            }
            _ => None,
        };
        let Some(n) = names else {
            return Err(self.err("base.angles", show(&v), "expected 3 names"));
        };
        for (k, name) in n.iter().enumerate() {
            self.check_name(&format!("base.angles[{k}]"), name)?;
            if n[..k].contains(name) {
                return Err(self.err(
                    "base.angles",
                    show(&v),
                    "the 3 base angles need 3 distinct names",
                ));
            }
        }
        Ok([n[0].clone(), n[1].clone(), n[2].clone()])
    }

    fn bodies(&self, raw: Vec<RawBody>, params: &[Parameter]) -> R<Vec<BodySpec>> {
        if raw.is_empty() {
            return Err(self.err(
                "bodies",
                "(missing)",
                "at least one [[bodies]] entry is required",
            ));
        }
        let mut bodies: Vec<BodySpec> = Vec::new();
        for (k, b) in raw.into_iter().enumerate() {
            let body = self.body(k, b, &bodies, params)?;
            bodies.push(body);
        }
        let reason =
            "a massless body must carry at least one child (else its coordinate has no inertia)";
        let moving_massless = |b: &BodySpec| b.massless && b.joint_type != JointType::Fixed;
        for (k, b) in bodies.iter().enumerate() {
            if moving_massless(b) && !bodies.iter().any(|c| c.parent == Some(k)) {
                return Err(self.err(format!("bodies[{k}].massless"), "true", reason));
            }
        }
        // massless fixed bodies (frames) may be leaves: a moving massless body needs mass below it
        let mut carries_mass: Vec<bool> = bodies.iter().map(|b| !b.massless).collect();
        for k in (0..bodies.len()).rev() {
            if let (true, Some(p)) = (carries_mass[k], bodies[k].parent) {
                carries_mass[p] = true;
            }
        }
        if let Some(k) =
            (0..bodies.len()).find(|&k| moving_massless(&bodies[k]) && !carries_mass[k])
        {
            return Err(self.err(format!("bodies[{k}].massless"), "true", reason));
        }
        Ok(bodies)
    }

    /// Body `k`, checked against the bodies listed before it.
    fn body(&self, k: usize, b: RawBody, before: &[BodySpec], params: &[Parameter]) -> R<BodySpec> {
        let path = format!("bodies[{k}]");
        self.check_name(&format!("{path}.name"), &b.name)?;
        let joint_type = self.joint_type(&path, &b.joint)?;
        if let Some(coordinate) = &b.joint.coordinate {
            self.check_name(&format!("{path}.joint.coordinate"), coordinate)?;
        }
        if b.name == "base" || before.iter().any(|o| o.name == b.name) {
            return Err(self.err(
                format!("{path}.name"),
                quoted(&b.name),
                "body names must be unique and not \"base\"",
            ));
        }
        let parent = match b.parent.as_str() {
            "base" => None,
            name => Some(before.iter().position(|o| o.name == name).ok_or_else(|| {
                self.err(
                    format!("{path}.parent"),
                    quoted(name),
                    "no body of that name is listed before this one",
                )
            })?),
        };
        let massless = b.massless;
        let (mass, com, inertia) = self.mass_properties(&path, &b, params)?;
        let (coordinate, axis) = match joint_type {
            JointType::Fixed => (None, [0.0; 3]),
            _ => {
                let coordinate = b.joint.coordinate.clone().ok_or_else(|| {
                    self.err(
                        format!("{path}.joint.coordinate"),
                        "(missing)",
                        "required field",
                    )
                })?;
                if before
                    .iter()
                    .any(|o| o.coordinate.as_ref() == Some(&coordinate))
                    || params.iter().any(|p| p.name == coordinate)
                {
                    return Err(self.err(
                        format!("{path}.joint.coordinate"),
                        quoted(&coordinate),
                        "coordinate names must be unique and differ from parameter names",
                    ));
                }
                let field = format!("{path}.joint.axis");
                let Some(raw_axis) = b.joint.axis.clone() else {
                    return Err(self.err(field, "(missing)", "required field"));
                };
                (Some(coordinate), axis(self, &field, raw_axis)?)
            }
        };
        let origin = self.vec3(&format!("{path}.joint.origin"), b.joint.origin, params)?;
        let rotation = match b.joint.rotation {
            None => None,
            Some(v) => Some(self.rotation(&format!("{path}.joint.rotation"), v)?),
        };
        Ok(BodySpec {
            name: b.name,
            parent,
            massless,
            mass,
            com,
            inertia,
            coordinate,
            joint_type,
            axis,
            origin,
            rotation,
        })
    }

    /// `joint.type` (default revolute); a fixed joint gives neither a coordinate nor an axis.
    fn joint_type(&self, path: &str, joint: &RawJoint) -> R<JointType> {
        let joint_type = match joint.kind.as_deref() {
            None | Some("revolute") => JointType::Revolute,
            Some("prismatic") => JointType::Prismatic,
            Some("fixed") => JointType::Fixed,
            Some(other) => {
                return Err(self.err(
                    format!("{path}.joint.type"),
                    quoted(other),
                    "unknown joint type (expected \"revolute\", \"prismatic\" or \"fixed\")",
                ));
            }
        };
        if joint_type == JointType::Fixed {
            let given = [
                ("coordinate", joint.coordinate.as_ref().map(|c| quoted(c))),
                ("axis", joint.axis.as_ref().map(show)),
            ];
            if let Some((key, Some(value))) = given.into_iter().find(|(_, v)| v.is_some()) {
                return Err(self.err(
                    format!("{path}.joint.{key}"),
                    value,
                    format!("a fixed joint has no {key}"),
                ));
            }
        }
        Ok(joint_type)
    }

    /// `joint.rotation`: `{ rpy = [r, p, y] }` (URDF: `R = Rz(y) Ry(p) Rx(r)`, fixed axes) or
    /// `{ quaternion = [w, x, y, z] }` (normalized; not zero), as the rows of `ᵖR_joint`.
    fn rotation(&self, path: &str, v: Value) -> R<[[f64; 3]; 3]> {
        let expected =
            "expected { rpy = [r, p, y] } or { quaternion = [w, x, y, z] } (literal numbers)";
        let Value::Table(t) = &v else {
            return Err(self.err(path, show(&v), expected));
        };
        if t.contains_key("rpy") && t.contains_key("quaternion") {
            return Err(self.err(path, show(&v), "give rpy or quaternion, not both"));
        }
        if let Some((key, value)) = t.iter().find(|(k, _)| *k != "rpy" && *k != "quaternion") {
            return Err(self.err(
                format!("{path}.{key}"),
                show(value),
                "unknown field (expected one of: rpy, quaternion; see docs/model-format.md)",
            ));
        }
        let Some((key, x)) = t.iter().next() else {
            return Err(self.err(path, show(&v), expected));
        };
        let n = if key == "rpy" { 3 } else { 4 };
        let number = |x: &Value| match x {
            Value::Float(f) => Some(*f),
            Value::Integer(i) => Some(*i as f64),
            _ => None,
        };
        let field = format!("{path}.{key}");
        let c: Option<Vec<f64>> = match x {
            Value::Array(a) if a.len() == n => a.iter().map(number).collect(),
            _ => None,
        };
        let Some(c) = c else {
            let what = if n == 3 {
                "3 literal numbers [roll, pitch, yaw] (radians)"
            } else {
                "4 literal numbers [w, x, y, z]"
            };
            return Err(self.err(field, show(x), format!("expected {what}")));
        };
        if !c.iter().all(|e| e.is_finite()) {
            return Err(self.err(field, show(x), "must be finite"));
        }
        if n == 3 {
            return Ok(rpy_matrix(c[0], c[1], c[2]));
        }
        let norm = c.iter().map(|e| e * e).sum::<f64>().sqrt();
        if norm < 1e-12 {
            return Err(self.err(field, show(x), "quaternion must not be zero"));
        }
        Ok(quaternion_matrix(
            c[0] / norm,
            c[1] / norm,
            c[2] / norm,
            c[3] / norm,
        ))
    }

    /// Mass, centre of mass and inertia (all zero for a massless body, which must give none).
    fn mass_properties(
        &self,
        path: &str,
        b: &RawBody,
        params: &[Parameter],
    ) -> R<(Scalar, [Scalar; 3], [Scalar; 6])> {
        let zero = Scalar::Literal(0.0);
        if b.massless {
            let given = [
                ("mass", b.mass.as_ref().map(show)),
                ("com", b.com.as_ref().map(show)),
                ("inertia", b.inertia.as_ref().map(|_| "{...}".to_string())),
            ];
            if let Some((key, Some(value))) = given.into_iter().find(|(_, v)| v.is_some()) {
                return Err(self.err(
                    format!("{path}.{key}"),
                    value,
                    "a massless body has no mass, com or inertia",
                ));
            }
            return Ok((zero, [zero; 3], [zero; 6]));
        }
        let mass = b
            .mass
            .clone()
            .ok_or_else(|| self.err(format!("{path}.mass"), "(missing)", "required field"))?;
        let Some(i) = &b.inertia else {
            return Err(self.err(format!("{path}.inertia"), "(missing)", "required field"));
        };
        let mut inertia = [zero; 6];
        let components = [&i.xx, &i.yy, &i.zz, &i.xy, &i.xz, &i.yz];
        for (c, (key, v)) in ["xx", "yy", "zz", "xy", "xz", "yz"]
            .iter()
            .zip(components)
            .enumerate()
        {
            inertia[c] =
                self.scalar_or(&format!("{path}.inertia.{key}"), v.clone(), params, 0.0)?;
        }
        Ok((
            self.scalar(&format!("{path}.mass"), mass, params)?,
            self.vec3(&format!("{path}.com"), b.com.clone(), params)?,
            inertia,
        ))
    }

    /// The CSV columns that the names make (`runtime::simulation`: `t`, `q`, `q_dot`, `ref_q`, the
    /// drivetrain's `i_M`, `u_M`, `theta_b_G`, `T_as_q`, …) must all differ: a clash is refused at
    /// the later name, naming the earlier one.
    fn distinct_csv_columns(
        &self,
        coordinates: &[String],
        motors: &[MotorSpec],
        gears: &[GearSpec],
    ) -> R<()> {
        let mut seen: std::collections::HashMap<String, String> = std::collections::HashMap::new();
        seen.insert("t".into(), "the time column".into());
        let mut named = |field: String, name: &str, columns: &[&str]| -> R<()> {
            for prefix in columns {
                let column = if prefix.is_empty() {
                    name.to_string()
                } else if let Some(suffix) = prefix.strip_prefix('*') {
                    format!("{name}{suffix}")
                } else {
                    format!("{prefix}_{name}")
                };
                if let Some(earlier) = seen.get(&column) {
                    return Err(self.err(
                        field,
                        quoted(name),
                        format!("makes the CSV column {column}, which {earlier} makes too: names sharing the CSV header must differ"),
                    ));
                }
                seen.insert(column, field.clone());
            }
            Ok(())
        };
        for (k, c) in coordinates.iter().enumerate() {
            let field = format!("bodies[{k}].joint.coordinate");
            named(field, c, &["", "*_dot", "ref", "T_as", "T_outros", "stuck"])?;
        }
        for (k, m) in motors.iter().enumerate() {
            named(
                format!("motors[{k}].name"),
                &m.name,
                &["i", "u_cmd", "u", "T_ele", "saturated"],
            )?;
        }
        for (k, g) in gears.iter().enumerate() {
            named(
                format!("gears[{k}].name"),
                &g.name,
                &["theta_b", "T_E", "contact"],
            )?;
        }
        Ok(())
    }

    /// The index of a joint coordinate named at `field`.
    fn coordinate(&self, field: &str, name: &str, scope: &Scope) -> R<usize> {
        scope
            .coordinates
            .iter()
            .position(|c| c == name)
            .ok_or_else(|| {
                self.err(
                    field,
                    quoted(name),
                    format!(
                        "no joint coordinate of that name (coordinates: {})",
                        scope.coordinates.join(", ")
                    ),
                )
            })
    }

    fn motors(&self, raw: Vec<RawMotor>, scope: &Scope) -> R<Vec<MotorSpec>> {
        let mut motors: Vec<MotorSpec> = Vec::new();
        for (k, m) in raw.into_iter().enumerate() {
            let f = |n: &str| format!("motors[{k}].{n}");
            self.check_name(&f("name"), &m.name)?;
            if motors.iter().any(|o| o.name == m.name) {
                return Err(self.err(f("name"), quoted(&m.name), "motor names must be unique"));
            }
            let joint = self.coordinate(&f("joint"), &m.joint, scope)?;
            if motors.iter().any(|o| o.joint == joint) {
                return Err(self.err(
                    f("joint"),
                    quoted(&m.joint),
                    "another motor already drives this joint",
                ));
            }
            let p = scope.parameters;
            motors.push(MotorSpec {
                name: m.name,
                joint,
                resistance: self.scalar(&f("resistance"), m.resistance, p)?,
                inductance: self.scalar(&f("inductance"), m.inductance, p)?,
                torque_constant: self.scalar(&f("torque_constant"), m.torque_constant, p)?,
                back_emf_constant: self.scalar(&f("back_emf_constant"), m.back_emf_constant, p)?,
                current_limit: self.optional_scalar(&f("current_limit"), m.current_limit, p)?,
                voltage_limit: self.optional_scalar(&f("voltage_limit"), m.voltage_limit, p)?,
            });
        }
        Ok(motors)
    }

    fn gears(&self, raw: Vec<RawGear>, scope: &Scope) -> R<Vec<GearSpec>> {
        let mut gears: Vec<GearSpec> = Vec::new();
        for (k, g) in raw.into_iter().enumerate() {
            let f = |n: &str| format!("gears[{k}].{n}");
            self.check_name(&f("name"), &g.name)?;
            if gears.iter().any(|o| o.name == g.name) {
                return Err(self.err(f("name"), quoted(&g.name), "gear names must be unique"));
            }
            let rotor = self.coordinate(&f("rotor"), &g.rotor, scope)?;
            let load = self.coordinate(&f("load"), &g.load, scope)?;
            if rotor == load {
                return Err(self.err(f("load"), quoted(&g.load), "load must differ from rotor"));
            }
            for (key, j) in [("rotor", rotor), ("load", load)] {
                if scope.bodies[scope.coordinate_bodies[j]].joint_type != JointType::Revolute {
                    return Err(self.err(
                        f(key),
                        quoted(&scope.coordinates[j]),
                        "a gear couples revolute joints; this joint is prismatic",
                    ));
                }
            }
            let (rotor_body, load_body) = (
                scope.coordinate_bodies[rotor],
                scope.coordinate_bodies[load],
            );
            self.one_housing(&f("load"), scope.bodies, rotor_body, load_body)?;
            let p = scope.parameters;
            gears.push(GearSpec {
                name: g.name,
                rotor,
                load,
                ratio: self.scalar(&f("ratio"), g.ratio, p)?,
                stiffness: self.scalar(&f("stiffness"), g.stiffness, p)?,
                damping: self.scalar_or(&f("damping"), g.damping, p, 0.0)?,
                backlash: self.scalar_or(&f("backlash"), g.backlash, p, 0.0)?,
            });
        }
        Ok(gears)
    }

    /// The housing rule of a gear (`docs/model-format.md`, "Housings"): the rotor and load joints
    /// turn children of one body, the housing, about parallel (or opposite) axes in its frame.
    /// Only then are `−T_E/N` on the rotor coordinate and `T_E` on the load coordinate, (2.75)-(2.76),
    /// the mesh's torques with their reaction on the housing; both axes are compared in the
    /// housing's frame, each turned by its joint's fixed rotation (`R0 e`).
    fn one_housing(&self, field: &str, bodies: &[BodySpec], rotor: usize, load: usize) -> R<()> {
        let parent_name = |b: &BodySpec| b.parent.map_or("base", |p| bodies[p].name.as_str());
        let (rotor, load) = (&bodies[rotor], &bodies[load]);
        if rotor.parent != load.parent {
            return Err(self.err(
                field,
                quoted(load.coordinate.as_deref().unwrap_or_default()),
                format!(
                    "the load turns body {}, a child of {}, but the rotor turns body {}, a child of {}: \
                     a gear's rotor and load must be children of the same body (its housing)",
                    load.name,
                    parent_name(load),
                    rotor.name,
                    parent_name(rotor),
                ),
            ));
        }
        let (a, b) = (rotor.axis_in_parent(), load.axis_in_parent());
        let (a, b) = (Vector3::from(a), Vector3::from(b));
        if a.cross(&b).norm() > PARALLEL_AXES_SLACK {
            return Err(self.err(
                field,
                quoted(load.coordinate.as_deref().unwrap_or_default()),
                format!(
                    "the load axis {} is not parallel to the rotor axis {} in the frame of the housing {}: \
                     a gear's rotor and load axes must be parallel (or opposite)",
                    shown_axis(&load.axis_in_parent()),
                    shown_axis(&rotor.axis_in_parent()),
                    parent_name(rotor),
                ),
            ));
        }
        Ok(())
    }

    fn friction(&self, raw: Vec<RawFriction>, scope: &Scope) -> R<Vec<FrictionSpec>> {
        let mut friction: Vec<FrictionSpec> = Vec::new();
        for (k, fr) in raw.into_iter().enumerate() {
            let f = |n: &str| format!("friction[{k}].{n}");
            let joint = self.coordinate(&f("joint"), &fr.joint, scope)?;
            if friction.iter().any(|o| o.joint == joint) {
                return Err(self.err(
                    f("joint"),
                    quoted(&fr.joint),
                    "at most one [[friction]] entry per joint",
                ));
            }
            let p = scope.parameters;
            friction.push(FrictionSpec {
                joint,
                viscous: self.scalar_or(&f("viscous"), fr.viscous, p, 0.0)?,
                dynamic: self.scalar_or(&f("dynamic"), fr.dynamic, p, 0.0)?,
                static_max: self.scalar_or(&f("static_max"), fr.static_max, p, 0.0)?,
                stick_velocity: self.optional_scalar(&f("stick_velocity"), fr.stick_velocity, p)?,
                numerical_damping: self.scalar_or(
                    &f("numerical_damping"),
                    fr.numerical_damping,
                    p,
                    DEFAULT_NUMERICAL_DAMPING,
                )?,
            });
        }
        Ok(friction)
    }

    fn springs(&self, raw: Vec<RawSpring>, scope: &Scope) -> R<Vec<SpringSpec>> {
        let mut springs: Vec<SpringSpec> = Vec::new();
        for (k, s) in raw.into_iter().enumerate() {
            let f = |n: &str| format!("springs[{k}].{n}");
            let joint = self.coordinate(&f("joint"), &s.joint, scope)?;
            if springs.iter().any(|o| o.joint == joint) {
                return Err(self.err(
                    f("joint"),
                    quoted(&s.joint),
                    "at most one [[springs]] entry per joint",
                ));
            }
            springs.push(SpringSpec {
                joint,
                stiffness: self.scalar(&f("stiffness"), s.stiffness, scope.parameters)?,
                rest: self.scalar_or(&f("rest"), s.rest, scope.parameters, 0.0)?,
            });
        }
        Ok(springs)
    }

    fn load_points(&self, raw: Vec<RawLoadPoint>, scope: &Scope) -> R<Vec<LoadPointSpec>> {
        let mut points: Vec<LoadPointSpec> = Vec::new();
        for (k, lp) in raw.into_iter().enumerate() {
            let f = |n: &str| format!("load_points[{k}].{n}");
            if !is_identifier(&lp.name) {
                return Err(self.err(
                    f("name"),
                    quoted(&lp.name),
                    "load point names must match [A-Za-z_][A-Za-z0-9_]*",
                ));
            }
            if points.iter().any(|o| o.name == lp.name) {
                return Err(self.err(
                    f("name"),
                    quoted(&lp.name),
                    "load point names must be unique",
                ));
            }
            let Some(body) = scope.bodies.iter().position(|b| b.name == lp.body) else {
                return Err(self.err(f("body"), quoted(&lp.body), "no body of that name"));
            };
            let mut welded = Some(body);
            while let Some(w) = welded.filter(|&w| scope.bodies[w].joint_type == JointType::Fixed) {
                welded = scope.bodies[w].parent;
            }
            if welded.is_none() {
                return Err(self.err(
                    f("body"),
                    quoted(&lp.body),
                    "the body is welded to the base (fixed joints only): a load on it does no work",
                ));
            }
            points.push(LoadPointSpec {
                name: lp.name,
                body,
                position: self.vec3(&f("position"), lp.position, scope.parameters)?,
            });
        }
        Ok(points)
    }
}

/// Rust's keywords (2024 edition: strict, reserved, weak) and the generated crate's own names,
/// refused as names that become identifiers.
const RESERVED: [&str; 4] = [
    "as async await break const continue crate dyn else enum extern false fn for gen if impl in \
     let loop match mod move mut pub ref return self Self static struct super trait true type \
     unsafe use where while",
    "abstract become box do final macro override priv typeof unsized virtual yield try",
    "union macro_rules raw safe",
    "_ std core alloc",
];

/// Whether `name` is reserved: a Rust keyword (strict, reserved or weak) or a name of the
/// generated crate, refused as a name that becomes an identifier.
pub fn is_reserved(name: &str) -> bool {
    RESERVED
        .iter()
        .any(|kind| kind.split_whitespace().any(|word| word == name))
}

/// A unit axis as messages show it: `[0, 0, 1]`.
fn shown_axis(axis: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", axis[0], axis[1], axis[2])
}

/// `[A-Za-z_][A-Za-z0-9_]*`.
fn is_identifier(name: &str) -> bool {
    name.chars()
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// URDF's roll-pitch-yaw about fixed axes, `R = Rz(yaw) Ry(pitch) Rx(roll)`, as rows.
pub fn rpy_matrix(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
    let (sr, cr) = roll.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sy, cy) = yaw.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// The rotation of the unit quaternion `w + x i + y j + z k`, as rows.
pub(crate) fn quaternion_matrix(w: f64, x: f64, y: f64, z: f64) -> [[f64; 3]; 3] {
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

/// A joint axis: `"x"`, `"-y"`, … or 3 literal numbers, normalized.
fn axis(p: &Resolver, path: &str, v: Value) -> R<[f64; 3]> {
    let named = |s: &str| -> Option<[f64; 3]> {
        let (sign, letter) = match s.strip_prefix('-') {
            Some(rest) => (-1.0, rest),
            None => (1.0, s),
        };
        let k = ["x", "y", "z"].iter().position(|a| *a == letter)?;
        let mut a = [0.0; 3];
        a[k] = sign;
        Some(a)
    };
    let number = |x: &Value| match x {
        Value::Float(f) => Some(*f),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    };
    let raw = match &v {
        Value::String(s) => named(s),
        Value::Array(a) if a.len() == 3 => a
            .iter()
            .map(number)
            .collect::<Option<Vec<f64>>>()
            .map(|x| [x[0], x[1], x[2]]),
        _ => None,
    };
    let Some(a) = raw else {
        return Err(p.err(
            path,
            show(&v),
            "expected \"x\", \"y\", \"z\" (optionally with -) or 3 literal numbers",
        ));
    };
    let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if !norm.is_finite() {
        return Err(p.err(path, show(&v), "must be finite"));
    }
    if norm < 1e-12 {
        return Err(p.err(path, show(&v), "axis must not be zero"));
    }
    Ok(a.map(|c| c / norm))
}
