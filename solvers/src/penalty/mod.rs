//! The penalty method on argmin (docs/formulation.md §4.2): the baseline the thesis
//! argues against (its section 4.3). Each subproblem
//!
//! ```text
//!     min  f(P(w)) + (ρ/2) (‖c(P(w))‖² + ‖max(g(P(w)), 0)‖² + ‖w − P(w)‖²)
//! ```
//!
//! (`P` the projection onto the simple bounds) is minimized by argmin's
//! L-BFGS with a More–Thuente line search, warm
//! started; `ρ` grows geometrically until the primal tolerance or `ρ_max`.
//!
//! The simple bounds are a penalty on the distance to the box, while the
//! model is evaluated at the projected point: argmin's L-BFGS has no
//! bounds; a plain penalty `‖max(lo − w, 0)‖²` lets the model see points
//! outside its domain, where the transcription's objective is unbounded
//! below (negative step lengths make the energy `∝ h·τ² ∝ 1/h³` fall
//! without limit — the first version ended at negative total times); and a
//! smooth map such as `w = lo + (hi − lo)(1 + sin u)/2` would make every
//! bound a flat point where the gradient vanishes.
//!
//! The multipliers for the common KKT evaluator are the first-order
//! estimates `λ = ρc`, `μ = ρ max(g, 0)` with the bound multipliers read
//! off the Lagrangian gradient; the point returned is judged by the
//! least-squares multipliers of the rows at their limit instead where
//! those leave a smaller dual residual. The method stops when the evaluator finds the
//! point converged (all four residuals within the tolerances), when `ρ`
//! reaches `ρ_max` (`infeasible` if the last subproblem was minimized and
//! the point is still not feasible, at a stationary point of the violation,
//! else `insufficient_progress`), or at the iteration or time limit.

pub mod settings;
mod trace;

use std::cell::RefCell;

use argmin::core::observers::ObserverMode;
use argmin::core::{CostFunction, Executor, Gradient, State, TerminationReason, TerminationStatus};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;

pub use settings::PenaltySettings;

use crate::bounds::bound_multipliers;
use crate::driver::{counted, drive, residuals, Final, Iterate, Judged, Run, Stop};
use crate::kkt;
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::SolveOptions;
use crate::result::{IterationRecord, Iterations, Multipliers, SolveResult, Status};

/// Buffers of the penalty function: `c`, `g` and the multipliers `ρc`,
/// `ρ max(g, 0)` handed to the Lagrangian gradient.
struct Scratch {
    c: Vec<f64>,
    g: Vec<f64>,
    yc: Vec<f64>,
    yg: Vec<f64>,
    /// The point projected into the bounds.
    wp: Vec<f64>,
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
                wp: vec![0.0; d.n_vars],
            }),
        }
    }
}

impl CostFunction for PenaltyProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, w: &Self::Param) -> Result<f64, argmin::core::Error> {
        let mut s = self.scratch.borrow_mut();
        let Scratch { c, g, wp, .. } = &mut *s;
        let (lo, hi) = (self.nlp.lower_bounds(), self.nlp.upper_bounds());
        let mut p = 0.0;
        for j in 0..w.len() {
            wp[j] = w[j].clamp(lo[j], hi[j]);
            p += (w[j] - wp[j]).powi(2);
        }
        let f = self.nlp.objective(wp)?;
        self.nlp.constraints(wp, c, g)?;
        p += c.iter().map(|v| v * v).sum::<f64>()
            + g.iter().map(|v| v.max(0.0).powi(2)).sum::<f64>();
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
        let Scratch { c, g, yc, yg, wp } = &mut *s;
        let (lo, hi) = (self.nlp.lower_bounds(), self.nlp.upper_bounds());
        for j in 0..w.len() {
            wp[j] = w[j].clamp(lo[j], hi[j]);
        }
        self.nlp.constraints(wp, c, g)?;
        for i in 0..c.len() {
            yc[i] = self.rho * c[i];
        }
        for i in 0..g.len() {
            yg[i] = self.rho * g[i].max(0.0);
        }
        let mut out = vec![0.0; w.len()];
        self.nlp.lagrangian_gradient(wp, 1.0, yc, yg, &mut out)?;
        for j in 0..w.len() {
            // Beyond a bound the model sees the bound: only the distance
            // term moves the variable.
            if w[j] != wp[j] {
                out[j] = 0.0;
            }
            out[j] += self.rho * (w[j] - wp[j]);
            out[j] /= self.scale;
        }
        Ok(out)
    }
}

/// The point the model sees, `P(w)` (`w` projected into the bounds), and
/// the first-order multiplier estimates there for penalty `ρ`:
/// `λ = ρc(P(w))`, `μ = ρ max(g(P(w)), 0)`, and the bound multipliers read
/// off the Lagrangian gradient at `P(w)` ([`bound_multipliers`]). Not from
/// the distance `w − P(w)`: the model's `f∘P` is flat outside the box, so a
/// subproblem's minimizer sits on an active bound with `w = P(w)`, and the
/// distance says nothing (on HS004 the stationarity stayed at the missing
/// multiplier, 4.0).
fn estimates(nlp: &dyn Nlp, w: &[f64], rho: f64) -> Result<Estimates, crate::EvalError> {
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let wp = project(nlp, w);
    let mut m = Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq);
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(&wp, &mut c, &mut g)?;
    for i in 0..d.n_eq {
        m.lambda[i] = rho * c[i];
    }
    for i in 0..d.n_ineq {
        m.mu[i] = rho * g[i].max(0.0);
    }
    let mut r = vec![0.0; d.n_vars];
    nlp.lagrangian_gradient(&wp, 1.0, &m.lambda, &m.mu, &mut r)?;
    bound_multipliers(&wp, &r, lo, hi, &mut m);
    Ok(Estimates { wp, m, r })
}

/// `w` projected into the bounds: the point the model sees, `P(w)`.
fn project(nlp: &dyn Nlp, w: &[f64]) -> Vec<f64> {
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    (0..w.len()).map(|j| w[j].clamp(lo[j], hi[j])).collect()
}

/// What [`estimates`] gives: the projected point, the multipliers, and the
/// gradient of the Lagrangian at them without the bound multipliers.
struct Estimates {
    wp: Vec<f64>,
    m: Multipliers,
    r: Vec<f64>,
}

/// The point returned and the multipliers the common evaluator judges it
/// by: of the [`estimates`] at it, the first-order multipliers, or the
/// least-squares ones
/// ([`crate::least_squares`]) of the equalities and the inequalities
/// within the primal tolerance of their limit, whichever the rule of
/// convergence accepts, else whichever leaves the smaller dual residual.
/// At `ρ = 1e10` the first-order `λ = ρc` rests on a `c` of round-off
/// size; on the bundled problems the least-squares multipliers lower the
/// stationarity they leave 10–30 times (pkm-line 1.06 → 3.9e-2).
fn judged(
    nlp: &dyn Nlp,
    Estimates {
        wp: point,
        m,
        mut r,
    }: Estimates,
    tol: &crate::kkt::Tolerances,
) -> Result<(Vec<f64>, Multipliers), crate::EvalError> {
    let wp = &point[..];
    let k = kkt::evaluate(nlp, wp, &m)?;
    if k.is_converged(tol) {
        return Ok((point, m));
    }
    let lsq = crate::least_squares::at(nlp, wp, &mut r, tol.primal);
    let dual = |k: &crate::kkt::KktResiduals| {
        k.stationarity
            .max(k.complementarity)
            .max(k.dual_infeasibility)
    };
    let m = match lsq {
        Some((kl, ml)) if kl.is_converged(tol) || dual(&kl) < dual(&k) => ml,
        _ => m,
    };
    Ok((point, m))
}

/// Subproblem restarts with a first step ten times shorter, at most.
const FIRST_STEP_RETRIES: i32 = 4;

/// Solves `nlp` from `w0` by the quadratic penalty method; the point
/// returned is the last iterate projected into the bounds.
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    settings: &PenaltySettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    crate::options::check_start(nlp, w0, options)?;
    line_search().map_err(|e| format!("argmin line search: {e}"))?;
    let run = Run::new(options, observer);
    let mut state = Penalty {
        nlp,
        settings,
        w: w0.to_vec(),
        rho: settings.initial_penalty,
        tolerances: options.tolerances,
        kkt: None,
        stalled: false,
    };
    Ok(drive(&mut state, run))
}

/// argmin's More–Thuente line search with the curvature condition of
/// L-BFGS.
fn line_search() -> Result<MoreThuenteLineSearch<Vec<f64>, Vec<f64>, f64>, argmin::core::Error> {
    MoreThuenteLineSearch::new().with_c(1e-4, 0.9)
}

/// The penalty method's state between subproblems.
struct Penalty<'a> {
    nlp: &'a dyn Nlp,
    settings: &'a PenaltySettings,
    /// The last subproblem's minimizer (not projected into the bounds).
    w: Vec<f64>,
    rho: f64,
    tolerances: crate::kkt::Tolerances,
    /// The judged iterate's residuals (at its first-order multipliers).
    kkt: Option<crate::kkt::KktResiduals>,
    /// Whether the last subproblem made no step at all.
    stalled: bool,
}

impl Penalty<'_> {
    /// Minimizes the penalty function at `ρ` from `w` by argmin's L-BFGS;
    /// returns the iterations and what the subproblem ran into.
    ///
    /// argmin's L-BFGS takes its first step along −∇P with a unit trial
    /// step: with gradients of order 1e4 that leaves the model's domain.
    /// Dividing P by σ = max(1, 100 ‖∇P(w)‖_∞) bounds that first step by
    /// 0.01; L-BFGS is invariant to the scale after its first pair. When
    /// even that first step leaves the model's domain (single shooting at
    /// large N: a small change of every control moves the late samples
    /// far), argmin's line search stops with an error at its first trial
    /// instead of backtracking; the subproblem is then run again with a
    /// first step ten times shorter, up to `FIRST_STEP_RETRIES` times.
    fn subproblem(&mut self, run: &Run) -> Result<(usize, String), Stop> {
        let (nlp, rho) = (self.nlp, self.rho);
        let base_scale = match PenaltyProblem::new(nlp, rho).gradient(&self.w) {
            Ok(g) => g
                .iter()
                .fold(0.0f64, |a, v| a.max(v.abs()))
                .mul_add(100.0, 0.0)
                .max(1.0),
            Err(_) => 1.0,
        };
        let mut attempt = 0;
        let (inner, note) = loop {
            let mut problem = PenaltyProblem::new(nlp, rho);
            problem.scale = base_scale * 10f64.powi(attempt);
            let scale = problem.scale;
            let (inner, note, failed, trace) = self.minimize(problem, run)?;
            let note = format!("{}; {note}", trace.summary(scale));
            self.stalled = failed && trace.iterations() == 0;
            if !self.stalled || attempt == FIRST_STEP_RETRIES || run.deadline.passed() {
                break (inner, note);
            }
            attempt += 1;
        };
        let note = if attempt > 0 {
            format!("{note} (first step shortened {}×)", 10f64.powi(attempt))
        } else {
            note
        };
        Ok((inner, note))
    }

    /// One run of argmin's L-BFGS on `problem` from `w`, which it leaves at
    /// the best point found: its iterations, its termination, whether it
    /// failed (argmin's errors — a line search that finds no descent, a
    /// failed evaluation — end the subproblem, the last good point kept),
    /// and its trace.
    fn minimize(
        &mut self,
        problem: PenaltyProblem<'_>,
        run: &Run,
    ) -> Result<(usize, String, bool, trace::InnerTrace), Stop> {
        let solver = match line_search() {
            Ok(ls) => LBFGS::new(ls, self.settings.lbfgs_memory),
            Err(e) => {
                let why = format!("argmin line search: {e}");
                return Err(Stop::plain(Status::NumericalError, why));
            }
        };
        let start = self.w.clone();
        let trace = trace::InnerTrace::default();
        let max_inner = self.settings.max_inner_iterations;
        let mut executor = Executor::new(problem, solver)
            .configure(|state| state.param(start).max_iters(max_inner))
            .add_observer(trace.clone(), ObserverMode::Always);
        if let Some(left) = run.deadline.remaining() {
            executor = executor.timeout(left);
        }
        Ok(match executor.run() {
            Ok(res) => {
                let state = res.state();
                if let Some(best) = state.get_best_param() {
                    if best.iter().all(|v| v.is_finite()) {
                        self.w.clone_from(best);
                    }
                }
                let (note, exited) = match state.get_termination_status() {
                    TerminationStatus::Terminated(reason) => (
                        format!("{reason}"),
                        matches!(reason, TerminationReason::SolverExit(_)),
                    ),
                    TerminationStatus::NotTerminated => ("not terminated".into(), false),
                };
                // A line search that fails ends L-BFGS as a solver exit.
                (state.get_iter() as usize, note, exited, trace)
            }
            Err(e) => (
                trace.iterations(),
                format!("argmin stopped: {e}"),
                true,
                trace,
            ),
        })
    }
}

impl Iterate for Penalty<'_> {
    fn start(&mut self, _run: &mut Run) -> Result<(), Stop> {
        Ok(())
    }

    fn judge(&mut self, run: &mut Run) -> Result<Judged, Stop> {
        let (nlp, rho) = (self.nlp, self.rho);
        let (inner, note) = self.subproblem(run)?;
        run.iterations.inner += inner;
        // The cheap first-order estimates judge each subproblem; the
        // least-squares ones only the point returned (`finish`): at N = 1000
        // in single shooting their dense factorization at every penalty made
        // the solve 4.6 times as long.
        let e = estimates(nlp, &self.w, rho)?;
        let k = kkt::evaluate(nlp, &e.wp, &e.m)?;
        let m = e.m;
        let record = IterationRecord {
            outer: run.iterations.outer,
            inner,
            objective: k.objective,
            primal_infeasibility: k.primal_infeasibility,
            stationarity: k.stationarity,
            penalty: Some(rho),
            multiplier_norm: Some(m.constraint_norm()),
            step: None,
            note: Some(note),
            ..Default::default()
        };
        run.iterations.outer += 1;
        self.kkt = Some(k.clone());
        Ok(Judged::new(k, record))
    }

    fn limit(&self, iterations: &Iterations) -> Option<String> {
        (iterations.outer >= self.settings.max_outer_iterations)
            .then(|| counted(iterations.outer, "subproblem"))
    }

    fn advance(&mut self, run: &mut Run) -> Result<(), Stop> {
        let settings = self.settings;
        let primal = self
            .kkt
            .as_ref()
            .map_or(f64::INFINITY, |k| k.primal_infeasibility);
        if self.rho >= settings.max_penalty {
            // Infeasible only if the last subproblem was minimized (one that
            // argmin could not even start says nothing about the problem),
            // and only at evidence of it: a stationary point of the
            // violation (`crate::infeasibility`) at the point the model sees.
            let infeasible = !self.stalled
                && primal > run.tolerances.primal
                && crate::infeasibility::is_stationary_violation(
                    self.nlp,
                    &project(self.nlp, &self.w),
                );
            let status = if infeasible {
                Status::Infeasible
            } else {
                Status::InsufficientProgress
            };
            let why = if self.stalled {
                "the last subproblem made no step (argmin's line search failed at its first trial)"
            } else if primal > run.tolerances.primal && !infeasible {
                "the penalty reached its limit at a point whose violation could still fall \
                 (not a stationary point of the violation)"
            } else {
                "the penalty reached its limit"
            };
            return Err(Stop::judged(status, why));
        }
        self.rho = (self.rho * settings.penalty_factor).min(settings.max_penalty);
        Ok(())
    }

    fn finish(&mut self) -> Final {
        let (nlp, d) = (self.nlp, self.nlp.dims());
        let (w, multipliers) = match estimates(nlp, &self.w, self.rho)
            .and_then(|e| judged(nlp, e, &self.tolerances))
        {
            Ok(v) => v,
            Err(_) => (
                self.w.clone(),
                Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq),
            ),
        };
        Final {
            w,
            multipliers,
            residuals: self.kkt.as_ref().map_or_else(String::new, |k| {
                format!("{} at ρ = {:.1e}", residuals(k), self.rho)
            }),
            note: String::new(),
        }
    }
}
