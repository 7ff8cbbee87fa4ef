//! SQP on Clarabel (docs/formulation.md §4, item 3): a line-search SQP whose QP
//! subproblems (`qp.rs`) Clarabel solves, globalized by a filter
//! (`filter.rs`) backed by the ℓ1 merit function
//! `φ_ν = f + ν(‖c‖₁ + ‖max(g, 0)‖₁)` with Armijo backtracking (or by the
//! merit alone), with an elastic (ℓ1-relaxed) QP whenever a QP is not
//! solved. `B` is the exact Lagrangian Hessian made positive definite, or
//! damped BFGS.
//! Multipliers come from the QP duals; convergence is decided by the
//! common KKT evaluator.

mod convexify;
mod filter;
mod qp;
pub mod settings;

use std::time::Instant;

pub use settings::{Convexification, Globalization, HessianKind, SqpSettings};

use crate::bounds::bound_multipliers;
use crate::error::EvalError;
use crate::kkt::{self, KktResiduals};
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::{Deadline, SolveOptions};
use crate::result::{IterationRecord, Iterations, Multipliers, Phase, SolveResult, Status};
use crate::symmetric::{GramPlan, Symmetric};
use convexify::{convexify, Modification};

/// `‖c‖₁ + ‖max(g, 0)‖₁`.
/// Below this primal infeasibility (near a solution, where the duals tell
/// the active set), where `H + ρAᵀA` is not positive definite `B` is the
/// least blend of `H` with its convexification that `ρAᵀA` completes
/// (`BLENDS`), and the merit is non-monotone. (Also
/// requiring a full last step, or stationarity ≤ 1e-3, was tried: either
/// keeps pkm-line-n10 from converging.)
const LOCAL_PHASE: f64 = 1e-4;

/// The blends `t` of `B = H + t(C − H)` between the exact Hessian `H` and
/// its element-wise convexification `C`, tried in turn where `H + ρAᵀA` is
/// not positive definite. Per element, `t` scales each negative eigenvalue
/// by `1 − 2t` (clipped to zero at ½, mirrored at 1) and leaves the positive
/// ones; with the active constraints' `ρAᵀA` a small blend often suffices,
/// and the less `B` departs from `H` the nearer the step is to Newton's.
/// Mirroring at once (t = 1 alone) made the steps converge linearly: on
/// serial3r-line 1000 full steps did not reach 1e-6 stationarity; with
/// these five it converges in 223 (one sweep of the 12 bundled problems:
/// 12 converge, against 10). Only in the local phase: when the far field
/// had no `ρAᵀA` to complete a blend below 1, `B` was nearly singular along
/// the stages' negative curvature there, and with the blends there too
/// pkm-line ended `insufficient_progress` (not tried again since the far
/// field has its `ρAᵀA`).
const BLENDS: [f64; 5] = [0.1, 0.25, 0.5, 0.75, 1.0];

/// A multiplier above this fraction of the largest counts as active.
const ACTIVE_DUAL: f64 = 1e-6;

/// The QP is solved to this fraction of the current KKT error (between
/// Clarabel's default 1e-8 and 1e-11): near a solution the QP duals' error
/// would otherwise be the floor of the stationarity (at the default
/// tolerance about 300 times that tolerance, relative to multipliers of
/// 1e3–1e4), while tight QPs far from it cost Clarabel iterations at
/// large N for nothing — an inexact SQP's forcing sequence.
const QP_FORCING: f64 = 1e-4;

/// In the local phase, an iteration that does not bring the stationarity
/// below this fraction of the last one tightens the QP tolerance a
/// hundredfold (to 1e-11 at most): where the forcing above is not enough,
/// the stall of the stationarity says that the QP duals are its floor.
const STALL_RATIO: f64 = 0.5;
const STALL_TIGHTENING: f64 = 1e-2;
/// Only a stall below this stationarity counts (above it the SQP is still
/// finding its way, and its stationarity goes up and down for other reasons).
const STALL_ZONE: f64 = 1e-3;

/// Merits remembered by the non-monotone line search of the local phase.
const NONMONOTONE_MEMORY: usize = 4;

/// A step lands on a bound it ends within this distance of (relative to
/// the bound's size): Clarabel, an interior-point method, stops just short
/// of a bound its step reaches (within its tolerance, ~1e-8).
const LANDING_BAND: f64 = 1e-7;

/// A feasible point that is not stationary is tried with every variable
/// within this distance of a bound that the Lagrangian's gradient pushes
/// against moved onto it ([`snap_onto_bounds`]). A wider landing band
/// instead (1e-6) kept serial3r-heavy (single shooting) and
/// serial3r-energy-only (multiple shooting) from converging.
const SNAP_BAND: f64 = 1e-5;

/// Whether `x` lies within `band` of the finite bound `b` (relative to `b`).
fn near_bound(x: f64, b: f64, band: f64) -> bool {
    b.is_finite() && (x - b).abs() <= band * b.abs().max(1.0)
}

/// `out`: `w` with every variable that lies within [`SNAP_BAND`] of a bound,
/// but not on it, and that the gradient `r` of the Lagrangian pushes against
/// that bound, moved onto it. Returns whether any was moved.
fn snap_onto_bounds(w: &[f64], r: &[f64], lo: &[f64], hi: &[f64], out: &mut [f64]) -> bool {
    let mut moved = false;
    for j in 0..w.len() {
        out[j] = w[j];
        for (b, pushes) in [(lo[j], r[j] > 0.0), (hi[j], r[j] < 0.0)] {
            if pushes && w[j] != b && near_bound(w[j], b, SNAP_BAND) {
                out[j] = b;
                moved = true;
            }
        }
    }
    moved
}

fn infeasibility_l1(c: &[f64], g: &[f64]) -> f64 {
    c.iter().map(|v| v.abs()).sum::<f64>() + g.iter().map(|v| v.max(0.0)).sum::<f64>()
}

/// The point's evaluations.
struct Eval {
    f: f64,
    c: Vec<f64>,
    g: Vec<f64>,
}

fn evaluate(nlp: &dyn Nlp, w: &[f64], e: &mut Eval) -> Result<(), EvalError> {
    e.f = nlp.objective(w)?;
    nlp.constraints(w, &mut e.c, &mut e.g)?;
    if !e.f.is_finite() || e.c.iter().chain(&e.g).any(|v| !v.is_finite()) {
        return Err(EvalError::NonFinite {
            quantity: crate::Quantity::Objective,
            index: 0,
        });
    }
    Ok(())
}

/// Solves `nlp` from `w0` (projected into the bounds), the multipliers
/// starting at `warm` when given (else zero).
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    warm: Option<&Multipliers>,
    settings: &SqpSettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    crate::options::check_start(nlp, w0, options)?;
    let t0 = Instant::now();
    let d = nlp.dims();
    let (n, ne, ni) = (d.n_vars, d.n_eq, d.n_ineq);
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let tol = options.tolerances;
    let deadline = Deadline::new(options.max_time);
    let js = nlp.jacobian_structure();
    let exact = match settings.hessian {
        HessianKind::Exact => nlp.hessian(),
        HessianKind::Bfgs => None,
    };
    let hs = exact.map(|h| h.hessian_structure());
    let mut hv = vec![0.0; hs.as_ref().map_or(0, |p| p.nnz())];
    // The exact Hessian's values and its element-wise convexification's,
    // for the blends between them.
    let mut hv_exact = hv.clone();
    let mut hv_convex = hv.clone();
    // B: sparse when the exact Hessian is (multiple shooting), else dense;
    // the Gram matrix and the convexification's trial share its storage.
    let mut bmat = match &hs {
        Some(p) => Symmetric::for_problem(n, p, &js)?,
        None => Symmetric::dense(n),
    };
    let mut scratch = bmat.clone();
    let mut gram = bmat.clone();
    let gram_plans = (
        GramPlan::new(&gram, &js.eq)?,
        GramPlan::new(&gram, &js.ineq)?,
    );
    if exact.is_none() {
        for i in 0..n {
            bmat.values[i * n + i] = 1.0;
        }
    }
    let mut w: Vec<f64> = (0..n).map(|j| w0[j].clamp(lo[j], hi[j])).collect();
    let mut m = warm
        .cloned()
        .unwrap_or_else(|| Multipliers::zeros(n, ne, ni));
    m.mu.iter_mut().for_each(|u| *u = u.max(0.0));
    let mut m_snap = m.clone();
    let mut cur = Eval {
        f: 0.0,
        c: vec![0.0; ne],
        g: vec![0.0; ni],
    };
    let mut trial = Eval {
        f: 0.0,
        c: vec![0.0; ne],
        g: vec![0.0; ni],
    };
    let (mut grad, mut jc, mut jg) = (
        vec![0.0; n],
        vec![0.0; js.eq.nnz()],
        vec![0.0; js.ineq.nnz()],
    );
    let mut r = vec![0.0; n];
    let mut wt = vec![0.0; n];
    let mut nu = settings.initial_merit_penalty;
    let mut history = Vec::new();
    let mut iterations = Iterations::default();
    let mut qp_time = std::time::Duration::ZERO;
    let mut qps = qp::QpWorkspace::until(deadline);

    let finish = |status, message, w: &[f64], m, iterations, history, qp_time| {
        let mut r = SolveResult::finished(status, message, w.to_vec(), m, iterations, history, t0);
        r.timings.add(Phase::QpSolve, qp_time);
        r
    };
    // Every stop returns the current point with its record.
    macro_rules! stop {
        ($status:expr, $msg:expr) => {
            return Ok(finish($status, $msg, &w, m, iterations, history, qp_time))
        };
    }
    // A Hessian or Jacobian entry outside the pattern they declared.
    macro_rules! try_pattern {
        ($e:expr) => {
            if let Err(e) = $e {
                let msg = format!("the problem's sparsity patterns are inconsistent: {e}");
                stop!(Status::EvaluationError, msg);
            }
        };
    }
    macro_rules! try_eval {
        ($e:expr) => {
            match $e {
                Ok(v) => v,
                Err(e) => {
                    let msg = format!("evaluation failed: {e}");
                    stop!(Status::EvaluationError, msg);
                }
            }
        };
    }
    try_eval!(evaluate(nlp, &w, &mut cur));
    try_eval!(nlp.gradient(&w, &mut grad));
    try_eval!(nlp.jacobian_values(&w, &mut jc, &mut jg));
    let mut last_step = None;
    let mut last_note = None;
    let mut recent: Vec<f64> = Vec::with_capacity(NONMONOTONE_MEMORY + 1);
    let mut flt = filter::Filter::new(infeasibility_l1(&cur.c, &cur.g));
    let mut local = false;
    // The absolute weight of `AᵀA` in `B` and the inequality rows in it.
    let mut gram_weight = 0.0;
    let mut in_gram = vec![false; ni];
    let mut stall_tolerance = qp::DEFAULT_QP_TOLERANCE;
    let mut last_stationarity = f64::INFINITY;
    loop {
        // Judge the current point with the common evaluator.
        try_eval!(nlp.lagrangian_gradient(&w, 1.0, &m.lambda, &m.mu, &mut r));
        bound_multipliers(&w, &r, lo, hi, &mut m);
        let mut k: KktResiduals = try_eval!(kkt::evaluate(nlp, &w, &m));
        let done = |k: &KktResiduals| k.is_converged(&tol);
        // Feasible but not stationary, with variables just inside bounds
        // that the gradient pushes against (a QP's interior-point step
        // stops short of a bound by its tolerance over the bound's dual, and
        // more than the landing band where that dual is small): the point
        // with them on their bounds, kept only if it is converged.
        // A point that cannot be evaluated is simply not taken.
        if !done(&k)
            && k.primal_infeasibility <= tol.primal
            && snap_onto_bounds(&w, &r, lo, hi, &mut wt)
            && nlp
                .lagrangian_gradient(&wt, 1.0, &m.lambda, &m.mu, &mut r)
                .is_ok()
        {
            m_snap.clone_from(&m);
            bound_multipliers(&wt, &r, lo, hi, &mut m_snap);
            if let Some(ks) = kkt::evaluate(nlp, &wt, &m_snap).ok().filter(|ks| done(ks)) {
                w.copy_from_slice(&wt);
                std::mem::swap(&mut m, &mut m_snap);
                k = ks;
                last_note = Some("variables just inside bounds placed on them".to_string());
            }
        }
        let record = IterationRecord {
            outer: iterations.outer,
            inner: iterations.inner,
            objective: k.objective,
            primal_infeasibility: k.primal_infeasibility,
            stationarity: k.stationarity,
            penalty: Some(nu),
            multiplier_norm: Some(
                m.lambda
                    .iter()
                    .chain(&m.mu)
                    .fold(0.0f64, |a, v| a.max(v.abs())),
            ),
            step: last_step,
            note: last_note.take(),
            ..Default::default()
        };
        observer.observe(&record);
        history.push(record);
        let summary = format!(
            "primal infeasibility {:.2e}, stationarity {:.2e}",
            k.primal_infeasibility, k.stationarity
        );
        if done(&k) {
            stop!(Status::Converged, summary);
        }
        if deadline.passed() {
            let msg = format!("the wall-time limit was reached: {summary}");
            stop!(Status::MaxTime, msg);
        }
        if iterations.outer >= settings.max_iterations {
            let msg = format!("{} iterations: {summary}", iterations.outer);
            stop!(Status::MaxIterations, msg);
        }

        // B: the exact Hessian, convexified; or the BFGS matrix.
        if let (Some(h), Some(p)) = (exact, &hs) {
            try_eval!(h.hessian_values(&w, 1.0, &m.lambda, &m.mu, &mut hv));
            bmat.fill_zero();
            try_pattern!(bmat.add_lower(p, &hv));
            // At every iterate, Aᵀ A over the equalities, the inequalities
            // with positive multipliers and the active bounds (see
            // `convexify`): where `H + ρAᵀA` is positive definite the step is
            // Newton's for the multipliers' active set. Where it is not, the
            // element-wise convexification (see below) or a shift, without
            // `AᵀA` far from a solution. With the
            // augmentation only in the local phase, the far field ran on the
            // mirror C, which converges linearly: the manipulator at N = 1000
            // (multiple shooting) took 11 iterations instead of 5, and the 12
            // bundled problems 1 245 in multiple shooting instead of 1 016.
            gram.fill_zero();
            in_gram.fill(false);
            local = k.primal_infeasibility <= LOCAL_PHASE;
            // Clarabel's duals of inactive rows are tiny but positive:
            // a row is active when its multiplier is not negligible.
            let y_max =
                m.mu.iter()
                    .chain(&m.z_lo)
                    .chain(&m.z_hi)
                    .fold(1.0f64, |a, v| a.max(*v));
            let active = ACTIVE_DUAL * y_max;
            gram.add_gram(&gram_plans.0, &jc, |_| true, 1.0);
            for (a, u) in in_gram.iter_mut().zip(&m.mu) {
                *a = *u > active;
            }
            gram.add_gram(&gram_plans.1, &jg, |i| in_gram[i], 1.0);
            for j in 0..n {
                if m.z_lo[j] > active || m.z_hi[j] > active {
                    try_pattern!(gram.add(j, j, 1.0));
                }
            }
            // Far from a solution, where no ρ makes `H + ρAᵀA` positive
            // definite, `B` is convexified without `AᵀA` (a shift on top of
            // the largest ρAᵀA drowned H there: with `convexification =
            // "shift"` pkm-line-uniform stalled at stationarity 1e-3).
            let mut convexified = match convexify(&mut bmat, &gram, &mut scratch, local) {
                None if !local => {
                    gram.fill_zero();
                    in_gram.fill(false);
                    convexify(&mut bmat, &gram, &mut scratch, true)
                }
                c => c,
            };
            // The blend `B` was built from, if any (the note names it).
            let mut blended = None;
            // Where only a shift works, the shift would drown the small
            // curvatures: a blend of H with the problem's element-wise
            // convexification C instead, if it offers one — near a solution
            // the least of `BLENDS` for which B + ρAᵀA is positive definite,
            // farther away C itself (shifted in turn only if even C needs it).
            if matches!(
                convexified.map(|c| c.modification),
                Some(Modification::Shifted { .. })
            ) && settings.convexification == Convexification::ElementWise
                && try_eval!(h.convex_hessian_values(&w, 1.0, &m.lambda, &m.mu, &mut hv_convex))
            {
                hv_exact.copy_from_slice(&hv);
                let blends: &[f64] = if local { &BLENDS } else { &[1.0] };
                for &t in blends {
                    for ((v, x), c) in hv.iter_mut().zip(&hv_exact).zip(&hv_convex) {
                        *v = x + t * (c - x);
                    }
                    bmat.fill_zero();
                    try_pattern!(bmat.add_lower(p, &hv));
                    blended = Some(t);
                    convexified = convexify(&mut bmat, &gram, &mut scratch, true);
                    if matches!(
                        convexified.map(|c| c.modification),
                        Some(Modification::None | Modification::Augmented { .. })
                    ) {
                        break;
                    }
                }
            }
            let modification = convexified.map(|c| match (c.modification, blended) {
                (Modification::None | Modification::Augmented { .. }, Some(blend)) => {
                    Modification::ElementWise { blend }
                }
                (m, _) => m,
            });
            // Where B is `H + ρAᵀA` the step is Newton's, and so, with the
            // augmentation removed, are the QP's multipliers. Removing it
            // where B is a blend or shifted too made pkm-via (single
            // shooting) crawl at primal infeasibility 1e-4 for 1000
            // iterations instead of converging.
            gram_weight = match (modification, convexified) {
                (Some(Modification::Augmented { .. }), Some(c)) => c.gram_weight,
                _ => 0.0,
            };
            match modification {
                None => {
                    let msg = format!(
                        "the Lagrangian Hessian could not be made positive definite: {summary}"
                    );
                    stop!(Status::NumericalError, msg);
                }
                // Even the last blend needed a shift: B is that blend, shifted.
                Some(Modification::Shifted { rho, delta }) => {
                    let (base, c) = match blended {
                        Some(t) => (
                            format!("H + {t}·(C − H)"),
                            ", C the element-wise convexified H",
                        ),
                        None => ("H".to_string(), ""),
                    };
                    last_note = Some(format!(
                        "B = {base} + {rho:.0e}·AᵀA + {delta:.0e}·I (relative){c}: \
                         the Newton step is modified"
                    ))
                }
                Some(Modification::ElementWise { blend }) => {
                    last_note = Some(format!(
                        "B = H + {blend}·(C − H), C the element-wise convexified H: \
                         the Newton step is modified"
                    ))
                }
                Some(_) => {}
            }
        }
        let lin = qp::Linearization {
            b: &bmat,
            grad: &grad,
            c: &cur.c,
            g: &cur.g,
            structure: &js,
            jc: &jc,
            jg: &jg,
            w: &w,
            lo,
            hi,
        };
        if !local {
            stall_tolerance = qp::DEFAULT_QP_TOLERANCE;
        } else if k.stationarity <= STALL_ZONE && k.stationarity > STALL_RATIO * last_stationarity {
            stall_tolerance = (stall_tolerance * STALL_TIGHTENING).max(qp::TIGHTEST_QP_TOLERANCE);
        }
        last_stationarity = k.stationarity;
        let qp_tolerance =
            (QP_FORCING * k.stationarity.max(k.primal_infeasibility)).min(stall_tolerance);
        let step = timed_qp(
            &mut qps,
            &lin,
            settings,
            qp_tolerance,
            &mut qp_time,
            &mut iterations,
        );
        let Some(mut step) = step else {
            if qps.out_of_time {
                let msg = format!("the wall-time limit was reached in a QP: {summary}");
                stop!(Status::MaxTime, msg);
            }
            let msg = format!("the QP and its elastic relaxation both failed: {summary}");
            stop!(Status::NumericalError, msg);
        };
        if step.elastic {
            last_note = Some(format!("elastic QP (Clarabel: {:?})", step.status));
        } else {
            // The QP's duals with B's `ρAᵀA` are off by ρ times the rows' values.
            step.remove_augmentation(&lin, gram_weight, &in_gram);
        }

        // ℓ1 merit: penalty above the QP multipliers, directional derivative.
        let ymax = step
            .lambda
            .iter()
            .chain(&step.mu)
            .fold(0.0f64, |a, v| a.max(v.abs()));
        if nu < 1.1 * ymax {
            nu = 2.0 * ymax;
        }
        let mut lc = cur.c.clone();
        let mut lg = cur.g.clone();
        js.eq.mul_add(&jc, &step.d, &mut lc);
        js.ineq.mul_add(&jg, &step.d, &mut lg);
        let m0 = infeasibility_l1(&cur.c, &cur.g);
        // ∇fᵀd: the filter's switching condition; with the change of the
        // ℓ1 infeasibility, the merit's directional derivative.
        let f_slope = grad.iter().zip(&step.d).map(|(a, b)| a * b).sum::<f64>();
        let slope = f_slope + nu * (infeasibility_l1(&lc, &lg) - m0);
        let phi = cur.f + nu * m0;
        // Non-monotone (watchdog) reference: the largest merit of the last
        // few iterates at the current ν, so that a full Newton step that
        // the ℓ1 merit would reject (the Maratos effect) can pass.
        recent.push(phi);
        if recent.len() > NONMONOTONE_MEMORY {
            recent.remove(0);
        }
        let phi_ref = if local {
            recent.iter().copied().fold(phi, f64::max)
        } else {
            phi
        };
        let land = |d: &[f64], alpha: f64, wt: &mut [f64]| {
            for j in 0..n {
                let x = (w[j] + alpha * d[j]).clamp(lo[j], hi[j]);
                wt[j] = if near_bound(x, lo[j], LANDING_BAND) {
                    lo[j]
                } else if near_bound(x, hi[j], LANDING_BAND) {
                    hi[j]
                } else {
                    x
                };
            }
        };
        let merit = |e: &Eval| e.f + nu * infeasibility_l1(&e.c, &e.g);
        // The filter first (where chosen); the ℓ1 merit, with its
        // second-order correction, when the filter rejects every length.
        let use_filter = settings.globalization == Globalization::Filter;
        let mut verdict = filter::Acceptance::Rejected;
        let mut alpha = 1.0;
        let mut accepted = false;
        if use_filter {
            for _ in 0..settings.max_backtracks {
                land(&step.d, alpha, &mut wt);
                if evaluate(nlp, &wt, &mut trial).is_ok() {
                    let theta = infeasibility_l1(&trial.c, &trial.g);
                    verdict = flt.judge(m0, cur.f, f_slope, alpha, theta, trial.f);
                    if verdict != filter::Acceptance::Rejected {
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                alpha = 1.0;
                flt = filter::Filter::new(m0);
            }
        }
        for attempt in 0..settings.max_backtracks {
            if accepted {
                break;
            }
            land(&step.d, alpha, &mut wt);
            let ok = evaluate(nlp, &wt, &mut trial).is_ok();
            if ok && merit(&trial) <= phi_ref + settings.armijo * alpha * slope.min(0.0) {
                accepted = true;
                break;
            }
            // A rejected full step near a solution: the second-order
            // correction (Nocedal & Wright, section 18.3) re-solves the QP with the
            // constraints' curvature along `d`, `J d̂ + c(w + d) − J d = 0`,
            // and tries `w + d̂` before backtracking — the remedy for the
            // Maratos effect of the ℓ1 merit.
            if ok && attempt == 0 && local {
                let mut c2 = trial.c.clone();
                let mut g2 = trial.g.clone();
                let minus_d: Vec<f64> = step.d.iter().map(|v| -v).collect();
                js.eq.mul_add(&jc, &minus_d, &mut c2);
                js.ineq.mul_add(&jg, &minus_d, &mut g2);
                let soc_lin = qp::Linearization {
                    c: &c2,
                    g: &g2,
                    ..lin
                };
                let soc = timed_qp(
                    &mut qps,
                    &soc_lin,
                    settings,
                    qp_tolerance,
                    &mut qp_time,
                    &mut iterations,
                );
                if let Some(soc) = soc.filter(|s| !s.elastic) {
                    land(&soc.d, 1.0, &mut wt);
                    if evaluate(nlp, &wt, &mut trial).is_ok()
                        && merit(&trial) <= phi + settings.armijo * slope.min(0.0)
                    {
                        accepted = true;
                        last_note = Some("second-order correction".to_string());
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if verdict == filter::Acceptance::Infeasibility {
            flt.add(m0, cur.f);
        }
        // The filter was tried and rejected every length: the merit decided.
        if use_filter && verdict == filter::Acceptance::Rejected && accepted {
            last_note.get_or_insert_with(|| "the filter rejected the step; ℓ1 merit".to_string());
        }
        if !accepted {
            if qps.out_of_time || deadline.passed() {
                let msg = format!("the wall-time limit was reached in the line search: {summary}");
                stop!(Status::MaxTime, msg);
            }
            let msg = format!("the merit line search failed: {summary}");
            stop!(Status::InsufficientProgress, msg);
        }
        // Multipliers move with the step; B (BFGS) is updated.
        for i in 0..ne {
            m.lambda[i] += alpha * (step.lambda[i] - m.lambda[i]);
        }
        for i in 0..ni {
            m.mu[i] += alpha * (step.mu[i] - m.mu[i]);
        }
        let old_w = std::mem::replace(&mut w, wt.clone());
        std::mem::swap(&mut cur, &mut trial);
        try_eval!(nlp.gradient(&w, &mut grad));
        try_eval!(nlp.jacobian_values(&w, &mut jc, &mut jg));
        if exact.is_none() {
            let mut y_new = vec![0.0; n];
            let mut y_old = vec![0.0; n];
            try_eval!(nlp.lagrangian_gradient(&w, 1.0, &m.lambda, &m.mu, &mut y_new));
            try_eval!(nlp.lagrangian_gradient(&old_w, 1.0, &m.lambda, &m.mu, &mut y_old));
            let s: Vec<f64> = (0..n).map(|j| w[j] - old_w[j]).collect();
            let y: Vec<f64> = (0..n).map(|j| y_new[j] - y_old[j]).collect();
            damped_bfgs(&mut bmat.values, n, &s, &y);
        }
        last_step = Some(alpha);
        iterations.outer += 1;
    }
}

/// One QP solve, timed and counted (an inner iteration; Clarabel's
/// interior-point iterations).
fn timed_qp(
    qps: &mut qp::QpWorkspace,
    lin: &qp::Linearization<'_>,
    settings: &SqpSettings,
    tolerance: f64,
    qp_time: &mut std::time::Duration,
    iterations: &mut Iterations,
) -> Option<qp::QpStep> {
    let t = Instant::now();
    let step = qps.solve(
        lin,
        settings.elastic_penalty,
        settings.qp_max_iterations,
        tolerance,
    );
    *qp_time += t.elapsed();
    iterations.qp = qps.interior_iterations;
    iterations.inner += 1;
    step
}

/// Powell's damped BFGS update of the dense `B` (stays positive definite).
fn damped_bfgs(b: &mut [f64], n: usize, s: &[f64], y: &[f64]) {
    let bs: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| b[i * n + j] * s[j]).sum())
        .collect();
    let sbs: f64 = s.iter().zip(&bs).map(|(a, b)| a * b).sum();
    if !(sbs > 0.0) {
        return;
    }
    let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
    let theta = if sy >= 0.2 * sbs {
        1.0
    } else {
        0.8 * sbs / (sbs - sy)
    };
    let r: Vec<f64> = (0..n)
        .map(|i| theta * y[i] + (1.0 - theta) * bs[i])
        .collect();
    let sr: f64 = s.iter().zip(&r).map(|(a, b)| a * b).sum();
    if !(sr > 0.0) {
        return;
    }
    for i in 0..n {
        for j in 0..n {
            b[i * n + j] += r[i] * r[j] / sr - bs[i] * bs[j] / sbs;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_variables_pushed_against_a_near_bound_are_snapped() {
        let lo = [0.0, 0.0, 0.0, f64::NEG_INFINITY, 0.0];
        let hi = [3.0, 3.0, 3.0, 3.0, 1.0];
        // Just inside hi, pushed up; just inside hi, pulled down; on lo;
        // just inside an infinite lo with r pushing down; far from both.
        let w = [3.0 - 3.5e-7, 3.0 - 3.5e-7, 0.0, -1e-30, 0.5];
        let r = [-1.0, 1.0, 1.0, 1.0, -1.0];
        let mut out = [f64::NAN; 5];
        assert!(snap_onto_bounds(&w, &r, &lo, &hi, &mut out));
        assert_eq!(out, [3.0, w[1], 0.0, w[3], 0.5]);
        // Beyond the band (relative to the bound's size): untouched.
        let w = [3.0 - 4.0 * SNAP_BAND, 0.5, 0.0, 0.0, 0.5];
        assert!(!snap_onto_bounds(&w, &r, &lo, &hi, &mut out));
        assert_eq!(out, w);
    }
}
