//! Solving a front's sweep: the point problems written from the base file,
//! each solved warm from its neighbour and cold from the file's guess.

use std::path::Path;
use std::str::FromStr;
use std::time::Duration;

use trajbench_solvers::observer::Silent;
use trajbench_solvers::{SolveOptions, Status};

use super::{FrontManifest, Method, Point, Scalarization};
use crate::ocp::Problem;
use crate::problem::Override;
use crate::solve::SolveReport;
use crate::suite::{RunOutcome, SolverName};
use crate::transcription::{transcribe, Transcription};

/// The most points a sweep may have: beyond it a front is a mistake (each
/// point is two solves).
pub const MAX_POINTS: usize = 1000;

/// What to sweep, and how to solve.
#[derive(Debug, Clone)]
pub struct FrontSettings {
    /// Points per sweep (2 ..= [`MAX_POINTS`]).
    pub points: usize,
    pub method: Method,
    pub solver: SolverName,
    /// Wall-time limit of each solve.
    pub max_time: Option<Duration>,
    /// `--set KEY=VALUE` applied to the base file first.
    pub overrides: Vec<Override>,
}

/// The base file's problem and text (its overrides written in), refused
/// when it has no time weight to sweep.
pub fn base_problem(path: &Path, overrides: &[Override]) -> Result<(Problem, String), String> {
    let (problem, text) =
        crate::problem::load_with(path, overrides).map_err(|e| e.to_string().trim().to_string())?;
    if problem.cost.time_weight <= 0.0 {
        return Err(format!(
            "{}: [cost] time_weight is {}: a front of time against energy starts from a problem that weighs time (time_weight > 0)",
            path.display(),
            problem.cost.time_weight
        ));
    }
    Ok((problem, text))
}

/// The problem of `point`: the base text with its name, time weight and,
/// for the ε-constraint, its bound on `T` set (as `--set` would).
pub fn point_problem(
    base: &str,
    base_name: &str,
    point: &Point,
) -> Result<(Problem, String), String> {
    let name = format!("{base_name}-{}", point.id());
    let mut sets = vec![format!("name={name:?}")];
    match point.scalarization {
        Scalarization::Weighted { time_weight } => {
            sets.push(format!("cost.time_weight={time_weight:?}"));
        }
        Scalarization::Epsilon { total_time_max } => {
            sets.push("cost.time_weight=0.0".into());
            sets.push(format!("limits.total_time_max={total_time_max:?}"));
        }
    }
    let overrides = sets
        .iter()
        .map(|s| Override::from_str(s).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    crate::problem::parse_with(base, &name, &name, &overrides)
        .map_err(|e| e.to_string().trim().to_string())
}

/// Solves the transcribed problem `nlp` with `solver`, from `from`'s
/// point and multipliers when given (a record of a problem of the same
/// shape), else from the problem's guess.
pub fn solve_point(
    nlp: &dyn Transcription,
    solver: SolverName,
    from: Option<&SolveReport>,
    max_time: Option<Duration>,
) -> RunOutcome {
    let problem = nlp.problem();
    let d = trajbench_solvers::Nlp::dims(nlp);
    let (w0, warm) = match from {
        Some(r) if r.w.len() == d.n_vars => {
            let m = &r.multipliers;
            let same_rows = m.lambda.len() == d.n_eq && m.mu.len() == d.n_ineq;
            (r.w.clone(), same_rows.then_some(m))
        }
        _ => (nlp.initial_point(), None),
    };
    let options = SolveOptions {
        tolerances: problem.tolerances,
        max_time,
    };
    // A warm start continues the earlier solve (the ALD from its final
    // penalty: `Backend::continuing`).
    let backend = match from {
        Some(r) => solver.backend(problem).continuing(&r.history),
        None => solver.backend(problem),
    };
    match crate::solve::solve_from(nlp, &w0, warm, &backend, &options, &mut Silent) {
        Ok(r) => RunOutcome::Solved(Box::new(r)),
        Err(e) => RunOutcome::Failed {
            error: e.to_string(),
        },
    }
}

/// Writes a run's record.
fn save(path: &Path, outcome: &RunOutcome) -> Result<(), String> {
    let json = serde_json::to_string_pretty(outcome).map_err(|e| e.to_string())?;
    crate::fsio::write_atomic_in(path, json.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))
}

/// One point solved twice (warm and cold) into `dir`; its problem copy
/// written. Returns the warm run.
fn solve_and_save(
    dir: &Path,
    base: &str,
    base_name: &str,
    point: &Point,
    from: Option<&SolveReport>,
    settings: &FrontSettings,
    progress: &mut dyn FnMut(&Point, &RunOutcome, &RunOutcome),
) -> Result<RunOutcome, String> {
    let (problem, text) = point_problem(base, base_name, point)?;
    let id = point.id();
    let copy = super::problem_path(dir, &id);
    crate::fsio::write_atomic_in(&copy, text.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", copy.display()))?;
    // One transcription for both solves.
    let (warm, cold) = match transcribe(&problem) {
        Ok(nlp) => (
            solve_point(nlp.as_ref(), settings.solver, from, settings.max_time),
            solve_point(nlp.as_ref(), settings.solver, None, settings.max_time),
        ),
        Err(e) => {
            let failed = RunOutcome::Failed {
                error: e.to_string(),
            };
            (failed.clone(), failed)
        }
    };
    save(&super::run_path(dir, &id, false), &warm)?;
    save(&super::run_path(dir, &id, true), &cold)?;
    progress(point, &warm, &cold);
    Ok(warm)
}

/// A chain of points, each warm-started from the last one solved before
/// it (the first from `start`, or from the problem's guess).
struct Chain<'a> {
    last: Option<(String, SolveReport)>,
    dir: &'a Path,
    base: &'a str,
    base_name: &'a str,
    settings: &'a FrontSettings,
}

impl Chain<'_> {
    fn next(
        &mut self,
        index: usize,
        scalarization: Scalarization,
        sweep: &mut Vec<Point>,
        progress: &mut dyn FnMut(&Point, &RunOutcome, &RunOutcome),
    ) -> Result<Option<SolveReport>, String> {
        let point = Point {
            index,
            scalarization,
            warm_from: self.last.as_ref().map(|(id, _)| id.clone()),
        };
        let from = self.last.as_ref().map(|(_, r)| r);
        let outcome = solve_and_save(
            self.dir,
            self.base,
            self.base_name,
            &point,
            from,
            self.settings,
            progress,
        )?;
        let id = point.id();
        sweep.push(point);
        Ok(match outcome {
            RunOutcome::Solved(r) => {
                self.last = Some((id, (*r).clone()));
                Some(*r)
            }
            RunOutcome::Failed { .. } => None,
        })
    }
}

/// Sweeps the front of the problem file `base_path` into `dir` (the
/// saved files of the module docs), reporting each point to `progress`
/// with its warm and cold runs, and writes the report.
pub fn run_front(
    base_path: &Path,
    settings: &FrontSettings,
    dir: &Path,
    mut progress: impl FnMut(&Point, &RunOutcome, &RunOutcome),
) -> Result<FrontManifest, String> {
    if !(2..=MAX_POINTS).contains(&settings.points) {
        return Err(format!(
            "--points is {}: a front needs 2 to {MAX_POINTS} points",
            settings.points
        ));
    }
    let (problem, base) = base_problem(base_path, &settings.overrides)?;
    let copy = dir.join(super::BASE);
    crate::fsio::write_atomic_in(&copy, base.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", copy.display()))?;
    let p = settings.points;
    let iota = problem.cost.time_weight;
    // The weighted sweep, or only its two ends for the ε-constraint's bounds.
    let weights: Vec<f64> = match settings.method {
        Method::Epsilon => vec![iota, 0.0],
        _ => (0..p)
            .map(|k| iota * (p - 1 - k) as f64 / (p - 1) as f64)
            .collect(),
    };
    let mut sweep = Vec::new();
    let mut chain = Chain {
        last: None,
        dir,
        base: &base,
        base_name: &problem.name,
        settings,
    };
    let mut ends = Vec::new();
    for (k, &w) in weights.iter().enumerate() {
        let scal = Scalarization::Weighted { time_weight: w };
        let r = chain.next(k, scal, &mut sweep, &mut progress)?;
        if k == 0 || k + 1 == weights.len() {
            ends.push(r);
        }
    }
    if settings.method != Method::Weighted {
        let (lo, hi) = epsilon_bounds(&ends)?;
        // The ε sweep starts from the time-optimal end.
        let first = sweep[0].id();
        let start = ends[0].clone().map(|r| (first, r));
        chain.last = start;
        for k in 0..p {
            let t = lo + (hi - lo) * k as f64 / (p - 1) as f64;
            let scal = Scalarization::Epsilon { total_time_max: t };
            chain.next(k, scal, &mut sweep, &mut progress)?;
        }
    }
    let now = crate::suite::utc_now();
    let manifest = FrontManifest {
        problem: problem.name.clone(),
        solver: settings.solver,
        method: settings.method,
        points: p,
        max_time_s: settings.max_time.map(|d| d.as_secs_f64()),
        machine: crate::suite::Machine::current(),
        date: now,
        commit: crate::suite::current_commit(),
        library: settings.solver.library_version(),
        sweep,
    };
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| e.to_string())?;
    let path = dir.join(super::MANIFEST);
    crate::fsio::write_atomic_in(&path, json.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    super::write_report(dir)?;
    Ok(manifest)
}

/// The ε-constraint's range of `T`: the durations of the two ends, which
/// must both have converged and differ.
fn epsilon_bounds(ends: &[Option<SolveReport>]) -> Result<(f64, f64), String> {
    let converged = |r: &Option<SolveReport>| {
        r.as_ref()
            .filter(|r| r.status == Status::Converged)
            .map(|r| r.total_time)
    };
    match (ends.first().and_then(converged), ends.last().and_then(converged)) {
        (Some(lo), Some(hi)) if hi > lo => Ok((lo, hi)),
        (Some(lo), Some(hi)) => Err(format!(
            "the energy-only end lasts {hi} s, no longer than the time-weighted end ({lo} s): there is no front of time against energy to sweep"
        )),
        _ => Err(
            "an end of the front (the file's weights, or time weight 0) did not converge: the ε-constraint sweep has no range of T to cover"
                .into(),
        ),
    }
}
