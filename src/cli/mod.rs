//! The command-line interface. Exit codes (documented in the README):
//! 0 success, 1 a failure while computing, 2 a usage error (clap),
//! 3 an invalid problem file.

mod bench;
mod check;
mod dataset;
mod nefumop;
mod pareto;
mod scale;
mod solve;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use trajbench::problem::Override;

/// Exit code of a problem file that cannot be used.
pub const EXIT_INVALID_PROBLEM: u8 = 3;
/// Exit code of a failure while computing.
pub const EXIT_FAILURE: u8 = 1;

/// trajbench: optimal trajectories for robot manipulators, planned by
/// several NLP backends and compared.
///
/// A problem file (TOML, see docs/problem-format.md) describes a robot, a
/// task and its limits; `problems/` holds the scenarios of the thesis.
#[derive(Debug, Parser)]
#[command(name = "trajbench", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a problem file, print the NLP's dimensions and evaluate the
    /// initial guess (objective, time, energy, worst violation per
    /// constraint family, peak effort ratio per actuator).
    ///
    /// An invalid file gets one line per mistake on stderr,
    /// `file:line:column: field: reason`, and exit code 3.
    Check {
        /// The problem file (TOML).
        problem: PathBuf,
        /// Print one JSON object on stdout instead of the table (errors
        /// too are then a JSON object, on stderr).
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        set: Sets,
    },
    /// Solve a problem file with one backend and print a summary: status,
    /// objective, total time, energy, the KKT block of the common
    /// evaluator, iterations, evaluations and wall time.
    ///
    /// The status is `converged` only when the common KKT evaluator finds
    /// all four residuals (primal infeasibility, stationarity,
    /// complementarity, dual infeasibility) within the problem's
    /// tolerances; otherwise the message names the residuals that are
    /// not. Exit code 0 whenever the solve ran (whatever its
    /// status), 3 for an invalid problem file, 1 for a failure.
    Solve(solve::SolveArgs),
    /// Run problem files × backends several times, save every run's full
    /// JSON record under the output folder and write its `report.md`
    /// (tables, a performance profile, the thesis's figures beside
    /// trajbench's, SVG figures).
    ///
    /// Every problem file is validated before anything is solved (exit 3
    /// if one is invalid). Runs go one at a time, so wall times compare.
    /// Exit code 0 whenever the bench ran, whatever the statuses.
    Bench(bench::BenchArgs),
    /// Rebuild `report.md` and its figures from a bench folder's saved
    /// JSON without solving anything (the same runs give the same bytes).
    Report(bench::ReportArgs),
    /// Generate a dataset of offline optima for the online planner: sample
    /// start/target pairs around a base problem (deterministic for a
    /// seed), solve each in parallel and write one CSV row per sample
    /// `(p, ṗ, p_T) → (τ, h)`; failed tasks are listed in
    /// `<stem>.failures.csv`. `dataset merge` joins `--shard` slices.
    Dataset(dataset::DatasetArgs),
    /// The online planner NeFuMOP (docs/formulation.md §5): `train` a Tsukamoto
    /// neuro-fuzzy network on a dataset, `plan` a motion with it.
    Nefumop(nefumop::NefumopArgs),
    /// The scaling study: every backend in both transcriptions as N grows
    /// (10 … 1000 on both robots) and as a planar arm's number of links
    /// grows (2 … 7); wall time, iterations, time per iteration, peak
    /// memory and status of each solve (each in its own process, with a
    /// time limit), written to `<out>/runs.json` and `<out>/report.md`
    /// with log–log figures and fitted growth exponents.
    Scale(scale::ScaleArgs),
    /// A time–energy Pareto front of one problem: the weighted sum (the
    /// time weight from the file's down to 0) and the ε-constraint (energy
    /// only under T ≤ T_k), each point warm-started from its neighbour and
    /// solved once more cold; every run's record, `front.csv`, and
    /// `report.md` with the front plotted, the non-dominated filter, the
    /// points no weighted sum reaches, the knee and the hypervolume.
    /// `--rebuild DIR` remakes them from the saved records.
    Pareto(pareto::ParetoArgs),
}

/// `--set KEY=VALUE`, repeatable: fields of the problem file given on the
/// command line.
#[derive(Debug, Clone, Default, Args)]
pub struct Sets {
    /// Set a field of the problem file, as if the file said `KEY = VALUE`
    /// (repeatable; a later one wins): `KEY` a dotted path
    /// (`solver.ald.schedule.initial_penalty`, `grid.steps`,
    /// `limits.effort_max`), `VALUE` a TOML value (`300`, `true`,
    /// `[550, 700]`) or else a string (`projected`). Missing tables are
    /// made; an array is set whole. The result is validated as a file is,
    /// and a mistake in a field set here names its `--set`. `solve`'s
    /// `--variant`, `--preset`, `--inner` and `--transcription` apply after
    /// it, and win.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<Override>,
}

impl Sets {
    /// Each `KEY=VALUE` as given, for records and messages.
    pub fn given(&self) -> Vec<String> {
        self.overrides.iter().map(|o| o.to_string()).collect()
    }
}

/// The largest `--max-time` (about 31 years): a limit beyond it is a
/// mistake, and would overflow the clock's arithmetic.
const MAX_TIME_LIMIT_S: f64 = 1e9;

/// Reads `--max-time`: `None`, or a positive finite number of seconds up
/// to [`MAX_TIME_LIMIT_S`]; anything else is a usage error (exit 2) said
/// on stderr.
pub(crate) fn max_time(seconds: Option<f64>) -> Result<Option<std::time::Duration>, ExitCode> {
    match seconds {
        None => Ok(None),
        Some(t) if t.is_finite() && t > 0.0 && t <= MAX_TIME_LIMIT_S => {
            Ok(Some(std::time::Duration::from_secs_f64(t)))
        }
        Some(t) => {
            eprintln!(
                "error: --max-time must be a positive number of seconds, at most {MAX_TIME_LIMIT_S:e}, got {t}"
            );
            Err(ExitCode::from(2))
        }
    }
}

/// Checks that every backend asked for can run on this machine (IPOPT's
/// library), before anything is solved; what is missing, and how to
/// install it, is said on stderr with exit code 1.
pub(crate) fn require_backends(solvers: &[trajbench::suite::SolverName]) -> Result<(), ExitCode> {
    for s in solvers {
        if let Err(e) = s.available() {
            eprintln!("error: {e}");
            return Err(ExitCode::from(EXIT_FAILURE));
        }
    }
    Ok(())
}

/// Refuses, for a command that sets the transcription itself or solves
/// in the file's (every command but `bench` and `solve`), a backend entry
/// that solves in its own (`ipopt-ms`), with exit code 2.
pub(crate) fn refuse_own_transcription(
    solvers: &[trajbench::suite::SolverName],
    command: &str,
) -> Result<(), ExitCode> {
    if let Some(s) = solvers.iter().find(|s| s.transcription().is_some()) {
        eprintln!(
            "error: {s} solves in its own transcription, which only `bench` and `solve` take; \
             `{command}` takes --solver ipopt (with the problem's `[grid] transcription`)"
        );
        return Err(ExitCode::from(2));
    }
    Ok(())
}

/// Writes `text` to standard output. A write that fails (a full disk
/// behind `> file`) is said on stderr with exit 1, never a panic; a closed
/// pipe ends the process quietly (SIGPIPE, see `main`).
pub(crate) fn emit(text: &str) -> ExitCode {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: cannot write to standard output: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

/// Writes an output file whole or not at all (a temporary file renamed
/// into place), making its folder; a failure is said on stderr (exit 1).
pub(crate) fn write_output(path: &std::path::Path, bytes: &[u8]) -> Result<(), ExitCode> {
    trajbench::fsio::write_atomic_in(path, bytes).map_err(|e| {
        eprintln!("error: cannot write {}: {e}", path.display());
        ExitCode::from(EXIT_FAILURE)
    })
}

/// Prepares to replace the output folder `out` of a `what` ("scaling
/// study") whose files `owned` lists ([`trajbench::fsio::FolderSwap`]):
/// a folder that is not such an output is refused (exit 2), and folders
/// left by interrupted runs are named on stderr.
pub(crate) fn begin_swap(
    out: &std::path::Path,
    what: &str,
    owned: impl Fn(&std::path::Path) -> Result<Vec<std::path::PathBuf>, String> + 'static,
) -> Result<trajbench::fsio::FolderSwap, ExitCode> {
    let swap = trajbench::fsio::FolderSwap::begin(out, what, owned).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })?;
    for s in &swap.stale {
        eprintln!(
            "note: {} is left from an interrupted {what}; remove it when you no longer need it",
            s.display()
        );
    }
    Ok(swap)
}

/// The end of a command that writes `dir/report.md`: its path on stdout,
/// or the error on stderr (exit 1).
pub(crate) fn wrote_report(dir: &std::path::Path, done: Result<(), String>) -> ExitCode {
    match done {
        Ok(()) => emit(&format!("{}\n", dir.join("report.md").display())),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

/// Refuses an output path that is one of the command's inputs (exit 2).
pub(crate) fn refuse_input_as_output(
    output: &std::path::Path,
    inputs: &[&std::path::Path],
) -> Result<(), ExitCode> {
    trajbench::fsio::refuse_input_as_output(output, inputs).map_err(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}

/// Runs the CLI and maps the outcome to an exit code.
pub fn run(cli: Cli) -> ExitCode {
    match cli.command {
        Command::Check { problem, json, set } => check::run(&problem, &set, json),
        Command::Solve(args) => solve::run(&args),
        Command::Bench(args) => bench::run_bench_cmd(&args),
        Command::Report(args) => bench::run_report_cmd(&args),
        Command::Dataset(args) => dataset::run(&args),
        Command::Nefumop(args) => nefumop::run(&args),
        Command::Scale(args) => scale::run(&args),
        Command::Pareto(args) => pareto::run(&args),
    }
}
