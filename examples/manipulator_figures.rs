//! Runs a flexible-manipulator scenario (no control loop) through Newton-Euler and draws the
//! figures after Fig. 6 of the flexible-manipulator paper:
//! `cargo run --release --example manipulator_figures -- scenarios/pendulum_t1.toml docs/figures`
//! writes `docs/figures/<scenario>_response.png` and `docs/figures/<scenario>_paths.png`.
//!
//! Once `eomgen simulate` exists, this is what its plot of a manipulator run should show; the
//! backend is the only thing to change (`FreeRun::from_scenario` takes any `Dynamics`).

use std::path::PathBuf;
use std::process::ExitCode;

use eomgen::output::ManipulatorRecord;
use eomgen::runtime::manipulator::{EndFrames, FreeRun};
use eomgen::runtime::{BaseMotionSource, NewtonEuler, Scenario};
use nalgebra::Vector3;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scenario, dir] = args.as_slice() else {
        eprintln!("usage: manipulator_figures SCENARIO OUTPUT_DIR");
        return ExitCode::from(2);
    };
    match run(&PathBuf::from(scenario), &PathBuf::from(dir)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("manipulator_figures: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(path: &PathBuf, dir: &PathBuf) -> Result<(), String> {
    let scenario = Scenario::from_file(path).map_err(|e| e.to_string())?;
    let model = &scenario.model;
    let mechanism = model
        .mechanism(&model.default_values())
        .map_err(|e| e.to_string())?;
    let mut ends = EndFrames::new(&mechanism).map_err(|e| e.to_string())?;
    let mut run = FreeRun::from_scenario(&scenario, NewtonEuler::new(mechanism))
        .map_err(|e| e.to_string())?;
    let n = model.dof();
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut record = ManipulatorRecord {
        name: name.clone(),
        coordinates: model.coordinates().into_iter().map(String::from).collect(),
        members: ends.members().iter().map(|m| m.name.clone()).collect(),
        ..Default::default()
    };
    let decimation = scenario.output.decimation;
    let mut positions = vec![Vector3::zeros(); ends.members().len()];
    let mut sample = |t: f64, x: &[f64], record: &mut ManipulatorRecord| {
        let angles = scenario.base_motion.base_motion(t).angles;
        ends.positions(&x[..n], &angles, &mut positions);
        record.time.push(t);
        record.q.push(x[..n].to_vec());
        record.qd.push(x[n..2 * n].to_vec());
        record
            .ends
            .push(positions.iter().map(|p| [p.x, p.y, p.z]).collect());
    };
    let x0 = run.initial_state.clone();
    sample(0.0, &x0, &mut record);
    let mut x = x0;
    let mut stats = Default::default();
    let mut step = 0usize;
    let (method, h, duration) = (run.method.clone(), run.step, run.duration);
    run.integrate(method, h, duration, &mut x, &mut stats, |t, x| {
        step += 1;
        if step.is_multiple_of(decimation) {
            sample(t, x, &mut record);
        }
    })
    .map_err(|e| e.to_string())?;
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let response = dir.join(format!("{name}_response.png"));
    let paths = dir.join(format!("{name}_paths.png"));
    record.plot_response(&response).map_err(|e| e.to_string())?;
    record.plot_end_paths(&paths).map_err(|e| e.to_string())?;
    println!(
        "{}: {} steps, {} evaluations; wrote {} and {}",
        path.display(),
        stats.steps,
        stats.rhs_evaluations,
        response.display(),
        paths.display()
    );
    Ok(())
}
