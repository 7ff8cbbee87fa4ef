//! Evidence of local infeasibility. A backend calls a problem `infeasible`
//! only at a point that is, to first order, a minimizer of the violation
//! `v(w) = ½‖c(w)‖² + ½‖max(g(w), 0)‖²` over the bounds while `v > 0` —
//! not merely where its own iteration stopped reducing the violation (a
//! line search that fails at a large penalty, a subproblem that argmin
//! could not minimize). Elsewhere the violation could still fall, and the
//! honest status is `insufficient_progress`.

use crate::error::EvalError;
use crate::nlp::Nlp;

/// A violation whose relative stationarity ([`violation_stationarity`])
/// is at most this is taken as a stationary point of the violation. At a
/// penalty `ρ` the augmented Lagrangian's and the penalty method's
/// subproblem minimizers satisfy `∇v = −(∇f + Jᵀλ)/ρ`, about `1/ρ` of the
/// scale below: 1e-6 at the penalties (1e6 and above) where they give up.
/// A looser test let the penalty method call HS019 infeasible at a point
/// whose violation still fell along its gradient.
pub const STATIONARY_VIOLATION: f64 = 1e-4;

/// The first-order stationarity of the violation `v` at `w` over the
/// bounds, relative to its scale: `‖w − P(w − ∇v)‖_∞ / (‖J‖_max ·
/// ‖(c, max(g, 0))‖_∞)` (`P` the projection onto the bounds, `∇v = J_cᵀc +
/// J_gᵀ max(g, 0)`, `‖J‖_max` the largest Jacobian entry in absolute
/// value). `None` where there is no violation to speak of, or no
/// Jacobian entry.
pub fn violation_stationarity(nlp: &dyn Nlp, w: &[f64]) -> Result<Option<f64>, EvalError> {
    let d = nlp.dims();
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g)?;
    g.iter_mut().for_each(|v| *v = v.max(0.0));
    let size = c.iter().chain(&g).fold(0.0f64, |a, v| a.max(v.abs()));
    let js = nlp.jacobian_structure();
    let (mut jc, mut jg) = (vec![0.0; js.eq.nnz()], vec![0.0; js.ineq.nnz()]);
    nlp.jacobian_values(w, &mut jc, &mut jg)?;
    let j_max = jc.iter().chain(&jg).fold(0.0f64, |a, v| a.max(v.abs()));
    if !(size > 0.0 && j_max > 0.0) {
        return Ok(None);
    }
    let mut grad = vec![0.0; d.n_vars];
    js.eq.tmul_add(&jc, &c, &mut grad);
    js.ineq.tmul_add(&jg, &g, &mut grad);
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let projected = (0..d.n_vars).fold(0.0f64, |a, j| {
        a.max((w[j] - (w[j] - grad[j]).clamp(lo[j], hi[j])).abs())
    });
    Ok(Some(projected / (j_max * size)))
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
}
