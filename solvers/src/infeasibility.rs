//! Evidence of local infeasibility. A backend calls a problem `infeasible`
//! only at a point that is, to first order, a minimizer of the violation
//! over the bounds while there is one — not merely where its own iteration
//! stopped reducing the violation (a line search that fails at a large
//! penalty, a subproblem that argmin could not minimize). Elsewhere the
//! violation could still fall, and the honest status is
//! `insufficient_progress`.
//!
//! The violation is measured row by row in each row's own scale,
//! `v(w) = ½ Σ (r_i(w)/n_i)²` over the violated rows `r = (c, max(g, 0))`,
//! `n_i` the largest entry of row `i`'s gradient: a problem whose rows
//! differ in scale by 1e6 (HS106: `0.0025·(x₅ + x₇ − x₄) ≤ 1` beside
//! bilinear rows with coefficients of 5 000) is then judged on each row,
//! not on the largest. Measured against the largest Jacobian entry, the
//! violated small row's gradient (1.4e-4) passed for zero and the ALD
//! called the feasible HS106 infeasible.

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

/// The first-order stationarity of the violation `v` (module docs) at `w`
/// over the bounds, relative to its size: `‖w − P(w − ∇v)‖_∞ / ‖r/n‖_∞`
/// (`P` the projection onto the bounds, `∇v = Σ (r_i/n_i) ∇r_i/n_i`).
/// `Some(0)` where every violated row has a zero gradient (nothing moves
/// it); `None` where nothing is violated.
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
    let mut size: f64 = 0.0;
    for (pattern, values, r) in [(&js.eq, &jc, &mut c), (&js.ineq, &jg, &mut g)] {
        let mut norm = vec![0.0f64; r.len()];
        for (&i, v) in pattern.rows.iter().zip(values.iter()) {
            norm[i] = norm[i].max(v.abs());
        }
        // r_i/n_i², so that Jᵀ(r/n²) = Σ (r_i/n_i) ∇r_i/n_i.
        for (ri, &ni) in r.iter_mut().zip(&norm) {
            if ni > 0.0 {
                size = size.max((*ri / ni).abs());
                *ri /= ni * ni;
            } else {
                *ri = 0.0;
            }
        }
        pattern.tmul_add(values, r, &mut grad);
    }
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
    fn a_small_rows_violation_is_judged_in_its_own_scale() {
        let p = crate::testproblems::classic::all()
            .into_iter()
            .find(|p| p.name == "hs106")
            .unwrap();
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
