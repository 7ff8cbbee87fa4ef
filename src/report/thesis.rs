//! "The thesis beside trajbench": the thesis's Table 4.2 and its claims on
//! the seed scenarios (docs/formulation.md §6), each set beside what this bench
//! computed, with a sentence on the difference. Every trajbench figure is
//! read from the saved runs (or evaluated at a saved point); nothing is
//! solved here.

use std::fmt::Write;

use trajbench_solvers::{Nlp, Status};

use crate::metrics::summarize;
use crate::solve::SolveReport;
use crate::suite::SolverName;
use crate::transcription::{Family, SingleShooting};

use super::format::{pct, sci};
use super::summary::ProblemSummary;

/// One row of the thesis's Table 4.2 (parallel manipulator, straight line).
struct Table42Row {
    steps: usize,
    inner: usize,
    outer: usize,
    cpu_s: f64,
    total_time: f64,
    energy: f64,
    eq_precision: f64,
    ineq_precision: f64,
}

const TABLE_4_2: [Table42Row; 4] = [
    Table42Row {
        steps: 10,
        inner: 4,
        outer: 7,
        cpu_s: 12.62,
        total_time: 9.50,
        energy: 6874.37,
        eq_precision: 3e-3,
        ineq_precision: 3e-3,
    },
    Table42Row {
        steps: 20,
        inner: 4,
        outer: 7,
        cpu_s: 29.25,
        total_time: 8.01,
        energy: 5156.28,
        eq_precision: 1e-3,
        ineq_precision: 1e-3,
    },
    Table42Row {
        steps: 20,
        inner: 5,
        outer: 10,
        cpu_s: 35.54,
        total_time: 7.31,
        energy: 4910.39,
        eq_precision: 5e-4,
        ineq_precision: 4e-4,
    },
    Table42Row {
        steps: 30,
        inner: 5,
        outer: 10,
        cpu_s: 69.83,
        total_time: 6.07,
        energy: 4010.23,
        eq_precision: 2e-5,
        ineq_precision: 3e-5,
    },
];

/// The bundled problem that stands for the thesis's Table 4.2 at `N` steps.
fn table42_key(steps: usize) -> &'static str {
    match steps {
        10 => "pkm-line-n10",
        20 => "pkm-line-n20",
        _ => "pkm-line",
    }
}

fn find<'s, 'a>(summaries: &'s [ProblemSummary<'a>], key: &str) -> Option<&'s ProblemSummary<'a>> {
    summaries.iter().find(|p| p.key == key)
}

/// The ALD's first run on `key`, the thesis's own method.
fn ald<'a>(summaries: &[ProblemSummary<'a>], key: &str) -> Option<(&'a SolveReport, f64)> {
    let b = find(summaries, key)?.backend(SolverName::Ald)?;
    Some((b.first?, b.wall_time_s?.median))
}

fn status_note(r: &SolveReport) -> String {
    if r.status == Status::Converged {
        String::new()
    } else {
        format!(" (ALD status `{}`)", r.status)
    }
}

/// Writes the section; problems missing from the bench are said to be.
pub fn section(out: &mut String, summaries: &[ProblemSummary<'_>]) {
    let _ = writeln!(out, "## The thesis beside trajbench\n");
    let _ = writeln!(
        out,
        "The thesis's figures are as printed (docs/formulation.md §6); trajbench's are the ALD backend's \
         (the thesis's method) first run, wall times the median over the runs. The thesis's energy \
         unit and weights are not recoverable, so energies compare in trend only.\n"
    );
    let _ = writeln!(
        out,
        "The thesis plans on a variable time grid, every sampling period a variable. What that buys \
         against a uniform grid, in the objective reached per second of solving, is measured by \
         `trajbench scale --study grids` (the repository's `reports/grids/report.md`); time against \
         energy, by `trajbench pareto` (`reports/pareto/`).\n"
    );
    table_4_2(out, summaries);
    claims(out, summaries);
}

fn table_4_2(out: &mut String, summaries: &[ProblemSummary<'_>]) {
    let _ = writeln!(
        out,
        "### Table 4.2: the parallel manipulator's straight line against N\n"
    );
    let _ = writeln!(
        out,
        "| N | thesis inner / outer | thesis CPU (s) | thesis T (s) | thesis energy (J) | thesis eq / ineq precision | trajbench problem | outer / inner | wall (s) | T (s) | energy | eq / ineq violation |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut sentences = Vec::new();
    for row in &TABLE_4_2 {
        let key = table42_key(row.steps);
        let thesis = format!(
            "| {} | {} / {} | {:.2} | {:.2} | {:.2} | {} / {} ",
            row.steps,
            row.inner,
            row.outer,
            row.cpu_s,
            row.total_time,
            row.energy,
            sci(row.eq_precision),
            sci(row.ineq_precision)
        );
        match ald(summaries, key) {
            Some((r, wall)) => {
                let _ = writeln!(
                    out,
                    "{thesis}| `{key}` | {} / {} | {:.3} | {:.4} | {:.4} | {} / {} |",
                    r.iterations_outer,
                    r.iterations_inner,
                    wall,
                    r.total_time,
                    r.energy,
                    sci(r.max_eq_violation),
                    sci(r.max_ineq_violation)
                );
                sentences.push(format!(
                    "N = {} (thesis {} / {} iterations): trajbench's time is {:.3} s against {:.2} s ({}){}, \
                     reached in {:.3} s of wall time against {:.2} s of CPU, with a worst equality \
                     violation of {} against a precision of {}.",
                    row.steps, row.inner, row.outer, r.total_time, row.total_time,
                    pct(r.total_time / row.total_time - 1.0), status_note(r), wall, row.cpu_s,
                    sci(r.max_eq_violation), sci(row.eq_precision)
                ));
            }
            None => {
                let _ = writeln!(out, "{thesis}| `{key}` not in this bench | | | | | |");
            }
        }
    }
    let _ = writeln!(out);
    for s in sentences {
        let _ = writeln!(out, "- {s}");
    }
    let times: Vec<(usize, f64)> = [10, 20, 30]
        .iter()
        .filter_map(|&n| ald(summaries, table42_key(n)).map(|(r, _)| (n, r.total_time)))
        .collect();
    let all_converged = [10, 20, 30].iter().all(|&n| {
        ald(summaries, table42_key(n)).is_some_and(|(r, _)| r.status == Status::Converged)
    });
    if times.len() == 3 {
        let falls = times.windows(2).all(|w| w[1].1 < w[0].1);
        let tolerance = if all_converged {
            " The ALD converged at every N, so its T moves with N only through the discretization."
        } else {
            " The ALD did not converge at every N (see the table), so part of the change is the \
             solver's."
        };
        let _ = writeln!(
            out,
            "- Trend: in the thesis T falls from 9.50 s to 6.07 s as N grows from 10 to 30 (its finer \
             grids also ran more iterations); trajbench's T {} ({}).{tolerance}",
            if falls { "also falls" } else { "does not fall monotonically" },
            times
                .iter()
                .map(|(n, t)| format!("N = {n}: {t:.3} s"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(out);
}

/// The peak effort ratio of joint 1 at the problem's guess and at a run's point.
fn peak_joint1(problem: &crate::ocp::Problem, r: &SolveReport) -> Option<(f64, f64)> {
    let nlp = SingleShooting::new(problem).ok()?;
    let guess = summarize(&nlp, &nlp.initial_point()).ok()?;
    let sol = summarize(&nlp, &r.w).ok()?;
    Some((guess.peak_effort_ratio?[0], sol.peak_effort_ratio?[0]))
}

fn claims(out: &mut String, summaries: &[ProblemSummary<'_>]) {
    let _ = writeln!(out, "### The thesis's other claims\n");
    let _ = writeln!(out, "| claim | thesis | trajbench | on the difference |");
    let _ = writeln!(out, "|---|---|---|---|");
    let mut row = |claim: &str, thesis: &str, ours: Option<(String, String)>| {
        let (a, b) = ours.unwrap_or(("not in this bench".into(), String::new()));
        let _ = writeln!(out, "| {claim} | {thesis} | {a} | {b} |");
    };

    row(
        "serial arm, straight line: optimized time",
        "cycloidal guess 2 s → 1.175 s (ch. 6), 1.237 s (annex A)",
        ald(summaries, "serial3r-line").and_then(|(r, _)| {
            let p = summaries.iter().find(|p| p.key == "serial3r-line")?;
            let nlp = SingleShooting::new(p.problem).ok()?;
            let guess_t = summarize(&nlp, &nlp.initial_point()).ok()?.total_time;
            let gears = match &p.problem.robot {
                crate::robot::Robot::Serial(a) if a.gear_ratio.iter().any(|&n| n != 1.0) => format!(
                    "; its limits are motor torques behind gear ratios ({}) (§6), which the thesis's \
                     printed task needs to be feasible",
                    a.gear_ratio.iter().map(|n| format!("{n}")).collect::<Vec<_>>().join(", ")
                ),
                _ => String::new(),
            };
            Some((
                format!("guess {guess_t:.4} s → {:.4} s{}", r.total_time, status_note(r)),
                format!(
                    "trajbench's optimum is {} against chapter 6's{gears}.",
                    pct(r.total_time / 1.175 - 1.0)
                ),
            ))
        }),
    );
    row(
        "serial arm, straight line: computation",
        "9–13 minutes",
        ald(summaries, "serial3r-line").map(|(r, wall)| {
            (
                format!(
                    "{wall:.2} s wall, {} outer / {} inner iterations{}",
                    r.iterations_outer,
                    r.iterations_inner,
                    status_note(r)
                ),
                format!(
                    "about {:.0}× faster than 9 minutes, on hardware two decades newer.",
                    540.0 / wall.max(1e-9)
                ),
            )
        }),
    );
    row(
        "serial arm, heavier third link: the kinematic guess breaks the limits",
        "joint 1 needs 110 % of its limit",
        find(summaries, "serial3r-heavy").and_then(|p| {
            let r = p.backend(SolverName::Ald)?.first?;
            let (g, s) = peak_joint1(p.problem, r)?;
            Some((
                format!(
                    "guess {:.1} % → optimum {:.1} %{}",
                    100.0 * g,
                    100.0 * s,
                    status_note(r)
                ),
                // Within the limit up to the rows' tolerance (the effort
                // rows are scaled by the limit).
                if s <= 1.0 + p.problem.tolerances.primal && r.status == Status::Converged {
                    "the optimizer brings joint 1 back within its limit, as the thesis says.".to_string()
                } else if g > 1.0 {
                    "the guess breaks the limit, as the thesis says; this point does not bring it back."
                        .to_string()
                } else {
                    "here the guess stays within the limit, unlike the thesis's.".to_string()
                },
            ))
        }),
    );
    row(
        "parallel manipulator: time-energy against energy only",
        "34 % faster",
        ald(summaries, "pkm-line").zip(ald(summaries, "pkm-energy-only")).map(|((a, _), (b, _))| {
            let faster = 1.0 - a.total_time / b.total_time;
            let grid = find(summaries, "pkm-energy-only").map_or("", |p| match p.problem.grid.time_grid {
                crate::ocp::TimeGrid::Variable => {
                    "; its energy-only run keeps the sampling period constant, trajbench's lets h vary"
                }
                crate::ocp::TimeGrid::Uniform => "",
            });
            (
                format!(
                    "{:.4} s against {:.4} s: {:.1} % faster{}{}",
                    a.total_time,
                    b.total_time,
                    100.0 * faster,
                    status_note(a),
                    status_note(b)
                ),
                format!(
                    "{} the thesis's 34 %{grid}.",
                    if faster > 0.0 { "the same direction as" } else { "unlike" }
                ),
            )
        }),
    );
    row(
        "parallel manipulator: via points met",
        "to 7e-4 m",
        ald(summaries, "pkm-via").and_then(|(r, _)| {
            // No sentence without the via rows' figure.
            let via = r
                .violations
                .iter()
                .find(|v| v.family == Family::ViaPoint)?
                .physical;
            Some((
                format!("to {} m{}", sci(via), status_note(r)),
                "trajbench's via points are equality rows solved to the problem's tolerance."
                    .to_string(),
            ))
        }),
    );
    let _ = writeln!(out);
}
