//! The shared table of bad inputs (`tests/bad_inputs/expectations.toml`): the runtime refuses each
//! model file with the field and reason listed there and accepts its valid variants, as the
//! Python deriver does (`codegen/deriver/tests/test_bad_inputs.py`), and each scenario file with
//! the field, reason and place (line and column) listed there.

use eomgen_runtime::input::Location;
use eomgen_runtime::{Model, Scenario};

const BAD_INPUTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/bad_inputs");

#[derive(serde::Deserialize)]
struct Expectations {
    valid_case: Vec<ValidCase>,
    case: Vec<Case>,
    scenario_case: Vec<ScenarioCase>,
}

/// A valid model next to the bad ones (both parsers accept it).
#[derive(serde::Deserialize)]
struct ValidCase {
    file: String,
}

/// A bad scenario: the field, the reason, and where the message places it (no `line`: nowhere,
/// the field is not written in the file).
#[derive(serde::Deserialize)]
struct ScenarioCase {
    file: String,
    field: String,
    reason: String,
    line: Option<usize>,
    column: Option<usize>,
}

#[derive(serde::Deserialize)]
struct Case {
    file: String,
    field: String,
    reason: String,
}

#[test]
fn the_base_of_the_bad_inputs_is_valid() {
    Model::from_file(format!("{BAD_INPUTS}/models/valid.toml")).unwrap();
}

#[test]
fn the_valid_variants_of_the_bad_inputs_are_accepted() {
    let text = std::fs::read_to_string(format!("{BAD_INPUTS}/expectations.toml")).unwrap();
    let expectations: Expectations = toml::from_str(&text).unwrap();
    assert!(!expectations.valid_case.is_empty());
    for case in &expectations.valid_case {
        let path = format!("{BAD_INPUTS}/models/{}", case.file);
        if let Err(e) = Model::from_file(&path) {
            panic!("{}: refused: {e}", case.file);
        }
    }
}

#[test]
fn each_bad_input_is_refused_naming_its_field() {
    let text = std::fs::read_to_string(format!("{BAD_INPUTS}/expectations.toml")).unwrap();
    let expectations: Expectations = toml::from_str(&text).unwrap();
    assert!(expectations.case.len() >= 30);
    let mut wrong = Vec::new();
    for case in &expectations.case {
        let text = std::fs::read_to_string(format!("{BAD_INPUTS}/models/{}", case.file)).unwrap();
        match Model::from_toml_str(&text, &case.file) {
            Ok(_) => wrong.push(format!("{}: accepted", case.file)),
            Err(e) if (e.file.as_str(), e.field.as_str()) != (&case.file, &case.field) => wrong
                .push(format!(
                    "{}: expected field {}, got {e}",
                    case.file, case.field
                )),
            Err(e) if !e.reason.contains(&case.reason) => wrong.push(format!(
                "{}: expected reason {:?}, got {e}",
                case.file, case.reason
            )),
            Err(_) => {}
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn each_bad_scenario_is_refused_naming_its_field_and_place() {
    let text = std::fs::read_to_string(format!("{BAD_INPUTS}/expectations.toml")).unwrap();
    let expectations: Expectations = toml::from_str(&text).unwrap();
    let dir = format!("{BAD_INPUTS}/scenarios");
    Scenario::from_file(format!("{dir}/valid.toml")).unwrap();
    assert!(expectations.scenario_case.len() >= 15);
    let mut wrong = Vec::new();
    for case in &expectations.scenario_case {
        let path = format!("{dir}/{}", case.file);
        let place = case
            .line
            .zip(case.column)
            .map(|(line, column)| Location { line, column });
        match Scenario::from_file(&path) {
            Ok(_) => wrong.push(format!("{}: accepted", case.file)),
            Err(e) if e.file != path || e.field != case.field || e.location != place => {
                wrong.push(format!(
                    "{}: expected {} at {place:?}, got {e}",
                    case.file, case.field
                ))
            }
            Err(e) if !e.reason.contains(&case.reason) => wrong.push(format!(
                "{}: expected reason {:?}, got {e}",
                case.file, case.reason
            )),
            Err(_) => {}
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
