//! `report.md` of the grid study (`trajbench scale --study grids`),
//! rebuilt from its `runs.json`: for each problem, the objective every
//! grid × N × backend reached against its wall time, and which
//! combination reaches a given accuracy of the finest grid's best
//! objective fastest. Nothing is solved here.

use std::fmt::Write as _;
use std::path::Path;

use super::cases::grid_label;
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
    runs.iter()
        .copied()
        .filter(|r| gap(r, best).is_some_and(|g| g <= accuracy))
        .filter(|r| r.wall_time_s.is_some())
        .min_by(|a, b| a.wall_time_s.partial_cmp(&b.wall_time_s).unwrap())
}

fn combination(r: &ScaleRun) -> String {
    format!(
        "{} grid, N = {}, `{}` ({})",
        r.time_grid.map_or("?", grid_label),
        r.steps,
        r.solver,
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
        if !solvers.contains(&r.solver) {
            solvers.push(r.solver);
        }
    }
    for s in solvers {
        for grid in [TimeGrid::Uniform, TimeGrid::Variable] {
            let mut pts: Vec<(usize, (f64, f64))> = runs
                .iter()
                .filter(|r| r.solver == s && r.time_grid == Some(grid))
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
                    crate::report::solver_color(s),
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
            r.solver,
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
        "Generated by `trajbench scale --study grids` (commit {}, {}) on {}. Each problem is solved on both time grids at each N, the step-length bounds scaled by 30/N so that the same total times stay reachable, by every backend; every solve ran alone in its own process with a wall-time limit of {} s{}; {}. A backend that reached the limit at some N on a grid is not run at larger N on it (`skipped`). Rebuild this report from `runs.json` with `trajbench scale --rebuild <dir>`.\n",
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
    );
    let _ = writeln!(out, "The thesis makes every sampling period `h_k` a variable within `[h_min, h_max]` (its §4.5.1.1, eq. 42), as its trade-off between a short motion and steps short enough to keep the system controllable between control times; the uniform grid has one step length `h` for the whole motion (docs/formulation.md §2.1). Both grids describe the same motion for the same N, so the question is which reaches a given objective in less time.\n");
    let _ = writeln!(out, "*Accuracy* is the relative distance `|J − J*| / |J*|` of a converged run's objective `J` from `J*`, the best objective among the converged runs at the largest N (on either grid, by any backend).\n");
    for p in problems(study) {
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
        run_table(&mut out, &runs, best);
    }
    write("report.md", &out)
}
