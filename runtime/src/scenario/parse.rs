//! Scenario document to [`Scenario`]: serde reads the format ([`super::raw`]: unknown keys,
//! missing keys, wrong types and non-finite numbers refused with their path), then one resolve
//! function per section checks ranges, names and cross references against the model. Profiles
//! are resolved in [`super::resolve_profiles`], `[control]` in [`super::resolve_control`].

use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use super::overrides::ModelEdit;
use super::raw::*;
use super::table::Table;
use super::*;
use crate::input::{
    InputError, Number, Whole, deserialize_document, location_of, quoted, show, value_at,
};
use crate::integrate::AdaptiveOptions;
use crate::model::Drivetrain;

pub(super) const DEG: f64 = PI / 180.0;
const DOC: &str = "docs/scenario-format.md";

/// Most integration steps (`duration / step`) a run may take: a step or a duration at the edge
/// of f64 is refused rather than run for ever.
pub const MAX_STEPS: f64 = 1e9;

/// Longest hold delay, control periods (the hold keeps `delay × motors` pending voltages).
pub const MAX_DELAY: usize = 100_000;

pub(super) type R<T> = Result<T, InputError>;

/// What the resolve functions share: the file and its document for messages, its folder for
/// relative names, the table files read so far, and the run's duration (tables must cover it).
pub(super) struct Resolver {
    pub file: String,
    pub doc: toml::Table,
    pub dir: PathBuf,
    pub tables: HashMap<PathBuf, Table>,
    pub duration: f64,
}

impl Resolver {
    pub fn err(
        &self,
        field: impl Into<String>,
        value: impl Into<String>,
        reason: impl Into<String>,
    ) -> InputError {
        InputError::new(self.file.clone(), field, value, reason)
    }

    /// The value at `field` as the document writes it (strings quoted, cut to ~80 characters).
    pub fn written(&self, field: &str) -> String {
        value_at(&self.doc, field).map_or_else(|| "-".into(), show)
    }

    /// `x`, refused unless `x > 0`.
    pub fn positive(&self, field: &str, x: Number) -> R<f64> {
        if x.0 > 0.0 {
            Ok(x.0)
        } else {
            Err(self.err(field, format!("{}", x.0), "must be > 0"))
        }
    }

    /// `x`, refused unless `x >= 0`.
    pub fn non_negative(&self, field: &str, x: Number) -> R<f64> {
        if x.0 >= 0.0 {
            Ok(x.0)
        } else {
            Err(self.err(field, format!("{}", x.0), "must be >= 0"))
        }
    }

    /// A whole number `>= min`.
    pub fn whole(&self, field: &str, x: Whole, min: i64) -> R<usize> {
        usize::try_from(x.0)
            .ok()
            .filter(|_| x.0 >= min)
            .ok_or_else(|| {
                self.err(
                    field,
                    format!("{}", x.0),
                    format!("must be a whole number >= {min}"),
                )
            })
    }

    /// The path of a file named at `field` (relative to the scenario's folder), refused when it
    /// is a folder or does not exist.
    pub fn existing_file(&self, field: &str, name: &str, what: &str) -> R<PathBuf> {
        let full = self.dir.join(name);
        let problem = if full.is_dir() {
            format!("is a folder, not a {what} file")
        } else if !full.exists() {
            format!("{what} file not found")
        } else {
            return Ok(full);
        };
        Err(self.err(
            field,
            quoted(name),
            format!("{problem} ({})", full.display()),
        ))
    }
}

/// The TOML document of scenario text, or its syntax error (placed at the error's span).
pub(super) fn document(text: &str, path: &Path) -> R<toml::Table> {
    text.parse().map_err(|e: toml::de::Error| {
        let mut error = InputError::new(
            path.display().to_string(),
            "(syntax)",
            "-",
            e.to_string().trim().replace('\n', " "),
        );
        error.location = e.span().map(|span| location_of(text, span.start));
        error
    })
}

/// Validates a scenario document; `load_model` reads the model file it names, with the
/// scenario's edits of it.
pub(super) fn scenario(
    doc: toml::Table,
    path: &Path,
    load_model: impl FnOnce(&Path, Vec<ModelEdit>) -> R<Model>,
) -> R<Scenario> {
    let file = path.display().to_string();
    let raw: RawScenario = deserialize_document(&doc, &file, DOC)?;
    let mut r = Resolver {
        file,
        doc,
        dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
        tables: HashMap::new(),
        duration: 0.0,
    };
    let model_path = r.existing_file("model", &raw.model, "model")?;
    let model = load_model(&model_path, r.model_edits(raw.parameters, raw.drivetrain))?;
    let drivetrain = model.drivetrain(&model.default_values())?;
    r.duration = r.positive("duration", raw.duration)?;
    let integrator = r.integrator(raw.integrator)?;
    let initial = r.initial(&model, &drivetrain, raw.initial)?;
    let base_motion = r.base_motion(&model, raw.base_motion)?;
    let disturbances = r.disturbances(&model, raw.disturbances)?;
    let end_loads = r.end_loads(&model, raw.end_loads)?;
    let (control, controller) = r.control(raw.control, &model, &drivetrain, &integrator)?;
    let joint_control = r.joint_control(raw.joint_control, &model, &controller)?;
    let output = r.output(raw.output)?;
    let mut table_files: Vec<PathBuf> = r.tables.into_keys().collect();
    table_files.sort();
    Ok(Scenario {
        source: path.to_path_buf(),
        description: raw.description,
        model_path,
        model,
        backend: raw.backend,
        duration: r.duration,
        initial,
        base_motion,
        disturbances,
        end_loads,
        joint_control,
        controller,
        control,
        integrator,
        output,
        table_files,
    })
}

impl Resolver {
    /// The scenario's own `[parameters]` and `[drivetrain]` values as edits of the model
    /// document, set before the model is parsed (after them, the user's `model.` overrides):
    /// the model is validated once, with the final set of values.
    fn model_edits(&self, parameters: Named<Number>, drivetrain: RawDrivetrain) -> Vec<ModelEdit> {
        let parameters = parameters.into_iter().map(|(name, x)| {
            let field = format!("parameters.{name}");
            ModelEdit::new(vec!["parameters".into(), name], x, field)
        });
        let RawDrivetrain {
            motors,
            gears,
            friction,
            springs,
        } = drivetrain;
        let kinds = [
            ("motors", motors),
            ("gears", gears),
            ("friction", friction),
            ("springs", springs),
        ];
        let drivetrain = kinds.into_iter().flat_map(|(kind, entries)| {
            entries.into_iter().flat_map(move |(name, fields)| {
                fields.into_iter().map(move |(key, x)| {
                    let field = format!("drivetrain.{kind}.{name}.{key}");
                    ModelEdit::new(vec![kind.into(), name.clone(), key], x, field)
                })
            })
        });
        parameters.chain(drivetrain).collect()
    }

    fn integrator(&self, raw: RawIntegrator) -> R<IntegratorSettings> {
        let duration = self.duration;
        let step = self.positive("integrator.step", raw.step)?;
        if step > duration {
            return Err(self.err(
                "integrator.step",
                format!("{step}"),
                format!("must not exceed the duration ({duration} s)"),
            ));
        }
        let steps = duration / step;
        if steps > MAX_STEPS {
            return Err(self.err(
                "integrator.step",
                format!("{step}"),
                format!(
                    "the run would take duration / step = {steps:.3e} steps, above the limit of \
                     {MAX_STEPS:e} (a larger step or a shorter duration; for a longer run, \
                     several scenarios)"
                ),
            ));
        }
        let tolerance = |key: &str, x: Option<Number>, default: f64| -> R<f64> {
            let field = format!("integrator.{key}");
            match x {
                None => Ok(default),
                Some(x) if raw.method.is_adaptive() => self.positive(&field, x),
                Some(x) => Err(self.err(
                    field,
                    format!("{}", x.0),
                    format!(
                        "tolerances apply to dopri5 and dop853 only, not {}",
                        raw.method.name()
                    ),
                )),
            }
        };
        let defaults = AdaptiveOptions::default();
        let relative = tolerance(
            "relative_tolerance",
            raw.relative_tolerance,
            defaults.relative_tolerance[0],
        )?;
        let absolute = tolerance(
            "absolute_tolerance",
            raw.absolute_tolerance,
            defaults.absolute_tolerance[0],
        )?;
        let mut method = raw.method;
        if let Some(options) = method.adaptive_options_mut() {
            *options = AdaptiveOptions::uniform(absolute, relative);
        }
        Ok(IntegratorSettings {
            method,
            step,
            switching: raw.switching,
            accelerations: raw.accelerations,
        })
    }

    /// `[initial]`: flat keys named as the CSV columns (`COORD`, `COORD_dot`, `i_MOTOR`,
    /// `theta_b_GEAR`, angles and rates also as `…_deg`).
    fn initial(
        &self,
        model: &Model,
        drivetrain: &Drivetrain,
        raw: Named<Number>,
    ) -> R<InitialState> {
        let slots = initial_slots(model);
        let mut initial = InitialState {
            q: vec![0.0; model.dof()],
            qd: vec![0.0; model.dof()],
            currents: vec![0.0; model.motors.len()],
            backlash: vec![None; model.gears.len()],
        };
        let mut seen: Vec<(InitialSlot, &str)> = Vec::new();
        for (key, x) in &raw {
            let field = format!("initial.{key}");
            let written = self.written(&field);
            let Some(&(_, slot, scale)) = slots.iter().find(|s| s.0 == *key) else {
                return Err(self.err(field, written, unknown_initial(model)));
            };
            if let Some((_, other)) = seen.iter().find(|s| s.0 == slot) {
                return Err(self.err(
                    field,
                    written,
                    format!("the same initial value is also given as {other}"),
                ));
            }
            seen.push((slot, key));
            let value = x.0 * scale;
            match slot {
                InitialSlot::Angle(i) => initial.q[i] = value,
                InitialSlot::Rate(i) => initial.qd[i] = value,
                InitialSlot::Current(i) => initial.currents[i] = value,
                InitialSlot::Backlash(i) => {
                    let eta = drivetrain.gears[i].backlash;
                    if value.abs() > eta {
                        return Err(self.err(
                            field,
                            written,
                            format!(
                                "|theta_b| must be <= the backlash eta = {eta} rad of gear {}",
                                model.gears[i].name
                            ),
                        ));
                    }
                    initial.backlash[i] = Some(value);
                }
            }
        }
        Ok(initial)
    }

    fn output(&self, raw: Option<RawOutput>) -> R<OutputSettings> {
        let Some(raw) = raw else {
            return Ok(OutputSettings {
                decimation: 1,
                interval: None,
            });
        };
        let decimation = raw
            .decimation
            .map(|d| self.whole("output.decimation", d, 1))
            .transpose()?;
        let interval = raw
            .interval
            .map(|i| self.positive("output.interval", i))
            .transpose()?;
        if let (Some(d), Some(i)) = (decimation, interval) {
            return Err(self.err(
                "output.interval",
                format!("{i}"),
                format!("give decimation ({d}) or interval, not both"),
            ));
        }
        if let Some(i) = interval.filter(|&i| i > self.duration) {
            return Err(self.err(
                "output.interval",
                format!("{i}"),
                format!("must not exceed the duration ({} s)", self.duration),
            ));
        }
        Ok(OutputSettings {
            decimation: decimation.unwrap_or(1),
            interval,
        })
    }
}

/// Which value of the initial state a key of `[initial]` sets.
#[derive(Clone, Copy, PartialEq)]
enum InitialSlot {
    Angle(usize),
    Rate(usize),
    Current(usize),
    Backlash(usize),
}

/// Every key `[initial]` accepts, with its slot and the factor to SI units.
fn initial_slots(model: &Model) -> Vec<(String, InitialSlot, f64)> {
    let mut slots = Vec::new();
    for (i, c) in model.coordinates().iter().enumerate() {
        slots.push((c.to_string(), InitialSlot::Angle(i), 1.0));
        slots.push((format!("{c}_deg"), InitialSlot::Angle(i), DEG));
        slots.push((format!("{c}_dot"), InitialSlot::Rate(i), 1.0));
        slots.push((format!("{c}_dot_deg"), InitialSlot::Rate(i), DEG));
    }
    for (i, m) in model.motors.iter().enumerate() {
        slots.push((format!("i_{}", m.name), InitialSlot::Current(i), 1.0));
    }
    for (i, g) in model.gears.iter().enumerate() {
        slots.push((format!("theta_b_{}", g.name), InitialSlot::Backlash(i), 1.0));
        slots.push((
            format!("theta_b_{}_deg", g.name),
            InitialSlot::Backlash(i),
            DEG,
        ));
    }
    slots
}

/// The reason of an unknown `[initial]` key: the keys there are.
fn unknown_initial(model: &Model) -> String {
    let mut valid: Vec<String> = model
        .coordinates()
        .iter()
        .flat_map(|c| [c.to_string(), format!("{c}_dot")])
        .collect();
    valid.extend(model.motors.iter().map(|m| format!("i_{}", m.name)));
    valid.extend(model.gears.iter().map(|g| format!("theta_b_{}", g.name)));
    format!(
        "no coordinate, rate, motor current or backlash angle of that name (valid: {}; angles \
         and rates also as NAME_deg)",
        valid.join(", ")
    )
}
