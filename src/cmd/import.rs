//! `eomgen import ROBOT.urdf -o MODEL.toml [--fixed-base] [--base-sequence x,z,y] [--parametric]
//! [--name NAME] [--ignore-mimic] [--strategy auto|lagrange|newton-euler]`: a model file from a
//! URDF file (`docs/import.md`).
//!
//! The URDF's root link becomes eomgen's base body 0 (the base whose motion is prescribed), every
//! other link a body, every joint the body's joint: `revolute` and `continuous` turn, `prismatic`
//! slides, `fixed` welds (merged into the parent on load, `docs/model-format.md` "Joints").
//! `floating`, `planar` and `spherical` joints are refused, and `mimic` couplings unless
//! `--ignore-mimic` imports such a joint as a coordinate of its own. Link frames
//! are body frames; a joint's `origin` is its `joint.origin` and `joint.rotation` (rpy), its
//! axis its `joint.axis`. A link's `inertial` (centre of mass, mass, inertia about the centre
//! of mass in the inertial frame, rotated by its own rpy) becomes the body's `com`, `mass` and
//! `inertia` in the link frame. Meshes, limits, `dynamics` and materials are ignored. Names are
//! sanitized to the model format's identifiers and the mapping printed. The model text is
//! parsed and validated as any model file before it is written through the [`OutputPlan`].

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use eomgen::output::{Format, OutputPlan};
use eomgen_runtime::Model;
use eomgen_runtime::model::STRATEGIES;
use nalgebra::Matrix3;
use urdf_rs::{JointType, Robot};

use super::CliError;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file (meshes are not read).
    pub urdf: PathBuf,
    /// The model file to write (`.toml`).
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// The root link is fixed in the inertial frame (the base inputs stay zero); without it the
    /// root link is a base moving as prescribed. The equations are the same; the model's
    /// description says which, and `--base-sequence` is refused with it.
    #[arg(long)]
    pub fixed_base: bool,
    /// The base angles' axis sequence, e.g. `x,z,y` (the model format's default) or `z,y,x`.
    #[arg(long, value_delimiter = ',')]
    pub base_sequence: Option<Vec<String>>,
    /// Every mass, centre of mass, inertia entry, joint origin and the gravity as a named
    /// parameter (default: literal numbers, folded into the generated code).
    #[arg(long)]
    pub parametric: bool,
    /// The model's name (`[a-z][a-z0-9_]*`; default: from the robot's name).
    #[arg(long)]
    pub name: Option<String>,
    /// Import a `<mimic>` joint as a coordinate of its own, its coupling dropped (what
    /// Pinocchio's `buildModelFromUrdf` does by default); without it a mimic joint is refused.
    #[arg(long)]
    pub ignore_mimic: bool,
    /// The model's `strategy`, the deriver's route (docs/model-format.md): `auto` (the route of
    /// fewer operations), `lagrange` (the thesis's) or `newton-euler`. Without it the model file
    /// has no `strategy` key, which means `auto`.
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(STRATEGIES))]
    pub strategy: Option<String>,
}

const MODEL: Format = Format {
    what: "model file",
    extensions: &["toml"],
};

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let mut plan = OutputPlan::new();
    plan.input("URDF file", &args.urdf);
    let slot = plan.output("-o", &args.output, MODEL)?;
    let file = args.urdf.display().to_string();
    let refuse = |reason: String| CliError::Input(format!("{file}: {reason}"));
    if args.fixed_base && args.base_sequence.is_some() {
        return Err(CliError::Input(
            "--base-sequence: a fixed base does not turn \
             (give one of --fixed-base, --base-sequence)"
                .into(),
        ));
    }
    let sequence = match &args.base_sequence {
        None => None,
        Some(s) => Some(base_sequence(s)?),
    };
    let urdf =
        std::fs::read_to_string(&args.urdf).map_err(|e| refuse(format!("cannot read: {e}")))?;
    let robot = urdf_rs::read_from_string(&urdf).map_err(|e| refuse(format!("not URDF: {e}")))?;
    let source: String = args
        .urdf
        .file_name()
        .map_or(file.clone(), |n| n.to_string_lossy().into_owned())
        .chars()
        .map(|c| {
            if c.is_ascii_graphic() || c == ' ' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let imported = convert(&robot, &args, sequence.as_deref(), &source).map_err(refuse)?;
    let model = Model::from_toml_str(&imported.text, &args.output).map_err(|e| {
        let body = e
            .field
            .strip_prefix("bodies[")
            .and_then(|rest| rest.split(']').next())
            .and_then(|k| k.parse::<usize>().ok())
            .and_then(|k| imported.links.get(k));
        match body {
            Some(link) => refuse(format!("link {link:?}: the imported model is refused: {e}")),
            None => refuse(format!("the imported model is refused: {e}")),
        }
    })?;
    let staging = plan.start()?;
    staging.file(slot).write_all(imported.text.as_bytes())?;
    staging.commit()?;
    for line in &imported.mapping {
        println!("{line}");
    }
    println!(
        "wrote {} ({} coordinates, {} bodies)",
        args.output.display(),
        model.dof(),
        model.bodies.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// `x,z,y` → `["x", "z", "y"]`, checked as the model format does.
fn base_sequence(s: &[String]) -> Result<Vec<String>, CliError> {
    let ok = s.len() == 3
        && s.iter().all(|a| ["x", "y", "z"].contains(&a.as_str()))
        && s[0] != s[1]
        && s[1] != s[2];
    if !ok {
        return Err(CliError::Input(format!(
            "--base-sequence {}: expected 3 axes out of x, y, z, adjacent ones different",
            s.join(",")
        )));
    }
    Ok(s.to_vec())
}

/// The model text, the link of each `[[bodies]]` entry (in order) and the lines of the name
/// mapping.
struct Imported {
    text: String,
    links: Vec<String>,
    mapping: Vec<String>,
}

/// Identifiers of the model format made from URDF names: `[A-Za-z_][A-Za-z0-9_]*`, not a
/// reserved word, unique within their namespace.
#[derive(Default)]
struct Names {
    taken: HashSet<String>,
}

impl Names {
    fn claim(&mut self, raw: &str, forbidden: &[&str]) -> String {
        let mut name: String = raw
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        if !name.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            name.insert(0, '_');
        }
        if eomgen_runtime::model::is_reserved(&name) || forbidden.contains(&name.as_str()) {
            name.push('_');
        }
        let mut unique = name.clone();
        let mut k = 2;
        while self.taken.contains(&unique) {
            unique = format!("{name}_{k}");
            k += 1;
        }
        self.taken.insert(unique.clone());
        unique
    }
}

/// A number as the model file writes it (shortest round trip; TOML accepts Rust's `{:?}`).
fn number(x: f64) -> String {
    format!("{x:?}")
}

/// The numbers of a model file: literal, or (`--parametric`) a named parameter.
struct Values {
    parametric: bool,
    parameters: Vec<(String, f64)>,
}

impl Values {
    /// `x` as a field value; a zero stays literal (it removes its terms from the equations).
    fn value(&mut self, name: String, x: f64) -> String {
        if !self.parametric || x == 0.0 {
            return number(x);
        }
        self.parameters.push((name.clone(), x));
        format!("{name:?}")
    }

    fn vector(&mut self, name: &str, v: [f64; 3]) -> String {
        let parts: Vec<String> = ["x", "y", "z"]
            .iter()
            .zip(v)
            .map(|(axis, x)| self.value(format!("{name}_{axis}"), x))
            .collect();
        format!("[{}]", parts.join(", "))
    }
}

/// URDF's roll-pitch-yaw, `R = Rz(y) Ry(p) Rx(r)` (the model format's `rotation.rpy`).
fn rpy_matrix(rpy: [f64; 3]) -> Matrix3<f64> {
    let rows = eomgen_runtime::model::rpy_matrix(rpy[0], rpy[1], rpy[2]);
    Matrix3::from_fn(|i, j| rows[i][j])
}

fn convert(
    robot: &Robot,
    args: &Args,
    sequence: Option<&[String]>,
    source: &str,
) -> Result<Imported, String> {
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let mut children: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    let mut parent_joint: HashMap<&str, &str> = HashMap::new();
    for (k, j) in robot.joints.iter().enumerate() {
        for end in [&j.parent.link, &j.child.link] {
            if !links.contains_key(end.as_str()) {
                return Err(format!("joint {:?}: no link named {end:?}", j.name));
            }
        }
        if let Some(other) = parent_joint.insert(&j.child.link, &j.name) {
            return Err(format!(
                "link {:?} is the child of joints {other:?} and {:?}: \
                 a tree has one parent per link",
                j.child.link, j.name
            ));
        }
        children.entry(&j.parent.link).or_default().push(k);
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|l| !parent_joint.contains_key(l))
        .collect();
    let [root] = roots.as_slice() else {
        return Err(format!(
            "{} root links ({}): a tree has exactly one (the base)",
            roots.len(),
            roots.join(", ")
        ));
    };
    if robot.joints.is_empty() {
        return Err("no joints: nothing moves".into());
    }
    // parents first: depth first from the root, children in file order
    let mut order: Vec<usize> = Vec::new();
    let mut stack: Vec<usize> = children.get(root).cloned().unwrap_or_default();
    stack.reverse();
    while let Some(k) = stack.pop() {
        order.push(k);
        if let Some(next) = children.get(robot.joints[k].child.link.as_str()) {
            stack.extend(next.iter().rev());
        }
    }
    if order.len() != robot.joints.len() {
        return Err("the joints do not form one tree from the root link (a cycle?)".into());
    }

    let mut values = Values {
        parametric: args.parametric,
        parameters: Vec::new(),
    };
    let mut body_names = Names::default();
    let mut coordinate_names = Names::default();
    let mut mapping = vec![format!("link {root:?} -> base (the root link)")];
    let mut body_of: HashMap<&str, String> = HashMap::new();
    body_of.insert(root, "base".into());
    let mut bodies = String::new();
    let mut body_links = Vec::new();
    let gravity = values.value("g".into(), 9.81);
    for &k in &order {
        let joint = &robot.joints[k];
        let urdf_type = format!("{:?}", joint.joint_type).to_lowercase();
        let kind = match joint.joint_type {
            JointType::Revolute | JointType::Continuous => "revolute",
            JointType::Prismatic => "prismatic",
            JointType::Fixed => "fixed",
            _ => {
                return Err(format!(
                    "joint {:?}: type {urdf_type} is not supported (every eomgen joint has one \
                     coordinate or none; the base's own motion is the prescribed base input)",
                    joint.name,
                ));
            }
        };
        match (&joint.mimic, args.ignore_mimic) {
            (Some(mimic), false) => {
                return Err(format!(
                    "joint {:?} mimics joint {:?}: coupled coordinates are not supported \
                     (--ignore-mimic imports it as a coordinate of its own)",
                    joint.name, mimic.joint
                ));
            }
            (Some(mimic), true) => mapping.push(format!(
                "joint {:?} mimics joint {:?}: \
                 imported as a coordinate of its own (--ignore-mimic)",
                joint.name, mimic.joint
            )),
            (None, _) => {}
        }
        let link = links[joint.child.link.as_str()];
        let name = body_names.claim(&link.name, &["base"]);
        let renamed = |a: &str, b: &str| if a == b { "" } else { " (renamed)" };
        mapping.push(format!(
            "link {:?} -> body {name}{}",
            link.name,
            renamed(&link.name, &name)
        ));
        let parent = body_of[joint.parent.link.as_str()].clone();
        body_of.insert(&link.name, name.clone());
        body_links.push(link.name.clone());
        let _ = writeln!(bodies, "\n[[bodies]]\nname = {name:?}\nparent = {parent:?}");
        let inertial = &link.inertial;
        let mass = inertial.mass.value;
        if !(mass.is_finite() && mass >= 0.0) {
            return Err(format!("link {:?}: mass {mass} is not >= 0", link.name));
        }
        if mass == 0.0 {
            bodies.push_str("massless = true\n");
        } else {
            let i = &inertial.inertia;
            let local = Matrix3::new(
                i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
            );
            let rpy = *inertial.origin.rpy;
            let inertia = if rpy == [0.0; 3] {
                local
            } else {
                let r = rpy_matrix(rpy);
                let turned = r * local * r.transpose();
                (turned + turned.transpose()) * 0.5
            };
            let entries: Vec<String> = [("xx", 0, 0), ("yy", 1, 1), ("zz", 2, 2)]
                .into_iter()
                .chain([("xy", 0, 1), ("xz", 0, 2), ("yz", 1, 2)])
                .filter(|&(_, r, c)| r == c || inertia[(r, c)] != 0.0)
                .map(|(key, r, c)| {
                    let v = values.value(format!("I_{name}_{key}"), inertia[(r, c)]);
                    format!("{key} = {v}")
                })
                .collect();
            let mass = values.value(format!("m_{name}"), mass);
            let com = values.vector(&format!("com_{name}"), *inertial.origin.xyz);
            let _ = writeln!(
                bodies,
                "mass = {mass}\ncom = {com}\ninertia = {{ {} }}",
                entries.join(", ")
            );
        }
        let mut fields = vec![format!("type = {kind:?}")];
        if kind != "fixed" {
            let coordinate = coordinate_names.claim(&joint.name, &[]);
            mapping.push(format!(
                "joint {:?} ({urdf_type}) -> coordinate {coordinate}{}",
                joint.name,
                renamed(&joint.name, &coordinate)
            ));
            let a = *joint.axis.xyz;
            fields.push(format!("coordinate = {coordinate:?}"));
            fields.push(format!(
                "axis = [{}, {}, {}]",
                number(a[0]),
                number(a[1]),
                number(a[2])
            ));
        } else {
            mapping.push(format!(
                "joint {:?} (fixed) -> welded: {name} merges into {parent}",
                joint.name
            ));
        }
        let xyz = *joint.origin.xyz;
        if xyz != [0.0; 3] {
            fields.push(format!(
                "origin = {}",
                values.vector(&format!("origin_{name}"), xyz)
            ));
        }
        let rpy = *joint.origin.rpy;
        if rpy != [0.0; 3] {
            fields.push(format!(
                "rotation = {{ rpy = [{}, {}, {}] }}",
                number(rpy[0]),
                number(rpy[1]),
                number(rpy[2])
            ));
        }
        let _ = writeln!(bodies, "joint = {{ {} }}", fields.join(", "));
    }
    // parameter names must differ from the coordinates
    let coordinates = coordinate_names.taken;
    if let Some((p, _)) = values
        .parameters
        .iter()
        .find(|(p, _)| coordinates.contains(p))
    {
        return Err(format!(
            "--parametric: the parameter name {p} is also a joint's coordinate name"
        ));
    }
    let name = match &args.name {
        Some(n) => n.clone(),
        None => model_name(&robot.name),
    };
    let base = if args.fixed_base {
        "fixed base"
    } else {
        "moving base"
    };
    let mut text = format!(
        "# Imported from {source} by `eomgen import` (docs/import.md); the name mapping:\n"
    );
    for line in &mapping {
        let _ = writeln!(text, "#   {line}");
    }
    let robot_name: String = robot
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-. ".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    let _ = writeln!(
        text,
        "name = {name:?}\ndescription = {:?}",
        format!("URDF robot {robot_name} from {source}, {base}")
    );
    if let Some(strategy) = &args.strategy {
        let _ = writeln!(text, "strategy = {strategy:?}");
    }
    if !values.parameters.is_empty() {
        text.push_str("\n[parameters]\n");
        for (p, x) in &values.parameters {
            let _ = writeln!(text, "{p} = {}", number(*x));
        }
    }
    text.push_str("\n[base]\n");
    if let Some(s) = sequence {
        let _ = writeln!(text, "sequence = {s:?}");
    }
    let _ = writeln!(text, "gravity = {gravity}");
    text.push_str(&bodies);
    Ok(Imported {
        text,
        links: body_links,
        mapping,
    })
}

/// A model name `[a-z][a-z0-9_]*` from the robot's name.
fn model_name(robot: &str) -> String {
    let mut name: String = robot
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    if !name.starts_with(|c: char| c.is_ascii_lowercase()) {
        name.insert_str(0, "robot_");
    }
    name
}
