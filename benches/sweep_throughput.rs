//! Throughput of `eomgen sweep` with 1 and 2 worker threads, timed in interleaved rounds
//! (`benches/README.md`, "Sweep throughput"). Not asserted anywhere.
//!
//! Each round runs the same short sweep — the example study `scenarios/gimbal_monte_carlo.toml`
//! cut to a few samples of a shorter duration — with `--jobs 1`, `--jobs 2`, `--jobs 2`,
//! `--jobs 1` (ABBA, so that a drift of the machine's speed within a round weighs on both alike).
//! A batch's throughput is its samples over the run time the command reports (the runs only:
//! not the start-up nor the check of the samples); a round's ratio is the mean 2-job throughput
//! over the mean 1-job one. The report gives each throughput's median and the ratio's median,
//! quartiles and extremes over the rounds.
//!
//! ```sh
//! cargo bench --bench sweep_throughput                              # 9 rounds of 8 samples of 1 s
//! cargo bench --bench sweep_throughput -- --rounds 5 --samples 16 --duration 5
//! ```

use std::path::{Path, PathBuf};
use std::process::Command;

struct Options {
    rounds: usize,
    samples: u64,
    duration: f64,
    study: PathBuf,
}

fn options() -> Options {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut o = Options {
        rounds: 9,
        samples: 8,
        duration: 1.0,
        study: root.join("scenarios/gimbal_monte_carlo.toml"),
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut k = 0;
    while k < args.len() {
        let value = args.get(k + 1).cloned().unwrap_or_default();
        match args[k].as_str() {
            "--rounds" => o.rounds = value.parse().expect("--rounds N"),
            "--samples" => o.samples = value.parse().expect("--samples N"),
            "--duration" => o.duration = value.parse().expect("--duration S"),
            "--study" => o.study = PathBuf::from(value),
            // cargo bench passes --bench; anything else is a filter of no use here
            _ => {
                k += 1;
                continue;
            }
        }
        k += 2;
    }
    o
}

/// The study cut to `samples` samples of `duration` s, its scenario path made absolute.
fn cut_study(o: &Options, dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(&o.study).expect("the study file");
    let mut doc: toml::Table = text.parse().expect("the study is TOML");
    let folder = o.study.parent().unwrap_or(Path::new("."));
    let scenario = folder.join(doc["scenario"].as_str().expect("scenario"));
    doc.insert("scenario".into(), scenario.display().to_string().into());
    doc.insert("samples".into(), (o.samples as i64).into());
    let set = doc
        .entry("set")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    set.as_table_mut()
        .expect("[set] is a table")
        .insert("duration".into(), o.duration.into());
    let path = dir.join("bench_sweep.toml");
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

/// Runs the sweep with `jobs` threads; samples per second of run time (as the command reports).
fn throughput(sweep: &Path, dir: &Path, jobs: u32) -> f64 {
    let out = Command::new(env!("CARGO_BIN_EXE_eomgen"))
        .arg("sweep")
        .arg(sweep)
        .args(["-o", "bench.parquet", "--jobs", &jobs.to_string()])
        .current_dir(dir)
        .output()
        .expect("eomgen runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "eomgen sweep failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // "...; ran N in X s on J thread(s) (R samples/s)"
    let rate = stdout.find(" samples/s)").and_then(|end| {
        let start = stdout[..end].rfind('(')? + 1;
        stdout[start..end].parse::<f64>().ok()
    });
    rate.unwrap_or_else(|| panic!("no rate in {stdout}"))
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let x = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (x - lo as f64)
}

fn main() {
    let o = options();
    let dir = tempfile::tempdir().unwrap();
    let sweep = cut_study(&o, dir.path());
    let (mut one, mut two, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..o.rounds {
        let a1 = throughput(&sweep, dir.path(), 1);
        let b1 = throughput(&sweep, dir.path(), 2);
        let b2 = throughput(&sweep, dir.path(), 2);
        let a2 = throughput(&sweep, dir.path(), 1);
        let (a, b) = (0.5 * (a1 + a2), 0.5 * (b1 + b2));
        eprintln!(
            "round {round}: 1 job {a:.2} samples/s, 2 jobs {b:.2} samples/s, ratio {:.3}",
            b / a
        );
        one.push(a);
        two.push(b);
        ratios.push(b / a);
    }
    for v in [&mut one, &mut two, &mut ratios] {
        v.sort_by(f64::total_cmp);
    }
    println!(
        "sweep throughput, {} rounds (ABBA) of {} samples of {} s of {}:",
        o.rounds,
        o.samples,
        o.duration,
        o.study.display()
    );
    println!("  1 job : median {:.2} samples/s", quantile(&one, 0.5));
    println!("  2 jobs: median {:.2} samples/s", quantile(&two, 0.5));
    println!(
        "  ratio 2 jobs / 1 job: median {:.3}, quartiles {:.3} – {:.3}, extremes {:.3} – {:.3}",
        quantile(&ratios, 0.5),
        quantile(&ratios, 0.25),
        quantile(&ratios, 0.75),
        ratios[0],
        ratios[ratios.len() - 1]
    );
}
