//! Bad scenarios are refused before any work, each with `FILE: field = value: reason`. One case per
//! kind of bad input; each checks the file, the field and the reason.

use std::path::{Path, PathBuf};

use eomgen_runtime::Scenario;

const MODELS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");

/// A valid scenario using every section; each case edits it.
fn base() -> String {
    format!(
        r#"
model = "{MODELS}/gimbal.toml"
backend = "auto"
duration = 1.0

[parameters]
m2 = 0.9

[drivetrain.gears.gear1]
backlash = 1.0e-3

[initial]
alpha_deg = 1.0
beta_dot = 0.1
i_R1 = 0.0

[base_motion]
delta_deg = {{ kind = "sine", amplitude = 2.0, frequency = 0.1 }}
z = {{ kind = "table", file = "motion.csv", column = "heave" }}

[disturbances]
beta = 0.001

[control]
period = 1.0e-3
delay = 1

[control.open_loop]
R2 = {{ kind = "step", after = 1.0, time = 0.1 }}

[control.pid.alpha]
kp = 100.0
ki = 10.0
kd = 1.0
reference_deg = {{ kind = "ramp", to = 5.0, start = 0.1, end = 0.5 }}

[integrator]
method = "rk4"
step = 1.0e-4

[output]
decimation = 10
"#
    )
}

/// A folder holding `motion.csv` (t 0..2 s, column heave) and any extra files.
fn folder(extra: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("t,heave\n");
    for k in 0..=20 {
        csv.push_str(&format!("{},{}\n", k as f64 * 0.1, (k as f64 * 0.1).sin()));
    }
    std::fs::write(dir.path().join("motion.csv"), csv).unwrap();
    for (name, text) in extra {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

fn parse(text: &str, dir: &Path) -> Result<Scenario, String> {
    let path: PathBuf = dir.join("case.toml");
    Scenario::from_toml_str(text, &path).map_err(|e| e.to_string())
}

#[test]
fn the_base_case_is_valid() {
    let dir = folder(&[]);
    let s = parse(&base(), dir.path()).unwrap();
    assert_eq!(s.controller.axes.len(), 1);
    let d = s.model.drivetrain(&s.model.default_values()).unwrap();
    assert_eq!(d.gears[0].backlash, 1.0e-3);
}

/// (what to replace, replacement, expected text in the message: field and reason)
const CASES: &[(&str, &str, &str)] = &[
    // top level
    (
        "duration = 1.0",
        "duration = 1.0\nduraton = 2.0",
        "duraton = 2.0: unknown field",
    ),
    (
        "duration = 1.0",
        "duration = -1.0",
        "duration = -1: must be > 0",
    ),
    (
        "duration = 1.0",
        "duration = 0",
        "duration = 0: must be > 0",
    ),
    (
        "duration = 1.0",
        "duration = nan",
        "duration = NaN: must be a finite number",
    ),
    ("duration = 1.0", "", "duration = (missing): required field"),
    (
        "backend = \"auto\"",
        "backend = \"fast\"",
        "backend = \"fast\": must be one of \"generated\", \"newton-euler\", \"auto\"",
    ),
    (
        "/gimbal.toml\"",
        "/gimbol.toml\"",
        "gimbol.toml\": model file not found",
    ),
    ("model = ", "modell = ", "modell = "),
    ("/gimbal.toml\"", "\"", "is a folder, not a model file"),
    // parameters and drivetrain overrides
    (
        "m2 = 0.9",
        "m3 = 0.9",
        "parameters.m3 = 0.9: the model has no parameter of that name",
    ),
    (
        "m2 = 0.9",
        "m2 = -0.9",
        "parameters.m2 = -0.9: makes the model invalid",
    ),
    (
        "m2 = 0.9",
        "m2 = \"heavy\"",
        "parameters.m2 = \"heavy\": expected a number",
    ),
    (
        "[drivetrain.gears.gear1]",
        "[drivetrain.gears.gear9]",
        "drivetrain.gears.gear9 = {...}: the model has no gears entry",
    ),
    (
        "backlash = 1.0e-3",
        "backlash = -1.0e-3",
        "drivetrain.gears.gear1.backlash = -0.001: backlash eta must be >= 0",
    ),
    (
        "backlash = 1.0e-3",
        "backlsh = 1.0e-3",
        "drivetrain.gears.gear1.backlsh = 0.001: unknown field",
    ),
    // initial state
    (
        "alpha_deg = 1.0",
        "alfa_deg = 1.0",
        "initial.alfa_deg = 1.0: no coordinate, rate, motor current or backlash angle",
    ),
    (
        "alpha_deg = 1.0",
        "alpha_deg = 1.0\nalpha = 0.1",
        "the same initial value is also given as",
    ),
    (
        "i_R1 = 0.0",
        "i_R3 = 0.0",
        "initial.i_R3 = 0.0: no coordinate",
    ),
    (
        "i_R1 = 0.0",
        "theta_b_gear2 = 0.01",
        "initial.theta_b_gear2 = 0.01: |theta_b| must be <= the backlash eta",
    ),
    (
        "beta_dot = 0.1",
        "beta_dot = inf",
        "initial.beta_dot = inf: must be a finite number",
    ),
    // base motion
    ("delta_deg = {", "roll_deg = {", "base_motion.roll_deg = "),
    (
        "delta_deg = {",
        "delta_deg = 1.0\ndelta = {",
        "base_motion.",
    ),
    (
        "kind = \"sine\", amplitude = 2.0",
        "kind = \"step\", after = 2.0, time = 0.1, amplitude = 2.0",
        "amplitude = 2.0: unknown field",
    ),
    (
        "delta_deg = { kind = \"sine\", amplitude = 2.0, frequency = 0.1 }",
        "delta_deg = { kind = \"step\", after = 2.0, time = 0.1 }",
        "base motion needs consistent rates and accelerations",
    ),
    (
        "frequency = 0.1 }",
        "frequency = -0.1 }",
        "base_motion.delta_deg.frequency = -0.1: must be >= 0",
    ),
    (
        "kind = \"sine\", amplitude",
        "kind = \"wave\", amplitude",
        "base_motion.delta_deg.kind = \"wave\": must be one of",
    ),
    (
        "file = \"motion.csv\"",
        "file = \"nothere.csv\"",
        "base_motion.z.file = \"nothere.csv\": table file not found",
    ),
    (
        "column = \"heave\"",
        "column = \"surge\"",
        "base_motion.z.column = \"surge\": no column of that name in motion.csv (columns: heave)",
    ),
    (
        "file = \"motion.csv\"",
        "file = \"short.csv\"",
        "it must cover the whole run, 0 to 1 s",
    ),
    (
        "file = \"motion.csv\"",
        "file = \"backwards.csv\"",
        "line 4, column t = 0.1: t must be strictly increasing",
    ),
    (
        "file = \"motion.csv\"",
        "file = \"ragged.csv\"",
        "line 3 = \"0.5\": expected 2 values",
    ),
    (
        "file = \"motion.csv\"",
        "file = \"notime.csv\"",
        "line 1 = \"time\": the first column must be \"t\"",
    ),
    (
        "file = \"motion.csv\"",
        "file = \"text.csv\"",
        "line 3, column heave = \"high\": expected a finite number",
    ),
    // disturbances
    (
        "[drivetrain.gears.gear1]",
        "[drivetrain.friction.alpha_m]\nstatic_max = 1e-3\n[drivetrain.gears.gear1]",
        "drivetrain.friction.alpha_m.static_max = 0.001: must be >= dynamic (0.002)",
    ),
    (
        "beta = 0.001",
        "gamma = 0.001",
        "disturbances.gamma = 0.001: no joint coordinate of that name",
    ),
    // control
    (
        "period = 1.0e-3",
        "period = 2.5e-4\n",
        "control.period = 0.00025: must be a whole number of integration steps",
    ),
    (
        "period = 1.0e-3",
        "period = 5.0e-5",
        "integrator.step = 0.0001: must not exceed the control period",
    ),
    (
        "period = 1.0e-3",
        "period = 0.0",
        "control.period = 0: must be > 0",
    ),
    (
        "delay = 1",
        "delay = -1",
        "control.delay = -1: must be a whole number >= 0",
    ),
    (
        "delay = 1",
        "delay = 9000000000000000000",
        "control.delay = 9000000000000000000: must not exceed the run's 1000 control periods",
    ),
    (
        "delay = 1",
        "delay = 1001",
        "control.delay = 1001: must not exceed the run's 1000 control periods",
    ),
    (
        "duration = 1.0",
        "duration = 1.0e300",
        "integrator.step = 0.0001: the run would take duration / step = 1.000e304 steps, above the limit of 1e9",
    ),
    (
        "delay = 1",
        "delay = 1.5",
        "control.delay = 1.5: expected a whole number",
    ),
    (
        "[control.open_loop]\nR2",
        "[control.open_loop]\nR3",
        "control.open_loop.R3 = ",
    ),
    (
        "[control.open_loop]\nR2",
        "[control.open_loop]\nR1",
        "control.pid.alpha = {...}: motor R1 is already driven by an open-loop voltage",
    ),
    (
        "[control.pid.alpha]",
        "[control.pid.gamma]",
        "control.pid.gamma = {...}: no joint coordinate of that name",
    ),
    (
        "kp = 100.0",
        "kp = -100.0",
        "control.pid.alpha.kp = -100: must be >= 0",
    ),
    (
        "kp = 100.0",
        "",
        "control.pid.alpha.kp = (missing): required field",
    ),
    (
        "kd = 1.0",
        "kd = 1.0\nanti_windup = \"back-calculation\"",
        "control.pid.alpha.tracking_time = (missing): required with anti_windup",
    ),
    (
        "kd = 1.0",
        "kd = 1.0\ntracking_time = 0.1",
        "control.pid.alpha.tracking_time = 0.1: applies to anti_windup = \"back-calculation\" only",
    ),
    (
        "kd = 1.0",
        "kd = 1.0\nanti_windup = \"clamp\"",
        "control.pid.alpha.anti_windup = \"clamp\": must be one of",
    ),
    (
        "kd = 1.0",
        "kd = 1.0\noutput_limit = 0",
        "control.pid.alpha.output_limit = 0: must be > 0",
    ),
    (
        "kd = 1.0",
        "kd = 1.0\nreference = 0.1",
        "control.pid.alpha.reference_deg = ",
    ),
    (
        "end = 0.5",
        "end = 0.05",
        "control.pid.alpha.reference_deg.end = 0.05: must be > start (0.1)",
    ),
    (
        "kd = 1.0",
        "kd = 1.0\n\n[control.pid.alpha_m]\nkp = 1.0",
        "control.pid.alpha_m = {...}: motor R1 is already driven by the PID of alpha",
    ),
    // integrator and output
    (
        "step = 1.0e-4",
        "step = 0.0",
        "integrator.step = 0: must be > 0",
    ),
    (
        "step = 1.0e-4",
        "step = -1.0e-4",
        "integrator.step = -0.0001: must be > 0",
    ),
    (
        "step = 1.0e-4",
        "step = 2.0",
        "integrator.step = 2: must not exceed the duration",
    ),
    (
        "method = \"rk4\"",
        "method = \"rk45\"",
        "integrator.method = \"rk45\": must be one of \"euler\", \"constant-acceleration\", \"heun\", \"rk4\", \"rk10\", \"dopri5\", \"dop853\"",
    ),
    (
        "method = \"rk4\"",
        "method = \"rk4\"\nrelative_tolerance = 1e-6",
        "integrator.relative_tolerance = 0.000001: tolerances apply to dopri5 and dop853 only, not rk4",
    ),
    (
        "method = \"rk4\"",
        "method = \"rk4\"\nswitching = \"smart\"",
        "integrator.switching = \"smart\": must be one of \"thesis\", \"located\"",
    ),
    (
        "decimation = 10",
        "decimation = 0",
        "output.decimation = 0: must be a whole number >= 1",
    ),
    (
        "decimation = 10",
        "every = 10",
        "output.every = 10: unknown field",
    ),
];

#[test]
fn bad_scenarios_are_refused_with_field_value_and_reason() {
    let dir = folder(&[
        ("short.csv", "t,heave\n0,0\n0.5,1\n"),
        ("backwards.csv", "t,heave\n0,0\n0.2,1\n0.1,2\n1.5,3\n"),
        ("ragged.csv", "t,heave\n0,0\n0.5\n1.5,2\n"),
        ("notime.csv", "time,heave\n0,0\n1.5,1\n"),
        ("text.csv", "t,heave\n0,0\n1.5,high\n"),
    ]);
    assert!(CASES.len() >= 30);
    let text = base();
    let file = dir.path().join("case.toml").display().to_string();
    let mut failures = Vec::new();
    for (from, to, expected) in CASES {
        assert!(
            text.contains(from),
            "test setup: {from:?} not in the base scenario"
        );
        let edited = text.replacen(from, to, 1);
        match parse(&edited, dir.path()) {
            Ok(_) => failures.push(format!("accepted: {from:?} -> {to:?}")),
            Err(msg) => {
                if std::env::var_os("SHOW_MESSAGES").is_some() {
                    eprintln!("{msg}");
                }
                let in_file =
                    msg.starts_with(&file) || msg.starts_with(&dir.path().display().to_string());
                if !in_file || !msg.contains(expected) {
                    failures.push(format!(
                        "{from:?} -> {to:?}\n  expected {expected:?}\n  got      {msg:?}"
                    ));
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        CASES.len(),
        failures.join("\n")
    );
}

#[test]
fn a_pid_on_a_joint_without_a_motor_is_refused() {
    let dir = folder(&[(
        "wheel.toml",
        "name = \"wheel\"\n[base]\n[[bodies]]\nname = \"w\"\nparent = \"base\"\nmass = 1.0\ncom = [0, 0, 0]\n\
         inertia = { xx = 1e-3, yy = 1e-3, zz = 2e-3 }\njoint = { coordinate = \"phi\", axis = \"z\" }\n",
    )]);
    let text = "model = \"wheel.toml\"\nduration = 1.0\n[integrator]\nstep = 1e-3\n[control]\nperiod = 1e-3\n[control.pid.phi]\nkp = 1.0\n";
    let msg = parse(text, dir.path()).unwrap_err();
    assert!(
        msg.contains("control.pid.phi = {...}: no motor drives this joint"),
        "{msg}"
    );
}

#[test]
fn a_bad_model_file_is_reported_in_the_model_file() {
    let dir = folder(&[("broken.toml", "name = \"Broken\"\n[base]\n")]);
    let text = "model = \"broken.toml\"\nduration = 1.0\n[integrator]\nstep = 1e-3\n";
    let msg = parse(text, dir.path()).unwrap_err();
    assert!(
        msg.contains("broken.toml: name = \"Broken\": must match"),
        "{msg}"
    );
}

/// A model "file" without end is refused after at most the size limit, not read for ever.
#[test]
fn an_endless_model_file_is_refused() {
    if !Path::new("/dev/zero").exists() {
        return;
    }
    let dir = folder(&[]);
    let text = base().replacen("model = \"", "model = \"/dev/zero\" # ", 1);
    let msg = parse(&text, dir.path()).unwrap_err();
    assert_eq!(
        msg,
        "/dev/zero: (file) = -: cannot read: larger than 64 MiB, the limit of input files"
    );
}
