//! A Newton direction for the inner solver: the generalized Hessian of the
//! PHR function (merit.rs),
//!
//! ```text
//! ∇²Φ = ∇²f + Σ (λ + ρc)_i ∇²c_i + Σ max(0, μ + ρg)_i ∇²g_i
//!       + ρ J_cᵀ J_c + ρ Σ_{μ_i + ρg_i > 0} ∇g_i ∇g_iᵀ,
//! ```
//!
//! (in the projected variant `λ` stands for `λ + ρc`, and `ρ J_cᵀ J_c` is
//! kept for the preconditioner's sake: [`Newton::assemble`]),
//! restricted to the free variables of the two-metric projection and made
//! positive definite by the smallest shift `δ·D` of a sequence when it is
//! not ([`ShiftScale`]: `D = max|H_ii|·I` for Newton directions, the
//! diagonal's own magnitudes for the L-BFGS preconditioner). Quadratically
//! convergent where L-BFGS takes thousands of
//! steps on the ill-conditioned subproblems; one factorization per step,
//! dense or sparse as the Hessian is ([`Symmetric::for_problem`]).

use super::merit::{Merit, Point};
use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::sparse::SparsityPattern;
use crate::symmetric::{GramPlan, LowerPlan, Symmetric};

/// Workspace of the Newton direction, allocated once per solve.
pub struct Newton {
    hv: Vec<f64>,
    jc: Vec<f64>,
    jg: Vec<f64>,
    /// `∇²Φ`.
    h: Symmetric,
    /// `∇²Φ + δI` on the free variables, factorized.
    l: Symmetric,
    /// A second factor, for the shift search.
    spare: Symmetric,
    /// The index in [`SHIFTS`] of the last factorization's shift.
    last_shift: usize,
    /// The inequalities' Jacobian pattern ([`Newton::predict_active`]).
    ineq_pattern: SparsityPattern,
    /// The equalities' Jacobian pattern ([`Newton::second_order_correction`]).
    eq_pattern: SparsityPattern,
    /// The equalities' and the model's inequalities' curvature along the
    /// last step, `c(t) − c(p) − J d` (buffers of the correction).
    curvature_eq: Vec<f64>,
    curvature_ineq: Vec<f64>,
    /// The inequalities the model holds active: `active` after
    /// [`Newton::assemble`], those the step makes active after
    /// [`Newton::predict_active`].
    model_active: Vec<bool>,
    /// `g + J_g d` of the last direction, then the gradient weights of
    /// the rows held active off the point's set (a buffer).
    linearized: Vec<f64>,
    /// The rows a prediction adds (a buffer).
    joining: Vec<bool>,
    /// The model gradient's change from `active` to `model_active`.
    g_adj: Vec<f64>,
    /// The equalities' penalty and the inequalities' own at the last
    /// assembly.
    rho: f64,
    rho_ineq: Vec<f64>,
    /// How many assemblies in a row may keep `hv` ([`Newton::reuse_curvature`]),
    /// how many in a row have, and the step the line search took along the
    /// last Newton direction (`None`: none since the subproblem began, or
    /// the last step was not Newton's). A subproblem has one penalty and
    /// one set of multipliers, and begins with [`Newton::forget_step`], so
    /// a kept `hv` is always of the current ones.
    reuse_limit: usize,
    reused: usize,
    last_step: Option<f64>,
    /// Where the Hessian's entries and the rows' Gram products land in `h`.
    hessian_plan: LowerPlan,
    eq_plan: GramPlan,
    ineq_plan: GramPlan,
    active: Vec<bool>,
    rhs: Vec<f64>,
    /// `H s` of the held variables' step `s` ([`Newton::direction`]).
    h_held: Vec<f64>,
    /// Whether the last direction needed a shift (`∇²Φ` was not positive
    /// definite on the free variables).
    pub shifted: bool,
    scale: ShiftScale,
}

/// What a shift `δ` of [`SHIFTS`] multiplies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShiftScale {
    /// `δ·max_i |H_ii|·I`: the Newton directions' rule (multiple shooting
    /// takes more iterations with [`ShiftScale::Own`]: pkm-line-uniform
    /// 119 → 139, serial3r-line-uniform 183 → 219, pkm-line 1 744 →
    /// 3 752).
    Largest,
    /// `δ·D`, `D_jj = max(|H_jj|, SHIFT_FLOOR·max_i |H_ii|)`: relative to
    /// each variable's own curvature, for the preconditioner
    /// ([`SHIFT_FLOOR`] says why).
    Own,
}

impl ShiftScale {
    /// The floor of `D_jj = max(|H_jj|, floor·max_i |H_ii|)`: with 1 every
    /// free `D_jj` is `max_i |H_ii|` (the rows off the free set are the
    /// identity's after the shift).
    fn floor(self) -> f64 {
        match self {
            ShiftScale::Largest => 1.0,
            ShiftScale::Own => SHIFT_FLOOR,
        }
    }
}

impl Newton {
    /// `None` when the problem provides no Hessian (or its patterns are
    /// unusable).
    pub fn new(nlp: &dyn Nlp, scale: ShiftScale) -> Option<Self> {
        let hs = nlp.hessian()?.hessian_structure();
        let js = nlp.jacobian_structure();
        let n = nlp.dims().n_vars;
        let h = Symmetric::for_problem(n, &hs, &js).ok()?;
        let hessian_plan = h.plan_lower(&hs).ok()?;
        let eq_plan = GramPlan::new(&h, &js.eq).ok()?;
        let ineq_plan = GramPlan::new(&h, &js.ineq).ok()?;
        Some(Self {
            hv: vec![0.0; hs.nnz()],
            jc: vec![0.0; js.eq.nnz()],
            jg: vec![0.0; js.ineq.nnz()],
            l: h.clone(),
            spare: h.clone(),
            last_shift: 0,
            h,
            hessian_plan,
            eq_plan,
            ineq_plan,
            ineq_pattern: js.ineq.clone(),
            eq_pattern: js.eq.clone(),
            curvature_eq: vec![0.0; nlp.dims().n_eq],
            curvature_ineq: vec![0.0; nlp.dims().n_ineq],
            model_active: vec![false; nlp.dims().n_ineq],
            linearized: vec![0.0; nlp.dims().n_ineq],
            joining: vec![false; nlp.dims().n_ineq],
            g_adj: vec![0.0; n],
            rho: 0.0,
            rho_ineq: vec![0.0; nlp.dims().n_ineq],
            reuse_limit: 0,
            reused: 0,
            last_step: None,
            active: vec![false; nlp.dims().n_ineq],
            rhs: vec![0.0; n],
            h_held: vec![0.0; n],
            shifted: false,
            scale,
        })
    }

    /// Assembles `∇²Φ` at `p` (with `p.c`, `p.g` evaluated there).
    pub fn assemble(
        &mut self,
        nlp: &dyn Nlp,
        p: &Point,
        merit: &mut Merit,
    ) -> Result<(), EvalError> {
        self.rho = merit.rho;
        for (i, r) in self.rho_ineq.iter_mut().enumerate() {
            *r = merit.rho_ineq(i);
        }
        let (ye, yi) = merit.first_order_multipliers(&p.c, &p.g);
        let hess = nlp
            .hessian()
            .ok_or(EvalError::NotProvided(crate::Quantity::Hessian))?;
        let reuse = self.reused < self.reuse_limit
            && self.last_step.is_some_and(|a| a < CURVATURE_REUSE_STEP);
        if reuse {
            self.reused += 1;
        } else {
            hess.hessian_values(&p.w, 1.0, ye, yi, &mut self.hv)?;
            self.reused = 0;
        }
        for (a, &m) in self.active.iter_mut().zip(yi) {
            *a = m > 0.0;
        }
        self.h.fill_zero();
        self.h.add_planned(&self.hessian_plan, &self.hv);
        nlp.jacobian_values(&p.w, &mut self.jc, &mut self.jg)?;
        // `ρ J_cᵀJ_c` is the equalities' penalty curvature in the plain
        // variant. The projected one has no such penalty, but its
        // preconditioner takes the term too: restricted to the tangent
        // space `J_c d = 0` (where its directions live) it is zero, so the
        // model there is unchanged, while across that space it makes the
        // matrix positive definite wherever the reduced Hessian is
        // (Finsler's lemma), so no shift is needed that would distort the
        // tangent curvature. Without it serial3r-line-uniform took 5 484
        // inner iterations instead of 535 (before the restoration's fixes).
        self.h.add_gram(&self.eq_plan, &self.jc, |_| true, self.rho);
        self.add_ineq_gram(IneqRows::AtPoint);
        self.model_active.copy_from_slice(&self.active);
        self.g_adj.fill(0.0);
        Ok(())
    }

    /// Lets up to `limit` assemblies in a row keep the Lagrangian's
    /// curvature `∇²L` of the last evaluation, where the last Newton step
    /// was cut below [`CURVATURE_REUSE_STEP`] at the same penalty
    /// ([`AldSettings::newton_curvature_reuse`](super::AldSettings::newton_curvature_reuse)):
    /// the point moved little, and the second-order sensitivities through
    /// the model are most of a multiple-shooting step's cost (58–68 % of
    /// the ALD's solves on the scaling study's uniform grids). The
    /// penalty's Gram terms and the active set are assembled at the point.
    pub fn reuse_curvature(&mut self, limit: usize) {
        self.reuse_limit = limit;
    }

    /// The step the line search took along the last direction, `None`
    /// where it was not a Newton direction; a new subproblem
    /// ([`Newton::forget_step`]) has none.
    pub fn note_step(&mut self, alpha: Option<f64>) {
        self.last_step = alpha;
    }

    /// A new subproblem: its first assembly evaluates `∇²L`.
    pub fn forget_step(&mut self) {
        self.last_step = None;
        self.reused = 0;
    }

    /// After a direction `d` from `p` (with `mu` the merit's inequality
    /// multipliers): the inequalities that the step makes active,
    /// `μ + ρ(g + J_g d) > 0`, join the model's active set, with their
    /// Gram terms `ρ∇g∇gᵀ` and gradients `(μ + ρg)∇g` (the penalty's
    /// piecewise-quadratic model on its other branch, as a semismooth
    /// Newton step takes it); a row never leaves within one point's
    /// solves. `true` if any joined: the next [`Newton::direction`] solves
    /// that model.
    ///
    /// Why: at the generalized Hessian's active set the model leaves out
    /// the rows the step activates, and along the step `Φ` then gains
    /// curvature the model does not have (pkm-line-uniform at N = 300 in
    /// multiple shooting: 431 inner iterations against 124 with the
    /// prediction; docs/speed-history.md).
    pub fn predict_active(&mut self, p: &Point, mu: &[f64], d: &[f64]) -> bool {
        self.linearized.copy_from_slice(&p.g);
        self.ineq_pattern.mul_add(&self.jg, d, &mut self.linearized);
        for (i, (j, (&l, (&m, &was)))) in self
            .joining
            .iter_mut()
            .zip(
                self.linearized
                    .iter()
                    .zip(mu.iter().zip(&self.model_active)),
            )
            .enumerate()
        {
            *j = !was && m + self.rho_ineq[i] * l > 0.0;
        }
        if !self.joining.iter().any(|&j| j) {
            return false;
        }
        self.add_ineq_gram(IneqRows::Joining);
        for (a, &j) in self.model_active.iter_mut().zip(&self.joining) {
            *a |= j;
        }
        // The gradient terms of the rows held active off the point's set.
        for (i, (l, (((&a, &at_p), &m), &g))) in self
            .linearized
            .iter_mut()
            .zip(self.model_active.iter().zip(&self.active).zip(mu).zip(&p.g))
            .enumerate()
        {
            *l = if a && !at_p {
                m + self.rho_ineq[i] * g
            } else {
                0.0
            };
        }
        self.g_adj.fill(0.0);
        self.ineq_pattern
            .tmul_add(&self.jg, &self.linearized, &mut self.g_adj);
        true
    }

    /// Undoes [`Newton::predict_active`]: the model back to the point's
    /// active set. `true` if it had changed.
    pub fn revert_active(&mut self) -> bool {
        if self.model_active == self.active {
            return false;
        }
        self.add_ineq_gram(IneqRows::PredictedOff);
        self.model_active.copy_from_slice(&self.active);
        self.g_adj.fill(0.0);
        true
    }

    /// `d_F = −(H_FF + δI)⁻¹ (g + g_P + H s)_F` on the free variables (`d`
    /// untouched elsewhere), `s` the step the other variables take (zero
    /// on `F`), `g_P` the gradients of the rows [`Newton::predict_active`]
    /// added (zero after an assembly): the minimizer of the quadratic model
    /// over `d_F` with the rest of the step fixed. `false` if no shift of the sequence makes
    /// `H_FF` positive definite (a non-finite Hessian).
    ///
    /// Without the coupling term `H_FA s_A`, the variables that the
    /// gradient holds against a bound step onto it, and the free variables
    /// take no account of that move. On the uniform grid in multiple
    /// shooting, the one step length is coupled to every defect. Its move
    /// onto the bound then broke every defect that the free states did not
    /// follow, and the line search cut the whole step.
    pub fn direction(&mut self, grad: &[f64], held: &[f64], free: &[bool], d: &mut [f64]) -> bool {
        if !free.iter().any(|&f| f) {
            return true;
        }
        if !self.factor_free(free) {
            return false;
        }
        self.h.mul(held, &mut self.h_held);
        for (r, (((&g, &f), &hs), &ga)) in self
            .rhs
            .iter_mut()
            .zip(grad.iter().zip(free).zip(&self.h_held).zip(&self.g_adj))
        {
            *r = if f { -(g + hs + ga) } else { 0.0 };
        }
        if !self.l.solve(&mut self.rhs) {
            return false;
        }
        for (j, &f) in free.iter().enumerate() {
            if f {
                d[j] = self.rhs[j];
            }
        }
        d.iter().all(|x| x.is_finite())
    }

    /// Factors `H_FF + δD` with the least `δ = SHIFTS[k]` that makes it
    /// positive definite, `D` by the [`ShiftScale`]; `false` if none does
    /// (a non-finite Hessian).
    ///
    /// The search starts one below the shift the last factorization needed
    /// and goes down while the next one factors too, or up until one does:
    /// the least shift of the sequence, as a search from zero finds it
    /// (positive definiteness is monotone in `δ`), in two or three
    /// attempts where the needed shift changes little from one
    /// factorization to the next instead of up to seven.
    pub fn factor_free(&mut self, free: &[bool]) -> bool {
        let scale = self.h.max_diagonal(|j| free[j], 1e-300);
        let (h, floor) = (&self.h, self.scale.floor() * scale);
        let attempt = |k: usize, l: &mut Symmetric| {
            l.copy_from(h);
            l.shift_by_diagonal(SHIFTS[k], floor);
            l.factor_on(free)
        };
        let start = self.last_shift.saturating_sub(1);
        let found = if attempt(start, &mut self.l) {
            let mut k = start;
            while k > 0 && attempt(k - 1, &mut self.spare) {
                std::mem::swap(&mut self.l, &mut self.spare);
                k -= 1;
            }
            Some(k)
        } else {
            (start + 1..SHIFTS.len()).find(|&k| attempt(k, &mut self.l))
        };
        match found {
            Some(k) => {
                self.last_shift = k;
                self.shifted = SHIFTS[k] > 0.0;
                true
            }
            None => false,
        }
    }

    /// `∇²Φ ± Σ_{i ∈ rows} ρ_i ∇g_i ∇g_iᵀ`: the inequalities' penalty
    /// curvature, each row at its own penalty of the last assembly (added,
    /// or subtracted for [`IneqRows::PredictedOff`]).
    fn add_ineq_gram(&mut self, rows: IneqRows) {
        let Self {
            h,
            ineq_plan,
            jg,
            rho_ineq,
            active,
            joining,
            model_active,
            ..
        } = self;
        h.add_weighted_gram(ineq_plan, jg, |i| {
            let (take, sign) = match rows {
                IneqRows::AtPoint => (active[i], 1.0),
                IneqRows::Joining => (joining[i], 1.0),
                IneqRows::PredictedOff => (model_active[i] && !active[i], -1.0),
            };
            if take {
                sign * rho_ineq[i]
            } else {
                0.0
            }
        });
    }

    /// `v_F ← (H_FF + δI)⁻¹ v_F` with the last [`Newton::factor_free`], `F`
    /// the free set it was given (the entries off `F` pass through
    /// unchanged). `false` if there is no factorization.
    pub fn apply_inverse(&mut self, v: &mut [f64]) -> bool {
        self.l.solve(v)
    }

    /// The second-order correction of the Newton step `d` from `p`, whose
    /// trial point `t` (its constraints evaluated) the line search would
    /// cut: with `r = (c(t) − c(p) − J_c d, g(t) − g(p) − J_g d)`, the
    /// constraints' change along the step beyond their linearization (rows
    /// of the model's active set only),
    ///
    /// ```text
    /// x_F = −(H_FF + δD)⁻¹ (ρ J_cᵀ r_c + J_gᵀ diag(ρ_i) r_g)_F ,
    /// ```
    ///
    /// `ρ_i` each inequality's penalty, by the last factorization (`free`
    /// the direction's free set, `x` zero elsewhere): the step that makes
    /// the model's linearization account for `r`, as Fletcher's correction
    /// does in an SQP. At a large
    /// penalty the matrix is dominated by `ρJᵀJ` and `x ≈ −J⁺r`, a
    /// Gauss–Newton move back onto the constraints' curved surface, whose
    /// violation the penalty `(ρ/2)‖c‖²` otherwise charges at the trial
    /// point (the Maratos effect). `false` if there is no factorization or
    /// the correction is not finite.
    pub fn second_order_correction(
        &mut self,
        p: &Point,
        t: &Point,
        d: &[f64],
        free: &[bool],
        x: &mut [f64],
    ) -> bool {
        for (r, (&cp, &ct)) in self.curvature_eq.iter_mut().zip(p.c.iter().zip(&t.c)) {
            *r = ct - cp;
        }
        for (r, (&gp, &gt)) in self.curvature_ineq.iter_mut().zip(p.g.iter().zip(&t.g)) {
            *r = gt - gp;
        }
        // r = change − J d: the products are subtracted by adding J(−d).
        for v in self.rhs.iter_mut().zip(d) {
            *v.0 = -v.1;
        }
        self.eq_pattern
            .mul_add(&self.jc, &self.rhs, &mut self.curvature_eq);
        self.ineq_pattern
            .mul_add(&self.jg, &self.rhs, &mut self.curvature_ineq);
        // Each row's curvature weighted by its penalty.
        for r in self.curvature_eq.iter_mut() {
            *r *= self.rho;
        }
        for (r, (&a, &rho)) in self
            .curvature_ineq
            .iter_mut()
            .zip(self.model_active.iter().zip(&self.rho_ineq))
        {
            *r = if a { *r * rho } else { 0.0 };
        }
        self.rhs.fill(0.0);
        self.eq_pattern
            .tmul_add(&self.jc, &self.curvature_eq, &mut self.rhs);
        self.ineq_pattern
            .tmul_add(&self.jg, &self.curvature_ineq, &mut self.rhs);
        for (v, &f) in self.rhs.iter_mut().zip(free) {
            *v = if f { -*v } else { 0.0 };
        }
        if !self.l.solve(&mut self.rhs) {
            return false;
        }
        for (j, (xj, &f)) in x.iter_mut().zip(free).enumerate() {
            *xj = if f { self.rhs[j] } else { 0.0 };
        }
        x.iter().all(|v| v.is_finite())
    }

    /// The diagonal entry `j` of the assembled `∇²Φ`.
    pub fn diagonal(&self, j: usize) -> f64 {
        self.h.diagonal(j)
    }
}

/// The inequalities whose penalty curvature [`Newton::add_ineq_gram`]
/// adds to `∇²Φ` (or takes off it).
#[derive(Debug, Clone, Copy)]
enum IneqRows {
    /// Those active at the point (the assembly's).
    AtPoint,
    /// Those a prediction adds.
    Joining,
    /// Those the model holds active off the point's set, taken off again.
    PredictedOff,
}

/// The step below which a cut Newton step lets the next assembly keep the
/// Lagrangian's curvature ([`Newton::reuse_curvature`]): a quarter of the
/// direction, the point having moved little.
pub const CURVATURE_REUSE_STEP: f64 = 0.25;

/// The shifts `δ` tried, in order (with [`ShiftScale::Own`], `δ > 1`
/// makes a negative diagonal entry positive).
pub const SHIFTS: [f64; 8] = [0.0, 1e-10, 1e-8, 1e-6, 1e-4, 1e-2, 1.0, 1e2];

/// With [`ShiftScale::Own`], the least diagonal magnitude a shift is
/// relative to, as a fraction of the largest:
/// `D_jj = max(|H_jj|, SHIFT_FLOOR·max_i |H_ii|)`.
///
/// A shift of the identity scaled by `max|H_ii|` (the Newton rule) is, on
/// the variable grids, dominated by the step lengths' diagonal (up to
/// 4e4 on pkm-line against O(1) for the accelerations): the `δ = 1e-2`
/// that serial3r-line's Hessian needs at ρ = 30 near its solution then
/// swamps the accelerations' curvature, and the preconditioned L-BFGS
/// loses it. Relative to each variable's own diagonal the shift keeps
/// it. On the nine instances of the twelve bundled problems (`bench
/// --instances 9`), mean inner iterations with the Newton rule → this
/// one: serial3r-line 2 921 → 2 109, serial3r-via 7 686 → 3 934,
/// serial3r-energy-only 3 926 → 1 383, serial3r-heavy 3 911 → 3 214,
/// pkm-via 3 317 → 1 922, pkm-line 776 → 675; more only on pkm-line-n20
/// (414 → 514) and pkm-line-uniform (105 → 107). All 108 converge
/// either way. Floors of 1e-2, 1e-4 and 1e-6 (tried with this rule for
/// the Newton directions too) did less well on the arm in all, 0.1 and
/// 0.3 worse than the Newton rule.
pub const SHIFT_FLOOR: f64 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::Hs071;

    /// The shift search finds the least shift of the sequence whatever
    /// shift the last factorization needed: for `diag(1, 1, 1, λ)` it is
    /// the first `δ` with `λ + δ > 0` by the largest diagonal (0 for
    /// λ = 0.5, 1e-4 for λ = −1e-5, 1 for λ = −0.5) and with
    /// `λ + δ·max(|λ|, 1e-3) > 0` by each variable's own (0, 1e-2 for
    /// λ = −1e-6, 1e2 for λ = −0.5), from every starting point; the
    /// factor solves the shifted system.
    /// HS071 at `w = (1.2, 4.5, 3.9, 1.4)` with `ρ = 7`, `Φ` evaluated.
    fn hs071_point() -> (Hs071, Merit, Point) {
        let nlp = Hs071::new();
        let merit = Merit::new(1, 1, 7.0, true);
        let mut p = Point::new(4, 1, 1);
        p.w = vec![1.2, 4.5, 3.9, 1.4];
        merit.value(&nlp, &mut p).unwrap();
        (nlp, merit, p)
    }

    #[test]
    fn the_shift_search_finds_the_least_shift_from_any_start() {
        let (nlp, mut merit, p) = hs071_point();
        let free = [true; 4];
        for (rule, lambda, least) in [
            (ShiftScale::Largest, 0.5, 0),
            (ShiftScale::Largest, -1e-5, 4),
            (ShiftScale::Largest, -0.5, 6),
            (ShiftScale::Own, 0.5, 0),
            (ShiftScale::Own, -1e-6, 5),
            (ShiftScale::Own, -0.5, 7),
        ] {
            let mut nw = Newton::new(&nlp, rule).unwrap();
            nw.assemble(&nlp, &p, &mut merit).unwrap();
            for start in 0..SHIFTS.len() {
                nw.h.fill_zero();
                for j in 0..4 {
                    nw.h.add(j, j, if j == 3 { lambda } else { 1.0 }).unwrap();
                }
                nw.last_shift = start;
                assert!(nw.factor_free(&free), "λ = {lambda}, start {start}");
                assert_eq!(nw.last_shift, least, "λ = {lambda}, start {start}");
                let mut x = [1.0; 4];
                assert!(nw.apply_inverse(&mut x));
                let d = match rule {
                    ShiftScale::Largest => 1.0,
                    ShiftScale::Own => f64::abs(lambda).max(SHIFT_FLOOR),
                };
                let expected = 1.0 / (lambda + SHIFTS[least] * d);
                assert!((x[3] - expected).abs() <= 1e-12 * expected.abs(), "{x:?}");
            }
        }
    }

    /// `min ½‖x − a‖²` with `c = Σx − 1` and `g = −x₂ ≤ 0`, at
    /// `x = (0.2, 0.5, 0.3)`, `ρ = 10`, `μ = 0`: `g` is inactive there, and
    /// the point's model steps past `x₂ = 0`. The row then joins, and the
    /// next direction is the exact minimizer of the model with it,
    /// `(I + ρ11ᵀ + ρe₂e₂ᵀ) d = −(x − a + ρc1 + ρx₂e₂)`; no row joins after
    /// it, and reverting gives the point's step back.
    #[test]
    fn a_row_the_step_activates_joins_the_model() {
        use crate::nlp::NlpDims;
        use crate::testproblems::auto::{AutoNlp, Functions};
        use num_dual::DualNum;
        struct Qp;
        impl Functions for Qp {
            fn eval<T: DualNum<Primitive = f64> + Copy>(
                &self,
                x: &[T],
                c: &mut [T],
                g: &mut [T],
            ) -> T {
                let a = [0.5, 0.0, 1.0];
                c[0] = x[0] + x[1] + x[2] - T::one();
                g[0] = -x[1];
                x.iter()
                    .zip(a)
                    .fold(T::zero(), |s, (&x, a)| s + (x - a) * (x - a) * 0.5)
            }
        }
        let dims = NlpDims {
            n_vars: 3,
            n_eq: 1,
            n_ineq: 1,
        };
        let nlp = AutoNlp::unbounded(Qp, dims);
        let rho = 10.0;
        let mut merit = Merit::new(1, 1, rho, true);
        let mut p = Point::new(3, 1, 1);
        p.w = vec![0.2, 0.5, 0.3];
        merit.value(&nlp, &mut p).unwrap();
        merit.gradient(&nlp, &mut p).unwrap();
        let mut nw = Newton::new(&nlp, ShiftScale::Largest).unwrap();
        nw.assemble(&nlp, &p, &mut merit).unwrap();
        let (free, held) = ([true; 3], [0.0; 3]);
        let mut d = [0.0; 3];
        assert!(nw.direction(&p.grad, &held, &free, &mut d));
        assert!(p.w[1] + d[1] < 0.0, "{d:?}");
        assert!(nw.predict_active(&p, &merit.mu, &d));
        let mut joined = [0.0; 3];
        assert!(nw.direction(&p.grad, &held, &free, &mut joined));
        // The model with the row, solved by Cholesky.
        let a = [0.5, 0.0, 1.0];
        let c = p.w.iter().sum::<f64>() - 1.0;
        let mut m = [0.0; 9];
        let mut want = [0.0; 3];
        for r in 0..3 {
            for k in 0..3 {
                m[r * 3 + k] = f64::from(u8::from(r == k)) + rho;
            }
            want[r] = -(p.w[r] - a[r] + rho * c);
        }
        m[4] += rho;
        want[1] -= rho * p.w[1];
        assert!(crate::dense::cholesky_in_place(&mut m, 3));
        crate::dense::cholesky_solve(&m, 3, &mut want);
        for (x, y) in joined.iter().zip(&want) {
            assert!((x - y).abs() <= 1e-12, "{joined:?} against {want:?}");
        }
        assert!(!nw.predict_active(&p, &merit.mu, &joined));
        assert!(nw.revert_active());
        let mut back = [0.0; 3];
        assert!(nw.direction(&p.grad, &held, &free, &mut back));
        for (x, y) in back.iter().zip(&d) {
            assert!((x - y).abs() <= 1e-12, "{back:?} against {d:?}");
        }
    }

    /// With variable 3 held and stepping by `s`, the free variables' step
    /// minimizes the quadratic model `gᵀd + ½dᵀHd` over `d_F` with
    /// `d₃ = s` fixed: `H_FF d_F = −(g_F + H_F3 s)`, checked against the
    /// model's gradient on `F`, which must vanish; with `s = 0` it is the
    /// plain Newton step on `F`.
    /// The second-order correction takes the constraints' curvature along
    /// a step out of the trial point. At a large penalty, where `ρJᵀJ`
    /// dominates the matrix, `c` and the active `g` at `p + d + x` differ
    /// from their linearizations `c + J d` by `O(|d|³)` (the correction
    /// uses the Jacobian at `p`), while at `p + d` they differ by
    /// `r = O(|d|²)` (HS071's equality is a sphere and its inequality a
    /// product). So the ratio of the two falls as the step: at a quarter of
    /// the step it is about a quarter.
    #[test]
    fn the_second_order_correction_returns_the_rows_to_their_linearization() {
        let nlp = Hs071::new();
        // Multipliers that make the first-order estimates `λ + ρc = 0.3`,
        // `μ + ρg = 0.8` (the inequality active), as near a solution: the
        // Lagrangian's curvature is then O(1) beside `ρJᵀJ`.
        let rho = 1e5;
        let mut merit = Merit::new(1, 1, rho, true);
        let mut p = Point::new(4, 1, 1);
        p.w = vec![1.2, 4.5, 3.9, 1.4];
        merit.value(&nlp, &mut p).unwrap();
        merit.lambda[0] = 0.3 - rho * p.c[0];
        merit.mu[0] = 0.8 - rho * p.g[0];
        merit.value(&nlp, &mut p).unwrap();
        let mut nw = Newton::new(&nlp, ShiftScale::Largest).unwrap();
        nw.assemble(&nlp, &p, &mut merit).unwrap();
        assert!(nw.model_active[0], "the inequality is in the model");
        let free = [true; 4];
        assert!(nw.factor_free(&free));
        let mut ratios = Vec::new();
        for scale in [0.25, 0.0625] {
            let d: Vec<f64> = [0.2, -0.4, 0.3, 0.1].iter().map(|v| v * scale).collect();
            let mut t = Point::new(4, 1, 1);
            t.w = (0..4).map(|j| p.w[j] + d[j]).collect();
            merit.value(&nlp, &mut t).unwrap();
            let (mut c_lin, mut g_lin) = (p.c.clone(), p.g.clone());
            nw.eq_pattern.mul_add(&nw.jc, &d, &mut c_lin);
            nw.ineq_pattern.mul_add(&nw.jg, &d, &mut g_lin);
            let mut x = [0.0; 4];
            assert!(nw.second_order_correction(&p, &t, &d, &free, &mut x));
            let w: Vec<f64> = (0..4).map(|j| p.w[j] + d[j] + x[j]).collect();
            let (mut c, mut g) = ([0.0], [0.0]);
            nlp.constraints(&w, &mut c, &mut g).unwrap();
            let (rc, rg) = (t.c[0] - c_lin[0], t.g[0] - g_lin[0]);
            assert!(rc.abs() > 1e-3 && rg.abs() > 1e-4, "r = ({rc}, {rg})");
            let ratio = ((c[0] - c_lin[0]) / rc)
                .abs()
                .max(((g[0] - g_lin[0]) / rg).abs());
            ratios.push(ratio);
        }
        assert!(ratios[0] < 0.3, "corrected/uncorrected: {ratios:?}");
        assert!(
            ratios[1] < 0.35 * ratios[0],
            "corrected/uncorrected: {ratios:?}"
        );
    }

    #[test]
    fn the_free_step_takes_the_held_variables_move_into_account() {
        let (nlp, mut merit, p) = hs071_point();
        let mut nw = Newton::new(&nlp, ShiftScale::Largest).unwrap();
        nw.assemble(&nlp, &p, &mut merit).unwrap();
        let h = [
            [4.0, 1.0, 0.5, 2.0],
            [1.0, 3.0, 0.0, -1.0],
            [0.5, 0.0, 2.0, 0.5],
            [2.0, -1.0, 0.5, 5.0],
        ];
        nw.h.fill_zero();
        for (i, row) in h.iter().enumerate() {
            for (j, &v) in row.iter().enumerate().take(i + 1) {
                nw.h.add(i, j, v).unwrap();
            }
        }
        let grad = [1.0, -2.0, 0.5, 3.0];
        let free = [true, true, true, false];
        for s in [0.0, -0.7] {
            let held = [0.0, 0.0, 0.0, s];
            let mut d = [0.0, 0.0, 0.0, s];
            assert!(nw.direction(&grad, &held, &free, &mut d));
            assert_eq!(d[3], s, "the held entry is left as it was");
            for (i, row) in h.iter().enumerate().take(3) {
                let model_grad: f64 = grad[i] + (0..4).map(|j| row[j] * d[j]).sum::<f64>();
                assert!(
                    model_grad.abs() < 1e-12,
                    "s = {s}: ∂m/∂d_{i} = {model_grad}"
                );
            }
        }
    }

    /// The generalized Hessian of Φ against central differences of ∇Φ, at a
    /// point where no max(0, ·) term changes within the step.
    #[test]
    fn the_augmented_lagrangian_hessian_agrees_with_differences_of_its_gradient() {
        let nlp = Hs071::new();
        // The last case gives the inequality its own penalty
        // (`PenaltyRows::Violated`), active (`μ + ρ_i g = 40 − 3.5·4.48 > 0`).
        for (mu, scale, label) in [
            (0.8, 1.0, "active"),
            (0.0, 1.0, "inactive"),
            (40.0, 0.5, "own penalty"),
        ] {
            let mut merit = Merit::new(1, 1, 7.0, true);
            merit.lambda[0] = 0.3;
            merit.mu[0] = mu;
            merit.scale_ineq[0] = scale;
            let mut p = Point::new(4, 1, 1);
            p.w = vec![1.2, 4.5, 3.9, 1.4];
            merit.value(&nlp, &mut p).unwrap();
            let mut nw = Newton::new(&nlp, ShiftScale::Largest).unwrap();
            nw.assemble(&nlp, &p, &mut merit).unwrap();
            let h = 1e-6;
            for j in 0..4 {
                let mut grad = |x: f64| {
                    let mut q = Point::new(4, 1, 1);
                    q.w = p.w.clone();
                    q.w[j] += x;
                    merit.value(&nlp, &mut q).unwrap();
                    merit.gradient(&nlp, &mut q).unwrap();
                    q.grad
                };
                let (gp, gm) = (grad(h), grad(-h));
                for i in 0..4 {
                    let fd = (gp[i] - gm[i]) / (2.0 * h);
                    let an = nw.h.values[i * 4 + j];
                    assert!(
                        (fd - an).abs() <= 1e-5 * (1.0 + fd.abs()),
                        "{label} ({i},{j}): {an} vs {fd}"
                    );
                }
            }
        }
    }
}
