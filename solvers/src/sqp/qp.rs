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
//! are `λ` and `μ` in the signs of FORMULATION §2.5 (bound multipliers are
//! read off the Lagrangian gradient at the new point). The
//! elastic QP relaxes the linearized constraints by ℓ1 slacks,
//! `J_c d − p + n = −c`, `J_g d − t ≤ −g`, `p, n, t ≥ 0`, at the cost
//! `ρ_e Σ(p + n + t)`; it is always feasible.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use crate::nlp::JacobianStructure;

/// The data of one linearization.
pub struct Linearization<'a> {
    /// Dense symmetric `B` (row-major `n × n`), positive definite.
    pub b: &'a [f64],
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

/// Solves the QP; falls back to the elastic QP when Clarabel does not
/// return `Solved` (e.g. `PrimalInfeasible`, `AlmostSolved`,
/// `InsufficientProgress`, `NumericalError`). `None` if even that fails.
pub fn solve(lin: &Linearization<'_>, elastic_penalty: f64, max_iter: u32) -> Option<QpStep> {
    match solve_one(lin, None, max_iter) {
        Some(s) if s.status == SolverStatus::Solved => Some(s),
        _ => solve_one(lin, Some(elastic_penalty), max_iter)
            .filter(|s| matches!(s.status, SolverStatus::Solved | SolverStatus::AlmostSolved)),
    }
}

fn solve_one(lin: &Linearization<'_>, elastic: Option<f64>, max_iter: u32) -> Option<QpStep> {
    let n = lin.w.len();
    let (ne, ni) = (lin.c.len(), lin.g.len());
    let extra = if elastic.is_some() { 2 * ne + ni } else { 0 };
    let nx = n + extra;
    // P: the upper triangle of B (the slacks carry no curvature).
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..n {
        for c in r..n {
            let v = lin.b[r * n + c];
            if v != 0.0 || r == c {
                pi.push(r);
                pj.push(c);
                pv.push(v);
            }
        }
    }
    let p = CscMatrix::new_from_triplets(nx, nx, pi, pj, pv);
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
    let a = CscMatrix::new_from_triplets(row, nx, ai, aj, av);
    let mut cones = Vec::new();
    if ne > 0 {
        cones.push(SupportedConeT::ZeroConeT(ne));
    }
    if row > ne {
        cones.push(SupportedConeT::NonnegativeConeT(row - ne));
    }
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(max_iter)
        .build()
        .ok()?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).ok()?;
    solver.solve();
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
