//! The comparison suite: run problem files × backends a number of times,
//! save every run's full record as JSON, and rebuild reports from the saved
//! JSON alone (see [`crate::report`]).
//!
//! A bench folder holds
//! - `manifest.json`: the machine, date, commit, number of runs, backends and
//!   problems ([`Manifest`]);
//! - `problems/<key>.toml`: a copy of each problem file as it was run, so
//!   that the report needs nothing outside the folder;
//! - `runs/<key>/<solver>-<r>.json`: run `r` (1-based) of one backend on one
//!   problem, the record `trajbench solve --json` prints ([`RunOutcome`]);
//!   `runs/<key>/<solver>-i<i>-<r>.json` the same on nearby instance `i ≥ 2`
//!   ([`perturb_start`]) when the bench has more than one instance.

mod machine;
mod run;
mod store;
mod verify;

pub use machine::{utc_now, utc_timestamp, Machine};
pub use run::{
    converged, current_commit, outcome_status, perturb_start, run_bench, BenchError, BenchPlan,
    PlannedProblem, Progress, RunId, START_PERTURBATION,
};
pub use store::{
    load_bench, BenchData, LoadError, Manifest, ProblemEntry, ProblemRuns, RunOutcome, MANIFEST,
};
pub use verify::check_record;

use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use trajbench_solvers::Backend;

use crate::ocp::{Problem, TranscriptionKind};

/// The backends of the suite.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    PartialOrd,
    Ord,
    Hash,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "lowercase")]
pub enum SolverName {
    /// The augmented Lagrangian with L-BFGS and gradient projection.
    Ald,
    /// The same backend's projected variant (the thesis's ALDP): the
    /// problem file's `[solver.ald]` settings with `variant = "projected"`.
    /// Not among the default backends.
    Aldp,
    /// Line-search SQP whose QPs Clarabel solves.
    Sqp,
    /// Quadratic penalty minimized by argmin's L-BFGS (the baseline).
    Penalty,
    /// IPOPT, the field's reference interior-point solver, through its C
    /// library loaded at run time. Not among the default backends: a
    /// machine may not have the library.
    Ipopt,
    /// IPOPT on the problem transcribed by multiple shooting, whatever the
    /// file's `[grid] transcription`: the reference in the transcription
    /// where its Hessian is sparse (the faster one on every bundled
    /// problem), so that one bench can set a backend in the file's
    /// transcription beside IPOPT in both. Only `bench` and `solve` take it.
    #[serde(rename = "ipopt-ms")]
    #[value(name = "ipopt-ms")]
    IpoptMs,
}

impl SolverName {
    /// The three backends (the suite's default), in the report's order.
    pub const ALL: [SolverName; 3] = [SolverName::Ald, SolverName::Sqp, SolverName::Penalty];

    pub fn as_str(self) -> &'static str {
        match self {
            SolverName::Ald => "ald",
            SolverName::Aldp => "aldp",
            SolverName::Sqp => "sqp",
            SolverName::Penalty => "penalty",
            SolverName::Ipopt => "ipopt",
            SolverName::IpoptMs => "ipopt-ms",
        }
    }

    /// Whether the backend can run on this machine: `Err` says why not and
    /// how to make it (IPOPT's library missing). Checked before anything
    /// is solved.
    pub fn available(self) -> Result<(), String> {
        match self {
            SolverName::Ipopt | SolverName::IpoptMs => trajbench_solvers::ipopt::available()
                .map_err(|e| format!("the ipopt backend cannot run: {e}")),
            _ => Ok(()),
        }
    }

    /// The version of the library the backend runs on, where it is not
    /// trajbench's own code (IPOPT's; `None` for the others).
    pub fn library_version(self) -> Option<String> {
        match self {
            SolverName::Ipopt | SolverName::IpoptMs => trajbench_solvers::ipopt::version()
                .ok()
                .map(|v| format!("IPOPT {v}")),
            _ => None,
        }
    }

    /// The backend with the settings of the problem file's
    /// `[solver.<name>]` table (`[solver.ald]` for ALDP).
    pub fn backend(self, problem: &Problem) -> Backend {
        match self {
            SolverName::Ald => Backend::Ald(problem.solver.ald.clone()),
            SolverName::Aldp => Backend::Ald(trajbench_solvers::ald::AldSettings {
                variant: trajbench_solvers::ald::Variant::Projected,
                ..problem.solver.ald.clone()
            }),
            SolverName::Sqp => Backend::Sqp(problem.solver.sqp.clone()),
            SolverName::Penalty => Backend::Penalty(problem.solver.penalty.clone()),
            SolverName::Ipopt | SolverName::IpoptMs => Backend::Ipopt(problem.solver.ipopt.clone()),
        }
    }

    /// Whether this is IPOPT, in either transcription: the reference a
    /// report's ratios are read against.
    pub fn is_ipopt(self) -> bool {
        matches!(self, SolverName::Ipopt | SolverName::IpoptMs)
    }

    /// The transcription this backend entry always solves in (`ipopt-ms`'s
    /// multiple shooting); `None`: the problem file's.
    pub fn transcription(self) -> Option<TranscriptionKind> {
        match self {
            SolverName::IpoptMs => Some(TranscriptionKind::MultipleShooting),
            _ => None,
        }
    }

    /// The problem this backend entry solves: `problem` itself, or the
    /// same problem in the entry's own transcription.
    pub fn problem<'p>(self, problem: &'p Problem) -> Cow<'p, Problem> {
        match self.transcription() {
            Some(t) if t != problem.grid.transcription => {
                let mut p = problem.clone();
                p.grid.transcription = t;
                Cow::Owned(p)
            }
            _ => Cow::Borrowed(problem),
        }
    }
}

impl std::fmt::Display for SolverName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}
