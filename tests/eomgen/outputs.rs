//! The output plan as a user meets it: an output that is an input or another output, however it
//! is spelled (`./x/../out.csv`, a symbolic link, a hard link, a linked folder), a missing
//! folder, a folder as output — all refused with exit 2 naming both files and writing nothing;
//! a late failure leaves no file at a final name; SIGINT and SIGTERM stop a long run with 130
//! and 143 and leave no temporary file.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::simulate_errors::{MODEL, SCENARIO};
use crate::simulate_support::*;

/// Runs `eomgen ARGS` in `dir`.
fn eomgen(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("eomgen runs")
}

/// The names of the entries of `dir` (hidden ones included), sorted.
fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    names.sort();
    names
}

/// A folder with the model, the scenario, a subfolder `sub` (holding `keep`), a symbolic link
/// `alias` to `sub`, symbolic links `link.csv` and `link.svg` to the scenario and a hard link `hard.json` to
/// the model.
fn linked_folder() -> tempfile::TempDir {
    let dir = folder(&[("model.toml", MODEL), ("s.toml", SCENARIO)]);
    let p = dir.path();
    std::fs::create_dir(p.join("sub")).unwrap();
    std::fs::write(p.join("sub/keep"), "").unwrap();
    std::os::unix::fs::symlink("sub", p.join("alias")).unwrap();
    std::os::unix::fs::symlink("s.toml", p.join("link.csv")).unwrap();
    std::os::unix::fs::symlink("s.toml", p.join("link.svg")).unwrap();
    std::fs::hard_link(p.join("model.toml"), p.join("hard.json")).unwrap();
    dir
}

/// `eomgen ARGS` is refused with exit 2, its message holding every `expected`, nothing written
/// (no new entry in the folder or in `sub`) and no file changed.
fn refused(args: &[&str], expected: &[&str]) {
    let dir = linked_folder();
    let (before, sub_before) = (names_in(dir.path()), names_in(&dir.path().join("sub")));
    let o = eomgen(dir.path(), args);
    let message = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {message}");
    for e in expected {
        assert!(message.contains(e), "{args:?}: {e:?} not in {message}");
    }
    assert_eq!(names_in(dir.path()), before, "{args:?} wrote a file");
    assert_eq!(names_in(&dir.path().join("sub")), sub_before, "{args:?}");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("s.toml")).unwrap(),
        SCENARIO
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("model.toml")).unwrap(),
        MODEL
    );
}

#[test]
fn simulate_refuses_an_output_that_is_an_input_or_another_output_by_any_spelling() {
    let sim = |extra: &'static [&'static str]| [&["simulate", "s.toml"][..], extra].concat();
    let cases: &[(&[&str], &[&str])] = &[
        (
            &["-o", "run.csv", "--summary", "./sub/../run.csv"],
            &["--summary ./sub/../run.csv", "the same file as -o run.csv"],
        ),
        (
            &["-o", "sub/run.csv", "--summary", "alias/run.csv"],
            &["--summary alias/run.csv", "the same file as -o sub/run.csv"],
        ),
        (
            &["-o", "run.csv", "--summary", "run.partial.csv"],
            &[
                "--summary run.partial.csv",
                "-o (its partial file) run.partial.csv",
            ],
        ),
        (
            &[
                "-o",
                "run.csv",
                "--summary",
                "run.json",
                "--plot",
                "./run.json",
            ],
            &["unknown plot format \"json\""],
        ),
        (
            &[
                "-o",
                "run.csv",
                "--summary",
                "run.svg",
                "--plot",
                "sub/../run.svg",
            ],
            &[
                "--plot sub/../run.svg",
                "the same file as --summary run.svg",
            ],
        ),
        (
            &["-o", "s.toml"],
            &["-o s.toml", "the same file as the scenario file s.toml"],
        ),
        (
            &["-o", "./sub/../s.toml", "--no-plot"],
            &["-o ./sub/../s.toml", "scenario file s.toml", "overwritten"],
        ),
        (
            &["-o", "link.csv"],
            &["-o link.csv", "the same file as the scenario file"],
        ),
        (
            &["-o", "run.csv", "--summary", "hard.json"],
            &[
                "--summary hard.json",
                "the same file as the model file",
                "model.toml",
            ],
        ),
        (
            &["-o", "run.csv", "--summary", "nowhere/run.json"],
            &[
                "--summary nowhere/run.json",
                "folder nowhere does not exist",
            ],
        ),
        (&["-o", "sub"], &["-o sub: is a folder"]),
        (&["-o", "alias"], &["-o alias: is a folder"]),
        (
            &["-o", "s.toml/run.csv"],
            &["-o s.toml/run.csv", "s.toml is not a folder"],
        ),
    ];
    for (extra, expected) in cases {
        refused(&sim(extra), expected);
    }
}

#[test]
fn other_commands_refuse_an_output_that_is_an_input() {
    let cases: &[(&[&str], &[&str])] = &[
        (
            &[
                "linearize",
                "s.toml",
                "--at",
                "0",
                "-o",
                "plant.json",
                "--bode",
                "link.svg",
            ],
            &["--bode link.svg", "the same file as the scenario file"],
        ),
        (
            &["linearize", "s.toml", "--at", "0", "-o", "hard.json"],
            &["-o hard.json", "the same file as the model file"],
        ),
        (
            &["compare", "s.toml", "--markdown", "./sub/../s.toml"],
            &[
                "--markdown ./sub/../s.toml",
                "the same file as the input file s.toml",
            ],
        ),
        (
            &["compare", "s.toml", "--markdown", "hard.json"],
            &["--markdown hard.json", "the same file as the model file"],
        ),
        (
            &[
                "compare",
                "s.toml",
                "--markdown",
                "t.md",
                "--plot",
                "nowhere/t.png",
            ],
            &["--plot nowhere/t.png", "folder nowhere does not exist"],
        ),
    ];
    for (args, expected) in cases {
        refused(args, expected);
    }
}

#[test]
fn the_default_output_folder_is_created_only_when_the_run_starts() {
    let dir = folder(&[("model.toml", MODEL), ("s.toml", SCENARIO)]);
    let o = simulate(dir.path(), &["s.toml", "--plot", "x.pdf"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        !dir.path().join("out").exists(),
        "out/ created on a refusal"
    );
    let bad = SCENARIO.replace("decimation = 5", "decimation = 0");
    std::fs::write(dir.path().join("s.toml"), bad).unwrap();
    assert_eq!(simulate(dir.path(), &["s.toml"]).status.code(), Some(2));
    assert!(
        !dir.path().join("out").exists(),
        "out/ created on a refusal"
    );
    std::fs::write(dir.path().join("s.toml"), SCENARIO).unwrap();
    let o = simulate(dir.path(), &["s.toml"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(
        names_in(&dir.path().join("out")),
        ["s.csv", "s.json", "s.png"]
    );
}

/// Outputs get the mode any file the user writes gets (0666 less the umask, as `File::create`
/// makes it in the same folder), not the 0600 of a temporary file renamed into place.
#[test]
fn outputs_have_the_mode_of_an_ordinary_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir = folder(&[("model.toml", MODEL), ("s.toml", SCENARIO)]);
    let reference = dir.path().join("reference");
    std::fs::File::create(&reference).unwrap();
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let o = simulate(dir.path(), &["s.toml"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for name in ["s.csv", "s.json", "s.png"] {
        let path = dir.path().join("out").join(name);
        assert_eq!(mode(&path), mode(&reference), "{name}: {:o}", mode(&path));
    }
}

/// A blow-up (late: after the outputs were planned and staged) leaves nothing at the final
/// names, not even the plot, and no temporary file: only the documented partial CSV and summary.
#[test]
fn a_blow_up_leaves_no_final_file_and_no_temporary() {
    let model = MODEL
        .replace("inductance = 1e-3", "inductance = 1e-9")
        .replace("current_limit = 2.0\n", "");
    let scenario = SCENARIO.replace("duration = 0.01", "duration = 0.5");
    let dir = folder(&[("model.toml", &model), ("s.toml", &scenario)]);
    std::fs::create_dir(dir.path().join("o")).unwrap();
    let o = simulate(
        dir.path(),
        &["s.toml", "-o", "o/run.csv", "--plot", "o/run.png"],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        names_in(&dir.path().join("o")),
        ["run.partial.csv", "run.partial.json"]
    );
}

/// A scenario of 1000 s at a step of 1e-4 s: ten million steps, far longer than the test waits.
fn long_run_folder() -> tempfile::TempDir {
    let scenario = SCENARIO
        .replace("duration = 0.01", "duration = 1000.0")
        .replace("decimation = 5", "decimation = 100");
    folder(&[("model.toml", MODEL), ("s.toml", &scenario)])
}

/// Starts a long simulate, waits until its temporary CSV exists (the handlers are installed
/// before it is created), sends `signal` and returns the exit status.
fn interrupted_simulate(dir: &Path, signal: i32) -> Option<i32> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args(["simulate", "s.toml", "-o", "run.csv"])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while !names_in(dir).iter().any(|n| n.starts_with(".run.csv.")) {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "no temporary CSV"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: kill(2) on the pid of a child this test spawned and has not reaped
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    child.wait().unwrap().code()
}

#[test]
fn sigterm_and_sigint_stop_a_long_simulate_with_143_and_130_and_no_temporaries() {
    for (signal, status) in [(libc::SIGTERM, 143), (libc::SIGINT, 130)] {
        let dir = long_run_folder();
        assert_eq!(interrupted_simulate(dir.path(), signal), Some(status));
        assert_eq!(
            names_in(dir.path()),
            ["model.toml", "s.toml"],
            "signal {signal}"
        );
    }
}

#[test]
fn a_table_file_of_the_scenario_is_an_input_too() {
    let scenario = SCENARIO.replace(
        "[disturbances]\ntheta = 0.0",
        "[disturbances]\ntheta = { kind = \"table\", file = \"torque.csv\", column = \"T\" }",
    );
    let table = "t,T\n0,0\n0.005,1e-4\n0.02,0\n";
    let files = [
        ("model.toml", MODEL),
        ("s.toml", scenario.as_str()),
        ("torque.csv", table),
    ];
    let dir = folder(&files);
    let o = simulate(dir.path(), &["s.toml", "-o", "./torque.csv"]);
    let message = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{message}");
    assert!(
        message.contains("-o ./torque.csv: the same file as the table file"),
        "{message}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("torque.csv")).unwrap(),
        table
    );
    let o = simulate(dir.path(), &["s.toml", "-o", "run.csv"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "the table is a valid one: {}",
        stderr(&o)
    );
}
