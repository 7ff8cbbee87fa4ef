//! The polish's KKT matrix,
//!
//! ```text
//!     K = [ H + δI   Aᵀ  ]   (H on the nf free variables, A the working
//!         [ A       −εI  ]    set's rows, ε tiny)
//! ```
//!
//! assembled once per Newton step from its entries (duplicates summed in
//! the order given), then solved for each damping `δ`.
//!
//! * Dense problems (single shooting): a dense LU of `K`.
//! * Sparse problems (multiple shooting): `K` is never factorized as a
//!   whole. A sparse LU of it pivots across the tiny `−εI` block and fills
//!   in (on the manipulator at N = 300: 4 ms with the equalities alone,
//!   0.2–0.3 s once a hundred inequality rows join). Instead the
//!   multiplier block of the regularized matrix `K_r` (`−ε_r I` in place of
//!   `−εI`, `ε_r = 1e-8 · max|H_ii|`) is eliminated, which leaves the
//!   condensed matrix `S = H + δI + AᵀA/ε_r` on the free variables alone —
//!   positive definite exactly when `H + δI` is positive definite on the null
//!   space of `A`
//!   (for small `ε_r`), the case a Newton step should be taken in — and a
//!   sparse Cholesky of `S` (its pattern, the Hessian's and the rows'
//!   Gram products, analysed once while the working set holds) solves
//!   `K_r`. Iterative refinement against `K` itself then removes the
//!   regularization's error: `x ← x + K_r⁻¹ (b − K x)`.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use crate::dense::{lu_in_place, lu_solve};
use crate::sparse::compress;
use crate::symmetric::Symmetric;

/// The multiplier block's regularization relative to the largest `|H_ii|`.
const CONDENSED_REGULARIZATION: f64 = 1e-8;
/// Iterative-refinement passes at most; a pass that does not halve the
/// residual ends the refinement.
const REFINEMENT_PASSES: usize = 20;
/// The largest residual `‖b − K x‖∞ / ‖b‖∞` a sparse solve returns.
const REFINED_RESIDUAL: f64 = 1e-8;

/// One step's KKT matrix.
pub enum KktMatrix {
    /// `dim × dim`, row-major.
    Dense { a: Vec<f64>, dim: usize },
    /// Compressed columns (both triangles); `diag[k]` is the position of
    /// entry `(k, k)`.
    Sparse {
        mat: SparseColMat<usize, f64>,
        diag: Vec<usize>,
    },
}

/// The condensed matrix's pattern and symbolic Cholesky for the last KKT
/// pattern solved.
#[derive(Default)]
pub struct SymbolicCache {
    /// The KKT pattern (column pointers, row indices) and `nf` it was made for.
    key: Option<(Vec<usize>, Vec<usize>, usize)>,
    condensed: Option<Symmetric>,
    /// How many symbolic analyses were computed.
    pub analyses: usize,
}

impl KktMatrix {
    /// Sums `entries` into a `dim × dim` matrix; every diagonal entry must
    /// be among them (the caller adds explicit zeros). `None` if an index is
    /// out of range.
    pub fn assemble(entries: &[(usize, usize, f64)], dim: usize, sparse: bool) -> Option<Self> {
        if !sparse {
            let mut a = vec![0.0; dim * dim];
            for &(r, c, v) in entries {
                *a.get_mut(r * dim + c)? += v;
            }
            return Some(Self::Dense { a, dim });
        }
        // Duplicates summed here, in the order given (a stable sort), so
        // that the sums do not depend on faer's (unstable) ordering.
        let rows: Vec<usize> = entries.iter().map(|e| e.0).collect();
        let cols: Vec<usize> = entries.iter().map(|e| e.1).collect();
        let vals: Vec<f64> = entries.iter().map(|e| e.2).collect();
        let c = compress(dim, dim, &rows, &cols, &vals)?;
        let symbolic = SymbolicSparseColMat::new_checked(dim, dim, c.col_ptr, None, c.row_idx);
        let mat = SparseColMat::new(symbolic, c.values);
        let ptr = mat.symbolic().col_ptr();
        let rows = mat.symbolic().row_idx();
        let diag = (0..dim)
            .map(|k| (ptr[k]..ptr[k + 1]).find(|&p| rows[p] == k))
            .collect::<Option<Vec<usize>>>()?;
        Some(Self::Sparse { mat, diag })
    }

    /// Solves with `delta` added to the first `nf` diagonal entries; `None`
    /// if the factorization fails (for a sparse matrix: `H + δI` is not
    /// positive definite on the null space of `A`), the refinement does
    /// not converge, or the solution is not finite.
    pub fn solve(
        &self,
        nf: usize,
        delta: f64,
        rhs: &[f64],
        cache: &mut SymbolicCache,
    ) -> Option<Vec<f64>> {
        let x = match self {
            Self::Dense { a, dim } => {
                let dim = *dim;
                let mut a = a.clone();
                for k in 0..nf {
                    a[k * dim + k] += delta;
                }
                let mut piv = vec![0; dim];
                if !lu_in_place(&mut a, dim, &mut piv) {
                    return None;
                }
                let mut x = rhs.to_vec();
                let mut tmp = vec![0.0; dim];
                lu_solve(&a, dim, &piv, &mut x, &mut tmp);
                x
            }
            Self::Sparse { mat, diag } => solve_condensed(mat, diag, nf, delta, rhs, cache)?,
        };
        x.iter().all(|v| v.is_finite()).then_some(x)
    }
}

/// The sparse path of [`KktMatrix::solve`]: `K_r` solved through the
/// Cholesky of `S`, refined against `K`.
fn solve_condensed(
    mat: &SparseColMat<usize, f64>,
    diag: &[usize],
    nf: usize,
    delta: f64,
    rhs: &[f64],
    cache: &mut SymbolicCache,
) -> Option<Vec<f64>> {
    let dim = mat.nrows();
    let (ptr, rows, vals) = (
        mat.symbolic().col_ptr(),
        mat.symbolic().row_idx(),
        mat.val(),
    );
    let h_max = diag[..nf]
        .iter()
        .fold(1e-300f64, |m, &p| m.max(vals[p].abs()));
    let eps = CONDENSED_REGULARIZATION * h_max;
    // A's rows over the free variables (columns < nf, rows ≥ nf).
    let mut a_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); dim - nf];
    for c in 0..nf {
        for p in ptr[c]..ptr[c + 1] {
            if rows[p] >= nf {
                a_rows[rows[p] - nf].push((c, vals[p]));
            }
        }
    }
    let s = cache.condensed_for(mat, nf, &a_rows)?;
    s.fill_zero();
    for c in 0..nf {
        for p in ptr[c]..ptr[c + 1] {
            if rows[p] < nf && rows[p] >= c {
                s.add(rows[p], c, vals[p]).ok()?;
            }
        }
    }
    for row in &a_rows {
        for &(i, vi) in row {
            for &(j, vj) in row {
                if i >= j {
                    s.add(i, j, vi * vj / eps).ok()?;
                }
            }
        }
    }
    s.shift(delta);
    if !s.factor() {
        return None;
    }
    // K_r z = r: z₁ = S⁻¹ (r₁ + Aᵀ r₂ / ε_r), z₂ = (A z₁ − r₂) / ε_r.
    let solve_reg = |r: &[f64], z: &mut [f64]| -> Option<()> {
        let mut t = r[..nf].to_vec();
        for (k, row) in a_rows.iter().enumerate() {
            for &(c, v) in row {
                t[c] += v * r[nf + k] / eps;
            }
        }
        if !s.solve(&mut t) {
            return None;
        }
        z[..nf].copy_from_slice(&t);
        for (k, row) in a_rows.iter().enumerate() {
            let az: f64 = row.iter().map(|&(c, v)| v * t[c]).sum();
            z[nf + k] = (az - r[nf + k]) / eps;
        }
        Some(())
    };
    // b − K x, with δ on the first nf diagonal entries.
    let residual = |x: &[f64], out: &mut [f64]| {
        out.copy_from_slice(rhs);
        for c in 0..dim {
            for p in ptr[c]..ptr[c + 1] {
                out[rows[p]] -= vals[p] * x[c];
            }
        }
        for k in 0..nf {
            out[k] -= delta * x[k];
        }
    };
    let norm = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut x = vec![0.0; dim];
    let (mut r, mut z) = (rhs.to_vec(), vec![0.0; dim]);
    let target = 1e-14 * norm(rhs).max(1e-300);
    let mut last = f64::INFINITY;
    for _ in 0..REFINEMENT_PASSES {
        let rn = norm(&r);
        if rn <= target || !(rn < 0.5 * last) {
            break;
        }
        last = rn;
        solve_reg(&r, &mut z)?;
        for (xi, zi) in x.iter_mut().zip(&z) {
            *xi += zi;
        }
        residual(&x, &mut r);
    }
    (norm(&r) <= REFINED_RESIDUAL * norm(rhs).max(1e-300)).then_some(x)
}

impl SymbolicCache {
    /// The condensed matrix for the KKT pattern of `mat` with `nf` free
    /// variables and the rows `a_rows`: the cached one if the pattern is the
    /// last one analyzed, else a new analysis.
    fn condensed_for(
        &mut self,
        mat: &SparseColMat<usize, f64>,
        nf: usize,
        a_rows: &[Vec<(usize, f64)>],
    ) -> Option<&mut Symmetric> {
        let (ptr, rows) = (mat.symbolic().col_ptr(), mat.symbolic().row_idx());
        let same = self
            .key
            .as_ref()
            .is_some_and(|(p, r, n)| *n == nf && p.as_slice() == ptr && r.as_slice() == rows);
        if !same || self.condensed.is_none() {
            let mut entries: Vec<(usize, usize)> = Vec::new();
            for c in 0..nf {
                for p in ptr[c]..ptr[c + 1] {
                    if rows[p] < nf {
                        entries.push((rows[p], c));
                    }
                }
            }
            for row in a_rows {
                for &(i, _) in row {
                    for &(j, _) in row {
                        if i > j {
                            entries.push((i, j));
                        }
                    }
                }
            }
            self.condensed = Some(Symmetric::sparse(nf, entries).ok()?);
            self.key = Some((ptr.to_vec(), rows.to_vec(), nf));
            self.analyses += 1;
        }
        self.condensed.as_mut()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `[[2, 1], [1, −1e-12]]`-type KKT systems: both storages agree with
    /// each other and with the exact solution; a second solve on the same
    /// pattern reuses the analysis, a new pattern gets a new one.
    #[test]
    fn dense_and_sparse_agree_and_the_analysis_is_reused_while_the_pattern_holds() {
        // [ 4 1 | 1 ]
        // [ 1 3 | 0 ]   (nf = 2, one multiplier row)
        // [ 1 0 | 0 ]   duplicates (0, 0) given twice.
        let entries = [
            (0, 0, 3.0),
            (0, 0, 1.0),
            (0, 1, 1.0),
            (1, 0, 1.0),
            (1, 1, 3.0),
            (0, 2, 1.0),
            (2, 0, 1.0),
            (2, 2, 0.0),
        ];
        let rhs = [1.0, 2.0, 3.0];
        let mut cache = SymbolicCache::default();
        let dense = KktMatrix::assemble(&entries, 3, false).unwrap();
        let sparse = KktMatrix::assemble(&entries, 3, true).unwrap();
        let xd = dense.solve(2, 0.0, &rhs, &mut cache).unwrap();
        let xs = sparse.solve(2, 0.0, &rhs, &mut cache).unwrap();
        // x0 = 3, then 3·1 + 3 x1 = 2 → x1 = −1/3; 4·3 + 1·(−1/3) + y = 1.
        let exact = [3.0, -1.0 / 3.0, 1.0 - 12.0 + 1.0 / 3.0];
        for k in 0..3 {
            assert!((xd[k] - exact[k]).abs() < 1e-12, "{xd:?}");
            assert!((xs[k] - exact[k]).abs() < 1e-12, "{xs:?}");
        }
        // Damping moves the free block only: (4 + δ) x0 + x1 + y = 1 with x0 = 3.
        let delta = 0.5;
        let xd = dense.solve(2, delta, &rhs, &mut cache).unwrap();
        let xs = sparse.solve(2, delta, &rhs, &mut cache).unwrap();
        let x1 = (2.0 - 3.0) / (3.0 + delta);
        let exact = [3.0, x1, 1.0 - (4.0 + delta) * 3.0 - x1];
        for k in 0..3 {
            assert!((xd[k] - exact[k]).abs() < 1e-12, "{xd:?}");
            assert!((xs[k] - exact[k]).abs() < 1e-12, "{xs:?}");
        }
        assert_eq!(cache.analyses, 1, "same pattern, one analysis");
        let other = KktMatrix::assemble(&entries[..7], 3, true);
        assert!(other.is_none(), "a missing diagonal entry is refused");
        let mut wider = entries.to_vec();
        wider.push((1, 2, 0.0));
        wider.push((2, 1, 0.0));
        let wider = KktMatrix::assemble(&wider, 3, true).unwrap();
        let xw = wider.solve(2, 0.0, &rhs, &mut cache).unwrap();
        assert!((xw[0] - 3.0).abs() < 1e-12);
        assert_eq!(cache.analyses, 2, "a new pattern, a new analysis");
    }

    /// `H = diag(−1, 2)` is indefinite, but positive definite on the null
    /// space of `A = [1 0]`: the sparse (condensed) solve agrees with the
    /// dense LU to 1e-12. With `H = diag(2, −1)` it is not: the KKT matrix
    /// is still nonsingular (the LU solves it, a step towards a saddle) but
    /// the sparse solve refuses it, which sends the polish to a larger
    /// damping.
    #[test]
    fn the_condensed_solve_takes_kkt_systems_whose_hessian_is_positive_on_the_null_space_only() {
        let kkt = |h0: f64, h1: f64| {
            vec![
                (0, 0, h0),
                (1, 1, h1),
                (0, 2, 1.0),
                (2, 0, 1.0),
                (2, 2, -1e-12),
            ]
        };
        let rhs = [0.5, -1.0, 0.25];
        let mut cache = SymbolicCache::default();
        let e = kkt(-1.0, 2.0);
        let xd = KktMatrix::assemble(&e, 3, false)
            .unwrap()
            .solve(2, 0.0, &rhs, &mut cache)
            .unwrap();
        let xs = KktMatrix::assemble(&e, 3, true)
            .unwrap()
            .solve(2, 0.0, &rhs, &mut cache)
            .unwrap();
        for k in 0..3 {
            assert!((xd[k] - xs[k]).abs() < 1e-12, "{xd:?} vs {xs:?}");
        }
        // x0 = 0.25 (to 1e-12), x1 = −1/2, y = 0.5 + 0.25.
        assert!(
            (xs[1] + 0.5).abs() < 1e-12 && (xs[2] - 0.75).abs() < 1e-9,
            "{xs:?}"
        );
        let e = kkt(2.0, -1.0);
        assert!(KktMatrix::assemble(&e, 3, false)
            .unwrap()
            .solve(2, 0.0, &rhs, &mut cache)
            .is_some());
        assert!(KktMatrix::assemble(&e, 3, true)
            .unwrap()
            .solve(2, 0.0, &rhs, &mut cache)
            .is_none());
        // Damped enough (δ > 1), it is positive definite again.
        assert!(KktMatrix::assemble(&e, 3, true)
            .unwrap()
            .solve(2, 1.5, &rhs, &mut cache)
            .is_some());
    }
}
