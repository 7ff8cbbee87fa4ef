//! The ALDP projector (annex A, TA.27–TA.28): with `Q = J_c(w)` restricted
//! to the variables not held at a bound, directions are projected onto the
//! tangent space of the equalities, `P = I − Qᵀ(QQᵀ)⁻¹Q`, and trial points
//! are brought back onto `c(w) = 0` by Gauss–Newton steps
//! `w ← w − Qᵀ(QQᵀ)⁻¹ c(w)`.

use crate::dense::{cholesky_in_place, cholesky_solve};
use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::sparse::SparsityPattern;

/// Workspace of the projector, allocated once.
pub struct Tangent {
    pattern: SparsityPattern,
    jc: Vec<f64>,
    jg: Vec<f64>,
    qqt: Vec<f64>,
    t: Vec<f64>,
    g_scratch: Vec<f64>,
    m: usize,
    factored: bool,
}

impl Tangent {
    pub fn new(nlp: &dyn Nlp) -> Self {
        let s = nlp.jacobian_structure();
        let m = nlp.dims().n_eq;
        Self {
            jc: vec![0.0; s.eq.nnz()],
            jg: vec![0.0; s.ineq.nnz()],
            pattern: s.eq,
            qqt: vec![0.0; m * m],
            t: vec![0.0; m],
            g_scratch: vec![0.0; nlp.dims().n_ineq],
            m,
            factored: false,
        }
    }

    /// Evaluates `Q` at `w` and factors `QQᵀ` over the `free` columns.
    /// Returns `false` if `QQᵀ` is singular (the equalities are degenerate).
    pub fn refresh(&mut self, nlp: &dyn Nlp, w: &[f64], free: &[bool]) -> Result<bool, EvalError> {
        nlp.jacobian_values(w, &mut self.jc, &mut self.jg)?;
        let m = self.m;
        self.qqt.fill(0.0);
        // QQᵀ: accumulate row by row over shared columns. Rows of the
        // pattern are stored contiguously in row order by the transcriptions,
        // but this does not rely on it: a dense m × n scan of the triplets.
        let (rows, cols) = (&self.pattern.rows, &self.pattern.cols);
        for a in 0..rows.len() {
            if !free[cols[a]] {
                continue;
            }
            for b in 0..rows.len() {
                if cols[b] == cols[a] && rows[b] >= rows[a] {
                    self.qqt[rows[b] * m + rows[a]] += self.jc[a] * self.jc[b];
                }
            }
        }
        for i in 0..m {
            for j in 0..i {
                self.qqt[j * m + i] = self.qqt[i * m + j];
            }
        }
        self.factored = cholesky_in_place(&mut self.qqt, m);
        Ok(self.factored)
    }

    /// `t = (QQᵀ)⁻¹ Q d` over the free columns, then `d ← d − Qᵀ t` (or, with
    /// `rhs`, `t = (QQᵀ)⁻¹ rhs` and `d ← d − Qᵀ t`).
    fn subtract_range(&mut self, d: &mut [f64], free: &[bool], rhs: Option<&[f64]>) {
        match rhs {
            Some(r) => self.t.copy_from_slice(r),
            None => {
                self.t.fill(0.0);
                for ((&r, &c), &v) in self
                    .pattern
                    .rows
                    .iter()
                    .zip(&self.pattern.cols)
                    .zip(&self.jc)
                {
                    if free[c] {
                        self.t[r] += v * d[c];
                    }
                }
            }
        }
        cholesky_solve(&self.qqt, self.m, &mut self.t);
        for ((&r, &c), &v) in self
            .pattern
            .rows
            .iter()
            .zip(&self.pattern.cols)
            .zip(&self.jc)
        {
            if free[c] {
                d[c] -= v * self.t[r];
            }
        }
    }

    /// Projects `d` onto the tangent space: `d ← P d` on the free columns.
    pub fn project(&mut self, d: &mut [f64], free: &[bool]) {
        if self.factored && self.m > 0 {
            self.subtract_range(d, free, None);
        }
    }

    /// Least-squares multipliers of the equalities at the last refresh:
    /// `λ = −(QQᵀ)⁻¹ Q r` for the residual gradient `r` (free columns).
    pub fn multipliers(&mut self, r: &[f64], free: &[bool], lambda: &mut [f64]) {
        lambda.fill(0.0);
        if !self.factored || self.m == 0 {
            return;
        }
        for ((&row, &c), &v) in self
            .pattern
            .rows
            .iter()
            .zip(&self.pattern.cols)
            .zip(&self.jc)
        {
            if free[c] {
                lambda[row] -= v * r[c];
            }
        }
        cholesky_solve(&self.qqt, self.m, lambda);
    }

    /// Gauss–Newton restoration of `c(w) = 0` over the free columns, within
    /// the bounds; `c` holds `c(w)` on entry and on exit. Returns whether
    /// `‖c‖_∞ ≤ tol` was reached within `max_steps`.
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        &mut self,
        nlp: &dyn Nlp,
        w: &mut [f64],
        c: &mut [f64],
        lo: &[f64],
        hi: &[f64],
        free: &[bool],
        tol: f64,
        max_steps: usize,
    ) -> Result<bool, EvalError> {
        for _ in 0..max_steps {
            if c.iter().all(|v| v.abs() <= tol) {
                return Ok(true);
            }
            if !self.refresh(nlp, w, free)? {
                return Ok(false);
            }
            let rhs = c.to_vec();
            self.subtract_range(w, free, Some(&rhs));
            for j in 0..w.len() {
                w[j] = w[j].clamp(lo[j], hi[j]);
            }
            nlp.constraints(w, c, &mut self.g_scratch)?;
        }
        Ok(c.iter().all(|v| v.abs() <= tol))
    }
}
