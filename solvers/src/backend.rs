//! One entry point for every backend: the problem is wrapped in the
//! evaluation-counting [`Counted`], the backend runs, and the counts and
//! evaluation time are filled into its result.

use serde::{Deserialize, Serialize};

use crate::ald::AldSettings;
use crate::counting::Counted;
use crate::ipopt::IpoptSettings;
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::SolveOptions;
use crate::penalty::PenaltySettings;
use crate::result::{Multipliers, Phase, SolveResult};
use crate::sqp::SqpSettings;

/// Which backend to run, with its settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The hand-written augmented Lagrangian (docs/formulation.md §4.1).
    Ald(AldSettings),
    /// Line-search SQP with Clarabel QPs (docs/formulation.md §4.3).
    Sqp(SqpSettings),
    /// Quadratic penalty on argmin's L-BFGS (docs/formulation.md §4.2).
    Penalty(PenaltySettings),
    /// IPOPT through its C interface, loaded at run time (docs/formulation.md
    /// §4.4).
    Ipopt(IpoptSettings),
}

impl Backend {
    /// The backend's name as the CLI and reports spell it.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Ald(_) => "ald",
            Backend::Sqp(_) => "sqp",
            Backend::Penalty(_) => "penalty",
            Backend::Ipopt(_) => "ipopt",
        }
    }

    /// The version of the library the backend runs on, where it is not
    /// this crate's own code (IPOPT's, from the loaded library); `None`
    /// for the others, and for IPOPT where the library cannot be loaded.
    pub fn library_version(&self) -> Option<String> {
        match self {
            Backend::Ipopt(_) => crate::ipopt::version().ok().map(|v| format!("IPOPT {v}")),
            _ => None,
        }
    }

    /// These settings with every choice left to the problem made for
    /// `nlp` (the ALD's `inner = "auto"`), so that a record says what ran.
    pub fn resolved(&self, nlp: &dyn Nlp) -> Backend {
        match self {
            Backend::Ald(s) => {
                let mut s = s.clone();
                s.inner = s.inner_direction(nlp);
                Backend::Ald(s)
            }
            // A problem without a Hessian and `exact` asked for is refused
            // when the solve starts; resolved here it stays as given.
            Backend::Ipopt(s) => Backend::Ipopt(
                s.resolved(nlp.hessian().is_some())
                    .unwrap_or_else(|_| s.clone()),
            ),
            other => other.clone(),
        }
    }

    /// The settings for a solve that continues from an earlier solve of a
    /// neighbouring problem by this backend (warm-started from its point
    /// and multipliers; `history` is that solve's): the ALD starts at the
    /// penalty the earlier solve ended with, where its multipliers were
    /// accurate, instead of its schedule's first. From a small penalty
    /// its first subproblems pull a near-optimal start away, and the
    /// schedule then climbs back (on a 9-point front of the serial arm,
    /// the warm solves took 0.10–0.15 s from the schedule's penalty and
    /// 0.02–0.05 s from the earlier solve's). The other backends keep
    /// their settings.
    pub fn continuing(&self, history: &[crate::result::IterationRecord]) -> Backend {
        self.continuing_scaled(history, 1.0)
    }

    /// As [`Backend::continuing`], the penalty multiplied by `factor` (a
    /// refinement to `factor` times as many steps, whose defect rows are
    /// each `1/factor` of the coarse ones: the same penalty on the same
    /// motion).
    pub fn continuing_scaled(
        &self,
        history: &[crate::result::IterationRecord],
        factor: f64,
    ) -> Backend {
        let last = history.last().and_then(|h| h.penalty);
        match (self, last) {
            (Backend::Ald(s), Some(rho)) if rho.is_finite() && rho > 0.0 => {
                let mut s = s.clone();
                let mut changes = s.schedule.take().unwrap_or_default();
                changes.initial_penalty = Some((rho * factor).min(s.max_penalty));
                s.schedule = Some(changes);
                Backend::Ald(s)
            }
            (other, _) => other.clone(),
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
        self.solve_warm(nlp, w0, None, options, observer)
    }

    /// Solves `nlp` from `w0` and, when given, the multipliers `warm` (a warm
    /// start at or near a KKT point: the ALD starts its augmented Lagrangian
    /// and the SQP its Hessian and merit weights from them, IPOPT its
    /// `warm_start_init_point`; the penalty
    /// method, which has no multipliers of its own, ignores them).
    pub fn solve_warm(
        &self,
        nlp: &dyn Nlp,
        w0: &[f64],
        warm: Option<&Multipliers>,
        options: &SolveOptions,
        observer: &mut dyn Observer,
    ) -> Result<SolveResult, String> {
        crate::options::check_warm(nlp, warm)?;
        let counted = Counted::new(nlp);
        let mut result = match self {
            Backend::Ald(s) => crate::ald::solve(&counted, w0, warm, s, options, observer)?,
            Backend::Sqp(s) => crate::sqp::solve(&counted, w0, warm, s, options, observer)?,
            Backend::Penalty(s) => crate::penalty::solve(&counted, w0, s, options, observer)?,
            Backend::Ipopt(s) => crate::ipopt::solve(&counted, w0, warm, s, options, observer)?,
        };
        result.evaluations = counted.counts();
        result.timings.add(Phase::Evaluation, counted.eval_time());
        Ok(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::result::IterationRecord;

    fn ended_at(penalty: Option<f64>) -> Vec<IterationRecord> {
        vec![IterationRecord {
            penalty,
            ..IterationRecord::default()
        }]
    }

    fn initial_penalty(b: &Backend) -> Option<f64> {
        match b {
            Backend::Ald(s) => s.schedule.as_ref().and_then(|c| c.initial_penalty),
            _ => None,
        }
    }

    /// The ALD continues at the earlier solve's final penalty (capped at its
    /// largest), keeping its other schedule changes; without a penalty in
    /// the history, and for the other backends, the settings stay.
    #[test]
    fn a_continuing_ald_starts_at_the_earlier_final_penalty() {
        let s = AldSettings {
            schedule: Some(Box::new(crate::ald::ScheduleChanges {
                penalty_factor: Some(5.0),
                ..Default::default()
            })),
            ..AldSettings::default()
        };
        let ald = Backend::Ald(s.clone());
        let next = ald.continuing(&ended_at(Some(300.0)));
        assert_eq!(initial_penalty(&next), Some(300.0));
        match &next {
            Backend::Ald(n) => {
                assert_eq!(n.schedule.as_ref().unwrap().penalty_factor, Some(5.0));
                assert_eq!(n.variant, s.variant);
            }
            _ => unreachable!(),
        }
        let capped = ald.continuing(&ended_at(Some(1e300)));
        assert_eq!(initial_penalty(&capped), Some(s.max_penalty));
        assert_eq!(ald.continuing(&ended_at(None)), ald);
        assert_eq!(ald.continuing(&ended_at(Some(f64::NAN))), ald);
        assert_eq!(ald.continuing(&[]), ald);
        let sqp = Backend::Sqp(SqpSettings::default());
        assert_eq!(sqp.continuing(&ended_at(Some(300.0))), sqp);
    }
}
