//! The text of `report.md`.

use std::fmt::Write;

use crate::suite::{Manifest, SolverName};

use super::format::{pct, sci, secs};
use super::profile::Profile;
use super::summary::{BackendSummary, ProblemSummary, Spread};

/// The figure files a report references, relative to its folder.
pub fn convergence_figure(key: &str) -> String {
    format!("figures/{key}-convergence.svg")
}
pub fn trajectory_figure(key: &str) -> String {
    format!("figures/{key}-trajectory.svg")
}
pub const PROFILE_FIGURE: &str = "figures/profile.svg";

fn setting(out: &mut String, m: &Manifest) {
    let _ = writeln!(out, "## How these numbers were obtained\n");
    let _ = writeln!(out, "| | |\n|---|---|");
    let mem = m
        .machine
        .memory_gib
        .map_or(String::new(), |g| format!(", {g:.1} GiB"));
    let _ = writeln!(
        out,
        "| machine | {}, {} logical cores{mem}, {} |",
        m.machine.cpu, m.machine.cores, m.machine.os
    );
    let _ = writeln!(out, "| date | {} |", m.date);
    let _ = writeln!(
        out,
        "| commit | `{}` (trajbench {}) |",
        m.commit, m.trajbench_version
    );
    let _ = writeln!(
        out,
        "| runs | {} per problem × backend, one solve at a time |",
        m.repeat
    );
    if m.instances > 1 {
        let _ = writeln!(
            out,
            "| instances | {} per problem: the file as given and {} whose initial guess is scaled by 1 + k·{:e} (k = 1…{}) |",
            m.instances,
            m.instances - 1,
            crate::suite::START_PERTURBATION,
            m.instances - 1
        );
    }
    let _ = writeln!(
        out,
        "| wall-time limit | {} |",
        m.max_time_s
            .map_or("none".to_string(), |t| format!("{} s per run", secs(t)))
    );
    if !m.libraries.is_empty() {
        let _ = writeln!(out, "| libraries | {} |", m.libraries.join("; "));
    }
    let mut notes = String::new();
    if m.solvers.contains(&SolverName::Aldp) {
        notes.push_str("; aldp: `[solver.ald]` with `variant = \"projected\"`");
    }
    if m.solvers.contains(&SolverName::IpoptMs) {
        notes
            .push_str("; ipopt-ms: `[solver.ipopt]`, the problem transcribed by multiple shooting");
    }
    let _ = writeln!(
        out,
        "| backends | {} (each with the settings of the problem file's `[solver.*]` table{notes}) |\n",
        m.solvers
            .iter()
            .map(|s| s.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(
        out,
        "Statuses, objectives, violations and KKT residuals are those of the common KKT evaluator \
         (docs/formulation.md §2.5) at each backend's final point; `converged` means scaled primal \
         infeasibility and stationarity within the problem's tolerances. Figures other than wall \
         time are the first run's; the column *same* says whether every run ended at the \
         bit-identical point. Wall time is the median (min–max) over the runs.\n"
    );
}

fn status_cell(b: &BackendSummary<'_>) -> String {
    match (b.status, &b.error) {
        (_, Some(_)) if b.first.is_none() => "error".to_string(),
        (Some(s), _) if b.converged_runs == b.runs || b.converged_runs == 0 => format!("`{s}`"),
        (Some(s), _) => format!("`{s}` ({} of {} converged)", b.converged_runs, b.runs),
        (None, _) => "error".to_string(),
    }
}

fn wall_cell(b: &BackendSummary<'_>) -> String {
    spread_cell(b.wall_time_s, secs)
}

/// The least median wall time on the problem among the IPOPT `entries`
/// that ran and converged there: a reference the ratios are read against.
fn ipopt_median(p: &ProblemSummary<'_>, entries: &[SolverName]) -> Option<f64> {
    entries
        .iter()
        .filter_map(|&s| p.backend(s))
        .filter(|b| b.converged_runs > 0)
        .filter_map(|b| b.wall_time_s.map(|w| w.median))
        .min_by(f64::total_cmp)
}

/// The reference of the summary: the faster of `ipopt` and `ipopt-ms`,
/// IPOPT in its faster transcription.
const FASTER_IPOPT: [SolverName; 2] = [SolverName::Ipopt, SolverName::IpoptMs];

/// A backend's median wall time over the median of the faster of the
/// IPOPT `entries` on the same problem ([`ipopt_median`]).
fn ratio_to(p: &ProblemSummary<'_>, b: &BackendSummary<'_>, entries: &[SolverName]) -> Option<f64> {
    Some(b.wall_time_s?.median / ipopt_median(p, entries)?)
}

/// A backend's median wall time over IPOPT's in its faster transcription.
fn ipopt_ratio(p: &ProblemSummary<'_>, b: &BackendSummary<'_>) -> Option<f64> {
    ratio_to(p, b, &FASTER_IPOPT)
}

/// Whether the bench ran IPOPT in both transcriptions (`ipopt` and
/// `ipopt-ms`): then each of them gets its ratio to the faster too.
fn both_ipopts(solvers: &[SolverName]) -> bool {
    solvers.contains(&SolverName::Ipopt) && solvers.contains(&SolverName::IpoptMs)
}

/// A ratio to IPOPT's time, as `0.42×`.
fn ratio_cell(r: Option<f64>) -> String {
    r.map_or("—".into(), |r| {
        if r < 0.1 {
            format!("{r:.1e}×")
        } else if r < 10.0 {
            format!("{r:.2}×")
        } else {
            format!("{r:.0}×")
        }
    })
}

fn summary_table(out: &mut String, summaries: &[ProblemSummary<'_>], solvers: &[SolverName]) {
    let _ = writeln!(out, "## Summary\n");
    let with_ipopt = solvers.iter().any(|s| s.is_ipopt());
    let both = both_ipopts(solvers);
    if with_ipopt {
        let which = if both {
            " (the faster of `ipopt` and `ipopt-ms`, IPOPT in the file's transcription and in \
             multiple shooting: IPOPT in its faster transcription)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "Each cell: the status, the median wall time and, in brackets, that time over IPOPT's \
             median on the same problem in this bench{which} (— where IPOPT did not converge). The \
             last row is the geometric mean of each backend's ratios over the problems it converged \
             on.\n"
        );
    }
    let _ = write!(out, "| problem |");
    for s in solvers {
        let _ = write!(out, " {s} |");
    }
    let _ = write!(out, "\n|---|");
    for _ in solvers {
        let _ = write!(out, "---|");
    }
    let _ = writeln!(out);
    for p in summaries {
        let _ = write!(out, "| [{}](#{}) |", p.key, p.key);
        for &s in solvers {
            match p.backend(s) {
                Some(b) if with_ipopt && (both || !s.is_ipopt()) => {
                    let ratio = ratio_cell(ipopt_ratio(p, b));
                    let _ = write!(
                        out,
                        " {}, {} s ({ratio} ipopt) |",
                        status_cell(b),
                        wall_cell(b)
                    );
                }
                Some(b) => {
                    let _ = write!(out, " {}, {} s |", status_cell(b), wall_cell(b));
                }
                None => {
                    let _ = write!(out, " — |");
                }
            }
        }
        let _ = writeln!(out);
    }
    if with_ipopt {
        let _ = write!(out, "| geometric mean of the ratios to ipopt |");
        for &s in solvers {
            let logs: Vec<f64> = summaries
                .iter()
                .filter_map(|p| {
                    let b = p.backend(s)?;
                    (b.converged_runs > 0).then_some(())?;
                    ipopt_ratio(p, b).map(f64::ln)
                })
                .collect();
            let mean =
                (!logs.is_empty()).then(|| (logs.iter().sum::<f64>() / logs.len() as f64).exp());
            let _ = write!(out, " {} ({} problems) |", ratio_cell(mean), logs.len());
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

/// With IPOPT in both transcriptions, each backend's median wall time
/// over `ipopt`'s, IPOPT in the file's transcription, the backends'
/// own (the summary reads them against the faster of the two).
fn same_transcription_table(
    out: &mut String,
    summaries: &[ProblemSummary<'_>],
    solvers: &[SolverName],
) {
    if !both_ipopts(solvers) {
        return;
    }
    let others: Vec<SolverName> = solvers
        .iter()
        .copied()
        .filter(|&s| s != SolverName::Ipopt)
        .collect();
    let _ = writeln!(
        out,
        "Against IPOPT in the files' transcription (`ipopt`), the one every backend but `ipopt-ms` \
         solved in: each backend's median wall time over `ipopt`'s median on the same problem (— \
         where `ipopt` did not converge).\n"
    );
    let _ = write!(out, "| problem |");
    for s in &others {
        let _ = write!(out, " {s} / ipopt |");
    }
    let _ = write!(out, "\n|---|");
    for _ in &others {
        let _ = write!(out, "---|");
    }
    let _ = writeln!(out);
    for p in summaries {
        let _ = write!(out, "| {} |", p.key);
        for &s in &others {
            let r = p
                .backend(s)
                .and_then(|b| ratio_to(p, b, &[SolverName::Ipopt]));
            let _ = write!(out, " {} |", ratio_cell(r));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

/// `median (min–max)`, or the one value.
fn spread_cell(s: Option<Spread>, fmt: impl Fn(f64) -> String) -> String {
    s.map_or("—".into(), |s| {
        if s.min == s.max {
            fmt(s.median)
        } else {
            format!("{} ({}–{})", fmt(s.median), fmt(s.min), fmt(s.max))
        }
    })
}

fn instances_section(out: &mut String, summaries: &[ProblemSummary<'_>]) {
    let Some(n) = summaries
        .iter()
        .flat_map(|p| &p.backends)
        .find_map(|b| b.instances.as_ref().map(|i| i.instances))
    else {
        return;
    };
    let _ = writeln!(out, "## Nearby instances\n");
    let _ = writeln!(
        out,
        "Each problem was also solved from {} initial guesses that differ from its own by a \
         relative 1e-12 or a few times that: a change far below every tolerance. What changes \
         with it is rounding's chance. The figures are each instance's first run (its wall time \
         the median over its runs), as median (min–max) over the {n} instances; the objective \
         over the converged ones.\n",
        n - 1
    );
    let _ = writeln!(
        out,
        "| problem | backend | converged | outer it. | inner it. | wall (s) | objective |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|");
    let count = |v: f64| format!("{v:.0}");
    for p in summaries {
        for b in &p.backends {
            let Some(i) = &b.instances else { continue };
            let objective = i.objective.map_or("—".into(), |o| {
                if o.min == o.max {
                    format!("{:.8e}", o.min)
                } else {
                    format!("{:.8e} – {:.8e}", o.min, o.max)
                }
            });
            let _ = writeln!(
                out,
                "| [{}](#{}) | {} | {} of {} | {} | {} | {} | {objective} |",
                p.key,
                p.key,
                b.solver,
                i.converged,
                i.instances,
                spread_cell(i.iterations_outer, count),
                spread_cell(i.iterations_inner, count),
                spread_cell(i.wall_time_s, secs),
            );
        }
    }
    let _ = writeln!(out);
}

fn profile_section(out: &mut String, profile: &Profile, solvers: &[SolverName]) {
    let _ = writeln!(out, "## Performance profile\n");
    let _ = writeln!(
        out,
        "Dolan–Moré profile of the median wall time over the {} problems: ρ(τ) is the fraction of \
         problems a backend solves (status `converged`) within a factor τ of the fastest backend \
         on that problem; a failure counts as an infinite ratio.\n",
        profile.n_problems()
    );
    let _ = writeln!(out, "![performance profile]({PROFILE_FIGURE})\n");
    let taus = [1.0, 2.0, 4.0, 10.0, 100.0, f64::INFINITY];
    let _ = write!(out, "| backend |");
    for t in taus {
        if t.is_finite() {
            let _ = write!(out, " ρ({t}) |");
        } else {
            let _ = write!(out, " ρ(∞) |");
        }
    }
    let _ = writeln!(out, "\n|---|---|---|---|---|---|---|");
    for (i, s) in solvers.iter().enumerate() {
        let _ = write!(out, "| {s} |");
        for t in taus {
            let _ = write!(out, " {:.2} |", profile.fraction(i, t));
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(out);
}

fn problem_section(out: &mut String, p: &ProblemSummary<'_>) {
    let _ = writeln!(out, "### {}\n", p.key);
    if !p.problem.description.trim().is_empty() {
        let _ = writeln!(out, "{}\n", p.problem.description.trim());
    }
    // The transcription the runs solved (the file's, unless overridden),
    // and the backend entries that solve in their own.
    let transcription = p
        .backends
        .iter()
        .filter(|b| b.solver.transcription().is_none())
        .find_map(|b| b.first)
        .map_or(p.problem.grid.transcription, |r| r.transcription);
    let own: Vec<String> = p
        .backends
        .iter()
        .filter_map(|b| {
            let t = b.solver.transcription()?;
            (t != transcription).then(|| format!("{} in {}", b.solver, t.label()))
        })
        .collect();
    let own = if own.is_empty() {
        String::new()
    } else {
        format!(" ({})", own.join(", "))
    };
    let _ = writeln!(
        out,
        "Transcription: {}{own}; N = {} steps.\n",
        transcription.label(),
        p.problem.grid.steps
    );
    let with_ipopt = p.backends.iter().any(|b| b.solver.is_ipopt());
    let (ratio_head, ratio_rule) = if with_ipopt {
        (" vs ipopt |", "---|")
    } else {
        ("", "")
    };
    let _ = writeln!(
        out,
        "| backend | status | objective | gap | T (s) | energy | eq viol. | ineq viol. | bound viol. | stationarity | complementarity | outer / inner it. | f / ∇ evals | same | wall (s) |{ratio_head}"
    );
    let _ = writeln!(
        out,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|{ratio_rule}"
    );
    for b in &p.backends {
        let gap = b.relative_gap.map_or("—".into(), pct_or_sci);
        match b.first {
            Some(r) => {
                let ratio = if with_ipopt {
                    format!(" {} |", ratio_cell(ipopt_ratio(p, b)))
                } else {
                    String::new()
                };
                let _ = writeln!(
                    out,
                    "| {} | {} | {:.8e} | {gap} | {:.4} | {:.4} | {} | {} | {} | {} | {} | {} / {} | {} / {} | {} | {} |{ratio}",
                    b.solver,
                    status_cell(b),
                    r.objective,
                    r.total_time,
                    r.energy,
                    sci(r.max_eq_violation),
                    sci(r.max_ineq_violation),
                    sci(r.max_bound_violation),
                    sci(r.kkt_stationarity),
                    sci(r.kkt_complementarity),
                    r.iterations_outer,
                    r.iterations_inner,
                    r.function_evaluations,
                    r.gradient_evaluations,
                    if b.runs_identical { "yes" } else { "**no**" },
                    wall_cell(b),
                );
            }
            None => {
                let blank = if with_ipopt { " |" } else { "" };
                let _ = writeln!(
                    out,
                    "| {} | error | | | | | | | | | | | | | |{blank}",
                    b.solver
                );
            }
        }
    }
    let _ = writeln!(out);
    for b in &p.backends {
        match (b.first, &b.error) {
            (Some(r), _) => {
                let _ = writeln!(out, "- {}: {}", b.solver, r.message.replace('|', "/"));
            }
            (None, Some(e)) => {
                let _ = writeln!(out, "- {}: could not run: {e}", b.solver);
            }
            (None, None) => {}
        }
    }
    let _ = writeln!(out);
    let _ = writeln!(
        out,
        "![convergence of {}]({})\n\n![trajectories of {}]({})\n",
        p.key,
        convergence_figure(p.key),
        p.key,
        trajectory_figure(p.key)
    );
}

/// A gap as a percentage, or in scientific notation when it is tiny.
fn pct_or_sci(g: f64) -> String {
    if g.abs() < 1e-3 {
        sci(g)
    } else {
        pct(g)
    }
}

/// The whole report.
pub fn report(m: &Manifest, summaries: &[ProblemSummary<'_>], profile: &Profile) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# trajbench report\n");
    let _ = writeln!(
        out,
        "Generated by `trajbench report <this folder>` from the runs saved in it \
         (`manifest.json`, `problems/`, `runs/`); the same runs give the same bytes.\n"
    );
    setting(&mut out, m);
    summary_table(&mut out, summaries, &m.solvers);
    same_transcription_table(&mut out, summaries, &m.solvers);
    instances_section(&mut out, summaries);
    profile_section(&mut out, profile, &m.solvers);
    super::thesis::section(&mut out, summaries);
    let _ = writeln!(out, "## Problems\n");
    for p in summaries {
        problem_section(&mut out, p);
    }
    out
}
