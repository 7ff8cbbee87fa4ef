//! Running the scaling study: every case × transcription × backend as its
//! own `trajbench solve` child process, so that its peak memory is its own
//! and a run that exceeds its time limit cannot disturb the next. The peak
//! memory is the one the child reports of itself (`SolveReport::peak_memory_mib`, Linux's
//! `VmHWM`): `wait4`'s `ru_maxrss` of a child counts the parent's resident
//! memory from before `exec`.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::{Deserialize, Serialize};

use super::cases::{Case, Sweep};
use crate::ocp::{TimeGrid, TranscriptionKind};
use crate::solve::SolveReport;
use crate::suite::SolverName;
use trajbench_solvers::result::PhaseTimings;

/// A backend and how it is started: from the problem's guess, or by mesh
/// refinement (`solve --refine-from`) along the study's coarser step
/// counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Method {
    pub solver: SolverName,
    pub refined: bool,
}

impl Method {
    /// The method's color in the study's figures: its backend's, darker
    /// when refined.
    pub fn color(self) -> plotters::style::RGBColor {
        let c = crate::report::solver_color(self.solver);
        if self.refined {
            plotters::style::RGBColor(c.0 / 2, c.1 / 2, c.2 / 2)
        } else {
            c
        }
    }

    /// `solver` from the problem's guess.
    pub fn plain(solver: SolverName) -> Self {
        Self {
            solver,
            refined: false,
        }
    }

    /// `solver` by mesh refinement.
    pub fn refined(solver: SolverName) -> Self {
        Self {
            solver,
            refined: true,
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.refined {
            write!(f, "{} (refined)", self.solver)
        } else {
            write!(f, "{}", self.solver)
        }
    }
}

/// One run of the study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScaleRun {
    pub case: String,
    pub sweep: Sweep,
    pub robot: String,
    pub dof: usize,
    pub steps: usize,
    /// The time grid the case set (the grid study's runs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_grid: Option<TimeGrid>,
    pub transcription: TranscriptionKind,
    pub solver: SolverName,
    /// Whether the backend ran by mesh refinement (false in studies saved
    /// before it), and the coarser step counts it solved first (empty where
    /// the study has none coarser than its first: the solve is then the
    /// problem's own).
    #[serde(default)]
    pub refined: bool,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ladder: Vec<usize>,
    /// Decision variables of the NLP.
    pub n_vars: usize,
    /// `converged`, another status of the solve, or `skipped` (the same
    /// backend and transcription ran out of time on a smaller case).
    pub status: String,
    pub wall_time_s: Option<f64>,
    pub iterations_outer: Option<usize>,
    /// Inner steps: QPs (SQP), L-BFGS or Newton steps (ALD), argmin
    /// iterations (penalty).
    pub iterations_inner: Option<usize>,
    /// Clarabel's interior-point iterations over all QPs (SQP only).
    #[serde(default)]
    pub qp_iterations: Option<usize>,
    /// Wall time per inner step.
    pub time_per_iteration_s: Option<f64>,
    /// Peak resident memory of the solving process (MiB).
    pub peak_memory_mib: Option<f64>,
    pub objective: Option<f64>,
    pub message: String,
    /// How many times the solve was run (the median run is the one
    /// recorded); 1 in studies saved before repeats.
    #[serde(default = "one")]
    pub repeats: usize,
    /// How many passes of the study ran this solve (the fastest pass is
    /// the one recorded); 1 in studies saved before passes.
    #[serde(default = "one")]
    pub passes: usize,
    /// Where the solve's time went (QP solves, evaluations, linear
    /// algebra); empty in studies saved before it was recorded.
    #[serde(default)]
    pub timings: PhaseTimings,
}

/// The serde default of counts that older studies did not record.
pub(super) fn one() -> usize {
    1
}

impl ScaleRun {
    pub fn converged(&self) -> bool {
        self.status == "converged"
    }

    /// The backend and how it was started.
    pub fn method(&self) -> Method {
        Method {
            solver: self.solver,
            refined: self.refined,
        }
    }
}

/// The child's standard output and error, and how it ended: `Err` says
/// how it failed (an exit code, or the signal that killed it).
fn run_child(mut cmd: Command) -> Result<(String, String, Result<(), String>), String> {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the solve: {e}"))?;
    let mut out = String::new();
    let mut stdout = child.stdout.take().ok_or("no stdout")?;
    let mut stderr = child.stderr.take().ok_or("no stderr")?;
    let reader = std::thread::spawn(move || {
        let mut e = String::new();
        let _ = stderr.read_to_string(&mut e);
        e
    });
    stdout
        .read_to_string(&mut out)
        .map_err(|e| format!("cannot read the solve's output: {e}"))?;
    let err = reader.join().unwrap_or_default();
    let status = child
        .wait()
        .map_err(|e| format!("cannot wait for the solve: {e}"))?;
    Ok((out, err, ended(status)))
}

/// How a child that did not succeed ended.
fn ended(status: std::process::ExitStatus) -> Result<(), String> {
    use std::os::unix::process::ExitStatusExt;
    match (status.success(), status.code(), status.signal()) {
        (true, _, _) => Ok(()),
        (false, Some(code), _) => Err(format!("the solve exited with code {code}")),
        // What the kernel's out-of-memory killer sends.
        (false, _, Some(9)) => {
            Err("the solve was killed (SIGKILL: out of memory, most likely)".into())
        }
        (false, _, Some(sig)) => Err(format!("the solve was killed by signal {sig}")),
        (false, None, None) => Err("the solve failed".into()),
    }
}

/// A solve shorter than this is repeated (its wall time is mostly noise
/// otherwise: the smallest cases took 0.02 s in one study and 0.04 s in
/// the next, which moved a fitted exponent by 0.1).
pub const SHORT_RUN_S: f64 = 1.0;
/// Runs of a short solve; the one with the median wall time is kept.
pub const SHORT_RUN_REPEATS: usize = 5;

/// A solve, repeated when short: the run `once` makes is kept if it took
/// [`SHORT_RUN_S`] or more (or failed); otherwise `once` runs
/// [`SHORT_RUN_REPEATS`] times in all and the run of median wall time is
/// kept (the iterations and the point are the same every time).
pub fn repeated_if_short(mut once: impl FnMut() -> ScaleRun) -> ScaleRun {
    let first = once();
    if first.wall_time_s.is_none_or(|t| t >= SHORT_RUN_S) {
        return first;
    }
    let mut all = vec![first];
    all.extend((1..SHORT_RUN_REPEATS).map(|_| once()));
    all.sort_by(|a, b| {
        let t = |r: &ScaleRun| r.wall_time_s.unwrap_or(f64::INFINITY);
        t(a).total_cmp(&t(b))
    });
    let mut median = all.swap_remove(SHORT_RUN_REPEATS / 2);
    median.repeats = SHORT_RUN_REPEATS;
    median
}

/// Folds the run `again` of pass `pass` into `kept`, the fastest so far
/// of the same solve: `again` replaces it if it ended the same way (status
/// and iterations: the solves are deterministic) in less wall time. If it
/// ended otherwise — at the time limit on a slower pass, say — `kept`
/// stays and its message says what the pass did.
pub fn keep_fastest(kept: &mut ScaleRun, again: ScaleRun, pass: usize) {
    let same = again.status == kept.status
        && again.iterations_inner == kept.iterations_inner
        && again.iterations_outer == kept.iterations_outer;
    if !same {
        let its = again
            .iterations_inner
            .map_or(String::new(), |n| format!(", {n} inner iterations"));
        kept.message = format!(
            "{}; pass {pass} ended otherwise: {}{its}",
            kept.message, again.status
        );
    } else if again.wall_time_s < kept.wall_time_s {
        let message = std::mem::take(&mut kept.message);
        *kept = ScaleRun { message, ..again };
    }
    kept.passes = pass;
}

/// Solves `file` with `method` in `transcription` once, in a child process
/// of `exe` (the trajbench binary); a refined method along `ladder`, its
/// coarser step counts (none: the problem's own solve).
#[allow(clippy::too_many_arguments)]
pub fn run_one(
    exe: &Path,
    case: &Case,
    file: &Path,
    n_vars: usize,
    transcription: TranscriptionKind,
    method: Method,
    ladder: &[usize],
    max_time: f64,
) -> ScaleRun {
    let mut cmd = Command::new(exe);
    cmd.arg("solve")
        .arg(file)
        .args(["--solver", method.solver.as_str()])
        .args(["--transcription", transcription.label()])
        .args(["--max-time", &max_time.to_string()])
        .arg("--json");
    if !ladder.is_empty() {
        let steps: Vec<String> = ladder.iter().map(|n| n.to_string()).collect();
        cmd.args(["--refine-from", &steps.join(",")]);
    }
    let mut run = blank(case, n_vars, transcription, method, "failed", String::new());
    run.ladder = ladder.to_vec();
    match run_child(cmd) {
        Err(e) => run.message = e,
        Ok((out, err, end)) => match (serde_json::from_str::<SolveReport>(&out), end) {
            (Ok(r), Ok(())) => {
                run.status = r.status.to_string();
                run.wall_time_s = Some(r.wall_time_s);
                run.iterations_outer = Some(r.iterations_outer);
                run.iterations_inner = Some(r.iterations_inner);
                run.time_per_iteration_s =
                    (r.iterations_inner > 0).then(|| r.wall_time_s / r.iterations_inner as f64);
                run.objective = Some(r.objective);
                run.peak_memory_mib = r.peak_memory_mib;
                run.timings = r.timings;
                run.qp_iterations = (r.iterations_qp > 0).then_some(r.iterations_qp);
                run.message = r.message;
            }
            (_, end) => {
                let how = end
                    .err()
                    .unwrap_or_else(|| "the solve printed no report".into());
                run.message = match err.lines().last() {
                    Some(line) => format!("{how}: {line}"),
                    None => how,
                };
            }
        },
    }
    run
}

/// A run not made because the same backend and transcription ran out of
/// time or failed on `smaller` (`why` says which).
pub fn skipped(
    case: &Case,
    n_vars: usize,
    transcription: TranscriptionKind,
    method: Method,
    smaller: &str,
    why: &str,
) -> ScaleRun {
    blank(
        case,
        n_vars,
        transcription,
        method,
        "skipped",
        format!("not run: {why} on {smaller}"),
    )
}

/// Why a run at this size stops the same backend and transcription from
/// running at larger sizes, if it does: it reached the time limit, or its
/// process failed (killed out of memory, say) — a larger N would only
/// fail again, later.
pub fn stops_the_sweep(run: &ScaleRun) -> Option<&'static str> {
    match run.status.as_str() {
        "max_time" => Some("the time limit was reached"),
        "failed" => Some("the solve failed"),
        _ => None,
    }
}

/// A run of `case` with nothing measured yet.
fn blank(
    case: &Case,
    n_vars: usize,
    transcription: TranscriptionKind,
    method: Method,
    status: &str,
    message: String,
) -> ScaleRun {
    ScaleRun {
        case: case.name.clone(),
        sweep: case.sweep,
        robot: case.robot.clone(),
        dof: case.dof,
        steps: case.steps,
        time_grid: case.grid,
        transcription,
        solver: method.solver,
        refined: method.refined,
        ladder: Vec::new(),
        n_vars,
        status: status.into(),
        wall_time_s: None,
        iterations_outer: None,
        iterations_inner: None,
        qp_iterations: None,
        time_per_iteration_s: None,
        peak_memory_mib: None,
        objective: None,
        message,
        timings: PhaseTimings::default(),
        repeats: 1,
        passes: 1,
    }
}

/// The reports' account of the refined methods among `runs` (empty where
/// there are none): what a backend marked *(refined)* did, and from which
/// coarsest grid.
pub fn refinement_note(runs: &[ScaleRun]) -> String {
    if !runs.iter().any(|r| r.refined) {
        return String::new();
    }
    match runs.iter().filter_map(|r| r.ladder.first()).min() {
        Some(from) => format!(
            " A backend marked *(refined)* ran by mesh refinement (`solve --refine-from`): at N steps it solved the same problem on the study's N from {from} up to below N first, each grid started from the one before, its motion and multipliers read in time (docs/formulation.md §3.1); its iterations and wall time are every grid's. At {from} steps and below it solved the problem as it is."
        ),
        None => " A backend marked *(refined)* would run by mesh refinement, but no case had a coarser grid to start from: it solved every problem as it is.".to_string(),
    }
}

/// Where a case's problem file is written.
pub fn case_file(dir: &Path, case: &Case) -> PathBuf {
    dir.join("problems").join(format!("{}.toml", case.name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn measured(status: &str, wall: f64, inner: usize) -> ScaleRun {
        let case = Case {
            name: "pkm-line-uniform-N10".into(),
            sweep: Sweep::Steps,
            robot: "parallel".into(),
            dof: 2,
            steps: 10,
            grid: None,
            text: String::new(),
        };
        let mut r = blank(
            &case,
            68,
            TranscriptionKind::MultipleShooting,
            Method::plain(SolverName::Sqp),
            status,
            "converged".into(),
        );
        r.wall_time_s = Some(wall);
        r.iterations_inner = Some(inner);
        r.iterations_outer = Some(inner);
        r
    }

    /// A later pass replaces the kept run only when it ended the same way,
    /// faster; one that ended otherwise is named in the message.
    #[test]
    fn passes_keep_the_fastest_of_the_runs_that_ended_alike() {
        let mut kept = measured("converged", 2.0, 6);
        keep_fastest(&mut kept, measured("converged", 2.5, 6), 2);
        assert_eq!((kept.wall_time_s, kept.passes), (Some(2.0), 2));
        keep_fastest(&mut kept, measured("converged", 1.5, 6), 3);
        assert_eq!((kept.wall_time_s, kept.passes), (Some(1.5), 3));
        assert_eq!(kept.message, "converged");
        keep_fastest(&mut kept, measured("max_time", 1.0, 4), 4);
        assert_eq!((kept.wall_time_s, kept.passes), (Some(1.5), 4));
        assert_eq!(kept.status, "converged");
        assert_eq!(
            kept.message,
            "converged; pass 4 ended otherwise: max_time, 4 inner iterations"
        );
    }

    /// A child killed by a signal (as the out-of-memory killer kills) is
    /// reported as killed, with what it wrote last, and stops the sweep.
    #[test]
    fn a_killed_child_says_so() {
        let mut cmd = Command::new("sh");
        cmd.args(["-c", "echo working >&2; kill -9 $$"]);
        let (out, err, end) = run_child(cmd).unwrap();
        assert!(out.is_empty());
        assert_eq!(err.trim(), "working");
        let how = end.unwrap_err();
        assert!(how.contains("killed") && how.contains("SIGKILL"), "{how}");
        let mut cmd = Command::new("sh");
        cmd.args(["-c", "exit 3"]);
        assert_eq!(
            run_child(cmd).unwrap().2.unwrap_err(),
            "the solve exited with code 3"
        );
        let mut cmd = Command::new("sh");
        cmd.args(["-c", "true"]);
        assert_eq!(run_child(cmd).unwrap().2, Ok(()));
    }
}
