//! The common NLP interface (docs/formulation.md §2.4):
//!
//! ```text
//!     min f(w)   s.t.  c(w) = 0,  g(w) ≤ 0,  lo ≤ w ≤ hi
//! ```
//!
//! Structure (dimensions, bounds, sparsity patterns) is asked for once;
//! values are computed at every iterate. Every evaluation returns `Result`.
//! Capabilities that not every problem has (a Lagrangian Hessian) live in a
//! separate trait reached through [`Nlp::hessian`].

use crate::error::EvalError;
use crate::sparse::SparsityPattern;

/// Sizes of an NLP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NlpDims {
    /// Number of decision variables `w`.
    pub n_vars: usize,
    /// Number of equality constraints `c(w) = 0`.
    pub n_eq: usize,
    /// Number of inequality constraints `g(w) ≤ 0`.
    pub n_ineq: usize,
}

/// The sparsity patterns of the constraint Jacobians `J_c = ∂c/∂w`
/// (`n_eq × n_vars`) and `J_g = ∂g/∂w` (`n_ineq × n_vars`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JacobianStructure {
    pub eq: SparsityPattern,
    pub ineq: SparsityPattern,
}

/// A smooth nonlinear program. Bounds may be infinite.
pub trait Nlp {
    /// Dimensions of the problem.
    fn dims(&self) -> NlpDims;

    /// Lower bounds `lo` (length `n_vars`; `-inf` where unbounded).
    fn lower_bounds(&self) -> &[f64];

    /// Upper bounds `hi` (length `n_vars`; `+inf` where unbounded).
    fn upper_bounds(&self) -> &[f64];

    /// A starting point supplied by the problem.
    fn initial_point(&self) -> Vec<f64>;

    /// The objective `f(w)`.
    fn objective(&self, w: &[f64]) -> Result<f64, EvalError>;

    /// The gradient `∇f(w)`, written into `grad` (length `n_vars`).
    fn gradient(&self, w: &[f64], grad: &mut [f64]) -> Result<(), EvalError>;

    /// The constraint values `c(w)` and `g(w)`.
    fn constraints(&self, w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError>;

    /// The equalities `c(w)` alone, with `g` (of the inequalities' length)
    /// as scratch, which the default fills by [`Nlp::constraints`]. The
    /// ALD's projected variant evaluates only `c` at every step of its
    /// Gauss–Newton restorations. A problem whose equalities cost far less
    /// than its inequalities overrides this: in both transcriptions the
    /// equalities (end and via conditions, defects) need the steps' end
    /// states alone, the efforts the inverse dynamics of every step.
    fn equality_constraints(
        &self,
        w: &[f64],
        c: &mut [f64],
        g: &mut [f64],
    ) -> Result<(), EvalError> {
        self.constraints(w, c, g)
    }

    /// Which equalities the ALD's projected variant keeps satisfied at
    /// every iterate by projection (`true`); the others stay in its
    /// augmented Lagrangian. By default all. The thesis's ALDP projects the
    /// end conditions, not the dynamics: a transcription whose equalities
    /// include the dynamics (multiple shooting's defects) marks those
    /// `false`.
    fn projected_equalities(&self) -> Vec<bool> {
        vec![true; self.dims().n_eq]
    }

    /// The Jacobian sparsity patterns (asked for once).
    fn jacobian_structure(&self) -> JacobianStructure;

    /// The Jacobian values in the order of [`Nlp::jacobian_structure`].
    fn jacobian_values(&self, w: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError>;

    /// The gradient of the weighted combination
    /// `σ ∇f(w) + J_c(w)ᵀ λ + J_g(w)ᵀ μ` (an augmented-Lagrangian or merit
    /// gradient). The default forms the Jacobians; a problem with a cheaper
    /// adjoint (single shooting) overrides it.
    fn lagrangian_gradient(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        let s = self.jacobian_structure();
        let mut jc = vec![0.0; s.eq.nnz()];
        let mut jg = vec![0.0; s.ineq.nnz()];
        self.gradient(w, out)?;
        out.iter_mut().for_each(|o| *o *= sigma);
        self.jacobian_values(w, &mut jc, &mut jg)?;
        s.eq.tmul_add(&jc, lambda, out);
        s.ineq.tmul_add(&jg, mu, out);
        Ok(())
    }

    /// The Lagrangian Hessian, if the problem provides one.
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        None
    }
}

/// Second-order information: the Hessian of
/// `L = σ f + λᵀ c + μᵀ g` with respect to `w` (lower triangle).
pub trait LagrangianHessian {
    /// The pattern of the lower triangle (`row ≥ col`), asked for once.
    fn hessian_structure(&self) -> SparsityPattern;

    /// The values in the order of [`LagrangianHessian::hessian_structure`].
    fn hessian_values(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError>;

    /// A positive semidefinite stand-in for the Hessian in the same pattern,
    /// for a problem whose Lagrangian is a sum of element functions
    /// `L = Σ_e ℓ_e(E_e w)` (partially separable): `Σ_e E_eᵀ |∇²ℓ_e| E_e`,
    /// each element Hessian with its eigenvalues replaced by their absolute
    /// values (floored at a small fraction of the largest) — the per-stage
    /// convexification of direct optimal control (acados' `MIRROR`). It keeps
    /// each element's curvature where one global shift would drown the small
    /// curvatures of the others. `Ok(false)` when the problem offers none
    /// (the default); the values are then untouched.
    fn convex_hessian_values(
        &self,
        _w: &[f64],
        _sigma: f64,
        _lambda: &[f64],
        _mu: &[f64],
        _values: &mut [f64],
    ) -> Result<bool, EvalError> {
        Ok(false)
    }
}
