//! Scenarios through the facade crate: every shipped scenario loads with its model, and a scenario
//! naming a missing model is refused with the scenario file, the field and the reason.

use eomgen::runtime::Scenario;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[test]
fn shipped_scenarios_load_through_the_facade() {
    let s = Scenario::from_file(format!("{ROOT}/scenarios/gimbal_ship_los.toml")).unwrap();
    assert_eq!(
        s.model.coordinates(),
        ["alpha", "alpha_m", "beta", "beta_m"]
    );
    assert!(s.model_path.ends_with("models/gimbal.toml"));
}

#[test]
fn missing_model_file_is_named_with_the_scenario() {
    let text = "model = \"../models/nothere.toml\"\nduration = 1.0\n[integrator]\nstep = 1e-3\n";
    let path = format!("{ROOT}/scenarios/case.toml");
    let msg = Scenario::from_toml_str(text, &path)
        .unwrap_err()
        .to_string();
    assert!(
        msg.starts_with(&format!(
            "{path}:1:9: model = \"../models/nothere.toml\": model file not found"
        )),
        "{msg}"
    );
}
