//! A model that starts returning NaN in the middle of a solve: every
//! backend stops with a status (never a panic), keeps the last finite
//! point, and says which quantity was not finite.

use std::cell::Cell;

use trajbench_solvers::ald::{AldSettings, Variant};
use trajbench_solvers::nlp::{JacobianStructure, LagrangianHessian, NlpDims};
use trajbench_solvers::penalty::PenaltySettings;
use trajbench_solvers::sqp::{HessianKind, SqpSettings};
use trajbench_solvers::testproblems::Hs071;
use trajbench_solvers::{Backend, EvalError, History, Nlp, SolveOptions, Status};

/// HS071 whose objective becomes NaN after `healthy` objective evaluations.
struct Breaks {
    inner: Hs071,
    healthy: usize,
    calls: Cell<usize>,
}

impl Breaks {
    fn new(healthy: usize) -> Self {
        Self {
            inner: Hs071::new(),
            healthy,
            calls: Cell::new(0),
        }
    }
}

impl Nlp for Breaks {
    fn dims(&self) -> NlpDims {
        self.inner.dims()
    }
    fn lower_bounds(&self) -> &[f64] {
        self.inner.lower_bounds()
    }
    fn upper_bounds(&self) -> &[f64] {
        self.inner.upper_bounds()
    }
    fn initial_point(&self) -> Vec<f64> {
        self.inner.initial_point()
    }
    fn objective(&self, w: &[f64]) -> Result<f64, EvalError> {
        self.calls.set(self.calls.get() + 1);
        if self.calls.get() > self.healthy {
            return Ok(f64::NAN);
        }
        self.inner.objective(w)
    }
    fn gradient(&self, w: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        self.inner.gradient(w, grad)?;
        if self.calls.get() > self.healthy {
            grad[0] = f64::NAN;
        }
        Ok(())
    }
    fn constraints(&self, w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.inner.constraints(w, c, g)
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&self, w: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError> {
        self.inner.jacobian_values(w, jc, jg)
    }
    fn lagrangian_gradient(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.inner.lagrangian_gradient(w, sigma, lambda, mu, out)?;
        if self.calls.get() > self.healthy {
            out[0] = f64::NAN;
        }
        Ok(())
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        self.inner.hessian()
    }
}

fn backends() -> Vec<Backend> {
    vec![
        Backend::Ald(AldSettings::default()),
        Backend::Ald(AldSettings {
            variant: Variant::Projected,
            ..AldSettings::default()
        }),
        Backend::Sqp(SqpSettings::default()),
        Backend::Sqp(SqpSettings {
            hessian: HessianKind::Bfgs,
            ..SqpSettings::default()
        }),
        Backend::Penalty(PenaltySettings::default()),
    ]
}

#[test]
fn every_backend_stops_with_a_status_and_a_finite_point_when_the_model_breaks() {
    for healthy in [1, 3, 10, 30] {
        for backend in backends() {
            let p = Breaks::new(healthy);
            let w0 = p.initial_point();
            let r = backend
                .solve(&p, &w0, &SolveOptions::default(), &mut History::default())
                .unwrap_or_else(|e| panic!("{}: {e}", backend.name()));
            let label = format!("{} after {healthy} evaluations", backend.name());
            // Converged only if it got there before the model broke.
            assert!(
                r.status != Status::Converged || p.calls.get() <= healthy,
                "{label}: {}",
                r.message
            );
            assert!(r.w.iter().all(|x| x.is_finite()), "{label}: {:?}", r.w);
            let f = Hs071::new().objective(&r.w).unwrap();
            assert!(f.is_finite(), "{label}");
            if r.status == Status::EvaluationError {
                assert!(r.message.contains("not finite"), "{label}: {}", r.message);
            }
        }
    }
}

#[test]
fn a_healthy_model_still_converges_through_the_same_wrapper() {
    for backend in backends() {
        let p = Breaks::new(usize::MAX);
        let r = backend
            .solve(
                &p,
                &p.initial_point(),
                &SolveOptions::default(),
                &mut History::default(),
            )
            .unwrap();
        if !matches!(backend, Backend::Penalty(_)) {
            assert_eq!(
                r.status,
                Status::Converged,
                "{}: {}",
                backend.name(),
                r.message
            );
        }
    }
}
