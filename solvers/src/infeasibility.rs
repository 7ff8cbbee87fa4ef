//! Evidence of local infeasibility. A backend calls a problem `infeasible`
//! only at a point that is, to first order, a minimizer of the violation
//! `v(w) = ½‖c(w)‖² + ½‖max(g(w), 0)‖²` over the bounds while `v > 0` —
//! not merely where its own iteration stopped reducing the violation (a
//! line search that fails at a large penalty, a subproblem that argmin
//! could not minimize). Elsewhere the violation could still fall, and the
//! honest status is `insufficient_progress`.
//!
//! The projected gradient of `v` is measured against what it would be
//! without cancellation between rows, `‖ |J|ᵀ|r| ‖_∞` (`r = (c, max(g,
//! 0))`): near zero at a stationary point whatever the rows' scales, near
//! one where a violated row's own gradient is left. Measured against the
//! largest Jacobian entry times the largest violation, HS106's one
//! violated row (`0.0025·(x₅ + x₇ − x₄) ≤ 1`, beside bilinear rows with
//! coefficients of 5 000) passed for stationary, and the ALD called the
//! feasible HS106 infeasible.

use crate::error::EvalError;
use crate::nlp::Nlp;

/// A violation whose relative stationarity ([`violation_stationarity`])
/// is at most this is taken as a stationary point of the violation. At a
/// penalty `ρ` the augmented Lagrangian's and the penalty method's
/// subproblem minimizers satisfy `∇v = −(∇f + Jᵀλ)/ρ`, small beside the
/// rows' own gradients at the penalties (1e6 and above) where they give
/// up. A looser test let the penalty method call HS019 infeasible at a
/// point whose violation still fell along its gradient.
pub const STATIONARY_VIOLATION: f64 = 1e-4;

/// The first-order stationarity of the violation `v` at `w` over the
/// bounds, relative to its size without cancellation:
/// `‖w − P(w − ∇v)‖_∞ / ‖ |J|ᵀ|r| ‖_∞` (`P` the projection onto the
/// bounds, `∇v = Jᵀr`). `Some(0)` where the violated rows have no
/// gradient (nothing moves them); `None` where nothing is violated.
pub fn violation_stationarity(nlp: &dyn Nlp, w: &[f64]) -> Result<Option<f64>, EvalError> {
    let d = nlp.dims();
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g)?;
    g.iter_mut().for_each(|v| *v = v.max(0.0));
    if !c.iter().chain(&g).any(|&v| v != 0.0) {
        return Ok(None);
    }
    let js = nlp.jacobian_structure();
    let (mut jc, mut jg) = (vec![0.0; js.eq.nnz()], vec![0.0; js.ineq.nnz()]);
    nlp.jacobian_values(w, &mut jc, &mut jg)?;
    let mut grad = vec![0.0; d.n_vars];
    js.eq.tmul_add(&jc, &c, &mut grad);
    js.ineq.tmul_add(&jg, &g, &mut grad);
    let mut size = vec![0.0; d.n_vars];
    let abs = |v: &[f64]| v.iter().map(|x| x.abs()).collect::<Vec<f64>>();
    js.eq.tmul_add(&abs(&jc), &abs(&c), &mut size);
    js.ineq.tmul_add(&abs(&jg), &g, &mut size);
    let size = size.iter().fold(0.0f64, |a, &v| a.max(v));
    if size == 0.0 {
        return Ok(Some(0.0));
    }
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let projected = (0..d.n_vars).fold(0.0f64, |a, j| {
        a.max((w[j] - (w[j] - grad[j]).clamp(lo[j], hi[j])).abs())
    });
    Ok(Some(projected / size))
}

/// Whether `w` is evidence of local infeasibility: its violation is a
/// stationary point ([`STATIONARY_VIOLATION`]). A point that cannot be
/// evaluated is no evidence.
pub fn is_stationary_violation(nlp: &dyn Nlp, w: &[f64]) -> bool {
    matches!(violation_stationarity(nlp, w), Ok(Some(s)) if s <= STATIONARY_VIOLATION)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::Hs071;

    /// HS071 in the box [1, 2]⁴: its equality `Σx² = 40` cannot be met
    /// (at most 16), and at the box's corner (2, 2, 2, 2) the violation
    /// cannot fall within the box; at the box's centre it can.
    #[test]
    fn the_corner_of_an_infeasible_box_is_a_stationary_violation_its_centre_is_not() {
        let nlp = Hs071::with_box([1.0; 4], [2.0; 4]);
        let corner = violation_stationarity(&nlp, &[2.0; 4]).unwrap().unwrap();
        assert!(corner <= 1e-12, "{corner}");
        assert!(is_stationary_violation(&nlp, &[2.0; 4]));
        let centre = violation_stationarity(&nlp, &[1.5; 4]).unwrap().unwrap();
        assert!(centre > 10.0 * STATIONARY_VIOLATION, "{centre}");
        assert!(!is_stationary_violation(&nlp, &[1.5; 4]));
    }

    /// HS106 where the ALD stopped: only its small row
    /// `0.0025·(x₅ + x₇ − x₄) ≤ 1` is violated (by 5.6e-2), and moving
    /// `x₅` down meets it; beside rows with coefficients of 5 000 its
    /// gradient passed for zero when measured against the largest
    /// Jacobian entry.
    #[test]
    fn a_small_rows_violation_is_judged_against_its_own_gradient() {
        let p = crate::testproblems::classic::named("hs106").unwrap();
        let w = [
            4417.095873791176,
            4531.127239008308,
            4417.708100245827,
            188.21220434351756,
            370.28731612019254,
            150.0,
            240.15024736767873,
            443.69229552004464,
        ];
        let s = violation_stationarity(p.nlp.as_ref(), &w).unwrap().unwrap();
        assert!(s > 0.5, "{s}");
        assert!(!is_stationary_violation(p.nlp.as_ref(), &w));
    }
}
