//! Model-file parsing and validation: the shipped gimbal loads; each kind of bad input is refused
//! with a message naming the file, the field, the value and the reason.

use eomgen_runtime::Model;

const GIMBAL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/gimbal.toml");

/// The gimbal's parameters that some field names (quoted after `[base]`), read off the text
/// independently of the parser: the 44 of docs/conventions.md for the shipped file, fewer when a field is
/// made a literal.
fn referenced_parameters(m: &Model) -> Vec<String> {
    let text = std::fs::read_to_string(GIMBAL).unwrap();
    let body = &text[text.find("[base]").unwrap()..];
    m.parameters
        .iter()
        .map(|p| p.name.clone())
        .filter(|n| body.contains(&format!("\"{n}\"")))
        .collect()
}

#[test]
fn gimbal_loads_with_the_parameters_its_fields_use() {
    let m = Model::from_file(GIMBAL).unwrap();
    assert_eq!(m.coordinates(), ["alpha", "alpha_m", "beta", "beta_m"]);
    assert_eq!(
        m.parameters.len(),
        44,
        "docs/conventions.md's 44 parameter names"
    );
    let used: Vec<String> = m
        .mechanism_parameters()
        .iter()
        .map(|&i| m.parameters[i].name.clone())
        .collect();
    assert_eq!(used, referenced_parameters(&m));
    let d = m.drivetrain(&m.default_values()).unwrap();
    assert_eq!((d.motors.len(), d.gears.len(), d.friction.len()), (2, 2, 4));
    assert_eq!(m.sha256.len(), 64);
}

/// Replaces `from` by `to` in the gimbal's text and returns the error message.
fn error_after(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(GIMBAL).unwrap();
    assert!(
        text.contains(from),
        "test setup: {from:?} not in the gimbal model"
    );
    let text = text.replacen(from, to, 1);
    Model::from_toml_str(&text, "bad.toml")
        .expect_err("the model should be refused")
        .to_string()
}

#[test]
fn bad_models_are_refused_with_field_value_and_reason() {
    let cases = [
        (
            "m2 = 0.8",
            "m2 = -0.8",
            "bodies[2].mass = -0.8 (parameter m2): mass must be > 0",
        ),
        (
            "axis = \"z\", origin = [\"d_b_x\"",
            "axis = [0, 0, 0], origin = [\"d_b_x\"",
            "bodies[0].joint.axis = [0, 0, 0]: axis must not be zero",
        ),
        (
            "parent = \"body1\"",
            "parent = \"bdy1\"",
            "bodies[2].parent = \"bdy1\": no body of that name",
        ),
        (
            "mass = \"m1\"",
            "mas = \"m1\"",
            "bodies[0].mas = \"m1\": unknown field",
        ),
        (
            "mass = \"m1\"",
            "mass = \"m_one\"",
            "bodies[0].mass = \"m_one\": no parameter of that name",
        ),
        ("I2_xx = 4.0e-3", "I2_xx = -4.0e-3", "bodies[2].inertia"),
        ("I1_zz = 1.5e-2", "I1_zz = 3.0e-2", "triangle inequality"),
        (
            "inductance = 1.0e-3",
            "inductance = 0.0",
            "motors[0].inductance = 0: inductance L must be > 0",
        ),
        (
            "stick_velocity = 0.05",
            "stick_velocity = -0.05",
            "friction[2].stick_velocity = -0.05: stick velocity omega_min must be > 0",
        ),
        (
            "joint = \"alpha_m\"\nresistance",
            "joint = \"alfa_m\"\nresistance",
            "motors[0].joint = \"alfa_m\": no joint coordinate",
        ),
        (
            "g = 9.81",
            "g = nan",
            "parameters.g = nan: expected a finite number",
        ),
    ];
    for (from, to, expected) in cases {
        let msg = error_after(from, to);
        assert!(msg.starts_with("bad.toml: "), "{msg}");
        assert!(msg.contains(expected), "expected {expected:?} in {msg:?}");
    }
}

/// Names become CSV columns and Rust items: identifiers, not reserved, base angles distinct.
#[test]
fn names_must_be_identifiers_and_not_reserved() {
    let cases = [
        (
            "name = \"body1\"",
            "name = \"body,1\"",
            "bodies[0].name = \"body,1\": names must match",
        ),
        (
            "coordinate = \"alpha\"",
            "coordinate = \"al\\\"pha\"",
            "bodies[0].joint.coordinate = \"al\\\"pha\": names must match",
        ),
        (
            "coordinate = \"alpha\"",
            "coordinate = \"\"",
            "bodies[0].joint.coordinate = \"\": names must match",
        ),
        (
            "name = \"gear1\"",
            "name = \"gear 1\"",
            "gears[0].name = \"gear 1\": names must match",
        ),
        (
            "name = \"R1\"\njoint",
            "name = \"R\\n1\"\njoint",
            "motors[0].name = \"R\\n1\": names must match",
        ),
        ("m1 = 1.2", "fn = 1.2", "parameters.fn = 1.2: is reserved"),
        (
            "coordinate = \"alpha\"",
            "coordinate = \"self\"",
            "bodies[0].joint.coordinate = \"self\": is reserved",
        ),
        (
            "angles = [\"delta\", \"psi\", \"gamma\"]",
            "angles = [\"delta\", \"psi\", \"delta\"]",
            "base.angles = [\"delta\", \"psi\", \"delta\"]: the 3 base angles need 3 distinct names",
        ),
    ];
    for (from, to, expected) in cases {
        let msg = error_after(from, to);
        assert!(msg.contains(expected), "expected {expected:?} in {msg:?}");
    }
}

/// Every value echoed in a message is cut to about 80 characters.
#[test]
fn long_values_are_cut_in_messages() {
    let long = format!("name = \"{}\"", "X".repeat(5000));
    let msg = error_after("name = \"gimbal\"", &long);
    assert!(msg.len() < 400, "{msg}");
}

/// Names that would give two CSV columns one header are refused, naming both.
#[test]
fn names_sharing_the_csv_header_must_differ() {
    let msg = error_after("name = \"R1\"\njoint", "name = \"cmd_R2\"\njoint");
    assert!(
        msg.contains(
            "motors[1].name = \"R2\": makes the CSV column u_cmd_R2, which motors[0].name makes too"
        ),
        "{msg}"
    );
}
