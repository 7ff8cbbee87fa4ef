//! ALD: the thesis's augmented Lagrangian with L-BFGS and gradient
//! projection (FORMULATION §4.1; thesis Fig. 3.4, eq. 4.49–4.65, annex A).
//! Written by hand: no optimization crate inside.
//!
//! Outer loop: Powell–Hestenes–Rockafellar augmented Lagrangian `Φ` over
//! `c = 0` and `g ≤ 0` ([`merit`]); each subproblem `min Φ` over the bounds
//! is solved by projected L-BFGS ([`inner`]) to the tolerance `ω`; then the
//! multipliers are updated if the violation is within `η`, the penalty is
//! raised otherwise, and both tolerances shrink ([`settings::Schedule`]).
//! The projected variant (ALDP) keeps the equalities satisfied at every
//! iterate ([`tangent`]).
//!
//! Convergence is decided by the common KKT evaluator, at the multipliers
//! `λ + ρc`, `max(0, μ + ρg)` and the bound multipliers read off the
//! projected gradient.

mod inner;
mod lbfgs;
mod merit;
pub mod settings;
mod tangent;

use std::time::Instant;

pub use settings::{AldSettings, Preset, Schedule, Variant};

use crate::error::EvalError;
use crate::kkt::{self, KktResiduals};
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::{Deadline, SolveOptions};
use crate::result::{
    IterationRecord, Iterations, Multipliers, Phase, PhaseTimings, SolveResult, Status,
};
use inner::{Inner, InnerStop};
use merit::{Merit, Point};
use tangent::Tangent;

/// Bound multipliers read off the gradient `r` of the Lagrangian: a
/// variable on a bound (to within 1e-12 relative) that `r` pushes against
/// it gets the multiplier `|r_j|` (FORMULATION §2.5 signs); anywhere else
/// `r_j` stays in the stationarity residual.
fn bound_multipliers(w: &[f64], r: &[f64], lo: &[f64], hi: &[f64], m: &mut Multipliers) {
    let on = |w: f64, b: f64| b.is_finite() && (w - b).abs() <= 1e-12 * b.abs().max(1.0);
    for j in 0..w.len() {
        m.z_lo[j] = 0.0;
        m.z_hi[j] = 0.0;
        if r[j] > 0.0 && on(w[j], lo[j]) {
            m.z_lo[j] = r[j];
        } else if r[j] < 0.0 && on(w[j], hi[j]) {
            m.z_hi[j] = -r[j];
        }
    }
}

/// The multipliers the solve reports at `p`, and their KKT residuals.
struct Estimate {
    multipliers: Multipliers,
    kkt: KktResiduals,
}

fn estimate(
    nlp: &dyn Nlp,
    merit: &mut Merit,
    p: &Point,
    free: &[bool],
    tangent: Option<&mut Tangent>,
) -> Result<Estimate, EvalError> {
    let d = nlp.dims();
    let mut m = Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq);
    {
        let (l, mu) = merit.first_order_multipliers(&p.c, &p.g);
        m.lambda.copy_from_slice(l);
        m.mu.copy_from_slice(mu);
    }
    if let Some(t) = tangent {
        // ALDP: least-squares multipliers of the projected equalities.
        t.refresh(nlp, &p.w, free)?;
        t.multipliers(&p.grad, free, &mut m.lambda);
    }
    let mut r = vec![0.0; d.n_vars];
    nlp.lagrangian_gradient(&p.w, 1.0, &m.lambda, &m.mu, &mut r)?;
    bound_multipliers(&p.w, &r, nlp.lower_bounds(), nlp.upper_bounds(), &mut m);
    let kkt = kkt::evaluate(nlp, &p.w, &m)?;
    Ok(Estimate {
        multipliers: m,
        kkt,
    })
}

/// Solves `nlp` from `w0` (projected into the bounds).
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    settings: &AldSettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    options.tolerances.validate()?;
    let t0 = Instant::now();
    let d = nlp.dims();
    if w0.len() != d.n_vars {
        return Err(format!(
            "the starting point has {} entries, the problem {} variables",
            w0.len(),
            d.n_vars
        ));
    }
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let sched = settings.schedule();
    let tol = options.tolerances;
    let omega_star = sched.final_omega.unwrap_or(tol.stationarity);
    let eta_star = sched.final_eta.unwrap_or(tol.primal);
    let deadline = Deadline::new(options.max_time);
    let projected = settings.variant == Variant::Projected && d.n_eq > 0;

    let mut rho = sched.initial_penalty;
    let mut omega = sched
        .initial_omega
        .unwrap_or(sched.omega_s * rho.powf(-sched.alpha_omega))
        .max(omega_star);
    let mut eta = sched
        .initial_eta
        .unwrap_or(sched.eta_s * rho.powf(-sched.alpha_eta))
        .max(eta_star);
    let mut merit = Merit::new(d.n_eq, d.n_ineq, rho, !projected);
    let mut inner = Inner::new(d.n_vars, d.n_eq, d.n_ineq, settings.lbfgs_memory);
    let mut tangent = projected.then(|| Tangent::new(nlp));
    let mut p = Point::new(d.n_vars, d.n_eq, d.n_ineq);
    for j in 0..d.n_vars {
        p.w[j] = w0[j].clamp(lo[j], hi[j]);
    }

    let mut history = Vec::new();
    let mut iterations = Iterations::default();
    let finish =
        |status: Status, message: String, p: &Point, m: Multipliers, iterations, history| {
            SolveResult {
                status,
                message,
                w: p.w.clone(),
                multipliers: m,
                iterations,
                evaluations: Default::default(),
                timings: {
                    let mut t = PhaseTimings::default();
                    t.add(Phase::Total, t0.elapsed());
                    t
                },
                history,
            }
        };
    let fail_eval = |e: EvalError, p: &Point, iterations, history| {
        finish(
            Status::EvaluationError,
            format!("evaluation failed: {e}"),
            p,
            Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq),
            iterations,
            history,
        )
    };

    // The starting point: restored onto c = 0 for ALDP, then evaluated.
    let start = (|| -> Result<(), EvalError> {
        if let Some(t) = tangent.as_mut() {
            nlp.constraints(&p.w, &mut p.c, &mut p.g)?;
            let free = vec![true; d.n_vars];
            t.restore(
                nlp,
                &mut p.w,
                &mut p.c,
                lo,
                hi,
                &free,
                (eta_star * 1e-2).max(1e-12),
                50,
            )?;
        }
        merit.value(nlp, &mut p)?;
        merit.gradient(nlp, &mut p)
    })();
    if let Err(e) = start {
        return Ok(fail_eval(e, &p, iterations, history));
    }

    loop {
        let inner_result = match inner.solve(
            nlp,
            &mut merit,
            &mut p,
            omega,
            settings.max_inner_iterations.min(
                settings
                    .max_total_inner_iterations
                    .saturating_sub(iterations.inner)
                    .max(1),
            ),
            settings,
            &deadline,
            tangent.as_mut(),
            (eta_star * 1e-2).max(1e-12),
        ) {
            Ok(r) => r,
            Err(e) => return Ok(fail_eval(e, &p, iterations, history)),
        };
        iterations.inner += inner_result.iterations;
        let est = match estimate(nlp, &mut merit, &p, &inner.free, tangent.as_mut()) {
            Ok(e) => e,
            Err(e) => return Ok(fail_eval(e, &p, iterations, history)),
        };
        let violation = merit.violation(&p.c, &p.g);
        let record = IterationRecord {
            outer: iterations.outer,
            inner: inner_result.iterations,
            objective: p.f,
            primal_infeasibility: est.kkt.primal_infeasibility,
            stationarity: est.kkt.stationarity,
            penalty: Some(rho),
            multiplier_norm: Some(merit.multiplier_norm()),
            step: None,
            note: (inner_result.stop != InnerStop::Converged)
                .then(|| format!("{:?}", inner_result.stop)),
        };
        observer.observe(&record);
        history.push(record);
        iterations.outer += 1;

        // Stricter than the reports' definition (§2.5): complementarity too,
        // so that a stop at a converged point is a stop at the optimum.
        if est.kkt.is_converged(&tol) && est.kkt.complementarity <= tol.stationarity.max(tol.primal)
        {
            let msg = format!(
                "converged: primal infeasibility {:.2e}, stationarity {:.2e}",
                est.kkt.primal_infeasibility, est.kkt.stationarity
            );
            return Ok(finish(
                Status::Converged,
                msg,
                &p,
                est.multipliers,
                iterations,
                history,
            ));
        }
        let stop = if inner_result.stop == InnerStop::MaxTime || deadline.passed() {
            Some((
                Status::MaxTime,
                "the wall-time limit was reached".to_string(),
            ))
        } else if iterations.outer >= settings.max_outer_iterations {
            Some((
                Status::MaxIterations,
                format!("{} outer iterations", iterations.outer),
            ))
        } else if iterations.inner >= settings.max_total_inner_iterations {
            Some((
                Status::MaxIterations,
                format!("{} inner iterations in all", iterations.inner),
            ))
        } else {
            None
        };
        if let Some((status, msg)) = stop {
            let msg = format!(
                "{msg}: primal infeasibility {:.2e}, stationarity {:.2e}",
                est.kkt.primal_infeasibility, est.kkt.stationarity
            );
            return Ok(finish(
                status,
                msg,
                &p,
                est.multipliers,
                iterations,
                history,
            ));
        }

        if violation <= eta {
            merit.update_multipliers(&p.c, &p.g);
            omega = (omega * rho.powf(-sched.beta_omega)).max(omega_star);
            eta = (eta * rho.powf(-sched.beta_eta)).max(eta_star);
        } else {
            if rho >= settings.max_penalty {
                let msg = format!(
                    "infeasible: the violation stays at {:.2e} with the penalty at its limit {:.1e}",
                    est.kkt.primal_infeasibility, rho
                );
                return Ok(finish(
                    Status::Infeasible,
                    msg,
                    &p,
                    est.multipliers,
                    iterations,
                    history,
                ));
            }
            rho = (rho * sched.penalty_factor).min(settings.max_penalty);
            merit.rho = rho;
            omega = (sched.omega_s * rho.powf(-sched.alpha_omega)).max(omega_star);
            eta = (sched.eta_s * rho.powf(-sched.alpha_eta)).max(eta_star);
        }
        if let Err(e) = merit
            .value(nlp, &mut p)
            .and_then(|_| merit.gradient(nlp, &mut p))
        {
            return Ok(fail_eval(e, &p, iterations, history));
        }
    }
}
