//! `eomgen import` on small URDF files: what it writes (sanitized names, the mapping printed,
//! inertias turned into the link frame, `--parametric`), what it refuses (exit 2, nothing
//! written). Real robots against Pinocchio: `python/tests/test_pinocchio.py`.

use std::path::Path;
use std::process::{Command, Output};

use eomgen_runtime::Model;
use nalgebra::{Matrix3, Rotation3, Vector3};

fn eomgen(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

const URDF: &str = r#"<?xml version="1.0"?>
<robot name="Test-Arm">
  <link name="world"/>
  <link name="link 1">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0.5"/>
      <mass value="2.0"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.01"/>
    </inertial>
    <visual><geometry><mesh filename="package://nowhere/link1.stl"/></geometry></visual>
  </link>
  <link name="fn">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <link name="tool0"/>
  <joint name="shoulder" type="continuous">
    <parent link="world"/>
    <child link="link 1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="2slide" type="prismatic">
    <parent link="link 1"/>
    <child link="fn"/>
    <origin xyz="0.1 0 0.2" rpy="0.1 0.2 0.3"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="10" velocity="1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="fn"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.05"/>
  </joint>
</robot>
"#;

#[test]
fn import_writes_a_model_with_sanitized_names_and_prints_the_mapping() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("arm.urdf"), URDF).unwrap();
    let out = eomgen(
        dir.path(),
        &["import", "arm.urdf", "-o", "arm.toml", "--fixed-base"],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for line in [
        "link \"world\" -> base (the root link)",
        "link \"link 1\" -> body link_1 (renamed)",
        "link \"fn\" -> body fn_ (renamed)",
        "joint \"2slide\" (prismatic) -> coordinate _2slide (renamed)",
        "joint \"shoulder\" (continuous) -> coordinate shoulder",
        "joint \"tool_joint\" (fixed) -> welded: tool0 merges into fn_",
    ] {
        assert!(stdout.contains(line), "missing {line:?} in\n{stdout}");
    }
    let m = Model::from_file(dir.path().join("arm.toml")).unwrap();
    assert_eq!(m.name, "test_arm");
    assert_eq!(m.coordinates(), ["shoulder", "_2slide"]);
    assert_eq!(m.bodies.len(), 3);
    // the inertial frame's yaw of 0.5 turns the inertia into the link frame
    let mechanism = m.mechanism(&m.default_values()).unwrap();
    let link = &mechanism.bodies[0];
    let r = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.5).into_inner();
    let expected = r * Matrix3::from_diagonal(&Vector3::new(0.02, 0.03, 0.01)) * r.transpose();
    assert!((link.inertia - expected).abs().max() <= 1e-15);
    assert_eq!(link.com, Vector3::new(0.0, 0.0, 0.1));
    // --parametric names the numbers
    let out = eomgen(
        dir.path(),
        &[
            "import",
            "arm.urdf",
            "-o",
            "arm_p.toml",
            "--parametric",
            "--base-sequence",
            "z,y,x",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let p = Model::from_file(dir.path().join("arm_p.toml")).unwrap();
    assert!(p.parameter_index("m_link_1").is_some() && p.parameter_index("g").is_some());
    assert_eq!(p.base.sequence, [2, 1, 0]);
    let values = p.default_values();
    let parametric = p.mechanism(&values).unwrap();
    assert_eq!(
        (parametric.bodies, parametric.frames),
        (mechanism.bodies.clone(), mechanism.frames.clone())
    );
    // --ignore-mimic: a mimic joint becomes a coordinate of its own, said so
    let mimic = URDF.replace(
        "<axis xyz=\"1 0 0\"/>",
        "<axis xyz=\"1 0 0\"/><mimic joint=\"shoulder\" multiplier=\"2\"/>",
    );
    std::fs::write(dir.path().join("mimic.urdf"), mimic).unwrap();
    let out = eomgen(
        dir.path(),
        &["import", "mimic.urdf", "-o", "mimic.toml", "--ignore-mimic"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("joint \"2slide\" mimics joint \"shoulder\": imported as a coordinate")
    );
    let m = Model::from_file(dir.path().join("mimic.toml")).unwrap();
    assert_eq!(m.mechanism(&m.default_values()).unwrap(), mechanism);
}

#[test]
fn import_refuses_what_eomgen_cannot_express_with_exit_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            URDF.replace("type=\"prismatic\"", "type=\"floating\""),
            "joint \"2slide\": type floating is not supported",
        ),
        (
            URDF.replace(
                "<axis xyz=\"1 0 0\"/>",
                "<axis xyz=\"1 0 0\"/><mimic joint=\"shoulder\" multiplier=\"2\"/>",
            ),
            "joint \"2slide\" mimics joint \"shoulder\": coupled coordinates are not supported (--ignore-mimic",
        ),
        (
            URDF.replace(
                "<link name=\"tool0\"/>",
                "<link name=\"tool0\"/><link name=\"stray\"/>",
            ),
            "2 root links (world, stray)",
        ),
        (
            URDF.replace("<mass value=\"2.0\"/>", "<mass value=\"-2.0\"/>"),
            "link \"link 1\": mass -2 is not >= 0",
        ),
        (
            URDF.replace("iyy=\"0.03\"", "iyy=\"0.5\""),
            "link \"link 1\": the imported model is refused",
        ),
        ("<robot name=\"x\"><link".to_string(), "arm.urdf: not URDF"),
    ];
    for (text, reason) in cases {
        std::fs::write(dir.path().join("arm.urdf"), &text).unwrap();
        let out = eomgen(dir.path(), &["import", "arm.urdf", "-o", "arm.toml"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{reason}: {stderr}");
        assert!(stderr.contains(reason), "expected {reason:?}, got {stderr}");
        assert!(!dir.path().join("arm.toml").exists());
    }
    // the output may not be the input (by another spelling), and a fixed base does not turn
    std::fs::write(dir.path().join("arm.toml"), URDF).unwrap();
    let out = eomgen(dir.path(), &["import", "arm.toml", "-o", "./arm.toml"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("arm.toml")).unwrap(),
        URDF
    );
    std::fs::remove_file(dir.path().join("arm.toml")).unwrap();
    std::fs::write(dir.path().join("arm.urdf"), URDF).unwrap();
    let out = eomgen(
        dir.path(),
        &[
            "import",
            "arm.urdf",
            "-o",
            "arm.toml",
            "--fixed-base",
            "--base-sequence",
            "x,y,z",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn import_writes_the_strategy_given_and_refuses_an_unknown_one() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("arm.urdf"), URDF).unwrap();
    // without --strategy the key is absent, which the model format reads as `auto`
    let out = eomgen(dir.path(), &["import", "arm.urdf", "-o", "plain.toml"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(dir.path().join("plain.toml")).unwrap();
    assert!(!text.contains("strategy"), "{text}");
    let plain = Model::from_file(dir.path().join("plain.toml")).unwrap();
    assert_eq!(plain.strategy, "auto");
    for strategy in ["auto", "lagrange", "newton-euler"] {
        let file = format!("{strategy}.toml");
        let out = eomgen(
            dir.path(),
            &["import", "arm.urdf", "-o", &file, "--strategy", strategy],
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = std::fs::read_to_string(dir.path().join(&file)).unwrap();
        assert!(
            text.contains(&format!("\nstrategy = \"{strategy}\"\n")),
            "{text}"
        );
        let m = Model::from_file(dir.path().join(&file)).unwrap();
        assert_eq!(m.strategy, strategy);
        // the same model otherwise
        assert_eq!(
            m.mechanism(&m.default_values()).unwrap(),
            plain.mechanism(&plain.default_values()).unwrap()
        );
    }
    // a value the model format does not accept: refused by name, exit 2, nothing written
    for bad in ["newton_euler", "fastest", "Lagrange"] {
        let out = eomgen(
            dir.path(),
            &["import", "arm.urdf", "-o", "bad.toml", "--strategy", bad],
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {stderr}");
        assert!(
            stderr.contains(&format!("invalid value '{bad}' for '--strategy"))
                && stderr.contains("[possible values: auto, lagrange, newton-euler]"),
            "{bad:?}: {stderr}"
        );
        assert!(!dir.path().join("bad.toml").exists());
    }
    // --help names the option and its values
    let out = eomgen(dir.path(), &["import", "--help"]);
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(help.contains("--strategy <STRATEGY>"), "{help}");
    assert!(
        help.contains("auto") && help.contains("newton-euler"),
        "{help}"
    );
}
