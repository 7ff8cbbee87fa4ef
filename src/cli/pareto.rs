//! `trajbench pareto`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use trajbench::pareto::{front_files, run_front, write_report, FrontSettings, Method};
use trajbench::suite::{outcome_status, SolverName};

use super::{Sets, EXIT_INVALID_PROBLEM};

#[derive(Debug, Args)]
pub struct ParetoArgs {
    /// The problem file (TOML) whose time weight the weighted sum sweeps
    /// down to 0; it must weigh time (`[cost] time_weight > 0`). Required
    /// unless `--rebuild` is given.
    #[arg(required_unless_present = "rebuild")]
    pub problem: Option<PathBuf>,
    /// Points per sweep (at least 2). The weighted sum takes the time
    /// weights ι·(P−1−k)/(P−1), k = 0 … P−1, ι the file's; the
    /// ε-constraint the bounds T_k evenly from the first end's T to the
    /// second's.
    #[arg(long, default_value_t = 25)]
    pub points: usize,
    /// Which sweeps: `weighted` (sum of the objectives), `epsilon`
    /// (energy only under T ≤ T_k; reaches the parts of a non-convex front
    /// a weighted sum cannot; its two ends are solved first as weighted
    /// sums), or `both`.
    #[arg(long, value_enum, default_value = "both")]
    pub method: Method,
    /// The backend that solves every point.
    #[arg(long, value_enum, default_value = "ald")]
    pub solver: SolverName,
    /// Wall-time limit of each solve, in seconds (none by default).
    #[arg(long)]
    pub max_time: Option<f64>,
    /// The front folder (front.json, front.csv, report.md, figures/,
    /// problems/, runs/ and cold/); default `pareto-<problem file stem>`.
    /// The front is built in a hidden folder beside it and moved into
    /// place when complete; an earlier front's folder is replaced only if
    /// every file in it is one that front wrote, any other non-empty
    /// folder is refused (exit 2).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Rebuild DIR's front.csv, report.md and figure from its saved
    /// records, solving nothing (every record is checked against its
    /// problem copy first).
    #[arg(long, value_name = "DIR", conflicts_with = "problem")]
    pub rebuild: Option<PathBuf>,
    #[command(flatten)]
    pub set: Sets,
}

pub(super) fn run(args: &ParetoArgs) -> ExitCode {
    if let Some(dir) = &args.rebuild {
        return super::wrote_report(dir, write_report(dir));
    }
    let Some(problem) = &args.problem else {
        eprintln!("error: a problem file is required");
        return ExitCode::from(2);
    };
    let max_time = match super::max_time(args.max_time) {
        Ok(t) => t,
        Err(code) => return code,
    };
    if !(2..=trajbench::pareto::MAX_POINTS).contains(&args.points) {
        eprintln!(
            "error: --points must be from 2 to {}, got {}: a front needs both of its ends",
            trajbench::pareto::MAX_POINTS,
            args.points
        );
        return ExitCode::from(2);
    }
    if let Err(e) = trajbench::pareto::base_problem(problem, &args.set.overrides) {
        eprintln!("{e}");
        return ExitCode::from(EXIT_INVALID_PROBLEM);
    }
    if let Err(code) = super::refuse_own_transcription(&[args.solver], "pareto") {
        return code;
    }
    if let Err(code) = super::require_backends(&[args.solver]) {
        return code;
    }
    let out = args.out.clone().unwrap_or_else(|| {
        let stem = problem
            .file_stem()
            .map_or("problem".into(), |s| s.to_string_lossy().into_owned());
        PathBuf::from(format!("pareto-{stem}"))
    });
    if let Err(code) = super::refuse_input_as_output(&out, &[problem]) {
        return code;
    }
    let swap = match super::begin_swap(&out, "Pareto front", front_files) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let settings = FrontSettings {
        points: args.points,
        method: args.method,
        solver: args.solver,
        max_time,
        overrides: args.set.overrides.clone(),
    };
    let done = run_front(problem, &settings, swap.dir(), |p, warm, cold| {
        let fig = |o: &trajbench::suite::RunOutcome| {
            o.report().map_or("—".to_string(), |r| {
                format!(
                    "T {:.5} s, energy {:.6}, {:.3} s",
                    r.total_time, r.energy, r.wall_time_s
                )
            })
        };
        eprintln!(
            "{:<12} {:<22} {:<40} cold: {:<22} {}",
            p.id(),
            outcome_status(warm),
            fig(warm),
            outcome_status(cold),
            cold.report()
                .map_or("—".into(), |r| format!("{:.3} s", r.wall_time_s))
        );
    });
    super::wrote_report(&out, done.and_then(|_| swap.finish()))
}
