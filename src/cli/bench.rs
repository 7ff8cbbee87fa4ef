//! `trajbench bench` and `trajbench report`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use trajbench::report::write_report;
use trajbench::suite::{
    converged, outcome_status, run_bench, BenchError, BenchPlan, Progress, RunId, RunOutcome,
    SolverName,
};

use super::check::report_problem_error;
use super::{EXIT_FAILURE, EXIT_INVALID_PROBLEM};

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Problem files, or folders whose `*.toml` files are all run.
    #[arg(required = true)]
    pub problems: Vec<PathBuf>,
    /// The backends to run, comma-separated.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "ald,sqp,penalty"
    )]
    pub solvers: Vec<SolverName>,
    /// Runs per problem × backend (wall times are reported as median and
    /// min–max over them).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Instances per problem: the file as given, and `instances − 1` nearby
    /// ones whose initial guess is scaled by 1 + k·1e-12 (k = 1, 2, …). The
    /// report then gives each backend's spread over them (converged count,
    /// iterations, wall time, objective): how much of one run's figures is
    /// rounding's chance. Each instance is run `--repeat` times.
    #[arg(long, default_value_t = 1)]
    pub instances: usize,
    /// The bench folder: runs, problem copies, report and figures. The new
    /// bench is built in a hidden folder beside it and moved into place
    /// when complete, so an interrupted bench leaves the folder as it was.
    /// A folder of an earlier bench is replaced, but only if every file in
    /// it is one that bench wrote; any other non-empty folder is refused
    /// (exit 2) before anything is solved.
    #[arg(long, default_value = "bench")]
    pub out: PathBuf,
    /// Wall-time limit per run, in seconds (a run that reaches it ends with
    /// status `max_time` and its best point).
    #[arg(long)]
    pub max_time: Option<f64>,
    /// Print a JSON summary of every problem × backend on stdout.
    #[arg(long)]
    pub json: bool,
    /// Applied to every problem file; the copies the bench folder keeps
    /// have them written in.
    #[command(flatten)]
    pub set: super::Sets,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A bench folder written by `trajbench bench`.
    pub dir: PathBuf,
    /// Print the JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// A progress bar on stderr (hidden when stderr is not a terminal), and
/// one line per finished run.
struct Bar(ProgressBar);

impl Progress for Bar {
    fn building(&mut self, dir: &std::path::Path, stale: &[std::path::PathBuf]) {
        for s in stale {
            eprintln!(
                "note: {} is left from an interrupted bench (its partial runs); remove it when you no longer need it",
                s.display()
            );
        }
        eprintln!(
            "building the bench in {}; it takes the output folder's place when complete",
            dir.display()
        );
    }

    fn run_started(&mut self, key: &str, solver: SolverName, run: RunId) {
        self.0.set_message(format!("{key} · {solver} · {run}"));
    }

    fn run_finished(&mut self, key: &str, solver: SolverName, run: RunId, outcome: &RunOutcome) {
        let wall = outcome
            .report()
            .map_or(String::new(), |r| format!(" in {:.3} s", r.wall_time_s));
        let mark = if converged(outcome) { "ok  " } else { "FAIL" };
        let line = format!(
            "{mark} {key} {solver} {run}: {}{wall}",
            outcome_status(outcome)
        );
        if self.0.is_hidden() {
            eprintln!("{line}");
        } else {
            self.0.println(line);
        }
        self.0.inc(1);
    }
}

pub(super) fn run_bench_cmd(args: &BenchArgs) -> ExitCode {
    let max_time = match super::max_time(args.max_time) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let mut solvers = args.solvers.clone();
    solvers.sort();
    solvers.dedup();
    if let Err(code) = super::require_backends(&solvers) {
        return code;
    }
    let plan = match BenchPlan::from_paths(
        &args.problems,
        solvers,
        args.repeat,
        args.instances,
        max_time,
        &args.set.overrides,
    ) {
        Ok(p) => p,
        Err(BenchError::Invalid(errors)) => {
            for e in &errors {
                report_problem_error(e, args.json);
            }
            eprintln!(
                "error: {} invalid problem file(s); nothing was run",
                errors.len()
            );
            return ExitCode::from(EXIT_INVALID_PROBLEM);
        }
        Err(e @ (BenchError::NoRepeat | BenchError::NoInstance | BenchError::NoSolver)) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
        // A problem file that cannot be used, as `solve` and `check` say.
        Err(
            e @ (BenchError::Missing(_)
            | BenchError::EmptyFolder(_)
            | BenchError::DuplicateKey { .. }
            | BenchError::Read { .. }),
        ) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_INVALID_PROBLEM);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let bar = ProgressBar::new(plan.total_runs() as u64);
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {bar:30} {pos}/{len} {msg}")
            .expect("a valid template"),
    );
    let mut progress = Bar(bar);
    if let Err(e) = run_bench(&plan, &args.out, &mut progress) {
        progress.0.abandon();
        eprintln!("error: {e}");
        // An output folder that is not the tool's is the caller's mistake.
        let code = match e {
            BenchError::NotABenchFolder(_) => 2,
            _ => EXIT_FAILURE,
        };
        return ExitCode::from(code);
    }
    progress.0.finish_and_clear();
    report(&args.out, args.json)
}

fn report(dir: &std::path::Path, json: bool) -> ExitCode {
    match write_report(dir) {
        Ok(summary) => {
            if json {
                super::emit(&(serde_json::to_string_pretty(&summary).expect("serializable") + "\n"))
            } else {
                eprintln!("wrote {}", dir.join(trajbench::report::REPORT).display());
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

pub(super) fn run_report_cmd(args: &ReportArgs) -> ExitCode {
    report(&args.dir, args.json)
}
