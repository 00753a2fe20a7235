//! User overrides (`PATH = VALUE`), set on the TOML documents of the scenario file and of the
//! model file it names before anything is validated, so that the final set of values is checked
//! as a whole. The path grammar is documented in `docs/scenario-format.md`, section "Overrides".

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use toml::{Table, Value};

use super::{InputError, Scenario, parse};
use crate::input::{Number, show, shown};
use crate::model::{Model, sha256_hex};

/// Model sections that the generated code does not depend on (their numbers enter at run time:
/// parameter values, and the drivetrain the runtime adds); edits confined to them keep the model
/// file's sha256, so that the generated code of the file still applies.
const RUN_TIME_SECTIONS: [&str; 5] = ["parameters", "motors", "gears", "friction", "springs"];

/// One user override: a dotted field path and the value it sets.
///
/// A path starting with `model.` addresses the model file the scenario names
/// (`model.parameters.m2`, `model.bodies.body1.mass`, `model.friction.alpha_m.static_max`); any
/// other path addresses the scenario file (`control.pid.alpha.kp`, `integrator.step`,
/// `base_motion.delta_deg.terms[0].amplitude`). An entry of an array of tables is addressed by
/// its `name` (or `joint`) or by `[k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub path: String,
    pub value: Value,
}

/// One step of a path: a table key or an array index.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Segment {
    Key(String),
    Index(usize),
}

impl Override {
    /// An override of `path` (checked against the grammar) to `value`.
    pub fn parse(path: &str, value: Value) -> Result<Override, InputError> {
        let path = path.trim();
        segments(path)
            .map_err(|e| InputError::new("(override)", shown(path), show(&value), e.to_string()))?;
        Ok(Override {
            path: path.into(),
            value,
        })
    }

    /// Whether the path addresses the model file (`model.…`) rather than the scenario.
    pub fn addresses_model(&self) -> bool {
        self.path.starts_with("model.")
    }

    /// `override PATH = VALUE`, as messages quote it.
    fn label(&self) -> String {
        format!("override {} = {}", self.path, show(&self.value))
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.path, self.value)
    }
}

/// `PATH=VALUE`: VALUE is a TOML value (`1e-3`, `"rk4"`, `[1, 2]`, `{ kind = "step", … }`); a
/// word that is not one (`rk4`) is taken as a string.
impl FromStr for Override {
    type Err = InputError;

    fn from_str(text: &str) -> Result<Override, InputError> {
        let error = |reason: &str| InputError::new("(override)", shown(text), "-", reason);
        let (path, value) = text
            .split_once('=')
            .ok_or_else(|| error("expected PATH=VALUE, e.g. control.pid.alpha.kp=400"))?;
        let value = toml_value(value.trim()).ok_or_else(|| {
            error(
                "the value is not a TOML value (a number, \"string\", true, [array] or { table })",
            )
        })?;
        Override::parse(path, value)
    }
}

/// A TOML value written alone, or a bare word as a string.
fn toml_value(text: &str) -> Option<Value> {
    if let Ok(mut table) = format!("v = {text}").parse::<Table>()
        && table.len() == 1
    {
        return table.remove("v");
    }
    let bare_word = !text.is_empty()
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.+".contains(c));
    bare_word.then(|| Value::String(text.into()))
}

/// The steps of a path: keys (letters, digits, `_`, `-`) joined by `.`, each optionally followed
/// by `[index]`s.
fn segments(path: &str) -> Result<Vec<Segment>, PathError> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        let valid_key = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_key {
            return Err(PathError::NotAKey(shown(part)));
        }
        out.push(Segment::Key(key.into()));
        while !rest.is_empty() {
            let close = rest.find(']').filter(|_| rest.starts_with('['));
            let index = close.and_then(|c| rest[1..c].parse::<usize>().ok());
            let (Some(close), Some(index)) = (close, index) else {
                return Err(PathError::NotAnIndex(shown(part)));
            };
            out.push(Segment::Index(index));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
}

/// Why a path cannot be set in a document: its grammar, or what it meets on the way.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
enum PathError {
    #[error(
        "{0:?} is not a key: a path is keys of letters, digits, _ and - joined by dots, each \
         optionally followed by [index]"
    )]
    NotAKey(String),
    #[error("{0:?}: an index is a whole number in brackets, e.g. terms[0]")]
    NotAnIndex(String),
    #[error("{here} has {count} entries: index [{index}] is out of range")]
    OutOfRange {
        here: String,
        count: usize,
        index: usize,
    },
    #[error("{here} has no entry named {name:?} (entries: {entries}; or address one by [index])")]
    NoEntry {
        here: String,
        name: String,
        /// The entries' names, `none named` when none has one.
        entries: String,
    },
    #[error("{here} is a table, not an array: [{index}] cannot index it")]
    TableIndexed { here: String, index: usize },
    #[error("{here} is a {kind} ({value}), not a table or an array: nothing can be set inside it")]
    Leaf {
        here: String,
        kind: &'static str,
        value: String,
    },
}

/// Where an override landed in its document, for the messages it causes.
#[derive(Clone, Debug)]
struct Landing {
    /// The overridden file as messages name it.
    file: String,
    /// The field as that file's messages spell it (`bodies[1].mass`).
    field: String,
    /// The path's keys, array entries named by their `name` or `joint` (`motors.R1.resistance`).
    names: Vec<String>,
    /// `override PATH = VALUE`.
    label: String,
}

impl Landing {
    fn push_key(&mut self, key: &str) {
        if !self.field.is_empty() {
            self.field.push('.');
        }
        self.field.push_str(key);
        self.names.push(key.into());
    }

    fn push_entry(&mut self, index: usize, name: Option<String>) {
        self.field.push_str(&format!("[{index}]"));
        self.names.push(name.unwrap_or_else(|| index.to_string()));
    }

    /// Whether an error is about this override's field (or a field inside it, or the table the
    /// override lies in), or about a parameter it sets.
    fn caused(&self, e: &InputError) -> bool {
        let related = |a: &str, b: &str| {
            a == b || [".", "["].iter().any(|s| a.starts_with(&format!("{b}{s}")))
        };
        let same_field = e.file == self.file
            && (related(&e.field, &self.field) || related(&self.field, &e.field));
        let parameter = match self.names.as_slice() {
            [section, name]
                if section == "parameters" && self.label.starts_with("override model.") =>
            {
                let mention = format!("(parameter {name})");
                e.value.contains(&mention) || e.reason.contains(&mention)
            }
            _ => false,
        };
        same_field || parameter
    }
}

/// The name of an array-of-tables entry: its `name` field, else its `joint` (friction, springs).
fn entry_name(v: &Value) -> Option<String> {
    let t = v.as_table()?;
    let name = t.get("name").or_else(|| t.get("joint"))?;
    name.as_str().map(String::from)
}

/// Sets `value` at `path` (already split) in `doc`, creating missing tables and leaf keys.
fn set(doc: &mut Table, path: &[Segment], value: Value, at: &mut Landing) -> Result<(), PathError> {
    let mut root = Value::Table(std::mem::take(doc));
    let result = set_in(&mut root, path, value, at);
    if let Value::Table(t) = root {
        *doc = t;
    }
    result
}

fn set_in(
    node: &mut Value,
    path: &[Segment],
    value: Value,
    at: &mut Landing,
) -> Result<(), PathError> {
    let Some((first, rest)) = path.split_first() else {
        *node = value;
        return Ok(());
    };
    let child = step(node, first, at)?;
    set_in(child, rest, value, at)
}

/// One step down from `node`; an error says why the step is impossible.
fn step<'v>(
    node: &'v mut Value,
    segment: &Segment,
    at: &mut Landing,
) -> Result<&'v mut Value, PathError> {
    let here = if at.field.is_empty() {
        "the file".to_string()
    } else {
        at.field.clone()
    };
    match (node, segment) {
        (Value::Table(t), Segment::Key(key)) => {
            at.push_key(key);
            Ok(t.entry(key.clone())
                .or_insert_with(|| Value::Table(Table::new())))
        }
        (Value::Array(items), Segment::Index(index)) => {
            let count = items.len();
            let item = items.get_mut(*index).ok_or_else(|| PathError::OutOfRange {
                here: here.clone(),
                count,
                index: *index,
            })?;
            at.push_entry(*index, entry_name(item));
            Ok(item)
        }
        (Value::Array(items), Segment::Key(name)) => {
            let Some(index) = items
                .iter()
                .position(|v| entry_name(v).as_deref() == Some(name.as_str()))
            else {
                let names: Vec<String> = items.iter().filter_map(entry_name).collect();
                return Err(PathError::NoEntry {
                    here,
                    name: name.clone(),
                    entries: if names.is_empty() {
                        "none named".into()
                    } else {
                        names.join(", ")
                    },
                });
            };
            at.push_entry(index, Some(name.clone()));
            Ok(&mut items[index])
        }
        (Value::Table(_), Segment::Index(index)) => Err(PathError::TableIndexed {
            here,
            index: *index,
        }),
        (other, _) => Err(PathError::Leaf {
            here,
            kind: other.type_str(),
            value: show(other),
        }),
    }
}

/// Applies one override to the document of `file` (`path` without any `model.` prefix).
fn apply(
    doc: &mut Table,
    o: &Override,
    path: &[Segment],
    file: &Path,
) -> Result<Landing, InputError> {
    let mut at = Landing {
        file: file.display().to_string(),
        field: String::new(),
        names: Vec::new(),
        label: o.label(),
    };
    set(doc, path, o.value.clone(), &mut at).map_err(|e| {
        InputError::new(
            format!("{} ({})", at.file, at.label),
            o.path.clone(),
            show(&o.value),
            e.to_string(),
        )
    })?;
    Ok(at)
}

/// The path of `o` split, the `model.` prefix removed.
fn split(o: &Override) -> Result<Vec<Segment>, InputError> {
    let mut path = segments(&o.path).map_err(|e| {
        InputError::new("(override)", shown(&o.path), show(&o.value), e.to_string())
    })?;
    if o.addresses_model() {
        path.remove(0);
    }
    Ok(path)
}

/// A value the scenario file itself sets in its model (`[parameters] m2`,
/// `[drivetrain.gears.gear1] backlash`): the model path, the value, and the scenario field.
pub(super) struct ModelEdit {
    /// Keys in the model document: `parameters.NAME`, or `KIND.ENTRY.FIELD` (entries by name).
    path: Vec<String>,
    value: f64,
    /// The scenario field that sets it, e.g. `drivetrain.gears.gear1.backlash`.
    field: String,
}

impl ModelEdit {
    pub(super) fn new(path: Vec<String>, value: Number, field: String) -> ModelEdit {
        ModelEdit {
            path,
            value: value.0,
            field,
        }
    }
}

/// Where a scenario edit landed in the model document (`gears[0].backlash`).
struct EditLanding {
    model_field: String,
    scenario_field: String,
    value: f64,
}

/// The model document with the scenario's edits and the user's model overrides set, its sha256
/// and where they landed.
struct EditedModel {
    /// The model file's text (errors not caused by an edit are placed in it).
    text: String,
    doc: Table,
    sha256: String,
    edits: Vec<EditLanding>,
    landings: Vec<Landing>,
}

/// Reads the model file and sets the scenario's edits, then the user's model overrides (which
/// win), on its document. The sha256 stays the file's when only [`RUN_TIME_SECTIONS`] changed
/// (same parameter names in the same order); otherwise it is the hash of the edited document,
/// which no generated code carries.
fn edit_model(
    path: &Path,
    edits: &[ModelEdit],
    overrides: &[&Override],
    scenario: &str,
) -> Result<EditedModel, InputError> {
    let text = crate::input::read_input_text(path)?;
    let original = Model::parse_document(&text, path)?;
    let mut doc = original.clone();
    let edits = edits
        .iter()
        .map(|edit| set_edit(&mut doc, edit, path, scenario))
        .collect::<Result<Vec<EditLanding>, InputError>>()?;
    let mut landings = Vec::new();
    for o in overrides {
        landings.push(apply(&mut doc, o, &split(o)?, path)?);
    }
    let sha256 = if same_mechanism(&original, &doc) {
        sha256_hex(text.as_bytes())
    } else {
        sha256_hex(toml::to_string(&doc).unwrap_or_default().as_bytes())
    };
    Ok(EditedModel {
        text,
        doc,
        sha256,
        edits,
        landings,
    })
}

/// Sets one scenario edit on the model document; the parameter or drivetrain entry must exist
/// (an edit changes the model's values, it adds nothing).
fn set_edit(
    doc: &mut Table,
    edit: &ModelEdit,
    path: &Path,
    scenario: &str,
) -> Result<EditLanding, InputError> {
    let (section, name) = (edit.path[0].as_str(), edit.path[1].as_str());
    let names: Vec<String> = match doc.get(section) {
        Some(Value::Table(t)) => t.keys().cloned().collect(),
        Some(Value::Array(entries)) => entries.iter().filter_map(entry_name).collect(),
        _ => Vec::new(),
    };
    if !names.iter().any(|n| n == name) {
        let (field, value, reason) = if section == "parameters" {
            let reason = "the model has no parameter of that name (parameters";
            (edit.field.clone(), format!("{}", edit.value), reason.into())
        } else {
            let what = if section == "motors" || section == "gears" {
                "name"
            } else {
                "joint (entries are named by their joint)"
            };
            let entry = format!("drivetrain.{section}.{name}");
            let reason = format!("the model has no {section} entry with that {what} (valid");
            (entry, "{...}".into(), reason)
        };
        let reason = format!("{reason}: {})", names.join(", "));
        return Err(InputError::new(scenario, field, value, reason));
    }
    let mut at = Landing {
        file: path.display().to_string(),
        field: String::new(),
        names: Vec::new(),
        label: String::new(),
    };
    let keys: Vec<Segment> = edit.path.iter().cloned().map(Segment::Key).collect();
    set(doc, &keys, Value::Float(edit.value), &mut at).map_err(|e| {
        InputError::new(
            scenario,
            &edit.field,
            format!("{}", edit.value),
            e.to_string(),
        )
    })?;
    Ok(EditLanding {
        model_field: at.field,
        scenario_field: edit.field.clone(),
        value: edit.value,
    })
}

/// Whether two model documents differ at most in [`RUN_TIME_SECTIONS`], with the same parameter
/// names in the same order (the generated code indexes parameters by position).
fn same_mechanism(a: &Table, b: &Table) -> bool {
    let parameter_names = |t: &Table| -> Option<Vec<String>> {
        t.get("parameters")
            .and_then(Value::as_table)
            .map(|p| p.keys().cloned().collect())
    };
    let mechanism = |t: &Table| -> Table {
        let mut t = t.clone();
        RUN_TIME_SECTIONS.iter().for_each(|k| {
            t.remove(*k);
        });
        t
    };
    parameter_names(a) == parameter_names(b) && mechanism(a) == mechanism(b)
}

/// `e` with the overrides that caused it named after its file.
fn annotate(e: InputError, landings: &[Landing]) -> InputError {
    let causes: Vec<&str> = landings
        .iter()
        .filter(|l| l.caused(&e))
        .map(|l| l.label.as_str())
        .collect();
    if causes.is_empty() {
        return e;
    }
    InputError {
        file: format!("{} ({})", e.file, causes.join(", ")),
        ..e
    }
}

/// A model error caused by a scenario edit, told at the scenario field: a parameter the error
/// names makes the model invalid; an error inside an edited drivetrain entry is that entry's.
fn blame(e: InputError, edits: &[EditLanding], scenario: &str) -> InputError {
    for edit in edits {
        if let Some(name) = edit.model_field.strip_prefix("parameters.") {
            let mention = format!("(parameter {name})");
            if e.field == edit.model_field
                || e.value.contains(&mention)
                || e.reason.contains(&mention)
            {
                let reason = format!("makes the model invalid: {e}");
                return InputError::new(
                    scenario,
                    &edit.scenario_field,
                    format!("{}", edit.value),
                    reason,
                );
            }
            continue;
        }
        let model_entry = edit
            .model_field
            .rsplit_once('.')
            .map_or("", |(entry, _)| entry);
        let scenario_entry = edit
            .scenario_field
            .rsplit_once('.')
            .map_or("", |(entry, _)| entry);
        if let Some(key) = e.field.strip_prefix(&format!("{model_entry}.")) {
            let reason = format!("{} (model {})", e.reason, e.file);
            return InputError::new(
                scenario,
                format!("{scenario_entry}.{key}"),
                e.value.clone(),
                reason,
            );
        }
    }
    e
}

/// Loads scenario text with user overrides applied to the documents before any validation (see
/// [`Scenario::from_file_with_overrides`]); errors are placed in the files where they can be.
pub(super) fn load(
    text: &str,
    path: &Path,
    overrides: &[Override],
) -> Result<Scenario, InputError> {
    let mut scenario = parse::document(text, path)?;
    let file = path.display().to_string();
    let (model_side, scenario_side): (Vec<&Override>, Vec<&Override>) =
        overrides.iter().partition(|o| o.addresses_model());
    let mut landings = Vec::new();
    for o in scenario_side {
        landings.push(apply(&mut scenario, o, &split(o)?, path)?);
    }
    let result = parse::scenario(scenario, path, |model, edits| {
        let edited = edit_model(model, &edits, &model_side, &file)?;
        let model_file = model.display().to_string();
        Model::from_document(edited.doc, model, edited.sha256).map_err(|e| {
            let e = annotate(e, &edited.landings);
            blame(e, &edited.edits, &file).located_in(&model_file, &edited.text)
        })
    });
    result.map_err(|e| annotate(e, &landings).located_in(&file, text))
}

impl Scenario {
    /// Loads a scenario file with overrides applied to the files' documents before any
    /// validation, so that the final set of values is validated as a whole. Overrides are applied
    /// in order (a later one wins) and take precedence over everything in the files, the
    /// scenario's own `[parameters]` and `[drivetrain]` included. Errors caused by an overridden
    /// value name it: `scenarios/gimbal_step.toml (override control.pid.alpha.kp = -1): …`.
    pub fn from_file_with_overrides(
        path: impl AsRef<Path>,
        overrides: &[Override],
    ) -> Result<Scenario, InputError> {
        let path = path.as_ref();
        load(&crate::input::read_input_text(path)?, path, overrides)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_split_into_keys_and_indices() {
        assert_eq!(
            segments("base_motion.delta_deg.terms[0].amplitude").unwrap(),
            vec![
                Segment::Key("base_motion".into()),
                Segment::Key("delta_deg".into()),
                Segment::Key("terms".into()),
                Segment::Index(0),
                Segment::Key("amplitude".into()),
            ]
        );
        for bad in [
            "", "a..b", "a.", ".a", "a[x]", "a[0", "a[-1]", "a b", "a[0]x",
        ] {
            assert!(segments(bad).is_err(), "{bad:?} accepted");
        }
    }

    #[test]
    fn path_equals_value_parses_toml_or_a_bare_word() {
        let o: Override = "integrator.step=1e-4".parse().unwrap();
        assert_eq!(o.value, Value::Float(1e-4));
        let o: Override = "integrator.method = rk10".parse().unwrap();
        assert_eq!(
            (o.path.as_str(), o.value),
            ("integrator.method", Value::String("rk10".into()))
        );
        let o: Override =
            r#"control.pid.alpha.reference_deg={ kind = "step", after = 5, time = 0 }"#
                .parse()
                .unwrap();
        assert!(o.value.is_table());
        assert!("no_equals_sign".parse::<Override>().is_err());
        assert!("a=[1,".parse::<Override>().is_err());
        assert!("a b=1".parse::<Override>().is_err());
    }

    #[test]
    fn long_values_are_cut_in_messages() {
        let long = Value::String("x".repeat(500));
        assert!(show(&long).chars().count() <= crate::input::SHOWN_VALUE_CHARS + 1);
    }
}
