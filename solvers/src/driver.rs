//! The one loop every iterative backend runs (as argmin's `Executor` runs a
//! solver's `next_iter`): a backend is an iteration state ([`Iterate`]),
//! and the driver ([`drive`]) owns what is the same for all of them — the
//! wall-time limit, the history and the observers, and the stopping rule:
//! an iterate is `converged` exactly when the common KKT evaluator's
//! residuals are all within the tolerances ([`KktResiduals::is_converged`]).
//!
//! Each iteration has two halves around the driver's test. [`Iterate::judge`]
//! brings the solve to its next judged point (the ALD and the penalty
//! method minimize a subproblem there; the SQP judges the point its last
//! step reached) and returns its residuals and record; the driver records
//! it, and stops at convergence, at the deadline or at the backend's
//! iteration limits ([`Iterate::limit`]); otherwise [`Iterate::advance`]
//! moves on (the ALD's multiplier or penalty update, the SQP's step). A
//! backend stops for a reason of its own (a failed evaluation, a failed
//! line search, local infeasibility) by returning a [`Stop`].

use std::time::Instant;

use crate::error::EvalError;
use crate::kkt::{KktResiduals, Tolerances};
use crate::observer::Observer;
use crate::options::{Deadline, SolveOptions};
use crate::result::{IterationRecord, Iterations, Multipliers, PhaseTimings, SolveResult, Status};

/// What the driver keeps for a solve: its clock and deadline, the
/// tolerances of the stopping rule, the iteration counts (each backend
/// counts its own iterations into them) and the history, and the observer
/// (which a backend with inner iterations hands its inner records too).
pub(crate) struct Run<'o> {
    pub started: Instant,
    pub deadline: Deadline,
    pub tolerances: Tolerances,
    pub iterations: Iterations,
    pub history: Vec<IterationRecord>,
    pub observer: &'o mut dyn Observer,
}

impl<'o> Run<'o> {
    /// A run starting now under `options`.
    pub fn new(options: &SolveOptions, observer: &'o mut dyn Observer) -> Self {
        Self {
            started: Instant::now(),
            deadline: Deadline::new(options.max_time),
            tolerances: options.tolerances,
            iterations: Iterations::default(),
            history: Vec::new(),
            observer,
        }
    }

    /// The stopping rule: every KKT residual within its tolerance.
    pub fn converged(&self, kkt: &KktResiduals) -> bool {
        kkt.is_converged(&self.tolerances)
    }
}

/// Why a solve stops, as a backend or the driver decides it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Stop {
    pub status: Status,
    /// What stopped the solve ("the wall-time limit was reached"); empty
    /// for convergence by the iteration itself.
    pub why: String,
    /// Whether the message goes on with the residuals of the point
    /// returned ("…: primal infeasibility 1.2e-7, stationarity 3.0e-9"):
    /// not where there is no judged point to speak of (a failed
    /// evaluation, a start that cannot be used) or where `why` says all.
    pub with_residuals: bool,
}

impl Stop {
    /// A stop whose message ends with the returned point's residuals.
    pub fn judged(status: Status, why: impl Into<String>) -> Self {
        Self {
            status,
            why: why.into(),
            with_residuals: true,
        }
    }

    /// A stop whose message is `why` alone.
    pub fn plain(status: Status, why: impl Into<String>) -> Self {
        Self {
            status,
            why: why.into(),
            with_residuals: false,
        }
    }

    /// A failed evaluation of the problem.
    pub fn evaluation(e: EvalError) -> Self {
        Self::plain(Status::EvaluationError, format!("evaluation failed: {e}"))
    }
}

impl From<EvalError> for Stop {
    fn from(e: EvalError) -> Self {
        Stop::evaluation(e)
    }
}

/// A judged iterate: its residuals by the common evaluator, and the record
/// of the iteration that reached it.
pub(crate) struct Judged {
    pub kkt: KktResiduals,
    pub record: IterationRecord,
    /// How the point was reached if not by the iteration itself (the ALD's
    /// polish: "after 2 polish steps"); said first in a converged message.
    pub via: Option<String>,
    /// Whether the iteration's own work ran out of time (an inner solve
    /// cut short), whether or not the deadline has passed since.
    pub out_of_time: bool,
}

impl Judged {
    /// A point reached by the iteration itself, within its time.
    pub fn new(kkt: KktResiduals, record: IterationRecord) -> Self {
        Self {
            kkt,
            record,
            via: None,
            out_of_time: false,
        }
    }
}

/// What a stopped solve returns.
pub(crate) struct Final {
    pub w: Vec<f64>,
    pub multipliers: Multipliers,
    /// The residuals of the point, as a message states them ("primal
    /// infeasibility …, stationarity …"); unused by a plain stop.
    pub residuals: String,
    /// What the message adds at its end (the ALD's "(at the last polish's
    /// point: …)"); usually empty.
    pub note: String,
}

/// A backend's iteration state (see the module docs).
pub(crate) trait Iterate {
    /// Evaluates the start (the first point the backend needs).
    fn start(&mut self, run: &mut Run) -> Result<(), Stop>;
    /// Brings the solve to its next judged point.
    fn judge(&mut self, run: &mut Run) -> Result<Judged, Stop>;
    /// Why the backend's iteration limits stop the solve after the
    /// judged point just recorded, if they do ("1000 iterations").
    fn limit(&self, iterations: &Iterations) -> Option<String>;
    /// Moves on from a judged point that does not stop the solve.
    fn advance(&mut self, run: &mut Run) -> Result<(), Stop>;
    /// The point, its multipliers and their residuals that the solve
    /// returns, now that it stops.
    fn finish(&mut self) -> Final;
    /// Adds the backend's own phases to the result's timings.
    fn timings(&self, _timings: &mut PhaseTimings) {}
}

/// The residuals as the messages state them.
pub(crate) fn residuals(kkt: &KktResiduals) -> String {
    format!(
        "primal infeasibility {:.2e}, stationarity {:.2e}",
        kkt.primal_infeasibility, kkt.stationarity
    )
}

/// `count` followed by `noun`, plural unless the count is one ("1 outer
/// iteration", "60 outer iterations").
pub(crate) fn counted(count: usize, noun: &str) -> String {
    format!("{count} {noun}{}", if count == 1 { "" } else { "s" })
}

/// Runs `state` to its stop (see the module docs).
pub(crate) fn drive(state: &mut dyn Iterate, mut run: Run) -> SolveResult {
    let stop = iterate(state, &mut run);
    let end = state.finish();
    let message = match (stop.with_residuals, stop.why.is_empty()) {
        (false, _) => format!("{}{}", stop.why, end.note),
        (true, true) => format!("{}{}", end.residuals, end.note),
        (true, false) => format!("{}: {}{}", stop.why, end.residuals, end.note),
    };
    let mut result = SolveResult::finished(
        stop.status,
        message,
        end.w,
        end.multipliers,
        run.iterations,
        run.history,
        run.started,
    );
    state.timings(&mut result.timings);
    result
}

/// The loop of [`drive`], up to the stop.
fn iterate(state: &mut dyn Iterate, run: &mut Run) -> Stop {
    if let Err(stop) = state.start(run) {
        return stop;
    }
    loop {
        let judged = match state.judge(run) {
            Ok(j) => j,
            Err(stop) => return stop,
        };
        run.observer.observe(&judged.record);
        run.history.push(judged.record);
        if run.converged(&judged.kkt) {
            return Stop::judged(Status::Converged, judged.via.unwrap_or_default());
        }
        if judged.out_of_time || run.deadline.passed() {
            return Stop::judged(Status::MaxTime, "the wall-time limit was reached");
        }
        if let Some(why) = state.limit(&run.iterations) {
            return Stop::judged(Status::MaxIterations, why);
        }
        if let Err(stop) = state.advance(run) {
            return stop;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observer::History;

    /// A toy backend: each iteration halves its residuals from 1.
    struct Halving {
        kkt: KktResiduals,
        max_iterations: usize,
        fail_at: Option<usize>,
    }

    impl Iterate for Halving {
        fn start(&mut self, _run: &mut Run) -> Result<(), Stop> {
            Ok(())
        }
        fn judge(&mut self, run: &mut Run) -> Result<Judged, Stop> {
            let record = IterationRecord {
                outer: run.iterations.outer,
                primal_infeasibility: self.kkt.primal_infeasibility,
                stationarity: self.kkt.stationarity,
                ..Default::default()
            };
            run.iterations.outer += 1;
            Ok(Judged::new(self.kkt.clone(), record))
        }
        fn limit(&self, it: &Iterations) -> Option<String> {
            (it.outer >= self.max_iterations).then(|| format!("{} iterations", it.outer))
        }
        fn advance(&mut self, run: &mut Run) -> Result<(), Stop> {
            if self.fail_at == Some(run.iterations.outer) {
                return Err(Stop::plain(Status::NumericalError, "it broke"));
            }
            let k = &mut self.kkt;
            k.primal_infeasibility *= 0.5;
            k.stationarity *= 0.5;
            k.complementarity *= 0.5;
            k.dual_infeasibility *= 0.5;
            Ok(())
        }
        fn finish(&mut self) -> Final {
            Final {
                w: vec![1.0],
                multipliers: Multipliers::zeros(1, 0, 0),
                residuals: residuals(&self.kkt),
                note: String::new(),
            }
        }
    }

    fn halving(max_iterations: usize, fail_at: Option<usize>) -> Halving {
        Halving {
            kkt: KktResiduals {
                primal_infeasibility: 1.0,
                stationarity: 1.0,
                complementarity: 1.0,
                dual_infeasibility: 1.0,
                ..KktResiduals::default()
            },
            max_iterations,
            fail_at,
        }
    }

    fn tolerances() -> Tolerances {
        Tolerances {
            primal: 1e-3,
            stationarity: 1e-3,
            complementarity: 1e-3,
            dual_infeasibility: 1e-3,
        }
    }

    fn run_with(state: &mut Halving, history: &mut History) -> SolveResult {
        let options = SolveOptions {
            tolerances: tolerances(),
            max_time: None,
        };
        drive(state, Run::new(&options, history))
    }

    /// The driver stops at the first iterate within every tolerance
    /// (2⁻¹⁰ < 1e-3 after ten halvings), records and observes each
    /// iterate once, and words the message from the returned point.
    #[test]
    fn the_driver_stops_at_the_first_converged_iterate() {
        let mut history = History::default();
        let r = run_with(&mut halving(100, None), &mut history);
        assert_eq!(r.status, Status::Converged);
        assert_eq!(r.iterations.outer, 11);
        assert_eq!(r.history.len(), 11);
        assert_eq!(history.records, r.history);
        assert_eq!(
            r.message,
            "primal infeasibility 9.77e-4, stationarity 9.77e-4"
        );
    }

    /// The backend's iteration limit, then a stop of its own, end the
    /// solve with their status and say why.
    #[test]
    fn the_backends_limit_and_its_own_stops_end_the_solve() {
        let mut history = History::default();
        let r = run_with(&mut halving(3, None), &mut history);
        assert_eq!(r.status, Status::MaxIterations);
        assert_eq!(
            r.message,
            "3 iterations: primal infeasibility 2.50e-1, stationarity 2.50e-1"
        );
        let r = run_with(&mut halving(100, Some(2)), &mut History::default());
        assert_eq!(r.status, Status::NumericalError);
        assert_eq!(r.message, "it broke");
        assert_eq!(r.history.len(), 2);
    }

    /// One residual above its tolerance keeps the driver going: here the
    /// complementarity never falls, and the limit stops the solve.
    #[test]
    fn an_unmet_complementarity_alone_keeps_the_solve_from_converging() {
        struct Stuck(Halving);
        impl Iterate for Stuck {
            fn start(&mut self, run: &mut Run) -> Result<(), Stop> {
                self.0.start(run)
            }
            fn judge(&mut self, run: &mut Run) -> Result<Judged, Stop> {
                self.0.judge(run)
            }
            fn limit(&self, it: &Iterations) -> Option<String> {
                self.0.limit(it)
            }
            fn advance(&mut self, run: &mut Run) -> Result<(), Stop> {
                self.0.advance(run)?;
                self.0.kkt.complementarity = 1.0;
                Ok(())
            }
            fn finish(&mut self) -> Final {
                self.0.finish()
            }
        }
        let options = SolveOptions {
            tolerances: tolerances(),
            max_time: None,
        };
        let mut history = History::default();
        let r = drive(
            &mut Stuck(halving(20, None)),
            Run::new(&options, &mut history),
        );
        assert_eq!(r.status, Status::MaxIterations);
        assert_eq!(r.iterations.outer, 20);
    }
}
