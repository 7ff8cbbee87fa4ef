//! Polish (as ALTRO's projected-Newton phase): Newton steps on the KKT
//! system of the active constraints,
//!
//! ```text
//!     [ H_FF + δI   A_Fᵀ ] [ dw_F ]     [ r_F ]
//!     [ A_F         −εI  ] [ dy   ] = − [ c_A ]
//! ```
//!
//! with `H = ∇²L` (exact, from the problem), `r = ∇L` at the current
//! multipliers, `A` the Jacobian of the equalities and of the active
//! inequalities, restricted to the variables `F` not held at a bound. A step
//! is kept only if the common KKT error decreases; the best point is
//! returned. After each step the working set is revised: a row whose Newton
//! multiplier `μ_i + α dy_i` is negative leaves it, a violated row enters
//! (one that left, only once its violation has grown [`ENTRY_GROWTH`]
//! times).
//!
//! * The working set starts from the augmented Lagrangian's multiplier
//!   estimates and the rows near their limit, and may hold rows that the
//!   optimal active set does not; a Newton step that keeps them as
//!   equalities can then fail to lower the error at every damping. Such a
//!   step is taken again once, from the same point, without the rows its
//!   undamped solution gives a negative multiplier (on pkm-line the first
//!   polish then succeeds, and the solve ends three outer iterations
//!   sooner). When the undamped step itself fails and gives such rows, the
//!   step is taken again without them at once, before any damping: on
//!   pkm-line two of its eight steps failed so, each after five damped
//!   factorizations and up to fifteen trial points that the retry then did
//!   without (the same polished points on all twelve bundled problems; the
//!   solve's median over nine instances, five runs each, fell from
//!   41–44 to 36–37 ms in two alternating passes).
//!
//! A step is started only if it ends before the wall-time limit, judged by
//! what the last one took (the first by what the caller expects one to
//! take), and so is each of a step's factorizations.

use crate::error::EvalError;
use crate::kkt::{self, KktResiduals, Tolerances};
use crate::nlp::{LagrangianHessian, Nlp};
use crate::options::Deadline;
use crate::result::Multipliers;
use crate::sparse::SparsityPattern;

use super::polish_kkt::{KktMatrix, SymbolicCache};
use crate::bounds::free_variables;
use crate::least_squares::{trial, Jacobians, Lsq};

/// What a polish achieved.
pub struct Polished {
    pub w: Vec<f64>,
    pub multipliers: Multipliers,
    pub kkt: KktResiduals,
    /// Newton steps taken.
    pub steps: usize,
}

/// A row that left the working set (its Newton multiplier negative)
/// enters it again only once its violation exceeds this many times what it
/// was when it left. Without it such a row, still violated after the step
/// taken without it, entered again at once, and the next step failed and
/// was taken again without it: on pkm-line four of the polish's ten steps
/// failed so (two of eight now, ending at the same point).
const ENTRY_GROWTH: f64 = 2.0;

/// Takes the rows `leaving` out of the working set `active`, their
/// multipliers to zero, and records their violation `g` as they leave.
fn leave(leaving: &[usize], g: &[f64], active: &mut [bool], mu: &mut [f64], left_at: &mut [f64]) {
    for &i in leaving {
        active[i] = false;
        mu[i] = 0.0;
        left_at[i] = g[i].max(0.0);
    }
}

/// Polishes `(w, m)`; `None` if the problem has no Hessian. `first_step`
/// is what a step is expected to take before one has been timed (it
/// evaluates the Hessian and factorizes a matrix larger than the Hessian:
/// at least what the caller's last Hessian evaluation and factorization
/// took), so that a polish is not started too near the wall-time limit.
#[allow(clippy::too_many_arguments)]
pub fn polish(
    nlp: &dyn Nlp,
    w0: &[f64],
    m0: &Multipliers,
    kkt0: &KktResiduals,
    tol: &Tolerances,
    max_steps: usize,
    deadline: &Deadline,
    first_step: std::time::Duration,
) -> Result<Option<Polished>, EvalError> {
    let Some(hess) = nlp.hessian() else {
        return Ok(None);
    };
    let mut ws = Polisher::new(nlp, hess, w0, m0, kkt0)?;
    let mut step_time = first_step;
    // Whether the last step failed and is being taken again with a smaller
    // working set.
    let mut retried = false;
    for step in 1..=max_steps {
        if !deadline.allows(step_time) {
            break;
        }
        let started = std::time::Instant::now();
        let Some(mut system) = ws.system()? else {
            break;
        };
        let base = (ws.w.clone(), ws.lambda.clone(), ws.mu.clone());
        let (improved, leaving) = ws.damped_step(&mut system, &base, step, retried, deadline);
        step_time = started.elapsed();
        if !improved {
            if leaving.is_empty() || retried {
                break;
            }
            // Once more from the same point, without the leaving rows.
            retried = true;
            ws.w.copy_from_slice(&base.0);
            ws.lambda.copy_from_slice(&base.1);
            ws.mu.copy_from_slice(&base.2);
            ws.leave(&leaving);
            continue;
        }
        retried = false;
        if ws.best.kkt.is_converged(tol) {
            break;
        }
        ws.revise(&leaving, tol.primal)?;
    }
    Ok(Some(ws.best))
}

/// The polish's point, multipliers, working set and buffers.
struct Polisher<'a> {
    nlp: &'a dyn Nlp,
    hess: &'a dyn LagrangianHessian,
    /// The constraint Jacobians' pattern and values.
    jac: Jacobians,
    hs: SparsityPattern,
    sparse: bool,
    hv: Vec<f64>,
    c: Vec<f64>,
    g: Vec<f64>,
    r: Vec<f64>,
    /// The constraints at a trial point.
    ct: Vec<f64>,
    gt: Vec<f64>,
    w: Vec<f64>,
    lambda: Vec<f64>,
    mu: Vec<f64>,
    /// The working set of inequality rows.
    active: Vec<bool>,
    /// The violation of each row when it last left the working set (zero
    /// if it never did).
    left_at: Vec<f64>,
    lsq: Option<Lsq>,
    symbolic: SymbolicCache,
    best: Polished,
}

/// One step's Newton system: the free variables, the working set's rows,
/// the KKT matrix and its right-hand side.
struct System {
    free: Vec<usize>,
    rows: Vec<usize>,
    matrix: KktMatrix,
    rhs: Vec<f64>,
    /// The Hessian's largest diagonal entry (at least 1): the scale of
    /// the damping.
    hnorm: f64,
}

impl<'a> Polisher<'a> {
    /// The polish at `(w0, m0)`, whose residuals are `kkt0`.
    fn new(
        nlp: &'a dyn Nlp,
        hess: &'a dyn LagrangianHessian,
        w0: &[f64],
        m0: &Multipliers,
        kkt0: &KktResiduals,
    ) -> Result<Self, EvalError> {
        let d = nlp.dims();
        let (nv, ne, ni) = (d.n_vars, d.n_eq, d.n_ineq);
        let hs = hess.hessian_structure();
        let (mut c, mut g) = (vec![0.0; ne], vec![0.0; ni]);
        let w = w0.to_vec();
        let mut mu = m0.mu.clone();
        nlp.constraints(&w, &mut c, &mut g)?;
        // The working set: rows with a positive multiplier, and rows within
        // `NEAR` of their limit (the augmented Lagrangian leaves nearly
        // active rows with zero multipliers; a Newton step would cross them).
        const NEAR: f64 = 1e-4;
        let active: Vec<bool> = (0..ni).map(|i| mu[i] > 0.0 || g[i] > -NEAR).collect();
        for i in 0..ni {
            if !active[i] {
                mu[i] = 0.0;
            }
        }
        Ok(Self {
            nlp,
            hess,
            sparse: crate::symmetric::is_sparse(hs.nnz(), nv),
            jac: Jacobians::of(nlp),
            hv: vec![0.0; hs.nnz()],
            hs,
            c,
            g,
            r: vec![0.0; nv],
            ct: vec![0.0; ne],
            gt: vec![0.0; ni],
            best: Polished {
                w: w.clone(),
                multipliers: m0.clone(),
                kkt: kkt0.clone(),
                steps: 0,
            },
            w,
            lambda: m0.lambda.clone(),
            mu,
            active,
            left_at: vec![0.0; ni],
            lsq: None,
            symbolic: SymbolicCache::default(),
        })
    }

    /// The Newton system at the current point, assembled once per step
    /// (entries summed per position); `None` where it cannot be.
    fn system(&mut self) -> Result<Option<System>, EvalError> {
        let nlp = self.nlp;
        let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
        let (w, nv, ne) = (&self.w, self.w.len(), self.c.len());
        nlp.constraints(w, &mut self.c, &mut self.g)?;
        nlp.lagrangian_gradient(w, 1.0, &self.lambda, &self.mu, &mut self.r)?;
        let free = free_variables(w, &self.r, lo, hi);
        let mut col_of = vec![usize::MAX; nv];
        for (k, &j) in free.iter().enumerate() {
            col_of[j] = k;
        }
        let rows: Vec<usize> = (0..self.g.len()).filter(|&i| self.active[i]).collect();
        let nf = free.len();
        let dim = nf + ne + rows.len();
        self.hess
            .hessian_values(w, 1.0, &self.lambda, &self.mu, &mut self.hv)?;
        let Jacobians { jc, jg, .. } = &mut self.jac;
        nlp.jacobian_values(w, jc, jg)?;
        let mut entries: Vec<(usize, usize, f64)> = Vec::new();
        let mut h_diag = vec![0.0; nf];
        let hs = &self.hs;
        for ((&a, &b), &v) in hs.rows.iter().zip(&hs.cols).zip(&self.hv) {
            let (ca, cb) = (col_of[a], col_of[b]);
            if ca != usize::MAX && cb != usize::MAX {
                entries.push((ca, cb, v));
                if a != b {
                    entries.push((cb, ca, v));
                } else {
                    h_diag[ca] += v;
                }
            }
        }
        let mut row_of = vec![usize::MAX; self.g.len()];
        for (k, &i) in rows.iter().enumerate() {
            row_of[i] = nf + ne + k;
        }
        let Jacobians { js, jc, jg } = &self.jac;
        for ((&i, &j), &v) in js.eq.rows.iter().zip(&js.eq.cols).zip(jc) {
            if col_of[j] != usize::MAX {
                entries.push((nf + i, col_of[j], v));
                entries.push((col_of[j], nf + i, v));
            }
        }
        for ((&i, &j), &v) in js.ineq.rows.iter().zip(&js.ineq.cols).zip(jg) {
            if row_of[i] != usize::MAX && col_of[j] != usize::MAX {
                entries.push((row_of[i], col_of[j], v));
                entries.push((col_of[j], row_of[i], v));
            }
        }
        let hnorm = h_diag.iter().map(|v| v.abs()).fold(1.0, f64::max);
        for k in 0..dim {
            entries.push((k, k, if k >= nf { -1e-12 * hnorm } else { 0.0 }));
        }
        let Some(matrix) = KktMatrix::assemble(&entries, dim, nf, self.sparse, &mut self.symbolic)
        else {
            return Ok(None);
        };
        let mut rhs = vec![0.0; dim];
        for (k, &j) in free.iter().enumerate() {
            rhs[k] = -self.r[j];
        }
        for i in 0..ne {
            rhs[nf + i] = -self.c[i];
        }
        for (k, &i) in rows.iter().enumerate() {
            rhs[nf + ne + k] = -self.g[i];
        }
        Ok(Some(System {
            free,
            rows,
            matrix,
            rhs,
            hnorm,
        }))
    }

    /// Levenberg–Marquardt damping: for δ = 0, 1e-8, …, 1 (relative to the
    /// Hessian's diagonal) solve, then backtrack; keep the first step that
    /// lowers the KKT error (into `best`). The flat directions of a nearly
    /// degenerate reduced Hessian need δ > 0; the steps start from `base`,
    /// the point and multipliers `(w, λ, μ)` the step began at. Returns
    /// whether a step was kept, and the working-set rows with a negative Newton multiplier: at
    /// the undamped full step, replaced by those at the accepted step.
    fn damped_step(
        &mut self,
        system: &mut System,
        (w_base, lambda_base, mu_base): &(Vec<f64>, Vec<f64>, Vec<f64>),
        step: usize,
        retried: bool,
        deadline: &Deadline,
    ) -> (bool, Vec<usize>) {
        let (nf, ne) = (system.free.len(), self.c.len());
        let mut leaving: Vec<usize> = Vec::new();
        let mut solve_time = std::time::Duration::ZERO;
        for delta in [0.0, 1e-8, 1e-6, 1e-4, 1e-2, 1.0] {
            // Each damping factorizes anew (seconds for a dense system of
            // thousands of rows): the next is started only if it ends
            // before the limit, judged by the last.
            if !deadline.allows(solve_time) {
                break;
            }
            let solve_started = std::time::Instant::now();
            let solved = system.matrix.solve(delta * system.hnorm, &system.rhs);
            solve_time = solve_started.elapsed();
            let Some(x) = solved else {
                continue;
            };
            if delta == 0.0 {
                leaving.extend(
                    system
                        .rows
                        .iter()
                        .enumerate()
                        .filter(|&(k, &i)| mu_base[i] + x[nf + ne + k] < 0.0)
                        .map(|(_, &i)| i),
                );
            }
            let mut alpha = 1.0;
            for _ in 0..3 {
                for (k, &j) in system.free.iter().enumerate() {
                    let (lo, hi) = (self.nlp.lower_bounds()[j], self.nlp.upper_bounds()[j]);
                    self.w[j] = (w_base[j] + alpha * x[k]).clamp(lo, hi);
                }
                for i in 0..ne {
                    self.lambda[i] = lambda_base[i] + alpha * x[nf + i];
                }
                for (k, &i) in system.rows.iter().enumerate() {
                    self.mu[i] = mu_base[i] + alpha * x[nf + ne + k];
                }
                if self.improves(&system.free, step) {
                    leaving.clear();
                    leaving.extend(system.rows.iter().filter(|&&i| self.mu[i] < 0.0));
                    self.mu.copy_from_slice(&self.best.multipliers.mu);
                    return (true, leaving);
                }
                alpha *= 0.5;
            }
            // The undamped step failed with rows whose Newton multipliers
            // are negative: take it again without them before damping.
            if delta == 0.0 && !leaving.is_empty() && !retried {
                break;
            }
        }
        (false, leaving)
    }

    /// Whether the trial point `w` lowers the KKT error at its
    /// least-squares multipliers; if so it becomes `best` (of step `step`).
    ///
    /// The KKT error is at least the primal infeasibility: a trial point no
    /// more feasible than the best error is rejected before its
    /// least-squares multipliers are formed (most rejected trials are; the
    /// decision is the same).
    fn improves(&mut self, free: &[usize], step: usize) -> bool {
        let (nlp, w) = (self.nlp, &self.w);
        let hopeful = nlp.constraints(w, &mut self.ct, &mut self.gt).is_ok()
            && kkt::primal_infeasibility(nlp, w, &self.ct, &self.gt)
                < self.best.kkt.overall_error();
        if !hopeful {
            return false;
        }
        let judged = trial(
            nlp,
            w,
            &self.active,
            free,
            &mut self.jac,
            &mut self.r,
            self.sparse,
            &mut self.lsq,
        );
        match judged {
            Some((kkt, multipliers)) if kkt.overall_error() < self.best.kkt.overall_error() => {
                self.best = Polished {
                    w: w.clone(),
                    multipliers,
                    kkt,
                    steps: step,
                };
                true
            }
            _ => false,
        }
    }

    /// Takes the rows `leaving` out of the working set (see [`leave`]).
    fn leave(&mut self, leaving: &[usize]) {
        leave(
            leaving,
            &self.g,
            &mut self.active,
            &mut self.mu,
            &mut self.left_at,
        );
    }

    /// The working set revised at the best point: the `leaving` rows out,
    /// the rows violated beyond `tol_primal` (and beyond [`ENTRY_GROWTH`]
    /// times their violation when they left) in.
    fn revise(&mut self, leaving: &[usize], tol_primal: f64) -> Result<(), EvalError> {
        self.w.copy_from_slice(&self.best.w);
        self.lambda.copy_from_slice(&self.best.multipliers.lambda);
        self.nlp.constraints(&self.w, &mut self.c, &mut self.g)?;
        self.leave(leaving);
        for i in 0..self.g.len() {
            if !self.active[i]
                && self.g[i] > tol_primal
                && self.g[i] > ENTRY_GROWTH * self.left_at[i]
            {
                self.active[i] = true;
                self.left_at[i] = 0.0;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::{JacobianStructure, LagrangianHessian, NlpDims};
    use crate::sparse::SparsityPattern;
    use std::time::Duration;

    const ZERO: Duration = Duration::ZERO;

    /// `min (x − 2)² + (y − 1)²` s.t. `x + y ≤ 2`, `x ≤ 1.6`: the first row
    /// is active at `(1.5, 0.5)` with `μ₁ = 1`, the second is not (`g₂ = −0.1`).
    /// With both rows as equalities the Newton step goes to `(1.6, 0.4)`,
    /// where `μ₂ = −0.4`.
    struct TwoRows {
        lo: [f64; 2],
        hi: [f64; 2],
    }

    impl Nlp for TwoRows {
        fn dims(&self) -> NlpDims {
            NlpDims {
                n_vars: 2,
                n_eq: 0,
                n_ineq: 2,
            }
        }
        fn lower_bounds(&self) -> &[f64] {
            &self.lo
        }
        fn upper_bounds(&self) -> &[f64] {
            &self.hi
        }
        fn initial_point(&self) -> Vec<f64> {
            vec![0.0; 2]
        }
        fn objective(&self, w: &[f64]) -> Result<f64, EvalError> {
            Ok((w[0] - 2.0).powi(2) + (w[1] - 1.0).powi(2))
        }
        fn gradient(&self, w: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
            grad[0] = 2.0 * (w[0] - 2.0);
            grad[1] = 2.0 * (w[1] - 1.0);
            Ok(())
        }
        fn constraints(&self, w: &[f64], _c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError> {
            g[0] = w[0] + w[1] - 2.0;
            g[1] = w[0] - 1.6;
            Ok(())
        }
        fn jacobian_structure(&self) -> JacobianStructure {
            let mut ineq = SparsityPattern::new(2, 2);
            for (r, c) in [(0, 0), (0, 1), (1, 0)] {
                ineq.push(r, c);
            }
            JacobianStructure {
                eq: SparsityPattern::new(0, 2),
                ineq,
            }
        }
        fn jacobian_values(
            &self,
            _w: &[f64],
            _jc: &mut [f64],
            jg: &mut [f64],
        ) -> Result<(), EvalError> {
            jg.fill(1.0);
            Ok(())
        }
        fn hessian(&self) -> Option<&dyn LagrangianHessian> {
            Some(self)
        }
    }

    impl LagrangianHessian for TwoRows {
        fn hessian_structure(&self) -> SparsityPattern {
            let mut p = SparsityPattern::new(2, 2);
            p.push(0, 0);
            p.push(1, 1);
            p
        }
        fn hessian_values(
            &self,
            _w: &[f64],
            sigma: f64,
            _lambda: &[f64],
            _mu: &[f64],
            values: &mut [f64],
        ) -> Result<(), EvalError> {
            values.fill(2.0 * sigma);
            Ok(())
        }
    }

    /// Polishes `TwoRows` from `w0` with the estimates `mu0` and checks that
    /// it ends at its solution with the second row inactive.
    fn polishes_to_the_solution(w0: [f64; 2], mu0: [f64; 2]) {
        let nlp = TwoRows {
            lo: [f64::NEG_INFINITY; 2],
            hi: [f64::INFINITY; 2],
        };
        let mut m0 = Multipliers::zeros(2, 0, 2);
        m0.mu.copy_from_slice(&mu0);
        let kkt0 = kkt::evaluate(&nlp, &w0, &m0).unwrap();
        let tol = Tolerances::default();
        assert!(!kkt0.is_converged(&tol));
        let pol = polish(&nlp, &w0, &m0, &kkt0, &tol, 10, &Deadline::new(None), ZERO)
            .unwrap()
            .unwrap();
        assert!(pol.kkt.is_converged(&tol), "{:?}", pol.kkt);
        let at = |w: f64, v: f64| (w - v).abs() < 1e-9;
        assert!(at(pol.w[0], 1.5) && at(pol.w[1], 0.5), "{:?}", pol.w);
        assert!(at(pol.multipliers.mu[0], 1.0), "{:?}", pol.multipliers.mu);
        assert_eq!(pol.multipliers.mu[1], 0.0);
    }

    /// With less time left than a first step is expected to take, no step
    /// is started and the starting point comes back; with enough, the
    /// polish reaches the solution as above.
    #[test]
    fn no_step_is_started_that_the_expected_first_step_would_take_past_the_limit() {
        let nlp = TwoRows {
            lo: [f64::NEG_INFINITY; 2],
            hi: [f64::INFINITY; 2],
        };
        let w0 = [1.52, 0.47];
        let mut m0 = Multipliers::zeros(2, 0, 2);
        m0.mu.copy_from_slice(&[1.0, 0.3]);
        let kkt0 = kkt::evaluate(&nlp, &w0, &m0).unwrap();
        let tol = Tolerances::default();
        let hour = Deadline::new(Some(Duration::from_secs(3600)));
        for (first_step, fits) in [
            (Duration::from_secs(7200), false),
            (Duration::from_secs(1), true),
        ] {
            let pol = polish(&nlp, &w0, &m0, &kkt0, &tol, 10, &hour, first_step)
                .unwrap()
                .unwrap();
            if !fits {
                assert_eq!(pol.steps, 0);
                assert_eq!(pol.w, w0);
            } else {
                assert!(
                    pol.steps >= 1 && pol.kkt.is_converged(&tol),
                    "{:?}",
                    pol.kkt
                );
            }
        }
    }

    /// Near the solution with a positive estimate for the inactive second
    /// row, the working set starts with both rows. The first step lowers
    /// the error (the least-squares multiplier of the second row is clipped
    /// at 0); the second row must then leave, or every later step keeps it
    /// as an equality and stops at stationarity 0.25.
    #[test]
    fn a_row_whose_newton_multiplier_turns_negative_leaves_the_working_set() {
        polishes_to_the_solution([1.52, 0.47], [1.0, 0.3]);
    }

    /// At the solution with a small positive estimate for the second row
    /// (error 1e-4), no step with both rows lowers the error: the step is
    /// taken again without the second row, whose Newton multiplier is
    /// negative.
    #[test]
    fn a_failed_step_is_taken_again_without_the_rows_it_gives_negative_multipliers() {
        polishes_to_the_solution([1.5, 0.5], [1.0, 1e-4]);
    }
}
