//! The ALDP projector (annex A, TA.27–TA.28): with `Q = J_c(w)` restricted
//! to the variables not held at a bound, directions are projected onto the
//! tangent space of the equalities, `P = I − Qᵀ(QQᵀ)⁻¹Q`, and trial points
//! are brought back onto `c(w) = 0` by Gauss–Newton steps
//! `w ← w − Qᵀ(QQᵀ)⁻¹ c(w)`. The start is restored first, by damped
//! Gauss–Newton steps scaled by the bound ranges ([`Tangent::restore_start`]).
//! Along the way the equalities' least-squares multipliers are tracked
//! ([`Tangent::track_multipliers`]).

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
    /// The projected equalities' indices in `c` ([`Nlp::projected_equalities`]),
    /// `m` of them: `Q`'s rows.
    rows: Vec<usize>,
    m: usize,
    factored: bool,
    /// `Q` of the last refresh on every column (`m × n`).
    q_full: Vec<f64>,
    /// The restoration's columns (a subset of the free ones), `Q D Qᵀ`
    /// over them factored, the column weights `D` and the correction.
    mask: Vec<bool>,
    mask_qqt: Vec<f64>,
    weight: Vec<f64>,
    delta: Vec<f64>,
    /// A multiplier increment.
    dl: Vec<f64>,
}

impl Tangent {
    pub fn new(nlp: &dyn Nlp) -> Self {
        let rows: Vec<usize> = (nlp.projected_equalities().iter().enumerate())
            .filter_map(|(i, &p)| p.then_some(i))
            .collect();
        let m = rows.len();
        let n = nlp.dims().n_vars;
        Self {
            unit: vec![0.0; nlp.dims().n_eq],
            zeros_ineq: vec![0.0; nlp.dims().n_ineq],
            q: vec![0.0; m * n],
            n,
            qqt: vec![0.0; m * m],
            t: vec![0.0; m],
            g_scratch: vec![0.0; nlp.dims().n_ineq],
            rows,
            m,
            factored: false,
            q_full: vec![0.0; m * n],
            mask: vec![false; n],
            mask_qqt: vec![0.0; m * m],
            weight: vec![1.0; n],
            delta: vec![0.0; n],
            dl: vec![0.0; m],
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
            self.unit[self.rows[i]] = 1.0;
            nlp.lagrangian_gradient(
                w,
                0.0,
                &self.unit,
                &self.zeros_ineq,
                &mut self.q[i * n..(i + 1) * n],
            )?;
            self.q_full[i * n..(i + 1) * n].copy_from_slice(&self.q[i * n..(i + 1) * n]);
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

    /// Adds to `lambda` (all equalities) the least-squares multipliers of
    /// the projected ones at the last refresh, `−(QQᵀ)⁻¹ Q r` for the
    /// residual gradient `r` (free columns).
    pub fn add_multipliers(&mut self, r: &[f64], free: &[bool], lambda: &mut [f64]) {
        let mut dl = std::mem::take(&mut self.dl);
        self.multipliers(r, free, &mut dl);
        for (&i, d) in self.rows.iter().zip(&dl) {
            lambda[i] += d;
        }
        self.dl = dl;
    }

    /// `−(QQᵀ)⁻¹ Q r` (one entry per projected equality).
    fn multipliers(&mut self, r: &[f64], free: &[bool], lambda: &mut [f64]) {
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

    /// Moves `λ` to the least-squares multipliers at the last refresh's
    /// point, given `c`, `Φ` and `∇Φ` there (`phi` and `grad` formed with
    /// the old `λ`), and updates those two for the new `λ`: `Φ += Δλᵀc`,
    /// `∇Φ += J_cᵀΔλ`. At every inner iteration: a `λ` fixed for the
    /// subproblem leaves `∇Φ` a component across the tangent space (large
    /// at large penalties), and every restoration then moves `Φ` by it;
    /// with `λ` tracked, that component vanishes on the free variables.
    /// Before, ALDP's line searches failed on the arm at `α → 0` (the
    /// restored trial always dearer than the iterate by that first-order
    /// term) and its subproblems ended `RestorationFailed`.
    pub fn track_multipliers(
        &mut self,
        lambda: &mut [f64],
        c: &[f64],
        phi: &mut f64,
        grad: &mut [f64],
        free: &[bool],
    ) {
        if !self.factored || self.m == 0 {
            return;
        }
        let mut dl = std::mem::take(&mut self.dl);
        self.multipliers(grad, free, &mut dl);
        let n = self.n;
        for (i, &d) in dl.iter().enumerate() {
            let row = self.rows[i];
            lambda[row] += d;
            *phi += d * c[row];
            for (g, q) in grad.iter_mut().zip(&self.q_full[i * n..(i + 1) * n]) {
                *g += d * q;
            }
        }
        self.dl = dl;
    }

    /// Gauss–Newton restoration of `c(w) = 0` over the free columns, within
    /// the bounds; `c` holds `c(w)` on entry and on exit. Returns whether
    /// `‖c‖_∞ ≤ tol` was reached within `max_steps`.
    ///
    /// A chord iteration: the Jacobian of the last refresh (the current
    /// iterate's) serves every step, and each step costs one evaluation
    /// of the equalities ([`Nlp::equality_constraints`]). (Scaled by the bound ranges as the start's restoration
    /// is, it did worse: 8 of 9 serial3r-line instances converged and none
    /// of serial3r-heavy's.)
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
        deadline: &crate::options::Deadline,
    ) -> Result<bool, EvalError> {
        if !self.factored {
            return Ok(self.within(c, tol));
        }
        self.mask.copy_from_slice(free);
        let mut own = false;
        for _ in 0..max_steps {
            if self.within(c, tol) {
                return Ok(true);
            }
            // Past the deadline the restoration fails, and the inner solve,
            // which tests the deadline at every iteration, ends.
            if deadline.passed() {
                return Ok(false);
            }
            if !self.correction(w, c, lo, hi, &mut own) {
                return Ok(false);
            }
            for j in 0..self.n {
                w[j] = (w[j] + self.delta[j]).clamp(lo[j], hi[j]);
            }
            nlp.equality_constraints(w, c, &mut self.g_scratch)?;
        }
        Ok(self.within(c, tol))
    }

    /// Restores the starting point onto `c(w) = 0` within the bounds, `c`
    /// holding `c(w)` on entry and on exit; returns whether `‖c‖_∞ ≤ tol`
    /// was reached within `max_steps`.
    ///
    /// Gauss–Newton with the Jacobian of every iterate, each step the
    /// least-change correction in the metric of the bound ranges,
    /// `δ = −DQᵀ(QDQᵀ)⁻¹c` with `D = diag(range²)`, and halved until `‖c‖₂`
    /// falls: a guess may start far from the equalities, where a full step
    /// overshoots. Unscaled, the step lengths (range 0.1 s) and the
    /// accelerations (range 6 rad/s²) share the correction badly:
    /// serial3r-via's guess, 0.14 off its via points, got 1 % closer per
    /// step and stalled at 0.11; scaled, it is restored in six steps.
    #[allow(clippy::too_many_arguments)]
    pub fn restore_start(
        &mut self,
        nlp: &dyn Nlp,
        w: &mut [f64],
        c: &mut [f64],
        lo: &[f64],
        hi: &[f64],
        tol: f64,
        max_steps: usize,
    ) -> Result<bool, EvalError> {
        let n = self.n;
        let all = vec![true; n];
        let (mut trial_w, mut trial_c) = (vec![0.0; n], vec![0.0; c.len()]);
        for j in 0..n {
            let r = hi[j] - lo[j];
            self.weight[j] = if r.is_finite() && r > 0.0 { r * r } else { 1.0 };
        }
        let mut restored = self.within(c, tol);
        for _ in 0..max_steps {
            if restored || !self.refresh(nlp, w, &all)? {
                break;
            }
            self.mask.fill(true);
            let mut own = true;
            if !self.factor_mask() || !self.correction(w, c, lo, hi, &mut own) {
                break;
            }
            let norm = self.norm2(c);
            let mut alpha = 1.0;
            let mut improved = false;
            while alpha >= MIN_START_STEP {
                for j in 0..n {
                    trial_w[j] = (w[j] + alpha * self.delta[j]).clamp(lo[j], hi[j]);
                }
                let evaluated = nlp
                    .equality_constraints(&trial_w, &mut trial_c, &mut self.g_scratch)
                    .is_ok();
                if evaluated && self.norm2(&trial_c) < (1.0 - 1e-4 * alpha) * norm {
                    improved = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !improved {
                break;
            }
            w.copy_from_slice(&trial_w);
            c.copy_from_slice(&trial_c);
            restored = self.within(c, tol);
        }
        self.weight.fill(1.0);
        Ok(restored)
    }

    /// The correction `δ = −DQᵀ(QDQᵀ)⁻¹c` over the columns of `self.mask`
    /// into `self.delta` (zero off them). A column on its bound that `δ`
    /// would push out leaves the mask — the clamp would undo its share and
    /// the iteration stall — and `δ` is formed again without it, from
    /// `QDQᵀ` over the remaining columns (`own`: whether `mask_qqt` holds
    /// the factor in use, else the refresh's `QQᵀ` does, with `D = I`).
    /// `false` if that matrix is singular.
    fn correction(&mut self, w: &[f64], c: &[f64], lo: &[f64], hi: &[f64], own: &mut bool) -> bool {
        let (m, n) = (self.m, self.n);
        loop {
            for (t, &i) in self.t.iter_mut().zip(&self.rows) {
                *t = c[i];
            }
            cholesky_solve(
                if *own { &self.mask_qqt } else { &self.qqt },
                m,
                &mut self.t,
            );
            let mut blocked = false;
            for j in 0..n {
                self.delta[j] = 0.0;
                if !self.mask[j] {
                    continue;
                }
                let dj =
                    -self.weight[j] * (0..m).map(|i| self.q[i * n + j] * self.t[i]).sum::<f64>();
                let at_lo = lo[j].is_finite() && w[j] - lo[j] <= BOUND_SLACK * (1.0 + lo[j].abs());
                let at_hi = hi[j].is_finite() && hi[j] - w[j] <= BOUND_SLACK * (1.0 + hi[j].abs());
                if (at_lo && dj < 0.0) || (at_hi && dj > 0.0) {
                    self.mask[j] = false;
                    blocked = true;
                } else {
                    self.delta[j] = dj;
                }
            }
            if !blocked {
                return true;
            }
            *own = true;
            if !self.factor_mask() {
                return false;
            }
        }
    }

    /// Factors `QDQᵀ` over the columns of `self.mask` into `mask_qqt`.
    fn factor_mask(&mut self) -> bool {
        let (m, n) = (self.m, self.n);
        for a in 0..m {
            for b in 0..=a {
                let v: f64 = (0..n)
                    .filter(|&j| self.mask[j])
                    .map(|j| self.q[a * n + j] * self.weight[j] * self.q[b * n + j])
                    .sum();
                self.mask_qqt[a * m + b] = v;
                self.mask_qqt[b * m + a] = v;
            }
        }
        cholesky_in_place(&mut self.mask_qqt, m)
    }
}

/// How near its bound (relative) a variable counts as on it in the
/// restoration's correction.
const BOUND_SLACK: f64 = 1e-12;

/// The shortest fraction of a start-restoration step tried.
const MIN_START_STEP: f64 = 1e-6;

impl Tangent {
    /// `|c_i| ≤ tol` on the projected equalities.
    fn within(&self, c: &[f64], tol: f64) -> bool {
        self.rows.iter().all(|&i| c[i].abs() <= tol)
    }

    /// `‖c‖₂` over the projected equalities.
    fn norm2(&self, c: &[f64]) -> f64 {
        self.rows.iter().map(|&i| c[i] * c[i]).sum::<f64>().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ald::merit::{hs071_test_point, Point};
    use crate::testproblems::Hs071;

    /// HS071's `x·x = 40` from `(5, 1, 1, 1)` (`c = −12`): the correction
    /// would push `x₁` above its upper bound 5, and 89 % of it is `x₁`'s
    /// (`Q = 2x`). Held on its bound, `x₁` leaves the correction to the
    /// others, and damped Gauss–Newton reaches the sphere within six steps.
    /// Clamped instead, each step would lose that share and close only
    /// about a tenth of the gap.
    #[test]
    fn the_start_restoration_holds_columns_on_their_bounds_and_moves_the_rest() {
        let nlp = Hs071::new();
        let mut t = Tangent::new(&nlp);
        let mut w = vec![5.0, 1.0, 1.0, 1.0];
        let (mut c, mut g) = (vec![0.0], vec![0.0]);
        nlp.constraints(&w, &mut c, &mut g).unwrap();
        assert_eq!(c[0], -12.0);
        let (lo, hi) = (nlp.lower_bounds().to_vec(), nlp.upper_bounds().to_vec());
        assert!(t
            .restore_start(&nlp, &mut w, &mut c, &lo, &hi, 1e-12, 6)
            .unwrap());
        assert!(c[0].abs() <= 1e-12, "{c:?}");
        assert!(w.iter().all(|x| (1.0..=5.0).contains(x)), "{w:?}");
        // The weights are the identity again for the chord restorations.
        assert!(t.weight.iter().all(|&d| d == 1.0));
    }

    /// After the multipliers are tracked, `∇Φ` has no component across the
    /// tangent space on the free columns (`Q∇Φ = 0`), and `Φ`, `∇Φ` are
    /// those of the merit function evaluated afresh with the new `λ`.
    #[test]
    fn tracked_multipliers_leave_the_gradient_in_the_tangent_space() {
        let nlp = Hs071::new();
        let (mut merit, mut p) = hs071_test_point(&nlp, false);
        let free = [true; 4];
        let mut t = Tangent::new(&nlp);
        assert!(t.refresh(&nlp, &p.w, &free).unwrap());
        let old = merit.lambda[0];
        t.track_multipliers(&mut merit.lambda, &p.c, &mut p.phi, &mut p.grad, &free);
        assert!(
            (merit.lambda[0] - old).abs() > 1e-3,
            "λ moved: {:?}",
            merit.lambda
        );
        let across: f64 = (0..4).map(|j| 2.0 * p.w[j] * p.grad[j]).sum();
        let scale: f64 = p.grad.iter().map(|g| g.abs()).sum();
        assert!(across.abs() <= 1e-12 * scale, "{across:e}");
        let mut fresh = Point::new(4, 1, 1);
        fresh.w = p.w.clone();
        merit.value(&nlp, &mut fresh).unwrap();
        merit.gradient(&nlp, &mut fresh).unwrap();
        assert!((fresh.phi - p.phi).abs() <= 1e-12 * p.phi.abs());
        for j in 0..4 {
            assert!((fresh.grad[j] - p.grad[j]).abs() <= 1e-12 * scale, "{j}");
        }
    }
}
