//! The online planner's evaluation report (`reports/online/report.md`):
//! RMS errors beside the thesis's Tables 5.3/5.4 and 6.3/6.4, training and
//! query times, and each held-out task planned online against its offline
//! optimum.

use std::fmt::Write;

use serde::{Deserialize, Serialize};
use trajbench_solvers::observer::Silent;
use trajbench_solvers::SolveOptions;

use super::fit_study::{FitRow, OutputFit};
use super::plan::plan;
use super::tasks::SampledTask;
use super::train::{perturbed, rms, split, Dataset, Model};
use crate::suite::{Machine, SolverName};

/// One held-out task, planned online and solved offline.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HeldOut {
    pub task: usize,
    pub offline_status: String,
    pub offline_time: f64,
    pub offline_energy: f64,
    pub offline_violation: f64,
    pub online_time: f64,
    pub online_energy: f64,
    pub online_violation: f64,
    pub final_position_error: f64,
    pub query_time_per_step_s: f64,
    /// The offline solve from the problem file's guess: inner iterations
    /// and wall time (absent in evaluations saved before learned guesses).
    #[serde(default)]
    pub offline_inner: Option<usize>,
    #[serde(default)]
    pub offline_wall_s: Option<f64>,
    /// The offline solve from the model's plan as the initial guess
    /// ([`super::plan::learned_guess`]): status, inner iterations, wall
    /// time, and its objective against the file's guess's.
    #[serde(default)]
    pub learned: Option<LearnedStart>,
    /// The offline solve started in the same way from the offline optimum
    /// itself (its point and the least-squares multipliers there): the
    /// most any learned start could gain (absent in older evaluations).
    #[serde(default)]
    pub from_optimum: Option<LearnedStart>,
    /// The objectives of the offline solve and of the plan, and how the
    /// plan's terminal repair went (absent in older evaluations).
    #[serde(default)]
    pub offline_objective: Option<f64>,
    #[serde(default)]
    pub online_objective: Option<f64>,
    #[serde(default)]
    pub repair: Option<String>,
    #[serde(default)]
    pub unrepaired_final_position_error: Option<f64>,
    #[serde(default)]
    pub planning_time_s: Option<f64>,
    /// The constraint family of the plan's worst violation.
    #[serde(default)]
    pub online_worst_family: Option<String>,
}

/// An offline solve started from the model's plan.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LearnedStart {
    pub status: String,
    pub inner: usize,
    pub wall_s: f64,
    /// `(J − J_file) / |J_file|`, `J_file` the solve from the file's guess.
    pub objective_change: f64,
}

/// Everything the report shows.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Evaluation {
    pub rules: usize,
    pub epochs: usize,
    pub train_rows: usize,
    pub test_rows: usize,
    pub train_rms: f64,
    pub test_rms: f64,
    pub perturbed_rms: f64,
    pub training_seconds: f64,
    pub held_out: Vec<HeldOut>,
    /// The fit study (absent in evaluations saved before it).
    #[serde(default)]
    pub fit_study: Vec<FitRow>,
    /// The model's error per output beside the data's own roughness
    /// (absent in evaluations saved before it).
    #[serde(default)]
    pub outputs: Vec<OutputFit>,
    /// The model's rule cap (0 in evaluations saved before it).
    #[serde(default)]
    pub rules_cap: usize,
    /// How long the dataset took (its run file's timing; absent where the
    /// run file has none).
    #[serde(default)]
    pub dataset_timing: Option<super::dataset::RunTiming>,
    /// The dataset's task count (its run file's; absent without one).
    #[serde(default)]
    pub dataset_tasks: Option<usize>,
    pub machine: Machine,
    pub date: String,
    pub commit: String,
}

/// Evaluates `model` on `data` and on the held-out `tasks` (solved offline
/// with `solver` here, planned with the model).
pub fn evaluate(
    model: &Model,
    data: &Dataset,
    tasks: &[SampledTask],
    solver: SolverName,
) -> Result<Evaluation, String> {
    let (s, _, _) = split(data, model.settings.inputs);
    let net = &model.network;
    let mut held_out = Vec::new();
    for t in tasks {
        let online = plan(model, &t.problem)?;
        let options = SolveOptions {
            tolerances: t.problem.tolerances,
            max_time: None,
        };
        let offline = crate::solve::solve(
            &t.problem,
            &solver.backend(&t.problem),
            &options,
            &mut Silent,
        )
        .map_err(|e| format!("task {}: {e}", t.id))?;
        let learned = learned_start(model, &t.problem, solver, &options, offline.objective)
            .map_err(|e| format!("task {}: {e}", t.id))?;
        let from_optimum = restart(&t.problem, solver, &options, offline.objective, |nlp| {
            super::plan::start_on(&offline.trajectory, &t.problem.name, nlp)
        })
        .map_err(|e| format!("task {}: {e}", t.id))?;
        held_out.push(HeldOut {
            task: t.id,
            offline_status: offline.status.to_string(),
            offline_time: offline.total_time,
            offline_energy: offline.energy,
            offline_violation: offline.kkt.primal_infeasibility,
            online_time: online.total_time,
            online_energy: online.energy,
            online_violation: online.max_violation,
            final_position_error: online.final_position_error,
            query_time_per_step_s: online.query_time_per_step_s,
            offline_inner: Some(offline.iterations_inner),
            offline_wall_s: Some(offline.wall_time_s),
            learned: Some(learned),
            from_optimum: Some(from_optimum),
            offline_objective: Some(offline.objective),
            online_objective: Some(online.objective),
            repair: Some(online.repair.clone()),
            unrepaired_final_position_error: online.unrepaired_final_position_error,
            planning_time_s: Some(online.planning_time_s),
            online_worst_family: online
                .violations
                .iter()
                .filter(|v| v.scaled > 0.0)
                .max_by(|a, b| a.scaled.total_cmp(&b.scaled))
                .map(|v| v.family.label().to_string()),
        });
    }
    let started = crate::suite::utc_now();
    Ok(Evaluation {
        rules: net.rules.len(),
        epochs: model.history.len().saturating_sub(1),
        train_rows: s.train_x.len(),
        test_rows: s.test_x.len(),
        train_rms: rms(net, &s.train_x, &s.train_y),
        test_rms: rms(net, &s.test_x, &s.test_y),
        perturbed_rms: rms(net, &perturbed(&s.test_x, 0.05, 5), &s.test_y),
        training_seconds: model.training_seconds,
        held_out,
        fit_study: super::fit_study::study(model, data)?,
        outputs: super::fit_study::outputs(model, data)?,
        rules_cap: model.settings.max_rules,
        dataset_timing: None,
        dataset_tasks: None,
        machine: Machine::current(),
        date: started,
        commit: crate::suite::current_commit(),
    })
}

/// `problem` solved by `solver` from the model's plan.
fn learned_start(
    model: &Model,
    problem: &crate::ocp::Problem,
    solver: SolverName,
    options: &SolveOptions,
    file_objective: f64,
) -> Result<LearnedStart, String> {
    restart(problem, solver, options, file_objective, |nlp| {
        super::plan::learned_guess(model, nlp)
    })
}

/// `problem` solved by `solver` from the start `start` gives its
/// transcription.
fn restart(
    problem: &crate::ocp::Problem,
    solver: SolverName,
    options: &SolveOptions,
    file_objective: f64,
    start: impl FnOnce(
        &dyn crate::transcription::Transcription,
    ) -> Result<crate::warm::WarmStart, String>,
) -> Result<LearnedStart, String> {
    let nlp = crate::transcription::transcribe(problem).map_err(|e| e.to_string())?;
    let guess = start(nlp.as_ref())?;
    let r = crate::solve::solve_from(
        nlp.as_ref(),
        &guess.w,
        guess.multipliers.as_ref(),
        &solver.backend(problem),
        options,
        &mut Silent,
    )
    .map_err(|e| e.to_string())?;
    Ok(LearnedStart {
        status: r.status.to_string(),
        inner: r.iterations_inner,
        wall_s: r.wall_time_s,
        objective_change: (r.objective - file_objective) / file_objective.abs().max(1e-300),
    })
}

pub(super) fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The report's markdown; `command` is how it was generated.
pub fn markdown(e: &Evaluation, model: &Model, command: &str) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# The online planner (NeFuMOP) against the offline optimizer\n"
    );
    let _ = writeln!(
        o,
        "Generated by `{command}` on {}, {} logical cores; {}; commit `{}`. One run.\n",
        e.machine.cpu, e.machine.cores, e.date, e.commit
    );
    let _ = writeln!(
        o,
        "{} rules (subtractive clustering, r_a = {}, {} found, at most {} kept), {} hybrid epochs, \
         {} training rows and {} test rows (every tenth task held out). RMS errors are over the \
         outputs (τ, h) in the unit hypercube of the training data, as the thesis's tables.\n",
        e.rules, model.settings.clustering.radius, model.clusters_found, model.settings.max_rules,
        e.epochs, e.train_rows, e.test_rows
    );
    let _ = writeln!(o, "## RMS errors beside the thesis\n");
    let _ = writeln!(o, "| data | trajbench ({} epochs) | thesis NeFOTC, Tables 5.3/5.4 (10/20 epochs) | thesis NeFuMOP, Tables 6.3/6.4 (20/40 epochs) |", e.epochs);
    let _ = writeln!(o, "|---|---|---|---|");
    let _ = writeln!(
        o,
        "| training (90 %) | {:.3e} | 3.771e-3 | 4.571e-3 (5.91e-3 after 40) |",
        e.train_rms
    );
    let _ = writeln!(
        o,
        "| testing (10 %) | {:.3e} | 1.286e-3 | 2.392e-4 (5.014e-3 after 40) |",
        e.test_rms
    );
    let _ = writeln!(
        o,
        "| testing inputs perturbed by ±5 % | {:.3e} | 2.415e-3 | 6.214e-3 |\n",
        e.perturbed_rms
    );
    let _ = writeln!(
        o,
        "Training took {:.3} s here against the thesis's 213 s (NeFuMOP, 2000 rows) and 117 s (NeFOTC).\n",
        e.training_seconds
    );
    let _ = writeln!(o, "![RMS error per epoch](rms.svg)\n");
    super::fit_study::section(&mut o, e, model);
    let _ = writeln!(
        o,
        "## Held-out tasks: planned online against solved offline\n"
    );
    let _ = writeln!(o, "Each plan is the network's, its end then repaired onto the target at rest (the least change of its accelerations, its steps stretched or shortened by one factor, to the least objective within the limits; docs/formulation.md §5). *Objective* is the plan's over the offline solve's, less one.\n");
    let _ = writeln!(o, "| task | offline status | offline T (s) | offline energy | online T (s) | online energy | objective | online worst violation | final position error (m), repaired / network's | planning (µs) | repair |");
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|---|---|---|");
    for h in &e.held_out {
        let objective = match (h.online_objective, h.offline_objective) {
            (Some(a), Some(b)) => format!("{:+.1} %", 100.0 * (a / b - 1.0)),
            _ => "—".into(),
        };
        let _ = writeln!(
            o,
            "| {} | `{}` | {:.4} | {:.4} | {:.4} | {:.4} | {objective} | {:.2e} | {:.2e} / {} | {} | {} |",
            h.task,
            h.offline_status,
            h.offline_time,
            h.offline_energy,
            h.online_time,
            h.online_energy,
            h.online_violation,
            h.final_position_error,
            h.unrepaired_final_position_error
                .map_or("—".into(), |x| format!("{x:.2e}")),
            h.planning_time_s.map_or("—".into(), |t| format!("{:.0}", 1e6 * t)),
            h.repair.as_deref().unwrap_or("—"),
        );
    }
    let errs: Vec<f64> = e.held_out.iter().map(|h| h.final_position_error).collect();
    let viol: Vec<f64> = e.held_out.iter().map(|h| h.online_violation).collect();
    let q = median(e.held_out.iter().map(|h| h.query_time_per_step_s).collect());
    let _ = writeln!(o, "\n## The plans against the targets\n");
    let raw: Vec<f64> = e
        .held_out
        .iter()
        .filter_map(|h| h.unrepaired_final_position_error)
        .collect();
    let _ = writeln!(
        o,
        "- Final position (target ≤ 1e-3 m): median error {:.2e} m, worst {:.2e} m; the network's own plans ended a median {:.2e} m away (worst {:.2e} m).",
        median(errs.clone()),
        errs.iter().copied().fold(0.0, f64::max),
        median(raw.clone()),
        raw.iter().copied().fold(0.0, f64::max)
    );
    let _ = writeln!(
        o,
        "- Limits (target: worst scaled violation ≤ 1e-3): median {:.2e}, worst {:.2e}.",
        median(viol.clone()),
        viol.iter().copied().fold(0.0, f64::max)
    );
    let plan_times: Vec<f64> = e
        .held_out
        .iter()
        .filter_map(|h| h.planning_time_s)
        .collect();
    let _ = writeln!(
        o,
        "- Planning time (target: median ≤ 1 ms): median {:.0} µs, worst {:.0} µs per plan, of which a query and one step take a median {:.2} µs.",
        1e6 * median(plan_times.clone()),
        1e6 * plan_times.iter().copied().fold(0.0, f64::max),
        1e6 * q
    );
    let gaps: Vec<f64> = e
        .held_out
        .iter()
        .filter_map(|h| Some(h.online_objective? / h.offline_objective? - 1.0))
        .collect();
    let _ = writeln!(
        o,
        "- Objective (target: within 5 % of the offline optimum): median {:+.1} %, from {:+.1} % to {:+.1} %. The repair scales every step of a plan by one factor until its limits hold, then to its least objective within them; what is left is the shape of the network's plan.",
        100.0 * median(gaps.clone()),
        100.0 * gaps.iter().copied().fold(f64::INFINITY, f64::min),
        100.0 * gaps.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    );
    let ratio = |f: fn(&HeldOut) -> (f64, f64)| {
        median(
            e.held_out
                .iter()
                .map(|h| f(h).0 / f(h).1)
                .filter(|r| r.is_finite())
                .collect(),
        )
    };
    let _ = writeln!(
        o,
        "  Over the offline optima the plans take a median {:.3} times the time and {:.3} times the energy: the network's step lengths, its least fitted output above, set the plan's pace.",
        ratio(|h| (h.online_time, h.offline_time)),
        ratio(|h| (h.online_energy, h.offline_energy))
    );
    learned_section(&mut o, e);
    pipeline_section(&mut o, e);
    o
}

/// The pipeline's own times: the dataset's (from its run file) and the
/// training's.
fn pipeline_section(o: &mut String, e: &Evaluation) {
    let _ = writeln!(o, "\n## The pipeline's times\n");
    match &e.dataset_timing {
        Some(t) => {
            let _ = writeln!(
                o,
                "- The dataset{} (target for 100 tasks: ≤ 5 s on 2 cores): {:.2} s on {} threads, {} with {} logical cores, {}, commit `{}`; one run, from the dataset's run file.",
                e.dataset_tasks.map_or(String::new(), |n| format!(" of {n} tasks")),
                t.wall_s, t.threads, t.cpu, t.cores, t.date, t.commit
            );
        }
        None => {
            let _ = writeln!(o, "- The dataset: its run file records no time.");
        }
    }
    let walls: Vec<f64> = e.held_out.iter().filter_map(|h| h.offline_wall_s).collect();
    let known = (
        e.dataset_timing.as_ref(),
        e.dataset_tasks.filter(|_| !walls.is_empty()),
    );
    if let (Some(t), Some(n)) = known {
        let each = median(walls);
        let _ = writeln!(
            o,
            "  The held-out tasks' offline solves above took a median {each:.3} s each, so {n} tasks on {} threads take about {:.1} s by that alone: the dataset is as fast as the offline solver.",
            t.threads,
            n as f64 * each / t.threads.max(1) as f64
        );
    }
    let _ = writeln!(
        o,
        "- Training: {:.3} s for {} training rows (one run, above).",
        e.training_seconds, e.train_rows
    );
}

/// A held-out task with its learned start, and the file's guess's inner
/// iterations and wall time.
type LearnedRow<'a> = (&'a HeldOut, &'a LearnedStart, usize, f64);

/// The held-out tasks solved offline from the model's plan against the
/// file's guess.
fn learned_section(o: &mut String, e: &Evaluation) {
    let rows: Vec<LearnedRow<'_>> = e
        .held_out
        .iter()
        .filter_map(|h| Some((h, h.learned.as_ref()?, h.offline_inner?, h.offline_wall_s?)))
        .collect();
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        o,
        "\n## Learned warm starts: the offline solve from the plan
"
    );
    let _ = writeln!(o, "Each held-out task solved offline again, from the model's plan as the initial guess (`solve --guess-from model.json`) instead of the file's `[initial_guess]`, with the least-squares multipliers at the plan's point (from the file's guess they start at zero).\n");
    let _ = writeln!(o, "The last column starts the same solve from the offline optimum itself, its point with the least-squares multipliers there, as a plan's start is made: the fewest inner iterations a learned start could bring, whatever the fit.\n");
    let _ = writeln!(o, "| task | file's guess: inner, wall (s) | plan: status | inner | wall (s) | inner, plan / file | objective change | from the optimum: inner / file |");
    let _ = writeln!(o, "|---|---|---|---|---|---|---|---|");
    for (h, l, inner, wall) in &rows {
        let optimum = h.from_optimum.as_ref().map_or("—".into(), |f| {
            format!(
                "{:.2} (`{}`)",
                f.inner as f64 / (*inner).max(1) as f64,
                f.status
            )
        });
        let _ = writeln!(
            o,
            "| {} | {inner}, {wall:.3} | `{}` | {} | {:.3} | {:.2} | {:+.2e} | {optimum} |",
            h.task,
            l.status,
            l.inner,
            l.wall_s,
            l.inner as f64 / (*inner).max(1) as f64,
            l.objective_change
        );
    }
    let med = |f: &dyn Fn(&LearnedRow<'_>) -> f64| median(rows.iter().map(f).collect());
    let (mi_file, mi_plan) = (med(&|r| r.2 as f64), med(&|r| r.1.inner as f64));
    let _ = writeln!(
        o,
        "\nMedian inner iterations {mi_plan:.0} from the plan against {mi_file:.0} from the file's guess ({:.2} of them); median wall time {:.3} s against {:.3} s; {} of {} converged from the plan.",
        mi_plan / mi_file,
        med(&|r| r.1.wall_s),
        med(&|r| r.3),
        rows.iter().filter(|r| r.1.status == "converged").count(),
        rows.len()
    );
    let floor: Vec<f64> = rows
        .iter()
        .filter_map(|r| Some(r.0.from_optimum.as_ref()?.inner as f64 / r.2.max(1) as f64))
        .collect();
    if !floor.is_empty() {
        let least = median(floor);
        let why = if least < 0.05 {
            "the solve restarts at the optimum at almost no cost, so the iterations from a plan are those that close the plan's distance from the optimum: the plans' quality bounds the gain, not the restart"
        } else {
            "that much of the solve is spent near the optimum whatever the start, so a learned start gains at most the rest"
        };
        let _ = write!(
            o,
            "From the offline optimum itself the median ratio is {least:.2}: {why}."
        );
    }
    closeness(o, &rows);
    let _ = writeln!(
        o,
        "docs/online-fit.md records the same solves started at higher first penalties."
    );
}

/// The plan's objective gap, within which a learned start is called close.
const CLOSE_GAP: f64 = 0.05;

/// How the gain follows the plan's distance from its optimum: the median
/// ratio of inner iterations over the tasks whose plan is within
/// [`CLOSE_GAP`] of the offline objective, and over the others.
fn closeness(o: &mut String, rows: &[LearnedRow<'_>]) {
    let gap = |h: &HeldOut| Some((h.online_objective? / h.offline_objective? - 1.0).abs());
    let ratio = |r: &LearnedRow<'_>| r.1.inner as f64 / r.2.max(1) as f64;
    let (close, far): (Vec<&LearnedRow<'_>>, Vec<&LearnedRow<'_>>) = rows
        .iter()
        .filter(|r| gap(r.0).is_some())
        .partition(|r| gap(r.0).is_some_and(|g| g <= CLOSE_GAP));
    if close.is_empty() || far.is_empty() {
        return;
    }
    let (a, b) = (
        median(close.iter().map(|r| ratio(r)).collect()),
        median(far.iter().map(|r| ratio(r)).collect()),
    );
    let _ = write!(
        o,
        "\nOn the {} tasks whose plan's objective is within {:.0} % of the offline optimum the median ratio is {a:.2}; on the other {} it is {b:.2}.",
        close.len(),
        100.0 * CLOSE_GAP,
        far.len()
    );
    if a < b {
        let _ = write!(
            o,
            " The gain follows how close the plan is to the optimum, so it is bounded by the fit and the repair above, not by the solve."
        );
    }
    let _ = writeln!(o);
}

/// Training and test RMS against the epoch (log scale).
pub fn rms_figure(model: &Model) -> Result<String, String> {
    use crate::report::plot::{render, Panel, Series, COLORS};
    let pts = |f: fn(&super::train::Epoch) -> f64| {
        model
            .history
            .iter()
            .map(|e| (e.epoch as f64, f(e)))
            .collect()
    };
    let panel = Panel {
        series: vec![
            Series::new("training", COLORS[0], pts(|e| e.train_rms)),
            Series::new("testing", COLORS[1], pts(|e| e.test_rms)),
        ],
        ..Panel::new(
            "NeFuMOP: RMS error per epoch",
            "epoch",
            "RMS error (unit outputs)",
        )
        .log_y()
    };
    render(&[panel], (1, 1), (640, 400))
}
