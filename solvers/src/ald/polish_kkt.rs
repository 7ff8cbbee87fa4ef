//! The polish's KKT matrix: assembled once per Newton step from its
//! entries (duplicates summed in the order given), then factorized for each
//! damping `δ` added to its first `nf` diagonal entries — by a dense LU for
//! a dense problem (single shooting, where a sparse LU's ordering and
//! bookkeeping cost more than they save), by faer's sparse LU otherwise,
//! whose symbolic analysis (the fill-reducing ordering and the elimination
//! structure) is kept while the matrix's pattern does not change: across
//! the damping values of one step and across steps with the same working
//! set and free variables.

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};

use crate::dense::{lu_in_place, lu_solve};
use crate::sparse::compress;

/// One step's KKT matrix.
pub enum KktMatrix {
    /// `dim × dim`, row-major.
    Dense { a: Vec<f64>, dim: usize },
    /// Compressed columns; `diag[k]` is the position of entry `(k, k)`.
    Sparse {
        mat: SparseColMat<usize, f64>,
        diag: Vec<usize>,
    },
}

/// The symbolic LU of the last sparse pattern factorized.
#[derive(Default)]
pub struct SymbolicCache {
    /// Column pointers and row indices of that pattern.
    pattern: Option<(Vec<usize>, Vec<usize>)>,
    lu: Option<SymbolicLu<usize>>,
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
    /// if the factorization fails or the solution is not finite.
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
            Self::Sparse { mat, diag } => {
                let mut values = mat.val().to_vec();
                for &p in &diag[..nf] {
                    values[p] += delta;
                }
                let shifted = SparseColMatRef::new(mat.symbolic(), &values);
                let symbolic = cache.symbolic_for(mat.symbolic())?;
                let lu = Lu::try_new_with_symbolic(symbolic, shifted).ok()?;
                let mut x = faer::Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
                lu.solve_in_place(x.as_mut());
                (0..rhs.len()).map(|i| x[(i, 0)]).collect()
            }
        };
        x.iter().all(|v| v.is_finite()).then_some(x)
    }
}

impl SymbolicCache {
    /// The symbolic LU of `pattern`: the cached one if the pattern is the
    /// last one analyzed, else a new analysis.
    fn symbolic_for(
        &mut self,
        pattern: SymbolicSparseColMatRef<'_, usize>,
    ) -> Option<SymbolicLu<usize>> {
        let same = self.pattern.as_ref().is_some_and(|(ptr, rows)| {
            ptr.as_slice() == pattern.col_ptr() && rows.as_slice() == pattern.row_idx()
        });
        if !same || self.lu.is_none() {
            self.lu = Some(SymbolicLu::try_new(pattern).ok()?);
            self.pattern = Some((pattern.col_ptr().to_vec(), pattern.row_idx().to_vec()));
            self.analyses += 1;
        }
        self.lu.clone()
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
}
