//! The penalty method on argmin (FORMULATION §4.2): the baseline the thesis
//! argues against (its §4.3). Each subproblem
//!
//! ```text
//!     min  f + (ρ/2) (‖c‖² + ‖max(g, 0)‖² + ‖max(lo − w, 0)‖² + ‖max(w − hi, 0)‖²)
//! ```
//!
//! is minimized by argmin's L-BFGS with a More–Thuente line search, warm
//! started; `ρ` grows geometrically until the primal tolerance or `ρ_max`.
//!
//! The simple bounds are penalty terms too, not a reparametrization:
//! argmin's L-BFGS has no bounds, and a smooth map such as
//! `w = lo + (hi − lo)(1 + sin u)/2` would make every bound a flat point
//! where the gradient vanishes, and change the conditioning the comparison
//! is about. The multipliers for the common KKT evaluator are the
//! first-order estimates `λ = ρc`, `μ = ρ max(g, 0)`, `z = ρ × bound
//! violation`.

pub mod settings;
mod trace;

use std::cell::RefCell;
use std::time::Instant;

use argmin::core::observers::ObserverMode;
use argmin::core::{CostFunction, Executor, Gradient, State, TerminationStatus};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

pub use settings::PenaltySettings;

use crate::kkt;
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::{Deadline, SolveOptions};
use crate::result::{IterationRecord, Iterations, Multipliers, SolveResult, Status};

/// Buffers of the penalty function: `c`, `g` and the multipliers `ρc`,
/// `ρ max(g, 0)` handed to the Lagrangian gradient.
struct Scratch {
    c: Vec<f64>,
    g: Vec<f64>,
    yc: Vec<f64>,
    yg: Vec<f64>,
}

/// The penalty function of one subproblem, as argmin sees it.
struct PenaltyProblem<'a> {
    nlp: &'a dyn Nlp,
    rho: f64,
    /// The penalty function is divided by this (see [`solve`]).
    scale: f64,
    scratch: RefCell<Scratch>,
}

impl PenaltyProblem<'_> {
    fn new<'a>(nlp: &'a dyn Nlp, rho: f64) -> PenaltyProblem<'a> {
        let d = nlp.dims();
        PenaltyProblem {
            nlp,
            rho,
            scale: 1.0,
            scratch: RefCell::new(Scratch {
                c: vec![0.0; d.n_eq],
                g: vec![0.0; d.n_ineq],
                yc: vec![0.0; d.n_eq],
                yg: vec![0.0; d.n_ineq],
            }),
        }
    }
}

impl CostFunction for PenaltyProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, w: &Self::Param) -> Result<f64, argmin::core::Error> {
        let mut s = self.scratch.borrow_mut();
        let Scratch { c, g, .. } = &mut *s;
        let f = self.nlp.objective(w)?;
        self.nlp.constraints(w, c, g)?;
        let (lo, hi) = (self.nlp.lower_bounds(), self.nlp.upper_bounds());
        let mut p: f64 = c.iter().map(|v| v * v).sum::<f64>()
            + g.iter().map(|v| v.max(0.0).powi(2)).sum::<f64>();
        for j in 0..w.len() {
            p += (lo[j] - w[j]).max(0.0).powi(2) + (w[j] - hi[j]).max(0.0).powi(2);
        }
        let v = (f + 0.5 * self.rho * p) / self.scale;
        if !v.is_finite() {
            return Err(argmin::core::Error::msg(
                "the penalty function is not finite",
            ));
        }
        Ok(v)
    }
}

impl Gradient for PenaltyProblem<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, w: &Self::Param) -> Result<Vec<f64>, argmin::core::Error> {
        let mut s = self.scratch.borrow_mut();
        let Scratch { c, g, yc, yg } = &mut *s;
        self.nlp.constraints(w, c, g)?;
        for i in 0..c.len() {
            yc[i] = self.rho * c[i];
        }
        for i in 0..g.len() {
            yg[i] = self.rho * g[i].max(0.0);
        }
        let mut out = vec![0.0; w.len()];
        self.nlp.lagrangian_gradient(w, 1.0, yc, yg, &mut out)?;
        let (lo, hi) = (self.nlp.lower_bounds(), self.nlp.upper_bounds());
        for j in 0..w.len() {
            out[j] += self.rho * ((w[j] - hi[j]).max(0.0) - (lo[j] - w[j]).max(0.0));
            out[j] /= self.scale;
        }
        Ok(out)
    }
}

/// The first-order multiplier estimates at `w` for penalty `ρ`.
fn estimates(nlp: &dyn Nlp, w: &[f64], rho: f64) -> Result<Multipliers, crate::EvalError> {
    let d = nlp.dims();
    let mut m = Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq);
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g)?;
    for i in 0..d.n_eq {
        m.lambda[i] = rho * c[i];
    }
    for i in 0..d.n_ineq {
        m.mu[i] = rho * g[i].max(0.0);
    }
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    for j in 0..d.n_vars {
        m.z_lo[j] = rho * (lo[j] - w[j]).max(0.0);
        m.z_hi[j] = rho * (w[j] - hi[j]).max(0.0);
    }
    Ok(m)
}

/// Solves `nlp` from `w0` by the quadratic penalty method (the point is not
/// projected: the bounds are penalty terms).
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    settings: &PenaltySettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    crate::options::check_start(nlp, w0, options)?;
    let t0 = Instant::now();
    let d = nlp.dims();
    let tol = options.tolerances;
    let deadline = Deadline::new(options.max_time);
    let mut w = w0.to_vec();
    let mut rho = settings.initial_penalty;
    let mut iterations = Iterations::default();
    let mut history = Vec::new();
    let finish = |status, message, w: &[f64], rho: f64, iterations, history| {
        let m = estimates(nlp, w, rho)
            .unwrap_or_else(|_| Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq));
        SolveResult::finished(status, message, w.to_vec(), m, iterations, history, t0)
    };
    loop {
        // argmin's L-BFGS takes its first step along −∇P with a unit trial
        // step: with gradients of order 1e4 that leaves the model's domain.
        // Dividing P by σ = max(1, 100 ‖∇P(w)‖_∞) bounds that first step by
        // 0.01; L-BFGS is invariant to the scale after its first pair.
        let mut problem = PenaltyProblem::new(nlp, rho);
        problem.scale = match problem.gradient(&w) {
            Ok(g) => g
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()))
                .mul_add(100.0, 0.0)
                .max(1.0),
            Err(_) => 1.0,
        };
        let solver = match MoreThuenteLineSearch::new().with_c(1e-4, 0.9) {
            Ok(ls) => LBFGS::new(ls, settings.lbfgs_memory),
            Err(e) => return Err(format!("argmin line search: {e}")),
        };
        let start = w.clone();
        let scale = problem.scale;
        let trace = trace::InnerTrace::default();
        let mut executor = Executor::new(problem, solver)
            .configure(|state| state.param(start).max_iters(settings.max_inner_iterations))
            .add_observer(trace.clone(), ObserverMode::Always);
        if let Some(left) = deadline.remaining() {
            executor = executor.timeout(left);
        }
        let run = executor.run();
        // argmin's errors (a line search that finds no descent, a failed
        // evaluation) end the subproblem; the last good point is kept.
        let (inner, note) = match run {
            Ok(res) => {
                let state = res.state();
                if let Some(best) = state.get_best_param() {
                    if best.iter().all(|v| v.is_finite()) {
                        w.clone_from(best);
                    }
                }
                let note = match state.get_termination_status() {
                    TerminationStatus::Terminated(reason) => format!("{reason}"),
                    TerminationStatus::NotTerminated => "not terminated".into(),
                };
                (state.get_iter() as usize, note)
            }
            Err(e) => (trace.iterations(), format!("argmin stopped: {e}")),
        };
        let note = format!("{}; {note}", trace.summary(scale));
        iterations.inner += inner;
        let evaluated =
            estimates(nlp, &w, rho).and_then(|m| kkt::evaluate(nlp, &w, &m).map(|k| (m, k)));
        let (m, k) = match evaluated {
            Ok(v) => v,
            Err(e) => {
                let msg = format!("evaluation failed: {e}");
                return Ok(finish(
                    Status::EvaluationError,
                    msg,
                    &w,
                    rho,
                    iterations,
                    history,
                ));
            }
        };
        let record = IterationRecord {
            outer: iterations.outer,
            inner,
            objective: k.objective,
            primal_infeasibility: k.primal_infeasibility,
            stationarity: k.stationarity,
            penalty: Some(rho),
            multiplier_norm: Some(
                m.lambda
                    .iter()
                    .chain(&m.mu)
                    .fold(0.0f64, |a, v| a.max(v.abs())),
            ),
            step: None,
            note: Some(note),
        };
        observer.observe(&record);
        history.push(record);
        iterations.outer += 1;
        let summary = format!(
            "primal infeasibility {:.2e}, stationarity {:.2e} at ρ = {rho:.1e}",
            k.primal_infeasibility, k.stationarity
        );
        if k.is_converged(&tol) {
            return Ok(finish(
                Status::Converged,
                summary,
                &w,
                rho,
                iterations,
                history,
            ));
        }
        if deadline.passed() {
            return Ok(finish(
                Status::MaxTime,
                format!("the wall-time limit was reached: {summary}"),
                &w,
                rho,
                iterations,
                history,
            ));
        }
        if iterations.outer >= settings.max_outer_iterations {
            return Ok(finish(
                Status::MaxIterations,
                format!("{} subproblems: {summary}", iterations.outer),
                &w,
                rho,
                iterations,
                history,
            ));
        }
        if rho >= settings.max_penalty {
            let status = if k.primal_infeasibility > tol.primal {
                Status::Infeasible
            } else {
                Status::InsufficientProgress
            };
            return Ok(finish(
                status,
                format!("the penalty reached its limit: {summary}"),
                &w,
                rho,
                iterations,
                history,
            ));
        }
        rho = (rho * settings.penalty_factor).min(settings.max_penalty);
    }
}
