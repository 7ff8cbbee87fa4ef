//! `trajbench nefumop train` and `trajbench nefumop plan`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Subcommand};
use trajbench::ocp::Target;
use trajbench::online::clustering::ClusteringSettings;
use trajbench::online::dataset::RunInfo;
use trajbench::online::features::Inputs;
use trajbench::online::plan::plan_with;
use trajbench::online::tasks::{document, with_task};
use trajbench::online::train::{train, Dataset, Model, TrainSettings};
use trajbench::problem::Override;
use trajbench::robot::Robot;

use super::check::{load, report_problem_error};
use super::EXIT_FAILURE;

#[derive(Debug, Args)]
pub struct NefumopArgs {
    #[command(subcommand)]
    pub command: NefumopCommand,
}

#[derive(Debug, Subcommand)]
pub enum NefumopCommand {
    /// Train the neuro-fuzzy planner on a dataset (`trajbench dataset`):
    /// every tenth task is held out for testing; subtractive clustering
    /// makes the rules; the hybrid rule (least squares for the consequents,
    /// Levenberg–Marquardt for the memberships) trains them. Prints the RMS
    /// errors per epoch.
    Train {
        /// The dataset (CSV).
        data: PathBuf,
        /// Where to write the model (JSON).
        #[arg(long, default_value = "model.json")]
        out: PathBuf,
        /// Training epochs.
        #[arg(long, default_value_t = 20)]
        epochs: usize,
        /// Clustering radius r_a (unit hypercube).
        #[arg(long, default_value_t = ClusteringSettings::default().radius)]
        radius: f64,
        /// The most rules kept (centres of highest potential).
        #[arg(long, default_value_t = 30)]
        max_rules: usize,
        /// Subtractive clustering sees at most this many training rows (an
        /// evenly spaced sample; its time grows as their square).
        #[arg(long, default_value_t = 4000)]
        cluster_rows: usize,
        /// The epochs train on at most this many training rows (an evenly
        /// spaced sample; their memory and time grow with them), and the
        /// consequents are fitted on every training row at the end.
        #[arg(long, default_value_t = 20_000)]
        epoch_rows: usize,
        /// What the network sees at a sample: `remaining` is the end
        /// effector's position and velocity, the displacement left to the
        /// target and the fraction of the grid flown; `target` the first
        /// models' position, velocity and absolute target.
        #[arg(long, value_enum, default_value = "remaining")]
        inputs: Inputs,
    },
    /// Plan a motion with a trained model from `--from` to `--to` (end
    /// effector positions, m) under a problem's robot, grid and limits, and
    /// print it as JSON: its trajectory in the solve record's trajectory
    /// schema (`t, q, qd, v, tau, tau_end, h, ee`), the objective, duration
    /// and energy, the final position error, the worst violation per
    /// constraint family, and the query time per step. It has no status or
    /// KKT block: a plan is not a solve.
    Plan {
        /// The model (JSON) written by `nefumop train`.
        model: PathBuf,
        /// The base problem file (robot, grid, limits, cost).
        #[arg(long)]
        problem: PathBuf,
        /// Start position `x,y` (m); the arm's start posture keeps the base
        /// start's orientation and elbow.
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        from: [f64; 2],
        /// Target position `x,y` (m).
        #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
        to: [f64; 2],
        /// Also write the JSON to this file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The network's own plan, without the terminal repair that ends it
        /// at rest on the target (the least change of its accelerations,
        /// its steps scaled by one factor to the least objective within
        /// every limit).
        #[arg(long)]
        no_repair: bool,
        #[command(flatten)]
        set: super::Sets,
    },
    /// Write the evaluation report: RMS errors on the training, test and
    /// 5 %-perturbed test rows beside the thesis's tables; the fit study
    /// (the data trained again with each input set, radius and rule cap,
    /// each output's error beside the data's roughness and beside a
    /// network of its own); every held-out task (every tenth) planned
    /// online and solved offline, then solved again from the plan and from
    /// its own optimum; the dataset's time (from its run file) and the
    /// training's. Give the same base, `--tasks`, `--seed` and `--set`s as
    /// the `dataset` run.
    Evaluate(EvaluateArgs),
}

/// `nefumop evaluate`.
#[derive(Debug, Args)]
pub struct EvaluateArgs {
    /// The model (JSON).
    pub model: PathBuf,
    /// The dataset it was trained on.
    #[arg(long)]
    pub data: PathBuf,
    /// The dataset's base problem file.
    #[arg(long)]
    pub problem: PathBuf,
    /// The dataset's `--tasks`.
    #[arg(long, default_value_t = 100)]
    pub tasks: usize,
    /// The dataset's `--seed`.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    // The dataset's `--set`s, if any: the same tasks are drawn only from
    // the same base.
    #[command(flatten)]
    pub set: super::Sets,
    /// The backend that solves the held-out tasks offline.
    #[arg(long, value_enum, default_value = "ald")]
    pub solver: trajbench::suite::SolverName,
    /// The report's folder (`report.md`, `rms.svg`, `evaluation.json`; an
    /// earlier evaluation's are replaced, other files are refused).
    #[arg(long)]
    pub out: PathBuf,
}

fn parse_point(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{s}': expected x,y in metres"))
        })
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [x, y] if x.is_finite() && y.is_finite() => Ok([*x, *y]),
        _ => Err(format!("'{s}': expected two finite numbers x,y")),
    }
}

pub(super) fn run(args: &NefumopArgs) -> ExitCode {
    match &args.command {
        NefumopCommand::Train {
            data,
            out,
            epochs,
            radius,
            max_rules,
            cluster_rows,
            epoch_rows,
            inputs,
        } => {
            if *max_rules == 0 || *cluster_rows == 0 || *epoch_rows == 0 {
                eprintln!("error: --max-rules, --cluster-rows and --epoch-rows must be at least 1");
                return ExitCode::from(2);
            }
            if let Err(code) = super::refuse_input_as_output(out, &[data]) {
                return code;
            }
            let settings = TrainSettings {
                inputs: *inputs,
                clustering: ClusteringSettings {
                    radius: *radius,
                    ..Default::default()
                },
                epochs: *epochs,
                max_rules: *max_rules,
                cluster_rows: *cluster_rows,
                epoch_rows: *epoch_rows,
                ..Default::default()
            };
            let result = Dataset::read(data).and_then(|d| train(&d, &settings));
            let model = match result {
                Ok(m) => m,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::from(EXIT_FAILURE);
                }
            };
            // The model first: a reader that stops early (`| head`) must
            // not cost the model.
            let json = serde_json::to_string_pretty(&model).expect("serializable");
            if let Err(code) = super::write_output(out, json.as_bytes()) {
                return code;
            }
            use std::fmt::Write as _;
            let mut o = String::new();
            let _ = writeln!(
                o,
                "{} rules ({} found by clustering), {} training rows, {} test rows, {:.3} s",
                model.network.rules.len(),
                model.clusters_found,
                model.train_rows,
                model.test_rows,
                model.training_seconds
            );
            let _ = writeln!(o, "epoch  train RMS   test RMS   (unit-hypercube outputs)");
            for e in &model.history {
                let _ = writeln!(o, "{:>5}  {:.4e}  {:.4e}", e.epoch, e.train_rms, e.test_rms);
            }
            super::emit(&o)
        }
        NefumopCommand::Plan {
            model,
            problem,
            from,
            to,
            out,
            no_repair,
            set,
        } => plan_cmd(
            model,
            problem,
            &set.overrides,
            (*from, *to),
            !*no_repair,
            out.as_ref(),
        ),
        NefumopCommand::Evaluate(args) => evaluate_cmd(args),
    }
}

/// Says `msg` on stderr; exit code 1.
fn fail(msg: String) -> ExitCode {
    eprintln!("error: {msg}");
    ExitCode::from(EXIT_FAILURE)
}

fn read_model(path: &Path) -> Result<Model, String> {
    Model::read(path)
}

fn evaluate_cmd(args: &EvaluateArgs) -> ExitCode {
    let EvaluateArgs {
        model,
        data,
        problem,
        tasks,
        seed,
        solver,
        out,
        set,
    } = args;
    let (tasks, seed) = (*tasks, *seed);
    if let Err(code) = super::refuse_own_transcription(&[*solver], "nefumop evaluate") {
        return code;
    }
    if let Err(code) = super::require_backends(&[*solver]) {
        return code;
    }
    if let Err(code) = evaluation_folder(out, &[model.as_path(), data.as_path(), problem.as_path()])
    {
        return code;
    }
    let model = match read_model(model) {
        Ok(m) => m,
        Err(e) => return fail(e),
    };
    let data_set = match Dataset::read(data) {
        Ok(d) => d,
        Err(e) => return fail(e),
    };
    let run = match RunInfo::beside(data) {
        Ok(run) => run,
        Err(e) => return fail(e),
    };
    if let Some(r) = run.as_ref().filter(|r| r.tasks != tasks || r.seed != seed) {
        return fail(format!(
            "{}: its run file says --tasks {} --seed {}, not --tasks {tasks} --seed {seed}; give the dataset's own settings",
            data.display(),
            r.tasks,
            r.seed
        ));
    }
    let (base, text) = match load(problem, &set.overrides, false) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    if let Err(e) = covers_tasks(&data_set, data, tasks) {
        return fail(e);
    }
    let all = match trajbench::online::tasks::sample(
        &text,
        &problem.display().to_string(),
        &base,
        tasks,
        seed,
    ) {
        Ok(t) => t,
        Err(e) => return fail(e.to_string()),
    };
    // The held-out tasks, checked against the dataset's own rows.
    let mut held = Vec::new();
    for t in all.into_iter().filter(|t| Dataset::is_test_task(t.id)) {
        let Some(i) = data_set.task.iter().position(|&k| k == t.id) else {
            continue; // a failed task: listed in the dataset's failures file
        };
        let target = match &t.problem.task.target {
            Target::Position(p) => *p,
            Target::Joints(q) => t.problem.robot.end_effector(q),
        };
        if data_set.inputs[i][4..6] != target[..] {
            return fail(format!(
                "task {}: the dataset's target differs from the one --tasks {tasks} --seed {seed} draws from {}; give the dataset's own settings",
                t.id,
                problem.display()
            ));
        }
        held.push(t);
    }
    let mut eval = match trajbench::online::evaluate::evaluate(&model, &data_set, &held, *solver) {
        Ok(e) => e,
        Err(e) => return fail(e),
    };
    eval.dataset_tasks = run.as_ref().map(|r| r.tasks);
    eval.dataset_timing = run.and_then(|r| r.timing);
    let sets: String = set.given().iter().map(|o| format!(" --set {o}")).collect();
    let command = format!(
        "trajbench nefumop evaluate <model> --data <data> --problem {} --tasks {tasks} --seed {seed}{sets}",
        problem.display()
    );
    let md = trajbench::online::evaluate::markdown(&eval, &model, &command);
    let svg = trajbench::online::evaluate::rms_figure(&model);
    let files = [
        (out.join("report.md"), Ok(md)),
        (out.join("rms.svg"), svg),
        (
            out.join("evaluation.json"),
            Ok(serde_json::to_string_pretty(&eval).expect("serializable")),
        ),
    ];
    for (path, content) in files {
        let content = match content {
            Ok(c) => c,
            Err(e) => return fail(format!("{}: {e}", path.display())),
        };
        if let Err(code) = super::write_output(&path, content.as_bytes()) {
            return code;
        }
    }
    eprintln!("wrote {}", out.join("report.md").display());
    ExitCode::SUCCESS
}

/// The dataset's solved tasks and its failures file's must together be
/// exactly the tasks `0..tasks` that `--tasks` says the dataset drew.
fn covers_tasks(d: &Dataset, data: &Path, tasks: usize) -> Result<(), String> {
    let fpath = trajbench::online::dataset::failures_path(data);
    let text =
        trajbench::fsio::read_capped(&fpath, trajbench::fsio::MAX_DATA_FILE).map_err(|e| {
            format!(
                "{}: {e} (the dataset's failures file, written beside it)",
                fpath.display()
            )
        })?;
    let mut seen = vec![false; tasks];
    let mut mark = |id: usize, source: &Path| -> Result<(), String> {
        match seen.get_mut(id) {
            Some(s) => {
                *s = true;
                Ok(())
            }
            None => Err(format!(
                "{}: task {id} is beyond --tasks {tasks}; give the dataset's own --tasks",
                source.display()
            )),
        }
    };
    for &id in &d.task {
        mark(id, data)?;
    }
    for (i, line) in text.lines().enumerate().skip(1) {
        let id = line
            .split(',')
            .next()
            .and_then(|f| f.trim().parse::<usize>().ok())
            .ok_or_else(|| {
                format!(
                    "{}:{}: not a failure line (task,status,message)",
                    fpath.display(),
                    i + 1
                )
            })?;
        mark(id, &fpath)?;
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(format!(
            "{} and {} hold no task {missing} of --tasks {tasks}: give the dataset's own --tasks",
            data.display(),
            fpath.display()
        ));
    }
    Ok(())
}

/// Checks the evaluation's output folder before anything runs: its three
/// files may replace only an earlier evaluation's (whose
/// `evaluation.json` this tool can read), and none of them may be an input.
fn evaluation_folder(out: &Path, inputs: &[&Path]) -> Result<(), ExitCode> {
    let names = ["report.md", "rms.svg", "evaluation.json"];
    for n in names {
        super::refuse_input_as_output(&out.join(n), inputs)?;
    }
    let present: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| out.join(n).exists())
        .collect();
    if present.is_empty() {
        return Ok(());
    }
    let earlier =
        trajbench::fsio::read_capped(&out.join("evaluation.json"), trajbench::fsio::MAX_TEXT_FILE)
            .ok()
            .and_then(|t| serde_json::from_str::<trajbench::online::evaluate::Evaluation>(&t).ok());
    if earlier.is_none() {
        eprintln!(
            "error: {} holds {} but no evaluation this tool wrote: choose another --out",
            out.display(),
            present.join(", ")
        );
        return Err(ExitCode::from(2));
    }
    Ok(())
}

fn plan_cmd(
    model: &Path,
    problem: &Path,
    overrides: &[Override],
    (from, to): ([f64; 2], [f64; 2]),
    repair: bool,
    out: Option<&PathBuf>,
) -> ExitCode {
    if let Some(o) = out {
        if let Err(code) = super::refuse_input_as_output(o, &[model, problem]) {
            return code;
        }
    }
    let model = match read_model(model) {
        Ok(m) => m,
        Err(e) => return fail(e),
    };
    let (base, text) = match load(problem, overrides, false) {
        Ok(loaded) => loaded,
        Err(code) => return code,
    };
    let start = match &base.robot {
        Robot::Parallel(_) => Some(from.to_vec()),
        Robot::Serial(arm) => {
            let s = &base.task.start;
            let elbow = if s.get(1).copied().unwrap_or(0.0) < 0.0 {
                -1.0
            } else {
                1.0
            };
            arm.inverse_kinematics(from, s.iter().sum(), elbow)
        }
    };
    let Some(start) = start else {
        return fail(format!(
            "--from ({}, {}) m is out of the arm's reach",
            from[0], from[1]
        ));
    };
    let doc = match document(&text) {
        Ok(d) => d,
        Err(e) => return fail(e.to_string()),
    };
    let task = match with_task(
        &doc,
        &problem.display().to_string(),
        &base,
        0,
        &start,
        &Target::Position(to),
    ) {
        Ok(t) => t,
        Err(mut e) => {
            // The task's start and target are the command line's, not the
            // file's: a mistake in them is placed there.
            for issue in &mut e.issues {
                let given = match issue.field.as_deref() {
                    Some(f) if f.starts_with("task.target") => {
                        Some(format!("--to {},{}", to[0], to[1]))
                    }
                    Some(f) if f.starts_with("task.start") => {
                        Some(format!("--from {},{}", from[0], from[1]))
                    }
                    _ => None,
                };
                if let Some(given) = given {
                    issue.line = None;
                    issue.column = None;
                    issue.reason = format!("{} (given by {given})", issue.reason);
                }
            }
            return report_problem_error(&e, false);
        }
    };
    match plan_with(&model, &task.problem, repair) {
        Ok(r) => {
            let json = serde_json::to_string_pretty(&r).expect("serializable");
            if let Some(o) = out {
                if let Err(code) = super::write_output(o, json.as_bytes()) {
                    return code;
                }
            }
            super::emit(&(json + "\n"))
        }
        Err(e) => fail(e),
    }
}
