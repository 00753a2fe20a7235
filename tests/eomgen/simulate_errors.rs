//! `eomgen simulate` on bad input: every case exits with status 2 before any work, with a message
//! that names the file (or flag), the field, the value and the reason, and writes no file. A run
//! that blows up exits with status 1, names the time, the state and the cause, and keeps its rows
//! in a partial file. (The scenario reader's own cases are in runtime/tests/scenario_errors.rs;
//! these go through the command line, and add model-file and flag errors.)

use crate::simulate_support::*;

pub const MODEL: &str = r#"name = "m"
[base]
[[bodies]]
name = "rotor"
parent = "base"
mass = 0.1
com = [0, 0, 0]
inertia = { xx = 1e-5, yy = 1e-5, zz = 2e-5 }
joint = { coordinate = "theta", axis = "z" }
[[motors]]
name = "M"
joint = "theta"
resistance = 2.0
inductance = 1e-3
torque_constant = 0.04
back_emf_constant = 0.04
current_limit = 2.0
[[friction]]
joint = "theta"
viscous = 1e-5
dynamic = 1e-3
static_max = 2e-3
stick_velocity = 1e-3
"#;

pub const SCENARIO: &str = r#"model = "model.toml"
backend = "newton-euler"
duration = 0.01
[initial]
theta_dot = 1.0
[disturbances]
theta = 0.0
[control]
period = 1e-3
[control.open_loop]
M = { kind = "step", after = 1.0, time = 0.002 }
[integrator]
method = "rk4"
step = 1e-4
[output]
decimation = 5
"#;

/// Where a case edits: the model file, the scenario file, or the command line (extra arguments).
enum Edit {
    Model(&'static str, &'static str),
    Scenario(&'static str, &'static str),
    Args(&'static [&'static str]),
}

use Edit::*;

/// (edit, the file or flag the message must name, expected text: field, value and reason)
const CASES: &[(Edit, &str, &str)] = &[
    // the model file
    (
        Model("mass = 0.1", "mass = -0.1"),
        "model.toml",
        "bodies[0].mass = -0.1: mass must be > 0",
    ),
    (
        Model("inductance = 1e-3", "inductance = 0.0"),
        "model.toml",
        "inductance = 0",
    ),
    (
        Model("resistance = 2.0", "resistance = -2.0"),
        "model.toml",
        "resistance = -2",
    ),
    (Model("zz = 2e-5", "zz = -2e-5"), "model.toml", "inertia"),
    (
        Model("torque_constant = 0.04", "torque_constant = nan"),
        "model.toml",
        "torque_constant = NaN",
    ),
    (
        Model("static_max = 2e-3", "static_max = 5e-4"),
        "model.toml",
        "static_max = 0.0005",
    ),
    (
        Model("stick_velocity = 1e-3", "stick_velocity = 0.0"),
        "model.toml",
        "stick_velocity = 0",
    ),
    (
        Model("current_limit = 2.0", "current_limit = -2.0"),
        "model.toml",
        "current_limit = -2",
    ),
    (Model("axis = \"z\"", "axis = \"w\""), "model.toml", "axis"),
    (
        Model(
            "joint = \"theta\"\nresistance",
            "joint = \"phi\"\nresistance",
        ),
        "model.toml",
        "\"phi\"",
    ),
    (
        Model("name = \"M\"", "name = \"M\"\ncolour = \"red\""),
        "model.toml",
        "colour",
    ),
    (Model("[base]", "[base"), "model.toml", "(syntax)"),
    // the scenario file
    (
        Scenario("duration = 0.01", ""),
        "s.toml",
        "duration = (missing): required field",
    ),
    (
        Scenario("duration = 0.01", "duration = 0.01\nlength = 2"),
        "s.toml",
        "length = 2: unknown field",
    ),
    (
        Scenario("method = \"rk4\"", "method = \"rk5\""),
        "s.toml",
        "integrator.method = \"rk5\": must be one of",
    ),
    (
        Scenario(
            "method = \"rk4\"",
            "method = \"rk4\"\naccelerations = \"fast\"",
        ),
        "s.toml",
        "integrator.accelerations = \"fast\": must be one of \"auto\", \"mass-matrix\"",
    ),
    (
        Scenario("period = 1e-3", "period = 5e-5"),
        "s.toml",
        "integrator.step = 0.0001: must not exceed the control period",
    ),
    (
        Scenario("period = 1e-3", "period = 1.5e-4"),
        "s.toml",
        "control.period = 0.00015: must be a whole number of integration steps",
    ),
    (
        Scenario("[integrator]", "[control.pid.phi]\nkp = 1.0\n[integrator]"),
        "s.toml",
        "control.pid.phi = {...}: no joint coordinate of that name",
    ),
    (
        Scenario("M = {", "N = {"),
        "s.toml",
        "control.open_loop.N = ",
    ),
    (
        Scenario("theta_dot = 1.0", "omega = 1.0"),
        "s.toml",
        "initial.omega = 1.0: no coordinate",
    ),
    (
        Scenario("kind = \"step\"", "kind = \"pulse\""),
        "s.toml",
        "control.open_loop.M.kind = \"pulse\": must be one of",
    ),
    (
        Scenario(
            "theta = 0.0",
            "theta = { kind = \"table\", file = \"none.csv\", column = \"x\" }",
        ),
        "s.toml",
        "disturbances.theta.file = \"none.csv\": table file not found",
    ),
    (
        Scenario("duration = 0.01", "duration = 0.01\n[parameters]\nJ = 1.0"),
        "s.toml",
        "parameters.J = 1: the model has no parameter of that name",
    ),
    (
        Scenario(
            "duration = 0.01",
            "duration = 0.01\n[drivetrain.motors.M]\nresistance = -1.0",
        ),
        "s.toml",
        "drivetrain.motors.M.resistance = -1",
    ),
    (Scenario("[output]", "[output"), "s.toml", "(syntax)"),
    (
        Scenario("theta = 0.0", "psi = 0.0"),
        "s.toml",
        "disturbances.psi = 0.0: no joint coordinate of that name",
    ),
    (
        Scenario("decimation = 5", "decimation = 0"),
        "s.toml",
        "output.decimation = 0: must be a whole number >= 1",
    ),
    (
        Scenario("step = 1e-4", "step = 1e-4\nrelative_tolerance = 1e-6"),
        "s.toml",
        "integrator.relative_tolerance = 0.000001: tolerances apply to dopri5 and dop853 only",
    ),
    (
        Scenario("model = \"model.toml\"", "model = \"other.toml\""),
        "s.toml",
        "model = \"other.toml\": model file not found",
    ),
    // the command line
    (
        Args(&["--plot", "run.pdf"]),
        "--plot run.pdf",
        "unknown plot format \"pdf\"",
    ),
    (
        Args(&["--duration", "0"]),
        "--duration 0",
        "must be a finite number > 0",
    ),
    (
        Args(&["--duration", "5"]),
        "--duration 5",
        "longer than the scenario's duration (0.01 s)",
    ),
    (
        Args(&["--duration", "1e-5"]),
        "--duration 0.00001",
        "shorter than one integration step",
    ),
    (
        Args(&["--summary", "run.csv"]),
        "--summary run.csv",
        "the same file as -o",
    ),
    (
        Args(&["--summary", "nowhere/run.json"]),
        "--summary nowhere/run.json",
        "folder nowhere does not exist",
    ),
    (
        Args(&["--backend", "generated"]),
        "--backend \"generated\"",
        "not available for this model",
    ),
    (
        Scenario("backend = \"newton-euler\"", "backend = \"generated\""),
        "s.toml: backend = \"generated\"",
        "not available for this model",
    ),
    // a negative number is the flag's value, refused by its range check (not a clap error)
    (
        Args(&["--duration", "-1"]),
        "--duration -1",
        "must be a finite number > 0",
    ),
];

#[test]
fn bad_input_exits_2_names_the_problem_and_writes_nothing() {
    assert!(CASES.len() >= 30);
    let mut failures = Vec::new();
    for (k, (edit, names, expected)) in CASES.iter().enumerate() {
        let (mut model, mut scenario) = (MODEL.to_string(), SCENARIO.to_string());
        let mut args: Vec<&str> = vec!["s.toml", "-o", "run.csv"];
        match edit {
            Model(from, to) => {
                assert!(model.contains(from), "case {k}: {from:?} not in the model");
                model = model.replacen(from, to, 1);
            }
            Scenario(from, to) => {
                assert!(
                    scenario.contains(from),
                    "case {k}: {from:?} not in the scenario"
                );
                scenario = scenario.replacen(from, to, 1);
            }
            Args(extra) => args.extend_from_slice(extra),
        }
        let dir = folder(&[("model.toml", &model), ("s.toml", &scenario)]);
        let before = files_in(dir.path());
        let o = simulate(dir.path(), &args);
        let err = stderr(&o);
        let after = files_in(dir.path());
        if o.status.code() != Some(2)
            || !err.contains(expected)
            || !err.contains(names)
            || before != after
            || !err.starts_with("eomgen: ")
        {
            failures.push(format!(
                "case {k} ({expected}): exit {:?}, files {after:?}, stderr: {err}",
                o.status.code()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases:\n{}",
        failures.len(),
        CASES.len(),
        failures.join("\n")
    );
}

#[test]
fn the_unedited_case_runs() {
    let dir = folder(&[("model.toml", MODEL), ("s.toml", SCENARIO)]);
    let (csv, s) = run_ok(dir.path(), "s.toml", &[]);
    assert_eq!(csv.rows.len(), 21);
    assert_eq!(s["completed"], true);
}

/// An inductance of 1e-9 H makes the current's time constant L/R = 5e-10 s, 2e5 times below the
/// RK4 step of 1e-4 s: the explicit method is unstable (|1 + hλ + …| ≫ 1) and the current blows up
/// within a few steps (the limiter removed: it would project the current back onto ±i_L at every
/// step start). The run stops with exit 1, the time, the state and the cause, and the rows
/// so far in run.partial.csv (marked), while run.csv is not created.
#[test]
fn blow_up_exits_1_with_time_state_cause_and_a_partial_file() {
    // without a current limiter (which would clamp the current back to i_L at every step start)
    let model = MODEL
        .replace("inductance = 1e-3", "inductance = 1e-9")
        .replace("current_limit = 2.0\n", "");
    let scenario = SCENARIO
        .replace("duration = 0.01", "duration = 0.5")
        .replace("decimation = 5", "decimation = 1");
    let dir = folder(&[("model.toml", &model), ("s.toml", &scenario)]);
    let o = simulate(dir.path(), &["s.toml", "-o", "run.csv"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("simulation stopped at t = "), "{err}");
    assert!(
        err.contains("state: theta = ") && err.contains("i_M = "),
        "{err}"
    );
    assert!(
        err.contains("non-finite") || err.contains("became"),
        "{err}"
    );
    assert!(err.contains("run.partial.csv"), "{err}");
    assert!(!dir.path().join("run.csv").exists());
    let text = std::fs::read_to_string(dir.path().join("run.partial.csv")).unwrap();
    let last = text.lines().last().unwrap();
    assert!(
        last.starts_with("# PARTIAL RUN: simulation stopped at t = "),
        "{last}"
    );
    assert!(
        text.lines().count() >= 3,
        "header, at least the row at t = 0, the marker"
    );
    let s = summary(&dir.path().join("run.partial.json"));
    assert_eq!(s["completed"], false);
    assert!(s["failure"]["cause"].as_str().unwrap().len() > 5);
}
