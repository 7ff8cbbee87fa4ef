//! The ALDP projector (annex A, TA.27–TA.28): with `Q = J_c(w)` restricted
//! to the variables not held at a bound, directions are projected onto the
//! tangent space of the equalities, `P = I − Qᵀ(QQᵀ)⁻¹Q`, and trial points
//! are brought back onto `c(w) = 0` by Gauss–Newton steps
//! `w ← w − Qᵀ(QQᵀ)⁻¹ c(w)`.

use crate::dense::{cholesky_in_place, cholesky_solve};
use crate::error::EvalError;
use crate::nlp::Nlp;

/// Workspace of the projector, allocated once.
pub struct Tangent {
    unit: Vec<f64>,
    zeros_ineq: Vec<f64>,
    /// `Q` on the free columns, dense `m × n` (there are few equalities).
    q: Vec<f64>,
    n: usize,
    qqt: Vec<f64>,
    t: Vec<f64>,
    g_scratch: Vec<f64>,
    m: usize,
    factored: bool,
}

impl Tangent {
    pub fn new(nlp: &dyn Nlp) -> Self {
        let m = nlp.dims().n_eq;
        Self {
            unit: vec![0.0; m],
            zeros_ineq: vec![0.0; nlp.dims().n_ineq],
            q: vec![0.0; m * nlp.dims().n_vars],
            n: nlp.dims().n_vars,
            qqt: vec![0.0; m * m],
            t: vec![0.0; m],
            g_scratch: vec![0.0; nlp.dims().n_ineq],
            m,
            factored: false,
        }
    }

    /// Evaluates `Q` at `w` and factors `QQᵀ` over the `free` columns.
    /// Row i of `Q` is the gradient of `c_i`, taken as the Lagrangian
    /// gradient with `λ = e_i` (an adjoint pass where the problem has one:
    /// far cheaper than the whole Jacobian). Returns `false` if `QQᵀ` is
    /// singular (the equalities are degenerate).
    pub fn refresh(&mut self, nlp: &dyn Nlp, w: &[f64], free: &[bool]) -> Result<bool, EvalError> {
        let (m, n) = (self.m, self.n);
        for i in 0..m {
            self.unit.fill(0.0);
            self.unit[i] = 1.0;
            nlp.lagrangian_gradient(
                w,
                0.0,
                &self.unit,
                &self.zeros_ineq,
                &mut self.q[i * n..(i + 1) * n],
            )?;
            for j in 0..n {
                if !free[j] {
                    self.q[i * n + j] = 0.0;
                }
            }
        }
        for a in 0..m {
            for b in 0..=a {
                let v: f64 = (0..n).map(|j| self.q[a * n + j] * self.q[b * n + j]).sum();
                self.qqt[a * m + b] = v;
                self.qqt[b * m + a] = v;
            }
        }
        self.factored = cholesky_in_place(&mut self.qqt, m);
        Ok(self.factored)
    }

    /// `d ← d − Qᵀ (QQᵀ)⁻¹ Q d` over the free columns.
    fn subtract_range(&mut self, d: &mut [f64], free: &[bool]) {
        for i in 0..self.m {
            self.t[i] = (0..self.n)
                .filter(|&j| free[j])
                .map(|j| self.q[i * self.n + j] * d[j])
                .sum();
        }
        self.subtract_range_t(d, free);
    }

    /// `d ← d − Qᵀ (QQᵀ)⁻¹ t` with the right-hand side already in `self.t`.
    fn subtract_range_t(&mut self, d: &mut [f64], free: &[bool]) {
        cholesky_solve(&self.qqt, self.m, &mut self.t);
        for i in 0..self.m {
            for j in 0..self.n {
                if free[j] {
                    d[j] -= self.q[i * self.n + j] * self.t[i];
                }
            }
        }
    }

    /// `Q` of the last refresh (`m × n` row-major, zero off the free
    /// columns) and `m`, if `QQᵀ` factored.
    pub fn jacobian(&self) -> Option<(&[f64], usize)> {
        (self.factored && self.m > 0).then_some((&self.q[..], self.m))
    }

    /// Projects `d` onto the tangent space: `d ← P d` on the free columns.
    pub fn project(&mut self, d: &mut [f64], free: &[bool]) {
        if self.factored && self.m > 0 {
            self.subtract_range(d, free);
        }
    }

    /// Least-squares multipliers of the equalities at the last refresh:
    /// `λ = −(QQᵀ)⁻¹ Q r` for the residual gradient `r` (free columns).
    pub fn multipliers(&mut self, r: &[f64], free: &[bool], lambda: &mut [f64]) {
        lambda.fill(0.0);
        if !self.factored || self.m == 0 {
            return;
        }
        for i in 0..self.m {
            lambda[i] = -(0..self.n)
                .filter(|&j| free[j])
                .map(|j| self.q[i * self.n + j] * r[j])
                .sum::<f64>();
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
        // A chord Gauss–Newton iteration: the Jacobian of the last refresh
        // (the current iterate's) serves every step; each costs one
        // constraint evaluation.
        if !self.factored {
            return Ok(c.iter().all(|v| v.abs() <= tol));
        }
        for _ in 0..max_steps {
            if c.iter().all(|v| v.abs() <= tol) {
                return Ok(true);
            }
            self.t.copy_from_slice(c);
            self.subtract_range_t(w, free);
            for j in 0..w.len() {
                w[j] = w[j].clamp(lo[j], hi[j]);
            }
            nlp.constraints(w, c, &mut self.g_scratch)?;
        }
        Ok(c.iter().all(|v| v.abs() <= tol))
    }
}
