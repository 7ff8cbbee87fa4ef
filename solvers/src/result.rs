//! What every backend returns: a [`Status`] saying how the solve ended, the
//! final point with its multipliers, and the record of how it got there.

use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

/// How a solve ended. A backend that stops early still returns its best
/// point; the status says why it stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Every KKT residual (primal infeasibility, stationarity,
    /// complementarity, dual infeasibility) within its tolerance, as the
    /// common evaluator judges it ([`crate::KktResiduals::is_converged`]).
    Converged,
    /// The iteration limit was reached.
    MaxIterations,
    /// The wall-time limit was reached.
    MaxTime,
    /// The backend stopped at evidence of local infeasibility: a
    /// stationary point of the violation, the violation above the
    /// tolerance ([`crate::infeasibility`]; IPOPT by its own test).
    Infeasible,
    /// The backend could make no further progress.
    InsufficientProgress,
    /// A linear-algebra or subproblem failure.
    NumericalError,
    /// An evaluation of the problem failed (non-finite value, model error).
    EvaluationError,
}

impl Status {
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::MaxIterations => "max_iterations",
            Status::MaxTime => "max_time",
            Status::Infeasible => "infeasible",
            Status::InsufficientProgress => "insufficient_progress",
            Status::NumericalError => "numerical_error",
            Status::EvaluationError => "evaluation_error",
        }
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Multipliers of `c = 0` (`lambda`), `g ≤ 0` (`mu ≥ 0`) and of the lower
/// and upper bounds (`z_lo, z_hi ≥ 0`), with the sign convention of
/// docs/formulation.md §2.5: `∇f + J_cᵀλ + J_gᵀμ − z_lo + z_hi = 0`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Multipliers {
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    pub z_lo: Vec<f64>,
    pub z_hi: Vec<f64>,
}

impl Multipliers {
    /// All-zero multipliers for the given sizes.
    pub fn zeros(n_vars: usize, n_eq: usize, n_ineq: usize) -> Self {
        Self {
            lambda: vec![0.0; n_eq],
            mu: vec![0.0; n_ineq],
            z_lo: vec![0.0; n_vars],
            z_hi: vec![0.0; n_vars],
        }
    }

    /// `‖(λ, μ)‖_∞`: the largest multiplier of a constraint row.
    pub fn constraint_norm(&self) -> f64 {
        self.lambda
            .iter()
            .chain(&self.mu)
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }

    /// Splits a signed bound multiplier `z` (`z > 0` on an upper bound,
    /// `z < 0` on a lower one, as `∇f + … + z = 0`) into `z_lo, z_hi`.
    pub fn set_bound_multipliers_from_signed(&mut self, z: &[f64]) {
        for (i, &zi) in z.iter().enumerate() {
            self.z_hi[i] = zi.max(0.0);
            self.z_lo[i] = (-zi).max(0.0);
        }
    }
}

/// Iteration counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Iterations {
    /// Outer iterations (multiplier/penalty updates, SQP major iterations).
    pub outer: usize,
    /// Inner iterations (L-BFGS steps, QP solves); equal to `outer` for a
    /// backend without an inner loop.
    pub inner: usize,
    /// Interior-point iterations of the QP solver over all QPs (SQP; 0
    /// for the other backends).
    #[serde(default)]
    pub qp: usize,
}

/// Evaluation counts, kept by [`crate::Counted`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct EvalCounts {
    pub objective: usize,
    pub gradient: usize,
    pub constraints: usize,
    pub jacobian: usize,
    pub lagrangian_gradient: usize,
    pub hessian: usize,
}

impl EvalCounts {
    /// Function evaluations: objective or constraint values.
    pub fn function_evaluations(&self) -> usize {
        self.objective.max(self.constraints)
    }

    /// Gradient evaluations: objective or Lagrangian gradients, Jacobians.
    pub fn gradient_evaluations(&self) -> usize {
        self.gradient + self.lagrangian_gradient + self.jacobian
    }
}

/// The named phases that a solve's time is split into (as Clarabel's timers).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    Setup,
    Evaluation,
    LinearAlgebra,
    QpSolve,
    Total,
}

/// Seconds spent per [`Phase`].
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PhaseTimings {
    pub phases: Vec<(Phase, f64)>,
}

impl PhaseTimings {
    /// Adds `d` to `phase`.
    pub fn add(&mut self, phase: Phase, d: Duration) {
        let s = d.as_secs_f64();
        match self.phases.iter_mut().find(|(p, _)| *p == phase) {
            Some((_, t)) => *t += s,
            None => self.phases.push((phase, s)),
        }
    }

    /// Seconds spent in `phase` (0 if never timed).
    pub fn get(&self, phase: Phase) -> f64 {
        self.phases
            .iter()
            .find(|(p, _)| *p == phase)
            .map_or(0.0, |(_, t)| *t)
    }
}

/// One record of a backend's iteration history. Fields a backend does not
/// have are `None`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Outer iteration number (0-based).
    pub outer: usize,
    /// Inner iterations spent in this outer iteration.
    pub inner: usize,
    /// Objective `f(w)`.
    pub objective: f64,
    /// Scaled primal infeasibility (max of equality, inequality and bound
    /// violations).
    pub primal_infeasibility: f64,
    /// Stationarity as the backend measures it.
    pub stationarity: f64,
    /// Penalty parameter, where the backend has one.
    pub penalty: Option<f64>,
    /// ‖(λ, μ)‖_∞, where the backend has multipliers.
    pub multiplier_norm: Option<f64>,
    /// Step length taken, where the backend has one.
    pub step: Option<f64>,
    /// What the inner solve or subproblem ran into, if anything notable.
    pub note: Option<String>,
    /// The barrier parameter, where the backend has one (IPOPT).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub barrier: Option<f64>,
    /// The step length of the dual variables, where it differs from the
    /// primal `step` (IPOPT).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dual_step: Option<f64>,
    /// Trial points the iteration's line search evaluated, where the
    /// backend reports it per outer iteration (IPOPT).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trials: Option<usize>,
}

/// The outcome of a solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveResult {
    pub status: Status,
    /// A one-line human explanation of the status.
    pub message: String,
    /// The final (best) point.
    pub w: Vec<f64>,
    pub multipliers: Multipliers,
    pub iterations: Iterations,
    pub evaluations: EvalCounts,
    pub timings: PhaseTimings,
    pub history: Vec<IterationRecord>,
}

impl SolveResult {
    /// The result of a finished solve: `timings` holds the total time since
    /// `started` (a backend adds its own phases); the evaluation counts are
    /// filled in by [`crate::Backend::solve`].
    pub fn finished(
        status: Status,
        message: String,
        w: Vec<f64>,
        multipliers: Multipliers,
        iterations: Iterations,
        history: Vec<IterationRecord>,
        started: Instant,
    ) -> Self {
        let mut timings = PhaseTimings::default();
        timings.add(Phase::Total, started.elapsed());
        Self {
            status,
            message,
            w,
            multipliers,
            iterations,
            evaluations: EvalCounts::default(),
            timings,
            history,
        }
    }
}
