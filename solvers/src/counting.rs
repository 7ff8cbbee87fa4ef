//! An evaluation-counting wrapper (as argmin's `Problem`): every backend is
//! handed a [`Counted`] so that backends are compared on the same counts and
//! the same evaluation time, measured in one place. It is also the boundary
//! where a non-finite value becomes a typed error
//! ([`EvalError::NonFinite`]), whichever problem produced it.

use std::cell::Cell;
use std::time::{Duration, Instant};

use crate::error::{check_finite, EvalError, Quantity};
use crate::nlp::{JacobianStructure, LagrangianHessian, Nlp, NlpDims};
use crate::result::EvalCounts;
use crate::sparse::SparsityPattern;

/// Wraps an [`Nlp`] and counts (and times) its evaluations.
pub struct Counted<'a> {
    inner: &'a dyn Nlp,
    counts: Cell<EvalCounts>,
    time: Cell<Duration>,
}

impl<'a> Counted<'a> {
    pub fn new(inner: &'a dyn Nlp) -> Self {
        Self {
            inner,
            counts: Cell::new(EvalCounts::default()),
            time: Cell::new(Duration::ZERO),
        }
    }

    /// The evaluations made so far.
    pub fn counts(&self) -> EvalCounts {
        self.counts.get()
    }

    /// Total wall time spent inside the wrapped problem's evaluations.
    pub fn eval_time(&self) -> Duration {
        self.time.get()
    }

    fn timed<T>(&self, bump: impl FnOnce(&mut EvalCounts), f: impl FnOnce() -> T) -> T {
        let mut c = self.counts.get();
        bump(&mut c);
        self.counts.set(c);
        let t0 = Instant::now();
        let out = f();
        self.time.set(self.time.get() + t0.elapsed());
        out
    }
}

impl Nlp for Counted<'_> {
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
        let f = self.timed(|c| c.objective += 1, || self.inner.objective(w))?;
        check_finite(Quantity::Objective, &[f])?;
        Ok(f)
    }
    fn gradient(&self, w: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        self.timed(|c| c.gradient += 1, || self.inner.gradient(w, grad))?;
        check_finite(Quantity::Gradient, grad)
    }
    fn constraints(&self, w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError> {
        self.timed(|k| k.constraints += 1, || self.inner.constraints(w, c, g))?;
        check_finite(Quantity::Equalities, c)?;
        check_finite(Quantity::Inequalities, g)
    }
    fn projected_equalities(&self) -> Vec<bool> {
        self.inner.projected_equalities()
    }
    /// Counted as a constraint evaluation.
    fn equality_constraints(
        &self,
        w: &[f64],
        c: &mut [f64],
        g: &mut [f64],
    ) -> Result<(), EvalError> {
        self.timed(
            |k| k.constraints += 1,
            || self.inner.equality_constraints(w, c, g),
        )?;
        check_finite(Quantity::Equalities, c)
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        self.inner.jacobian_structure()
    }
    fn jacobian_values(&self, w: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError> {
        self.timed(
            |c| c.jacobian += 1,
            || self.inner.jacobian_values(w, jc, jg),
        )?;
        check_finite(Quantity::Jacobian, jc)?;
        check_finite(Quantity::Jacobian, jg)
    }
    fn lagrangian_gradient(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        self.timed(
            |c| c.lagrangian_gradient += 1,
            || self.inner.lagrangian_gradient(w, sigma, lambda, mu, out),
        )?;
        check_finite(Quantity::Gradient, out)
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        self.inner.hessian().map(|_| self as &dyn LagrangianHessian)
    }
}

impl LagrangianHessian for Counted<'_> {
    fn hessian_structure(&self) -> SparsityPattern {
        self.inner
            .hessian()
            .map(|h| h.hessian_structure())
            .unwrap_or_default()
    }
    fn hessian_values(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let h = self
            .inner
            .hessian()
            .ok_or(EvalError::NotProvided(crate::Quantity::Hessian))?;
        self.timed(
            |c| c.hessian += 1,
            || h.hessian_values(w, sigma, lambda, mu, values),
        )?;
        check_finite(Quantity::Hessian, values)
    }
    fn convex_hessian_values(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> Result<bool, EvalError> {
        let h = self
            .inner
            .hessian()
            .ok_or(EvalError::NotProvided(crate::Quantity::Hessian))?;
        let offered = self.timed(
            |c| c.hessian += 1,
            || h.convex_hessian_values(w, sigma, lambda, mu, values),
        )?;
        if offered {
            check_finite(Quantity::Hessian, values)?;
        }
        Ok(offered)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::Hs071;

    #[test]
    fn counts_each_kind_of_evaluation() {
        let p = Hs071::new();
        let c = Counted::new(&p);
        let w = c.initial_point();
        let mut g = vec![0.0; 4];
        c.objective(&w).unwrap();
        c.objective(&w).unwrap();
        c.gradient(&w, &mut g).unwrap();
        c.lagrangian_gradient(&w, 1.0, &[0.0], &[0.0], &mut g)
            .unwrap();
        let k = c.counts();
        assert_eq!(
            (k.objective, k.gradient, k.lagrangian_gradient, k.jacobian),
            (2, 1, 1, 0)
        );
        // The Hessian is passed through, and counted.
        let h = c.hessian().expect("HS071 provides its Hessian");
        let mut v = vec![0.0; h.hessian_structure().nnz()];
        h.hessian_values(&w, 1.0, &[0.0], &[0.0], &mut v).unwrap();
        assert_eq!(c.counts().hessian, 1);
    }
}
