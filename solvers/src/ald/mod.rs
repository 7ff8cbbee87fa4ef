//! ALD: the thesis's augmented Lagrangian with L-BFGS and gradient
//! projection (docs/formulation.md §4.1; thesis Fig. 3.4, eq. 4.49–4.65, annex A).
//! Written by hand: no optimization crate inside.
//!
//! Outer loop (`outer.rs`, an iteration state of the common driver):
//! Powell–Hestenes–Rockafellar augmented Lagrangian `Φ` over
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
mod outer;
mod polish;
mod polish_kkt;
mod precond;
pub mod settings;
mod tangent;

pub use settings::{
    AldSettings, InnerDirection, NewtonInequalities, PenaltyRows, Preset, Schedule,
    ScheduleChanges, Variant,
};

use crate::bounds::bound_multipliers;
use crate::driver::{drive, Run};
use crate::error::EvalError;
use crate::kkt::{self, KktResiduals};
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::SolveOptions;
use crate::result::{Multipliers, SolveResult, Status};
use merit::{Merit, Point};
use outer::Ald;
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
    for ((&r, &c), &v) in js.eq.rows.iter().zip(&js.eq.cols).zip(&jc) {
        if !merit.projected[r] {
            diag[c] += merit.rho * v * v;
        }
    }
    for ((&r, &c), &v) in js.ineq.rows.iter().zip(&js.ineq.cols).zip(&jg) {
        if mu[r] > 0.0 {
            diag[c] += merit.rho_ineq(r) * v * v;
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
/// `Infeasible` (locally) only where the point is evidence of it
/// (`stationary`: a stationary point of the violation,
/// [`crate::infeasibility`]) and `inf` is beyond [`STALL_FACTOR`] times
/// the tolerance `tol`; otherwise the solve stalled short of feasibility.
fn stagnation(inf: f64, tol: f64, stationary: bool, why: &str) -> (Status, String) {
    if inf <= STALL_FACTOR * tol {
        (
            Status::InsufficientProgress,
            format!("the violation stays at {inf:.2e}, just above the tolerance {tol:.1e}, {why}"),
        )
    } else if !stationary {
        (
            Status::InsufficientProgress,
            format!(
                "the violation stays at {inf:.2e} {why}, at a point where it could still fall \
                 (not a stationary point of the violation)"
            ),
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
    let run = Run::new(options, observer);
    let mut state = Ald::new(nlp, w0, warm, settings, &run);
    Ok(drive(&mut state, run))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A violation that stops falling far above the tolerance is reported
    /// as infeasibility; one within ten times the tolerance as a stall,
    /// with both figures in the message.
    #[test]
    fn a_stalled_violation_near_the_tolerance_is_not_called_infeasible() {
        let (s, msg) = stagnation(0.3, 1e-6, true, "as the penalty grows to 1.0e6");
        assert_eq!(s, Status::Infeasible);
        assert!(msg.contains("3.00e-1"), "{msg}");
        let (s, msg) = stagnation(0.3, 1e-6, false, "as the penalty grows to 1.0e6");
        assert_eq!(s, Status::InsufficientProgress);
        assert!(msg.contains("could still fall"), "{msg}");
        let (s, msg) = stagnation(1.62e-6, 1e-6, true, "as the penalty grows to 3.0e6");
        assert_eq!(s, Status::InsufficientProgress);
        assert!(msg.contains("1.62e-6") && msg.contains("1.0e-6"), "{msg}");
    }
}
