//! The model at parameter values: the numeric tree ([`Model::mechanism`]) and the drivetrain
//! ([`Model::drivetrain`]), one resolve function per section, each number checked where it is
//! read (an error names its field and shows a parameter's name beside its value).

use super::*;

type R<T> = Result<T, InputError>;

/// A model's scalars read at given parameter values (one per [`Model::parameters`]).
struct AtValues<'a> {
    model: &'a Model,
    values: &'a [f64],
}

impl Model {
    /// The numeric tree at parameter values `values` (one per [`Model::parameters`]), checked:
    /// masses > 0, inertias positive definite and obeying the triangle inequality, finite numbers.
    ///
    /// Fixed joints are welded away here (docs/model-format.md, "Joints"): a body on a fixed
    /// joint is merged into its nearest moving ancestor (mass, centre of mass, inertia by the
    /// parallel-axis theorem, in that body's frame), a moving child of it hangs on that ancestor
    /// with the fixed transforms composed into its joint origin and rotation, a load point on it
    /// moves to the ancestor, and a body welded to the base drops out (the base's motion is
    /// prescribed). The result has one body per coordinate, as the deriver's moving tree
    /// (`codegen/deriver/eomgen_deriver/tree.py`).
    pub fn mechanism(&self, values: &[f64]) -> Result<Mechanism, InputError> {
        let at = AtValues::new(self, values);
        let base = at.entry("base".into());
        let gravity = base.check(&self.base.gravity, "gravity", |_| true, "must be finite")?;
        let written = each(self.bodies.len(), |k| at.rigid_body(k, &self.bodies[k]))?;
        let (bodies, anchors) = weld(written);
        let frames = (self.bodies.iter().zip(&anchors))
            .filter(|(b, _)| b.joint_type == JointType::Fixed)
            .map(|(b, anchor)| WeldedFrame {
                name: b.name.clone(),
                body: anchor.link,
                rotation: anchor.rotation.unwrap_or_else(Matrix3::identity),
                origin: anchor.place(Vector3::zeros()),
            })
            .collect();
        Ok(Mechanism {
            gravity,
            base_sequence: self.base.sequence,
            bodies,
            frames,
            load_points: each(self.load_points.len(), |k| {
                let p = &self.load_points[k];
                let e = at.entry(format!("load_points[{k}]"));
                let anchor = &anchors[p.body];
                Ok(LoadPoint {
                    name: p.name.clone(),
                    body: anchor
                        .link
                        .expect("the parser refuses loads welded to the base"),
                    position: anchor.place(e.vector(&p.position, "position")?),
                })
            })?,
        })
    }

    /// The drivetrain at parameter values `values`, checked (R, L > 0, ω_min > 0, …).
    pub fn drivetrain(&self, values: &[f64]) -> Result<Drivetrain, InputError> {
        let at = AtValues::new(self, values);
        Ok(Drivetrain {
            motors: each(self.motors.len(), |k| at.motor(k))?,
            gears: each(self.gears.len(), |k| at.gear(k))?,
            friction: each(self.friction.len(), |k| at.friction(k))?,
            springs: each(self.springs.len(), |k| at.spring(k))?,
        })
    }
}

/// Where a written body sits in the welded tree: the moving body it belongs to (`None`: the
/// base), its frame's rotation into that body's frame and its origin there (`None`: identity,
/// zero: the body itself).
#[derive(Clone, Debug)]
struct Anchor {
    link: Option<usize>,
    rotation: Option<Matrix3<f64>>,
    offset: Option<Vector3<f64>>,
}

impl Anchor {
    /// A point of the written body's frame in the frame of its moving body.
    fn place(&self, v: Vector3<f64>) -> Vector3<f64> {
        let x = self.rotation.map_or(v, |r| r * v);
        self.offset.map_or(x, |o| o + x)
    }
}

fn compose(a: Option<Matrix3<f64>>, b: Option<Matrix3<f64>>) -> Option<Matrix3<f64>> {
    match (a, b) {
        (Some(a), Some(b)) => Some(a * b),
        (a, None) => a,
        (None, b) => b,
    }
}

/// A mass carried by a moving body: mass, centre of mass and inertia about it, in its frame.
type MassPart = (f64, Vector3<f64>, Matrix3<f64>);

/// The bodies of the file (parents first) with the fixed joints welded away, and the anchor of
/// each written body; a tree without fixed joints is returned as it is.
fn weld(written: Vec<RigidBody>) -> (Vec<RigidBody>, Vec<Anchor>) {
    let itself = |k: usize| Anchor {
        link: Some(k),
        rotation: None,
        offset: None,
    };
    if written.iter().all(|b| b.joint != JointType::Fixed) {
        let anchors = (0..written.len()).map(itself).collect();
        return (written, anchors);
    }
    let mut links: Vec<RigidBody> = Vec::new();
    let mut anchors: Vec<Anchor> = Vec::new();
    // per moving body: the masses it carries (its own first), in its frame
    let mut parts: Vec<Vec<MassPart>> = Vec::new();
    for mut body in written {
        let to = match body.parent {
            None => Anchor {
                link: None,
                rotation: None,
                offset: None,
            },
            Some(p) => anchors[p].clone(),
        };
        if body.joint == JointType::Fixed {
            let here = Anchor {
                link: to.link,
                rotation: compose(to.rotation, body.rotation),
                offset: Some(to.place(body.origin)),
            };
            if let (true, Some(l)) = (body.mass > 0.0, here.link) {
                let r = here.rotation.unwrap_or_else(Matrix3::identity);
                parts[l].push((
                    body.mass,
                    here.place(body.com),
                    r * body.inertia * r.transpose(),
                ));
            }
            anchors.push(here);
            continue;
        }
        body.parent = to.link;
        if to.rotation.is_some() || to.offset.is_some() {
            body.origin = to.place(body.origin);
            body.rotation = compose(to.rotation, body.rotation);
        }
        anchors.push(itself(links.len()));
        parts.push(if body.mass > 0.0 {
            vec![(body.mass, body.com, body.inertia)]
        } else {
            Vec::new()
        });
        links.push(body);
    }
    for (link, parts) in links.iter_mut().zip(&parts) {
        if parts.len() > usize::from(link.mass > 0.0) {
            let mass: f64 = parts.iter().map(|p| p.0).sum();
            let com = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / mass;
            let mut inertia = Matrix3::zeros();
            for (m, c, i) in parts {
                let d = c - com;
                inertia += i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m;
            }
            (link.mass, link.com, link.inertia) = (mass, com, inertia);
        }
    }
    (links, anchors)
}

/// Entries `0..n` of a section, resolved in order (the first error stops).
fn each<T>(n: usize, resolve: impl FnMut(usize) -> R<T>) -> R<Vec<T>> {
    (0..n).map(resolve).collect()
}

/// One entry of a section (`motors[0]`, `bodies[2]`, `base`): its fields read and checked.
struct Entry<'a> {
    at: &'a AtValues<'a>,
    path: String,
}

impl Entry<'_> {
    fn err(&self, key: &str, value: String, reason: impl Into<String>) -> InputError {
        let file = self.at.model.source.display().to_string();
        InputError::new(file, format!("{}.{key}", self.path), value, reason)
    }

    /// The value of field `key`, finite and passing `ok`, or an error with `reason`.
    fn check(&self, s: &Scalar, key: &str, ok: fn(f64) -> bool, reason: &str) -> R<f64> {
        let x = self.at.value(s);
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.err(key, self.at.describe(s), reason))
        }
    }

    fn positive(&self, s: &Scalar, key: &str, reason: &str) -> R<f64> {
        self.check(s, key, |x| x > 0.0, reason)
    }

    fn non_negative(&self, s: &Scalar, key: &str, reason: &str) -> R<f64> {
        self.check(s, key, |x| x >= 0.0, reason)
    }

    /// Three finite numbers (an origin, a centre of mass).
    fn vector(&self, v: &[Scalar; 3], key: &str) -> R<Vector3<f64>> {
        let x = Vector3::from_fn(|i, _| self.at.value(&v[i]));
        if x.iter().all(|c| c.is_finite()) {
            return Ok(x);
        }
        let shown: Vec<String> = v.iter().map(|s| self.at.describe(s)).collect();
        Err(self.err(key, format!("[{}]", shown.join(", ")), "must be finite"))
    }
}

impl<'a> AtValues<'a> {
    fn new(model: &'a Model, values: &'a [f64]) -> Self {
        let one_each = values.len() == model.parameters.len();
        assert!(one_each, "one value per parameter");
        AtValues { model, values }
    }

    fn entry(&'a self, path: String) -> Entry<'a> {
        Entry { at: self, path }
    }

    fn value(&self, s: &Scalar) -> f64 {
        match *s {
            Scalar::Literal(x) => x,
            Scalar::Parameter(i) => self.values[i],
        }
    }

    /// A scalar as messages show it: `-0.8` or `-0.8 (parameter m2)`.
    fn describe(&self, s: &Scalar) -> String {
        match *s {
            Scalar::Literal(x) => format!("{x}"),
            Scalar::Parameter(i) => {
                format!(
                    "{} (parameter {})",
                    self.values[i], self.model.parameters[i].name
                )
            }
        }
    }

    /// Body `k` with numbers (a massless frame has zero mass, centre of mass and inertia).
    fn rigid_body(&self, k: usize, b: &BodySpec) -> R<RigidBody> {
        let e = self.entry(format!("bodies[{k}]"));
        let origin = e.vector(&b.origin, "joint.origin")?;
        let (mass, com, inertia) = if b.massless {
            (0.0, Vector3::zeros(), Matrix3::zeros())
        } else {
            let mass = e.positive(&b.mass, "mass", "mass must be > 0 and finite")?;
            (mass, e.vector(&b.com, "com")?, self.inertia(&e, b)?)
        };
        Ok(RigidBody {
            name: b.name.clone(),
            parent: b.parent,
            joint: b.joint_type,
            axis: Vector3::from(b.axis),
            origin,
            rotation: b.rotation.map(|r| Matrix3::from_fn(|i, j| r[i][j])),
            mass,
            com,
            inertia,
        })
    }

    /// A body's inertia about its centre of mass: finite, positive definite (semidefinite for a
    /// body on a fixed joint: a welded point mass), principal moments obeying the triangle
    /// inequality `I_a + I_b ≥ I_c` (relative slack 1e-9).
    fn inertia(&self, e: &Entry, b: &BodySpec) -> R<Matrix3<f64>> {
        let [xx, yy, zz, xy, xz, yz] = b.inertia.map(|s| self.value(&s));
        let inertia = Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz);
        let names = ["xx", "yy", "zz", "xy", "xz", "yz"];
        let parts: Vec<String> = (names.iter().zip(&b.inertia))
            .map(|(n, s)| format!("{n} = {}", self.describe(s)))
            .collect();
        let refuse =
            |reason: String| Err(e.err("inertia", format!("{{ {} }}", parts.join(", ")), reason));
        if !inertia.iter().all(|c| c.is_finite()) {
            return refuse("must be finite".into());
        }
        let mut m = SymmetricEigen::new(inertia).eigenvalues;
        m.as_mut_slice().sort_by(f64::total_cmp);
        let moments = format!("principal moments {:.6e}, {:.6e}, {:.6e}", m[0], m[1], m[2]);
        if b.joint_type == JointType::Fixed && m[0] < 0.0 {
            // a welded point mass or thin rod is physical: it is merged into a moving body
            return refuse(format!("not positive semidefinite ({moments})"));
        }
        if b.joint_type != JointType::Fixed && m[0] <= 0.0 {
            return refuse(format!("not positive definite ({moments})"));
        }
        if m[0] + m[1] < m[2] * (1.0 - TRIANGLE_SLACK) {
            return refuse(format!(
                "{moments} violate the triangle inequality I_a + I_b >= I_c"
            ));
        }
        Ok(inertia)
    }

    /// Motor `k` (2.59)-(2.69): R, L, k_torque > 0, k_fcm ≥ 0, limits > 0 where given.
    fn motor(&self, k: usize) -> R<Motor> {
        let (m, e) = (&self.model.motors[k], self.entry(format!("motors[{k}]")));
        let limit = |s: &Option<Scalar>, key| s.as_ref().map(|s| e.positive(s, key, "must be > 0"));
        let emf = &m.back_emf_constant;
        Ok(Motor {
            name: m.name.clone(),
            joint: m.joint,
            resistance: e.positive(&m.resistance, "resistance", "resistance R must be > 0")?,
            inductance: e.positive(&m.inductance, "inductance", "inductance L must be > 0")?,
            torque_constant: e.positive(&m.torque_constant, "torque_constant", "must be > 0")?,
            back_emf_constant: e.non_negative(emf, "back_emf_constant", "must be >= 0")?,
            current_limit: limit(&m.current_limit, "current_limit").transpose()?,
            voltage_limit: limit(&m.voltage_limit, "voltage_limit").transpose()?,
        })
    }

    /// Gear `k` (2.74)-(2.93): N ≠ 0, k_s > 0, c_s ≥ 0, η ≥ 0.
    fn gear(&self, k: usize) -> R<Gear> {
        let (g, e) = (&self.model.gears[k], self.entry(format!("gears[{k}]")));
        Ok(Gear {
            name: g.name.clone(),
            rotor: g.rotor,
            load: g.load,
            ratio: e.check(&g.ratio, "ratio", |x| x != 0.0, "ratio N must not be 0")?,
            stiffness: e.positive(&g.stiffness, "stiffness", "stiffness k_s must be > 0")?,
            damping: e.non_negative(&g.damping, "damping", "damping c_s must be >= 0")?,
            backlash: e.non_negative(&g.backlash, "backlash", "backlash eta must be >= 0")?,
        })
    }

    /// Friction entry `k` (2.94)-(2.106): coefficients ≥ 0, `T_max ≥ T_din`, dry friction with
    /// `T_max > 0` and its `ω_min > 0`, μ > 0.
    fn friction(&self, k: usize) -> R<JointFriction> {
        let fr = &self.model.friction[k];
        let e = self.entry(format!("friction[{k}]"));
        let at_least_zero = |s: &Scalar, key: &str| e.non_negative(s, key, "must be >= 0");
        let viscous = at_least_zero(&fr.viscous, "viscous")?;
        let dynamic = at_least_zero(&fr.dynamic, "dynamic")?;
        let static_max = at_least_zero(&fr.static_max, "static_max")?;
        let mu = &fr.numerical_damping;
        let numerical_damping = e.positive(mu, "numerical_damping", "mu must be > 0")?;
        if static_max < dynamic {
            let reason = format!("must be >= dynamic ({dynamic})");
            return Err(e.err("static_max", self.describe(&fr.static_max), reason));
        }
        if dynamic > 0.0 && static_max == 0.0 {
            let reason = "dry friction (dynamic > 0) needs static_max > 0";
            return Err(e.err("static_max", "0".into(), reason));
        }
        let stick_velocity = match (&fr.stick_velocity, static_max > 0.0) {
            (Some(s), _) => {
                e.positive(s, "stick_velocity", "stick velocity omega_min must be > 0")?
            }
            (None, true) => {
                let reason = "required when static_max > 0";
                return Err(e.err("stick_velocity", "(missing)".into(), reason));
            }
            (None, false) => 0.0,
        };
        Ok(JointFriction {
            joint: fr.joint,
            viscous,
            dynamic,
            static_max,
            stick_velocity,
            numerical_damping,
        })
    }

    /// Spring `k` (flexible-manipulator paper (4.5)): `k ≥ 0`, a finite rest angle.
    fn spring(&self, k: usize) -> R<Spring> {
        let (s, e) = (&self.model.springs[k], self.entry(format!("springs[{k}]")));
        Ok(Spring {
            joint: s.joint,
            stiffness: e.non_negative(&s.stiffness, "stiffness", "stiffness must be >= 0")?,
            rest: e.check(&s.rest, "rest", |_| true, "must be finite")?,
        })
    }
}
