//! Solving a problem with a backend, and the record of the solve: the
//! backend's result re-judged by the common KKT evaluator (docs/formulation.md
//! §2.5), the physical figures of the trajectory, and the trajectory itself.
//! This record is the JSON that `trajbench solve --json` prints and that
//! reports are rebuilt from.

use serde::{Deserialize, Serialize};
use trajbench_solvers::kkt::{self, KktResiduals, Residual};
use trajbench_solvers::{
    Backend, EvalCounts, IterationRecord, Multipliers, Observer, PhaseTimings, SolveOptions,
    Status, Tolerances,
};

use crate::metrics::{summarize, FamilyViolation};
use crate::ocp::Problem;
use crate::ocp::TranscriptionKind;
use crate::trajectory::Trajectory;
use crate::transcription::{transcribe, Transcription};

/// The worst violation of one family, as saved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SavedViolation {
    pub family: crate::transcription::Family,
    pub scaled: f64,
    pub physical: f64,
    pub unit: String,
    pub sample: Option<usize>,
}

impl From<&FamilyViolation> for SavedViolation {
    fn from(v: &FamilyViolation) -> Self {
        Self {
            family: v.family,
            scaled: v.scaled,
            physical: v.physical,
            unit: v.unit.to_string(),
            sample: v.sample,
        }
    }
}

/// Everything about one solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    pub problem: String,
    pub solver: String,
    /// The transcription solved (saved runs from before multiple shooting
    /// were single shooting).
    #[serde(default)]
    pub transcription: TranscriptionKind,
    /// The backend's settings, as run.
    pub settings: Backend,
    /// The library the backend ran on, with its version, where it is not
    /// trajbench's own code ("IPOPT 3.11.9, MUMPS"; absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub library: Option<String>,
    /// The status after the common KKT evaluation: `converged` exactly
    /// when the rule of [`KktResiduals::is_converged`] holds at the final
    /// point (all four residuals within [`SolveReport::tolerances`]), the
    /// backend's own status otherwise (`insufficient_progress` where the
    /// backend said `converged`).
    pub status: Status,
    /// The tolerances the point was judged by (absent in records written
    /// before they were saved, which were judged by primal infeasibility
    /// and stationarity alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerances: Option<Tolerances>,
    /// The residuals that were not within their tolerances (empty when
    /// converged, and in older records).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub unmet: Vec<Residual>,
    /// The backend's own status and message.
    pub backend_status: Status,
    pub message: String,
    pub objective: f64,
    pub total_time: f64,
    pub energy: f64,
    pub max_eq_violation: f64,
    pub max_ineq_violation: f64,
    pub max_bound_violation: f64,
    pub kkt_stationarity: f64,
    pub kkt_complementarity: f64,
    pub kkt: KktResiduals,
    /// Worst violation per constraint family (scaled and physical).
    pub violations: Vec<SavedViolation>,
    pub iterations_outer: usize,
    pub iterations_inner: usize,
    /// The QP solver's interior-point iterations (SQP; 0 otherwise).
    #[serde(default)]
    pub iterations_qp: usize,
    pub function_evaluations: usize,
    pub gradient_evaluations: usize,
    pub evaluations: EvalCounts,
    pub wall_time_s: f64,
    pub timings: PhaseTimings,
    pub history: Vec<IterationRecord>,
    /// The decision vector and multipliers (to re-evaluate or warm-start).
    pub w: Vec<f64>,
    pub multipliers: Multipliers,
    pub trajectory: Trajectory,
    /// The peak resident memory of the solving process so far (MiB; Linux
    /// only, absent elsewhere and in older saved runs). For `trajbench
    /// solve` it is the solve's peak.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub peak_memory_mib: Option<f64>,
    /// The `--set KEY=VALUE` that `trajbench solve` read the problem file
    /// with (absent when none; a bench folder's problem copies have them
    /// written in instead).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub overrides: Vec<String>,
}

/// Why a solve could not run at all.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    #[error(transparent)]
    Transcription(#[from] crate::transcription::TranscriptionError),
    #[error("invalid solver settings: {0}")]
    Settings(String),
    /// A refinement that cannot be made (`solve --refine-from`).
    #[error("cannot refine: {0}")]
    Refinement(String),
    #[error("the final point cannot be evaluated: {0}")]
    Evaluation(#[from] trajbench_solvers::EvalError),
}

/// Solves `problem` with `backend` from the problem's initial guess, in
/// the transcription its grid names.
pub fn solve(
    problem: &Problem,
    backend: &Backend,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveReport, SolveError> {
    let nlp = transcribe(problem)?;
    let w0 = nlp.initial_point();
    solve_from(nlp.as_ref(), &w0, None, backend, options, observer)
}

/// Solves the transcribed problem `nlp` with `backend` from `w0` and, when
/// given, the multipliers `warm` (a warm start: e.g. another solve's point
/// and multipliers through [`crate::transcription::convert`] and
/// [`crate::transcription::convert_multipliers`]).
pub fn solve_from(
    nlp: &dyn Transcription,
    w0: &[f64],
    warm: Option<&Multipliers>,
    backend: &Backend,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveReport, SolveError> {
    let backend = &backend.resolved(nlp);
    let t0 = std::time::Instant::now();
    let result = backend
        .solve_warm(nlp, w0, warm, options, observer)
        .map_err(SolveError::Settings)?;
    let wall_time_s = t0.elapsed().as_secs_f64();
    report(nlp, backend, result, wall_time_s, options)
}

/// The record of a finished solve, judged by the common evaluator.
pub fn report(
    nlp: &dyn Transcription,
    backend: &Backend,
    result: trajbench_solvers::SolveResult,
    wall_time_s: f64,
    options: &SolveOptions,
) -> Result<SolveReport, SolveError> {
    let problem = nlp.problem();
    let kkt = kkt::evaluate(nlp, &result.w, &result.multipliers)?;
    let summary = summarize(nlp, &result.w)?;
    let unmet = kkt.unmet(&options.tolerances);
    let converged = unmet.is_empty();
    let status = match (converged, result.status) {
        (true, _) => Status::Converged,
        (false, Status::Converged) => Status::InsufficientProgress,
        (false, s) => s,
    };
    let mut message = result.message.clone();
    if !converged {
        let names: Vec<&str> = unmet.iter().map(|r| r.as_str()).collect();
        message.push_str(&format!("; not within tolerance: {}", names.join(", ")));
        if let Some(worst) = summary
            .violations
            .iter()
            .filter(|v| v.scaled > options.tolerances.primal)
            .max_by(|a, b| a.scaled.total_cmp(&b.scaled))
        {
            message.push_str(&format!(
                "; worst violation: {} by {:.3e} (scaled), {:.4e} {} at sample {}",
                worst.label,
                worst.scaled,
                worst.physical,
                worst.unit,
                worst.sample.map_or("-".into(), |k| k.to_string())
            ));
        }
    }
    Ok(SolveReport {
        problem: problem.name.clone(),
        solver: backend.name().to_string(),
        transcription: nlp.kind(),
        settings: backend.clone(),
        library: backend.library_version(),
        status,
        tolerances: Some(options.tolerances),
        unmet,
        backend_status: result.status,
        message,
        objective: kkt.objective,
        total_time: summary.total_time,
        energy: summary.energy,
        max_eq_violation: kkt.max_eq_violation,
        max_ineq_violation: kkt.max_ineq_violation,
        max_bound_violation: kkt.max_bound_violation,
        kkt_stationarity: kkt.stationarity,
        kkt_complementarity: kkt.complementarity,
        violations: summary
            .violations
            .iter()
            .map(SavedViolation::from)
            .collect(),
        kkt,
        iterations_outer: result.iterations.outer,
        iterations_inner: result.iterations.inner,
        iterations_qp: result.iterations.qp,
        function_evaluations: result.evaluations.function_evaluations(),
        gradient_evaluations: result.evaluations.gradient_evaluations(),
        evaluations: result.evaluations,
        wall_time_s,
        timings: result.timings,
        history: result.history,
        trajectory: Trajectory::of(nlp, &result.w)?,
        w: result.w,
        multipliers: result.multipliers,
        peak_memory_mib: crate::memory::peak_resident_mib(),
        overrides: Vec::new(),
    })
}

/// Solves a variable-grid `problem` by grid continuation: the same problem
/// on a uniform grid first (whose optimum is unique or nearly so, and found
/// in far fewer iterations), then the variable grid from its point and
/// multipliers ([`crate::transcription::uniform_to_variable_multipliers`]),
/// the ALD at the penalty the first solve ended with. The record is the
/// second solve's, its wall time both solves', and its message says what
/// the first took. A uniform-grid problem is solved as
/// it is; a first solve that does not converge leaves the second to start
/// from the problem's own guess.
pub fn solve_by_grid_continuation(
    problem: &Problem,
    backend: &Backend,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveReport, SolveError> {
    use crate::ocp::TimeGrid;
    if problem.grid.time_grid == TimeGrid::Uniform {
        return solve(problem, backend, options, observer);
    }
    let t0 = std::time::Instant::now();
    let mut uniform = problem.clone();
    uniform.grid.time_grid = TimeGrid::Uniform;
    let from = transcribe(&uniform)?;
    let first = solve_from(
        from.as_ref(),
        &from.initial_point(),
        None,
        backend,
        options,
        &mut trajbench_solvers::observer::Silent,
    )?;
    let nlp = transcribe(problem)?;
    let (w0, warm) = if first.status == Status::Converged {
        let start = crate::warm::start_from(&first, nlp.as_ref()).map_err(SolveError::Settings)?;
        let m = crate::transcription::uniform_to_variable_multipliers(
            from.as_ref(),
            &first.w,
            &first.multipliers,
            nlp.as_ref(),
        )?;
        (start.w, Some(m))
    } else {
        (nlp.initial_point(), None)
    };
    let mut r = second_solve(
        nlp.as_ref(),
        &w0,
        warm,
        &first,
        1.0,
        t0,
        backend,
        options,
        observer,
    )?;
    r.wall_time_s = t0.elapsed().as_secs_f64();
    r.message = format!(
        "{}; grid continuation: the uniform grid first ({}, {} outer / {} inner iterations, {:.3} s)",
        r.message, first.status, first.iterations_outer, first.iterations_inner, first.wall_time_s
    );
    Ok(r)
}

/// Solves `problem` by mesh refinement along `ladder`, increasing step
/// counts below the problem's: the same problem on `ladder[0]` steps
/// first (its step-length bounds scaled to match,
/// [`crate::transcription::refine::coarse_problem`]), then each next grid
/// and at last `problem` from the solution before, its motion and
/// multipliers carried over ([`crate::transcription::refine`]), the ALD at
/// the penalty that solve ended with times the ratio of the step counts.
/// The record is the last solve's, but its iteration counts (outer, inner,
/// QP) and wall time are every solve's, and its message says what each
/// coarser solve took; a solve that does not converge leaves the next to
/// start from its problem's own guess.
pub fn solve_by_refinement(
    problem: &Problem,
    ladder: &[usize],
    backend: &Backend,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveReport, SolveError> {
    use crate::transcription::refine;
    if ladder.is_empty() || ladder.windows(2).any(|w| w[0] >= w[1]) {
        let given: Vec<String> = ladder.iter().map(|n| n.to_string()).collect();
        return Err(SolveError::Refinement(format!(
            "--refine-from {}: give one or more step counts in increasing order",
            given.join(",")
        )));
    }
    let grids = ladder
        .iter()
        .map(|&steps| refine::coarse_problem(problem, steps))
        .collect::<Result<Vec<_>, _>>()
        .map_err(SolveError::Refinement)?;
    let t0 = std::time::Instant::now();
    let mut silent = trajbench_solvers::observer::Silent;
    // The transcription of the grid solved last.
    let mut from = transcribe(&grids[0])?;
    let mut last = solve_from(
        from.as_ref(),
        &from.initial_point(),
        None,
        backend,
        options,
        &mut silent,
    )?;
    let mut notes = Vec::new();
    let mut counts = (0, 0, 0);
    for (i, next) in grids.iter().skip(1).chain([problem]).enumerate() {
        counts.0 += last.iterations_outer;
        counts.1 += last.iterations_inner;
        counts.2 += last.iterations_qp;
        let done = &grids[i];
        notes.push(format!(
            "{} steps ({}, {} outer / {} inner iterations, {:.3} s)",
            done.grid.steps,
            last.status,
            last.iterations_outer,
            last.iterations_inner,
            last.wall_time_s
        ));
        let nlp = transcribe(next)?;
        let (w0, warm) = if last.status == Status::Converged {
            let (w0, m) = refine::refined_start(
                from.as_ref(),
                &last.w,
                &last.multipliers,
                &last.trajectory,
                nlp.as_ref(),
            )?;
            (w0, Some(m))
        } else {
            (nlp.initial_point(), None)
        };
        let watch: &mut dyn Observer = if std::ptr::eq(next, problem) {
            &mut *observer
        } else {
            &mut silent
        };
        // A defect of the finer grid is a fraction `N_done/N_next` of the
        // coarser one's over the same motion: the penalty grows by the
        // inverse, so that the same error costs the same.
        let factor = next.grid.steps as f64 / done.grid.steps as f64;
        last = second_solve(
            nlp.as_ref(),
            &w0,
            warm,
            &last,
            factor,
            t0,
            backend,
            options,
            watch,
        )?;
        from = nlp;
    }
    last.wall_time_s = t0.elapsed().as_secs_f64();
    last.iterations_outer += counts.0;
    last.iterations_inner += counts.1;
    last.iterations_qp += counts.2;
    last.message = format!(
        "{}; mesh refinement: {} (the iteration counts are every grid's)",
        last.message,
        notes.join(", then ")
    );
    Ok(last)
}

/// The next solve of a continuation from `first` (the continuation begun
/// at `t0`): from `w0` and, when the first converged, its multipliers
/// carried over (`warm`), within what is left of the time limit, the ALD
/// at `first`'s last penalty times `penalty_factor`.
#[allow(clippy::too_many_arguments)]
fn second_solve(
    nlp: &dyn Transcription,
    w0: &[f64],
    warm: Option<Multipliers>,
    first: &SolveReport,
    penalty_factor: f64,
    t0: std::time::Instant,
    backend: &Backend,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveReport, SolveError> {
    let left = options.max_time.map(|t| t.saturating_sub(t0.elapsed()));
    let options = SolveOptions {
        max_time: left,
        ..*options
    };
    // From the first solve's multipliers the second continues at the
    // penalty they were accurate at (`Backend::continuing`), not at the
    // schedule's first: from ρ₀ = 30 its first subproblems pulled the
    // first optimum away and the schedule climbed back (grid continuation
    // on serial3r-line: 891 inner iterations against 238;
    // docs/speed-history.md).
    let second = match warm {
        Some(_) => backend.continuing_scaled(&first.history, penalty_factor),
        None => backend.clone(),
    };
    solve_from(nlp, w0, warm.as_ref(), &second, &options, observer)
}
