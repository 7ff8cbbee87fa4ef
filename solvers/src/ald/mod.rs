//! ALD: the thesis's augmented Lagrangian with L-BFGS and gradient
//! projection (docs/formulation.md §4.1; thesis Fig. 3.4, eq. 4.49–4.65, annex A).
//! Written by hand: no optimization crate inside.
//!
//! Outer loop: Powell–Hestenes–Rockafellar augmented Lagrangian `Φ` over
//! `c = 0` and `g ≤ 0` (`merit.rs`); each subproblem `min Φ` over the bounds
//! is solved by a projected line search (`inner.rs`) to the tolerance `ω`;
//! then the multipliers are updated if the violation is within `η`, the
//! penalty is raised otherwise, and both tolerances shrink
//! ([`settings::Schedule`]). The projected variant (ALDP) keeps the
//! equalities satisfied at every iterate (`tangent.rs`). Near the end, a
//! polish (`polish.rs`) takes Newton steps on the KKT system of the active
//! rows.
//!
//! The inner direction (`inner`, [`InnerDirection`]):
//!
//! * **what runs by default**, `inner = "auto"`: Newton on the free
//!   variables (`newton.rs`, a sparse factorization of `∇²Φ`) where the
//!   problem's Hessian is sparse — every multiple-shooting problem — and
//!   L-BFGS preconditioned by that Hessian (`precond.rs`) where it is
//!   dense, as in single shooting; plain L-BFGS only for a problem without
//!   a Hessian;
//! * **the thesis's method**, `inner = "lbfgs"` with `preset = "thesis"`
//!   (its schedule, [`settings::Schedule::thesis`]): projected L-BFGS
//!   (`lbfgs.rs`) with gradient projection onto the bounds, as the
//!   thesis's Fig. 3.4 and annex A describe.
//!
//! Convergence is decided by the common KKT evaluator, at the multipliers
//! `λ + ρc`, `max(0, μ + ρg)` and the bound multipliers read off the
//! projected gradient.

mod inner;
mod lbfgs;
mod merit;
mod newton;
mod polish;
mod polish_kkt;
mod precond;
pub mod settings;
mod tangent;

use std::time::Instant;

pub use settings::{AldSettings, InnerDirection, Preset, Schedule, ScheduleChanges, Variant};

use crate::bounds::bound_multipliers;
use crate::error::EvalError;
use crate::kkt::{self, KktResiduals};
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::{Deadline, SolveOptions};
use crate::result::{IterationRecord, Iterations, Multipliers, SolveResult, Status};
use inner::{Inner, InnerStop};
use merit::{Merit, Point};
use tangent::Tangent;

/// A failed polish whose KKT error is below this fraction of the outer
/// iterate's restarts the outer loop from its point
/// ([`AldSettings::polish_restart`](settings::AldSettings::polish_restart)).
pub const RESTART_GAIN: f64 = 1e-2;

/// Jacobi scales for L-BFGS's initial matrix from the diagonal of the
/// augmented Lagrangian's Hessian, `diag(∇²L) + ρ Σ_rows (∂row/∂w_j)²` over
/// the equalities and the inequalities it penalizes (`μ + ρg > 0`):
/// `scale_j = 1/sqrt(|diag_j|)`, floored relative to the largest. `None`
/// without a problem Hessian.
fn jacobi_scales(nlp: &dyn Nlp, merit: &mut Merit, p: &Point) -> Option<Vec<f64>> {
    let h = nlp.hessian()?;
    let d = nlp.dims();
    let hs = h.hessian_structure();
    let mut hv = vec![0.0; hs.nnz()];
    let (l, mu) = merit.first_order_multipliers(&p.c, &p.g);
    let (l, mu) = (l.to_vec(), mu.to_vec());
    h.hessian_values(&p.w, 1.0, &l, &mu, &mut hv).ok()?;
    let mut diag = vec![0.0; d.n_vars];
    for ((&r, &c), &v) in hs.rows.iter().zip(&hs.cols).zip(&hv) {
        if r == c {
            diag[r] += v;
        }
    }
    let js = nlp.jacobian_structure();
    let (mut jc, mut jg) = (vec![0.0; js.eq.nnz()], vec![0.0; js.ineq.nnz()]);
    nlp.jacobian_values(&p.w, &mut jc, &mut jg).ok()?;
    let rho = merit.rho;
    for ((&r, &c), &v) in js.eq.rows.iter().zip(&js.eq.cols).zip(&jc) {
        if !merit.projected[r] {
            diag[c] += rho * v * v;
        }
    }
    for ((&r, &c), &v) in js.ineq.rows.iter().zip(&js.ineq.cols).zip(&jg) {
        if mu[r] > 0.0 {
            diag[c] += rho * v * v;
        }
    }
    let mut scale = vec![0.0; d.n_vars];
    scales_from_diagonal(|j| diag[j], &mut scale).then_some(scale)
}

/// The Jacobi scales `1/sqrt(|diag(j)|)` of a Hessian's diagonal (entry `j`
/// given by `diag`, for every `j < scale.len()`), each diagonal entry
/// floored at `1e-8` of the largest, into `scale`; `false` (and `scale`
/// untouched) if the largest is not positive and finite.
pub(crate) fn scales_from_diagonal(diag: impl Fn(usize) -> f64, scale: &mut [f64]) -> bool {
    let top = (0..scale.len()).fold(0.0f64, |a, j| a.max(diag(j).abs()));
    if !(top > 0.0 && top.is_finite()) {
        return false;
    }
    for (j, s) in scale.iter_mut().enumerate() {
        *s = 1.0 / diag(j).abs().max(1e-8 * top).sqrt();
    }
    true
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
        // ALDP: least-squares multipliers of the projected equalities (the
        // tracked ones, corrected at this point: `∇Φ` holds `J_cᵀλ`).
        t.refresh(nlp, &p.w, free)?;
        t.add_multipliers(&p.grad, free, &mut m.lambda);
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

/// Gauss–Newton steps at most of the projected variant's restoration of
/// the start (six restore serial3r-via's guess).
pub const START_RESTORATION_STEPS: usize = 50;

/// A violation below this many times the primal tolerance that stops
/// falling as the penalty grows is a stall, not evidence of infeasibility.
pub const STALL_FACTOR: f64 = 10.0;

/// The status and message of an outer loop whose violation `inf` no
/// longer falls (`why`: as the penalty grows, or at its limit):
/// `Infeasible` (locally) unless `inf` is within [`STALL_FACTOR`] times
/// the tolerance `tol`, where the solve stalled short of it.
fn stagnation(inf: f64, tol: f64, why: &str) -> (Status, String) {
    if inf <= STALL_FACTOR * tol {
        (
            Status::InsufficientProgress,
            format!("the violation stays at {inf:.2e}, just above the tolerance {tol:.1e}, {why}"),
        )
    } else {
        (
            Status::Infeasible,
            format!("the violation stays at {inf:.2e} {why}"),
        )
    }
}

/// The point a stop short of convergence returns: the iterate `p`, or
/// the last failed polish's point if that ended nearer a KKT point (its
/// overall KKT error lower), written into `p.w` — a wall-time or iteration
/// limit reached just after such a polish keeps the best point found, not
/// the worse outer iterate. Returns the point's multipliers, its KKT
/// residuals and, for a polished point, what the message adds.
fn stop_point(
    p: &mut Point,
    est: Estimate,
    polished: Option<polish::Polished>,
) -> (Multipliers, KktResiduals, String) {
    match polished {
        Some(pol) => {
            p.w.copy_from_slice(&pol.w);
            let note = format!(
                " (at the last polish's point: KKT error {:.2e} against the outer iterate's {:.2e})",
                pol.kkt.overall_error(),
                est.kkt.overall_error()
            );
            (pol.multipliers, pol.kkt, note)
        }
        None => (est.multipliers, est.kkt, String::new()),
    }
}

/// Solves `nlp` from `w0` (projected into the bounds), the augmented
/// Lagrangian's multipliers starting at `warm` when given (else zero).
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    warm: Option<&Multipliers>,
    settings: &AldSettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    crate::options::check_start(nlp, w0, options)?;
    let t0 = Instant::now();
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let sched = settings.schedule();
    let tol = options.tolerances;
    let omega_star = sched.final_omega.unwrap_or(tol.stationarity);
    let eta_star = sched.final_eta.unwrap_or(tol.primal);
    let deadline = Deadline::new(options.max_time);
    let projected_rows = nlp.projected_equalities();
    let projected = settings.variant == Variant::Projected && projected_rows.iter().any(|&p| p);

    let mut rho = sched.initial_penalty;
    let mut omega = sched
        .initial_omega
        .unwrap_or(sched.omega_s * rho.powf(-sched.alpha_omega))
        .max(omega_star);
    let mut eta = sched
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
    // bounds (step lengths and accelerations differ by orders of magnitude).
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
        InnerDirection::Newton => inner.enable_newton(nlp),
        InnerDirection::Preconditioned => {
            inner.enable_preconditioner(nlp, settings.preconditioner_refresh)
        }
        InnerDirection::Auto | InnerDirection::Lbfgs => {}
    }
    let mut tangent = projected.then(|| Tangent::new(nlp));
    let mut p = Point::new(d.n_vars, d.n_eq, d.n_ineq);
    for j in 0..d.n_vars {
        p.w[j] = w0[j].clamp(lo[j], hi[j]);
    }

    let mut history = Vec::new();
    let mut iterations = Iterations::default();
    let mut violations_at_increase: Vec<f64> = Vec::new();
    let finish = |status, message, p: &Point, m, iterations, history| {
        SolveResult::finished(status, message, p.w.clone(), m, iterations, history, t0)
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

    // Every stop returns the current point with its multipliers and record.
    macro_rules! stop {
        ($status:expr, $msg:expr, $mult:expr) => {
            return Ok(finish($status, $msg, &p, $mult, iterations, history))
        };
    }

    // The starting point: restored onto c = 0 for ALDP, then evaluated.
    let restore_tol = (eta_star * 1e-2).max(1e-12);
    // What the start's gradient took: the yardstick of a first Hessian
    // evaluation's cost, before one has been timed.
    let mut gradient_time = std::time::Duration::ZERO;
    let start = (|| -> Result<bool, EvalError> {
        let mut restored = true;
        if let Some(t) = tangent.as_mut() {
            nlp.equality_constraints(&p.w, &mut p.c, &mut p.g)?;
            restored = t.restore_start(
                nlp,
                &mut p.w,
                &mut p.c,
                lo,
                hi,
                restore_tol,
                START_RESTORATION_STEPS,
            )?;
        }
        merit.value(nlp, &mut p)?;
        let t = Instant::now();
        merit.gradient(nlp, &mut p)?;
        gradient_time = t.elapsed();
        Ok(restored)
    })();
    match start {
        Err(e) => return Ok(fail_eval(e, &p, iterations, history)),
        Ok(false) => {
            let worst = p.c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            stop!(
                Status::InsufficientProgress,
                format!(
                    "the projected variant could not restore the start onto the equalities \
                     (|c| = {worst:.2e} after at most {START_RESTORATION_STEPS} Gauss–Newton steps); \
                     the plain variant needs no feasible start"
                ),
                Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq)
            );
        }
        Ok(true) => {}
    }

    // What the last Jacobi scaling took (a Hessian evaluation: seconds at
    // thousands of variables); near the limit the last scales stay. With the
    // Hessian preconditioner (either variant) the scales come from its
    // first assembly in each subproblem instead, the same Hessian at the
    // same point (precond.rs), and no second evaluation is made here.
    // Before the first, a Hessian evaluation is expected to take what
    // `nnz(H)/n` gradients take (one per variable's row of the Hessian:
    // second-order numbers cost about a gradient per Hessian column of a
    // row), so that a Hessian that outlasts the time limit is not started
    // (a 200-link arm's took 100 s under `--max-time 1`).
    let mut scales_time = nlp.hessian().map_or(std::time::Duration::ZERO, |h| {
        let per_row = h.hessian_structure().nnz() as f64 / d.n_vars.max(1) as f64;
        gradient_time.mul_f64(per_row.max(1.0))
    });
    let own_scales = inner.has_preconditioner();
    loop {
        if !own_scales && deadline.allows(scales_time) {
            let t = Instant::now();
            if let Some(scale) = jacobi_scales(nlp, &mut merit, &p) {
                inner.set_scales(&scale);
            }
            scales_time = t.elapsed();
        }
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
            restore_tol,
            (iterations.outer, &mut *observer),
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
            ..Default::default()
        };
        observer.observe(&record);
        history.push(record);
        iterations.outer += 1;

        // A failed polish that ended nearer a KKT point than the iterate:
        // the point a stop below returns, and if `restart` (far nearer,
        // `polish_restart`) the next subproblem's start.
        let mut polished: Option<polish::Polished> = None;
        let mut restart = false;
        let done = |k: &KktResiduals| k.is_converged(&tol);
        // Polish once multipliers have been estimated (not at the start).
        if settings.polish
            && !deadline.passed()
            && iterations.outer > 1
            && !done(&est.kkt)
            && est.kkt.primal_infeasibility <= settings.polish_threshold
        {
            match polish::polish(
                nlp,
                &p.w,
                &est.multipliers,
                &est.kkt,
                &tol,
                settings.polish_steps,
                &deadline,
                // A polish step evaluates the Hessian and factorizes a
                // larger matrix: at least what the inner solver's or the
                // Jacobi scaling's last Hessian took.
                inner.second_order_time().max(scales_time),
            ) {
                Ok(Some(pol)) if done(&pol.kkt) => {
                    let msg = format!(
                        "after {} polish step{}: primal infeasibility {:.2e}, stationarity {:.2e}",
                        pol.steps,
                        if pol.steps == 1 { "" } else { "s" },
                        pol.kkt.primal_infeasibility,
                        pol.kkt.stationarity
                    );
                    if let Some(last) = history.last_mut() {
                        last.note = Some(format!("polished in {} Newton steps", pol.steps));
                        last.primal_infeasibility = pol.kkt.primal_infeasibility;
                        last.stationarity = pol.kkt.stationarity;
                        last.objective = pol.kkt.objective;
                    }
                    p.w.copy_from_slice(&pol.w);
                    stop!(Status::Converged, msg, pol.multipliers);
                }
                // A polish that fails leaves the augmented Lagrangian to go
                // on, from the polished point if that is far closer to a
                // KKT point (`polish_restart`).
                Ok(Some(pol)) if pol.kkt.overall_error() < est.kkt.overall_error() => {
                    restart = settings.polish_restart
                        && tangent.is_none()
                        && pol.kkt.overall_error() < RESTART_GAIN * est.kkt.overall_error();
                    if restart {
                        if let Some(last) = history.last_mut() {
                            let restart_note = format!(
                                "polish failed at KKT error {:.2e} (from {:.2e}); the next subproblem starts from its point",
                                pol.kkt.overall_error(),
                                est.kkt.overall_error()
                            );
                            last.note = Some(match last.note.take() {
                                Some(inner_stop) => format!("{inner_stop}; {restart_note}"),
                                None => restart_note,
                            });
                        }
                    }
                    polished = Some(pol);
                }
                Ok(_) | Err(_) => {}
            }
        }
        if done(&est.kkt) {
            let msg = format!(
                "primal infeasibility {:.2e}, stationarity {:.2e}",
                est.kkt.primal_infeasibility, est.kkt.stationarity
            );
            stop!(Status::Converged, msg, est.multipliers);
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
            let (multipliers, kkt, note) = stop_point(&mut p, est, polished);
            let msg = format!(
                "{msg}: primal infeasibility {:.2e}, stationarity {:.2e}{note}",
                kkt.primal_infeasibility, kkt.stationarity
            );
            return Ok(finish(status, msg, &p, multipliers, iterations, history));
        }

        if violation <= eta {
            merit.update_multipliers(&p.c, &p.g);
            omega = (omega * rho.powf(-sched.beta_omega)).max(omega_star);
            eta = (eta * rho.powf(-sched.beta_eta)).max(eta_star);
        } else {
            // Local infeasibility: the violation no longer falls as the
            // penalty grows (by less than 1 % over the last two increases,
            // at a penalty of 1e6 or more).
            violations_at_increase.push(violation);
            let stagnant = rho >= 1e6
                && violations_at_increase.len() >= 3
                && violation > 0.99 * violations_at_increase[violations_at_increase.len() - 3];
            if stagnant || rho >= settings.max_penalty {
                let why = if stagnant {
                    format!("as the penalty grows to {rho:.1e}")
                } else {
                    format!("with the penalty at its limit {rho:.1e}")
                };
                let (status, msg) = stagnation(est.kkt.primal_infeasibility, tol.primal, &why);
                let (multipliers, _, note) = stop_point(&mut p, est, polished);
                stop!(status, format!("{msg}{note}"), multipliers);
            }
            rho = (rho * sched.penalty_factor).min(settings.max_penalty);
            merit.rho = rho;
            omega = (sched.omega_s * rho.powf(-sched.alpha_omega)).max(omega_star);
            eta = (sched.eta_s * rho.powf(-sched.alpha_eta)).max(eta_star);
        }
        // The projected equalities' multipliers are the least-squares ones
        // (the others follow the schedule above).
        for (i, l) in est.multipliers.lambda.iter().enumerate() {
            if merit.projected[i] {
                merit.lambda[i] = *l;
            }
        }
        if let Some(pol) = polished.filter(|_| restart) {
            p.w.copy_from_slice(&pol.w);
            merit.lambda.copy_from_slice(&pol.multipliers.lambda);
            merit.mu.copy_from_slice(&pol.multipliers.mu);
        }
        if let Err(e) = merit
            .value(nlp, &mut p)
            .and_then(|_| merit.gradient(nlp, &mut p))
        {
            return Ok(fail_eval(e, &p, iterations, history));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A violation that stops falling far above the tolerance is reported
    /// as infeasibility; one within ten times the tolerance as a stall,
    /// with both figures in the message.
    #[test]
    fn a_stalled_violation_near_the_tolerance_is_not_called_infeasible() {
        let (s, msg) = stagnation(0.3, 1e-6, "as the penalty grows to 1.0e6");
        assert_eq!(s, Status::Infeasible);
        assert!(msg.contains("3.00e-1"), "{msg}");
        let (s, msg) = stagnation(1.62e-6, 1e-6, "as the penalty grows to 3.0e6");
        assert_eq!(s, Status::InsufficientProgress);
        assert!(msg.contains("1.62e-6") && msg.contains("1.0e-6"), "{msg}");
    }
}
