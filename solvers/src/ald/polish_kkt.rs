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
//!   positive definite exactly when `H + δI` is positive definite on the
//!   null space of `A` (for small `ε_r`), the case a Newton step should be
//!   taken in — and a sparse Cholesky of `S` (its pattern, the Hessian's
//!   and the rows' Gram products, analysed once while the working set
//!   holds; `S` without `δ` assembled once per step) solves `K_r`. Iterative refinement against `K` itself then removes the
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

/// One step's KKT matrix, with `nf` free variables.
pub enum KktMatrix {
    /// `dim × dim`, row-major.
    Dense { a: Vec<f64>, dim: usize, nf: usize },
    /// The condensed system, built once per step; each damping copies `s0`
    /// into `s`, shifts and factorizes it.
    Sparse(Box<Condensed>),
}

/// The sparse path: `K` (compressed columns, both triangles), `A`'s rows
/// over the free variables and the condensed `S = H + AᵀA/ε_r` undamped.
pub struct Condensed {
    k: SparseColMat<usize, f64>,
    nf: usize,
    eps: f64,
    /// Row `i` of `A` (KKT row `nf + i`): `(free column, value)`.
    a_rows: Vec<Vec<(usize, f64)>>,
    s0: Vec<f64>,
    s: Symmetric,
}

/// The condensed matrix's pattern and symbolic Cholesky for the last KKT
/// pattern assembled.
#[derive(Default)]
pub struct SymbolicCache {
    /// The KKT pattern (column pointers, row indices) and `nf` it was made for.
    key: Option<(Vec<usize>, Vec<usize>, usize)>,
    condensed: Option<Symmetric>,
    /// How many symbolic analyses were computed.
    pub analyses: usize,
}

impl KktMatrix {
    /// Sums `entries` into a `dim × dim` matrix whose first `nf` rows and
    /// columns are the free variables; every diagonal entry must be among
    /// them (the caller adds explicit zeros). `None` if an index is out of
    /// range or the condensed matrix cannot be built.
    pub fn assemble(
        entries: &[(usize, usize, f64)],
        dim: usize,
        nf: usize,
        sparse: bool,
        cache: &mut SymbolicCache,
    ) -> Option<Self> {
        if !sparse {
            let mut a = vec![0.0; dim * dim];
            for &(r, c, v) in entries {
                *a.get_mut(r * dim + c)? += v;
            }
            return Some(Self::Dense { a, dim, nf });
        }
        // Duplicates summed here, in the order given (a stable sort), so
        // that the sums do not depend on faer's (unstable) ordering.
        let rows: Vec<usize> = entries.iter().map(|e| e.0).collect();
        let cols: Vec<usize> = entries.iter().map(|e| e.1).collect();
        let vals: Vec<f64> = entries.iter().map(|e| e.2).collect();
        let c = compress(dim, dim, &rows, &cols, &vals)?;
        let symbolic = SymbolicSparseColMat::new_checked(dim, dim, c.col_ptr, None, c.row_idx);
        let k = SparseColMat::new(symbolic, c.values);
        Condensed::new(k, nf, cache).map(|c| Self::Sparse(Box::new(c)))
    }

    /// Solves with `delta` added to the first `nf` diagonal entries; `None`
    /// if the factorization fails (for a sparse matrix: `H + δI` is not
    /// positive definite on the null space of `A`), the refinement does
    /// not converge, or the solution is not finite.
    pub fn solve(&mut self, delta: f64, rhs: &[f64]) -> Option<Vec<f64>> {
        let x = match self {
            Self::Dense { a, dim, nf } => {
                let dim = *dim;
                let mut a = a.clone();
                for k in 0..*nf {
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
            Self::Sparse(c) => c.solve(delta, rhs)?,
        };
        x.iter().all(|v| v.is_finite()).then_some(x)
    }
}

impl Condensed {
    /// Splits `k` into `H` and `A`, and assembles `S = H + AᵀA/ε_r`
    /// (`ε_r` relative to the largest `|H_ii|`) in the cached pattern.
    fn new(k: SparseColMat<usize, f64>, nf: usize, cache: &mut SymbolicCache) -> Option<Self> {
        let dim = k.nrows();
        let (ptr, rows, vals) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
        // Every KKT row needs its diagonal entry (the multipliers' too).
        let mut h_max = 1e-300f64;
        for c in 0..dim {
            let p = (ptr[c]..ptr[c + 1]).find(|&p| rows[p] == c)?;
            if c < nf {
                h_max = h_max.max(vals[p].abs());
            }
        }
        let eps = CONDENSED_REGULARIZATION * h_max;
        let mut a_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); dim - nf];
        for c in 0..nf {
            for p in ptr[c]..ptr[c + 1] {
                if rows[p] >= nf {
                    a_rows[rows[p] - nf].push((c, vals[p]));
                }
            }
        }
        let mut s = cache.condensed_for(&k, nf, &a_rows)?.clone();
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
        let s0 = s.values.clone();
        Some(Self {
            k,
            nf,
            eps,
            a_rows,
            s0,
            s,
        })
    }

    /// `K_r` solved through the Cholesky of `S + δI`, refined against `K`.
    fn solve(&mut self, delta: f64, rhs: &[f64]) -> Option<Vec<f64>> {
        let (nf, eps) = (self.nf, self.eps);
        self.s.values.copy_from_slice(&self.s0);
        self.s.shift(delta);
        if !self.s.factor() {
            return None;
        }
        let (s, a_rows, k) = (&mut self.s, &self.a_rows, &self.k);
        let dim = k.nrows();
        let (ptr, rows, vals) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val());
        // K_r z = r: z₁ = S⁻¹ (r₁ + Aᵀ r₂ / ε_r), z₂ = (A z₁ − r₂) / ε_r.
        let mut solve_reg = |r: &[f64], z: &mut [f64]| -> Option<()> {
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
        let mut dense = KktMatrix::assemble(&entries, 3, 2, false, &mut cache).unwrap();
        let mut sparse = KktMatrix::assemble(&entries, 3, 2, true, &mut cache).unwrap();
        let xd = dense.solve(0.0, &rhs).unwrap();
        let xs = sparse.solve(0.0, &rhs).unwrap();
        // x0 = 3, then 3·1 + 3 x1 = 2 → x1 = −1/3; 4·3 + 1·(−1/3) + y = 1.
        let exact = [3.0, -1.0 / 3.0, 1.0 - 12.0 + 1.0 / 3.0];
        for k in 0..3 {
            assert!((xd[k] - exact[k]).abs() < 1e-12, "{xd:?}");
            assert!((xs[k] - exact[k]).abs() < 1e-12, "{xs:?}");
        }
        // Damping moves the free block only: (4 + δ) x0 + x1 + y = 1 with x0 = 3.
        let delta = 0.5;
        let xd = dense.solve(delta, &rhs).unwrap();
        let xs = sparse.solve(delta, &rhs).unwrap();
        let x1 = (2.0 - 3.0) / (3.0 + delta);
        let exact = [3.0, x1, 1.0 - (4.0 + delta) * 3.0 - x1];
        for k in 0..3 {
            assert!((xd[k] - exact[k]).abs() < 1e-12, "{xd:?}");
            assert!((xs[k] - exact[k]).abs() < 1e-12, "{xs:?}");
        }
        KktMatrix::assemble(&entries, 3, 2, true, &mut cache).unwrap();
        assert_eq!(cache.analyses, 1, "same pattern, one analysis");
        let other = KktMatrix::assemble(&entries[..7], 3, 2, true, &mut cache);
        assert!(other.is_none(), "a missing diagonal entry is refused");
        let mut wider = entries.to_vec();
        wider.push((1, 2, 0.0));
        wider.push((2, 1, 0.0));
        let mut wider = KktMatrix::assemble(&wider, 3, 2, true, &mut cache).unwrap();
        let xw = wider.solve(0.0, &rhs).unwrap();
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
        let mut solve = |e: &[(usize, usize, f64)], sparse: bool, delta: f64| {
            KktMatrix::assemble(e, 3, 2, sparse, &mut cache)
                .unwrap()
                .solve(delta, &rhs)
        };
        let e = kkt(-1.0, 2.0);
        let xd = solve(&e, false, 0.0).unwrap();
        let xs = solve(&e, true, 0.0).unwrap();
        for k in 0..3 {
            assert!((xd[k] - xs[k]).abs() < 1e-12, "{xd:?} vs {xs:?}");
        }
        // x0 = 0.25 (to 1e-12), x1 = −1/2, y = 0.5 + 0.25.
        assert!(
            (xs[1] + 0.5).abs() < 1e-12 && (xs[2] - 0.75).abs() < 1e-9,
            "{xs:?}"
        );
        let e = kkt(2.0, -1.0);
        assert!(solve(&e, false, 0.0).is_some());
        assert!(solve(&e, true, 0.0).is_none());
        // Damped enough (δ > 1), it is positive definite again.
        assert!(solve(&e, true, 1.5).is_some());
    }
}
