//! A start from a saved solve (`trajbench solve --warm-start FILE`): the
//! point of the problem's transcription that flies the saved trajectory,
//! and the saved multipliers when the record is of the same problem.
//!
//! The trajectory, not the saved decision vector, carries the point across:
//! its accelerations `v_k` and step lengths `h_k` are the controls of
//! either transcription, and its states `x_k` are those of multiple
//! shooting (single shooting rolls the controls out from the problem's own
//! start). So a record of a single-shooting solve starts a
//! multiple-shooting one and back, and a record of another problem with as
//! many joints and steps (its uniform-grid version, say) starts this one.
//! Multipliers belong to a problem's rows: they are carried over
//! ([`crate::transcription::convert_multipliers`]) only from a record of a
//! problem of the same name whose transcription has as many variables and
//! rows as the record's.

use std::path::{Path, PathBuf};

use trajbench_solvers::Multipliers;

use crate::ocp::guess::Controls;
use crate::ocp::TimeGrid;
use crate::solve::SolveReport;
use crate::suite::RunOutcome;
use crate::trajectory::Trajectory;
use crate::transcription::{convert_multipliers, transcribe, Transcription};

/// The largest relative spread of the saved step lengths that a uniform
/// grid (one step length) takes as one value: the record's own uniform grid
/// gives equal steps up to round-off.
const UNIFORM_SPREAD: f64 = 1e-9;

/// The largest distance of the saved trajectory's first state from the
/// problem's start (rad, rad/s) that is not worth a note: a record of the
/// same start holds it to the digits JSON keeps.
const START_GAP: f64 = 1e-9;

/// Why a record cannot start a solve.
#[derive(Debug, thiserror::Error)]
pub enum WarmStartError {
    #[error("{}: {reason}", path.display())]
    Read { path: PathBuf, reason: String },
    #[error(
        "{}:{line}:{column}: not a solve record (as `trajbench solve --out` writes, or a run file of `trajbench bench`): {message}",
        path.display()
    )]
    Parse {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{} is the record of a run that failed ({error}): it holds no point to start from", path.display())]
    FailedRun { path: PathBuf, error: String },
    #[error("{} cannot start {problem}: {reason}", path.display())]
    Incompatible {
        path: PathBuf,
        problem: String,
        reason: String,
    },
}

/// Reads a solve record: a `SolveReport` as `trajbench solve --out` or
/// `--json` writes it, or a run file of `trajbench bench` (whose failed
/// runs hold no point). A file that is neither is refused with the record's
/// own parse error (the field, line and column), not the run file's.
pub fn load_record(path: &Path) -> Result<SolveReport, WarmStartError> {
    let text = crate::fsio::read_capped(path, crate::fsio::MAX_TEXT_FILE).map_err(|reason| {
        WarmStartError::Read {
            path: path.to_path_buf(),
            reason,
        }
    })?;
    let e = match serde_json::from_str::<SolveReport>(&text) {
        Ok(report) => return Ok(report),
        Err(e) => e,
    };
    if let Ok(RunOutcome::Failed { error }) = serde_json::from_str::<RunOutcome>(&text) {
        return Err(WarmStartError::FailedRun {
            path: path.to_path_buf(),
            error,
        });
    }
    // serde_json's message ends with the position, which the error gives first.
    let message = e.to_string();
    let at = format!(" at line {} column {}", e.line(), e.column());
    Err(WarmStartError::Parse {
        path: path.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message: message.strip_suffix(&at).unwrap_or(&message).to_string(),
    })
}

/// A start for `to` from a saved record (`--warm-start`) or a trained
/// model's plan (`--guess-from`, [`crate::online::plan::learned_guess`]).
#[derive(Debug, Clone)]
pub struct WarmStart {
    /// The point of `to` that flies the saved (or planned) trajectory.
    pub w: Vec<f64>,
    /// The saved multipliers in `to`'s rows, when they could be carried
    /// over (for a plan: the least-squares ones at its point).
    pub multipliers: Option<Multipliers>,
    /// What the user should know of the start: why the multipliers were
    /// not carried over, or that the saved trajectory starts elsewhere than
    /// the problem.
    pub notes: Vec<String>,
}

/// The start for `to` from the record in the file `path`.
pub fn warm_start(path: &Path, to: &dyn Transcription) -> Result<WarmStart, WarmStartError> {
    let record = load_record(path)?;
    start_from(&record, to).map_err(|reason| WarmStartError::Incompatible {
        path: path.to_path_buf(),
        problem: to.problem().name.clone(),
        reason,
    })
}

/// The start for `to` from `record`, or why the record cannot give one.
pub fn start_from(record: &SolveReport, to: &dyn Transcription) -> Result<WarmStart, String> {
    let (w, mut notes) = point_of(&record.trajectory, &record.problem, to)?;
    let multipliers = match saved_multipliers(record, to) {
        Ok(m) => Some(m),
        Err(why) => {
            notes.push(format!("the multipliers start at zero: {why}"));
            None
        }
    };
    Ok(WarmStart {
        w,
        multipliers,
        notes,
    })
}

/// The point of `to` that flies the trajectory `tr` (of the problem named
/// `of`, for messages), with what the user should know of it; or why `tr`
/// cannot give one (sizes, non-finite values, several step lengths for a
/// uniform grid).
pub fn point_of(
    tr: &Trajectory,
    of: &str,
    to: &dyn Transcription,
) -> Result<(Vec<f64>, Vec<String>), String> {
    let problem = to.problem();
    let (n, steps) = (problem.robot.dof(), problem.grid.steps);
    // Each array's own size, so that the message says which one is off.
    let arrays: [(&str, &[Vec<f64>], usize); 3] = [
        ("v", &tr.v, steps),
        ("q", &tr.q, steps + 1),
        ("qd", &tr.qd, steps + 1),
    ];
    for (name, rows, want) in arrays {
        if rows.len() != want {
            return Err(format!(
                "its trajectory ({}) has {} entries in {name}, the problem needs {want} ({steps} steps of {n} joints)",
                of,
                rows.len()
            ));
        }
        if let Some((k, r)) = rows.iter().enumerate().find(|(_, r)| r.len() != n) {
            return Err(format!(
                "its trajectory ({}) has {} joints in {name}[{k}], where the problem has {n} joints",
                of,
                r.len()
            ));
        }
    }
    if tr.h.len() != steps {
        return Err(format!(
            "its trajectory ({}) has {} step lengths h, the problem {steps} steps",
            of,
            tr.h.len()
        ));
    }
    if let Some(bad) =
        tr.v.iter()
            .chain(&tr.q)
            .chain(&tr.qd)
            .flatten()
            .chain(&tr.h)
            .find(|x| !x.is_finite())
    {
        return Err(format!("its trajectory holds a non-finite value ({bad})"));
    }
    if problem.grid.time_grid == TimeGrid::Uniform {
        let (lo, hi) =
            tr.h.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &h| {
                    (a.min(h), b.max(h))
                });
        if hi - lo > UNIFORM_SPREAD * hi.abs() {
            return Err(format!(
                "its step lengths range from {lo:.6e} to {hi:.6e} s, and the problem's uniform grid has one"
            ));
        }
    }
    let controls = Controls {
        v: tr.v.concat(),
        h: tr.h.clone(),
    };
    let states: Vec<f64> =
        tr.q.iter()
            .zip(&tr.qd)
            .flat_map(|(q, qd)| q.iter().chain(qd).copied())
            .collect();
    let w = to.point(&controls, &states);

    let mut notes = Vec::new();
    // Both transcriptions start from the problem's start state, at rest.
    let q_gap = tr.q[0].iter().zip(&problem.task.start).map(|(a, b)| a - b);
    let start_gap = q_gap
        .chain(tr.qd[0].iter().copied())
        .fold(0.0, |g, d| d.abs().max(g));
    if start_gap > START_GAP {
        notes.push(format!(
            "the saved trajectory starts {start_gap:.3e} (rad, rad/s) away from the problem's start state"
        ));
    }
    Ok((w, notes))
}

/// The record's multipliers in `to`'s rows, or why they cannot be carried.
fn saved_multipliers(record: &SolveReport, to: &dyn Transcription) -> Result<Multipliers, String> {
    let problem = to.problem();
    if record.problem != problem.name {
        return Err(format!(
            "the record is of problem {}, not {}",
            record.problem, problem.name
        ));
    }
    let mut same = problem.clone();
    same.grid.transcription = record.transcription;
    let from = transcribe(&same).map_err(|e| e.to_string())?;
    let d = from.dims();
    let m = &record.multipliers;
    let sizes = (
        record.w.len(),
        m.lambda.len(),
        m.mu.len(),
        m.z_lo.len(),
        m.z_hi.len(),
    );
    if sizes != (d.n_vars, d.n_eq, d.n_ineq, d.n_vars, d.n_vars) {
        return Err(format!(
            "the record has {} variables, {} equality and {} inequality rows; this problem's {} transcription has {}, {} and {}",
            sizes.0,
            sizes.1,
            sizes.2,
            record.transcription.label(),
            d.n_vars,
            d.n_eq,
            d.n_ineq
        ));
    }
    convert_multipliers(from.as_ref(), &record.w, m, to).map_err(|e| e.to_string())
}
