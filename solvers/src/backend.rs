//! One entry point for every backend: the problem is wrapped in the
//! evaluation-counting [`Counted`], the backend runs, and the counts and
//! evaluation time are filled into its result.

use serde::{Deserialize, Serialize};

use crate::ald::AldSettings;
use crate::counting::Counted;
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::SolveOptions;
use crate::penalty::PenaltySettings;
use crate::result::{Phase, SolveResult};
use crate::sqp::SqpSettings;

/// Which backend to run, with its settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The hand-written augmented Lagrangian (FORMULATION §4.1).
    Ald(AldSettings),
    /// Line-search SQP with Clarabel QPs (FORMULATION §4.3).
    Sqp(SqpSettings),
    /// Quadratic penalty on argmin's L-BFGS (FORMULATION §4.2).
    Penalty(PenaltySettings),
}

impl Backend {
    /// The backend's name as the CLI and reports spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Ald(_) => "ald",
            Backend::Sqp(_) => "sqp",
            Backend::Penalty(_) => "penalty",
        }
    }

    /// Solves `nlp` from `w0`. `Err` only for invalid settings or inputs;
    /// how the solve ended is the result's status.
    pub fn solve(
        &self,
        nlp: &dyn Nlp,
        w0: &[f64],
        options: &SolveOptions,
        observer: &mut dyn Observer,
    ) -> Result<SolveResult, String> {
        let counted = Counted::new(nlp);
        let mut result = match self {
            Backend::Ald(s) => crate::ald::solve(&counted, w0, s, options, observer)?,
            Backend::Sqp(s) => crate::sqp::solve(&counted, w0, s, options, observer)?,
            Backend::Penalty(s) => crate::penalty::solve(&counted, w0, s, options, observer)?,
        };
        result.evaluations = counted.counts();
        result.timings.add(Phase::Evaluation, counted.eval_time());
        Ok(result)
    }
}
