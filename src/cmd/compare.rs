//! `eomgen compare INPUT`: the integrator comparison of the flexible-manipulator paper (section 4.3,
//! conclusion in section 5) for a scenario or a model: every method over a range of step sizes
//! (Dormand–Prince over a range of tolerances), each against a reference run (RK10 at a much
//! smaller step), with its work (steps, right-hand-side evaluations, wall time), its error at the
//! final time and its energy change. Prints a table; optionally writes it into a Markdown file
//! (between markers, leaving the rest of the file alone) and draws the work–precision diagram.
//! `docs/integrator-comparison.md` is its output and its discussion.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use eomgen::output::{Format, OutputPlan, Slot, XyPanel, XySeries, plot_xy_into};
use eomgen_runtime::integrate::tableau::{DORMAND_PRINCE_5, EULER, HEUN, RK4, RK10};
use eomgen_runtime::integrate::{DOP853, Failure, Method};
use eomgen_runtime::manipulator::{
    Candidate, FreeRun, Outcome, imaginary_stability_limit, mechanical_energy, natural_frequencies,
    run_candidate, state_error,
};
use eomgen_runtime::names::Named;
use eomgen_runtime::verify::BackendError;
use eomgen_runtime::{Backend, BaseMotion, BaseMotionSource, Dynamics, Model, Scenario};

use super::interrupt::Interrupt;
use super::{CliError, backend_parser};
use eomgen::backend;

/// Imaginary stability limits below this are reported as none (Heun's `|R(iy)|² = 1 + y⁴/4`
/// exceeds 1 by less than the scan's slack near 0).
const MIN_STABILITY_LIMIT: f64 = 0.01;

/// Relative slack when checking that a step divides the horizon.
const WHOLE_STEPS_SLACK: f64 = 1e-9;

#[derive(clap::Args)]
pub struct Args {
    /// Scenario file (a TOML file with `model = ...`), or a model file (then give --duration and
    /// --initial).
    pub input: PathBuf,
    /// Methods to compare, comma-separated: euler, constant-acceleration, heun, rk4, rk10, dopri5,
    /// dop853.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "euler,constant-acceleration,heun,rk4,rk10,dopri5,dop853"
    )]
    pub methods: Vec<String>,
    /// Fixed step sizes (s), comma-separated; each must divide the horizon into whole steps.
    /// Default: h = T/N for N = N0, 2 N0, … (--halvings), N0 the first power of 2 with
    /// ω_max h ≤ 2 (ω_max the fastest linear mode about q = 0; RK4 is stable up to 2.83).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub steps: Vec<f64>,
    /// Number of halvings of the default steps (default 4: five steps).
    #[arg(long, default_value_t = 4, allow_negative_numbers = true)]
    pub halvings: u32,
    /// Tolerances of dopri5 and dop853 (rtol = atol), comma-separated.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "1e-4,1e-6,1e-8,1e-10",
        allow_negative_numbers = true
    )]
    pub tolerances: Vec<f64>,
    /// Horizon T (s). Default: the scenario's duration.
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Step of the reference run (RK10), s. Default: half the smallest step.
    #[arg(long, allow_negative_numbers = true)]
    pub reference_step: Option<f64>,
    /// Backend of every run. The other backends, where available, repeat the reference run and
    /// their agreement is reported.
    #[arg(
        long,
        value_parser = backend_parser(Backend::EVALUATOR_NAMES),
        default_value_t = Backend::NewtonEuler
    )]
    pub backend: Backend,
    /// Model input only: the initial state, `NAME=VALUE` as in a scenario's [initial]
    /// (e.g. `a1_deg=10,a2_deg=-10`).
    #[arg(long, value_delimiter = ',')]
    pub initial: Vec<String>,
    /// Markdown file to write the table into (between `<!-- eomgen compare: NAME begin/end -->`
    /// markers, which are added at the end if absent).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Work–precision plot (.png or .svg): error at T against right-hand-side evaluations.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// One row of the table.
#[derive(Clone, Debug)]
pub struct Row {
    pub outcome: Outcome,
    /// `[max |Δq|, max |Δq̇|]` at T against the reference; NaN after a failure.
    pub error: [f64; 2],
}

fn input_error(msg: impl Into<String>) -> CliError {
    CliError::Input(msg.into())
}

/// A scenario from the input: a scenario file as is, or a model file with --duration/--initial.
fn load_scenario(args: &Args) -> Result<Scenario, CliError> {
    let path = &args.input;
    let text = std::fs::read_to_string(path)
        .map_err(|e| input_error(format!("{}: cannot read: {e}", path.display())))?;
    let table: toml::Table = text
        .parse()
        .map_err(|e| input_error(format!("{}: not TOML: {e}", path.display())))?;
    if table.contains_key("model") {
        if !args.initial.is_empty() {
            return Err(input_error(format!(
                "--initial = {}: only for a model input; {} is a scenario, edit its [initial]",
                args.initial.join(","),
                path.display()
            )));
        }
        return Scenario::from_file(path).map_err(|e| input_error(e.to_string()));
    }
    // A model: check it loads (its own errors name it), then wrap it in a scenario.
    Model::from_file(path)?;
    let duration = args.duration.ok_or_else(|| {
        input_error(format!(
            "{}: a model input needs --duration (s)",
            path.display()
        ))
    })?;
    let absolute =
        std::fs::canonicalize(path).map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    let mut text = format!(
        "model = {:?}\nduration = {duration:?}\n[initial]\n",
        absolute.display().to_string()
    );
    for entry in &args.initial {
        let (name, value) = entry
            .split_once('=')
            .ok_or_else(|| input_error(format!("--initial = {entry}: expected NAME=VALUE")))?;
        let value: f64 = value
            .trim()
            .parse()
            .map_err(|_| input_error(format!("--initial = {entry}: {value:?} is not a number")))?;
        writeln!(text, "{} = {value:?}", name.trim()).unwrap();
    }
    // the step is a placeholder: compare chooses its own
    text.push_str("[integrator]\nmethod = \"rk4\"\nstep = ");
    writeln!(text, "{duration:?}").unwrap();
    let name = format!("{} (--initial)", path.display());
    Scenario::from_toml_str(&text, &name).map_err(|e| input_error(e.to_string()))
}

/// Whether `h` divides `span` into whole steps (the integrator's own rule).
fn whole_steps(span: f64, h: f64) -> bool {
    let n = span / h;
    n.round() >= 1.0 && (n - n.round()).abs() <= WHOLE_STEPS_SLACK * n.max(1.0)
}

fn check_step(what: &str, h: f64, horizon: f64) -> Result<(), CliError> {
    if !(h.is_finite() && h > 0.0) {
        return Err(input_error(format!(
            "{what} = {h}: must be a positive number of seconds"
        )));
    }
    if h > horizon {
        return Err(input_error(format!(
            "{what} = {h}: larger than the horizon T = {horizon} s"
        )));
    }
    if !whole_steps(horizon, h) {
        return Err(input_error(format!(
            "{what} = {h}: does not divide the horizon T = {horizon} s into whole steps ({} steps)",
            horizon / h
        )));
    }
    Ok(())
}

fn backend_dynamics(model: &Model, kind: Backend) -> Result<Box<dyn Dynamics>, BackendError> {
    let mut factory = backend::factory(model, kind, false)?;
    factory(&model.default_values())
}

fn energy_at(run: &mut FreeRun<Box<dyn Dynamics>>, base: &BaseMotion, x: &[f64]) -> f64 {
    let layout = *run.system.layout();
    let springs = run.system.drivetrain().springs.clone();
    mechanical_energy(
        run.system.dynamics_mut(),
        &springs,
        &x[layout.positions()],
        &x[layout.rates()],
        base,
    )
}

fn sci(v: f64) -> String {
    if v.is_nan() {
        "-".into()
    } else {
        format!("{v:.2e}")
    }
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    // ---- inputs, all checked before any work ----
    let mut methods: Vec<Method> = Vec::new();
    for m in &args.methods {
        let method: Method = m.trim().parse().map_err(|_| {
            input_error(format!(
                "--methods = {m}: unknown method (known: {})",
                Method::NAMES.join(", ")
            ))
        })?;
        if !methods.contains(&method) {
            methods.push(method);
        }
    }
    for &tol in &args.tolerances {
        if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
            return Err(input_error(format!(
                "--tolerances = {tol}: must be in (0, 1)"
            )));
        }
    }
    let scenario = load_scenario(&args)?;
    let (plan, slots) = output_plan(&args, &scenario)?;
    let horizon = args.duration.unwrap_or(scenario.duration);
    if !(horizon.is_finite() && horizon > 0.0) {
        return Err(input_error(format!(
            "--duration = {horizon}: must be a positive number of seconds"
        )));
    }
    for &h in &args.steps {
        check_step("--steps", h, horizon)?;
    }
    let model = &scenario.model;
    let dynamics = backend_dynamics(model, args.backend)
        .map_err(|e| input_error(format!("--backend {}: {e}", args.backend)))?;
    let mut run =
        FreeRun::from_scenario(&scenario, dynamics).map_err(|e| input_error(e.to_string()))?;
    let n = model.dof();
    let layout = *run.system.layout();
    let base0 = scenario.base_motion.base_motion(0.0);
    let base_end = scenario.base_motion.base_motion(horizon);

    // ---- the fastest linear mode and the stability limits ----
    let springs = run.system.drivetrain().springs.clone();
    let w2 = natural_frequencies(
        run.system.dynamics_mut(),
        &springs,
        &vec![0.0; n],
        &BaseMotion::FIXED,
    )
    .map_err(|e| CliError::Failed(e.to_string()))?;
    let omega_max = w2.last().copied().unwrap_or(0.0).max(0.0).sqrt();
    let omega_min = w2.iter().copied().find(|&v| v > 0.0).unwrap_or(0.0).sqrt();
    let limits: Vec<(&str, f64)> = [&EULER, &HEUN, &RK4, &RK10, &DORMAND_PRINCE_5, &DOP853]
        .into_iter()
        .map(|t| (t.name, imaginary_stability_limit(t, 1e-4, 30.0)))
        .collect();

    let steps: Vec<f64> = if args.steps.is_empty() {
        let n0 = ((horizon * omega_max / 2.0).ceil().max(16.0) as u64).next_power_of_two();
        (0..=args.halvings)
            .map(|k| horizon / (n0 << k) as f64)
            .collect()
    } else {
        args.steps.clone()
    };
    let finest = steps.iter().copied().fold(f64::INFINITY, f64::min);
    let reference_step = args.reference_step.unwrap_or(finest / 2.0);
    check_step("--reference-step", reference_step, horizon)?;

    let mut header = String::new();
    let x0 = run.initial_state.clone();
    let e0 = energy_at(&mut run, &base0, &x0);
    writeln!(
        header,
        "input: {} (model {}, {} coordinates, sha256 {})",
        args.input.display(),
        model.name,
        n,
        &model.sha256[..12.min(model.sha256.len())]
    )
    .unwrap();
    writeln!(
        header,
        "backend: {}; horizon T = {horizon} s; E(0) = K + U + spring energy = {e0:.6e} J",
        args.backend
    )
    .unwrap();
    writeln!(
        header,
        "linear modes about q = 0: slowest {:.3} Hz, fastest {:.1} Hz (omega_max = {:.4e} rad/s)",
        omega_min / std::f64::consts::TAU,
        omega_max / std::f64::consts::TAU,
        omega_max
    )
    .unwrap();
    let mut limit_text = String::from(
        "stability on the imaginary axis, h_max = y0 / omega_max: constant-acceleration none (|det| = 1 + (omega h)^2/2 > 1)",
    );
    for (name, y0) in &limits {
        if *y0 < MIN_STABILITY_LIMIT {
            write!(limit_text, "; {name} none (|R(iy)| > 1 for every y > 0)").unwrap();
        } else {
            write!(
                limit_text,
                "; {name} y0 = {y0:.3}, h_max = {:.3e} s",
                y0 / omega_max
            )
            .unwrap();
        }
    }
    writeln!(header, "{limit_text}").unwrap();
    // joint control and end loads do work on the structure: E is then not a first integral
    let driving: Vec<&str> = [
        (scenario.joint_control.is_active(), "[joint_control]"),
        (scenario.end_loads.is_active(), "[end_loads]"),
    ]
    .into_iter()
    .filter_map(|(active, name)| active.then_some(name))
    .collect();
    if !driving.is_empty() {
        writeln!(
            header,
            "E is not conserved: {} do work; abs ΔE is each run's |E(T) − E(0)|, to be read against the reference's (below)",
            driving.join(" and ")
        )
        .unwrap();
    }
    print!("{header}");

    // ---- reference ----
    let interrupt = Interrupt::install()?;
    let reference_candidate = Candidate::Fixed {
        method: Method::Rk10,
        step: reference_step,
    };
    let reference = run_candidate(&mut run, &reference_candidate, horizon);
    let x_ref = reference.final_state.clone().map_err(|e| {
        CliError::Failed(format!(
            "reference run (rk10, h = {reference_step} s) failed: {}",
            e.without_state()
        ))
    })?;
    let mut reference_text = format!(
        "reference: rk10, h = {reference_step:.4e} s ({} steps, {} evaluations, {:.0} ms)",
        reference.stats.steps,
        reference.stats.rhs_evaluations,
        reference.wall_time.as_secs_f64() * 1e3,
    );
    if !driving.is_empty() {
        let de = (energy_at(&mut run, &base_end, &x_ref) - e0).abs();
        write!(reference_text, "; its abs ΔE = {}", sci(de)).unwrap();
    }
    for kind in Backend::EVALUATORS
        .into_iter()
        .filter(|k| *k != args.backend)
    {
        let other = backend_dynamics(model, kind)
            .map_err(|e| e.to_string())
            .and_then(|d| FreeRun::from_scenario(&scenario, d).map_err(|e| e.to_string()));
        match other {
            Err(reason) => write!(reference_text, "; {}: {reason}", kind).unwrap(),
            Ok(mut other) => {
                let o = run_candidate(&mut other, &reference_candidate, horizon);
                match o.final_state {
                    Ok(x) => {
                        let d = state_error(&x, &x_ref, &layout);
                        write!(
                            reference_text,
                            "; {} backend agrees to {} rad, {} rad/s",
                            kind,
                            sci(d[0]),
                            sci(d[1])
                        )
                        .unwrap()
                    }
                    Err(e) => {
                        let e = e.without_state();
                        write!(reference_text, "; {} backend failed: {e}", kind).unwrap()
                    }
                }
            }
        }
    }

    // ---- the candidates ----
    let mut candidates = Vec::new();
    for method in &methods {
        if method.is_adaptive() {
            candidates.extend(
                args.tolerances
                    .iter()
                    .map(|&tolerance| Candidate::Adaptive {
                        dop853: matches!(method, Method::Dop853(_)),
                        tolerance,
                        initial_step: steps[0],
                    }),
            )
        } else {
            candidates.extend(steps.iter().map(|&step| Candidate::Fixed {
                method: method.clone(),
                step,
            }))
        }
    }
    let table_head = "| method | h (s) or tol | steps | f evals | wall (ms) | max abs err q (rad) | max abs err q̇ (rad/s) | abs ΔE (J) | note |\n| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |\n";
    print!("{table_head}");
    let mut table = String::from(table_head);
    let mut rows = Vec::new();
    for candidate in &candidates {
        interrupt.check("nothing written")?;
        let outcome = run_candidate(&mut run, candidate, horizon);
        let (error, energy_change, note) = match &outcome.final_state {
            Ok(x) => {
                let error = state_error(x, &x_ref, &layout);
                let de = (energy_at(&mut run, &base_end, x) - e0).abs();
                let note = if error[0] > 0.1 {
                    "diverged".to_string()
                } else {
                    String::new()
                };
                (error, de, note)
            }
            Err(e) => {
                let cause = match &e.cause {
                    Failure::Rhs(_) | Failure::NonFiniteState { .. } => {
                        "diverged: non-finite".to_string()
                    }
                    other => other.to_string(),
                };
                (
                    [f64::NAN; 2],
                    f64::NAN,
                    format!("{cause} at t = {} s", e.time),
                )
            }
        };
        let setting = match candidate {
            Candidate::Fixed { step, .. } => format!("h = {step:.3e}"),
            Candidate::Adaptive { tolerance, .. } => format!("tol = {tolerance:.0e}"),
        };
        let line = format!(
            "| {} | {setting} | {} | {} | {:.0} | {} | {} | {} | {note} |\n",
            candidate.method_name(),
            outcome.stats.steps,
            outcome.stats.rhs_evaluations,
            outcome.wall_time.as_secs_f64() * 1e3,
            sci(error[0]),
            sci(error[1]),
            sci(energy_change)
        );
        print!("{line}");
        table.push_str(&line);
        rows.push(Row { outcome, error });
    }

    interrupt.check("nothing written")?;
    // the reference's own accuracy: rk10 at twice its step (a row of the table, or run now)
    let twice = Candidate::Fixed {
        method: Method::Rk10,
        step: 2.0 * reference_step,
    };
    let check_state = match rows.iter().find(|r| r.outcome.candidate == twice) {
        Some(r) => r.outcome.final_state.clone(),
        None => run_candidate(&mut run, &twice, horizon).final_state,
    };
    let accuracy = check_state
        .map(|x| state_error(&x, &x_ref, &layout))
        .unwrap_or([f64::NAN; 2]);
    write!(
        reference_text,
        "; rk10 at 2h differs by {} rad, {} rad/s (the reference's accuracy)",
        sci(accuracy[0]),
        sci(accuracy[1])
    )
    .unwrap();
    println!("{reference_text}");
    writeln!(header, "{reference_text}").unwrap();

    interrupt.check("nothing written")?;
    // ---- outputs: written together ----
    let staging = plan.start()?;
    let name = args
        .input
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| model.name.clone());
    if let Some(slot) = slots[0] {
        let title = format!("Work–precision: {name}, T = {horizon} s ({})", args.backend);
        let series: Vec<XySeries> = methods
            .iter()
            .map(|method| method.name())
            .map(|m| XySeries {
                name: m.to_string(),
                points: rows
                    .iter()
                    .filter(|r| r.outcome.candidate.method_name() == m)
                    .filter(|r| r.error[0].is_finite() && r.error[0] < 0.1)
                    // an error of exactly 0 drawn at the f64 roundoff level
                    .map(|r| {
                        (
                            r.outcome.stats.rhs_evaluations as f64,
                            r.error[0].max(1e-16),
                        )
                    })
                    .collect(),
                markers: true,
            })
            .collect();
        let panel = XyPanel {
            title: format!(
                "error at T against rk10 h = {reference_step:.2e} s; diverged runs left out"
            ),
            x_label: "right-hand-side evaluations".into(),
            y_label: "max |q - q_ref| at T (rad)".into(),
            log_x: true,
            log_y: true,
            equal_scales: false,
            series,
            vertical_lines: Vec::new(),
        };
        plot_xy_into(staging.file(slot), &title, &[panel])?;
    }
    if let (Some(path), Some(slot)) = (&args.markdown, slots[1]) {
        let command = std::iter::once("eomgen".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" ");
        let mut section = format!("Command: `{command}`\n\n```\n{header}```\n\n{table}");
        if section.ends_with('\n') {
            section.pop();
        }
        let text = markdown_with_section(path, &name, &section)?;
        staging.file(slot).write_all(text.as_bytes())?;
    }
    staging.commit()?;
    for path in args.plot.iter().chain(&args.markdown) {
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// The output plan of `--plot` and `--markdown` (their slots in that order), checked against
/// each other and the input file and its model before any work.
fn output_plan(
    args: &Args,
    scenario: &Scenario,
) -> Result<(OutputPlan, [Option<Slot>; 2]), CliError> {
    let mut plan = OutputPlan::new();
    plan.input("input file", &args.input);
    plan.scenario_inputs(scenario);
    let plot = match &args.plot {
        Some(p) => Some(plan.output("--plot", p, Format::PLOT)?),
        None => None,
    };
    let markdown = match &args.markdown {
        Some(p) => Some(plan.output("--markdown", p, Format::ANY)?),
        None => None,
    };
    Ok((plan, [plot, markdown]))
}

/// The text of `path` with the text between `<!-- eomgen compare: NAME begin -->` and
/// `... end -->` replaced by `section` (the marked section appended if absent; the file's text
/// is empty if it is missing).
pub fn markdown_with_section(path: &Path, name: &str, section: &str) -> Result<String, CliError> {
    let begin = format!("<!-- eomgen compare: {name} begin -->");
    let end = format!("<!-- eomgen compare: {name} end -->");
    let old = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => {
            return Err(CliError::Failed(format!(
                "{}: cannot read: {e}",
                path.display()
            )));
        }
    };
    let block = format!("{begin}\n{section}\n{end}");
    let new = match (old.find(&begin), old.find(&end)) {
        (Some(b), Some(e)) if e > b => format!("{}{block}{}", &old[..b], &old[e + end.len()..]),
        _ => {
            let sep = if old.is_empty() || old.ends_with("\n\n") {
                ""
            } else if old.ends_with('\n') {
                "\n"
            } else {
                "\n\n"
            };
            format!("{old}{sep}{block}\n")
        }
    };
    Ok(new)
}
