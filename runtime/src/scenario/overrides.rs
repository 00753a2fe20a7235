//! User overrides (`PATH = VALUE`), set on the TOML documents of the scenario file and of the
//! model file it names before anything is validated, so that the final set of values is checked
//! as a whole. The path grammar is documented in `docs/scenario-format.md`, section "Overrides".

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use toml::{Table, Value};

use super::{Scenario, ScenarioError, parse};
use crate::input::{show, shown};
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
enum Segment {
    Key(String),
    Index(usize),
}

impl Override {
    /// An override of `path` (checked against the grammar) to `value`.
    pub fn parse(path: &str, value: Value) -> Result<Override, ScenarioError> {
        let path = path.trim();
        segments(path).map_err(|reason| ScenarioError {
            file: "(override)".into(),
            field: shown(path),
            value: show(&value),
            reason,
        })?;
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
    type Err = ScenarioError;

    fn from_str(text: &str) -> Result<Override, ScenarioError> {
        let error = |reason: &str| ScenarioError {
            file: "(override)".into(),
            field: shown(text),
            value: "-".into(),
            reason: reason.into(),
        };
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
    if let Ok(mut table) = format!("v = {text}").parse::<Table>() {
        if table.len() == 1 {
            return table.remove("v");
        }
    }
    let bare_word = !text.is_empty()
        && text
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "_-.+".contains(c));
    bare_word.then(|| Value::String(text.into()))
}

/// The steps of a path: keys (letters, digits, `_`, `-`) joined by `.`, each optionally followed
/// by `[index]`s.
fn segments(path: &str) -> Result<Vec<Segment>, String> {
    let mut out = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        let valid_key = !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !valid_key {
            return Err(format!(
                "{:?} is not a key: a path is keys of letters, digits, _ and - joined by dots, each optionally followed by [index]",
                shown(part)
            ));
        }
        out.push(Segment::Key(key.into()));
        while !rest.is_empty() {
            let close = rest.find(']').filter(|_| rest.starts_with('['));
            let index = close.and_then(|c| rest[1..c].parse::<usize>().ok());
            let (Some(close), Some(index)) = (close, index) else {
                return Err(format!(
                    "{:?}: an index is a whole number in brackets, e.g. terms[0]",
                    shown(part)
                ));
            };
            out.push(Segment::Index(index));
            rest = &rest[close + 1..];
        }
    }
    Ok(out)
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
    fn caused(&self, e: &ScenarioError) -> bool {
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
fn set(doc: &mut Table, path: &[Segment], value: Value, at: &mut Landing) -> Result<(), String> {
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
) -> Result<(), String> {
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
) -> Result<&'v mut Value, String> {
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
            let item = items.get_mut(*index).ok_or_else(|| {
                format!("{here} has {count} entries: index [{index}] is out of range")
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
                return Err(format!(
                    "{here} has no entry named {name:?} (entries: {}; or address one by [index])",
                    if names.is_empty() {
                        "none named".into()
                    } else {
                        names.join(", ")
                    }
                ));
            };
            at.push_entry(index, Some(name.clone()));
            Ok(&mut items[index])
        }
        (Value::Table(_), Segment::Index(index)) => Err(format!(
            "{here} is a table, not an array: [{index}] cannot index it"
        )),
        (other, _) => Err(format!(
            "{here} is a {} ({}), not a table or an array: nothing can be set inside it",
            other.type_str(),
            show(other)
        )),
    }
}

/// Applies one override to the document of `file` (`path` without any `model.` prefix).
fn apply(
    doc: &mut Table,
    o: &Override,
    path: &[Segment],
    file: &Path,
) -> Result<Landing, ScenarioError> {
    let mut at = Landing {
        file: file.display().to_string(),
        field: String::new(),
        names: Vec::new(),
        label: o.label(),
    };
    set(doc, path, o.value.clone(), &mut at).map_err(|reason| ScenarioError {
        file: format!("{} ({})", at.file, at.label),
        field: o.path.clone(),
        value: show(&o.value),
        reason,
    })?;
    Ok(at)
}

/// The path of `o` split, the `model.` prefix removed.
fn split(o: &Override) -> Result<Vec<Segment>, ScenarioError> {
    let mut path = segments(&o.path).map_err(|reason| ScenarioError {
        file: "(override)".into(),
        field: shown(&o.path),
        value: show(&o.value),
        reason,
    })?;
    if o.addresses_model() {
        path.remove(0);
    }
    Ok(path)
}

/// The model document with the model overrides set, its sha256 and where they landed.
struct EditedModel {
    doc: Table,
    sha256: String,
    landings: Vec<Landing>,
}

/// Reads the model file and sets the model overrides on its document. The sha256 stays the
/// file's when only [`RUN_TIME_SECTIONS`] changed (same parameter names in the same order);
/// otherwise it is the hash of the edited document, which no generated code carries.
fn edit_model(path: &Path, overrides: &[&Override]) -> Result<EditedModel, ScenarioError> {
    let text = Model::read_text(path)?;
    let original = Model::parse_document(&text, path)?;
    let mut doc = original.clone();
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
        doc,
        sha256,
        landings,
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

/// Removes the scenario's own `[parameters]` / `[drivetrain]` entries that a model override
/// replaces, so that the user's value wins.
fn remove_shadowed(scenario: &mut Table, landing: &Landing) {
    let mut keys: Vec<&str> = landing.names.iter().map(String::as_str).collect();
    match keys.first() {
        Some(&"parameters") => {}
        Some(kind) if RUN_TIME_SECTIONS[1..].contains(kind) => keys.insert(0, "drivetrain"),
        _ => return,
    }
    let Some((last, parents)) = keys.split_last() else {
        return;
    };
    let mut table = scenario;
    for key in parents {
        match table.get_mut(*key).and_then(Value::as_table_mut) {
            Some(t) => table = t,
            None => return,
        }
    }
    table.remove(*last);
}

/// The model file a scenario document names, resolved against the scenario's folder.
fn named_model(scenario: &Table, path: &Path) -> Option<PathBuf> {
    let name = scenario.get("model")?.as_str()?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Some(dir.join(name))
}

/// `e` with the overrides that caused it named after its file.
fn annotate(e: ScenarioError, landings: &[Landing]) -> ScenarioError {
    let causes: Vec<&str> = landings
        .iter()
        .filter(|l| l.caused(&e))
        .map(|l| l.label.as_str())
        .collect();
    if causes.is_empty() {
        return e;
    }
    ScenarioError {
        file: format!("{} ({})", e.file, causes.join(", ")),
        ..e
    }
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
    ) -> Result<Scenario, ScenarioError> {
        let path = path.as_ref();
        let text = super::read_text(path)?;
        let mut scenario = parse::document(&text, path)?;
        let (model_side, scenario_side): (Vec<&Override>, Vec<&Override>) =
            overrides.iter().partition(|o| o.addresses_model());
        let mut landings = Vec::new();
        for o in scenario_side {
            landings.push(apply(&mut scenario, o, &split(o)?, path)?);
        }
        let edited = match named_model(&scenario, path) {
            Some(model) if !model_side.is_empty() && model.is_file() => {
                Some(edit_model(&model, &model_side))
            }
            _ => None,
        };
        if let Some(Ok(edit)) = &edited {
            for landing in &edit.landings {
                remove_shadowed(&mut scenario, landing);
            }
            landings.extend(edit.landings.iter().cloned());
        }
        let result = parse::scenario(scenario, path, |model| match edited {
            Some(Ok(edit)) => Model::from_document(edit.doc, model, edit.sha256),
            Some(Err(e)) => Err(e),
            None => Model::from_file(model),
        });
        result.map_err(|e| annotate(e, &landings))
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
