//! `trajbench scale`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use trajbench::fsio::FolderSwap;
use trajbench::ocp::TranscriptionKind;
use trajbench::scaling::{run_study, study_files, write_report, StudySettings};
use trajbench::suite::SolverName;

use super::EXIT_FAILURE;

#[derive(Debug, Args)]
pub struct ScaleArgs {
    /// Base problems of the N sweep (their step bounds scale with N).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "problems/pkm-line-uniform.toml,problems/serial3r-line-uniform.toml"
    )]
    pub bases: Vec<PathBuf>,
    /// The N of the sweep.
    #[arg(long, value_delimiter = ',', default_value = "10,30,100,300,1000")]
    pub steps: Vec<usize>,
    /// Link counts of the generated planar arms.
    #[arg(long, value_delimiter = ',', default_value = "2,3,5,7")]
    pub dofs: Vec<usize>,
    /// N of the arm sweep.
    #[arg(long, default_value_t = 30)]
    pub dof_steps: usize,
    /// Backends.
    #[arg(long, value_delimiter = ',', default_value = "ald,sqp,penalty")]
    pub solvers: Vec<SolverName>,
    /// Transcriptions.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "single-shooting,multiple-shooting"
    )]
    pub transcriptions: Vec<TranscriptionKind>,
    /// Wall-time limit of one solve, in seconds.
    #[arg(long, default_value_t = 60.0)]
    pub max_time: f64,
    /// Passes over the study. The second and later passes re-run every
    /// solve that ended within the time limit, interleaved with the others
    /// as in the first pass, and the fastest run of each is kept: on a
    /// machine whose speed drifts, the fitted exponents then rest on each
    /// size's least-disturbed run. Each pass takes about as long as the
    /// first minus its time-limited solves.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    pub passes: u32,
    /// The study folder (problem files, runs.json, report.md, figures/).
    /// Required, so that no default overwrites a committed study. The new
    /// study is built in a hidden folder beside it and moved into place
    /// when complete; an earlier study's folder is replaced only if every
    /// file in it is one that study wrote, any other non-empty folder is
    /// refused (exit 2).
    #[arg(long, required_unless_present = "rebuild")]
    pub out: Option<PathBuf>,
    /// Rebuild DIR's report.md and figures from its runs.json, solving
    /// nothing.
    #[arg(long, value_name = "DIR")]
    pub rebuild: Option<PathBuf>,
}

pub(super) fn run(args: &ScaleArgs) -> ExitCode {
    if let Some(dir) = &args.rebuild {
        return match write_report(dir) {
            Ok(()) => super::emit(&format!("{}\n", dir.join("report.md").display())),
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::from(EXIT_FAILURE)
            }
        };
    }
    if let Err(code) = super::max_time(Some(args.max_time)) {
        return code;
    }
    let Some(out) = &args.out else {
        eprintln!("error: --out is required");
        return ExitCode::from(2);
    };
    if args.steps.contains(&0) || args.dofs.iter().any(|&n| n < 2) || args.dof_steps == 0 {
        eprintln!("error: steps must be at least 1 and arms need at least 2 links");
        return ExitCode::from(2);
    }
    if let Err(code) = super::require_backends(&args.solvers) {
        return code;
    }
    let swap = match FolderSwap::begin(out, "scaling study", study_files) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    for s in &swap.stale {
        eprintln!(
            "note: {} is left from an interrupted study; remove it when you no longer need it",
            s.display()
        );
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find the trajbench binary: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let mut steps = args.steps.clone();
    steps.sort_unstable();
    steps.dedup();
    let settings = StudySettings {
        bases: args.bases.clone(),
        steps,
        dofs: args.dofs.clone(),
        dof_steps: args.dof_steps,
        solvers: args.solvers.clone(),
        transcriptions: args.transcriptions.clone(),
        max_time: args.max_time,
        passes: args.passes as usize,
    };
    let study = run_study(&exe, &settings, swap.dir(), |pass, r| {
        eprintln!(
            "{}{:<28} {:<18} {:<8} {:<22} {}",
            if args.passes > 1 {
                format!("pass {pass}  ")
            } else {
                String::new()
            },
            r.case,
            r.transcription.label(),
            r.solver,
            r.status,
            r.wall_time_s.map_or("—".into(), |w| format!("{w:.3} s"))
        );
    });
    match study
        .and_then(|_| write_report(swap.dir()))
        .and_then(|()| swap.finish())
    {
        Ok(()) => super::emit(&format!("{}\n", out.join("report.md").display())),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}
