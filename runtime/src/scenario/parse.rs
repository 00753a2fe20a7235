//! Scenario TOML to [`Scenario`]: every key known, every value checked, every name resolved.

use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use toml::Value;

use super::table::{Table, read_table};
use super::*;
use crate::control::{AntiWindup, OpenLoop, Pid, PidAxis, PidGains};
use crate::model::Scalar;
use crate::profiles::{CubicSpline, Profile, SineTerm};

const DEG: f64 = PI / 180.0;
const DOC: &str = "see docs/scenario-format.md";

/// Most integration steps (`duration / step`) a run may take: a step or a duration at the edge
/// of f64 is refused rather than run for ever.
pub const MAX_STEPS: f64 = 1e9;

/// Longest hold delay, control periods (the hold keeps `delay × motors` pending voltages).
pub const MAX_DELAY: usize = 100_000;

/// The keys of one TOML table, taken one by one; what is left is unknown.
struct Fields {
    path: String,
    table: toml::Table,
}

fn show(v: &Value) -> String {
    match v {
        Value::String(s) => format!("{s:?}"),
        other => other.to_string(),
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.into()
    } else {
        format!("{path}.{key}")
    }
}

struct Parser {
    file: String,
    dir: PathBuf,
    tables: HashMap<PathBuf, Table>,
}

type R<T> = Result<T, ScenarioError>;

impl Parser {
    fn err(
        &self,
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError {
            file: self.file.clone(),
            field: field.into(),
            value: value.into(),
            reason: reason.into(),
        }
    }

    fn fields(&self, path: &str, v: Value) -> R<Fields> {
        match v {
            Value::Table(table) => Ok(Fields {
                path: path.into(),
                table,
            }),
            other => Err(self.err(path, show(&other), "expected a table")),
        }
    }

    fn known(&self, f: &Fields, allowed: &[&str]) -> R<()> {
        if let Some((k, v)) = f.table.iter().find(|(k, _)| !allowed.contains(&k.as_str())) {
            return Err(self.err(
                join(&f.path, k),
                show(v),
                format!(
                    "unknown field (expected one of: {}; {DOC})",
                    allowed.join(", ")
                ),
            ));
        }
        Ok(())
    }

    fn number_value(&self, path: &str, v: &Value) -> R<f64> {
        match v {
            Value::Float(x) if x.is_finite() => Ok(*x),
            Value::Float(x) => Err(self.err(path, format!("{x}"), "must be a finite number")),
            Value::Integer(i) => Ok(*i as f64),
            other => Err(self.err(path, show(other), "expected a number")),
        }
    }

    fn number(&self, f: &mut Fields, key: &str) -> R<Option<f64>> {
        let path = join(&f.path, key);
        f.table
            .remove(key)
            .map(|v| self.number_value(&path, &v))
            .transpose()
    }

    /// A number given as `key` or `key_deg` (converted to radians), not both.
    fn number_or_deg(&self, f: &mut Fields, key: &str) -> R<Option<f64>> {
        let deg_key = format!("{key}_deg");
        let rad = self.number(f, key)?;
        let deg = self.number(f, &deg_key)?;
        match (rad, deg) {
            (Some(_), Some(d)) => Err(self.err(
                join(&f.path, &deg_key),
                format!("{d}"),
                format!("give {key} or {deg_key}, not both"),
            )),
            (r, d) => Ok(r.or(d.map(|d| d * DEG))),
        }
    }

    fn positive(&self, f: &mut Fields, key: &str) -> R<Option<f64>> {
        let path = join(&f.path, key);
        match self.number(f, key)? {
            Some(x) if x <= 0.0 => Err(self.err(path, format!("{x}"), "must be > 0")),
            other => Ok(other),
        }
    }

    fn non_negative(&self, f: &mut Fields, key: &str) -> R<Option<f64>> {
        let path = join(&f.path, key);
        match self.number(f, key)? {
            Some(x) if x < 0.0 => Err(self.err(path, format!("{x}"), "must be >= 0")),
            other => Ok(other),
        }
    }

    fn whole(&self, f: &mut Fields, key: &str, min: i64) -> R<Option<usize>> {
        let path = join(&f.path, key);
        match f.table.remove(key) {
            None => Ok(None),
            Some(Value::Integer(i)) if i >= min => Ok(Some(i as usize)),
            Some(Value::Integer(i)) => Err(self.err(
                path,
                format!("{i}"),
                format!("must be a whole number >= {min}"),
            )),
            Some(other) => Err(self.err(
                path,
                show(&other),
                format!("expected a whole number >= {min}"),
            )),
        }
    }

    fn string(&self, f: &mut Fields, key: &str) -> R<Option<String>> {
        match f.table.remove(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(other) => Err(self.err(join(&f.path, key), show(&other), "expected a string")),
        }
    }

    fn choice<T: Copy>(
        &self,
        f: &mut Fields,
        key: &str,
        options: &[(&str, T)],
        default: T,
    ) -> R<T> {
        let path = join(&f.path, key);
        match self.string(f, key)? {
            None => Ok(default),
            Some(s) => options
                .iter()
                .find(|(n, _)| *n == s)
                .map(|(_, t)| *t)
                .ok_or_else(|| {
                    let names: Vec<String> =
                        options.iter().map(|(n, _)| format!("{n:?}")).collect();
                    self.err(
                        path,
                        format!("{s:?}"),
                        format!("must be one of {}", names.join(", ")),
                    )
                }),
        }
    }

    fn sub(&self, f: &mut Fields, key: &str) -> R<Option<Fields>> {
        let path = join(&f.path, key);
        f.table
            .remove(key)
            .map(|v| self.fields(&path, v))
            .transpose()
    }

    fn resolve(&self, name: &str) -> PathBuf {
        let p = Path::new(name);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.dir.join(p)
        }
    }

    // -----------------------------------------------------------------------------------------
    // Profiles

    /// A profile written at `path`: a number (constant) or a table with `kind`. Values in the unit
    /// of the key, multiplied by `scale` (π/180 for a `_deg` key).
    fn profile(&mut self, path: &str, v: Value, scale: f64, duration: f64) -> R<Profile> {
        if matches!(v, Value::Integer(_) | Value::Float(_)) {
            return Ok(Profile::Constant(self.number_value(path, &v)? * scale));
        }
        let mut f = self.fields(path, v).map_err(|e| ScenarioError {
            reason: "expected a number or a profile table { kind = \"constant\" | \"step\" | \"ramp\" | \"sine\" | \"sines\" | \"table\", ... }".into(),
            ..e
        })?;
        let kind = self.string(&mut f, "kind")?.ok_or_else(|| {
            self.err(
                join(path, "kind"),
                "(missing)",
                "a profile table needs a kind",
            )
        })?;
        let p = match kind.as_str() {
            "constant" => {
                self.known(&f, &["value"])?;
                Profile::Constant(
                    self.number(&mut f, "value")?.ok_or_else(|| {
                        self.err(join(path, "value"), "(missing)", "required field")
                    })?,
                )
            }
            "step" => {
                self.known(&f, &["before", "after", "time"])?;
                let before = self.number(&mut f, "before")?.unwrap_or(0.0);
                let after = self
                    .number(&mut f, "after")?
                    .ok_or_else(|| self.err(join(path, "after"), "(missing)", "required field"))?;
                let time = self
                    .non_negative(&mut f, "time")?
                    .ok_or_else(|| self.err(join(path, "time"), "(missing)", "required field"))?;
                Profile::Step {
                    before,
                    after,
                    time,
                }
            }
            "ramp" => {
                self.known(&f, &["from", "to", "start", "end"])?;
                let from = self.number(&mut f, "from")?.unwrap_or(0.0);
                let to = self
                    .number(&mut f, "to")?
                    .ok_or_else(|| self.err(join(path, "to"), "(missing)", "required field"))?;
                let start = self.non_negative(&mut f, "start")?.unwrap_or(0.0);
                let end = self
                    .number(&mut f, "end")?
                    .ok_or_else(|| self.err(join(path, "end"), "(missing)", "required field"))?;
                if end <= start {
                    return Err(self.err(
                        join(path, "end"),
                        format!("{end}"),
                        format!("must be > start ({start})"),
                    ));
                }
                Profile::Ramp {
                    from,
                    to,
                    start,
                    end,
                }
            }
            "sine" => {
                self.known(
                    &f,
                    &["amplitude", "frequency", "phase", "phase_deg", "offset"],
                )?;
                let offset = self.number(&mut f, "offset")?.unwrap_or(0.0);
                let term = self.sine_term(&mut f)?;
                Profile::Sines {
                    offset,
                    rate: 0.0,
                    terms: vec![term],
                }
            }
            "sines" => {
                self.known(&f, &["offset", "rate", "terms"])?;
                let offset = self.number(&mut f, "offset")?.unwrap_or(0.0);
                let rate = self.number(&mut f, "rate")?.unwrap_or(0.0);
                let terms_path = join(path, "terms");
                let terms = match f.table.remove("terms") {
                    None => Vec::new(),
                    Some(Value::Array(items)) => {
                        let mut out = Vec::with_capacity(items.len());
                        for (i, item) in items.into_iter().enumerate() {
                            let tp = format!("{terms_path}[{i}]");
                            let mut tf = self.fields(&tp, item)?;
                            self.known(&tf, &["amplitude", "frequency", "phase", "phase_deg"])?;
                            out.push(self.sine_term(&mut tf)?);
                        }
                        out
                    }
                    Some(other) => {
                        return Err(self.err(
                            terms_path,
                            show(&other),
                            "expected an array of { amplitude, frequency, phase }",
                        ));
                    }
                };
                Profile::Sines {
                    offset,
                    rate,
                    terms,
                }
            }
            "table" => {
                self.known(&f, &["file", "column"])?;
                let file = self
                    .string(&mut f, "file")?
                    .ok_or_else(|| self.err(join(path, "file"), "(missing)", "required field"))?;
                let column = self
                    .string(&mut f, "column")?
                    .ok_or_else(|| self.err(join(path, "column"), "(missing)", "required field"))?;
                self.table_profile(path, &file, &column, duration)?
            }
            other => {
                return Err(self.err(
                    join(path, "kind"),
                    format!("{other:?}"),
                    "must be one of \"constant\", \"step\", \"ramp\", \"sine\", \"sines\", \"table\"",
                ));
            }
        };
        Ok(p.scaled(scale))
    }

    fn sine_term(&self, f: &mut Fields) -> R<SineTerm> {
        let amplitude = self
            .number(f, "amplitude")?
            .ok_or_else(|| self.err(join(&f.path, "amplitude"), "(missing)", "required field"))?;
        let frequency = self.non_negative(f, "frequency")?.ok_or_else(|| {
            self.err(
                join(&f.path, "frequency"),
                "(missing)",
                "required field (Hz)",
            )
        })?;
        let phase = self.number_or_deg(f, "phase")?.unwrap_or(0.0);
        Ok(SineTerm {
            amplitude,
            frequency,
            phase,
        })
    }

    fn table_profile(&mut self, path: &str, file: &str, column: &str, duration: f64) -> R<Profile> {
        let full = self.resolve(file);
        let field = join(path, "file");
        if !self.tables.contains_key(&full) {
            if full.is_dir() {
                return Err(self.err(
                    field,
                    format!("{file:?}"),
                    format!("is a folder, not a table file ({})", full.display()),
                ));
            }
            if !full.exists() {
                return Err(self.err(
                    field,
                    format!("{file:?}"),
                    format!("table file not found ({})", full.display()),
                ));
            }
            let t = read_table(&full, &field)?;
            self.tables.insert(full.clone(), t);
        }
        let t = &self.tables[&full];
        let Some(y) = t.column(column) else {
            return Err(self.err(
                join(path, "column"),
                format!("{column:?}"),
                format!(
                    "no column of that name in {file} (columns: {})",
                    t.names[1..].join(", ")
                ),
            ));
        };
        let time = t.time();
        let (t0, t1) = (time[0], time[time.len() - 1]);
        if t0 > 0.0 || t1 < duration {
            return Err(self.err(
                field,
                format!("{file:?}"),
                format!("table covers t = {t0} to {t1} s; it must cover the whole run, 0 to {duration} s"),
            ));
        }
        let spline = CubicSpline::natural(time.to_vec(), y.to_vec())
            .expect("a validated table makes a spline");
        Ok(Profile::Table { spline, scale: 1.0 })
    }

    /// Profiles keyed by name in table `f` (`NAME` or `NAME_deg` when `angles`), one per entry of
    /// `names`; an unknown key is an error listing `names`.
    fn named_profiles(
        &mut self,
        f: Fields,
        names: &[String],
        what: &str,
        angles: bool,
        duration: f64,
    ) -> R<Vec<Option<Profile>>> {
        let mut out: Vec<Option<Profile>> = vec![None; names.len()];
        for (key, v) in f.table {
            let path = join(&f.path, &key);
            let (name, scale) = match key.strip_suffix("_deg") {
                Some(base) if angles && names.iter().any(|n| n == base) => (base.to_string(), DEG),
                _ => (key.clone(), 1.0),
            };
            let Some(i) = names.iter().position(|n| *n == name) else {
                let hint = if angles {
                    " (a NAME_deg key takes degrees)"
                } else {
                    ""
                };
                return Err(self.err(
                    path,
                    show(&v),
                    format!("no {what} of that name (valid: {}){hint}", names.join(", ")),
                ));
            };
            if out[i].is_some() {
                return Err(self.err(
                    path,
                    show(&v),
                    format!("{name} is given twice (as {name} and {name}_deg)"),
                ));
            }
            out[i] = Some(self.profile(&path, v, scale, duration)?);
        }
        Ok(out)
    }
}

/// Applies `[drivetrain.KIND.NAME] field = value` overrides to the model as literals.
fn drivetrain_overrides(p: &Parser, model: &mut Model, f: Fields) -> R<()> {
    p.known(&f, &["motors", "gears", "friction", "springs"])?;
    let coords: Vec<String> = model.coordinates().iter().map(|s| s.to_string()).collect();
    for (kind, v) in f.table {
        let kp = join(&f.path, &kind);
        let entries = p.fields(&kp, v)?;
        for (name, v) in entries.table {
            let ep = join(&kp, &name);
            let mut ef = p.fields(&ep, v)?;
            let index = match kind.as_str() {
                "motors" => model.motors.iter().position(|m| m.name == name),
                "gears" => model.gears.iter().position(|g| g.name == name),
                "friction" => model
                    .friction
                    .iter()
                    .position(|fr| coords[fr.joint] == name),
                _ => model.springs.iter().position(|s| coords[s.joint] == name),
            };
            let Some(k) = index else {
                let valid: Vec<String> = match kind.as_str() {
                    "motors" => model.motors.iter().map(|m| m.name.clone()).collect(),
                    "gears" => model.gears.iter().map(|g| g.name.clone()).collect(),
                    "friction" => model
                        .friction
                        .iter()
                        .map(|fr| coords[fr.joint].clone())
                        .collect(),
                    _ => model
                        .springs
                        .iter()
                        .map(|s| coords[s.joint].clone())
                        .collect(),
                };
                let what = if kind == "motors" || kind == "gears" {
                    "name"
                } else {
                    "joint (entries are named by their joint)"
                };
                return Err(p.err(
                    ep,
                    "{...}",
                    format!(
                        "the model has no {kind} entry with that {what} (valid: {})",
                        valid.join(", ")
                    ),
                ));
            };
            let allowed: &[&str] = match kind.as_str() {
                "motors" => &[
                    "resistance",
                    "inductance",
                    "torque_constant",
                    "back_emf_constant",
                    "current_limit",
                    "voltage_limit",
                ],
                "gears" => &["ratio", "stiffness", "damping", "backlash"],
                "friction" => &[
                    "viscous",
                    "dynamic",
                    "static_max",
                    "stick_velocity",
                    "numerical_damping",
                ],
                _ => &["stiffness", "rest"],
            };
            p.known(&ef, allowed)?;
            for key in allowed {
                let Some(x) = p.number(&mut ef, key)? else {
                    continue;
                };
                let s = Scalar::Literal(x);
                match (kind.as_str(), *key) {
                    ("motors", "resistance") => model.motors[k].resistance = s,
                    ("motors", "inductance") => model.motors[k].inductance = s,
                    ("motors", "torque_constant") => model.motors[k].torque_constant = s,
                    ("motors", "back_emf_constant") => model.motors[k].back_emf_constant = s,
                    ("motors", "current_limit") => model.motors[k].current_limit = Some(s),
                    ("motors", "voltage_limit") => model.motors[k].voltage_limit = Some(s),
                    ("gears", "ratio") => model.gears[k].ratio = s,
                    ("gears", "stiffness") => model.gears[k].stiffness = s,
                    ("gears", "damping") => model.gears[k].damping = s,
                    ("gears", "backlash") => model.gears[k].backlash = s,
                    ("friction", "viscous") => model.friction[k].viscous = s,
                    ("friction", "dynamic") => model.friction[k].dynamic = s,
                    ("friction", "static_max") => model.friction[k].static_max = s,
                    ("friction", "stick_velocity") => model.friction[k].stick_velocity = Some(s),
                    ("friction", "numerical_damping") => model.friction[k].numerical_damping = s,
                    ("springs", "stiffness") => model.springs[k].stiffness = s,
                    _ => model.springs[k].rest = s,
                }
            }
            if let Err(e) = model.drivetrain(&model.default_values()) {
                let key = e.field.rsplit('.').next().unwrap_or("").to_string();
                return Err(p.err(
                    join(&ep, &key),
                    e.value.clone(),
                    format!("{} (model {})", e.reason, e.file),
                ));
            }
        }
    }
    Ok(())
}

/// The TOML document of scenario text, or its syntax error.
pub(super) fn document(text: &str, path: &Path) -> R<toml::Table> {
    text.parse().map_err(|e: toml::de::Error| ScenarioError {
        file: path.display().to_string(),
        field: "(syntax)".into(),
        value: "-".into(),
        reason: e.to_string().trim().replace('\n', " "),
    })
}

/// Validates a scenario document; `load_model` reads the model file it names.
pub(super) fn scenario(
    table: toml::Table,
    path: &Path,
    load_model: impl FnOnce(&Path) -> R<Model>,
) -> R<Scenario> {
    let file = path.display().to_string();
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut p = Parser {
        file: file.clone(),
        dir,
        tables: HashMap::new(),
    };
    let mut top = Fields {
        path: String::new(),
        table,
    };
    p.known(
        &top,
        &[
            "description",
            "model",
            "backend",
            "duration",
            "parameters",
            "drivetrain",
            "initial",
            "base_motion",
            "disturbances",
            "control",
            "integrator",
            "output",
        ],
    )?;
    let description = p.string(&mut top, "description")?.unwrap_or_default();

    // model, and its overrides
    let model_name = p.string(&mut top, "model")?.ok_or_else(|| {
        p.err(
            "model",
            "(missing)",
            "required field: the model file, relative to this file",
        )
    })?;
    let model_path = p.resolve(&model_name);
    if model_path.is_dir() {
        return Err(p.err(
            "model",
            format!("{model_name:?}"),
            format!("is a folder, not a model file ({})", model_path.display()),
        ));
    }
    if !model_path.exists() {
        return Err(p.err(
            "model",
            format!("{model_name:?}"),
            format!("model file not found ({})", model_path.display()),
        ));
    }
    let mut model = load_model(&model_path)?;
    let backend = p.choice(
        &mut top,
        "backend",
        &[
            ("generated", Backend::Generated),
            ("newton-euler", Backend::NewtonEuler),
            ("auto", Backend::Auto),
        ],
        Backend::Auto,
    )?;
    if let Some(mut f) = p.sub(&mut top, "parameters")? {
        for (name, v) in std::mem::take(&mut f.table) {
            let path = join("parameters", &name);
            let x = p.number_value(&path, &v)?;
            if model.parameter_index(&name).is_none() {
                let names: Vec<&str> = model.parameters.iter().map(|q| q.name.as_str()).collect();
                return Err(p.err(
                    path,
                    format!("{x}"),
                    format!(
                        "the model has no parameter of that name (parameters: {})",
                        names.join(", ")
                    ),
                ));
            }
            model.set_parameter(&name, x).map_err(|e| {
                p.err(
                    &path,
                    format!("{x}"),
                    format!("makes the model invalid: {e}"),
                )
            })?;
        }
    }
    if let Some(f) = p.sub(&mut top, "drivetrain")? {
        drivetrain_overrides(&p, &mut model, f)?;
    }
    let coords: Vec<String> = model.coordinates().iter().map(|s| s.to_string()).collect();
    let motors: Vec<String> = model.motors.iter().map(|m| m.name.clone()).collect();
    let gears: Vec<String> = model.gears.iter().map(|g| g.name.clone()).collect();
    let drivetrain = model.drivetrain(&model.default_values())?;
    let n = coords.len();

    // duration first: table profiles are checked against it
    let duration = p
        .positive(&mut top, "duration")?
        .ok_or_else(|| p.err("duration", "(missing)", "required field (s)"))?;

    // integrator
    let integrator = {
        let mut f = p
            .sub(&mut top, "integrator")?
            .ok_or_else(|| p.err("integrator", "(missing)", "required table (at least step)"))?;
        p.known(
            &f,
            &[
                "method",
                "step",
                "relative_tolerance",
                "absolute_tolerance",
                "switching",
            ],
        )?;
        use IntegrationMethod::*;
        let method = p.choice(
            &mut f,
            "method",
            &[
                ("euler", Euler),
                ("constant-acceleration", ConstantAcceleration),
                ("heun", Heun),
                ("rk4", Rk4),
                ("rk10", Rk10),
                ("dopri5", Dopri5),
                ("dop853", Dop853),
            ],
            Rk4,
        )?;
        let step = p
            .positive(&mut f, "step")?
            .ok_or_else(|| p.err("integrator.step", "(missing)", "required field (s)"))?;
        if step > duration {
            return Err(p.err(
                "integrator.step",
                format!("{step}"),
                format!("must not exceed the duration ({duration} s)"),
            ));
        }
        let steps = duration / step;
        if steps > MAX_STEPS {
            return Err(p.err(
                "integrator.step",
                format!("{step}"),
                format!(
                    "the run would take duration / step = {steps:.3e} steps, above the limit of {MAX_STEPS:e} \
                     (a larger step or a shorter duration; for a longer run, several scenarios)"
                ),
            ));
        }
        let rtol = p.positive(&mut f, "relative_tolerance")?;
        let atol = p.positive(&mut f, "absolute_tolerance")?;
        if !method.is_adaptive() {
            if let Some(x) = rtol.or(atol) {
                let key = if rtol.is_some() {
                    "relative_tolerance"
                } else {
                    "absolute_tolerance"
                };
                return Err(p.err(
                    join("integrator", key),
                    format!("{x}"),
                    format!(
                        "tolerances apply to dopri5 and dop853 only, not {}",
                        method.name()
                    ),
                ));
            }
        }
        let switching = p.choice(
            &mut f,
            "switching",
            &[
                ("thesis", SwitchingPolicy::Thesis),
                ("located", SwitchingPolicy::Located),
            ],
            SwitchingPolicy::Thesis,
        )?;
        IntegratorSettings {
            method,
            step,
            relative_tolerance: rtol.unwrap_or(1e-6),
            absolute_tolerance: atol.unwrap_or(1e-9),
            switching,
        }
    };

    // initial state: q (NAME, NAME_deg), q̇ (NAME_dot, NAME_dot_deg), i_MOTOR, theta_b_GEAR(_deg)
    let mut initial = InitialState {
        q: vec![0.0; n],
        qd: vec![0.0; n],
        currents: vec![0.0; motors.len()],
        backlash: vec![None; gears.len()],
    };
    if let Some(f) = p.sub(&mut top, "initial")? {
        // key -> (slot kind, index, scale)
        let mut keys: Vec<(String, u8, usize, f64)> = Vec::new();
        for (i, c) in coords.iter().enumerate() {
            keys.push((c.clone(), 0, i, 1.0));
            keys.push((format!("{c}_deg"), 0, i, DEG));
            keys.push((format!("{c}_dot"), 1, i, 1.0));
            keys.push((format!("{c}_dot_deg"), 1, i, DEG));
        }
        for (i, m) in motors.iter().enumerate() {
            keys.push((format!("i_{m}"), 2, i, 1.0));
        }
        for (i, g) in gears.iter().enumerate() {
            keys.push((format!("theta_b_{g}"), 3, i, 1.0));
            keys.push((format!("theta_b_{g}_deg"), 3, i, DEG));
        }
        let mut seen: Vec<(u8, usize, String)> = Vec::new();
        for (key, v) in f.table {
            let path = join("initial", &key);
            let Some((_, slot, i, scale)) = keys.iter().find(|k| k.0 == key).cloned() else {
                let mut valid: Vec<String> = coords
                    .iter()
                    .flat_map(|c| [c.clone(), format!("{c}_dot")])
                    .collect();
                valid.extend(motors.iter().map(|m| format!("i_{m}")));
                valid.extend(gears.iter().map(|g| format!("theta_b_{g}")));
                return Err(p.err(path, show(&v), format!("no coordinate, rate, motor current or backlash angle of that name (valid: {}; angles and rates also as NAME_deg)", valid.join(", "))));
            };
            if let Some((_, _, other)) = seen.iter().find(|s| s.0 == slot && s.1 == i) {
                return Err(p.err(
                    path,
                    show(&v),
                    format!("the same initial value is also given as {other}"),
                ));
            }
            seen.push((slot, i, key.clone()));
            let x = p.number_value(&path, &v)? * scale;
            match slot {
                0 => initial.q[i] = x,
                1 => initial.qd[i] = x,
                2 => initial.currents[i] = x,
                _ => {
                    let eta = drivetrain.gears[i].backlash;
                    if x.abs() > eta {
                        return Err(p.err(
                            path,
                            show(&v),
                            format!(
                                "|theta_b| must be <= the backlash eta = {eta} rad of gear {}",
                                gears[i]
                            ),
                        ));
                    }
                    initial.backlash[i] = Some(x);
                }
            }
        }
    }

    // base motion: channels named by the model's base angles, and x, y, z (position of a in G)
    let base_motion = {
        let mut channels: Vec<String> = model.base.angles.to_vec();
        channels.extend(["x", "y", "z"].map(String::from));
        let mut bm = crate::profiles::BaseMotionProfiles::fixed();
        if let Some(f) = p.sub(&mut top, "base_motion")? {
            let mut given = [false; 6];
            for (key, v) in f.table {
                let path = join("base_motion", &key);
                let (name, scale) = match key.strip_suffix("_deg") {
                    Some(base) if channels[..3].iter().any(|c| c == base) => (base, DEG),
                    _ => (key.as_str(), 1.0),
                };
                let Some(i) = channels.iter().position(|c| c == name) else {
                    return Err(p.err(path, show(&v), format!("no base-motion channel of that name (valid: {}; angles also as NAME_deg)", channels.join(", "))));
                };
                if given[i] {
                    return Err(p.err(
                        path,
                        show(&v),
                        format!("{name} is given twice (as {name} and {name}_deg)"),
                    ));
                }
                given[i] = true;
                let shown = show(&v);
                let prof = p.profile(&path, v, scale, duration)?;
                if !prof.is_smooth() {
                    return Err(p.err(path, shown, "base motion needs consistent rates and accelerations: use a constant, \"sine\", \"sines\" or \"table\""));
                }
                if i < 3 {
                    bm.angles[i] = prof
                } else {
                    bm.position[i - 3] = prof
                }
            }
        }
        bm
    };

    // disturbances, N m per joint
    let disturbances = match p.sub(&mut top, "disturbances")? {
        None => JointTorqueProfiles {
            per_joint: vec![None; n],
        },
        Some(f) => JointTorqueProfiles {
            per_joint: p.named_profiles(f, &coords, "joint coordinate", false, duration)?,
        },
    };

    // control
    let mut control = ControlSettings {
        period: integrator.step,
        delay: 1,
        initial_voltages: vec![0.0; motors.len()],
    };
    let mut controller = crate::control::ScenarioController {
        open_loop: OpenLoop {
            voltages: vec![None; motors.len()],
        },
        axes: Vec::new(),
    };
    if let Some(mut f) = p.sub(&mut top, "control")? {
        p.known(
            &f,
            &["period", "delay", "initial_voltage", "open_loop", "pid"],
        )?;
        control.period = p
            .positive(&mut f, "period")?
            .ok_or_else(|| p.err("control.period", "(missing)", "required field (s)"))?;
        let h = integrator.step;
        if h > control.period {
            return Err(p.err(
                "integrator.step",
                format!("{h}"),
                format!("must not exceed the control period ({} s)", control.period),
            ));
        }
        let ratio = control.period / h;
        if !integrator.method.is_adaptive() && (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err(p.err(
                "control.period",
                format!("{}", control.period),
                format!(
                    "must be a whole number of integration steps (step {h} s gives {ratio} steps)"
                ),
            ));
        }
        control.delay = p.whole(&mut f, "delay", 0)?.unwrap_or(1);
        let periods = (duration / control.period).ceil();
        if control.delay as f64 > periods.min(MAX_DELAY as f64) {
            return Err(p.err(
                "control.delay",
                format!("{}", control.delay),
                format!(
                    "must not exceed the run's {periods} control periods nor {MAX_DELAY} \
                     (the hold stores every pending output)"
                ),
            ));
        }
        if let Some(iv) = p.sub(&mut f, "initial_voltage")? {
            let path = iv.path.clone();
            for (k, v) in iv.table {
                let fp = join(&path, &k);
                let Some(i) = motors.iter().position(|m| *m == k) else {
                    return Err(p.err(
                        fp,
                        show(&v),
                        format!("no motor of that name (motors: {})", motors.join(", ")),
                    ));
                };
                control.initial_voltages[i] = p.number_value(&fp, &v)?;
            }
        }
        if let Some(ol) = p.sub(&mut f, "open_loop")? {
            controller.open_loop.voltages =
                p.named_profiles(ol, &motors, "motor", false, duration)?;
        }
        if let Some(pid) = p.sub(&mut f, "pid")? {
            let mut driven: Vec<Option<String>> = controller
                .open_loop
                .voltages
                .iter()
                .map(|v| {
                    v.as_ref()
                        .map(|_| "an open-loop voltage (control.open_loop)".to_string())
                })
                .collect();
            for (joint_name, v) in pid.table {
                let ap = join("control.pid", &joint_name);
                let Some(joint) = coords.iter().position(|c| *c == joint_name) else {
                    return Err(p.err(
                        ap,
                        "{...}",
                        format!(
                            "no joint coordinate of that name (coordinates: {})",
                            coords.join(", ")
                        ),
                    ));
                };
                // the motor: via the gear whose load is this joint, else the motor on the joint
                let via_gear = drivetrain
                    .gears
                    .iter()
                    .find(|g| g.load == joint)
                    .and_then(|g| {
                        drivetrain
                            .motors
                            .iter()
                            .position(|m| m.joint == g.rotor)
                            .map(|k| (k, g.ratio.signum()))
                    });
                let direct = drivetrain
                    .motors
                    .iter()
                    .position(|m| m.joint == joint)
                    .map(|k| (k, 1.0));
                let Some((motor, sign)) = via_gear.or(direct) else {
                    return Err(p.err(ap, "{...}", "no motor drives this joint (neither a motor on it nor a gear whose load it is, with a motor on the rotor)"));
                };
                if let Some(by) = &driven[motor] {
                    return Err(p.err(
                        ap,
                        "{...}",
                        format!("motor {} is already driven by {by}", motors[motor]),
                    ));
                }
                driven[motor] = Some(format!("the PID of {joint_name}"));
                let mut af = p.fields(&ap, v)?;
                p.known(
                    &af,
                    &[
                        "kp",
                        "ki",
                        "kd",
                        "derivative_filter",
                        "reference",
                        "reference_deg",
                        "output_limit",
                        "anti_windup",
                        "tracking_time",
                    ],
                )?;
                let kp = p
                    .non_negative(&mut af, "kp")?
                    .ok_or_else(|| p.err(join(&ap, "kp"), "(missing)", "required field (V/rad)"))?;
                let ki = p.non_negative(&mut af, "ki")?.unwrap_or(0.0);
                let kd = p.non_negative(&mut af, "kd")?.unwrap_or(0.0);
                let derivative_filter =
                    p.non_negative(&mut af, "derivative_filter")?.unwrap_or(0.0);
                let reference = match (
                    af.table.remove("reference"),
                    af.table.remove("reference_deg"),
                ) {
                    (Some(_), Some(v)) => {
                        return Err(p.err(
                            join(&ap, "reference_deg"),
                            show(&v),
                            "give reference or reference_deg, not both",
                        ));
                    }
                    (Some(v), None) => p.profile(&join(&ap, "reference"), v, 1.0, duration)?,
                    (None, Some(v)) => p.profile(&join(&ap, "reference_deg"), v, DEG, duration)?,
                    (None, None) => Profile::Constant(0.0),
                };
                let output_limit = p
                    .positive(&mut af, "output_limit")?
                    .or(drivetrain.motors[motor].voltage_limit)
                    .unwrap_or(f64::INFINITY);
                let kind = p.choice(
                    &mut af,
                    "anti_windup",
                    &[("conditional", 0u8), ("back-calculation", 1u8)],
                    0,
                )?;
                let tracking = p.positive(&mut af, "tracking_time")?;
                let anti_windup = match (kind, tracking) {
                    (0, None) => AntiWindup::ConditionalIntegration,
                    (0, Some(t)) => {
                        return Err(p.err(
                            join(&ap, "tracking_time"),
                            format!("{t}"),
                            "applies to anti_windup = \"back-calculation\" only",
                        ));
                    }
                    (_, Some(t)) => AntiWindup::BackCalculation { tracking_time: t },
                    (_, None) => {
                        return Err(p.err(
                            join(&ap, "tracking_time"),
                            "(missing)",
                            "required with anti_windup = \"back-calculation\" (s)",
                        ));
                    }
                };
                let gains = PidGains {
                    kp,
                    ki,
                    kd,
                    derivative_filter,
                };
                controller.axes.push(PidAxis {
                    joint,
                    joint_name: joint_name.clone(),
                    motor,
                    sign,
                    reference,
                    pid: Pid::new(gains, output_limit, anti_windup, control.period),
                });
            }
            controller.axes.sort_by_key(|a| a.joint);
        }
    }

    // output
    let output = match p.sub(&mut top, "output")? {
        None => OutputSettings {
            decimation: 1,
            interval: None,
        },
        Some(mut f) => {
            p.known(&f, &["decimation", "interval"])?;
            let decimation = p.whole(&mut f, "decimation", 1)?;
            let interval = p.positive(&mut f, "interval")?;
            if let (Some(d), Some(i)) = (decimation, interval) {
                return Err(p.err(
                    "output.interval",
                    format!("{i}"),
                    format!("give decimation ({d}) or interval, not both"),
                ));
            }
            if let Some(i) = interval.filter(|&i| i > duration) {
                return Err(p.err(
                    "output.interval",
                    format!("{i}"),
                    format!("must not exceed the duration ({duration} s)"),
                ));
            }
            OutputSettings {
                decimation: decimation.unwrap_or(1),
                interval,
            }
        }
    };

    Ok(Scenario {
        source: path.to_path_buf(),
        description,
        model_path,
        model,
        backend,
        duration,
        initial,
        base_motion,
        disturbances,
        controller,
        control,
        integrator,
        output,
    })
}
