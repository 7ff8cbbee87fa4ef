//! `trajbench scale`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use trajbench::ocp::TimeGrid;
use trajbench::ocp::TranscriptionKind;
use trajbench::scaling::{run_study, study_files, write_report, StudyKind, StudySettings};
use trajbench::suite::SolverName;

use super::EXIT_FAILURE;

#[derive(Debug, Args)]
pub struct ScaleArgs {
    /// Which study. `scaling`: every backend in both transcriptions as N
    /// grows and as a planar arm's links grow, with fitted exponents.
    /// `grids`: each base on both time grids (variable and uniform) at
    /// each N, in both transcriptions, with the objective each combination
    /// reached against its wall time, the fastest within 1e-3 and 1e-4 of
    /// the finest grid's best objective, and the fitted growth of
    /// iterations and wall time with N (whether one of trajbench's
    /// backends solves the variable grid's largest N of every problem
    /// within 10 s, its iterations growing no faster than N). The defaults
    /// of the options below follow the study.
    #[arg(long, value_enum, default_value = "scaling")]
    pub study: StudyKind,
    /// Base problems of the N sweep (their step bounds scale with N).
    /// Default: problems/pkm-line-uniform.toml,problems/serial3r-line-uniform.toml
    /// (scaling); problems/pkm-line.toml,problems/serial3r-line.toml (grids).
    #[arg(long, value_delimiter = ',')]
    pub bases: Option<Vec<PathBuf>>,
    /// The N of the sweep. Default: 10,30,100,300,1000 (scaling);
    /// 10,30,100,300 (grids).
    #[arg(long, value_delimiter = ',')]
    pub steps: Option<Vec<usize>>,
    /// Link counts of the generated planar arms (scaling only).
    #[arg(long, value_delimiter = ',')]
    pub dofs: Option<Vec<usize>>,
    /// N of the arm sweep.
    #[arg(long, default_value_t = 30)]
    pub dof_steps: usize,
    /// Backends. Default: ald,sqp,penalty (scaling); ald,aldp,sqp,penalty
    /// and ipopt where its library is installed (grids).
    #[arg(long, value_delimiter = ',')]
    pub solvers: Option<Vec<SolverName>>,
    /// Backends that also run by mesh refinement (`solve --refine-from`),
    /// beside their runs from the problem's guess: at N steps, each solves
    /// the study's N from `--refine-from` up to below N first, every grid
    /// started from the one before. Default: none.
    #[arg(long, value_delimiter = ',')]
    pub refined: Vec<SolverName>,
    /// The coarsest grid of the refined runs (`--refined`); at this N and
    /// below they solve the problem as it is. Default: the study's smallest
    /// N of at least 2 steps, so that a refined run at N solves every
    /// coarser N of the study first. On the variable grids at N = 300 in
    /// multiple shooting the ALD then takes 758–1 854 inner iterations
    /// where from 30 it took 2 172–5 144; on the uniform arm at N = 1000 it
    /// takes more (docs/speed-history.md).
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..))]
    pub refine_from: Option<u64>,
    /// Transcriptions. Default: single-shooting,multiple-shooting.
    #[arg(long, value_delimiter = ',')]
    pub transcriptions: Option<Vec<TranscriptionKind>>,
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
        return super::wrote_report(dir, write_report(dir));
    }
    if let Err(code) = super::max_time(Some(args.max_time)) {
        return code;
    }
    let Some(out) = &args.out else {
        eprintln!("error: --out is required");
        return ExitCode::from(2);
    };
    let settings = match settings(args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if settings.steps.contains(&0) || settings.dofs.iter().any(|&n| n < 2) || args.dof_steps == 0 {
        eprintln!("error: steps must be at least 1 and arms need at least 2 links");
        return ExitCode::from(2);
    }
    if let Err(code) = super::refuse_own_transcription(&settings.solvers, "scale") {
        return code;
    }
    if let Err(code) = super::require_backends(&settings.solvers) {
        return code;
    }
    let swap = match super::begin_swap(out, "scaling study", study_files) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find the trajbench binary: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let study = run_study(&exe, &settings, swap.dir(), |pass, r| {
        eprintln!(
            "{}{:<28} {:<18} {:<14} {:<22} {}",
            if args.passes > 1 {
                format!("pass {pass}  ")
            } else {
                String::new()
            },
            r.case,
            r.transcription.label(),
            r.method().to_string(),
            r.status,
            r.wall_time_s.map_or("—".into(), |w| format!("{w:.3} s"))
        );
    });
    let done = study
        .and_then(|_| write_report(swap.dir()))
        .and_then(|()| swap.finish());
    super::wrote_report(out, done)
}

/// The study's settings: what the arguments give, the study's defaults
/// for the rest.
fn settings(args: &ScaleArgs) -> Result<StudySettings, String> {
    let paths = |list: &[&str]| list.iter().map(PathBuf::from).collect::<Vec<_>>();
    let grids = args.study == StudyKind::Grids;
    if grids && args.dofs.is_some() {
        return Err("--dofs belongs to the scaling study: the grid study sweeps N only".into());
    }
    let (bases, steps, dofs, solvers, transcriptions) = if grids {
        let mut solvers = vec![
            SolverName::Ald,
            SolverName::Aldp,
            SolverName::Sqp,
            SolverName::Penalty,
        ];
        if SolverName::Ipopt.available().is_ok() {
            solvers.push(SolverName::Ipopt);
        }
        (
            paths(&["problems/pkm-line.toml", "problems/serial3r-line.toml"]),
            vec![10, 30, 100, 300],
            vec![],
            solvers,
            vec![
                TranscriptionKind::SingleShooting,
                TranscriptionKind::MultipleShooting,
            ],
        )
    } else {
        (
            paths(&[
                "problems/pkm-line-uniform.toml",
                "problems/serial3r-line-uniform.toml",
            ]),
            vec![10, 30, 100, 300, 1000],
            vec![2, 3, 5, 7],
            SolverName::ALL.to_vec(),
            vec![
                TranscriptionKind::SingleShooting,
                TranscriptionKind::MultipleShooting,
            ],
        )
    };
    let mut steps = args.steps.clone().unwrap_or(steps);
    steps.sort_unstable();
    steps.dedup();
    let refine_from = args.refine_from.map_or_else(
        || steps.iter().copied().find(|&n| n >= 2).unwrap_or(2),
        |n| n as usize,
    );
    Ok(StudySettings {
        kind: args.study,
        bases: args.bases.clone().unwrap_or(bases),
        grids: if grids {
            vec![TimeGrid::Variable, TimeGrid::Uniform]
        } else {
            Vec::new()
        },
        steps,
        dofs: args.dofs.clone().unwrap_or(dofs),
        dof_steps: args.dof_steps,
        solvers: args.solvers.clone().unwrap_or(solvers),
        transcriptions: args.transcriptions.clone().unwrap_or(transcriptions),
        max_time: args.max_time,
        passes: args.passes as usize,
        refined: args.refined.clone(),
        refine_from,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        args: ScaleArgs,
    }

    fn refine_from(extra: &[&str]) -> usize {
        let argv = ["scale", "--refined", "ald", "--out", "out"];
        let cli = Cli::try_parse_from(argv.iter().chain(extra)).unwrap();
        settings(&cli.args).unwrap().refine_from
    }

    /// Refined runs start from the study's smallest N unless told.
    #[test]
    fn refined_runs_start_from_the_smallest_n_of_the_study() {
        assert_eq!(refine_from(&[]), 10);
        assert_eq!(refine_from(&["--study", "grids"]), 10);
        assert_eq!(refine_from(&["--steps", "300,30,100"]), 30);
        // One step is no coarse grid.
        assert_eq!(refine_from(&["--steps", "1,10"]), 10);
        assert_eq!(refine_from(&["--refine-from", "30"]), 30);
    }
}
