//! The argmin penalty backend on the reference NLPs: it reaches
//! feasibility ≤ 1e-6, or says honestly that it did not; it never panics.

use trajbench_solvers::penalty::PenaltySettings;
use trajbench_solvers::testproblems::all;
use trajbench_solvers::{kkt, Backend, History, SolveOptions, Status};

#[test]
fn the_penalty_method_reports_what_it_reaches_on_the_reference_problems() {
    for p in all() {
        let r = Backend::Penalty(PenaltySettings::default())
            .solve(
                p.nlp(),
                &p.initial_point(),
                &SolveOptions::default(),
                &mut History::default(),
            )
            .unwrap();
        let k = kkt::evaluate(p.nlp(), &r.w, &r.multipliers).unwrap();
        // Honest status: converged exactly when the common evaluator agrees.
        assert_eq!(
            r.status == Status::Converged,
            k.is_converged(&Default::default()),
            "{}: {}",
            p.name(),
            r.message
        );
        // Feasibility: to 1e-6 at the penalty limit on every reference NLP.
        assert!(
            k.primal_infeasibility <= 1e-6,
            "{}: {} ({:?})",
            p.name(),
            k.primal_infeasibility,
            r.status
        );
        let f = p.nlp().objective(&r.w).unwrap();
        assert!(
            (f - p.optimal_objective()).abs() <= 1e-3 * p.optimal_objective().abs().max(1.0),
            "{}: f = {f}",
            p.name()
        );
        // One record per penalty value, with the subproblem's termination.
        assert!(r
            .history
            .iter()
            .all(|h| h.penalty.is_some() && h.note.is_some()));
    }
}
