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
        // Honest status, judged by the known solution rather than by the
        // backend's own test: a `converged` point is the optimum (to 1e-5),
        // and one that is not says why it stopped.
        if r.status == Status::Converged {
            for (j, (a, b)) in r.w.iter().zip(p.solution()).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                    "{}: w[{j}] = {a}, w* = {b}",
                    p.name()
                );
            }
        } else {
            assert!(
                matches!(
                    r.status,
                    Status::InsufficientProgress | Status::MaxIterations
                ),
                "{}: {:?}",
                p.name(),
                r.status
            );
            assert!(!r.message.is_empty());
        }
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

/// `min (x − 0.003)²` from `x = 0` on a model defined only for `x < 0.004`
/// (as a rollout that leaves the manipulator's workspace): argmin's first
/// trial step, `−∇P` at unit length, lands at `x = 0.006`, outside, and its
/// line search stops there with an error instead of backtracking. The
/// subproblem must be retried with a shorter first step and reach the
/// minimum — not end every subproblem at the start and call that
/// `infeasible`.
struct NarrowDomain;

impl trajbench_solvers::Nlp for NarrowDomain {
    fn dims(&self) -> trajbench_solvers::NlpDims {
        trajbench_solvers::NlpDims {
            n_vars: 1,
            n_eq: 0,
            n_ineq: 0,
        }
    }
    fn lower_bounds(&self) -> &[f64] {
        &[-1.0]
    }
    fn upper_bounds(&self) -> &[f64] {
        &[1.0]
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, trajbench_solvers::EvalError> {
        if x[0] >= 0.004 {
            return Err(trajbench_solvers::EvalError::Model(format!(
                "x = {} is outside the model's domain",
                x[0]
            )));
        }
        Ok((x[0] - 0.003).powi(2))
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), trajbench_solvers::EvalError> {
        self.objective(x)?;
        g[0] = 2.0 * (x[0] - 0.003);
        Ok(())
    }
    fn constraints(
        &self,
        _x: &[f64],
        _c: &mut [f64],
        _g: &mut [f64],
    ) -> Result<(), trajbench_solvers::EvalError> {
        Ok(())
    }
    fn jacobian_structure(&self) -> trajbench_solvers::JacobianStructure {
        trajbench_solvers::JacobianStructure {
            eq: trajbench_solvers::SparsityPattern::new(0, 1),
            ineq: trajbench_solvers::SparsityPattern::new(0, 1),
        }
    }
    fn jacobian_values(
        &self,
        _x: &[f64],
        _jc: &mut [f64],
        _jg: &mut [f64],
    ) -> Result<(), trajbench_solvers::EvalError> {
        Ok(())
    }
}

#[test]
fn a_first_step_outside_the_models_domain_is_shortened_not_reported_infeasible() {
    use trajbench_solvers::Nlp;
    let r = Backend::Penalty(PenaltySettings::default())
        .solve(
            &NarrowDomain,
            &NarrowDomain.initial_point(),
            &SolveOptions::default(),
            &mut History::default(),
        )
        .unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!((r.w[0] - 0.003).abs() < 1e-6, "{:?}", r.w);
    assert!(
        r.history[0]
            .note
            .as_deref()
            .is_some_and(|n| n.contains("first step shortened")),
        "{:?}",
        r.history[0].note
    );
}
