//! `trajbench dataset` and `trajbench dataset merge`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use trajbench::online::dataset::{
    failures_path, merge, render, run_info_path, solve_tasks, RunInfo, RunTiming, Shard, Solving,
    TaskOutcome,
};
use trajbench::online::tasks::sample;
use trajbench::suite::SolverName;

use super::check::load;
use super::EXIT_FAILURE;

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct DatasetArgs {
    #[command(subcommand)]
    pub command: Option<DatasetCommand>,
    #[command(flatten)]
    pub generate: GenerateArgs,
}

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Join shard files (and their `.failures.csv` files) into the file one
    /// run would have written: rows sorted by task and sample, every task
    /// in exactly one shard.
    Merge {
        /// The shard files.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The merged dataset.
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// The base problem file: its robot, limits, grid, cost and solver
    /// settings are kept, its start and target sampled.
    #[arg(required = true)]
    pub problem: Option<PathBuf>,
    /// Number of tasks (start/target pairs).
    #[arg(long, default_value_t = 100)]
    pub tasks: usize,
    /// Seed of the task sampler (the same seed draws the same tasks).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The backend that solves each task.
    #[arg(long, value_enum, default_value = "ald")]
    pub solver: SolverName,
    /// Solve only slice I of M of the tasks (e.g. `--shard 3/8`), for a
    /// batch scheduler; `dataset merge` joins the slices.
    #[arg(long)]
    pub shard: Option<Shard>,
    /// Wall-time limit per task, in seconds.
    #[arg(long)]
    pub max_time: Option<f64>,
    /// Solve each variable-grid task on a uniform grid first and start the
    /// variable grid from its solution and multipliers (as `solve
    /// --grid-continuation`). The rows are still the variable grid's
    /// optimum; a task may reach another local optimum than from the
    /// file's guess. It pays on the serial arm's tasks (two thirds of the
    /// time), hardly on the manipulator's (docs/speed-history.md).
    #[arg(long)]
    pub grid_continuation: bool,
    #[command(flatten)]
    pub set: super::Sets,
    /// The dataset (CSV); failed tasks go to `<stem>.failures.csv` beside it.
    #[arg(long, default_value = "data.csv")]
    pub out: PathBuf,
}

pub(super) fn run(args: &DatasetArgs) -> ExitCode {
    match &args.command {
        Some(DatasetCommand::Merge { parts, out }) => {
            let mut inputs: Vec<&std::path::Path> = parts.iter().map(|p| p.as_path()).collect();
            let side_files: Vec<std::path::PathBuf> = parts
                .iter()
                .flat_map(|p| [failures_path(p), run_info_path(p)])
                .collect();
            inputs.extend(side_files.iter().map(|p| p.as_path()));
            for o in [out.clone(), failures_path(out), run_info_path(out)] {
                if let Err(code) = super::refuse_input_as_output(&o, &inputs) {
                    return code;
                }
            }
            merge_cmd(parts, out)
        }
        None => generate(&args.generate),
    }
}

fn merge_cmd(parts: &[std::path::PathBuf], out: &std::path::Path) -> ExitCode {
    match merge(parts, out) {
        Ok((rows, failed)) => {
            eprintln!(
                "wrote {} ({rows} rows, {failed} failed tasks)",
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILURE)
        }
    }
}

fn generate(args: &GenerateArgs) -> ExitCode {
    let path = args.problem.as_ref().expect("clap requires it");
    for o in [
        args.out.clone(),
        failures_path(&args.out),
        run_info_path(&args.out),
    ] {
        if let Err(code) = super::refuse_input_as_output(&o, &[path]) {
            return code;
        }
    }
    let (base, text) = match load(path, &args.set.overrides, false) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let max_time = match super::max_time(args.max_time) {
        Ok(t) => t,
        Err(code) => return code,
    };
    if args.tasks == 0 {
        eprintln!("error: --tasks must be at least 1");
        return ExitCode::from(2);
    }
    if let Err(code) = super::refuse_own_transcription(&[args.solver], "dataset") {
        return code;
    }
    if let Err(code) = super::require_backends(&[args.solver]) {
        return code;
    }
    let all = match sample(
        &text,
        &path.display().to_string(),
        &base,
        args.tasks,
        args.seed,
    ) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let range = args.shard.map_or(0..all.len(), |s| s.range(all.len()));
    let tasks = &all[range.clone()];
    let bar = ProgressBar::new(tasks.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("[{elapsed_precise}] {bar:30} {pos}/{len} tasks {msg}")
            .expect("a valid template"),
    );
    let t0 = std::time::Instant::now();
    let progress = |id: usize, o: &TaskOutcome| {
        if let TaskOutcome::Failed { status, message } = o {
            let line = format!("task {id} failed: {status}: {message}");
            if bar.is_hidden() {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
        }
        bar.inc(1);
    };
    let how = Solving {
        solver: args.solver,
        max_time,
        grid_continuation: args.grid_continuation,
    };
    let outcomes = solve_tasks(tasks, how, &progress);
    bar.finish_and_clear();
    let (data, failures) = render(&outcomes, base.robot.n_actuators());
    let failed = outcomes
        .iter()
        .filter(|(_, o)| matches!(o, TaskOutcome::Failed { .. }))
        .count();
    let fpath = failures_path(&args.out);
    let mut info = RunInfo::new(&base.name, &text, args.seed, args.tasks, &how, args.shard);
    info.timing = Some(RunTiming::now(
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
    ));
    let info = serde_json::to_string_pretty(&info).expect("serializable") + "\n";
    let ipath = run_info_path(&args.out);
    for (p, t) in [(&args.out, &data), (&fpath, &failures), (&ipath, &info)] {
        if let Err(code) = super::write_output(p, t.as_bytes()) {
            return code;
        }
    }
    eprintln!(
        "wrote {}: tasks {}..{} of {}, {} solved, {failed} failed (listed in {}), {:.2} s on {} threads",
        args.out.display(),
        range.start,
        range.end,
        all.len(),
        tasks.len() - failed,
        fpath.display(),
        t0.elapsed().as_secs_f64(),
        rayon::current_num_threads()
    );
    ExitCode::SUCCESS
}
