//! The shared table of bad model files (`tests/bad_inputs/expectations.toml`): the runtime refuses
//! each with the field and reason listed there, as the Python deriver does
//! (`codegen/deriver/tests/test_bad_inputs.py`).

use eomgen_runtime::Model;

const BAD_INPUTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/bad_inputs");

#[derive(serde::Deserialize)]
struct Expectations {
    case: Vec<Case>,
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
