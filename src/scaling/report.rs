//! `report.md` of a scaling study, rebuilt from its `runs.json`: the
//! scaling targets judged on the numbers, tables, fitted growth
//! exponents and log–log figures. Nothing is solved here.

use std::fmt::Write as _;
use std::path::Path;

use super::run::Method;
use super::{load_study, ScaleRun, Study, Sweep};
use crate::ocp::TranscriptionKind;
use crate::report::plot::{render, Axis, Panel, Series, Style};
use crate::suite::SolverName;
use trajbench_solvers::result::Phase;

/// The least-squares slope of `ln y` against `ln x` (the exponent `p` of
/// `y ∝ x^p`); `None` with fewer than two distinct positive `x`.
pub fn fit_exponent(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if pts.len() < 2 || sxx <= 1e-12 {
        return None;
    }
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    Some(sxy / sxx)
}

const TRANSCRIPTIONS: [TranscriptionKind; 2] = [
    TranscriptionKind::SingleShooting,
    TranscriptionKind::MultipleShooting,
];

fn short(t: TranscriptionKind) -> &'static str {
    match t {
        TranscriptionKind::SingleShooting => "SS",
        TranscriptionKind::MultipleShooting => "MS",
    }
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map_or("—".into(), f)
}

fn secs(x: f64) -> String {
    if x >= 10.0 {
        format!("{x:.1}")
    } else if x >= 0.01 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

pub(super) fn exponent(v: Option<f64>) -> String {
    opt(v, |p| format!("{p:.2}"))
}

/// The step-sweep runs of one base problem.
fn family_runs<'a>(study: &'a Study, family: &str) -> Vec<&'a ScaleRun> {
    study
        .runs
        .iter()
        .filter(|r| {
            r.sweep == Sweep::Steps && r.case.rsplit_once("-N").map(|(a, _)| a) == Some(family)
        })
        .collect()
}

pub(super) fn families(study: &Study) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in study.runs.iter().filter(|r| r.sweep == Sweep::Steps) {
        if let Some((f, _)) = r.case.rsplit_once("-N") {
            if !out.iter().any(|o| o == f) {
                out.push(f.to_string());
            }
        }
    }
    out
}

fn methods(study: &Study) -> Vec<Method> {
    let mut out: Vec<Method> = Vec::new();
    for r in &study.runs {
        if !out.contains(&r.method()) {
            out.push(r.method());
        }
    }
    out
}

/// The points `(x, y)` of one backend × transcription.
fn points(
    runs: &[&ScaleRun],
    t: TranscriptionKind,
    s: Method,
    x: impl Fn(&ScaleRun) -> f64,
    y: impl Fn(&ScaleRun) -> Option<f64>,
) -> Vec<(f64, f64)> {
    runs.iter()
        .filter(|r| r.transcription == t && r.method() == s)
        .filter_map(|r| y(r).map(|v| (x(r), v)))
        .collect()
}

fn figure(
    runs: &[&ScaleRun],
    study: &Study,
    x: impl Fn(&ScaleRun) -> f64 + Copy,
    x_desc: &str,
    x_axis: Axis,
) -> Result<String, String> {
    let mut panels = [
        Panel::new("wall time (converged runs)", x_desc, "s").log_y(),
        Panel::new("time per inner iteration (every run)", x_desc, "s").log_y(),
        Panel::new("peak memory", x_desc, "MiB").log_y(),
    ];
    for p in &mut panels {
        p.x_axis = x_axis;
    }
    for s in methods(study) {
        for t in TRANSCRIPTIONS {
            let label = format!("{s} {}", short(t));
            let color = s.color();
            let style = match t {
                TranscriptionKind::SingleShooting => Style::Dashed,
                TranscriptionKind::MultipleShooting => Style::Line,
            };
            let series = [
                points(runs, t, s, x, |r| r.wall_time_s.filter(|_| r.converged())),
                points(runs, t, s, x, |r| r.time_per_iteration_s),
                points(runs, t, s, x, |r| r.peak_memory_mib),
            ];
            for (p, pts) in panels.iter_mut().zip(series) {
                if !pts.is_empty() {
                    p.series
                        .push(Series::new(label.clone(), color, pts).styled(style));
                }
            }
        }
    }
    render(&panels, (1, 3), (520, 400)).map_err(|e| e.to_string())
}

fn run_table(out: &mut String, runs: &[&ScaleRun], x_name: &str, x: impl Fn(&ScaleRun) -> usize) {
    let _ = writeln!(
        out,
        "| {x_name} | transcription | backend | variables | status | iterations (outer / inner) | wall time (s) | time per iteration (s) | peak memory (MiB) |"
    );
    let _ = writeln!(out, "|---:|---|---|---:|---|---:|---:|---:|---:|");
    for r in runs {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            x(r),
            r.transcription.label(),
            r.method(),
            r.n_vars,
            r.status,
            match (r.iterations_outer, r.iterations_inner) {
                (Some(a), Some(b)) => format!("{a} / {b}"),
                _ => "—".into(),
            },
            opt(r.wall_time_s, secs),
            opt(r.time_per_iteration_s, secs),
            opt(r.peak_memory_mib, |m| format!("{m:.0}")),
        );
    }
}

/// Why a backend's time per iteration grows as it does: the fitted
/// exponent of each timed phase per inner iteration and its share at the
/// largest N (from the runs' phase timings; empty if none were recorded).
fn breakdown(runs: &[&ScaleRun], t: TranscriptionKind, s: Method) -> String {
    let mine: Vec<&&ScaleRun> = runs
        .iter()
        .filter(|r| {
            r.transcription == t && r.method() == s && r.iterations_inner.is_some_and(|i| i > 0)
        })
        .filter(|r| !r.timings.phases.is_empty())
        .collect();
    let Some(last) = mine.iter().max_by_key(|r| r.steps) else {
        return String::new();
    };
    let per_it = |r: &ScaleRun, secs: f64| secs / r.iterations_inner.unwrap_or(1) as f64;
    let rest = |r: &ScaleRun| {
        let timed: f64 = r
            .timings
            .phases
            .iter()
            .filter(|(p, _)| *p != Phase::Total)
            .map(|(_, v)| v)
            .sum();
        r.wall_time_s.map_or(0.0, |w| (w - timed).max(0.0))
    };
    let mut parts = Vec::new();
    for (phase, name) in [
        (Some(Phase::QpSolve), "the QP solves (Clarabel)"),
        (Some(Phase::Evaluation), "the model evaluations"),
        (Some(Phase::LinearAlgebra), "the linear algebra"),
        (None, "the rest (the backend's own untimed work)"),
    ] {
        let secs = |r: &ScaleRun| match phase {
            Some(p) => r.timings.get(p),
            None => rest(r),
        };
        if secs(last) <= 0.0 {
            continue;
        }
        let pts: Vec<(f64, f64)> = mine
            .iter()
            .map(|r| (r.steps as f64, per_it(r, secs(r))))
            .collect();
        let share = 100.0 * secs(last) / last.wall_time_s.unwrap_or(f64::NAN);
        parts.push(format!(
            "{name} N^{} ({share:.0} % of the time at N = {})",
            exponent(fit_exponent(&pts)),
            last.steps
        ));
    }
    // The QP solves: interior-point iterations per QP × time per one.
    let ip: Vec<(f64, f64, f64)> = mine
        .iter()
        .filter_map(|r| {
            let ip = r.qp_iterations? as f64;
            let qps = r.iterations_inner? as f64;
            let t = r.timings.get(Phase::QpSolve);
            (ip > 0.0 && t > 0.0).then_some((r.steps as f64, ip / qps, t / ip))
        })
        .collect();
    let mut out = if parts.is_empty() {
        String::new()
    } else {
        format!(" Per iteration, {}.", parts.join(", "))
    };
    if ip.len() >= 2 {
        let per_qp: Vec<(f64, f64)> = ip.iter().map(|p| (p.0, p.1)).collect();
        let per_ip: Vec<(f64, f64)> = ip.iter().map(|p| (p.0, p.2)).collect();
        let (first, last) = (ip[0], ip[ip.len() - 1]);
        let _ = write!(
            out,
            " Clarabel's interior-point iterations per QP grow as N^{} ({:.0} at N = {}, {:.0} at N = {}) and the time of one as N^{}.",
            exponent(fit_exponent(&per_qp)),
            first.1,
            first.0,
            last.1,
            last.0,
            exponent(fit_exponent(&per_ip)),
        );
    }
    out
}

/// Why no backend reached the largest N: the backend × transcription that
/// converged up to the largest N (the fastest there on a tie), with its
/// iteration counts along the sweep and how it ended beyond.
fn furthest(runs: &[&ScaleRun], study: &Study) -> String {
    let mut pick: Option<(usize, f64, Method, TranscriptionKind)> = None;
    for s in methods(study) {
        for t in TRANSCRIPTIONS {
            let last = runs
                .iter()
                .filter(|r| r.method() == s && r.transcription == t && r.converged())
                .max_by_key(|r| r.steps);
            if let Some(r) = last {
                let key = (r.steps, r.wall_time_s.unwrap_or(f64::INFINITY));
                if pick.is_none_or(|p| key.0 > p.0 || (key.0 == p.0 && key.1 < p.1)) {
                    pick = Some((key.0, key.1, s, t));
                }
            }
        }
    }
    let Some((n_last, _, s, t)) = pick else {
        return String::new();
    };
    let mine: Vec<&&ScaleRun> = runs
        .iter()
        .filter(|r| r.method() == s && r.transcription == t)
        .collect();
    let counts: Vec<String> = mine
        .iter()
        .filter(|r| r.converged())
        .filter_map(|r| {
            r.iterations_inner
                .map(|i| format!("{i} at N = {}", r.steps))
        })
        .collect();
    let beyond: Vec<String> = mine
        .iter()
        .filter(|r| r.steps > n_last)
        .map(|r| match r.iterations_inner {
            Some(i) => format!(
                "`{}` after {i} inner iterations at N = {}",
                r.status, r.steps
            ),
            None => format!("`{}` at N = {}", r.status, r.steps),
        })
        .collect();
    let then = if beyond.is_empty() {
        String::new()
    } else {
        format!(", then ended {}", beyond.join(" and "))
    };
    format!(
        " The furthest was {s} in {}: converged up to N = {n_last} (inner iterations: {}){then}.",
        t.label(),
        counts.join(", "),
    )
}

/// The scaling targets for one base problem, judged.
fn targets(out: &mut String, family: &str, runs: &[&ScaleRun], study: &Study) {
    let n_of = |r: &ScaleRun| r.steps as f64;
    let (n_min, n_max) = runs.iter().fold((usize::MAX, 0), |(a, b), r| {
        (a.min(r.steps), b.max(r.steps))
    });
    // 1. The multiple-shooting SQP's time per iteration.
    let sqp = points(
        runs,
        TranscriptionKind::MultipleShooting,
        Method::plain(SolverName::Sqp),
        n_of,
        |r| r.time_per_iteration_s,
    );
    let p = fit_exponent(&sqp);
    let _ = writeln!(
        out,
        "- **{family}, multiple-shooting SQP, time per iteration**: fitted exponent {} over N = {} (target ≤ 1.1): {}.{}",
        // Three digits where two would read as the target itself.
        match p {
            Some(v) if (v - 1.1).abs() < 0.005 => format!("{v:.3}"),
            _ => exponent(p),
        },
        sqp.iter().map(|(n, _)| format!("{n}")).collect::<Vec<_>>().join(", "),
        match p {
            Some(p) if p <= 1.1 => "met",
            Some(_) => "missed",
            None => "not measured (fewer than two runs)",
        },
        breakdown(runs, TranscriptionKind::MultipleShooting, Method::plain(SolverName::Sqp)),
    );
    // 2. The best backend's total time, N_min to N_max: among trajbench's
    // own backends; IPOPT is the reference they are read against, not a
    // candidate.
    let mut best: Option<(Method, TranscriptionKind, f64, Option<f64>)> = None;
    for s in methods(study)
        .into_iter()
        .filter(|s| s.solver != SolverName::Ipopt)
    {
        for t in TRANSCRIPTIONS {
            let conv: Vec<&&ScaleRun> = runs
                .iter()
                .filter(|r| r.method() == s && r.transcription == t && r.converged())
                .collect();
            let at = |n: usize| {
                conv.iter()
                    .find(|r| r.steps == n)
                    .and_then(|r| r.wall_time_s)
            };
            if let (Some(_), Some(t_max)) = (at(n_min), at(n_max)) {
                let pts: Vec<(f64, f64)> = conv
                    .iter()
                    .filter_map(|r| r.wall_time_s.map(|w| (r.steps as f64, w)))
                    .collect();
                if best.is_none_or(|b| t_max < b.2) {
                    best = Some((s, t, t_max, fit_exponent(&pts)));
                }
            }
        }
    }
    match best {
        Some((s, t, wall, p)) => {
            // Why: total time = iterations × time per iteration.
            let conv = |r: &ScaleRun| r.converged();
            let per_it = fit_exponent(&points(runs, t, s, n_of, |r| {
                r.time_per_iteration_s.filter(|_| conv(r))
            }));
            let its = fit_exponent(&points(runs, t, s, n_of, |r| {
                r.iterations_inner.filter(|_| conv(r)).map(|i| i as f64)
            }));
            let _ = writeln!(
                out,
                "- **{family}, best backend's total solve time** (the fastest of trajbench's own at N = {n_max} among those converged at N = {n_min} and {n_max}): {s} in {} ({} s at N = {n_max}), fitted exponent {} (target ≤ 1.2): {} — its time per iteration grows as N^{} and its number of inner iterations as N^{} on the converged runs.{}",
                t.label(),
                secs(wall),
                exponent(p),
                match p {
                    Some(p) if p <= 1.2 => "met",
                    Some(_) => "missed",
                    None => "not measured",
                },
                exponent(per_it),
                exponent(its),
                if t == TranscriptionKind::MultipleShooting && s == Method::plain(SolverName::Sqp) {
                    String::new() // said in the first target
                } else {
                    breakdown(runs, t, s)
                },
            );
        }
        None => {
            let at_max: Vec<String> = runs
                .iter()
                .filter(|r| r.steps == n_max)
                .map(|r| format!("{} {}: {}", r.method(), short(r.transcription), r.status))
                .collect();
            let _ = writeln!(
                out,
                "- **{family}, best backend's total solve time**: missed — no backend converged at both N = {n_min} and N = {n_max} (at N = {n_max}: {}).{}",
                at_max.join("; "),
                furthest(runs, study)
            );
        }
    }
}

/// Writes `report.md` and `figures/*.svg` of the study in `dir`.
pub fn write_report(dir: &Path) -> Result<(), String> {
    let study = load_study(dir)?;
    if study.kind == super::StudyKind::Grids {
        return super::grids::write_report(dir, &study);
    }
    let figures = dir.join("figures");
    std::fs::create_dir_all(&figures).map_err(|e| format!("{}: {e}", figures.display()))?;
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        crate::fsio::write_atomic(&path, text.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    let mut out = String::new();
    let m = &study.machine;
    let _ = writeln!(out, "# Scaling study\n");
    let _ = writeln!(
        out,
        "Generated by `trajbench scale` (commit {}, {}) on {}. {}.{} Every solve ran alone in its own process with a wall-time limit of {} s; peak memory is that process's own high-water mark of resident memory (Linux `VmHWM`, reported by the solve itself). A backend and transcription that reached the limit or whose process failed at some N is not run at larger N (`skipped`).{} Rebuild this report from `runs.json` with `trajbench scale --rebuild <dir>`.\n",
        study.commit,
        study.date,
        m.describe(),
        match study.short_runs {
            Some((secs, times)) => format!(
                "A solve that took less than {secs} s was run {times} times and its run of median wall time kept ({} of the {} runs); the others ran once",
                study.runs.iter().filter(|r| r.repeats > 1).count(),
                study.runs.len()
            ),
            None => "One run per case (no repeats)".to_string(),
        },
        match study.passes {
            1 => String::new(),
            p => format!(
                " The study made {p} passes: each later pass ran again, in the same order and with the same repeats, every solve that ended within the limit in the first, and the fastest pass of each solve is the one kept (a pass that ended otherwise is named in the run's message)."
            ),
        },
        study.max_time_s,
        super::run::refinement_note(&study.runs)
    );
    let _ = writeln!(out, "An *inner iteration* is one QP (SQP), one L-BFGS or Newton step (ALD), one argmin L-BFGS iteration (penalty). Fitted exponents are least-squares slopes on log–log axes.\n");
    let _ = writeln!(out, "## Targets\n");
    let fams = families(&study);
    for f in &fams {
        targets(&mut out, f, &family_runs(&study, f), &study);
    }
    for f in &fams {
        let runs = family_runs(&study, f);
        let _ = writeln!(out, "\n## {f}: N sweep\n");
        let fig = format!("figures/{f}-steps.svg");
        write(
            &fig,
            &figure(&runs, &study, |r| r.steps as f64, "N (steps)", Axis::Log10)?,
        )?;
        let _ = writeln!(
            out,
            "![{f}: wall time, time per iteration and peak memory against N]({fig})\n"
        );
        let _ = writeln!(out, "Fitted exponents in N:\n");
        let _ = writeln!(out, "| backend | transcription | wall time (converged) | time per iteration | peak memory |");
        let _ = writeln!(out, "|---|---|---:|---:|---:|");
        for s in methods(&study) {
            for t in TRANSCRIPTIONS {
                let n = |r: &ScaleRun| r.steps as f64;
                let _ = writeln!(
                    out,
                    "| {s} | {} | {} | {} | {} |",
                    t.label(),
                    exponent(fit_exponent(&points(&runs, t, s, n, |r| r
                        .wall_time_s
                        .filter(|_| r.converged())))),
                    exponent(fit_exponent(
                        &points(&runs, t, s, n, |r| r.time_per_iteration_s)
                    )),
                    exponent(fit_exponent(&points(&runs, t, s, n, |r| r.peak_memory_mib))),
                );
            }
        }
        let _ = writeln!(out);
        run_table(&mut out, &runs, "N", |r| r.steps);
    }
    let arms: Vec<&ScaleRun> = study
        .runs
        .iter()
        .filter(|r| r.sweep == Sweep::Dof)
        .collect();
    if !arms.is_empty() {
        let _ = writeln!(out, "\n## Planar arms: n sweep (N = {})\n", arms[0].steps);
        write(
            "figures/arms.svg",
            &figure(&arms, &study, |r| r.dof as f64, "n (links)", Axis::Linear)?,
        )?;
        let _ = writeln!(
            out,
            "![arms: wall time, time per iteration and peak memory against n](figures/arms.svg)\n"
        );
        let _ = writeln!(out, "The arms follow one rule for every n (src/scaling/cases.rs, `arm_text`): reach 2.25 m, link lengths ∝ 0.75^i, 10 kg per metre, joint-space target.\n");
        run_table(&mut out, &arms, "n", |r| r.dof);
    }
    write("report.md", &out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponents_of_power_laws_are_recovered() {
        let pts: Vec<(f64, f64)> = [10.0, 30.0, 100.0, 1000.0]
            .iter()
            .map(|&n: &f64| (n, 3.0 * n.powf(1.5)))
            .collect();
        assert!((fit_exponent(&pts).unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(fit_exponent(&pts[..1]), None);
        assert_eq!(fit_exponent(&[(10.0, 1.0), (10.0, 2.0)]), None);
    }
}
