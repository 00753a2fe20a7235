//! The input lines of `eomgen eval` (`docs/eval.md`): one JSON object per line, `q`, `qd`, the
//! base motion and parameter values by name, parsed and checked against the model. Errors are
//! [`InputError`]s naming `stdin line N`, the field, the value and the reason.

use std::collections::BTreeMap;

use eomgen_runtime::input::{InputError, Number, deserialize_with_path};
use eomgen_runtime::{BaseMotion, Model};
use serde::Deserialize;
use serde_json::Value;

use crate::evaluate::BaseInput;

/// One parsed input line: the state, the base motion and every parameter's value.
#[derive(Clone, Debug)]
pub struct Request {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub base: BaseMotion,
    pub parameters: Vec<f64>,
}

/// A JSON value as messages echo it, cut to about 80 characters (on a character boundary).
fn show(v: &Value) -> String {
    eomgen_runtime::input::shown(&v.to_string())
}

/// One input line as written (`docs/eval.md`); base inputs are checked by name against the model.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRequest {
    q: Vec<Number>,
    qd: Vec<Number>,
    #[serde(default)]
    base: BTreeMap<String, Value>,
    #[serde(default)]
    params: BTreeMap<String, Number>,
}

/// The value at a field path (`base.v_a[1]`) of a JSON line, as messages echo it.
fn json_at(line: &Value, field: &str) -> Option<String> {
    let mut node = line;
    for part in field.split('.') {
        let (key, indices) = part.split_at(part.find('[').unwrap_or(part.len()));
        node = node.get(key)?;
        for i in indices.split('[').skip(1) {
            node = node.get(i.strip_suffix(']')?.parse::<usize>().ok()?)?;
        }
    }
    Some(show(node))
}

/// One line parsed and checked against the model (`number`: its line number, for messages;
/// `fixed`: `--fixed`, parameters refused); errors name `stdin line N`, the field, the value and
/// the reason.
pub fn parse_line(
    model: &Model,
    text: &str,
    number: usize,
    fixed: bool,
) -> Result<Request, InputError> {
    let file = format!("stdin line {number}");
    let json: Value = serde_json::from_str(text)
        .map_err(|e| InputError::new(&file, "(syntax)", "-", format!("not valid JSON: {e}")))?;
    let line = Line { model, file, json };
    if !line.json.is_object() {
        let reason = "expected a JSON object {\"q\": [...], \"qd\": [...], ...}";
        return Err(line.err("(line)", show(&line.json), reason));
    }
    let at = |field: &str| json_at(&line.json, field);
    let raw: RawRequest = deserialize_with_path(&line.json, &line.file, "docs/eval.md", at)
        .map_err(|e| InputError {
            reason: e.reason.replace("a table", "an object"),
            ..e
        })?;
    let (q, qd) = (
        line.coordinates("q", raw.q)?,
        line.coordinates("qd", raw.qd)?,
    );
    if fixed && !raw.params.is_empty() {
        let reason = "--fixed evaluates the model's defaults; leave params out";
        return Err(line.err_at("params", reason));
    }
    Ok(Request {
        q,
        qd,
        parameters: line.parameters(&raw.params)?,
        base: line.base_motion(&raw.base)?,
    })
}

type Checked<T> = Result<T, InputError>;

/// An input line being checked: the model, its name in messages (`stdin line N`), its JSON.
struct Line<'a> {
    model: &'a Model,
    file: String,
    json: Value,
}

impl Line<'_> {
    fn err(&self, field: &str, value: String, reason: impl Into<String>) -> InputError {
        InputError::new(&self.file, field, value, reason)
    }

    /// An error at `field`, echoing the value written there.
    fn err_at(&self, field: &str, reason: impl Into<String>) -> InputError {
        let value = json_at(&self.json, field).unwrap_or_default();
        self.err(field, value, reason)
    }

    /// `q` or `qd`: one number per coordinate.
    fn coordinates(&self, field: &str, values: Vec<Number>) -> Checked<Vec<f64>> {
        let n = self.model.dof();
        if values.len() == n {
            return Ok(values.into_iter().map(|x| x.0).collect());
        }
        let names = self.model.coordinates().join(", ");
        Err(self.err_at(field, format!("expected an array of {n} numbers ({names})")))
    }

    /// The model's defaults with the line's `params` set by name.
    fn parameters(&self, params: &BTreeMap<String, Number>) -> Checked<Vec<f64>> {
        let mut parameters = self.model.default_values();
        for (name, x) in params {
            let Some(i) = self.model.parameter_index(name) else {
                let reason = format!("no parameter of that name in model {}", self.model.name);
                return Err(self.err_at(&format!("params.{name}"), reason));
            };
            parameters[i] = x.0;
        }
        Ok(parameters)
    }

    /// A fixed base with the line's `base` inputs set by name.
    fn base_motion(&self, inputs: &BTreeMap<String, Value>) -> Checked<BaseMotion> {
        let mut base = BaseMotion::FIXED;
        for (key, v) in inputs {
            let refuse = |reason: String| self.err(&format!("base.{key}"), show(v), reason);
            let input = BaseInput::find(self.model, key).map_err(|e| refuse(e.to_string()))?;
            let values = base_values(v, input.width())
                .ok_or_else(|| refuse(expected_numbers(input.width())))?;
            input.set(&mut base, &values);
        }
        Ok(base)
    }
}

/// A base input's numbers: one number, or an array of `width` numbers when `width > 1`.
fn base_values(v: &Value, width: usize) -> Option<Vec<f64>> {
    if width == 1 {
        return v.as_f64().map(|x| vec![x]);
    }
    let items = v.as_array().filter(|a| a.len() == width)?;
    items.iter().map(Value::as_f64).collect()
}

fn expected_numbers(width: usize) -> String {
    if width == 1 {
        "expected a finite number".into()
    } else {
        format!("expected an array of {width} numbers")
    }
}
