//! `eomgen sweep`: tables independent of the number of threads, a sample equal to a single
//! `eomgen simulate` run, blow-ups recorded, Ctrl-C and `--resume`, bad sweep files.
//!
//! Every sweep here is a few samples of the gimbal on the ship cut to 50 ms (500 RK4 steps).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use eomgen_sweep::arrow_array::{Array, Float64Array, RecordBatch, StringArray};
use eomgen_sweep::parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use super::simulate_support::{Csv, ROOT, folder, stderr, summary};

/// Runs `eomgen sweep ARGS` in `dir`.
fn sweep(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .arg("sweep")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("eomgen runs")
}

fn scenario_path() -> PathBuf {
    Path::new(ROOT).join("scenarios/gimbal_ship_los.toml")
}

/// A sweep file on the shipped gimbal scenario cut to `duration` s: `head` and `body` (top-level
/// keys, then tables), then `[set] duration`.
fn sweep_file(duration: f64, head: &str, body: &str) -> String {
    format!(
        "scenario = {:?}\n{head}\n{body}\n[set]\nduration = {duration}\n",
        scenario_path().display().to_string()
    )
}

/// Three fields: a grid axis on the scenario, a normal on a drivetrain constant, a uniform on
/// a mechanism parameter (the parametric generated code).
const VARIED: &str = r#"
[vary]
"control.pid.alpha.kp" = { kind = "grid", values = [80.0, 120.0] }
"model.motors.R1.resistance" = { kind = "normal", mean = 2.0, std = 0.1 }
"model.parameters.I1_zz" = { kind = "uniform", low = 0.0135, high = 0.0165 }

[metrics]
final_state = true
columns = [{ column = "T_E_gear1", stats = ["min", "max", "rms", "final"] }]
"#;

fn run_ok(dir: &Path, args: &[&str]) {
    let o = sweep(dir, args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "eomgen sweep {args:?}: {}",
        stderr(&o)
    );
}

/// The table of a Parquet file: column names and one batch.
fn read_table(path: &Path) -> RecordBatch {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).unwrap();
    let schema = builder.schema().clone();
    let mut batches: Vec<RecordBatch> = builder.build().unwrap().map(|b| b.unwrap()).collect();
    match batches.len() {
        0 => RecordBatch::new_empty(schema),
        1 => batches.remove(0),
        n => panic!("a small table in {n} batches"),
    }
}

/// The table without its wall-time column (the one column that differs between runs).
fn without_wall_time(batch: &RecordBatch) -> RecordBatch {
    let keep: Vec<usize> = (0..batch.num_columns())
        .filter(|&j| batch.schema().field(j).name() != "wall_time_s")
        .collect();
    assert_eq!(keep.len() + 1, batch.num_columns(), "a wall_time_s column");
    batch.project(&keep).unwrap()
}

fn f64_column<'b>(batch: &'b RecordBatch, name: &str) -> &'b Float64Array {
    batch
        .column_by_name(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .as_any()
        .downcast_ref::<Float64Array>()
        .unwrap()
}

fn statuses(batch: &RecordBatch) -> Vec<String> {
    let c = batch
        .column_by_name("status")
        .unwrap()
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap();
    (0..c.len()).map(|r| c.value(r).to_string()).collect()
}

#[test]
fn jobs_1_and_jobs_2_give_equal_tables_and_a_sample_equals_a_simulate_run() {
    let dir = folder(&[(
        "s.toml",
        &sweep_file(0.05, "samples = 2\nseed = 11", VARIED),
    )]);
    run_ok(dir.path(), &["s.toml", "-o", "one.parquet", "--jobs", "1"]);
    run_ok(
        dir.path(),
        &[
            "s.toml",
            "-o",
            "two.parquet",
            "--jobs",
            "2",
            "--csv",
            "two.csv",
            "--plot",
            "two.png",
        ],
    );
    let (one, two) = (
        read_table(&dir.path().join("one.parquet")),
        read_table(&dir.path().join("two.parquet")),
    );
    assert_eq!(one.num_rows(), 4);
    assert_eq!(statuses(&one), vec!["ok"; 4]);
    assert_eq!(without_wall_time(&one), without_wall_time(&two));
    // the samples differ (the draws and the grid reach the metrics)
    let rms = f64_column(&one, "tracking_rms_alpha_rad");
    assert!((1..4).all(|r| rms.value(r) != rms.value(0)), "{rms:?}");
    let kp = f64_column(&one, "control.pid.alpha.kp");
    assert_eq!(
        (0..4).map(|r| kp.value(r)).collect::<Vec<_>>(),
        vec![80.0, 80.0, 120.0, 120.0]
    );
    // the CSV has the same rows; the plot exists
    let csv = std::fs::read_to_string(dir.path().join("two.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5);
    assert!(csv.starts_with("index,control.pid.alpha.kp,"));
    assert!(dir.path().join("two.png").metadata().unwrap().len() > 10_000);
    sample_equals_simulate(dir.path(), &one, 3);
}

/// Sample `r` of the table against `eomgen simulate` of a scenario with its values written in.
fn sample_equals_simulate(dir: &Path, table: &RecordBatch, r: usize) {
    let value = |name: &str| f64_column(table, name).value(r);
    let text = std::fs::read_to_string(scenario_path()).unwrap();
    let mut doc: toml::Table = text.parse().unwrap();
    let model = Path::new(ROOT).join("models/gimbal.toml");
    doc.insert("model".into(), model.display().to_string().into());
    doc.insert("duration".into(), 0.05.into());
    doc["control"]["pid"]["alpha"]
        .as_table_mut()
        .unwrap()
        .insert("kp".into(), value("control.pid.alpha.kp").into());
    let set = |doc: &mut toml::Table, text: &str| {
        let extra: toml::Table = text.parse().unwrap();
        doc.extend(extra);
    };
    set(
        &mut doc,
        &format!(
            "parameters = {{ I1_zz = {:?} }}\ndrivetrain = {{ motors = {{ R1 = {{ resistance = {:?} }} }} }}",
            value("model.parameters.I1_zz"),
            value("model.motors.R1.resistance")
        ),
    );
    std::fs::write(dir.join("one.toml"), toml::to_string(&doc).unwrap()).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args(["simulate", "one.toml", "-o", "run.csv", "--no-plot"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = summary(&dir.join("run.json"));
    assert_eq!(s["backend"], "generated (parametric)");
    for (k, axis) in ["alpha", "beta"].iter().enumerate() {
        assert_eq!(s["tracking"][k]["axis"], *axis);
        assert_eq!(
            s["tracking"][k]["rms_rad"].as_f64().unwrap(),
            value(&format!("tracking_rms_{axis}_rad"))
        );
        assert_eq!(
            s["tracking"][k]["max_abs_rad"].as_f64().unwrap(),
            value(&format!("tracking_max_{axis}_rad"))
        );
    }
    assert_eq!(
        s["mode_switches"]["total"].as_f64().unwrap(),
        value("mode_switches")
    );
    assert_eq!(
        s["final_state"]["alpha_dot"].as_f64().unwrap(),
        value("final_alpha_dot")
    );
    let csv = Csv::read(&dir.join("run.csv"));
    let max_abs = |c: &[f64]| c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert_eq!(max_abs(&csv.col("i_R1")), value("max_abs_i_R1_A"));
    assert_eq!(
        max_abs(&csv.col("theta_b_gear2")),
        value("max_abs_theta_b_gear2_rad")
    );
    let shaft = csv.col("T_E_gear1");
    let rms = (shaft.iter().map(|x| x * x).sum::<f64>() / shaft.len() as f64).sqrt();
    assert!((rms - value("T_E_gear1_rms")).abs() <= 1e-12 * rms.abs());
    assert_eq!(*shaft.last().unwrap(), value("T_E_gear1_final"));
}

#[test]
fn a_sample_that_blows_up_is_recorded_and_the_others_complete() {
    // a gear a million times stiffer: RK4 at 1e-4 s is far outside its stability region
    let body = r#"
[vary]
"model.gears.gear1.stiffness" = { kind = "grid", values = [300.0, 3.0e8, 250.0] }
"#;
    let dir = folder(&[("s.toml", &sweep_file(0.05, "seed = 1", body))]);
    run_ok(dir.path(), &["s.toml", "-o", "t.parquet", "--jobs", "2"]);
    let t = read_table(&dir.path().join("t.parquet"));
    assert_eq!(statuses(&t), vec!["ok", "blow-up", "ok"]);
    let failure = f64_column(&t, "failure_time_s");
    assert!(failure.is_null(0) && !failure.is_null(1) && failure.value(1) < 0.05);
    let rms = f64_column(&t, "tracking_rms_alpha_rad");
    assert!(rms.is_null(1) && rms.value(0).is_finite() && rms.value(2).is_finite());
}

#[test]
fn resume_after_ctrl_c_gives_the_uninterrupted_table() {
    let dir = folder(&[("s.toml", &sweep_file(2.0, "samples = 8\nseed = 5", VARIED))]);
    let started = std::time::Instant::now();
    run_ok(
        dir.path(),
        &["s.toml", "-o", "whole.parquet", "--jobs", "2"],
    );
    // on one thread the same sweep takes one to two times as long (two on free cores, one when
    // other work loads the machine): a third of the two-thread time is before its end either way
    let halfway = (started.elapsed() / 3).max(std::time::Duration::from_millis(300));
    let mut child = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .args(["sweep", "s.toml", "-o", "part.parquet", "--jobs", "1"])
        .current_dir(dir.path())
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let checked = lines.next().unwrap().unwrap();
    assert!(checked.contains("to run"), "{checked}");
    std::thread::sleep(halfway);
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let rest: Vec<String> = lines.map(|l| l.unwrap()).collect();
    let status = child.wait().unwrap();
    let part = read_table(&dir.path().join("part.parquet"));
    assert_eq!(status.code(), Some(130), "{rest:?}");
    assert!(part.num_rows() < 16, "the interrupt came after the end");
    run_ok(dir.path(), &["s.toml", "-o", "part.parquet", "--resume"]);
    let (whole, resumed) = (
        read_table(&dir.path().join("whole.parquet")),
        read_table(&dir.path().join("part.parquet")),
    );
    assert_eq!(whole.num_rows(), 16);
    assert_eq!(without_wall_time(&whole), without_wall_time(&resumed));
}

/// A bad sweep (file or flags) is refused with exit 2, the message containing `expected`, and
/// no table written.
fn refused(files: &[(&str, &str)], args: &[&str], expected: &[&str]) {
    let dir = folder(files);
    let o = sweep(dir.path(), args);
    let message = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {message}");
    for e in expected {
        assert!(message.contains(e), "{args:?}: {e:?} not in {message}");
    }
    let written: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| !files.iter().any(|(f, _)| f == n))
        .collect();
    assert!(written.is_empty(), "{args:?} wrote {written:?}");
}

#[test]
fn bad_sweep_files_are_refused_before_any_run() {
    let args = ["s.toml", "-o", "t.parquet", "--plot", "t.png"];
    let cases: &[(&str, &[&str])] = &[
        ("samples = 2\nseed = 1\ncolour = 3", &["s.toml", "colour"]),
        ("samples = 2", &["s.toml", "seed"]),
        ("seed = 1", &["s.toml", "samples", "grid"]),
        (
            "samples = 2\nseed = 1\n[vary]\n\"control.pid.alpha.kp\" = { kind = \"uniform\", low = 2.0, high = 1.0 }",
            &["vary.\"control.pid.alpha.kp\".high", "greater than low"],
        ),
        (
            "samples = 2\nseed = 1\n[vary]\n\"control.pid.alpha.kp\" = { kind = \"normal\", mean = 100.0, std = 0.0 }",
            &["std", "> 0"],
        ),
        (
            "samples = 2\nseed = 1\n[vary]\n\"control.pid.alpha.kp\" = { kind = \"truncated-normal\", mean = 0.0, std = 1.0, low = 8.0, high = 9.0 }",
            &["probability"],
        ),
        (
            "samples = 2\nseed = 1\n[vary]\n\"control.pid.alpha.kp\" = { kind = \"gaussian\", mean = 0.0 }",
            &["vary", "gaussian"],
        ),
        (
            "seed = 1\n[vary]\n\"control.pid.alpha.kp\" = { kind = \"grid\", start = 1.0 }",
            &["grid", "count"],
        ),
        (
            "samples = 2\nseed = 1\n[vary]\n\"control..kp\" = { kind = \"values\", values = [1.0] }",
            &["control..kp"],
        ),
        (
            "samples = 2\nseed = 1\n[metrics]\ncolumns = [{ column = \"T_E_gear9\", stats = [\"max\"] }]",
            &["metrics.columns[0].column", "T_E_gear9"],
        ),
        (
            "samples = 2\nseed = 1\n[plot]\nmetric = \"speed\"",
            &["plot.metric", "speed"],
        ),
        // a drawn mass below zero in some sample: the sample, the field and its value
        (
            "samples = 40\nseed = 3\n[vary]\n\"model.parameters.m2\" = { kind = \"uniform\", low = -0.1, high = 1.0 }",
            &["sample ", "vary.\"model.parameters.m2\" = -0.0", "m2"],
        ),
    ];
    for (text, expected) in cases {
        let file = sweep_file(0.05, "", text);
        refused(&[("s.toml", &file)], &args, expected);
    }
    refused(
        &[(
            "s.toml",
            "scenario = \"nowhere.toml\"\nsamples = 1\nseed = 1",
        )],
        &args,
        &["s.toml", "scenario", "nowhere.toml"],
    );
    let good = sweep_file(0.05, "samples = 1\nseed = 1", "");
    refused(
        &[("s.toml", &good)],
        &["s.toml", "-o", "t.csv"],
        &["-o", ".parquet"],
    );
    refused(
        &[("s.toml", &good)],
        &["s.toml", "-o", "t.parquet", "--resume"],
        &["--resume", "no table"],
    );
    refused(
        &[("s.toml", &good), ("t.parquet", "not parquet")],
        &["s.toml", "-o", "t.parquet", "--resume"],
        &["--resume"],
    );
}

#[test]
fn resume_refuses_a_table_of_another_sweep_file() {
    let dir = folder(&[
        ("a.toml", &sweep_file(0.02, "samples = 1\nseed = 1", "")),
        ("b.toml", &sweep_file(0.02, "samples = 1\nseed = 2", "")),
    ]);
    run_ok(dir.path(), &["a.toml", "-o", "t.parquet"]);
    let before = std::fs::read(dir.path().join("t.parquet")).unwrap();
    let o = sweep(dir.path(), &["b.toml", "-o", "t.parquet", "--resume"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not written by this sweep file"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read(dir.path().join("t.parquet")).unwrap(), before);
}

/// `--jobs -1` is the flag's value, refused by its range check naming the flag and the range
/// (not clap's "unexpected argument").
#[test]
fn a_negative_jobs_count_names_the_flag_and_its_range() {
    let file = sweep_file(0.01, "samples = 2\nseed = 1", VARIED);
    for jobs in ["-1", "0"] {
        refused(
            &[("s.toml", &file)],
            &["s.toml", "-o", "t.parquet", "--jobs", jobs],
            &[
                &format!("'{jobs}' for '--jobs <JOBS>'"),
                "is not in 1..=1024",
            ],
        );
    }
}
