//! `report.md` of the grid study (`trajbench scale --study grids`),
//! rebuilt from its `runs.json`: for each problem, the objective every
//! grid × N × backend reached against its wall time, and which
//! combination reaches a given accuracy of the finest grid's best
//! objective fastest. Nothing is solved here.

use std::fmt::Write as _;
use std::path::Path;

use super::cases::grid_label;
use super::report::exponent;
use super::{ScaleRun, Study};
use crate::ocp::TimeGrid;
use crate::report::plot::{render, Axis, Panel, Series, Style};

/// The accuracies the report answers for: relative distance of the
/// objective from the best objective of the finest grid.
pub const ACCURACIES: [f64; 2] = [1e-3, 1e-4];

/// Relative gaps below this are drawn at it (the best run's own gap is 0).
const GAP_FLOOR: f64 = 1e-7;

/// The problem a run is of: its case name without `-<grid>-N<steps>`.
fn problem_of(r: &ScaleRun) -> Option<String> {
    let (stem, _) = r.case.rsplit_once("-N")?;
    let grid = grid_label(r.time_grid?);
    stem.strip_suffix(&format!("-{grid}")).map(str::to_string)
}

/// The problems of the study, in the order run.
pub(super) fn problems(study: &Study) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for p in study.runs.iter().filter_map(problem_of) {
        if !out.contains(&p) {
            out.push(p);
        }
    }
    out
}

/// The figure of `problem` inside the study folder.
pub(super) fn figure_path(problem: &str) -> String {
    format!("figures/{problem}-grids.svg")
}

/// The reference of a problem's runs: the best objective among the
/// converged runs at the largest N where any converged, and that N.
fn reference(runs: &[&ScaleRun]) -> Option<(f64, usize)> {
    let converged = || runs.iter().filter(|r| r.converged());
    let finest = converged().map(|r| r.steps).max()?;
    let best = converged()
        .filter(|r| r.steps == finest)
        .filter_map(|r| r.objective)
        .fold(f64::INFINITY, f64::min);
    best.is_finite().then_some((best, finest))
}

/// A converged run's relative distance from the reference objective.
fn gap(r: &ScaleRun, best: f64) -> Option<f64> {
    r.objective
        .filter(|_| r.converged())
        .map(|j| (j - best).abs() / best.abs().max(1e-300))
}

/// The fastest converged run within `accuracy` of `best`, among `runs`.
fn fastest<'a>(runs: &[&'a ScaleRun], best: f64, accuracy: f64) -> Option<&'a ScaleRun> {
    quickest(
        runs.iter()
            .copied()
            .filter(|r| gap(r, best).is_some_and(|g| g <= accuracy)),
    )
}

/// The run of least wall time among `runs` (those with one).
fn quickest<'a>(runs: impl Iterator<Item = &'a ScaleRun>) -> Option<&'a ScaleRun> {
    runs.filter_map(|r| Some((r, r.wall_time_s?)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, _)| r)
}

fn combination(r: &ScaleRun) -> String {
    format!(
        "{} grid, N = {}, `{}` ({})",
        r.time_grid.map_or("?", grid_label),
        r.steps,
        r.method(),
        r.transcription.label()
    )
}

fn figure(problem: &str, runs: &[&ScaleRun], best: f64) -> Result<String, String> {
    let mut panel = Panel::new(
        format!("{problem}: objective reached against wall time"),
        "wall time (s)",
        "|J − J*| / |J*|",
    )
    .log_y();
    panel.x_axis = Axis::Log10;
    let mut solvers = Vec::new();
    for r in runs {
        if !solvers.contains(&r.method()) {
            solvers.push(r.method());
        }
    }
    for s in solvers {
        for grid in [TimeGrid::Uniform, TimeGrid::Variable] {
            let mut pts: Vec<(usize, (f64, f64))> = runs
                .iter()
                .filter(|r| r.method() == s && r.time_grid == Some(grid))
                .filter_map(|r| Some((r.steps, (r.wall_time_s?, gap(r, best)?.max(GAP_FLOOR)))))
                .collect();
            pts.sort_by_key(|p| p.0);
            if pts.is_empty() {
                continue;
            }
            let style = match grid {
                TimeGrid::Uniform => Style::Line,
                TimeGrid::Variable => Style::Dashed,
            };
            panel.series.push(
                Series::new(
                    format!("{s} {}", grid_label(grid)),
                    s.color(),
                    pts.into_iter().map(|p| p.1).collect(),
                )
                .styled(style),
            );
        }
    }
    render(&[panel], (1, 1), (760, 520))
}

/// The answers for one problem: the fastest combination at each accuracy,
/// overall and on each grid.
fn answers(out: &mut String, runs: &[&ScaleRun], best: f64) {
    let _ = writeln!(out, "| accuracy | fastest overall | wall time (s) | fastest on the uniform grid | fastest on the variable grid | variable / uniform |");
    let _ = writeln!(out, "|---|---|---:|---|---|---:|");
    for acc in ACCURACIES {
        let on = |g: TimeGrid| -> Vec<&ScaleRun> {
            runs.iter()
                .copied()
                .filter(|r| r.time_grid == Some(g))
                .collect()
        };
        let cell = |r: Option<&ScaleRun>| {
            r.map_or("none within it".to_string(), |r| {
                format!(
                    "{}: {} s",
                    combination(r),
                    secs(r.wall_time_s.unwrap_or(f64::NAN))
                )
            })
        };
        let (u, v) = (
            fastest(&on(TimeGrid::Uniform), best, acc),
            fastest(&on(TimeGrid::Variable), best, acc),
        );
        let ratio = match (u.and_then(|r| r.wall_time_s), v.and_then(|r| r.wall_time_s)) {
            (Some(a), Some(b)) if a > 0.0 => format!("{:.1}", b / a),
            _ => "—".into(),
        };
        let all = fastest(runs, best, acc);
        let _ = writeln!(
            out,
            "| {acc:.0e} | {} | {} | {} | {} | {ratio} |",
            all.map_or("none".into(), combination),
            all.and_then(|r| r.wall_time_s).map_or("—".into(), secs),
            cell(u),
            cell(v),
        );
    }
    let _ = writeln!(out);
}

fn secs(x: f64) -> String {
    crate::report::format::secs(x)
}

/// The wall time within which the question of [`variable_grid_answer`]
/// asks the variable grid's largest N to be solved.
pub const LARGEST_N_TIME_S: f64 = 10.0;

/// The iterations and wall time of one backend × transcription on one
/// grid, over its converged runs: the N it converged at and the fitted
/// exponents `p` of `iterations ∝ N^p` and `wall time ∝ N^p`.
struct Growth {
    converged_at: Vec<usize>,
    iterations: Option<f64>,
    wall_time: Option<f64>,
}

fn growth_of(runs: &[&ScaleRun]) -> Growth {
    let conv: Vec<&&ScaleRun> = runs.iter().filter(|r| r.converged()).collect();
    let fit = |y: &dyn Fn(&ScaleRun) -> Option<f64>| {
        let pts: Vec<(f64, f64)> = conv
            .iter()
            .filter_map(|r| y(r).map(|v| (r.steps as f64, v)))
            .collect();
        super::fit_exponent(&pts)
    };
    let mut converged_at: Vec<usize> = conv.iter().map(|r| r.steps).collect();
    converged_at.sort_unstable();
    Growth {
        iterations: fit(&|r| r.iterations_inner.map(|i| i as f64)),
        wall_time: fit(&|r| r.wall_time_s),
        converged_at,
    }
}

/// The runs of one grid × backend × transcription, in the order run.
fn series<'a>(
    runs: &[&'a ScaleRun],
    grid: TimeGrid,
    solver: super::run::Method,
    t: crate::ocp::TranscriptionKind,
) -> Vec<&'a ScaleRun> {
    runs.iter()
        .copied()
        .filter(|r| r.time_grid == Some(grid) && r.method() == solver && r.transcription == t)
        .collect()
}

/// The combinations of backend and transcription among `runs`, in the
/// order run.
fn combinations(runs: &[&ScaleRun]) -> Vec<(super::run::Method, crate::ocp::TranscriptionKind)> {
    let mut out = Vec::new();
    for r in runs {
        if !out.contains(&(r.method(), r.transcription)) {
            out.push((r.method(), r.transcription));
        }
    }
    out
}

/// How each backend's iterations and wall time grow with N on each grid:
/// the fitted exponents over its converged runs, IPOPT's among them, and
/// how its largest N ended.
fn growth_table(out: &mut String, runs: &[&ScaleRun]) {
    let n_max = runs.iter().map(|r| r.steps).max().unwrap_or(0);
    let _ = writeln!(out, "| grid | backend | transcription | converged at N | iterations ∝ N^p | wall time ∝ N^p | N = {n_max}: status, wall time (s), iterations |");
    let _ = writeln!(out, "|---|---|---|---|---:|---:|---|");
    for grid in [TimeGrid::Variable, TimeGrid::Uniform] {
        for (s, t) in combinations(runs) {
            let these = series(runs, grid, s, t);
            if these.is_empty() {
                continue;
            }
            let g = growth_of(&these);
            let last = these
                .iter()
                .find(|r| r.steps == n_max)
                .map_or("not run".into(), |r| {
                    format!(
                        "{}, {}, {}",
                        r.status,
                        r.wall_time_s.map_or("—".into(), secs),
                        r.iterations_inner.map_or("—".into(), |n| n.to_string())
                    )
                });
            let at: Vec<String> = g.converged_at.iter().map(|n| n.to_string()).collect();
            let _ = writeln!(
                out,
                "| {} | {s} | {} | {} | {} | {} | {last} |",
                grid_label(grid),
                t.label(),
                if at.is_empty() {
                    "none".into()
                } else {
                    at.join(", ")
                },
                exponent(g.iterations),
                exponent(g.wall_time),
            );
        }
    }
    let _ = writeln!(out);
}

/// The study's question of the variable grid at its largest N, over every
/// problem: which of trajbench's own backends (in which transcription)
/// converges there on every problem within [`LARGEST_N_TIME_S`], with
/// iterations that grow no faster than N (fitted exponent ≤ 1); and, for
/// each problem, the fastest converged run there and IPOPT's exponents.
fn variable_grid_answer(out: &mut String, study: &Study, problems: &[String]) {
    use crate::suite::SolverName;
    let of = |p: &str| -> Vec<&ScaleRun> {
        study
            .runs
            .iter()
            .filter(|r| problem_of(r).as_deref() == Some(p))
            .collect()
    };
    let variable = || {
        study
            .runs
            .iter()
            .filter(|r| r.time_grid == Some(TimeGrid::Variable))
    };
    let Some(n_max) = variable().map(|r| r.steps).max() else {
        return; // no run on the variable grid: no question to answer
    };
    let all: Vec<&ScaleRun> = variable().collect();
    let mut passing = Vec::new();
    for (s, t) in combinations(&all) {
        if s.solver == SolverName::Ipopt {
            continue;
        }
        let holds = problems.iter().all(|p| {
            let these = series(&of(p), TimeGrid::Variable, s, t);
            let in_time = these.iter().any(|r| {
                r.steps == n_max
                    && r.converged()
                    && r.wall_time_s.is_some_and(|w| w <= LARGEST_N_TIME_S)
            });
            in_time && growth_of(&these).iterations.is_some_and(|p| p <= 1.0)
        });
        if holds {
            passing.push(format!("`{s}` ({})", t.label()));
        }
    }
    let _ = writeln!(
        out,
        "**The variable grid at N = {n_max}.** Backends of trajbench that converge there on every problem within {LARGEST_N_TIME_S} s, with inner iterations growing no faster than N over their converged runs (fitted exponent ≤ 1): {}.\n",
        if passing.is_empty() { "none".to_string() } else { passing.join(", ") }
    );
    for p in problems {
        let runs = of(p);
        let fastest = quickest(runs.iter().copied().filter(|r| {
            r.time_grid == Some(TimeGrid::Variable) && r.steps == n_max && r.converged()
        }));
        let ipopt: Vec<String> = combinations(&runs)
            .into_iter()
            .filter(|(s, _)| *s == super::run::Method::plain(SolverName::Ipopt))
            .map(|(s, t)| {
                let g = growth_of(&series(&runs, TimeGrid::Variable, s, t));
                format!(
                    "{}: iterations ∝ N^{}, wall time ∝ N^{}",
                    t.label(),
                    exponent(g.iterations),
                    exponent(g.wall_time)
                )
            })
            .collect();
        let _ = writeln!(
            out,
            "- {p}: {}{}",
            match fastest {
                Some(r) => format!(
                    "fastest converged at N = {n_max} on the variable grid: `{}` ({}), {} s, {} inner iterations",
                    r.method(),
                    r.transcription.label(),
                    r.wall_time_s.map_or("—".into(), secs),
                    r.iterations_inner.map_or("—".into(), |n| n.to_string())
                ),
                None => format!("no run converged at N = {n_max} on the variable grid"),
            },
            if ipopt.is_empty() {
                String::new()
            } else {
                format!("; IPOPT on the variable grid, over its converged runs: {}", ipopt.join("; "))
            }
        );
    }
    let _ = writeln!(out);
}

fn run_table(out: &mut String, runs: &[&ScaleRun], best: f64) {
    let _ = writeln!(out, "| grid | N | backend | transcription | status | objective | relative gap | wall time (s) | inner iterations |");
    let _ = writeln!(out, "|---|---:|---|---|---|---:|---:|---:|---:|");
    let mut sorted: Vec<&ScaleRun> = runs.to_vec();
    sorted.sort_by_key(|r| (r.time_grid.map(grid_label), r.steps));
    for r in sorted {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.time_grid.map_or("?", grid_label),
            r.steps,
            r.method(),
            r.transcription.label(),
            r.status,
            r.objective.map_or("—".into(), |j| format!("{j:.8}")),
            gap(r, best).map_or("—".into(), |g| format!("{g:.2e}")),
            r.wall_time_s.map_or("—".into(), secs),
            r.iterations_inner.map_or("—".into(), |n| n.to_string()),
        );
    }
    let _ = writeln!(out);
}

/// Writes the grid study's `report.md` and figures into `dir`.
pub(super) fn write_report(dir: &Path, study: &Study) -> Result<(), String> {
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        crate::fsio::write_atomic_in(&path, text.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    if let Some(r) = study.runs.iter().find(|r| problem_of(r).is_none()) {
        return Err(format!(
            "{}: the run of case \"{}\" names no time grid: not a run of the grid study",
            dir.join(super::RUNS).display(),
            r.case
        ));
    }
    let mut out = String::new();
    let m = &study.machine;
    let _ = writeln!(out, "# Time grids: what the variable grid buys\n");
    let _ = writeln!(
        out,
        "Generated by `trajbench scale --study grids` (commit {}, {}) on {}. Each problem is solved on both time grids at each N, the step-length bounds scaled by 30/N so that the same total times stay reachable, by every backend in each transcription; every solve ran alone in its own process with a wall-time limit of {} s{}; {}. A backend that reached the limit at some N on a grid is not run at larger N on it (`skipped`).{} Rebuild this report from `runs.json` with `trajbench scale --rebuild <dir>`.\n",
        study.commit,
        study.date,
        m.describe(),
        study.max_time_s,
        study.short_runs.map_or(String::new(), |(secs, times)| format!(
            ", and a solve shorter than {secs} s was run {times} times and its run of median wall time kept"
        )),
        match study.passes {
            1 => "one pass over the study".to_string(),
            p => format!("{p} passes over the study, the fastest run of each solve kept"),
        },
        super::run::refinement_note(&study.runs),
    );
    let _ = writeln!(out, "The thesis makes every sampling period `h_k` a variable within `[h_min, h_max]` (its §4.5.1.1, eq. 42), as its trade-off between a short motion and steps short enough to keep the system controllable between control times; the uniform grid has one step length `h` for the whole motion (docs/formulation.md §2.1). Both grids describe the same motion for the same N, so the question is which reaches a given objective in less time.\n");
    let _ = writeln!(out, "*Accuracy* is the relative distance `|J − J*| / |J*|` of a converged run's objective `J` from `J*`, the best objective among the converged runs at the largest N (on either grid, by any backend).\n");
    let names = problems(study);
    variable_grid_answer(&mut out, study, &names);
    for p in names {
        let runs: Vec<&ScaleRun> = study
            .runs
            .iter()
            .filter(|r| problem_of(r).as_deref() == Some(p.as_str()))
            .collect();
        let _ = writeln!(out, "## {p}\n");
        let Some((best, finest)) = reference(&runs) else {
            let _ = writeln!(out, "No run converged: there is no reference objective.\n");
            run_table(&mut out, &runs, f64::NAN);
            continue;
        };
        let _ = writeln!(out, "J* = {best:.8} (N = {finest}).\n");
        answers(&mut out, &runs, best);
        let fig = figure_path(&p);
        write(&fig, &figure(&p, &runs, best)?)?;
        let _ = writeln!(out, "![{p}: accuracy against wall time]({fig})\n");
        let _ = writeln!(out, "Converged runs only; each line joins one backend's N on one grid (uniform solid, variable dashed); the run at `J*` is drawn at {GAP_FLOOR:.0e}.\n");
        let _ = writeln!(out, "How the iterations and the wall time grow with N: exponents `p` fitted by least squares to `ln y` against `ln N` over each combination's converged runs (— with fewer than two).\n");
        growth_table(&mut out, &runs);
        run_table(&mut out, &runs, best);
    }
    write("report.md", &out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ocp::TranscriptionKind;
    use crate::scaling::Sweep;
    use crate::suite::{Machine, SolverName};

    fn run(
        problem: &str,
        grid: TimeGrid,
        steps: usize,
        solver: SolverName,
        status: &str,
        wall: f64,
        iterations: usize,
    ) -> ScaleRun {
        ScaleRun {
            case: format!("{problem}-{}-N{steps}", grid_label(grid)),
            sweep: Sweep::Steps,
            robot: "serial".into(),
            dof: 3,
            steps,
            time_grid: Some(grid),
            transcription: TranscriptionKind::MultipleShooting,
            solver,
            refined: false,
            ladder: Vec::new(),
            n_vars: 10 * steps,
            status: status.into(),
            wall_time_s: Some(wall),
            iterations_outer: Some(1),
            iterations_inner: Some(iterations),
            qp_iterations: None,
            time_per_iteration_s: Some(wall / iterations as f64),
            peak_memory_mib: None,
            objective: Some(1.0),
            message: String::new(),
            repeats: 1,
            passes: 1,
            timings: Default::default(),
        }
    }

    fn study(runs: Vec<ScaleRun>) -> Study {
        Study {
            kind: super::super::StudyKind::Grids,
            machine: Machine {
                cpu: "test".into(),
                cores: 1,
                memory_gib: None,
                os: "test".into(),
            },
            date: String::new(),
            commit: String::new(),
            max_time_s: 30.0,
            short_runs: None,
            passes: 1,
            runs,
        }
    }

    /// The answer names the backends that converge at the largest N of
    /// every problem within the limit with iterations ∝ N^0.5 or constant,
    /// and not the one whose iterations grow as N² nor the one too slow on
    /// one problem (whose refined runs are a method of their own); the
    /// growth table gives the exponents fitted to the runs.
    #[test]
    fn the_variable_grid_answer_follows_the_runs() {
        use SolverName::{Ald, Ipopt, Sqp};
        let v = TimeGrid::Variable;
        let mut runs = Vec::new();
        for p in ["a", "b"] {
            for n in [10, 100] {
                let k = n as f64 / 10.0;
                runs.push(run(
                    p,
                    v,
                    n,
                    Ald,
                    "converged",
                    0.1 * k,
                    (10.0 * k.sqrt()) as usize,
                ));
                runs.push(run(
                    p,
                    v,
                    n,
                    Ipopt,
                    "converged",
                    0.1 * k,
                    (10.0 * k * k) as usize,
                ));
                // The SQP is too slow at N = 100 on problem b only; by
                // mesh refinement it is not.
                let wall = if p == "b" && n == 100 { 20.0 } else { 1.0 };
                runs.push(run(p, v, n, Sqp, "converged", wall, 5));
                let mut refined = run(p, v, n, Sqp, "converged", 0.5, 4);
                refined.refined = true;
                runs.push(refined);
            }
        }
        let s = study(runs);
        let mut out = String::new();
        variable_grid_answer(&mut out, &s, &["a".into(), "b".into()]);
        assert!(
            out.contains(
                "(fitted exponent ≤ 1): `ald` (multiple-shooting), `sqp (refined)` (multiple-shooting)."
            ),
            "{out}"
        );
        assert!(out.contains("iterations ∝ N^2.00"), "{out}");
        assert!(
            out.contains("`sqp (refined)` (multiple-shooting), 0.500 s, 4 inner"),
            "{out}"
        );
        let of_a: Vec<&ScaleRun> = s.runs.iter().filter(|r| r.case.starts_with("a-")).collect();
        let mut table = String::new();
        growth_table(&mut table, &of_a);
        assert!(
            table.contains("| variable | ald | multiple-shooting | 10, 100 | 0.49 | 1.00 | converged, 1.00, 31 |"),
            "{table}"
        );
    }
}
