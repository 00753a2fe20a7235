//! The JSON summary of a run, as a `serde_json::Value` (written by `eomgen simulate`, returned by
//! the Python package's `Run.summary`).

use eomgen_runtime::simulation::{RunFailure, RunReport, Simulation};
use eomgen_runtime::{Dynamics, Scenario};
use serde_json::{Value, json};

/// The output files a summary names (`null` where a file is not written).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct OutputNames {
    pub csv: Option<String>,
    pub plot: Option<String>,
    pub summary: Option<String>,
}

/// The JSON summary of a run (docs/scenario-format.md, "The JSON summary"): the scenario, the
/// backend, the report `r`, the output files, and the failure of a blown-up run.
pub fn summary<D: Dynamics>(
    scenario: &Scenario,
    sim: &Simulation<D>,
    r: &RunReport,
    backend: &str,
    outputs: &OutputNames,
    failure: Option<&RunFailure>,
) -> Value {
    let final_state: serde_json::Map<String, Value> = r
        .final_state
        .iter()
        .map(|(n, v)| (n.clone(), json!(v)))
        .collect();
    let tracking: Vec<Value> = r
        .tracking
        .iter()
        .map(|a| {
            json!({
                "axis": a.name, "rms_rad": a.rms, "rms_deg": a.rms.to_degrees(), "max_abs_rad": a.max_abs,
                "max_abs_deg": a.max_abs.to_degrees(), "time_of_max_s": a.time_of_max, "samples": a.samples(),
            })
        })
        .collect();
    let log: Vec<Value> = r
        .switch_log
        .iter()
        .map(|s| json!({"t": s.time, "column": format!("{}_{}", s.kind.column_prefix(), sim.switch_element_name(s)), "to": s.to,
            "element": sim.switch_element_name(s), "kind": s.kind.description(s.to), "state": s.state, "state_of": s.kind.state_name()}))
        .collect();
    json!({
        "scenario": scenario.source.display().to_string(),
        "description": scenario.description,
        "model": scenario.model_path.display().to_string(),
        "model_name": scenario.model.name,
        "model_sha256": scenario.model.sha256,
        "backend": backend,
        "method": scenario.integrator.method.name(),
        "switching": scenario.integrator.switching.to_string(),
        "accelerations": scenario.integrator.accelerations.to_string(),
        "direct_forward_dynamics": sim.system().direct_forward_dynamics(),
        "step_s": scenario.integrator.step,
        "control_period_s": scenario.control.period,
        "delay_periods": scenario.control.delay,
        "duration_s": scenario.duration,
        "completed": r.completed,
        "t_end_s": r.t_end,
        "wall_time_s": r.wall_time,
        "rhs_timing": {
            "evaluations_timed": r.rhs_timing.timed,
            "seconds_per_evaluation": r.rhs_timing.seconds_per_evaluation(),
            "mass_matrix_and_bias_share": r.rhs_timing.mass_matrix_and_bias_share(),
        },
        "rows": r.rows,
        "outputs": {
            "csv": outputs.csv,
            "plot": outputs.plot,
            "summary": outputs.summary,
        },
        "final_state": final_state,
        "tracking": tracking,
        "mode_switches": {
            "total": r.stats.mode_switches,
            "stuck": r.switches.stuck,
            "current_limit": r.switches.current_limit,
            "contact": r.switches.contact,
            "breakaway": r.switches.breakaway,
        },
        "switch_log": log,
        "switches_not_logged": r.switches_not_logged,
        "integrator": {
            "steps": r.stats.steps,
            "rhs_evaluations": r.stats.rhs_evaluations,
            "rejected_steps": r.stats.rejected_steps,
            "event_evaluations": r.stats.event_evaluations,
            "projections": r.stats.projections,
            "located_switches": r.stats.located_switches,
            "chattering_fallbacks": r.stats.chattering_fallbacks,
        },
        "step_warnings": sim.step_warnings().iter().map(|w| w.to_string()).collect::<Vec<_>>(),
        "step_rule_breaks_along_run": r.step_rule_breaks,
        "first_step_rule_break": r.first_step_rule_break.as_ref().map(|(t, w)| json!({"t": t, "warnings": w.iter().map(|w| w.to_string()).collect::<Vec<_>>()})),
        "failure": failure.map(|f| json!({"time_s": f.time, "cause": f.cause, "state": f.state.iter().map(|(n, v)| (n.clone(), json!(v))).collect::<serde_json::Map<_, _>>()})),
    })
}
