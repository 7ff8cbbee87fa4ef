//! Least-squares multipliers: at a point, the multipliers of the
//! equalities and of a working set of inequalities that best make the
//! Lagrangian stationary over the variables not held at a bound,
//! `min ‖∇f + A_Fᵀ y‖`, then `μ` clipped at 0 and the bound multipliers
//! read off the gradient. The ALD's polish judges its trial points so,
//! and the penalty method, which has no multipliers of its own, estimates
//! its final ones so. The same working-set system gives the least-norm
//! steps back onto the constraints ([`restore`]) that the SQP takes after
//! placing variables on their bounds.

use crate::bounds::{bound_multipliers, free_variables, on_bound};
use crate::dense::{cholesky_in_place, cholesky_solve, dot};
use crate::kkt::{self, KktResiduals};
use crate::nlp::{JacobianStructure, Nlp};
use crate::result::Multipliers;
use crate::symmetric::Symmetric;

/// The constraint Jacobians' pattern and buffers for their values, as the
/// working-set system reads them.
pub struct Jacobians {
    pub js: JacobianStructure,
    pub jc: Vec<f64>,
    pub jg: Vec<f64>,
}

impl Jacobians {
    /// `nlp`'s pattern, with zeroed values.
    pub fn of(nlp: &dyn Nlp) -> Self {
        let js = nlp.jacobian_structure();
        let (jc, jg) = (vec![0.0; js.eq.nnz()], vec![0.0; js.ineq.nnz()]);
        Self { js, jc, jg }
    }

    /// Whether `A Aᵀ` of these rows is best assembled sparse.
    fn sparse(&self, n_vars: usize) -> bool {
        crate::symmetric::is_sparse(self.js.eq.nnz() + self.js.ineq.nnz(), n_vars)
    }
}

/// The least-squares system of [`trial`] for one working set and set of
/// free variables, kept between calls while they stay the same:
/// `A Aᵀ + εI = S + U Uᵀ`, where `U` holds the working set's dense columns
/// (none in a dense storage) and `S` the products of the others.
pub struct Lsq {
    active: Vec<bool>,
    free: Vec<usize>,
    /// `S`, with the shift `εI`.
    aat: Symmetric,
    /// Where each product of the assembly lands in `aat.values` (sparse).
    positions: Vec<usize>,
    /// The shift `ε`.
    eps: f64,
    dense: DenseColumns,
}

/// The columns of a sparse working set with more than
/// [`DENSE_COLUMN_ENTRIES`] entries (at most [`MAX_DENSE_COLUMNS`], the
/// fullest), split off `A Aᵀ` and solved by the Sherman–Morrison–Woodbury
/// formula `(S + UUᵀ)⁻¹ = S⁻¹ − S⁻¹U (I + UᵀS⁻¹U)⁻¹ UᵀS⁻¹`, with
/// iterative refinement against `A Aᵀ + εI` itself (a row whose only free
/// entries are in `U` leaves `S` no more than its shift `ε`).
///
/// Why: the one step length of a uniform grid enters every defect row, so
/// its column makes `A Aᵀ` dense. On pkm-line-uniform at N = 300 in
/// multiple shooting, assembling and factoring that dense matrix, with
/// the binary searches of its pattern's positions, took 27 % of the ALD's
/// solve (its polish judges every trial point so; perf).
struct DenseColumns {
    /// The columns' variables.
    cols: Vec<usize>,
    /// `U`: column `cols[i]`'s entries over the working set's rows, `na`
    /// per column.
    u: Vec<f64>,
    /// `W = S⁻¹U`, `na` per column.
    w: Vec<f64>,
    /// `I + UᵀW`, factored (`k × k`).
    cap: Vec<f64>,
    /// Buffers of a solve: its right-hand side, residual and `k` products.
    rhs: Vec<f64>,
    r: Vec<f64>,
    t: Vec<f64>,
}

/// See [`DenseColumns`]: a column with more entries than this is split
/// off. The rows of one step of multiple shooting share at most a few
/// dozen variables; the uniform grid's step length is in all of them.
const DENSE_COLUMN_ENTRIES: usize = 64;

/// See [`DenseColumns`].
const MAX_DENSE_COLUMNS: usize = 8;

/// The refinement steps of a solve with split dense columns.
const REFINEMENT_STEPS: usize = 3;

impl Lsq {
    /// `b ← (A Aᵀ + εI)⁻¹ b`, `A` the working set's rows by column
    /// (`by_col`); `false` if a solve fails.
    fn solve(&mut self, by_col: &[Vec<(usize, f64)>], b: &mut [f64]) -> bool {
        if self.dense.cols.is_empty() {
            return self.aat.solve(b);
        }
        let mut rhs = std::mem::take(&mut self.dense.rhs);
        let mut r = std::mem::take(&mut self.dense.r);
        rhs.clear();
        rhs.extend_from_slice(b);
        r.resize(b.len(), 0.0);
        let ok = self.refined(by_col, &rhs, &mut r, b);
        (self.dense.rhs, self.dense.r) = (rhs, r);
        ok
    }

    /// `b ← (A Aᵀ + εI)⁻¹ rhs` (`b` holding `rhs`): Woodbury's solve,
    /// refined against the whole matrix with the residual buffer `r`.
    fn refined(
        &mut self,
        by_col: &[Vec<(usize, f64)>],
        rhs: &[f64],
        r: &mut [f64],
        b: &mut [f64],
    ) -> bool {
        if !self.woodbury(b) {
            return false;
        }
        let scale = rhs.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for _ in 0..REFINEMENT_STEPS {
            // r = rhs − (A Aᵀ + εI) b.
            for ((ri, &hi), &bi) in r.iter_mut().zip(rhs).zip(b.iter()) {
                *ri = hi - self.eps * bi;
            }
            for col in by_col {
                let s: f64 = col.iter().map(|&(p, v)| v * b[p]).sum();
                for &(p, v) in col {
                    r[p] -= v * s;
                }
            }
            let res = r.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if !(res > 1e-15 * scale) {
                break;
            }
            if !self.woodbury(r) {
                return false;
            }
            for (bi, ri) in b.iter_mut().zip(r.iter()) {
                *bi += ri;
            }
        }
        b.iter().all(|v| v.is_finite())
    }

    /// `b ← (S + UUᵀ)⁻¹ b` by the Woodbury formula.
    fn woodbury(&mut self, b: &mut [f64]) -> bool {
        if !self.aat.solve(b) {
            return false;
        }
        let DenseColumns {
            cols, u, w, cap, t, ..
        } = &mut self.dense;
        let (k, na) = (cols.len(), b.len());
        t.clear();
        t.extend((0..k).map(|i| dot(&u[i * na..(i + 1) * na], b)));
        cholesky_solve(cap, k, t);
        for (i, &ti) in t.iter().enumerate() {
            for (bp, &wp) in b.iter_mut().zip(&w[i * na..(i + 1) * na]) {
                *bp -= ti * wp;
            }
        }
        true
    }
}

/// The KKT residuals at a trial point with least-squares multipliers of
/// the working set: `min ‖∇f + A_Fᵀ y‖` over the free variables, then
/// `μ` clipped at 0 and bound multipliers read off the gradient. `None` if
/// the point cannot be evaluated or the working set is degenerate.
#[allow(clippy::too_many_arguments)]
pub fn trial(
    nlp: &dyn Nlp,
    w: &[f64],
    active: &[bool],
    free: &[usize],
    jac: &mut Jacobians,
    r: &mut [f64],
    sparse: bool,
    cache: &mut Option<Lsq>,
) -> Option<(KktResiduals, Multipliers)> {
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let (ne, ni) = (d.n_eq, d.n_ineq);
    let mut m = Multipliers::zeros(d.n_vars, ne, ni);
    nlp.gradient(w, r).ok()?;
    let rows = Rows::factored(nlp, w, active, free, jac, sparse, cache)?;
    // (A Aᵀ + εI) y = −A ∇f.
    let mut rhs = vec![0.0; ne + rows.ineq.len()];
    for (j, col) in rows.by_col.iter().enumerate() {
        for &(p, vp) in col {
            rhs[p] -= vp * r[j];
        }
    }
    if !cache.as_mut()?.solve(&rows.by_col, &mut rhs) {
        return None;
    }
    m.lambda.copy_from_slice(&rhs[..ne]);
    let mut clipped = false;
    for (k, &i) in rows.ineq.iter().enumerate() {
        clipped |= rhs[ne + k] < 0.0;
        m.mu[i] = rhs[ne + k].max(0.0);
    }
    nlp.lagrangian_gradient(w, 1.0, &m.lambda, &m.mu, r).ok()?;
    bound_multipliers(w, r, lo, hi, &mut m);
    let k = kkt::evaluate(nlp, w, &m).ok()?;
    // Clipping a negative multiplier leaves the Lagrangian unstationary
    // where the working set's gradients are dependent and a nonnegative
    // choice exists: the sign-constrained problem finds it.
    if clipped {
        if let Some((kn, mn)) = nonnegative(nlp, w, &rows.ineq, jac, r) {
            if kn.overall_error() < k.overall_error() {
                return Some((kn, mn));
            }
        }
    }
    Some((k, m))
}

/// The most unknowns the sign-constrained estimate of [`trial`] takes on
/// (a dense problem of `n_vars` rows).
pub const NONNEGATIVE_MAX_UNKNOWNS: usize = 100;

/// The multipliers at `w` by least squares with their signs imposed
/// ([`crate::nnls`]): `min ‖∇f + J_cᵀλ + J_Wᵀμ − z_lo + z_hi‖` over the
/// equalities' `λ`, the working set `W`'s `μ ≥ 0` and the bound
/// multipliers `z ≥ 0` of the variables on a bound. `jac` holds the
/// Jacobians' values at `w` ([`Rows::factored`] evaluated them). `None`
/// where the problem is larger than [`NONNEGATIVE_MAX_UNKNOWNS`] or cannot
/// be solved. `r` is overwritten.
fn nonnegative(
    nlp: &dyn Nlp,
    w: &[f64],
    working: &[usize],
    jac: &Jacobians,
    r: &mut [f64],
) -> Option<(KktResiduals, Multipliers)> {
    let d = nlp.dims();
    let (n, ne) = (d.n_vars, d.n_eq);
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let on_lo: Vec<usize> = (0..n).filter(|&j| on_bound(w[j], lo[j])).collect();
    let on_hi: Vec<usize> = (0..n)
        .filter(|&j| !on_bound(w[j], lo[j]) && on_bound(w[j], hi[j]))
        .collect();
    let cols = ne + working.len() + on_lo.len() + on_hi.len();
    if cols > NONNEGATIVE_MAX_UNKNOWNS {
        return None;
    }
    nlp.gradient(w, r).ok()?;
    let mut col_of_row = vec![usize::MAX; d.n_ineq];
    for (k, &i) in working.iter().enumerate() {
        col_of_row[i] = ne + k;
    }
    let mut e = vec![0.0; n * cols];
    let js = &jac.js;
    for ((&i, &j), &v) in js.eq.rows.iter().zip(&js.eq.cols).zip(&jac.jc) {
        e[i * n + j] += v;
    }
    for ((&i, &j), &v) in js.ineq.rows.iter().zip(&js.ineq.cols).zip(&jac.jg) {
        if col_of_row[i] != usize::MAX {
            e[col_of_row[i] * n + j] += v;
        }
    }
    let bounds0 = ne + working.len();
    for (k, &j) in on_lo.iter().enumerate() {
        e[(bounds0 + k) * n + j] = -1.0;
    }
    for (k, &j) in on_hi.iter().enumerate() {
        e[(bounds0 + on_lo.len() + k) * n + j] = 1.0;
    }
    let f: Vec<f64> = r.iter().map(|v| -v).collect();
    let constrained: Vec<bool> = (0..cols).map(|c| c >= ne).collect();
    let u = crate::nnls::solve(&e, n, &constrained, &f)?;
    let mut m = Multipliers::zeros(n, ne, d.n_ineq);
    m.lambda.copy_from_slice(&u[..ne]);
    for (k, &i) in working.iter().enumerate() {
        m.mu[i] = u[ne + k];
    }
    nlp.lagrangian_gradient(w, 1.0, &m.lambda, &m.mu, r).ok()?;
    bound_multipliers(w, r, lo, hi, &mut m);
    let k = kkt::evaluate(nlp, w, &m).ok()?;
    Some((k, m))
}

/// Gauss–Newton steps of least norm onto the working set over the free
/// variables, `Δ_F = −A_Fᵀ (A_F A_Fᵀ)⁻¹ (c, g_active)`, each projected
/// into the bounds, until the primal infeasibility is within `tol_primal`
/// or `steps` were taken: the point a small move off the constraints
/// (variables placed on their bounds) restores, the others unmoved. The
/// working set: the equalities and the inequalities within `tol_primal`
/// of their limit, or past it, at the given `w`. `w` is left at the last
/// step, and the primal infeasibility there returned; `None` if a point
/// cannot be evaluated or the working set is degenerate.
pub fn restore(
    nlp: &dyn Nlp,
    w: &mut [f64],
    free: &[usize],
    tol_primal: f64,
    steps: usize,
) -> Option<f64> {
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let mut jac = Jacobians::of(nlp);
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    let sparse = jac.sparse(d.n_vars);
    let mut cache = None;
    let mut active = Vec::new();
    for step in 0..=steps {
        nlp.constraints(w, &mut c, &mut g).ok()?;
        if step == 0 {
            active = g.iter().map(|&v| v > -tol_primal).collect();
        }
        let inf = kkt::primal_infeasibility(nlp, w, &c, &g);
        if inf <= tol_primal || step == steps {
            return Some(inf);
        }
        let rows = Rows::factored(nlp, w, &active, free, &mut jac, sparse, &mut cache)?;
        let mut y: Vec<f64> = c
            .iter()
            .copied()
            .chain(rows.ineq.iter().map(|&i| g[i]))
            .collect();
        if !cache.as_mut()?.solve(&rows.by_col, &mut y) {
            return None;
        }
        for (j, col) in rows.by_col.iter().enumerate() {
            let dj: f64 = col.iter().map(|&(p, vp)| vp * y[p]).sum();
            w[j] = (w[j] - dj).clamp(lo[j], hi[j]);
        }
    }
    None
}

/// The working set's rows over the free variables, gathered by column
/// (`(row, value)` pairs; the equalities first, then `ineq` in order),
/// with `A Aᵀ + εI` assembled and factored in `cache`.
struct Rows {
    ineq: Vec<usize>,
    by_col: Vec<Vec<(usize, f64)>>,
}

impl Rows {
    fn factored(
        nlp: &dyn Nlp,
        w: &[f64],
        active: &[bool],
        free: &[usize],
        jac: &mut Jacobians,
        sparse: bool,
        cache: &mut Option<Lsq>,
    ) -> Option<Rows> {
        let d = nlp.dims();
        let (ne, ni) = (d.n_eq, d.n_ineq);
        let Jacobians { js, jc, jg } = jac;
        nlp.jacobian_values(w, jc, jg).ok()?;
        let mut is_free = vec![false; d.n_vars];
        for &j in free {
            is_free[j] = true;
        }
        let ineq: Vec<usize> = (0..ni).filter(|&i| active[i]).collect();
        let na = ne + ineq.len();
        let mut row_of = vec![usize::MAX; ni];
        for (k, &i) in ineq.iter().enumerate() {
            row_of[i] = ne + k;
        }
        let mut by_col: Vec<Vec<(usize, f64)>> = vec![Vec::new(); d.n_vars];
        for ((&i, &j), &v) in js.eq.rows.iter().zip(&js.eq.cols).zip(jc.iter()) {
            if is_free[j] {
                by_col[j].push((i, v));
            }
        }
        for ((&i, &j), &v) in js.ineq.rows.iter().zip(&js.ineq.cols).zip(jg.iter()) {
            if row_of[i] != usize::MAX && is_free[j] {
                by_col[j].push((row_of[i], v));
            }
        }
        // A Aᵀ sparse (rows that share a column): its pattern, symbolic
        // analysis and product positions are kept while the working set
        // and the free variables stay the same.
        let fresh = !cache
            .as_ref()
            .is_some_and(|c| c.active == active && c.free == free);
        if fresh {
            *cache = Some(Lsq::assembled(&by_col, na, sparse, true, active, free)?);
        }
        let lsq = cache.as_mut()?;
        if lsq.factor(&by_col) {
            return Some(Rows { ineq, by_col });
        }
        // `S` alone is singular to working precision where a row's only
        // free entries are in the dense columns: the whole matrix then.
        if lsq.dense.cols.is_empty() {
            return None;
        }
        *lsq = Lsq::assembled(&by_col, na, sparse, false, active, free)?;
        lsq.factor(&by_col).then_some(Rows { ineq, by_col })
    }
}

impl Lsq {
    /// The pattern of `A Aᵀ` (or of `S`, the dense columns split off when
    /// `split`), its storage and the products' positions, for the rows
    /// `by_col` of `na` rows: those of the working set `active` over the
    /// `free` variables.
    fn assembled(
        by_col: &[Vec<(usize, f64)>],
        na: usize,
        sparse: bool,
        split: bool,
        active: &[bool],
        free: &[usize],
    ) -> Option<Lsq> {
        let mut dense: Vec<usize> = if sparse && split {
            (0..by_col.len())
                .filter(|&j| by_col[j].len() > DENSE_COLUMN_ENTRIES)
                .collect()
        } else {
            Vec::new()
        };
        dense.sort_by_key(|&j| std::cmp::Reverse(by_col[j].len()));
        dense.truncate(MAX_DENSE_COLUMNS);
        dense.sort_unstable();
        let is_dense = |j: usize| dense.binary_search(&j).is_ok();
        let sparse_cols = || {
            by_col
                .iter()
                .enumerate()
                .filter(|&(j, _)| !is_dense(j))
                .map(|(_, col)| col)
        };
        let aat = if sparse {
            let pairs = sparse_cols().flat_map(|col| {
                col.iter()
                    .flat_map(move |&(p, _)| col.iter().map(move |&(q, _)| (p, q)))
            });
            Symmetric::sparse(na, pairs.filter(|(p, q)| p > q)).ok()?
        } else {
            Symmetric::dense(na)
        };
        let mut positions = Vec::new();
        if sparse {
            for col in sparse_cols() {
                for &(p, _) in col {
                    for &(q, _) in col {
                        if p >= q {
                            positions.push(aat.position(p, q)?);
                        }
                    }
                }
            }
        }
        let k = dense.len();
        Some(Lsq {
            active: active.to_vec(),
            free: free.to_vec(),
            aat,
            positions,
            eps: 0.0,
            dense: DenseColumns {
                cols: dense,
                u: vec![0.0; k * na],
                w: vec![0.0; k * na],
                cap: vec![0.0; k * k],
                rhs: Vec::new(),
                r: Vec::new(),
                t: Vec::with_capacity(k),
            },
        })
    }

    /// Assembles `S + εI` and `U` from the rows' values, `ε` 1e-12 of the
    /// largest diagonal entry of `A Aᵀ`, and factors `S + εI` and the
    /// capacitance `I + UᵀS⁻¹U`; `false` if either is not positive
    /// definite.
    fn factor(&mut self, by_col: &[Vec<(usize, f64)>]) -> bool {
        let na = self.aat.n();
        let aat = &mut self.aat;
        let DenseColumns {
            cols, u, w, cap, ..
        } = &mut self.dense;
        aat.fill_zero();
        u.fill(0.0);
        let mut k = 0;
        for (j, col) in by_col.iter().enumerate() {
            if let Ok(i) = cols.binary_search(&j) {
                for &(p, v) in col {
                    u[i * na + p] += v;
                }
                continue;
            }
            for &(p, vp) in col {
                for &(q, vq) in col {
                    if p >= q {
                        if aat.is_sparse() {
                            aat.values[self.positions[k]] += vp * vq;
                            k += 1;
                        } else if aat.add(p, q, vp * vq).is_err() {
                            return false;
                        }
                    }
                }
            }
        }
        let nd = cols.len();
        let scale = (0..na)
            .map(|p| aat.diagonal(p) + (0..nd).map(|i| u[i * na + p].powi(2)).sum::<f64>())
            .fold(1e-300, f64::max);
        self.eps = 1e-12 * scale;
        aat.shift(self.eps);
        if !aat.factor() {
            return false;
        }
        w.copy_from_slice(u);
        for i in 0..nd {
            if !aat.solve(&mut w[i * na..(i + 1) * na]) {
                return false;
            }
        }
        for a in 0..nd {
            for b in 0..=a {
                let v = dot(&u[a * na..(a + 1) * na], &w[b * na..(b + 1) * na]);
                cap[a * nd + b] = v + f64::from(u8::from(a == b));
                cap[b * nd + a] = cap[a * nd + b];
            }
        }
        cholesky_in_place(cap, nd)
    }
}

/// The least-squares multipliers at `w` on the working set of the
/// equalities and the inequalities within `tol_primal` of their limit, the
/// variables on a bound that `r` (a gradient of the Lagrangian at some
/// multipliers, or the objective's) pushes against held ([`trial`]);
/// `None` where `w` cannot be evaluated or the working set is degenerate.
/// `r` is overwritten.
pub fn at(
    nlp: &dyn Nlp,
    w: &[f64],
    r: &mut [f64],
    tol_primal: f64,
) -> Option<(KktResiduals, Multipliers)> {
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g).ok()?;
    let active: Vec<bool> = g.iter().map(|&v| v > -tol_primal).collect();
    let free = free_variables(w, r, lo, hi);
    let mut jac = Jacobians::of(nlp);
    let sparse = jac.sparse(d.n_vars);
    trial(nlp, w, &active, &free, &mut jac, r, sparse, &mut None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::classic;

    /// A working set of 100 rows over 160 columns: 150 sparse ones of one
    /// to three entries (banded, as a multiple-shooting step's rows, each
    /// of rows 0–98 dominated by its own columns) and a full one, the only
    /// free entry of row 99 (as the uniform grid's step length is of the
    /// `T_max` row). Split off by the Woodbury formula,
    /// the dense column gives the solve of `A Aᵀ + εI` the whole matrix
    /// gives, to 1e-10 relative, though `S` alone is singular but for
    /// `ε` in row 99.
    #[test]
    fn a_split_dense_column_solves_as_the_whole_matrix() {
        let na = 100;
        let mut by_col: Vec<Vec<(usize, f64)>> = (0..150)
            .map(|j| {
                let r = j % 99;
                let mut col = vec![(r, 2.0 + (j as f64 * 0.37).sin())];
                if r + 1 < 99 {
                    col.push((r + 1, 0.5 * (j as f64 * 0.11).cos()));
                }
                if j % 3 == 0 && r + 2 < 99 {
                    col.push((r + 2, 0.25));
                }
                col
            })
            .collect();
        by_col.push((0..na).map(|p| (p, 1.0 + 0.01 * p as f64)).collect());
        by_col.extend((0..9).map(|_| Vec::new()));
        let (active, free) = (vec![true; na], (0..by_col.len()).collect::<Vec<_>>());
        let mut split = Lsq::assembled(&by_col, na, true, true, &active, &free).unwrap();
        let mut whole = Lsq::assembled(&by_col, na, true, false, &active, &free).unwrap();
        assert_eq!(split.dense.cols, vec![150]);
        assert!(whole.dense.cols.is_empty());
        assert!(split.factor(&by_col) && whole.factor(&by_col));
        assert_eq!(split.eps.to_bits(), whole.eps.to_bits());
        let b: Vec<f64> = (0..na).map(|p| (p as f64 * 0.7).cos()).collect();
        let (mut x, mut y) = (b.clone(), b.clone());
        assert!(split.solve(&by_col, &mut x) && whole.solve(&by_col, &mut y));
        let size = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let diff = x
            .iter()
            .zip(&y)
            .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        assert!(diff <= 1e-10 * size, "{diff} of {size}");
        // Woodbury's formula alone, without the refinement, misses that
        // accuracy (S's row 99 is its shift alone).
        let mut z = b.clone();
        assert!(split.woodbury(&mut z));
        let raw = z
            .iter()
            .zip(&y)
            .fold(0.0f64, |a, (p, q)| a.max((p - q).abs()));
        assert!(raw > 1e-10 * size, "{raw} of {size}");
    }

    /// HS032 (`x₁ + x₂ + x₃ = 1`, `x ≥ 0`): with `x₁` placed on its bound
    /// 1e-6 short of the optimum and `x₂` held there, the one free
    /// variable restores the equality in one step of least norm.
    #[test]
    fn a_linear_row_is_restored_in_one_step_by_the_free_variables() {
        let p = classic::named("hs032").unwrap();
        let mut w = vec![0.0, 0.0, 1.0 - 1e-6];
        let inf = restore(p.nlp.as_ref(), &mut w, &[2], 1e-12, 1).unwrap();
        assert!(inf <= 1e-15, "{inf}");
        assert_eq!(&w[..2], &[0.0, 0.0]);
        assert!((w[2] - 1.0).abs() <= 1e-15, "{w:?}");
        // No step allowed: the infeasibility is only measured.
        let mut w = vec![0.0, 0.0, 1.0 - 1e-6];
        let inf = restore(p.nlp.as_ref(), &mut w, &[2], 1e-12, 0).unwrap();
        assert!((inf - 1e-6).abs() < 1e-12, "{inf}");
        assert_eq!(w[2], 1.0 - 1e-6);
    }

    /// HS071 (`Σx² = 40`, `Πx ≥ 25`, both active at the optimum): moved
    /// off its optimum, Gauss–Newton brings it back onto both rows within
    /// a few steps and near the start (a least-norm move, not anywhere on
    /// the constraints).
    #[test]
    fn nonlinear_active_rows_are_restored_near_the_start() {
        let nlp = crate::testproblems::Hs071::new();
        let star = [1.0, 4.742_999_64, 3.821_149_98, 1.379_408_29];
        let start: Vec<f64> = star.iter().map(|x| x + 1e-4).collect();
        let mut w = start.clone();
        let inf = restore(&nlp, &mut w, &[0, 1, 2, 3], 1e-12, 5).unwrap();
        assert!(inf <= 1e-12, "{inf}");
        let moved = w
            .iter()
            .zip(&start)
            .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(moved < 1e-3, "moved {moved}: {w:?}");
    }

    /// `min 2x₁ + 2x₂` s.t. `−x₁ ≤ 0`, `−x₁ − x₂ ≤ 0`, `−x₁ − 2x₂ ≤ 0`,
    /// `x₁ − x₂ ≤ 0`: at its minimizer, the origin, all four rows are
    /// active in two variables, and the multipliers form the segment
    /// `(s, 2 − 2s, s, 0)`. The least-norm solution of the stationarity
    /// equations, `(0.4, 0.6, 0.8, −0.2)`, has a negative entry; clipped,
    /// it left stationarity 0.2 at this KKT point (as at HS116's optimum,
    /// where 13 rows and bounds are active in 13 dependent directions and
    /// the ALD's polish judged every step by the clipped multipliers).
    #[test]
    fn multipliers_at_a_degenerate_vertex_are_found_with_their_signs() {
        use crate::testproblems::auto::{AutoNlp, Functions};
        use num_dual::DualNum;
        struct Vertex;
        impl Functions for Vertex {
            fn eval<T: DualNum<Primitive = f64> + Copy>(
                &self,
                x: &[T],
                _c: &mut [T],
                g: &mut [T],
            ) -> T {
                g[0] = -x[0];
                g[1] = -x[0] - x[1];
                g[2] = -x[0] - x[1] * 2.0;
                g[3] = x[0] - x[1];
                x[0] * 2.0 + x[1] * 2.0
            }
        }
        let dims = crate::nlp::NlpDims {
            n_vars: 2,
            n_eq: 0,
            n_ineq: 4,
        };
        let nlp = AutoNlp::unbounded(Vertex, dims);
        let mut r = vec![0.0; 2];
        nlp.gradient(&[0.0, 0.0], &mut r).unwrap();
        let (k, m) = at(&nlp, &[0.0, 0.0], &mut r, 1e-9).unwrap();
        assert!(k.stationarity < 1e-12, "{k:?} {m:?}");
        assert!(m.mu.iter().all(|&v| v >= 0.0), "{m:?}");
        // On the segment of valid multipliers.
        let s = m.mu[0];
        let expected = [s, 2.0 - 2.0 * s, s, 0.0];
        for (v, e) in m.mu.iter().zip(expected) {
            assert!((v - e).abs() < 1e-10, "{m:?}");
        }
    }
}
