//! The QP subproblem of one SQP iteration, given to Clarabel in its form
//! `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`:
//!
//! ```text
//!     min ½ dᵀBd + ∇fᵀd   s.t.  J_c d = −c        (zero cone)
//!                               J_g d ≤ −g        (nonnegative cone)
//!                               lo − w ≤ d ≤ hi − w
//! ```
//!
//! Clarabel's duals `z` satisfy `Px + q + Aᵀz = 0`: on the rows above they
//! are `λ` and `μ` in the signs of docs/formulation.md §2.5 (bound multipliers are
//! read off the Lagrangian gradient at the new point). The
//! elastic QP relaxes the linearized constraints by ℓ1 slacks,
//! `J_c d − p + n = −c`, `J_g d − t ≤ −g`, `p, n, t ≥ 0`, at the cost
//! `ρ_e Σ(p + n + t)`; it is always feasible.

use std::time::Duration;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::nlp::JacobianStructure;
use crate::options::Deadline;
use crate::symmetric::Symmetric;

/// The data of one linearization.
pub struct Linearization<'a> {
    /// `B`, positive definite (dense or sparse).
    pub b: &'a Symmetric,
    pub grad: &'a [f64],
    pub c: &'a [f64],
    pub g: &'a [f64],
    pub structure: &'a JacobianStructure,
    pub jc: &'a [f64],
    pub jg: &'a [f64],
    pub w: &'a [f64],
    pub lo: &'a [f64],
    pub hi: &'a [f64],
}

/// A QP step and its multipliers.
pub struct QpStep {
    pub d: Vec<f64>,
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    pub status: SolverStatus,
    pub elastic: bool,
}

impl QpStep {
    /// The multipliers of the same QP without the term `½ρ‖Ad‖²` that `B`
    /// carries (`B = B₀ + ρAᵀA`, `ρ = gram_weight`, `A` the equality rows,
    /// the inequality rows marked in `in_gram` and some bound rows).
    /// Stationarity `(B₀ + ρAᵀA)d + ∇f + J_cᵀλ + J_gᵀμ + z = 0` is that of
    /// `B₀` with `λ + ρJ_c d`, `μ + ρJ_g d` on the marked rows and `z + ρd`
    /// on the bound rows; on the QP's active set `J_c d = −c` and
    /// `J_g d = −g`, so the step is the same and these are its multipliers.
    /// Left as they were, they are off by `ρc` and `ρg`, which near a
    /// solution is the floor of the stationarity at large `ρ`. `μ` stays
    /// nonnegative; bound multipliers are not the QP's (the SQP reads them
    /// off the Lagrangian gradient).
    pub fn remove_augmentation(
        &mut self,
        lin: &Linearization<'_>,
        gram_weight: f64,
        in_gram: &[bool],
    ) {
        if gram_weight == 0.0 {
            return;
        }
        let mut jd = vec![0.0; self.lambda.len()];
        lin.structure.eq.mul_add(lin.jc, &self.d, &mut jd);
        for (l, v) in self.lambda.iter_mut().zip(&jd) {
            *l += gram_weight * v;
        }
        let mut jd = vec![0.0; self.mu.len()];
        lin.structure.ineq.mul_add(lin.jg, &self.d, &mut jd);
        for (i, u) in self.mu.iter_mut().enumerate() {
            // A marked row the QP leaves slack (slack above its dual) keeps
            // its dual: there the term changed the step instead.
            let slack = -(lin.g[i] + jd[i]);
            if in_gram[i] && *u > slack {
                *u = (*u + gram_weight * jd[i]).max(0.0);
            }
        }
    }
}

/// Clarabel's default gap and feasibility tolerance: the loosest a QP is
/// solved to.
pub const DEFAULT_QP_TOLERANCE: f64 = 1e-8;
/// The tightest QP tolerance asked for.
pub const TIGHTEST_QP_TOLERANCE: f64 = 1e-11;

/// The QP solvers of a solve: built at the first iteration (one for the
/// QP, one for its elastic relaxation, when needed), then given the new
/// values through Clarabel's `update_*` (the sparsity patterns never
/// change: `P` is the full upper triangle of `B`, `A` the Jacobians'
/// patterns and the bound rows; presolve and zero dropping are off, as the
/// updates require). The values are scattered straight into
/// compressed-column order, so no QP after the first sorts its entries. The QP's tolerance is set per solve
/// (`update_settings`), so that one factorization pattern serves every
/// accuracy.
#[derive(Default)]
pub struct QpWorkspace {
    main: Option<Cached>,
    /// The tolerance `main` is currently set to.
    main_tolerance: f64,
    elastic: Option<Cached>,
    /// How many times a solver was built (setup) rather than updated.
    pub builds: usize,
    /// Clarabel's interior-point iterations, over every QP solved.
    pub interior_iterations: usize,
    /// QPs solved again at the default tolerance after a tighter solve
    /// did not finish.
    pub retries: usize,
    /// The tightest tolerance still asked for: a tolerance at which a QP
    /// did not finish raises it to ten times that tolerance for the rest of
    /// the solve (at large N Clarabel's dual residual stalls near 1e-9 and
    /// the tight solve ends `AlmostSolved` after as many iterations as a
    /// full solve — paid twice at every iteration otherwise).
    floor: f64,
    /// The solve's wall-time limit: each QP gets the time left as
    /// Clarabel's `time_limit` (checked at every interior-point iteration;
    /// one QP takes tens of seconds at hundreds of variables in single
    /// shooting), and one that runs out of it ends the QPs of the step.
    deadline: Deadline,
    /// Whether a QP ended for want of time (then `solve` returned `None`).
    pub out_of_time: bool,
}

impl QpWorkspace {
    /// A workspace whose QPs end by `deadline`.
    pub fn until(deadline: Deadline) -> Self {
        Self {
            deadline,
            ..Self::default()
        }
    }

    /// Solves the QP to `tolerance` (clamped to
    /// [`TIGHTEST_QP_TOLERANCE`, `DEFAULT_QP_TOLERANCE`] and above the
    /// floor that failed solves set); when a tighter
    /// solve does not finish, again at the default tolerance; then falls
    /// back to the elastic QP when Clarabel does not return `Solved` (e.g.
    /// `PrimalInfeasible`, `AlmostSolved`, `InsufficientProgress`,
    /// `NumericalError`). `None` if even that fails.
    pub fn solve(
        &mut self,
        lin: &Linearization<'_>,
        elastic_penalty: f64,
        max_iter: u32,
        tolerance: f64,
    ) -> Option<QpStep> {
        let floor = self.floor.max(TIGHTEST_QP_TOLERANCE);
        let tolerance = tolerance.clamp(floor, DEFAULT_QP_TOLERANCE);
        let both = [tolerance, DEFAULT_QP_TOLERANCE];
        let tries = if tolerance < DEFAULT_QP_TOLERANCE {
            &both[..]
        } else {
            &both[..1]
        };
        for (i, &tol) in tries.iter().enumerate() {
            if self.main.is_some() && tol != self.main_tolerance {
                let set = settings(max_iter, tol, None)?;
                if self.main.as_mut()?.solver.update_settings(set).is_err() {
                    self.main = None;
                }
            }
            self.main_tolerance = tol;
            let step = solve_one(
                &mut self.main,
                &mut self.builds,
                &mut self.interior_iterations,
                lin,
                None,
                max_iter,
                tol,
                &self.deadline,
            );
            if i > 0 {
                self.retries += 1;
            }
            // Out of time (Clarabel's clock, which counts the build, runs
            // out up to the build's time before the deadline): no retry, no
            // elastic QP.
            let timed_out = ran_out(&step, self.deadline.passed());
            match step {
                Some(s) if s.status == SolverStatus::Solved => return Some(s),
                _ if timed_out => {
                    self.out_of_time = true;
                    return None;
                }
                _ => {}
            }
            if tol < DEFAULT_QP_TOLERANCE {
                self.floor = (10.0 * tol).min(DEFAULT_QP_TOLERANCE);
            }
        }
        let step = solve_one(
            &mut self.elastic,
            &mut self.builds,
            &mut self.interior_iterations,
            lin,
            Some(elastic_penalty),
            max_iter,
            DEFAULT_QP_TOLERANCE,
            &self.deadline,
        );
        let (step, out_of_time) = elastic_outcome(step, self.deadline.passed());
        self.out_of_time |= out_of_time;
        step
    }
}

/// What the elastic QP's result `step` gives the SQP: the step if Clarabel
/// solved it (or almost), and whether the QPs ended for want of time —
/// Clarabel stopped at its time limit or the deadline has `passed` — which
/// the SQP reports as the limit, not as a failed QP.
fn elastic_outcome(step: Option<QpStep>, passed: bool) -> (Option<QpStep>, bool) {
    match step {
        Some(s) if matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved) => {
            (Some(s), false)
        }
        s => {
            let late = ran_out(&s, passed);
            (None, late)
        }
    }
}

/// Whether a QP that did not give a step ended for want of time: Clarabel
/// stopped at its time limit, or the deadline has `passed`.
fn ran_out(step: &Option<QpStep>, passed: bool) -> bool {
    passed
        || step
            .as_ref()
            .is_some_and(|s| s.status == SolverStatus::MaxTime)
}

/// A built Clarabel solver and where each entry of the QP's assembly
/// (in the order [`solve_one`] produces them, which depends on the
/// patterns only) lives in its compressed-column `P` and `A`.
struct Cached {
    solver: DefaultSolver<f64>,
    p_values: Vec<f64>,
    a_values: Vec<f64>,
    p_positions: Vec<usize>,
    a_positions: Vec<usize>,
}

/// `out[positions[k]] += values[k]` over a zeroed `out` (repeated
/// positions summed in the order given).
fn scatter(positions: &[usize], values: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    for (&p, &v) in positions.iter().zip(values) {
        out[p] += v;
    }
}

/// The `m × n` compressed-column matrix of the triplets `(rows, cols,
/// values)` ([`crate::sparse::compress`]) and the position of each triplet
/// in it; `None` if an index is out of range.
fn compressed(
    m: usize,
    n: usize,
    rows: &[usize],
    cols: &[usize],
    values: &[f64],
) -> Option<(CscMatrix<f64>, Vec<usize>)> {
    let c = crate::sparse::compress(m, n, rows, cols, values)?;
    Some((
        CscMatrix::new(m, n, c.col_ptr, c.row_idx, c.values),
        c.positions,
    ))
}

/// Clarabel's settings for the QPs: presolve and zero dropping off (the
/// updates require it), gap and feasibility tolerances `tol`, the KKT
/// ratio tolerance scaled with it (Clarabel's 1e-6 at the default 1e-8),
/// a time limit if given.
fn settings(
    max_iter: u32,
    tol: f64,
    time_limit: Option<Duration>,
) -> Option<clarabel::solver::DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(max_iter)
        .time_limit(time_limit.map_or(f64::INFINITY, |t| t.as_secs_f64()))
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .tol_gap_abs(tol)
        .tol_gap_rel(tol)
        .tol_feas(tol)
        .tol_ktratio((100.0 * tol).min(1e-6))
        .build()
        .ok()
}

/// A QP in Clarabel's form `min ½xᵀPx + qᵀx` s.t. `Ax + s = b`, `s` in
/// `cones`: `P` and `A` as triplets (in an order that depends on the
/// patterns only), `A`'s rows the equalities, the inequalities, the finite
/// bounds and (elastic) the slacks' signs.
struct Assembled {
    p: (Vec<usize>, Vec<usize>, Vec<f64>),
    q: Vec<f64>,
    a: (Vec<usize>, Vec<usize>, Vec<f64>),
    b: Vec<f64>,
    cones: Vec<SupportedConeT<f64>>,
    /// The numbers of rows of `A` and of variables (with the slacks).
    rows: usize,
    nx: usize,
}

/// The QP of `lin`, or with `elastic` its ℓ1 relaxation: slacks on every
/// row, penalized by that weight.
fn assemble(lin: &Linearization<'_>, elastic: Option<f64>) -> Assembled {
    let n = lin.w.len();
    let (ne, ni) = (lin.c.len(), lin.g.len());
    let extra = if elastic.is_some() { 2 * ne + ni } else { 0 };
    // P: the upper triangle of B on its whole pattern, zeros included, so
    // that the pattern never changes (the slacks carry no curvature).
    let p = lin.b.upper_triplets();
    let mut q = lin.grad.to_vec();
    if let Some(rho) = elastic {
        q.extend(std::iter::repeat_n(rho, extra));
    }
    let (mut ai, mut aj, mut av) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::new();
    let s = lin.structure;
    for ((&r, &c), &v) in s.eq.rows.iter().zip(&s.eq.cols).zip(lin.jc) {
        ai.push(r);
        aj.push(c);
        av.push(v);
    }
    b.extend(lin.c.iter().map(|c| -c));
    if elastic.is_some() {
        for i in 0..ne {
            ai.extend([i, i]);
            aj.extend([n + i, n + ne + i]);
            av.extend([-1.0, 1.0]);
        }
    }
    let row0 = ne;
    for ((&r, &c), &v) in s.ineq.rows.iter().zip(&s.ineq.cols).zip(lin.jg) {
        ai.push(row0 + r);
        aj.push(c);
        av.push(v);
    }
    b.extend(lin.g.iter().map(|g| -g));
    if elastic.is_some() {
        for i in 0..ni {
            ai.push(row0 + i);
            aj.push(n + 2 * ne + i);
            av.push(-1.0);
        }
    }
    let mut row = ne + ni;
    for j in 0..n {
        if lin.hi[j].is_finite() {
            ai.push(row);
            aj.push(j);
            av.push(1.0);
            b.push(lin.hi[j] - lin.w[j]);
            row += 1;
        }
        if lin.lo[j].is_finite() {
            ai.push(row);
            aj.push(j);
            av.push(-1.0);
            b.push(lin.w[j] - lin.lo[j]);
            row += 1;
        }
    }
    for k in 0..extra {
        ai.push(row);
        aj.push(n + k);
        av.push(-1.0);
        b.push(0.0);
        row += 1;
    }
    let mut cones = Vec::new();
    if ne > 0 {
        cones.push(SupportedConeT::ZeroConeT(ne));
    }
    if row > ne {
        cones.push(SupportedConeT::NonnegativeConeT(row - ne));
    }
    Assembled {
        p,
        q,
        a: (ai, aj, av),
        b,
        cones,
        rows: row,
        nx: n + extra,
    }
}

/// Solves the QP of `lin` (or its elastic relaxation) with the solver in
/// `cached`, updated with the new values, or built anew where there is
/// none or its patterns differ.
#[allow(clippy::too_many_arguments)]
fn solve_one(
    cached: &mut Option<Cached>,
    builds: &mut usize,
    interior_iterations: &mut usize,
    lin: &Linearization<'_>,
    elastic: Option<f64>,
    max_iter: u32,
    tol: f64,
    deadline: &Deadline,
) -> Option<QpStep> {
    // Past the deadline not even a build is started (seconds at hundreds
    // of variables).
    if deadline.passed() {
        return None;
    }
    let n = lin.w.len();
    let (ne, ni) = (lin.c.len(), lin.g.len());
    let Assembled {
        p: (pi, pj, pv),
        q,
        a: (ai, aj, av),
        b,
        cones,
        rows: row,
        nx,
    } = assemble(lin, elastic);
    // The patterns are the same at every QP of a workspace: new values are
    // scattered into compressed-column order by the positions found when
    // the solver was built.
    let updated = match cached.as_mut() {
        Some(c) if c.p_positions.len() == pv.len() && c.a_positions.len() == av.len() => {
            scatter(&c.p_positions, &pv, &mut c.p_values);
            scatter(&c.a_positions, &av, &mut c.a_values);
            let solver = &mut c.solver;
            solver.update_P(&c.p_values).is_ok()
                && solver.update_A(&c.a_values).is_ok()
                && solver.update_q(&q).is_ok()
                && solver.update_b(&b).is_ok()
        }
        _ => false,
    };
    if !updated {
        let (p, p_positions) = compressed(nx, nx, &pi, &pj, &pv)?;
        let (a, a_positions) = compressed(row, nx, &ai, &aj, &av)?;
        let settings = settings(max_iter, tol, None)?;
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
        *cached = Some(Cached {
            solver,
            p_values: p.nzval,
            a_values: a.nzval,
            p_positions,
            a_positions,
        });
        *builds += 1;
    }
    let solver = &mut cached.as_mut()?.solver;
    // The time left once the solver is built (a build's symbolic analysis
    // takes seconds at hundreds of variables in single shooting). Clarabel's
    // clock also counts the build, so a QP stops up to the build's time
    // early: adding it back let the arm's SQP at N = 300 run a QP to
    // 66.0 s on a 60 s limit, against 63.5 s without.
    if let Some(left) = deadline.remaining() {
        solver
            .update_settings(settings(max_iter, tol, Some(left))?)
            .ok()?;
    }
    solver.solve();
    *interior_iterations += solver.info.iterations as usize;
    let sol = &solver.solution;
    if sol.x.iter().chain(&sol.z).any(|v| !v.is_finite()) {
        return None;
    }
    Some(QpStep {
        d: sol.x[..n].to_vec(),
        lambda: sol.z[..ne].to_vec(),
        mu: sol.z[ne..ne + ni].iter().map(|v| v.max(0.0)).collect(),
        status: sol.status,
        elastic: elastic.is_some(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sparse::SparsityPattern;

    /// `min ½dᵀBd + gᵀd` s.t. `d1 + d2 = −c`, `d1 ≤ −g0`, `−1 ≤ d ≤ 1`.
    fn dense(v: [f64; 4]) -> Symmetric {
        let mut m = Symmetric::dense(2);
        m.values.copy_from_slice(&v);
        m
    }

    fn qp<'a>(
        b: &'a Symmetric,
        grad: &'a [f64],
        c: &'a [f64],
        g: &'a [f64],
        s: &'a JacobianStructure,
        w: &'a [f64],
        lo: &'a [f64],
        hi: &'a [f64],
    ) -> Linearization<'a> {
        Linearization {
            b,
            grad,
            c,
            g,
            structure: s,
            jc: &[1.0, 1.0],
            jg: &[1.0, 0.0],
            w,
            lo,
            hi,
        }
    }

    /// One equality row and one inequality row over two variables in the
    /// box `[−1, 1]²`, at `w = 0`.
    fn one_row_each() -> (JacobianStructure, [f64; 2], [f64; 2], [f64; 2]) {
        let s = JacobianStructure {
            eq: SparsityPattern::dense(1, 2),
            ineq: SparsityPattern::dense(1, 2),
        };
        (s, [0.0, 0.0], [-1.0, -1.0], [1.0, 1.0])
    }

    #[test]
    fn a_qp_past_the_deadline_ends_without_retry_or_elastic_qp() {
        let (s, w, lo, hi) = one_row_each();
        let b = dense([2.0, 0.0, 0.0, 1.0]);
        let lin = qp(&b, &[1.0, -1.0], &[0.2], &[-0.5], &s, &w, &lo, &hi);
        let mut late = QpWorkspace::until(Deadline::new(Some(Duration::ZERO)));
        assert!(late.solve(&lin, 1e4, 100, 1e-10).is_none());
        assert!(late.out_of_time);
        assert_eq!(late.retries, 0, "no second solve at the default tolerance");
        assert_eq!(late.builds, 0, "no solver built past the deadline");
        assert!(late.elastic.is_none(), "no elastic QP");
        // The same QP with an hour to go, built and then reused.
        let mut timely = QpWorkspace::until(Deadline::new(Some(Duration::from_secs(3600))));
        for _ in 0..2 {
            let step = timely.solve(&lin, 1e4, 100, DEFAULT_QP_TOLERANCE).unwrap();
            assert_eq!(step.status, SolverStatus::Solved);
        }
        assert_eq!(timely.builds, 1);
        assert!(!timely.out_of_time);
    }

    /// An elastic QP that Clarabel stops at its time limit, or that fails
    /// once the deadline has passed, ends the QPs for want of time; one
    /// that fails with time left is a failure; a solved one is the step.
    #[test]
    fn an_elastic_qp_that_runs_out_of_time_is_the_limit_not_a_failure() {
        let step = |status| {
            Some(QpStep {
                d: vec![0.0],
                lambda: Vec::new(),
                mu: Vec::new(),
                status,
                elastic: true,
            })
        };
        let (s, late) = elastic_outcome(step(SolverStatus::MaxTime), false);
        assert!(s.is_none() && late);
        let (s, late) = elastic_outcome(step(SolverStatus::NumericalError), true);
        assert!(s.is_none() && late);
        let (s, late) = elastic_outcome(None, true);
        assert!(s.is_none() && late);
        let (s, late) = elastic_outcome(step(SolverStatus::NumericalError), false);
        assert!(s.is_none() && !late);
        let (s, late) = elastic_outcome(step(SolverStatus::AlmostSolved), true);
        assert!(s.is_some() && !late);
    }

    #[test]
    fn the_second_qp_updates_the_first_solver_and_matches_a_fresh_solve() {
        let (s, w, lo, hi) = one_row_each();
        let mut ws = QpWorkspace::default();
        let (b1, b2) = (dense([2.0, 0.0, 0.0, 1.0]), dense([1.0, 0.5, 0.5, 3.0]));
        let first = ws
            .solve(
                &qp(&b1, &[1.0, -1.0], &[0.2], &[-0.5], &s, &w, &lo, &hi),
                1e4,
                100,
                DEFAULT_QP_TOLERANCE,
            )
            .unwrap();
        assert_eq!(first.status, SolverStatus::Solved);
        // New values, same patterns (a zero off-diagonal of B included).
        let lin2 = qp(&b2, &[-0.3, 0.4], &[-0.1], &[0.2], &s, &w, &lo, &hi);
        let updated = ws.solve(&lin2, 1e4, 100, DEFAULT_QP_TOLERANCE).unwrap();
        assert_eq!(ws.builds, 1, "the second QP reuses the first solver");
        let fresh = QpWorkspace::default()
            .solve(&lin2, 1e4, 100, DEFAULT_QP_TOLERANCE)
            .unwrap();
        for (a, b) in updated.d.iter().zip(&fresh.d) {
            assert!((a - b).abs() < 1e-8, "{:?} vs {:?}", updated.d, fresh.d);
        }
        // J_c d = −c holds at the updated data.
        assert!(
            (updated.d[0] + updated.d[1] - 0.1).abs() < 1e-7,
            "{:?}",
            updated.d
        );
    }

    #[test]
    fn compressed_columns_match_clarabels_own_assembly_repeats_included() {
        let rows = [2, 0, 1, 0, 2, 0];
        let cols = [0, 1, 0, 1, 2, 0];
        let vals = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let (ours, positions) = compressed(3, 3, &rows, &cols, &vals).unwrap();
        let theirs =
            CscMatrix::new_from_triplets(3, 3, rows.to_vec(), cols.to_vec(), vals.to_vec());
        assert_eq!(ours.colptr, theirs.colptr);
        assert_eq!(ours.rowval, theirs.rowval);
        assert_eq!(ours.nzval, theirs.nzval);
        // New values scattered by the positions: the same as a fresh assembly.
        let new = [0.5, -1.0, 2.5, 7.0, 0.0, 1.5];
        let mut out = vec![f64::NAN; ours.nzval.len()];
        scatter(&positions, &new, &mut out);
        let fresh = CscMatrix::new_from_triplets(3, 3, rows.to_vec(), cols.to_vec(), new.to_vec());
        assert_eq!(out, fresh.nzval);
        assert!(
            compressed(2, 3, &rows, &cols, &vals).is_none(),
            "row 2 of 2"
        );
    }

    /// `B₀ + ρAᵀA` with the equality row and the (active) inequality row in
    /// `A`: the same step, and once the augmentation is removed the same
    /// multipliers as the QP with `B₀`. Left in, they differ by `ρc`, `ρg`.
    #[test]
    fn removing_the_augmentation_gives_the_multipliers_of_the_plain_qp() {
        let (s, w, lo, hi) = one_row_each();
        let (grad, c, g) = ([-0.3, 0.4], [-0.1], [0.2]);
        let tol = 1e-11;
        let b0 = dense([1.0, 0.5, 0.5, 3.0]);
        let plain = QpWorkspace::default()
            .solve(&qp(&b0, &grad, &c, &g, &s, &w, &lo, &hi), 1e4, 100, tol)
            .unwrap();
        assert!(plain.mu[0] > 0.1, "d₁ ≤ −g is active: {:?}", plain.mu);
        // AᵀA of the rows (1, 1) and (1, 0).
        let rho = 50.0;
        let b = dense([1.0 + 2.0 * rho, 0.5 + rho, 0.5 + rho, 3.0 + rho]);
        let lin = qp(&b, &grad, &c, &g, &s, &w, &lo, &hi);
        let mut augmented = QpWorkspace::default().solve(&lin, 1e4, 100, tol).unwrap();
        for (a, b) in augmented.d.iter().zip(&plain.d) {
            assert!((a - b).abs() < 1e-8, "{:?} vs {:?}", augmented.d, plain.d);
        }
        let off = (augmented.lambda[0] - plain.lambda[0]).abs();
        assert!((off - rho * c[0].abs()).abs() < 1e-6, "off by ρ|c|: {off}");
        augmented.remove_augmentation(&lin, rho, &[true]);
        assert!((augmented.lambda[0] - plain.lambda[0]).abs() < 1e-7);
        assert!((augmented.mu[0] - plain.mu[0]).abs() < 1e-7);
    }

    #[test]
    fn a_tighter_tolerance_updates_the_solver_settings_without_a_rebuild() {
        let (s, w, lo, hi) = one_row_each();
        let b = dense([1.0, 0.5, 0.5, 3.0]);
        let lin = qp(&b, &[-0.3, 0.4], &[-0.1], &[0.2], &s, &w, &lo, &hi);
        let mut ws = QpWorkspace::default();
        let loose = ws.solve(&lin, 1e4, 100, DEFAULT_QP_TOLERANCE).unwrap();
        let tight = ws.solve(&lin, 1e4, 100, 1e-12).unwrap();
        assert_eq!(tight.status, SolverStatus::Solved);
        assert_eq!((ws.builds, ws.retries), (1, 0));
        assert_eq!(ws.main_tolerance, TIGHTEST_QP_TOLERANCE, "clamped");
        // Same QP, both accurate; the tight one satisfies J_c d = −c to 1e-10.
        assert!(
            (tight.d[0] + tight.d[1] - 0.1).abs() < 1e-10,
            "{:?}",
            tight.d
        );
        for (a, b) in loose.d.iter().zip(&tight.d) {
            assert!((a - b).abs() < 1e-7);
        }
    }
}
