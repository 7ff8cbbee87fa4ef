//! Settings of the SQP backend (`[solver.sqp]` in a problem file).

use serde::{Deserialize, Serialize};

/// The matrix `B` of the QP subproblems.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HessianKind {
    /// The exact Lagrangian Hessian from the problem, made positive
    /// definite where it is not: near a solution by `H + ρAᵀA` over the
    /// active constraints (the Newton step unchanged), else as
    /// [`SqpSettings::convexification`] says.
    #[default]
    Exact,
    /// A dense BFGS matrix with Powell's damping (always positive definite).
    Bfgs,
}

/// How an exact Hessian that `H + ρAᵀA` cannot make positive definite is
/// convexified.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Convexification {
    /// A blend `H + t(C − H)` of the Hessian with the problem's
    /// element-wise convexification `C`
    /// (`LagrangianHessian::convex_hessian_values`: each stage's Hessian
    /// with its eigenvalues replaced by their absolute values): near a
    /// solution the least `t` of 0.1, 0.25, 0.5, 0.75, 1 with which
    /// `B + ρAᵀA` is positive definite, farther away `t = 1`; shifted by
    /// `δI` only if `C` itself still is not; a shift alone for a problem
    /// that offers none. The default: it keeps the
    /// curvature of every stage, where one shift sized by the largest
    /// curvature makes the small-curvature variables (the step lengths)
    /// move like steepest descent, and it departs from `H` no more than
    /// needed.
    #[default]
    ElementWise,
    /// `H + δI`, the smallest `δ` of a grid three per decade (1e-8 … 1e2
    /// relative to the largest diagonal entry) that makes it positive
    /// definite.
    Shift,
}

/// How the SQP's line search accepts a step length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Globalization {
    /// A filter on (infeasibility, objective) with Wächter & Biegler's
    /// acceptance rules (`filter.rs`); where it rejects every step length
    /// of a line search, the ℓ1 merit search (with its second-order
    /// correction) decides and the filter starts afresh. The default: the
    /// ℓ1 merit rejects steps that lower the objective at the price of
    /// some infeasibility that the next iterations remove (the rollout's
    /// nonlinearity in single shooting), and then crawls at α ≈ 1/8.
    #[default]
    Filter,
    /// The ℓ1 merit `f + ν‖(c, max(g, 0))‖₁` with Armijo backtracking
    /// (non-monotone near a solution).
    Merit,
}

/// Settings of the SQP backend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SqpSettings {
    pub hessian: HessianKind,
    /// How the exact Hessian is convexified far from a solution.
    pub convexification: Convexification,
    /// How a step length is accepted.
    pub globalization: Globalization,
    /// Major iterations at most. 1000 (as SNOPT's major-iteration
    /// limit): on the variable-grid problems the SQP reaches KKT points
    /// only after 200–650 iterations (the far field with the convexified
    /// `B` converges linearly).
    pub max_iterations: usize,
    /// Initial ℓ1 merit penalty `ν` (raised to 2‖y‖_∞ when needed; the
    /// merit decides with `globalization = "merit"` and where the filter
    /// rejects a step).
    pub initial_merit_penalty: f64,
    /// Sufficient-decrease constant of the merit line search.
    pub armijo: f64,
    /// Halvings of one line search at most.
    pub max_backtracks: usize,
    /// Weight of the ℓ1 slacks of the elastic QP.
    pub elastic_penalty: f64,
    /// Clarabel's iteration limit per QP.
    pub qp_max_iterations: u32,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            hessian: HessianKind::Exact,
            convexification: Convexification::ElementWise,
            globalization: Globalization::Filter,
            max_iterations: 1000,
            initial_merit_penalty: 10.0,
            armijo: 1e-4,
            max_backtracks: 30,
            elastic_penalty: 1e4,
            qp_max_iterations: 200,
        }
    }
}

impl SqpSettings {
    /// Checks every setting; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("initial_merit_penalty", self.initial_merit_penalty),
            ("armijo", self.armijo),
            ("elastic_penalty", self.elastic_penalty),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if !(self.armijo < 0.5) {
            return Err(format!("armijo must be below 0.5, got {}", self.armijo));
        }
        for (name, v) in [
            ("max_iterations", self.max_iterations),
            ("max_backtracks", self.max_backtracks),
            ("qp_max_iterations", self.qp_max_iterations as usize),
        ] {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        Ok(())
    }
}
