//! The figures a report shows per problem × backend, reduced from the
//! saved runs.

use serde::Serialize;
use trajbench_solvers::Status;

use crate::ocp::Problem;
use crate::solve::SolveReport;
use crate::suite::{BenchData, ProblemRuns, RunOutcome, SolverName};

/// Median, minimum and maximum of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    /// `None` for an empty sample.
    pub fn of(values: &[f64]) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let m = v.len() / 2;
        let median = if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        };
        Some(Self {
            median,
            min: v[0],
            max: v[v.len() - 1],
        })
    }
}

/// One backend on one problem over its runs.
#[derive(Debug, Clone, Serialize)]
pub struct BackendSummary<'a> {
    pub solver: SolverName,
    pub runs: usize,
    pub converged_runs: usize,
    /// The status of the runs if they agree, else the first run's.
    pub status: Option<Status>,
    /// Whether every run ended at bit-identical `w` (determinism).
    pub runs_identical: bool,
    /// The first run's record (the figures are deterministic, the wall time
    /// is not); `None` when it could not run.
    #[serde(skip)]
    pub first: Option<&'a SolveReport>,
    /// The first run's error, when it could not run.
    pub error: Option<String>,
    pub objective: Option<f64>,
    /// `(f − f_best)/max(|f_best|, 1)` against the best converged objective
    /// of the problem (also for a backend that did not converge: how far its
    /// stopping point is); `None` when no backend converged.
    pub relative_gap: Option<f64>,
    pub wall_time_s: Option<Spread>,
    /// Over the problem's instances, when the bench has nearby ones.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instances: Option<InstancesSummary>,
}

/// One backend over a problem's instances: the file as given and the
/// nearby ones of `bench --instances` (each instance's first run; its
/// wall time the median over its runs).
#[derive(Debug, Clone, Serialize)]
pub struct InstancesSummary {
    pub instances: usize,
    /// Instances that converged.
    pub converged: usize,
    pub iterations_outer: Option<Spread>,
    pub iterations_inner: Option<Spread>,
    /// Over the converged instances.
    pub objective: Option<Spread>,
    pub wall_time_s: Option<Spread>,
}

impl InstancesSummary {
    /// `None` for a bench of one instance.
    fn of(first: &[RunOutcome], nearby: &[Vec<RunOutcome>]) -> Option<Self> {
        if nearby.is_empty() {
            return None;
        }
        let all: Vec<&[RunOutcome]> = std::iter::once(first)
            .chain(nearby.iter().map(Vec::as_slice))
            .collect();
        let firsts: Vec<&SolveReport> = all
            .iter()
            .filter_map(|runs| runs.first().and_then(RunOutcome::report))
            .collect();
        let converged: Vec<&&SolveReport> = firsts
            .iter()
            .filter(|r| r.status == Status::Converged)
            .collect();
        let of = |f: &dyn Fn(&SolveReport) -> f64| {
            Spread::of(&firsts.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        let walls: Vec<f64> = all
            .iter()
            .filter_map(|runs| wall_times(runs).map(|s| s.median))
            .collect();
        Some(Self {
            instances: all.len(),
            converged: converged.len(),
            iterations_outer: of(&|r| r.iterations_outer as f64),
            iterations_inner: of(&|r| r.iterations_inner as f64),
            objective: Spread::of(&converged.iter().map(|r| r.objective).collect::<Vec<_>>()),
            wall_time_s: Spread::of(&walls),
        })
    }
}

impl BackendSummary<'_> {
    pub fn converged(&self) -> bool {
        self.runs > 0 && self.converged_runs == self.runs
    }
}

/// One problem.
#[derive(Debug, Clone, Serialize)]
pub struct ProblemSummary<'a> {
    pub key: &'a str,
    pub name: &'a str,
    #[serde(skip)]
    pub problem: &'a Problem,
    pub best_objective: Option<f64>,
    pub backends: Vec<BackendSummary<'a>>,
}

impl<'a> ProblemSummary<'a> {
    /// The run whose trajectory the report draws: the converged first run
    /// of lowest objective, else the first run of least violation.
    pub fn best_run(&self) -> Option<&'a SolveReport> {
        let converged = self
            .backends
            .iter()
            .filter(|b| b.converged())
            .filter_map(|b| b.first)
            .min_by(|a, b| a.objective.total_cmp(&b.objective));
        converged.or_else(|| {
            self.backends.iter().filter_map(|b| b.first).min_by(|a, b| {
                a.kkt
                    .primal_infeasibility
                    .total_cmp(&b.kkt.primal_infeasibility)
            })
        })
    }

    pub fn backend(&self, solver: SolverName) -> Option<&BackendSummary<'a>> {
        self.backends.iter().find(|b| b.solver == solver)
    }
}

/// The wall times of the runs that ran.
fn wall_times(runs: &[RunOutcome]) -> Option<Spread> {
    let w: Vec<f64> = runs
        .iter()
        .filter_map(RunOutcome::report)
        .map(|r| r.wall_time_s)
        .collect();
    Spread::of(&w)
}

fn summarize_backend<'a>(
    solver: SolverName,
    runs: &'a [RunOutcome],
    nearby: &[Vec<RunOutcome>],
) -> BackendSummary<'a> {
    let reports: Vec<&SolveReport> = runs.iter().filter_map(RunOutcome::report).collect();
    let first = runs.first().and_then(RunOutcome::report);
    let statuses: Vec<Status> = reports.iter().map(|r| r.status).collect();
    let status = statuses.first().copied();
    let runs_identical = reports.windows(2).all(|p| {
        p[0].w.len() == p[1].w.len()
            && p[0]
                .w
                .iter()
                .zip(&p[1].w)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }) && reports.len() == runs.len();
    BackendSummary {
        solver,
        runs: runs.len(),
        converged_runs: statuses.iter().filter(|&&s| s == Status::Converged).count(),
        status,
        runs_identical,
        first,
        error: runs.iter().find_map(|r| match r {
            RunOutcome::Failed { error } => Some(error.clone()),
            RunOutcome::Solved(_) => None,
        }),
        objective: first.map(|r| r.objective),
        relative_gap: None,
        wall_time_s: wall_times(runs),
        instances: InstancesSummary::of(runs, nearby),
    }
}

/// Summarizes one problem's runs.
pub fn summarize_problem(p: &ProblemRuns) -> ProblemSummary<'_> {
    let mut backends: Vec<BackendSummary> = p
        .runs
        .iter()
        .map(|(&solver, runs)| {
            let nearby = p.nearby.get(&solver).map_or(&[][..], Vec::as_slice);
            summarize_backend(solver, runs, nearby)
        })
        .collect();
    let best_objective = backends
        .iter()
        .filter(|b| b.converged())
        .filter_map(|b| b.objective)
        .min_by(f64::total_cmp);
    if let Some(best) = best_objective {
        for b in backends.iter_mut() {
            b.relative_gap = b.objective.map(|f| (f - best) / best.abs().max(1.0));
        }
    }
    ProblemSummary {
        key: &p.entry.key,
        name: &p.problem.name,
        problem: &p.problem,
        best_objective,
        backends,
    }
}

/// Summarizes a whole bench.
pub fn summarize(data: &BenchData) -> Vec<ProblemSummary<'_>> {
    data.problems.iter().map(summarize_problem).collect()
}

#[cfg(test)]
mod tests {
    use super::Spread;

    #[test]
    fn median_of_odd_and_even_samples() {
        let s = Spread::of(&[3.0, 1.0, 2.0]).unwrap();
        assert_eq!((s.median, s.min, s.max), (2.0, 1.0, 3.0));
        let s = Spread::of(&[4.0, 1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 4.0));
        assert!(Spread::of(&[]).is_none());
    }
}
