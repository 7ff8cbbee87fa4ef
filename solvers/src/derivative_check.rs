//! A derivative checker (as IPOPT's `derivative_test`): compares the
//! analytic gradient, Jacobians and Lagrangian gradient of an [`Nlp`] with
//! central finite differences. For tests and diagnostics only; no solver
//! uses finite differences.
//!
//! The error of an entry is `|a − d| / max(1, |a|, |d|)` for analytic value
//! `a` and difference `d`: relative for large entries, absolute below 1
//! (constraint rows are scaled to be dimensionless, docs/formulation.md §2.4). The
//! Jacobians are compared densely, so a nonzero missing from the declared
//! pattern shows as an error too.

use crate::error::EvalError;
use crate::nlp::Nlp;

/// The largest error of each derivative and where it occurred
/// (`(row, column)`; row 0 for the gradients).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DerivativeReport {
    pub gradient: (f64, usize),
    pub jacobian_eq: (f64, (usize, usize)),
    pub jacobian_ineq: (f64, (usize, usize)),
    pub lagrangian_gradient: (f64, usize),
}

impl DerivativeReport {
    /// The largest error of all.
    pub fn max_rel_error(&self) -> f64 {
        self.gradient
            .0
            .max(self.jacobian_eq.0)
            .max(self.jacobian_ineq.0)
            .max(self.lagrangian_gradient.0)
    }
}

fn rel(a: f64, d: f64) -> f64 {
    (a - d).abs() / 1f64.max(a.abs()).max(d.abs())
}

/// Checks all first derivatives at `w` with relative step `step`
/// (`h_j = step · max(1, |w_j|)`). The Lagrangian gradient is checked with
/// multipliers `λ_i = 1 + i/(n_eq)`, `μ_i = 0.5 + i/(n_ineq)`.
pub fn check_first_derivatives(
    nlp: &dyn Nlp,
    w: &[f64],
    step: f64,
) -> Result<DerivativeReport, EvalError> {
    let d = nlp.dims();
    let s = nlp.jacobian_structure();
    let mut grad = vec![0.0; d.n_vars];
    nlp.gradient(w, &mut grad)?;
    let mut jc = vec![0.0; s.eq.nnz()];
    let mut jg = vec![0.0; s.ineq.nnz()];
    nlp.jacobian_values(w, &mut jc, &mut jg)?;
    let jc = s.eq.to_dense(&jc);
    let jg = s.ineq.to_dense(&jg);
    let lambda: Vec<f64> = (0..d.n_eq)
        .map(|i| 1.0 + i as f64 / d.n_eq as f64)
        .collect();
    let mu: Vec<f64> = (0..d.n_ineq)
        .map(|i| 0.5 + i as f64 / d.n_ineq as f64)
        .collect();
    let mut lgrad = vec![0.0; d.n_vars];
    nlp.lagrangian_gradient(w, 0.7, &lambda, &mu, &mut lgrad)?;

    let mut report = DerivativeReport::default();
    let mut wp = w.to_vec();
    let (mut cp, mut gp) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    let (mut cm, mut gm) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    for j in 0..d.n_vars {
        let h = step * w[j].abs().max(1.0);
        wp[j] = w[j] + h;
        let fp = nlp.objective(&wp)?;
        nlp.constraints(&wp, &mut cp, &mut gp)?;
        wp[j] = w[j] - h;
        let fm = nlp.objective(&wp)?;
        nlp.constraints(&wp, &mut cm, &mut gm)?;
        wp[j] = w[j];

        let df = (fp - fm) / (2.0 * h);
        let e = rel(grad[j], df);
        if e > report.gradient.0 {
            report.gradient = (e, j);
        }
        let mut dl = 0.7 * df;
        for i in 0..d.n_eq {
            let dc = (cp[i] - cm[i]) / (2.0 * h);
            dl += lambda[i] * dc;
            let e = rel(jc[i][j], dc);
            if e > report.jacobian_eq.0 {
                report.jacobian_eq = (e, (i, j));
            }
        }
        for i in 0..d.n_ineq {
            let dg = (gp[i] - gm[i]) / (2.0 * h);
            dl += mu[i] * dg;
            let e = rel(jg[i][j], dg);
            if e > report.jacobian_ineq.0 {
                report.jacobian_ineq = (e, (i, j));
            }
        }
        let e = rel(lgrad[j], dl);
        if e > report.lagrangian_gradient.0 {
            report.lagrangian_gradient = (e, j);
        }
    }
    Ok(report)
}

/// Checks the Lagrangian Hessian at `w` against central differences of the
/// Lagrangian gradient `σ∇f + J_cᵀλ + J_gᵀμ`; returns the largest error and
/// its `(row, column)`. `Err(NotProvided)` if the NLP has no Hessian.
pub fn check_hessian(
    nlp: &dyn Nlp,
    w: &[f64],
    sigma: f64,
    lambda: &[f64],
    mu: &[f64],
    step: f64,
) -> Result<(f64, (usize, usize)), EvalError> {
    let h = nlp
        .hessian()
        .ok_or(EvalError::NotProvided(crate::Quantity::Hessian))?;
    let n = nlp.dims().n_vars;
    let pattern = h.hessian_structure();
    let mut values = vec![0.0; pattern.nnz()];
    h.hessian_values(w, sigma, lambda, mu, &mut values)?;
    let mut dense = vec![vec![0.0; n]; n];
    for ((&r, &c), &v) in pattern.rows.iter().zip(&pattern.cols).zip(&values) {
        dense[r][c] += v;
        if r != c {
            dense[c][r] += v;
        }
    }
    let (mut gp, mut gm) = (vec![0.0; n], vec![0.0; n]);
    let mut wp = w.to_vec();
    let mut worst = (0.0, (0, 0));
    for j in 0..n {
        let hj = step * w[j].abs().max(1.0);
        wp[j] = w[j] + hj;
        nlp.lagrangian_gradient(&wp, sigma, lambda, mu, &mut gp)?;
        wp[j] = w[j] - hj;
        nlp.lagrangian_gradient(&wp, sigma, lambda, mu, &mut gm)?;
        wp[j] = w[j];
        for i in 0..n {
            let d = (gp[i] - gm[i]) / (2.0 * hj);
            let e = rel(dense[i][j], d);
            if e > worst.0 {
                worst = (e, (i, j));
            }
        }
    }
    Ok(worst)
}
