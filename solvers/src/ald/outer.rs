//! The ALD's outer iteration as a state of the common driver
//! ([`crate::driver`]): `judge` minimizes the augmented Lagrangian over the
//! bounds to the tolerance `ω` (the inner solve), estimates the
//! multipliers and, near a solution, polishes; `advance` updates the
//! multipliers where the violation is within `η`, raises the penalty
//! otherwise (or stops, where the violation no longer falls), and shrinks
//! both tolerances ([`Schedule`]).

use std::time::{Duration, Instant};

use super::inner::{Inner, InnerStop};
use super::merit::{Merit, Point};
use super::polish::{self, Polished};
use super::tangent::Tangent;
use super::{
    estimate, jacobi_scales, stagnation, stop_point, AldSettings, Estimate, InnerDirection,
    NewtonInequalities, PenaltyRows, Schedule, Variant, RESTART_GAIN, START_RESTORATION_STEPS,
};
use crate::driver::{counted, residuals, Final, Iterate, Judged, Run, Stop};
use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::result::{IterationRecord, Iterations, Multipliers, Status};

/// The ALD's state between outer iterations.
pub(super) struct Ald<'a> {
    nlp: &'a dyn Nlp,
    settings: &'a AldSettings,
    sched: Schedule,
    /// The final tolerances of the subproblems and of the violation.
    omega_star: f64,
    eta_star: f64,
    /// The tolerances of the current subproblem and of its violation.
    omega: f64,
    eta: f64,
    merit: Merit,
    inner: Inner,
    tangent: Option<Tangent>,
    p: Point,
    /// The violation at each penalty increase (the infeasibility test).
    violations_at_increase: Vec<f64>,
    /// The projected variant's restoration tolerance.
    restore_tol: f64,
    /// What the last Jacobi scaling took, or is expected to take.
    scales_time: Duration,
    /// The judged point's multipliers and residuals.
    est: Option<Estimate>,
    /// A failed polish that ended nearer a KKT point than the iterate: the
    /// point a stop returns, and if `restart` (far nearer,
    /// `polish_restart`) the next subproblem's start.
    polished: Option<Polished>,
    restart: bool,
    /// A polish that converged: the point the solve returns.
    converged: Option<Polished>,
}

impl<'a> Ald<'a> {
    /// The state at `w0` (projected into the bounds), the augmented
    /// Lagrangian's multipliers starting at `warm` when given (else zero).
    pub fn new(
        nlp: &'a dyn Nlp,
        w0: &[f64],
        warm: Option<&Multipliers>,
        settings: &'a AldSettings,
        run: &Run,
    ) -> Self {
        let d = nlp.dims();
        let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
        let sched = settings.schedule();
        let tol = run.tolerances;
        let omega_star = sched.final_omega.unwrap_or(tol.stationarity);
        let eta_star = sched.final_eta.unwrap_or(tol.primal);
        let projected_rows = nlp.projected_equalities();
        let projected = settings.variant == Variant::Projected && projected_rows.iter().any(|&p| p);
        let rho = sched.initial_penalty;
        let omega = sched
            .initial_omega
            .unwrap_or(sched.omega_s * rho.powf(-sched.alpha_omega))
            .max(omega_star);
        let eta = sched
            .initial_eta
            .unwrap_or(sched.eta_s * rho.powf(-sched.alpha_eta))
            .max(eta_star);
        let mut merit = Merit::new(d.n_eq, d.n_ineq, rho, true);
        if projected {
            merit.projected = projected_rows;
        }
        if let Some(m) = warm {
            merit.lambda.copy_from_slice(&m.lambda);
            merit
                .mu
                .iter_mut()
                .zip(&m.mu)
                .for_each(|(a, b)| *a = b.max(0.0));
        }
        // Variable scales for L-BFGS's initial matrix: the width of finite
        // bounds (step lengths and accelerations differ by orders of
        // magnitude).
        let scale: Vec<f64> = (0..d.n_vars)
            .map(|j| {
                let r = hi[j] - lo[j];
                if r.is_finite() && r > 0.0 {
                    r
                } else {
                    1.0
                }
            })
            .collect();
        let mut inner = Inner::new(d.n_vars, d.n_eq, d.n_ineq, settings.lbfgs_memory, &scale);
        match settings.inner_direction(nlp) {
            InnerDirection::Newton => {
                inner.enable_newton(nlp);
                inner.predict_inequalities(
                    settings.newton_inequalities == NewtonInequalities::Predicted,
                );
                inner.reuse_curvature(settings.newton_curvature_reuse);
            }
            InnerDirection::Preconditioned => {
                inner.enable_preconditioner(nlp, settings.preconditioner_refresh)
            }
            InnerDirection::Auto | InnerDirection::Lbfgs => {}
        }
        let mut p = Point::new(d.n_vars, d.n_eq, d.n_ineq);
        for j in 0..d.n_vars {
            p.w[j] = w0[j].clamp(lo[j], hi[j]);
        }
        Self {
            nlp,
            settings,
            sched,
            omega_star,
            eta_star,
            omega,
            eta,
            merit,
            inner,
            tangent: projected.then(|| Tangent::new(nlp)),
            p,
            violations_at_increase: Vec::new(),
            restore_tol: (eta_star * 1e-2).max(1e-12),
            scales_time: Duration::ZERO,
            est: None,
            polished: None,
            restart: false,
            converged: None,
        }
    }

    /// The start restored onto `c = 0` (ALDP; `false` where it could not
    /// be) and evaluated; returns whether it was restored and what its
    /// gradient took.
    fn evaluate_start(&mut self) -> Result<(bool, Duration), EvalError> {
        let (nlp, p) = (self.nlp, &mut self.p);
        let mut restored = true;
        if let Some(t) = self.tangent.as_mut() {
            nlp.equality_constraints(&p.w, &mut p.c, &mut p.g)?;
            restored = t.restore_start(
                nlp,
                &mut p.w,
                &mut p.c,
                nlp.lower_bounds(),
                nlp.upper_bounds(),
                self.restore_tol,
                START_RESTORATION_STEPS,
            )?;
        }
        self.merit.value(nlp, p)?;
        let t = Instant::now();
        self.merit.gradient(nlp, p)?;
        Ok((restored, t.elapsed()))
    }

    /// Near a solution (multipliers estimated, not at the start; the
    /// violation below `polish_threshold`), Newton steps on the KKT system
    /// of the active rows from the judged point. A polish that converges
    /// is the point the solve returns (and `record` says so); one that
    /// ends nearer a KKT point is kept in `polished`. Returns how a
    /// converged polish reached its point.
    fn polish(
        &mut self,
        run: &Run,
        est: &Estimate,
        record: &mut IterationRecord,
    ) -> Option<String> {
        let settings = self.settings;
        if !(settings.polish
            && !run.deadline.passed()
            && run.iterations.outer > 1
            && !run.converged(&est.kkt)
            && est.kkt.primal_infeasibility <= settings.polish_threshold)
        {
            return None;
        }
        let pol = polish::polish(
            self.nlp,
            &self.p.w,
            &est.multipliers,
            &est.kkt,
            &run.tolerances,
            settings.polish_steps,
            &run.deadline,
            // A polish step evaluates the Hessian and factorizes a larger
            // matrix: at least what the inner solver's or the Jacobi
            // scaling's last Hessian took.
            self.inner.second_order_time().max(self.scales_time),
        );
        let Ok(Some(pol)) = pol else { return None };
        if run.converged(&pol.kkt) {
            record.note = Some(format!("polished in {} Newton steps", pol.steps));
            record.primal_infeasibility = pol.kkt.primal_infeasibility;
            record.stationarity = pol.kkt.stationarity;
            record.objective = pol.kkt.objective;
            let via = format!(
                "after {} polish step{}",
                pol.steps,
                if pol.steps == 1 { "" } else { "s" }
            );
            self.converged = Some(pol);
            return Some(via);
        }
        // A polish that fails leaves the augmented Lagrangian to go on,
        // from the polished point if that is far closer to a KKT point
        // (`polish_restart`).
        if pol.kkt.overall_error() < est.kkt.overall_error() {
            self.restart = settings.polish_restart
                && self.tangent.is_none()
                && pol.kkt.overall_error() < RESTART_GAIN * est.kkt.overall_error();
            if self.restart {
                let restart_note = format!(
                    "polish failed at KKT error {:.2e} (from {:.2e}); the next subproblem starts from its point",
                    pol.kkt.overall_error(),
                    est.kkt.overall_error()
                );
                record.note = Some(match record.note.take() {
                    Some(inner_stop) => format!("{inner_stop}; {restart_note}"),
                    None => restart_note,
                });
            }
            self.polished = Some(pol);
        }
        None
    }

    /// The penalty raised (or, where the judged point's `violation` no
    /// longer falls as it grows, or it is at its limit, the stop) and the
    /// tolerances reset from it.
    fn raise_penalty(&mut self, violation: f64, tol_primal: f64) -> Result<(), Stop> {
        let (sched, settings) = (&self.sched, self.settings);
        let rho = self.merit.rho;
        // Local infeasibility: the violation no longer falls as the
        // penalty grows (by less than 1 % over the last two increases, at
        // a penalty of 1e6 or more).
        let seen = &mut self.violations_at_increase;
        seen.push(violation);
        let stagnant = rho >= 1e6 && seen.len() >= 3 && violation > 0.99 * seen[seen.len() - 3];
        if stagnant || rho >= settings.max_penalty {
            let why = if stagnant {
                format!("as the penalty grows to {rho:.1e}")
            } else {
                format!("with the penalty at its limit {rho:.1e}")
            };
            let inf = self
                .est
                .as_ref()
                .map_or(f64::INFINITY, |e| e.kkt.primal_infeasibility);
            let stationary = crate::infeasibility::is_stationary_violation(self.nlp, &self.p.w);
            let (status, msg) = stagnation(inf, tol_primal, stationary, &why);
            return Err(Stop::plain(status, msg));
        }
        let rho = (rho * sched.penalty_factor).min(settings.max_penalty);
        let own = settings.penalty_rows == PenaltyRows::Violated;
        self.merit.raise(rho, &self.p.g, self.eta, own);
        self.omega = (sched.omega_s * rho.powf(-sched.alpha_omega)).max(self.omega_star);
        self.eta = (sched.eta_s * rho.powf(-sched.alpha_eta)).max(self.eta_star);
        Ok(())
    }
}

impl Iterate for Ald<'_> {
    fn start(&mut self, _run: &mut Run) -> Result<(), Stop> {
        let (restored, gradient_time) = self.evaluate_start()?;
        if !restored {
            let worst = self.p.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            return Err(Stop::plain(
                Status::InsufficientProgress,
                format!(
                    "the projected variant could not restore the start onto the equalities \
                     (|c| = {worst:.2e} after at most {START_RESTORATION_STEPS} Gauss–Newton steps); \
                     the plain variant needs no feasible start"
                ),
            ));
        }
        // What the last Jacobi scaling took (a Hessian evaluation: seconds
        // at thousands of variables); near the limit the last scales stay.
        // With the Hessian preconditioner (either variant) the scales come
        // from its first assembly in each subproblem instead, the same
        // Hessian at the same point (precond.rs), and no second evaluation
        // is made. Before the first, a Hessian evaluation is expected to
        // take what `nnz(H)/n` gradients take (one per variable's row of
        // the Hessian: second-order numbers cost about a gradient per
        // Hessian column of a row), so that a Hessian that outlasts the
        // time limit is not started (a 200-link arm's took 100 s under
        // `--max-time 1`).
        let n = self.p.w.len();
        self.scales_time = self.nlp.hessian().map_or(Duration::ZERO, |h| {
            let per_row = h.hessian_structure().nnz() as f64 / n.max(1) as f64;
            gradient_time.mul_f64(per_row.max(1.0))
        });
        Ok(())
    }

    fn judge(&mut self, run: &mut Run) -> Result<Judged, Stop> {
        let (nlp, settings) = (self.nlp, self.settings);
        self.est = None;
        self.polished = None;
        self.restart = false;
        if !self.inner.has_preconditioner() && run.deadline.allows(self.scales_time) {
            let t = Instant::now();
            if let Some(scale) = jacobi_scales(nlp, &mut self.merit, &self.p) {
                self.inner.set_scales(&scale);
            }
            self.scales_time = t.elapsed();
        }
        let max_inner = settings.max_inner_iterations.min(
            settings
                .max_total_inner_iterations
                .saturating_sub(run.iterations.inner)
                .max(1),
        );
        let inner = self.inner.solve(
            nlp,
            &mut self.merit,
            &mut self.p,
            self.omega,
            max_inner,
            settings,
            &run.deadline,
            self.tangent.as_mut(),
            self.restore_tol,
            (run.iterations.outer, &mut *run.observer),
        )?;
        run.iterations.inner += inner.iterations;
        let p = &self.p;
        let est = estimate(
            nlp,
            &mut self.merit,
            p,
            &self.inner.free,
            self.tangent.as_mut(),
        )?;
        let mut record = IterationRecord {
            outer: run.iterations.outer,
            inner: inner.iterations,
            objective: p.f,
            primal_infeasibility: est.kkt.primal_infeasibility,
            stationarity: est.kkt.stationarity,
            penalty: Some(self.merit.rho),
            multiplier_norm: Some(self.merit.multiplier_norm()),
            step: None,
            note: (inner.stop != InnerStop::Converged).then(|| format!("{:?}", inner.stop)),
            ..Default::default()
        };
        run.iterations.outer += 1;
        let via = self.polish(run, &est, &mut record);
        let kkt = match &self.converged {
            Some(pol) => pol.kkt.clone(),
            None => est.kkt.clone(),
        };
        self.est = Some(est);
        Ok(Judged {
            kkt,
            record,
            via,
            out_of_time: inner.stop == InnerStop::MaxTime,
        })
    }

    fn limit(&self, iterations: &Iterations) -> Option<String> {
        if iterations.outer >= self.settings.max_outer_iterations {
            Some(counted(iterations.outer, "outer iteration"))
        } else if iterations.inner >= self.settings.max_total_inner_iterations {
            Some(format!(
                "{} in all",
                counted(iterations.inner, "inner iteration")
            ))
        } else {
            None
        }
    }

    fn advance(&mut self, run: &mut Run) -> Result<(), Stop> {
        let sched = &self.sched;
        // The judged point's violation (the point is unchanged since).
        let violation = self.merit.violation(&self.p.c, &self.p.g);
        if violation <= self.eta {
            let rho = self.merit.rho;
            self.merit.update_multipliers(&self.p.c, &self.p.g);
            self.omega = (self.omega * rho.powf(-sched.beta_omega)).max(self.omega_star);
            self.eta = (self.eta * rho.powf(-sched.beta_eta)).max(self.eta_star);
        } else {
            self.raise_penalty(violation, run.tolerances.primal)?;
        }
        // The projected equalities' multipliers are the least-squares ones
        // (the others follow the schedule above).
        if let Some(est) = self.est.take() {
            for (i, l) in est.multipliers.lambda.iter().enumerate() {
                if self.merit.projected[i] {
                    self.merit.lambda[i] = *l;
                }
            }
        }
        if let Some(pol) = self.polished.take().filter(|_| self.restart) {
            self.p.w.copy_from_slice(&pol.w);
            self.merit.lambda.copy_from_slice(&pol.multipliers.lambda);
            self.merit.mu.copy_from_slice(&pol.multipliers.mu);
        }
        let nlp = self.nlp;
        self.merit.value(nlp, &mut self.p)?;
        self.merit.gradient(nlp, &mut self.p)?;
        Ok(())
    }

    fn finish(&mut self) -> Final {
        if let Some(pol) = self.converged.take() {
            self.p.w.copy_from_slice(&pol.w);
            return Final {
                w: pol.w,
                multipliers: pol.multipliers,
                residuals: residuals(&pol.kkt),
                note: String::new(),
            };
        }
        match self.est.take() {
            Some(est) => {
                let (multipliers, kkt, note) = stop_point(&mut self.p, est, self.polished.take());
                Final {
                    w: self.p.w.clone(),
                    multipliers,
                    residuals: residuals(&kkt),
                    note,
                }
            }
            None => {
                let d = self.nlp.dims();
                Final {
                    w: self.p.w.clone(),
                    multipliers: Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq),
                    residuals: String::new(),
                    note: String::new(),
                }
            }
        }
    }
}
