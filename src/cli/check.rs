//! `trajbench check`.

use std::path::Path;
use std::process::ExitCode;

use serde::Serialize;
use trajbench::metrics::{summarize, PointSummary};
use trajbench::ocp::{Problem, TimeGrid};
use trajbench::problem::{self, Override, ProblemError};
use trajbench::robot::Robot;
use trajbench::transcription::transcribe;

use super::{EXIT_FAILURE, EXIT_INVALID_PROBLEM};

#[derive(Serialize)]
struct CheckReport<'a> {
    problem: &'a str,
    file: String,
    /// The `--set KEY=VALUE` the file was read with (absent when none).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    overrides: Vec<String>,
    robot: &'static str,
    dof: usize,
    steps: usize,
    time_grid: TimeGrid,
    quadrature: trajbench::ocp::Quadrature,
    transcription: trajbench::ocp::TranscriptionKind,
    n_variables: usize,
    n_equalities: usize,
    n_inequalities: usize,
    jacobian_nonzeros: usize,
    initial_guess: GuessReport,
}

#[derive(Serialize)]
struct GuessReport {
    profile: trajbench::ocp::GuessProfile,
    profile_duration: f64,
    #[serde(flatten)]
    summary: PointSummary,
}

/// Reports an invalid problem file on stderr.
pub(super) fn report_problem_error(e: &ProblemError, json: bool) -> ExitCode {
    if json {
        eprintln!("{}", serde_json::json!({ "error": e }));
    } else {
        eprintln!("{e}");
    }
    ExitCode::from(EXIT_INVALID_PROBLEM)
}

/// Loads a problem file with its `--set` overrides, or reports why it
/// cannot be used; also returns the text read, the overrides written in.
pub(super) fn load(
    path: &Path,
    overrides: &[Override],
    json: bool,
) -> Result<(Problem, String), ExitCode> {
    problem::load_with(path, overrides).map_err(|e| report_problem_error(&e, json))
}

fn failure(msg: String, json: bool) -> ExitCode {
    if json {
        eprintln!("{}", serde_json::json!({ "error": { "reason": msg } }));
    } else {
        eprintln!("error: {msg}");
    }
    ExitCode::from(EXIT_FAILURE)
}

pub(super) fn run(path: &Path, set: &super::Sets, json: bool) -> ExitCode {
    let problem = match load(path, &set.overrides, json) {
        Ok((p, _)) => p,
        Err(code) => return code,
    };
    let nlp = match transcribe(&problem) {
        Ok(nlp) => nlp,
        Err(e) => return failure(format!("{}: {e}", path.display()), json),
    };
    let w0 = nlp.initial_point();
    let summary = match summarize(nlp.as_ref(), &w0) {
        Ok(s) => s,
        Err(e) => {
            return failure(
                format!(
                    "{}: the initial guess cannot be evaluated: {e}",
                    path.display()
                ),
                json,
            )
        }
    };
    let d = nlp.dims();
    let s = nlp.jacobian_structure();
    let report = CheckReport {
        problem: &problem.name,
        file: path.display().to_string(),
        overrides: set.given(),
        robot: match problem.robot {
            Robot::Serial(_) => "serial",
            Robot::Parallel(_) => "parallel",
        },
        dof: problem.robot.dof(),
        steps: problem.grid.steps,
        time_grid: problem.grid.time_grid,
        quadrature: problem.grid.quadrature,
        transcription: problem.grid.transcription,
        n_variables: d.n_vars,
        n_equalities: d.n_eq,
        n_inequalities: d.n_ineq,
        jacobian_nonzeros: s.eq.nnz() + s.ineq.nnz(),
        initial_guess: GuessReport {
            profile: problem.guess.profile,
            profile_duration: problem.guess.duration,
            summary,
        },
    };
    if json {
        super::emit(&(serde_json::to_string_pretty(&report).expect("serializable") + "\n"))
    } else {
        super::emit(&table(&report))
    }
}

fn table(r: &CheckReport<'_>) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let g = &r.initial_guess;
    let s = &g.summary;
    let _ = writeln!(o, "problem     {} ({})", r.problem, r.file);
    if !r.overrides.is_empty() {
        let _ = writeln!(o, "set         {}", r.overrides.join(", "));
    }
    let _ = writeln!(
        o,
        "robot       {}, n = {}; N = {} steps, {} grid, {} quadrature",
        r.robot,
        r.dof,
        r.steps,
        serde_json::to_value(r.time_grid)
            .expect("enum")
            .as_str()
            .unwrap_or("?"),
        serde_json::to_value(r.quadrature)
            .expect("enum")
            .as_str()
            .unwrap_or("?")
    );
    let _ = writeln!(
        o,
        "NLP         {}: {} variables, {} equalities, {} inequalities, {} Jacobian nonzeros",
        r.transcription.label(),
        r.n_variables,
        r.n_equalities,
        r.n_inequalities,
        r.jacobian_nonzeros
    );
    let _ = writeln!(
        o,
        "initial guess: {} profile of {:.4} s",
        serde_json::to_value(g.profile)
            .expect("enum")
            .as_str()
            .unwrap_or("?"),
        g.profile_duration
    );
    let _ = writeln!(o, "  objective        {:.6e}", s.objective);
    let _ = writeln!(
        o,
        "  duration T       {:.4} s (of the motion)",
        s.total_time
    );
    let _ = writeln!(o, "  energy           {:.6e}", s.energy);
    let _ = writeln!(o, "  worst violation  {:.3e} (scaled)", s.max_violation);
    let _ = writeln!(
        o,
        "  {:<30} {:>11} {:>13} {:<8} {:>7}",
        "constraint family", "scaled", "physical", "unit", "sample"
    );
    for v in &s.violations {
        let sample = v.sample.map_or("-".to_string(), |k| k.to_string());
        let _ = writeln!(
            o,
            "  {:<30} {:>11.3e} {:>13.4e} {:<8} {:>7}",
            v.label, v.scaled, v.physical, v.unit, sample
        );
    }
    if let Some(p) = &s.peak_effort_ratio {
        let cells: Vec<String> = p.iter().map(|x| format!("{x:.3}")).collect();
        let _ = writeln!(o, "  peak |τ|/τ_max   {}", cells.join("  "));
    }
    o
}
