//! Sparsity patterns in coordinate (triplet) form. A pattern is asked for
//! once; the values are filled in at every evaluation in the pattern's order.

/// The positions of the structural nonzeros of an `n_rows × n_cols` matrix.
/// Entry `e` sits at `(rows[e], cols[e])`; a position may appear at most once.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SparsityPattern {
    pub n_rows: usize,
    pub n_cols: usize,
    pub rows: Vec<usize>,
    pub cols: Vec<usize>,
}

impl SparsityPattern {
    pub fn new(n_rows: usize, n_cols: usize) -> Self {
        Self {
            n_rows,
            n_cols,
            rows: Vec::new(),
            cols: Vec::new(),
        }
    }

    /// Appends the entry `(row, col)`.
    pub fn push(&mut self, row: usize, col: usize) {
        debug_assert!(row < self.n_rows && col < self.n_cols);
        self.rows.push(row);
        self.cols.push(col);
    }

    /// Number of structural nonzeros.
    pub fn nnz(&self) -> usize {
        self.rows.len()
    }

    /// Checks that every entry is in range and no position repeats.
    pub fn validate(&self) -> Result<(), String> {
        if self.rows.len() != self.cols.len() {
            return Err("rows and cols differ in length".into());
        }
        let mut seen = std::collections::HashSet::with_capacity(self.nnz());
        for (&r, &c) in self.rows.iter().zip(&self.cols) {
            if r >= self.n_rows || c >= self.n_cols {
                return Err(format!(
                    "entry ({r}, {c}) outside {}×{}",
                    self.n_rows, self.n_cols
                ));
            }
            if !seen.insert((r, c)) {
                return Err(format!("entry ({r}, {c}) appears twice"));
            }
        }
        Ok(())
    }

    /// `y += A x` for the matrix with these values.
    pub fn mul_add(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        for ((&r, &c), &v) in self.rows.iter().zip(&self.cols).zip(values) {
            y[r] += v * x[c];
        }
    }

    /// `y += Aᵀ x` for the matrix with these values.
    pub fn tmul_add(&self, values: &[f64], x: &[f64], y: &mut [f64]) {
        for ((&r, &c), &v) in self.rows.iter().zip(&self.cols).zip(values) {
            y[c] += v * x[r];
        }
    }

    /// The dense row-major matrix (for tests and small problems).
    pub fn to_dense(&self, values: &[f64]) -> Vec<Vec<f64>> {
        let mut a = vec![vec![0.0; self.n_cols]; self.n_rows];
        for ((&r, &c), &v) in self.rows.iter().zip(&self.cols).zip(values) {
            a[r][c] += v;
        }
        a
    }

    /// The pattern with every position of a dense `n_rows × n_cols` matrix,
    /// row by row.
    /// The lower triangle of a dense `n × n` matrix, row by row (a dense
    /// Hessian's pattern).
    pub fn lower_triangle(n: usize) -> Self {
        let mut p = Self::new(n, n);
        for r in 0..n {
            for c in 0..=r {
                p.push(r, c);
            }
        }
        p
    }

    pub fn dense(n_rows: usize, n_cols: usize) -> Self {
        let mut p = Self::new(n_rows, n_cols);
        for r in 0..n_rows {
            for c in 0..n_cols {
                p.push(r, c);
            }
        }
        p
    }
}

/// A matrix in compressed columns assembled from triplets.
pub struct Compressed {
    pub col_ptr: Vec<usize>,
    /// Row indices, increasing within each column.
    pub row_idx: Vec<usize>,
    pub values: Vec<f64>,
    /// Where triplet `k` landed in `values`.
    pub positions: Vec<usize>,
}

/// Compresses the `m × n` triplets `(rows[k], cols[k], values[k])` into
/// columns: sorted by (column, row) with a stable sort, repeated entries
/// summed in the order given (as Clarabel's `new_from_triplets` does, and
/// independent of any library's unstable ordering). `None` if an index is
/// out of range.
pub fn compress(
    m: usize,
    n: usize,
    rows: &[usize],
    cols: &[usize],
    values: &[f64],
) -> Option<Compressed> {
    let nnz = values.len();
    let mut order: Vec<usize> = (0..nnz).collect();
    order.sort_by_key(|&k| (cols[k], rows[k]));
    let mut col_ptr = vec![0usize; n + 1];
    let mut row_idx: Vec<usize> = Vec::with_capacity(nnz);
    let mut merged: Vec<f64> = Vec::with_capacity(nnz);
    let mut positions = vec![0usize; nnz];
    let mut last = None;
    for &k in &order {
        let (r, c) = (rows[k], cols[k]);
        if r >= m || c >= n {
            return None;
        }
        if last == Some((c, r)) {
            *merged.last_mut()? += values[k];
        } else {
            col_ptr[c + 1] += 1;
            row_idx.push(r);
            merged.push(values[k]);
            last = Some((c, r));
        }
        positions[k] = merged.len() - 1;
    }
    for c in 0..n {
        col_ptr[c + 1] += col_ptr[c];
    }
    Some(Compressed {
        col_ptr,
        row_idx,
        values: merged,
        positions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_match_dense() {
        let mut p = SparsityPattern::new(2, 3);
        p.push(0, 0);
        p.push(0, 2);
        p.push(1, 1);
        let v = [1.0, 2.0, 3.0];
        let mut y = [0.0; 2];
        p.mul_add(&v, &[1.0, 1.0, 1.0], &mut y);
        assert_eq!(y, [3.0, 3.0]);
        let mut z = [0.0; 3];
        p.tmul_add(&v, &[1.0, 2.0], &mut z);
        assert_eq!(z, [1.0, 6.0, 2.0]);
        assert!(p.validate().is_ok());
        p.push(1, 1);
        assert!(p.validate().is_err());
    }
}
