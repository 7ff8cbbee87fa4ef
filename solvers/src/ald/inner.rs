//! The inner solver: L-BFGS with projection onto the simple bounds
//! (a two-metric projection method in Bertsekas's form). At each iterate
//! the variables held at a bound by the gradient (within
//! `ε = min(ε̄, ‖w − P(w − ∇Φ)‖)`) are fixed; the L-BFGS direction acts on
//! the others; an Armijo backtracking search runs along the projected path
//! `P(w + α d)`, each trial step of an L-BFGS direction the minimizer of a
//! quadratic fitted to `Φ` along it (a Newton direction's is halved). A
//! full step whose predicted change is below `Φ`'s rounding is judged by
//! the projected gradient instead, and a trial that does not move the
//! point ends the search. The
//! initial matrix of the two-loop recursion is diagonal
//! (Jacobi scales), or the factored Hessian of `Φ` (`precond.rs`). With
//! Newton directions, free variables on a bound that the
//! direction would push out are held too (the direction solved again
//! without them), and a full step from a shifted (indefinite) matrix is
//! extended while `Φ` keeps falling. The projected variant also projects
//! the direction onto the equalities' tangent space (its preconditioner
//! restricted to that space) and restores each trial point.

use std::time::{Duration, Instant};

use super::lbfgs::Lbfgs;
use super::merit::{Merit, Point};
use super::newton::{Newton, ShiftScale};
use super::precond::Preconditioner;
use super::settings::AldSettings;
use super::tangent::Tangent;
use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::observer::{InnerRecord, Observer};
use crate::options::Deadline;

/// Solves of one Newton direction at most while predicted rows join its
/// model ([`NewtonInequalities::Predicted`](super::NewtonInequalities::Predicted)).
const PREDICTED_SOLVES: usize = 8;

/// Why an inner solve stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum InnerStop {
    Converged,
    MaxIterations,
    MaxTime,
    /// No step along the projected path gave sufficient decrease.
    LineSearchFailed,
    /// The projected variant could not restore feasibility.
    RestorationFailed,
}

/// The outcome of an inner solve.
#[derive(Debug, Clone)]
pub struct InnerResult {
    pub iterations: usize,
    pub stop: InnerStop,
}

/// Buffers of the inner solver, allocated once per solve.
pub struct Inner {
    lbfgs: Lbfgs,
    d: Vec<f64>,
    q: Vec<f64>,
    s: Vec<f64>,
    y: Vec<f64>,
    pub free: Vec<bool>,
    /// The variables a Newton direction moves (a subset of `free`).
    moved: Vec<bool>,
    /// The held variables' step onto their bounds, zero on `free` (the
    /// Newton direction of the free ones takes it into account).
    held: Vec<f64>,
    trial: Point,
    /// A second trial point (the extended and the corrected steps).
    probe: Point,
    /// The second-order correction of a Newton step (a buffer).
    correction: Vec<f64>,
    /// The Newton direction's workspace, when it is used.
    newton: Option<Newton>,
    /// What the last Newton direction took (assembly and factorization).
    newton_time: Duration,
    /// L-BFGS's Hessian preconditioner, when it is used.
    precond: Option<Preconditioner>,
    /// Whether Newton directions predict the inequalities the step
    /// activates ([`NewtonInequalities::Predicted`](super::NewtonInequalities::Predicted)).
    predict: bool,
    /// Whether the last Newton direction's model differs from the point's
    /// (a prediction added rows).
    predicted: bool,
    /// Whether the direction being computed is the fallback from a
    /// predicted one (the point's model, no new assembly).
    fallback: bool,
    /// Whether `trial`'s gradient is evaluated (the line search judged
    /// the trial by it, [`Inner::judged_by_gradient`]).
    trial_gradient: bool,
}

impl Inner {
    /// `scale`: a typical magnitude of each variable (see [`Lbfgs::set_scales`]).
    pub fn new(n: usize, n_eq: usize, n_ineq: usize, memory: usize, scale: &[f64]) -> Self {
        let mut lbfgs = Lbfgs::new(memory, n);
        lbfgs.set_scales(scale);
        Self {
            lbfgs,
            d: vec![0.0; n],
            q: vec![0.0; n],
            s: vec![0.0; n],
            y: vec![0.0; n],
            free: vec![true; n],
            moved: vec![true; n],
            held: vec![0.0; n],
            trial: Point::new(n, n_eq, n_ineq),
            probe: Point::new(n, n_eq, n_ineq),
            correction: vec![0.0; n],
            newton: None,
            newton_time: Duration::ZERO,
            precond: None,
            predict: false,
            predicted: false,
            fallback: false,
            trial_gradient: false,
        }
    }

    /// Uses Newton directions (where `nlp` provides a Hessian).
    pub fn enable_newton(&mut self, nlp: &dyn Nlp) {
        self.newton = Newton::new(nlp, ShiftScale::Largest);
    }

    /// Newton steps may reuse the Lagrangian's curvature after cut steps
    /// ([`Newton::reuse_curvature`]), up to `limit` in a row.
    pub fn reuse_curvature(&mut self, limit: usize) {
        if let Some(nw) = self.newton.as_mut() {
            nw.reuse_curvature(limit);
        }
    }

    /// Newton directions predict the inequalities their step activates
    /// ([`NewtonInequalities::Predicted`](super::NewtonInequalities::Predicted)).
    pub fn predict_inequalities(&mut self, on: bool) {
        self.predict = on;
    }

    /// Preconditions L-BFGS by the augmented Lagrangian's Hessian, assembled
    /// every `refresh` iterations (where `nlp` provides a Hessian).
    pub fn enable_preconditioner(&mut self, nlp: &dyn Nlp, refresh: usize) {
        self.precond = Preconditioner::new(nlp, refresh);
    }

    /// Whether L-BFGS is preconditioned by the Hessian (which then also
    /// sets the variable scales, [`Preconditioner::update`]).
    pub fn has_preconditioner(&self) -> bool {
        self.precond.is_some()
    }

    /// What the last Hessian assembly and factorization took (a Newton
    /// direction's, or the preconditioner's; zero if none was made).
    pub fn second_order_time(&self) -> Duration {
        let pc = self
            .precond
            .as_ref()
            .map_or(Duration::ZERO, |pc| pc.last_cost());
        pc.max(self.newton_time)
    }

    /// Sets the variable scales of L-BFGS's initial matrix.
    pub fn set_scales(&mut self, scale: &[f64]) {
        self.lbfgs.set_scales(scale);
    }

    /// The step `γ₀` of scaled steepest descent along a gradient whose
    /// largest free entry is `qmax`, from L-BFGS's current variable scales
    /// (read after the preconditioner's update, which may set them).
    fn steepest_step(&self, qmax: f64) -> f64 {
        1e-2 / qmax.max(1e-12) / self.lbfgs.mean_diag()
    }

    /// How near its bound a variable counts as on it, given the
    /// projected-gradient norm `pg` (Bertsekas's `ε`).
    fn bound_tolerance(pg: f64, lo: f64, hi: f64) -> f64 {
        let range = hi - lo;
        pg.min(if range.is_finite() {
            1e-3 * range
        } else {
            1e-3
        })
    }

    /// The Newton direction at `p` into `self.d`; `false` when Newton
    /// directions are not enabled or no shift makes the matrix factor.
    ///
    /// A free variable on its bound (within `ε`) whose Newton step points
    /// out of the box would be clamped by the projection, and the step the
    /// others take would then no longer be the model's minimizer along the
    /// path — the line search backtracks far. Such variables are held where
    /// they are and the direction is solved again on the rest (at most a
    /// few times), as the subspace step of a projected Newton method.
    fn newton_direction(
        &mut self,
        nlp: &dyn Nlp,
        p: &Point,
        merit: &mut Merit,
        pg: f64,
        lo: &[f64],
        hi: &[f64],
    ) -> Result<bool, EvalError> {
        let Some(nw) = self.newton.as_mut() else {
            return Ok(false);
        };
        // The fallback solves the point's model again, already assembled.
        if self.fallback {
            nw.revert_active();
        } else {
            nw.assemble(nlp, p, merit)?;
        }
        let predict = self.predict && !self.fallback;
        self.predicted = false;
        self.moved.copy_from_slice(&self.free);
        for j in 0..p.w.len() {
            self.held[j] = if self.free[j] {
                0.0
            } else {
                held_step(p, j, lo, hi)
            };
        }
        for _ in 0..if predict { PREDICTED_SOLVES } else { 4 } {
            self.d.fill(0.0);
            if !nw.direction(&p.grad, &self.held, &self.moved, &mut self.d) {
                return Ok(false);
            }
            let joined = predict && nw.predict_active(p, &merit.mu, &self.d);
            self.predicted |= joined;
            let mut held = joined;
            for j in 0..p.w.len() {
                if !self.moved[j] {
                    continue;
                }
                let eps = Self::bound_tolerance(pg, lo[j], hi[j]);
                let out = (p.w[j] - lo[j] <= eps && self.d[j] < 0.0)
                    || (hi[j] - p.w[j] <= eps && self.d[j] > 0.0);
                if out {
                    self.moved[j] = false;
                    held = true;
                }
            }
            if !held {
                break;
            }
        }
        // Held free variables stay put (the last solve may have held more).
        for j in 0..p.w.len() {
            if !self.moved[j] {
                self.d[j] = 0.0;
            }
        }
        Ok(true)
    }

    /// Updates the free set at `p` and returns the projected-gradient norm
    /// `‖w − P(w − ∇Φ)‖_∞`.
    pub fn update_free(&mut self, p: &Point, lo: &[f64], hi: &[f64]) -> f64 {
        let n = p.w.len();
        let pg = projected_gradient_norm(p, lo, hi);
        for j in 0..n {
            let eps = Self::bound_tolerance(pg, lo[j], hi[j]);
            let at_lo = p.w[j] - lo[j] <= eps && p.grad[j] > 0.0;
            let at_hi = hi[j] - p.w[j] <= eps && p.grad[j] < 0.0;
            self.free[j] = !(at_lo || at_hi);
        }
        pg
    }

    /// The projected variant's measure: the tangent-projected gradient on
    /// the free variables, the projected gradient on the others.
    pub fn tangent_measure(&mut self, p: &Point, lo: &[f64], hi: &[f64], t: &mut Tangent) -> f64 {
        let n = p.w.len();
        for j in 0..n {
            self.q[j] = if self.free[j] { p.grad[j] } else { 0.0 };
        }
        t.project(&mut self.q, &self.free);
        let mut m: f64 = 0.0;
        for j in 0..n {
            m = m.max(if self.free[j] {
                self.q[j].abs()
            } else {
                (p.w[j] - (p.w[j] - p.grad[j]).clamp(lo[j], hi[j])).abs()
            });
        }
        m
    }

    /// Minimizes `Φ` from `p` (with `Φ`, `∇Φ` evaluated) to the measure
    /// `omega`, handing each accepted step to `observer` as a record of
    /// outer iteration `outer`.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        nlp: &dyn Nlp,
        merit: &mut Merit,
        p: &mut Point,
        omega: f64,
        max_iterations: usize,
        settings: &AldSettings,
        deadline: &Deadline,
        mut tangent: Option<&mut Tangent>,
        restore_tol: f64,
        (outer, observer): (usize, &mut dyn Observer),
    ) -> Result<InnerResult, EvalError> {
        let cx = Context {
            nlp,
            settings,
            deadline,
            restore_tol,
            lo: nlp.lower_bounds(),
            hi: nlp.upper_bounds(),
        };
        self.lbfgs.reset();
        if let Some(nw) = self.newton.as_mut() {
            nw.forget_step();
        }
        if let Some(pc) = self.precond.as_mut() {
            pc.reset();
        }
        let mut it = 0;
        let mut steepest_retry = false;
        loop {
            let stopped = |stop| {
                Ok(InnerResult {
                    iterations: it,
                    stop,
                })
            };
            let (pg, measure) = self.measure(&cx, merit, p, tangent.as_deref_mut())?;
            if measure <= omega {
                return stopped(InnerStop::Converged);
            }
            if it >= max_iterations {
                return stopped(InnerStop::MaxIterations);
            }
            // A Newton iteration is started only if it ends before the
            // limit (Deadline::allows): one costs seconds at thousands of
            // variables.
            let newton_on = self.newton.is_some() && tangent.is_none();
            if deadline.passed() || (newton_on && !deadline.allows(self.newton_time)) {
                return stopped(InnerStop::MaxTime);
            }
            let newton_ok =
                match self.direction(&cx, merit, p, pg, it, newton_on, tangent.as_deref_mut())? {
                    Some(newton_ok) => newton_ok,
                    None => return stopped(InnerStop::LineSearchFailed),
                };
            let mut searched =
                self.line_search(&cx, merit, p, pg, newton_ok, tangent.as_deref_mut());
            // A predicted model whose step the search cuts gives way to
            // the point's model: where the prediction is wrong (the arm's
            // collapsed grids), its steps were cut to 2⁻⁸ for thousands of
            // iterations.
            if newton_ok && self.predicted && searched.is_none_or(|(a, _)| a < 1.0) {
                self.fallback = true;
                let again =
                    self.direction(&cx, merit, p, pg, it, newton_on, tangent.as_deref_mut());
                self.fallback = false;
                let newton_ok = match again? {
                    Some(newton_ok) => newton_ok,
                    None => return stopped(InnerStop::LineSearchFailed),
                };
                searched = self.line_search(&cx, merit, p, pg, newton_ok, tangent.as_deref_mut());
            }
            let Some((alpha, trials)) = searched else {
                if !steepest_retry && !self.lbfgs.is_empty() {
                    steepest_retry = true;
                    self.lbfgs.reset();
                    continue;
                }
                return stopped(if tangent.is_some() {
                    InnerStop::RestorationFailed
                } else {
                    InnerStop::LineSearchFailed
                });
            };
            steepest_retry = false;
            if let Some(nw) = self.newton.as_mut() {
                nw.note_step(newton_ok.then_some(alpha));
            }
            self.take_pair(nlp, merit, p, tangent.as_deref_mut())?;
            observer.observe_inner(&InnerRecord {
                outer,
                iteration: it,
                merit: self.trial.phi,
                measure,
                tolerance: omega,
                step: alpha,
                trials,
                free: self.free.iter().filter(|&&f| f).count(),
            });
            std::mem::swap(p, &mut self.trial);
            it += 1;
        }
    }

    /// The free set at `p` and the inner optimality measure: the projected
    /// gradient's norm, and for the projected variant (its tangent space
    /// refreshed, the tracked multipliers corrected) the tangent measure.
    fn measure(
        &mut self,
        cx: &Context,
        merit: &mut Merit,
        p: &mut Point,
        tangent: Option<&mut Tangent>,
    ) -> Result<(f64, f64), EvalError> {
        let pg = self.update_free(p, cx.lo, cx.hi);
        let measure = match tangent {
            Some(t) => {
                t.refresh(cx.nlp, &p.w, &self.free)?;
                t.track_multipliers(&mut merit.lambda, &p.c, &mut p.phi, &mut p.grad, &self.free);
                self.tangent_measure(p, cx.lo, cx.hi, t)
            }
            None => pg,
        };
        Ok((pg, measure))
    }

    /// The search direction at `p` into `self.d`: Newton's where enabled
    /// and it factors, else L-BFGS's (preconditioned where enabled), on
    /// the free variables, projected onto the tangent space (ALDP); the
    /// held variables step onto their bound. Returns whether it is a
    /// Newton direction, or `None` where not even scaled steepest descent
    /// descends.
    #[allow(clippy::too_many_arguments)]
    fn direction(
        &mut self,
        cx: &Context,
        merit: &mut Merit,
        p: &Point,
        pg: f64,
        it: usize,
        newton_on: bool,
        mut tangent: Option<&mut Tangent>,
    ) -> Result<Option<bool>, EvalError> {
        let (n, lo, hi) = (p.w.len(), cx.lo, cx.hi);
        // Direction: d = −P H P ∇Φ on the free variables.
        let mut qmax: f64 = 0.0;
        for j in 0..n {
            self.q[j] = if self.free[j] { p.grad[j] } else { 0.0 };
            qmax = qmax.max(self.q[j].abs());
        }
        if let Some(t) = tangent.as_deref_mut() {
            t.project(&mut self.q, &self.free);
        }
        // Newton directions when enabled (`enable_newton`).
        let newton_ok = newton_on && {
            let t = Instant::now();
            let ok = self.newton_direction(cx.nlp, p, merit, pg, lo, hi)?;
            // A fallback adds its solve to the iteration's second-order
            // time, which the deadline judges the next iteration by.
            if self.fallback {
                self.newton_time += t.elapsed();
            } else {
                self.newton_time = t.elapsed();
            }
            ok
        };
        if !newton_ok {
            self.quasi_newton_direction(cx, merit, p, it, qmax, tangent.as_deref())?;
        }
        if let Some(t) = tangent {
            t.project(&mut self.d, &self.free);
        }
        // Variables held by the gradient against a bound step onto it
        // (reached at α = 1): a descent step, since the gradient points out.
        for j in 0..n {
            if !self.free[j] {
                self.d[j] = held_step(p, j, lo, hi);
            }
        }
        let slope: f64 = self.d.iter().zip(&p.grad).map(|(d, g)| d * g).sum();
        if !(slope < 0.0) || !slope.is_finite() {
            // Not a descent direction: restart from scaled steepest descent.
            self.lbfgs.reset();
            let gamma0 = self.steepest_step(qmax);
            for j in 0..n {
                self.d[j] = if self.free[j] {
                    -gamma0 * self.q[j]
                } else {
                    held_step(p, j, lo, hi)
                };
            }
            let slope: f64 = self.d.iter().zip(&p.grad).map(|(d, g)| d * g).sum();
            if !(slope < 0.0) {
                return Ok(None);
            }
        }
        Ok(Some(newton_ok))
    }

    /// L-BFGS's direction `−H q` on the free variables into `self.d`, its
    /// initial matrix the Hessian preconditioner's where enabled and
    /// current, else the diagonal scaled to steepest descent's step. The
    /// projected variant's directions live in the tangent space: its
    /// initial matrix is the preconditioner's restricted to it
    /// (`apply_tangent`).
    fn quasi_newton_direction(
        &mut self,
        cx: &Context,
        merit: &mut Merit,
        p: &Point,
        it: usize,
        qmax: f64,
        tangent: Option<&Tangent>,
    ) -> Result<(), EvalError> {
        let preconditioned = match self.precond.as_mut() {
            Some(pc) => {
                pc.update(
                    cx.nlp,
                    p,
                    merit,
                    &self.free,
                    it,
                    &mut self.lbfgs,
                    cx.deadline,
                )? && match tangent.and_then(|t| t.jacobian()) {
                    None => pc.apply(&mut self.lbfgs, &self.q, &mut self.d, &self.free),
                    Some((rows, m)) => {
                        pc.apply_tangent(&mut self.lbfgs, &self.q, &mut self.d, &self.free, rows, m)
                    }
                }
            }
            None => false,
        };
        if !preconditioned {
            let gamma0 = self.steepest_step(qmax);
            self.lbfgs.apply(&self.q, &mut self.d, gamma0);
        }
        for j in 0..p.w.len() {
            self.d[j] = if self.free[j] { -self.d[j] } else { 0.0 };
        }
        Ok(())
    }

    /// Armijo backtracking along the projected path from `p` along
    /// `self.d` (`backtrack`), a full step from a shifted Newton matrix
    /// extended: the accepted step and the trial points it took, the point
    /// in `self.trial`, or `None`. `pg` is `p`'s projected-gradient norm.
    fn line_search(
        &mut self,
        cx: &Context,
        merit: &mut Merit,
        p: &Point,
        pg: f64,
        newton_ok: bool,
        mut tangent: Option<&mut Tangent>,
    ) -> Option<(f64, usize)> {
        let (nlp, settings) = (cx.nlp, cx.settings);
        let mut alpha = 1.0;
        let mut accepted = false;
        let mut corrected = false;
        let mut trials = 0;
        self.trial_gradient = false;
        for _ in 0..settings.max_backtracks {
            trials += 1;
            project_along(&p.w, &self.d, alpha, cx.lo, cx.hi, &mut self.trial.w);
            // A step too short to move the point in floating point ends
            // the search: such a trial passes Armijo's test with equality,
            // and accepting it repeats the iteration unchanged (5 000 times
            // on pkm-line-uniform at N = 1000, to the subproblem's cap).
            if self.trial.w == p.w {
                break;
            }
            let ok = match tangent.as_deref_mut() {
                Some(t) => self.restore_trial(cx, t),
                None => true,
            };
            let evaluated = ok && merit.value(nlp, &mut self.trial).is_ok();
            // The full step may also stay within Φ's rounding error: near
            // a minimizer whose curvature is large (the penalty's ρJᵀJ)
            // the decrease a step can make falls below ε|Φ| before the
            // projected gradient reaches ω, and a test on values alone
            // then backtracks to nothing. The gradient decides there.
            let slack = if alpha == 1.0 {
                rounding_slack(p.phi)
            } else {
                0.0
            };
            if evaluated && sufficient_decrease(p, &self.trial, settings.armijo, slack) {
                accepted = true;
                break;
            }
            if alpha == 1.0
                && evaluated
                && tangent.is_none()
                && self.judged_by_gradient(cx, merit, p, pg)
            {
                accepted = true;
                break;
            }
            if alpha == 1.0 && newton_ok && evaluated && self.corrected(cx, merit, p) {
                accepted = true;
                corrected = true;
                break;
            }
            // Newton directions keep halving: interpolated, their
            // steps were cut shorter and multiple shooting took 1.1–1.9
            // times more iterations (pkm-line-uniform 119 → 172,
            // serial3r-line-uniform 183 → 343).
            alpha = if evaluated && !newton_ok {
                backtrack(p, &self.trial, alpha)
            } else {
                0.5 * alpha
            };
        }
        if !accepted {
            return None;
        }
        // A corrected step is not extended: it is no longer along `d`;
        // nor one that `Φ` could not judge.
        if corrected || self.trial_gradient {
            return Some((alpha, trials + 1));
        }
        // A full step along a direction from a shifted matrix (negative
        // curvature shifted away) may stop short of where Φ keeps
        // falling: extend it, doubling, while it does.
        if alpha == 1.0 && newton_ok && self.newton.as_ref().is_some_and(|nw| nw.shifted) {
            let mut a = 1.0;
            for _ in 0..6 {
                a *= 2.0;
                trials += 1;
                project_along(&p.w, &self.d, a, cx.lo, cx.hi, &mut self.probe.w);
                if merit.value(nlp, &mut self.probe).is_err()
                    || !(self.probe.phi < self.trial.phi
                        && sufficient_decrease(p, &self.probe, settings.armijo, 0.0))
                {
                    break;
                }
                std::mem::swap(&mut self.trial, &mut self.probe);
                alpha = a;
            }
        }
        Some((alpha, trials))
    }

    /// The full step `self.trial` failed Armijo's test, but `Φ` cannot
    /// judge it: the change it predicts, `∇Φ(p)ᵀ(w_t − w_p)`, is below
    /// `Φ`'s rounding ([`rounding_slack`]), and `Φ` rose by no more than
    /// the rounding of a sum of as many terms as variables
    /// ([`noise_bound`]). The projected gradient judges it then: `true`
    /// (with the trial's gradient evaluated) if its norm falls below `p`'s,
    /// `pg`.
    ///
    /// Near a subproblem's minimizer at a large penalty, a Newton step's
    /// decrease is far below `Φ`'s rounding while the projected gradient is
    /// still above `ω`: on pkm-line-uniform at N = 1000 (ρ = 3e4) a step
    /// predicting 4e-16 raised `Φ ≈ 11` by 2e-13, every shorter step too,
    /// and the subproblem ended at its cap with the measure at 1.03e-6
    /// against ω = 1e-6.
    fn judged_by_gradient(&mut self, cx: &Context, merit: &mut Merit, p: &Point, pg: f64) -> bool {
        let linear = first_order_change(p, &self.trial);
        if linear.abs() > rounding_slack(p.phi)
            || self.trial.phi - p.phi > noise_bound(p.phi, p.w.len())
            || merit.gradient(cx.nlp, &mut self.trial).is_err()
        {
            return false;
        }
        self.trial_gradient = projected_gradient_norm(&self.trial, cx.lo, cx.hi) < pg;
        self.trial_gradient
    }

    /// The full Newton step `self.trial = P(w + d)` failed Armijo's test:
    /// `P(w + d + x)`, `x` its second-order correction, is tried, held to
    /// the full step's first-order change, `Φ ≤ Φ(p) + c ∇Φ(p)ᵀ(w_t − w_p)`
    /// (as IPOPT holds its correction to the uncorrected step's model).
    /// `true` if it passes: it is then `self.trial`. Only where the
    /// correction is on
    /// ([`AldSettings::newton_second_order_correction`](super::AldSettings::newton_second_order_correction))
    /// and `p` has the Newton factorization of `d`.
    fn corrected(&mut self, cx: &Context, merit: &Merit, p: &Point) -> bool {
        if !cx.settings.newton_second_order_correction {
            return false;
        }
        let Some(nw) = self.newton.as_mut() else {
            return false;
        };
        let linear = first_order_change(p, &self.trial);
        if linear >= 0.0
            || !nw.second_order_correction(
                p,
                &self.trial,
                &self.d,
                &self.moved,
                &mut self.correction,
            )
        {
            return false;
        }
        for j in 0..p.w.len() {
            self.probe.w[j] = (p.w[j] + self.d[j] + self.correction[j]).clamp(cx.lo[j], cx.hi[j]);
        }
        if merit.value(cx.nlp, &mut self.probe).is_err()
            || self.probe.phi > p.phi + cx.settings.armijo * linear
        {
            return false;
        }
        std::mem::swap(&mut self.trial, &mut self.probe);
        true
    }

    /// The projected variant's trial point restored onto `c = 0`; `false`
    /// where it could not be (or its equalities not evaluated).
    fn restore_trial(&mut self, cx: &Context, t: &mut Tangent) -> bool {
        let trial = &mut self.trial;
        match cx
            .nlp
            .equality_constraints(&trial.w, &mut trial.c, &mut trial.g)
        {
            Ok(()) => t
                .restore(
                    cx.nlp,
                    &mut trial.w,
                    &mut trial.c,
                    cx.lo,
                    cx.hi,
                    &self.free,
                    cx.restore_tol,
                    cx.settings.max_restoration_steps,
                    cx.deadline,
                )
                .unwrap_or(false),
            Err(_) => false,
        }
    }

    /// The accepted trial point's gradient, and L-BFGS's pair from `p` to it.
    ///
    /// The projected variant's pairs are taken in the tangent space its
    /// directions live in (the restoration adds a normal part to `s`). On
    /// the nine instances of the twelve problems (at 197e3dd) the mean
    /// inner iterations sum to 10 901, against 14 788 with unprojected
    /// pairs (pkm-line-n10 854 against 5 567; the arm's three variable-grid
    /// problems 15–20 % more).
    fn take_pair(
        &mut self,
        nlp: &dyn Nlp,
        merit: &mut Merit,
        p: &Point,
        tangent: Option<&mut Tangent>,
    ) -> Result<(), EvalError> {
        if !std::mem::take(&mut self.trial_gradient) {
            merit.gradient(nlp, &mut self.trial)?;
        }
        for j in 0..p.w.len() {
            self.s[j] = self.trial.w[j] - p.w[j];
            self.y[j] = self.trial.grad[j] - p.grad[j];
        }
        if let Some(t) = tangent {
            t.project(&mut self.s, &self.free);
            t.project(&mut self.y, &self.free);
        }
        self.lbfgs.push(&self.s, &self.y);
        Ok(())
    }
}

/// What an inner solve works with besides its buffers and the merit.
struct Context<'c> {
    nlp: &'c dyn Nlp,
    settings: &'c AldSettings,
    deadline: &'c Deadline,
    /// The projected variant's restoration tolerance.
    restore_tol: f64,
    lo: &'c [f64],
    hi: &'c [f64],
}

/// The step of variable `j`, held by the gradient against a bound, onto
/// that bound.
fn held_step(p: &Point, j: usize, lo: &[f64], hi: &[f64]) -> f64 {
    if p.grad[j] > 0.0 {
        lo[j] - p.w[j]
    } else {
        hi[j] - p.w[j]
    }
}

/// `out = P(w + α d)`: the point at `α` on the projected path.
fn project_along(w: &[f64], d: &[f64], alpha: f64, lo: &[f64], hi: &[f64], out: &mut [f64]) {
    for j in 0..w.len() {
        out[j] = (w[j] + alpha * d[j]).clamp(lo[j], hi[j]);
    }
}

/// The next trial step after `alpha` failed Armijo's test: the minimizer
/// of the quadratic through `Φ(p)`, the path's first-order term
/// `∇Φ(p)ᵀ(w_t − w_p)` and `Φ(t)`, kept within `[0.1, 0.5]·alpha`
/// (Nocedal & Wright, section 3.5). Halving instead took five trials or more per
/// iteration where the augmented Lagrangian's kinks (inequalities that
/// become active along the step) make the full step far too long.
fn backtrack(p: &Point, t: &Point, alpha: f64) -> f64 {
    let linear = first_order_change(p, t);
    let curvature = t.phi - p.phi - linear;
    let next = if linear < 0.0 && curvature > 0.0 && t.phi.is_finite() {
        -0.5 * linear / curvature * alpha
    } else {
        0.5 * alpha
    };
    next.clamp(0.1 * alpha, 0.5 * alpha)
}

/// Armijo's condition along the projected path:
/// `Φ(t) ≤ Φ(p) + c ∇Φ(p)ᵀ(w_t − w_p) + slack` (with `Φ(t)` evaluated).
fn sufficient_decrease(p: &Point, t: &Point, armijo: f64, slack: f64) -> bool {
    t.phi <= p.phi + armijo * first_order_change(p, t) + slack
}

/// `∇Φ(p)ᵀ(w_t − w_p)`: the first-order change of `Φ` from `p` to `t`.
fn first_order_change(p: &Point, t: &Point) -> f64 {
    (0..p.w.len()).map(|j| p.grad[j] * (t.w[j] - p.w[j])).sum()
}

/// The full step's allowance for rounding in Armijo's test, `10 ε|Φ|`: Φ
/// sums hundreds of terms, each rounded.
fn rounding_slack(phi: f64) -> f64 {
    10.0 * f64::EPSILON * phi.abs()
}

/// The rounding a sum of `n` terms of `Φ`'s size can carry at worst,
/// `n ε|Φ|` (at least [`rounding_slack`]).
fn noise_bound(phi: f64, n: usize) -> f64 {
    rounding_slack(phi).max(n as f64 * f64::EPSILON * phi.abs())
}

/// The projected gradient's norm `‖w − P(w − ∇Φ)‖_∞` at `p`.
fn projected_gradient_norm(p: &Point, lo: &[f64], hi: &[f64]) -> f64 {
    (0..p.w.len()).fold(0.0f64, |m, j| {
        m.max((p.w[j] - (p.w[j] - p.grad[j]).clamp(lo[j], hi[j])).abs())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::BoxQp;

    /// Minimizes the box QP's `f` (no constraints) from its initial point
    /// to `omega` with an inner solver set up by `setup`; the result and
    /// the final point.
    fn solve_box_qp(
        nlp: &BoxQp,
        scale: f64,
        omega: f64,
        setup: impl FnOnce(&mut Inner),
    ) -> (InnerResult, Vec<f64>) {
        solve_box_qp_until(nlp, scale, omega, setup, &Deadline::new(None))
    }

    fn solve_box_qp_until(
        nlp: &BoxQp,
        scale: f64,
        omega: f64,
        setup: impl FnOnce(&mut Inner),
        deadline: &Deadline,
    ) -> (InnerResult, Vec<f64>) {
        let mut merit = Merit::new(0, 0, 1.0, true);
        let mut p = Point::new(2, 0, 0);
        p.w = nlp.initial_point();
        merit.value(nlp, &mut p).unwrap();
        merit.gradient(nlp, &mut p).unwrap();
        let mut inner = Inner::new(2, 0, 0, 5, &[scale, scale]);
        setup(&mut inner);
        let r = inner
            .solve(
                nlp,
                &mut merit,
                &mut p,
                omega,
                50,
                &AldSettings::default(),
                deadline,
                None,
                1e-12,
                (0, &mut crate::observer::Silent),
            )
            .unwrap();
        (r, p.w)
    }

    /// A point on `Φ(x) = (x − 1)²` (one variable) at `x`.
    fn on_parabola(x: f64) -> Point {
        let mut p = Point::new(1, 0, 0);
        p.w[0] = x;
        p.phi = (x - 1.0) * (x - 1.0);
        p.grad[0] = 2.0 * (x - 1.0);
        p
    }

    /// The interpolating backtrack lands on the parabola's minimizer along
    /// the step in one trial, and stays within [0.1, 0.5]·α: from x = 0 a
    /// step to 4 (Φ = 9 > 1) goes back to α = 1/4 (x = 1); a step to 40
    /// would interpolate to 1/40 and is held at 1/10; where Φ(t) is not
    /// above the linear model (no curvature seen) it halves.
    #[test]
    fn the_backtrack_interpolates_the_merit_and_keeps_within_its_bounds() {
        let p = on_parabola(0.0);
        assert!((backtrack(&p, &on_parabola(4.0), 1.0) - 0.25).abs() < 1e-15);
        assert!((backtrack(&p, &on_parabola(40.0), 1.0) - 0.1).abs() < 1e-15);
        let mut flat = on_parabola(4.0);
        flat.phi = p.phi + p.grad[0] * 4.0;
        assert_eq!(backtrack(&p, &flat, 0.5), 0.25);
    }

    /// Φ = 1e8 + (x − 1)²: the exact step from x = 1 − 1e-6 to 1 lowers Φ
    /// by 1e-12, far below its rounding (1.5e-8), and a sum of many
    /// rounded terms may come out an ulp above Φ(p) instead. The plain
    /// Armijo test refuses that step; with the full step's slack of a few
    /// ulps of Φ it is taken, and a step that really increases Φ is not.
    #[test]
    fn the_full_step_is_allowed_the_rounding_error_of_the_merit() {
        let offset = 1e8;
        let mut p = on_parabola(1.0 - 1e-6);
        p.phi += offset;
        let mut t = on_parabola(1.0);
        t.phi = p.phi.next_up();
        let slack = rounding_slack(p.phi);
        assert!(!sufficient_decrease(&p, &t, 1e-4, 0.0));
        assert!(sufficient_decrease(&p, &t, 1e-4, slack));
        let mut worse = on_parabola(1.0 + 2e-3);
        worse.phi += offset;
        assert!(!sufficient_decrease(&p, &worse, 1e-4, slack));
    }

    /// `Φ = 1000 + Σ (x_j − 1)²` over 100 variables from `x_j = 1 − 10⁻⁷`,
    /// each point's value raised by `raised(x)` as the rounding of a sum
    /// of many terms might (a constant to the derivatives). The Newton
    /// inner solve's stop and its iterations, to `ω = 10⁻¹²`.
    fn noisy_bowl(raised: fn(f64) -> f64) -> InnerResult {
        use crate::testproblems::auto::{AutoNlp, Functions};
        use num_dual::DualNum;
        struct Bowl(fn(f64) -> f64);
        impl Functions for Bowl {
            fn eval<T: DualNum<Primitive = f64> + Copy>(
                &self,
                x: &[T],
                _: &mut [T],
                _: &mut [T],
            ) -> T {
                let sum = x
                    .iter()
                    .fold(T::zero(), |a, &xj| a + (xj - 1.0) * (xj - 1.0));
                sum + 1000.0 + (self.0)(x[0].re())
            }
        }
        let n = 100;
        let dims = crate::nlp::NlpDims {
            n_vars: n,
            n_eq: 0,
            n_ineq: 0,
        };
        let mut nlp = AutoNlp::unbounded(Bowl(raised), dims);
        nlp.x0 = vec![1.0 - 1e-7; n];
        let mut merit = Merit::new(0, 0, 1.0, true);
        let mut p = Point::new(n, 0, 0);
        p.w = nlp.x0.clone();
        merit.value(&nlp, &mut p).unwrap();
        merit.gradient(&nlp, &mut p).unwrap();
        let mut inner = Inner::new(n, 0, 0, 5, &vec![1.0; n]);
        inner.enable_newton(&nlp);
        inner
            .solve(
                &nlp,
                &mut merit,
                &mut p,
                1e-12,
                50,
                &AldSettings::default(),
                &Deadline::new(None),
                None,
                1e-12,
                (0, &mut crate::observer::Silent),
            )
            .unwrap()
    }

    /// The Newton step to the bowl's minimizer predicts a decrease of
    /// 2e-12, below `Φ`'s rounding (2.2e-12), and the minimizer's value
    /// comes out 1.5e-11 high: within the rounding of a sum of 100 terms
    /// (2.2e-11). Armijo's test refuses the step; the projected gradient,
    /// which vanishes there, takes it: one iteration. Without that rule
    /// each step is halved, and the gradient falls by half per iteration
    /// (ω = 10⁻¹² after about 18). Raised by 1e-9, beyond rounding, the
    /// full step is refused and the solve does not end in one step.
    #[test]
    fn a_step_the_merit_cannot_judge_is_judged_by_the_projected_gradient() {
        let r = noisy_bowl(|x| if x == 1.0 { 1.5e-11 } else { 0.0 });
        assert_eq!((r.stop, r.iterations), (InnerStop::Converged, 1));
        let r = noisy_bowl(|x| if x == 1.0 { 1e-9 } else { 0.0 });
        assert_eq!(r.stop, InnerStop::Converged);
        assert!(r.iterations > 10, "{r:?}");
    }

    /// Every point but the start is raised by 1e-9, far above any decrease
    /// a step makes: the search backtracks until the step no longer moves
    /// the point. That trial passes Armijo's test with equality; taken, it
    /// would repeat the iteration to the cap (50). The search fails
    /// instead, and so does the retry from steepest descent.
    #[test]
    fn a_step_too_short_to_move_the_point_fails_the_line_search() {
        let r = noisy_bowl(|x| if x == 1.0 - 1e-7 { 0.0 } else { 1e-9 });
        assert_eq!((r.stop, r.iterations), (InnerStop::LineSearchFailed, 0));
    }

    /// On the box QP the Newton direction at the start pushes `x₁`, which
    /// sits on its bound with the gradient pointing inward, out of the box.
    /// Held there, the direction on `x₂` alone is the exact minimizer: one
    /// full step reaches `x*`. Clamped instead, the projected path bends,
    /// the search backtracks and a second step is needed.
    #[test]
    fn a_newton_step_pushing_a_free_variable_out_of_its_bound_holds_it() {
        let nlp = BoxQp::new();
        let (r, w) = solve_box_qp(&nlp, 10.0, 1e-12, |inner| inner.enable_newton(&nlp));
        assert_eq!(r.stop, InnerStop::Converged);
        assert_eq!(r.iterations, 1);
        assert!(w[0].abs() < 1e-12 && (w[1] - 1.5).abs() < 1e-12, "{w:?}");
    }

    /// A Newton iteration that would end after the deadline, judged by
    /// what the last one took, is not started: with an hour left and two
    /// taken last time the solve stops at once with `MaxTime`; with the
    /// same hour and no such record it converges.
    #[test]
    fn a_newton_iteration_that_would_end_past_the_deadline_is_not_started() {
        let nlp = BoxQp::new();
        let hour = Deadline::new(Some(std::time::Duration::from_secs(3600)));
        let (r, w) = solve_box_qp_until(
            &nlp,
            10.0,
            1e-12,
            |inner| {
                inner.enable_newton(&nlp);
                inner.newton_time = std::time::Duration::from_secs(7200);
            },
            &hour,
        );
        assert_eq!((r.stop, r.iterations), (InnerStop::MaxTime, 0));
        assert_eq!(w, nlp.initial_point());
        let (r, _) = solve_box_qp_until(&nlp, 10.0, 1e-12, |i| i.enable_newton(&nlp), &hour);
        assert_eq!((r.stop, r.iterations), (InnerStop::Converged, 1));
    }

    /// With the Hessian as its initial matrix, L-BFGS's first direction on
    /// a quadratic is Newton's: one full step reaches the minimizer (inside
    /// the box here). From the scaled gradient, the diagonal initial matrix
    /// needs more steps on this coupled quadratic (condition 39).
    #[test]
    fn the_hessian_preconditioner_takes_a_quadratic_to_its_minimizer_in_one_step() {
        let nlp = BoxQp::with_box([-10.0; 2], [10.0; 2]);
        let x_star = [-1.7 / 0.39, 2.2 / 0.39];
        for preconditioned in [true, false] {
            let (r, w) = solve_box_qp(&nlp, 20.0, 1e-10, |inner| {
                if preconditioned {
                    inner.enable_preconditioner(&nlp, 30);
                }
            });
            assert_eq!(r.stop, InnerStop::Converged);
            assert!(
                (w[0] - x_star[0]).abs() < 1e-9 && (w[1] - x_star[1]).abs() < 1e-9,
                "{w:?}"
            );
            if preconditioned {
                assert_eq!(r.iterations, 1);
            } else {
                assert!(r.iterations > 2, "{} iterations", r.iterations);
            }
        }
    }
}
