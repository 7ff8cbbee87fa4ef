//! Symmetric matrices that the second-order steps assemble, modify and
//! factorize: the SQP's `B = H + ρAᵀA + δI` and the ALD's Newton matrix.
//! Dense (row-major, full) for the dense Hessians of single shooting;
//! sparse (the lower triangle in compressed columns, a pattern fixed at
//! construction, factorized by faer's sparse Cholesky with its symbolic
//! analysis done once) for the sparse Hessians of multiple shooting, where
//! a dense `n × n` matrix and its O(n³) factorization would not scale.
//!
//! The two storages differ only in where an entry lives; every operation
//! works on whole value arrays, so the convexification logic is written once.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{factorize_symbolic_cholesky, LltRef, SymbolicCholesky};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

use crate::dense::{cholesky_in_place, cholesky_solve};
use crate::nlp::JacobianStructure;
use crate::sparse::SparsityPattern;

/// Where the lower triangle lives.
#[derive(Clone)]
enum Storage {
    Dense,
    Sparse {
        /// Column pointers and (sorted) row indices of the lower triangle.
        pattern: SymbolicSparseColMat<usize>,
        /// Shared by the copies of a matrix (a Newton matrix and its shifted
        /// copies), as faer's `SymbolicLlt` shares it.
        symbolic: Arc<SymbolicCholesky<usize>>,
        /// Made at the first factorization (a matrix that is only copied
        /// from, as a Newton matrix before its shift, never needs one).
        work: Option<SparseWork>,
    },
}

/// The sparse factor's numbers and faer's scratch for its factorization
/// and solves, made once per matrix and kept: the Newton inner loop factors
/// and solves at every step, and faer's convenience types (`Llt`, its
/// `solve_in_place`) allocate both each time.
struct SparseWork {
    /// `L`'s values, in the symbolic factor's layout.
    numeric: Vec<f64>,
    scratch: MemBuffer,
    req: StackReq,
    /// Sequential, which the scratch is sized for. faer's global default
    /// is Rayon on every thread; a solve here is single-threaded, and
    /// callers run solves in parallel (`dataset`). faer did not split these
    /// factorizations anyway: pkm-line-uniform at N = 1000 in multiple
    /// shooting took as much user time as wall time with the default, and
    /// the same iterates bit for bit as sequentially.
    par: Par,
}

impl SparseWork {
    fn new(symbolic: &SymbolicCholesky<usize>) -> Self {
        let par = Par::Seq;
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, par),
        ]);
        Self {
            numeric: vec![0.0; symbolic.len_val()],
            scratch: MemBuffer::new(req),
            req,
            par,
        }
    }
}

impl Clone for SparseWork {
    fn clone(&self) -> Self {
        Self {
            numeric: self.numeric.clone(),
            scratch: MemBuffer::new(self.req),
            req: self.req,
            par: self.par,
        }
    }
}

/// A symmetric `n × n` matrix.
#[derive(Clone)]
pub struct Symmetric {
    n: usize,
    storage: Storage,
    /// Dense: `n × n` row-major, both triangles. Sparse: the lower
    /// triangle in the pattern's order.
    pub values: Vec<f64>,
    /// Positions of the diagonal entries in `values`.
    diag: Vec<usize>,
    factor: Factor,
}

/// Where the products `a_j a_k` of [`Symmetric::add_gram`] land, for one
/// row pattern and one matrix storage: found once (the binary searches of
/// a sparse pattern's positions were a tenth of the ALD's Newton steps),
/// then used at every assembly. Row by row, the products come in the order
/// of the pattern's entries, as the sums were formed before.
///
/// Its memory is that of the pattern, plus one position per product on a
/// sparse storage only: the rows of single shooting's Jacobians are dense
/// (up to n entries), and a position per product there took
/// `Σ nnz_r²` of memory — 12.9 GiB on the manipulator at N = 300, more than
/// the machine on the arm — where a dense position is arithmetic.
#[derive(Debug, Clone)]
pub struct GramPlan {
    /// Row `r`'s entries (column, index into the values) are
    /// `entries[row_start[r]..row_start[r + 1]]`, in the pattern's order.
    row_start: Vec<usize>,
    entries: Vec<(usize, usize)>,
    landing: Landing,
}

#[derive(Debug, Clone)]
enum Landing {
    /// `a_j a_k` lands at `j·n + k` and its mirror at `k·n + j`.
    Dense { n: usize },
    /// Where each product `a_j a_k` (`j ≥ k`) lands, row by row in the
    /// order of the pairs of the row's entries; row `r`'s first at
    /// `starts[r]`.
    Sparse {
        positions: Vec<usize>,
        starts: Vec<usize>,
    },
}

impl GramPlan {
    /// The plan of the rows of `pattern` in the storage of `m`; an error if
    /// a product falls outside a sparse pattern.
    pub fn new(m: &Symmetric, pattern: &SparsityPattern) -> Result<Self, String> {
        // Only a sparse landing holds a position per product; a dense one
        // is arithmetic, and its rows may be as wide as single shooting's
        // (3.3e8 products on the manipulator at N = 300, which the SQP
        // solves in seven iterations).
        if m.is_sparse() {
            check_gram_size(row_products(pattern))?;
        }
        let mut rows: Vec<Vec<(usize, usize)>> = vec![Vec::new(); pattern.n_rows];
        for (e, (&r, &c)) in pattern.rows.iter().zip(&pattern.cols).enumerate() {
            rows[r].push((c, e));
        }
        let mut row_start = Vec::with_capacity(rows.len() + 1);
        row_start.push(0);
        for row in &rows {
            row_start.push(row_start.last().copied().unwrap_or(0) + row.len());
        }
        let entries: Vec<(usize, usize)> = rows.into_iter().flatten().collect();
        let landing = if m.is_sparse() {
            let mut positions = Vec::new();
            let mut starts = Vec::with_capacity(row_start.len());
            for r in 0..row_start.len() - 1 {
                starts.push(positions.len());
                let row = &entries[row_start[r]..row_start[r + 1]];
                for &(j, _) in row {
                    for &(k, _) in row {
                        if j >= k {
                            positions.push(m.position(j, k).ok_or_else(|| {
                                format!("entry ({j}, {k}) is outside the sparse pattern")
                            })?);
                        }
                    }
                }
            }
            starts.push(positions.len());
            Landing::Sparse { positions, starts }
        } else {
            Landing::Dense { n: m.n }
        };
        Ok(Self {
            row_start,
            entries,
            landing,
        })
    }
}

/// Where the entries of a lower-triangle pattern (a Hessian in the NLP's
/// form) land in one matrix storage: found once, then used at every
/// assembly of the ALD's Newton matrix and the SQP's `B`
/// ([`Symmetric::add_planned`]), as [`GramPlan`] does for the rows'
/// products, where [`Symmetric::add_lower`] searches a sparse pattern for
/// every entry.
#[derive(Debug, Clone, Default)]
pub struct LowerPlan {
    /// Where entry `e` lands: in a sparse storage its one position; in a
    /// dense one `r·n + c` and, off the diagonal, its mirror `c·n + r`.
    positions: Vec<(usize, Option<usize>)>,
}

#[derive(Clone)]
enum Factor {
    None,
    /// No factorization, but the dense buffers of the last attempt (one that
    /// failed: the matrix was not positive definite), kept for the next, so
    /// that a search for a shift does not allocate.
    Buffers {
        l: Vec<f64>,
        on: Option<Vec<usize>>,
        buf: Vec<f64>,
    },
    /// `L` of the whole matrix (`n × n`), or of the rows and columns
    /// `on` alone (`on.len()` squared, [`Symmetric::factor_on`]), with a
    /// buffer for the right-hand side gathered onto them.
    Dense {
        l: Vec<f64>,
        on: Option<Vec<usize>>,
        buf: Vec<f64>,
    },
    /// The storage's [`SparseWork`] holds `L`.
    Sparse,
}

/// Whether a Hessian pattern of `nnz` lower-triangle entries on `n`
/// variables is sparse enough for the sparse storage: at most a tenth of
/// the lower triangle.
pub fn is_sparse(nnz: usize, n: usize) -> bool {
    10 * nnz <= n * (n + 1) / 2
}

impl Symmetric {
    /// A dense zero matrix.
    pub fn dense(n: usize) -> Self {
        Self {
            n,
            storage: Storage::Dense,
            values: vec![0.0; n * n],
            diag: (0..n).map(|i| i * n + i).collect(),
            factor: Factor::None,
        }
    }

    /// A sparse zero matrix whose pattern holds the diagonal and every
    /// `(r, c)` of `entries` (either triangle; repeats allowed).
    pub fn sparse(
        n: usize,
        entries: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<Self, String> {
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        for (r, c) in entries {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            if r >= n {
                return Err(format!("entry ({r}, {c}) outside {n}×{n}"));
            }
            cols[c].push(r);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        let mut diag = Vec::with_capacity(n);
        for (j, col) in cols.iter_mut().enumerate() {
            col.sort_unstable();
            col.dedup();
            diag.push(row_idx.len() + col.iter().position(|&r| r == j).unwrap_or(0));
            row_idx.extend_from_slice(col);
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            Default::default(),
            Default::default(),
        )
        .map_err(|e| format!("the symbolic Cholesky analysis failed: {e:?}"))?;
        let symbolic = Arc::new(symbolic);
        Ok(Self {
            n,
            storage: Storage::Sparse {
                pattern,
                symbolic,
                work: None,
            },
            values: vec![0.0; nnz],
            diag,
            factor: Factor::None,
        })
    }

    /// The storage a second-order method should use for `n` variables whose
    /// Hessian has the lower-triangle pattern `hessian`, with room for the
    /// Gram products `JᵀJ` of the constraint rows (`jacobian`).
    pub fn for_problem(
        n: usize,
        hessian: &SparsityPattern,
        jacobian: &JacobianStructure,
    ) -> Result<Self, String> {
        if !is_sparse(hessian.nnz(), n) {
            return Ok(Self::dense(n));
        }
        let mut entries: Vec<(usize, usize)> = hessian
            .rows
            .iter()
            .copied()
            .zip(hessian.cols.iter().copied())
            .collect();
        // The pattern of the Gram products, column by column with a marker
        // (the symbolic phase of a sparse product): each entry once, where
        // listing every row's pairs made 4e9 entries for a 200-link arm
        // (its effort rows span a step's 600 variables) and ran out of
        // memory. Rows of one support are taken once.
        let mut supports: Vec<Vec<usize>> = [&jacobian.eq, &jacobian.ineq]
            .into_iter()
            .flat_map(rows_of)
            .map(|mut row| {
                row.sort_unstable();
                row.dedup();
                row
            })
            .collect();
        supports.sort_unstable();
        supports.dedup();
        check_gram_size(gram_products(supports.iter()))?;
        let mut containing: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (s, row) in supports.iter().enumerate() {
            for &a in row {
                if a >= n {
                    return Err(format!("a Jacobian column {a} outside {n} variables"));
                }
                containing[a].push(s);
            }
        }
        let mut marked = vec![usize::MAX; n];
        for (a, rows) in containing.iter().enumerate() {
            for &s in rows {
                for &b in &supports[s] {
                    if b < a && marked[b] != a {
                        marked[b] = a;
                        entries.push((a, b));
                    }
                }
            }
        }
        Self::sparse(n, entries)
    }

    pub fn n(&self) -> usize {
        self.n
    }

    pub fn is_sparse(&self) -> bool {
        matches!(self.storage, Storage::Sparse { .. })
    }

    /// The position of `(r, c)` in `values` (either triangle); `None` if
    /// the sparse pattern lacks it.
    pub fn position(&self, r: usize, c: usize) -> Option<usize> {
        match &self.storage {
            Storage::Dense => Some(r * self.n + c),
            Storage::Sparse { pattern, .. } => {
                let (r, c) = if r >= c { (r, c) } else { (c, r) };
                let ptr = pattern.col_ptr();
                let rows = &pattern.row_idx()[ptr[c]..ptr[c + 1]];
                rows.binary_search(&r).ok().map(|i| ptr[c] + i)
            }
        }
    }

    pub fn fill_zero(&mut self) {
        self.values.fill(0.0);
    }

    /// Adds `v` at `(r, c)` and, off the diagonal, at `(c, r)`; an entry
    /// outside a sparse pattern is an error of the caller's pattern.
    pub fn add(&mut self, r: usize, c: usize, v: f64) -> Result<(), String> {
        match self.storage {
            Storage::Dense => {
                let n = self.n;
                self.values[r * n + c] += v;
                if r != c {
                    self.values[c * n + r] += v;
                }
            }
            Storage::Sparse { .. } => {
                let p = self
                    .position(r, c)
                    .ok_or_else(|| format!("entry ({r}, {c}) is outside the sparse pattern"))?;
                self.values[p] += v;
            }
        }
        Ok(())
    }

    /// Adds the lower-triangle entries `(pattern, values)` as a symmetric
    /// matrix (a Hessian in the NLP's form).
    pub fn add_lower(&mut self, pattern: &SparsityPattern, values: &[f64]) -> Result<(), String> {
        for ((&r, &c), &v) in pattern.rows.iter().zip(&pattern.cols).zip(values) {
            self.add(r, c, v)?;
        }
        Ok(())
    }

    /// The plan of the lower-triangle `pattern` in this storage; an error
    /// if an entry falls outside a sparse pattern.
    pub fn plan_lower(&self, pattern: &SparsityPattern) -> Result<LowerPlan, String> {
        let entries = pattern.rows.iter().zip(&pattern.cols);
        match self.storage {
            Storage::Dense => Ok(LowerPlan {
                positions: entries
                    .map(|(&r, &c)| (r * self.n + c, (r != c).then_some(c * self.n + r)))
                    .collect(),
            }),
            Storage::Sparse { .. } => Ok(LowerPlan {
                positions: entries
                    .map(|(&r, &c)| {
                        self.position(r, c).map(|p| (p, None)).ok_or_else(|| {
                            format!("entry ({r}, {c}) is outside the sparse pattern")
                        })
                    })
                    .collect::<Result<_, _>>()?,
            }),
        }
    }

    /// [`Symmetric::add_lower`] by a plan of this storage
    /// ([`Symmetric::plan_lower`]).
    pub fn add_planned(&mut self, plan: &LowerPlan, values: &[f64]) {
        for (&(p, mirror), &v) in plan.positions.iter().zip(values) {
            self.values[p] += v;
            if let Some(m) = mirror {
                self.values[m] += v;
            }
        }
    }

    /// Adds `weight · aᵀa` for every row `a` of the plan's pattern (with
    /// the entries `values`) that passes `keep`.
    pub fn add_gram(
        &mut self,
        plan: &GramPlan,
        values: &[f64],
        keep: impl Fn(usize) -> bool,
        weight: f64,
    ) {
        self.add_weighted_gram(plan, values, |r| if keep(r) { weight } else { 0.0 });
    }

    /// `A += Σ_r w_r a_r a_rᵀ` over the rows of the plan, each with its own
    /// weight `w_r = weight(r)` (a row of weight 0 is skipped): the rows'
    /// own penalties ([`Symmetric::add_gram`] is the case of one weight).
    pub fn add_weighted_gram(
        &mut self,
        plan: &GramPlan,
        values: &[f64],
        weight: impl Fn(usize) -> f64,
    ) {
        for r in 0..plan.row_start.len() - 1 {
            let weight = weight(r);
            if weight == 0.0 {
                continue;
            }
            let row = &plan.entries[plan.row_start[r]..plan.row_start[r + 1]];
            match &plan.landing {
                Landing::Dense { n } => {
                    for &(j, a) in row {
                        for &(k, b) in row {
                            if j >= k {
                                let v = weight * values[a] * values[b];
                                self.values[j * n + k] += v;
                                if j != k {
                                    self.values[k * n + j] += v;
                                }
                            }
                        }
                    }
                }
                Landing::Sparse { positions, starts } => {
                    let mut at = starts[r];
                    for &(j, a) in row {
                        for &(k, b) in row {
                            if j >= k {
                                self.values[positions[at]] += weight * values[a] * values[b];
                                at += 1;
                            }
                        }
                    }
                }
            }
        }
    }

    /// `(i, i)`.
    pub fn diagonal(&self, i: usize) -> f64 {
        self.values[self.diag[i]]
    }

    /// The largest `|A_ii|` over the indices that pass `keep` (at least `floor`).
    pub fn max_diagonal(&self, keep: impl Fn(usize) -> bool, floor: f64) -> f64 {
        (0..self.n)
            .filter(|&i| keep(i))
            .map(|i| self.diagonal(i).abs())
            .fold(floor, f64::max)
    }

    /// Gershgorin's bound on the eigenvalues' magnitudes, `max_i Σ_j
    /// |A_ij|`: `A + δI` is positive definite for every `δ` above it.
    pub fn gershgorin(&self) -> f64 {
        let n = self.n;
        let mut sums = vec![0.0f64; n];
        match &self.storage {
            Storage::Dense => {
                for (i, row) in self.values.chunks_exact(n.max(1)).enumerate().take(n) {
                    sums[i] = row.iter().map(|v| v.abs()).sum();
                }
            }
            Storage::Sparse { pattern, .. } => {
                let ptr = pattern.col_ptr();
                let rows = pattern.row_idx();
                for c in 0..n {
                    for k in ptr[c]..ptr[c + 1] {
                        let (r, v) = (rows[k], self.values[k].abs());
                        sums[r] += v;
                        if r != c {
                            sums[c] += v;
                        }
                    }
                }
            }
        }
        sums.into_iter().fold(0.0, f64::max)
    }

    /// `self = a` (both of one storage and pattern).
    pub fn copy_from(&mut self, a: &Symmetric) {
        self.values.copy_from_slice(&a.values);
    }

    /// `self = a + rho · b + delta · I` (all three of one storage and pattern).
    pub fn combine(&mut self, a: &Symmetric, rho: f64, b: &Symmetric, delta: f64) {
        for ((s, &x), &y) in self.values.iter_mut().zip(&a.values).zip(&b.values) {
            *s = x + rho * y;
        }
        self.shift(delta);
    }

    /// `self += delta · D` with `D_jj = max(|self_jj|, floor)`: a shift
    /// relative to each variable's own curvature.
    pub fn shift_by_diagonal(&mut self, delta: f64, floor: f64) {
        for &d in &self.diag {
            self.values[d] += delta * self.values[d].abs().max(floor);
        }
    }

    /// `self += delta · I`.
    pub fn shift(&mut self, delta: f64) {
        for &d in &self.diag {
            self.values[d] += delta;
        }
    }

    /// Restricts the matrix to the variables that pass `free`: the others'
    /// rows and columns become those of the identity (a solve then leaves
    /// them at the right-hand side's value, zero for a zero right-hand side).
    pub fn restrict(&mut self, free: &[bool]) {
        let n = self.n;
        match &self.storage {
            Storage::Dense => {
                for i in 0..n {
                    for j in 0..n {
                        if !free[i] || !free[j] {
                            self.values[i * n + j] = f64::from(u8::from(i == j));
                        }
                    }
                }
            }
            Storage::Sparse { pattern, .. } => {
                let ptr = pattern.col_ptr();
                let rows = pattern.row_idx();
                for c in 0..n {
                    for p in ptr[c]..ptr[c + 1] {
                        let r = rows[p];
                        if !free[r] || !free[c] {
                            self.values[p] = f64::from(u8::from(r == c));
                        }
                    }
                }
            }
        }
    }

    /// Factorizes `A = LLᵀ`; `false` if `A` is not numerically positive
    /// definite (or not finite).
    pub fn factor(&mut self) -> bool {
        self.factor_dense_on(None)
    }

    /// Factorizes the matrix restricted to the variables that pass `free`,
    /// as [`Symmetric::restrict`] then [`Symmetric::factor`] do (a solve
    /// leaves the others' entries as they are). Dense storage keeps its
    /// values and factors the free rows and columns alone — half the work
    /// with four variables in five free, where the identity's rows and
    /// columns took part in every dot product (on serial3r-line the
    /// Cholesky's instructions fell from 650 to 360 million); sparse
    /// storage restricts its values, then factors.
    pub fn factor_on(&mut self, free: &[bool]) -> bool {
        match self.storage {
            Storage::Dense if free.iter().any(|&f| !f) => {
                let mut on = match &mut self.factor {
                    Factor::Dense { on: Some(on), .. } | Factor::Buffers { on: Some(on), .. } => {
                        std::mem::take(on)
                    }
                    _ => Vec::with_capacity(self.n),
                };
                on.clear();
                on.extend((0..self.n).filter(|&j| free[j]));
                self.factor_dense_on(Some(on))
            }
            Storage::Dense => self.factor_dense_on(None),
            Storage::Sparse { .. } => {
                self.restrict(free);
                self.factor()
            }
        }
    }

    /// [`Symmetric::factor`], of the rows and columns `on` alone when given
    /// (dense storage).
    fn factor_dense_on(&mut self, on: Option<Vec<usize>>) -> bool {
        let finite = self.values.iter().all(|v| v.is_finite());
        self.factor = match &mut self.storage {
            Storage::Dense => {
                // Reuse the factor's buffers: the Newton inner loop factors
                // at every step, and the shift search after every failure.
                let (mut l, mut buf) = match std::mem::replace(&mut self.factor, Factor::None) {
                    Factor::Dense { l, buf, .. } | Factor::Buffers { l, buf, .. } => (l, buf),
                    _ => (
                        Vec::with_capacity(self.n * self.n),
                        Vec::with_capacity(self.n),
                    ),
                };
                let n = self.n;
                l.clear();
                let m = match &on {
                    None => {
                        l.extend_from_slice(&self.values);
                        n
                    }
                    Some(on) => {
                        for &r in on {
                            l.extend(on.iter().map(|&c| self.values[r * n + c]));
                        }
                        on.len()
                    }
                };
                buf.resize(m, 0.0);
                if finite && cholesky_in_place(&mut l, m) {
                    Factor::Dense { l, on, buf }
                } else {
                    Factor::Buffers { l, on, buf }
                }
            }
            Storage::Sparse { .. } if !finite => Factor::None,
            Storage::Sparse {
                pattern,
                symbolic,
                work,
            } => {
                // As faer's `Llt::try_new_with_symbolic` factors, in the
                // storage's buffers.
                let work = work.get_or_insert_with(|| SparseWork::new(symbolic));
                let mat = SparseColMatRef::new(pattern.as_ref(), &self.values);
                match symbolic.factorize_numeric_llt::<f64>(
                    &mut work.numeric,
                    mat,
                    Side::Lower,
                    Default::default(),
                    work.par,
                    MemStack::new(&mut work.scratch),
                    Default::default(),
                ) {
                    Ok(_) => Factor::Sparse,
                    Err(_) => Factor::None,
                }
            }
        };
        !matches!(self.factor, Factor::None | Factor::Buffers { .. })
    }

    /// Solves `A x = b` in place with the last successful [`Symmetric::factor`];
    /// `false` if there is none.
    pub fn solve(&mut self, b: &mut [f64]) -> bool {
        match &mut self.factor {
            Factor::None | Factor::Buffers { .. } => false,
            Factor::Dense { l, on: None, .. } => {
                cholesky_solve(l, self.n, b);
                true
            }
            Factor::Dense {
                l,
                on: Some(on),
                buf,
            } => {
                for (x, &j) in buf.iter_mut().zip(on.iter()) {
                    *x = b[j];
                }
                cholesky_solve(l, on.len(), buf);
                for (x, &j) in buf.iter().zip(on.iter()) {
                    b[j] = *x;
                }
                true
            }
            Factor::Sparse => {
                let Storage::Sparse {
                    symbolic,
                    work: Some(work),
                    ..
                } = &mut self.storage
                else {
                    return false;
                };
                let n = self.n;
                LltRef::<usize, f64>::new(symbolic, &work.numeric).solve_in_place_with_conj(
                    Conj::No,
                    MatMut::from_column_major_slice_mut(b, n, 1),
                    work.par,
                    MemStack::new(&mut work.scratch),
                );
                true
            }
        }
    }

    /// The upper triangle as triplets `(row, col, value)`, in an order that
    /// depends on the pattern only (Clarabel's `P`).
    pub fn upper_triplets(&self) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = self.n;
        let (mut ri, mut ci, mut vi) = (Vec::new(), Vec::new(), Vec::new());
        match &self.storage {
            Storage::Dense => {
                for r in 0..n {
                    for c in r..n {
                        ri.push(r);
                        ci.push(c);
                        vi.push(self.values[r * n + c]);
                    }
                }
            }
            Storage::Sparse { pattern, .. } => {
                let ptr = pattern.col_ptr();
                let rows = pattern.row_idx();
                for c in 0..n {
                    for p in ptr[c]..ptr[c + 1] {
                        // Lower (r, c) is upper (c, r).
                        ri.push(c);
                        ci.push(rows[p]);
                        vi.push(self.values[p]);
                    }
                }
            }
        }
        (ri, ci, vi)
    }

    /// `y = A x`.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        y.fill(0.0);
        match &self.storage {
            Storage::Dense => {
                for i in 0..n {
                    y[i] = (0..n).map(|j| self.values[i * n + j] * x[j]).sum();
                }
            }
            Storage::Sparse { pattern, .. } => {
                let ptr = pattern.col_ptr();
                let rows = pattern.row_idx();
                for c in 0..n {
                    for p in ptr[c]..ptr[c + 1] {
                        let (r, v) = (rows[p], self.values[p]);
                        y[r] += v * x[c];
                        if r != c {
                            y[c] += v * x[r];
                        }
                    }
                }
            }
        }
    }
}

/// The column indices of each row of a pattern.
/// The most products `a_j a_k` of the constraint rows a sparse Gram
/// matrix `JᵀJ` may be assembled from: each is an index into the matrix (8
/// bytes), so 5e7 are 400 MB. Beyond it (a 200-link arm's effort rows span
/// a step's 600 variables: 4e9 products) the SQP refuses the problem and
/// the ALD's Newton direction gives way to L-BFGS. A dense matrix (single
/// shooting) holds no such index and has no such limit.
pub const MAX_GRAM_PRODUCTS: u64 = 50_000_000;

/// The products `a_j a_k` (`j ≥ k`) of the rows.
fn gram_products<'a>(rows: impl Iterator<Item = &'a Vec<usize>>) -> u64 {
    rows.map(|r| {
        let k = r.len() as u64;
        k * (k + 1) / 2
    })
    .sum()
}

/// The products `a_j a_k` (`j ≥ k`) of the rows of `pattern`, from their
/// lengths alone.
fn row_products(pattern: &SparsityPattern) -> u64 {
    let mut len = vec![0u64; pattern.n_rows];
    for &r in &pattern.rows {
        len[r] += 1;
    }
    len.iter().map(|&k| k * (k + 1) / 2).sum()
}

fn check_gram_size(products: u64) -> Result<(), String> {
    if products > MAX_GRAM_PRODUCTS {
        return Err(format!(
            "the Gram products JᵀJ of the constraint rows would need {products} entries, above the limit of {MAX_GRAM_PRODUCTS}: the rows are too wide for a second-order method that forms them (use the ALD with inner = \"lbfgs\" or \"preconditioned\")"
        ));
    }
    Ok(())
}

fn rows_of(p: &SparsityPattern) -> Vec<Vec<usize>> {
    let mut rows = vec![Vec::new(); p.n_rows];
    for (&r, &c) in p.rows.iter().zip(&p.cols) {
        rows[r].push(c);
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows too wide for their Gram products' positions in a sparse matrix
    /// to be held are refused with the count, before anything is allocated
    /// for them; a narrower one is planned, and a dense matrix, which holds
    /// no positions, takes the wide rows too (the SQP solved the
    /// manipulator at N = 300 in single shooting before the limit, and
    /// refused it with the limit applied to dense matrices as well).
    #[test]
    fn gram_products_beyond_the_limit_are_refused() {
        let n = 10_001;
        let wide = SparsityPattern::dense(1, n);
        let m = Symmetric::sparse(2, [(1, 0)]).unwrap();
        let e = GramPlan::new(&m, &wide).err().unwrap();
        assert!(e.contains("50015001") && e.contains("lbfgs"), "{e}");
        assert!(GramPlan::new(&Symmetric::dense(2), &wide).is_ok());
        let hessian = SparsityPattern::new(n, n);
        let js = JacobianStructure {
            eq: wide,
            ineq: SparsityPattern::new(0, n),
        };
        assert!(Symmetric::for_problem(n, &hessian, &js).is_err());
        let narrow = SparsityPattern::dense(1, 2);
        assert!(GramPlan::new(&m, &narrow).is_ok());
    }

    /// The same operations on both storages give the same matrix, factor
    /// and solution.
    #[test]
    fn dense_and_sparse_storages_agree() {
        let n = 5;
        let entries = [(1, 0), (2, 1), (3, 2), (4, 3), (4, 0)];
        let mut d = Symmetric::dense(n);
        let mut s = Symmetric::sparse(n, entries).unwrap();
        for m in [&mut d, &mut s] {
            for i in 0..n {
                m.add(i, i, 4.0 + i as f64).unwrap();
            }
            for &(r, c) in &entries {
                m.add(r, c, -1.0).unwrap();
            }
        }
        assert!(s.add(3, 0, 1.0).is_err(), "outside the pattern");
        let mut jac = SparsityPattern::new(1, n);
        jac.push(0, 1);
        jac.push(0, 2);
        let plan_d = GramPlan::new(&d, &jac).unwrap();
        let plan_s = GramPlan::new(&s, &jac).unwrap();
        d.add_gram(&plan_d, &[2.0, 3.0], |_| true, 0.5);
        s.add_gram(&plan_s, &[2.0, 3.0], |_| true, 0.5);
        let x = [1.0, -2.0, 0.5, 3.0, -1.0];
        let (mut yd, mut ys) = (vec![0.0; n], vec![0.0; n]);
        d.mul(&x, &mut yd);
        s.mul(&x, &mut ys);
        for (a, b) in yd.iter().zip(&ys) {
            assert!((a - b).abs() < 1e-14, "{yd:?} {ys:?}");
        }
        assert!(d.factor() && s.factor());
        let (mut bd, mut bs) = (yd.clone(), ys.clone());
        assert!(d.solve(&mut bd) && s.solve(&mut bs));
        for i in 0..n {
            assert!((bd[i] - x[i]).abs() < 1e-12 && (bs[i] - x[i]).abs() < 1e-12);
        }
        // An indefinite matrix does not factor.
        s.values[s.diag[2]] = -10.0;
        assert!(!s.factor());
        assert!(!s.solve(&mut bs));
    }

    /// A plan's products are `weight · Σ aᵀa` over the kept rows, on
    /// both storages; a sparse pattern without room for a product refuses
    /// the plan.
    /// A lower-triangle pattern with a repeated entry, added by its plan,
    /// gives the values `add_lower` gives, bit for bit, in a dense and a
    /// sparse storage; an entry outside a sparse pattern is refused when
    /// planned.
    #[test]
    fn a_planned_lower_triangle_adds_as_add_lower() {
        let n = 4;
        let mut p = SparsityPattern::new(n, n);
        for (r, c) in [(0, 0), (2, 1), (3, 0), (2, 1), (3, 3)] {
            p.push(r, c);
        }
        let values = [1.5, -0.25, 3.0, 0.125, 2.0];
        for mut m in [
            Symmetric::dense(n),
            Symmetric::sparse(n, [(2, 1), (3, 0)]).unwrap(),
        ] {
            let mut expected = m.clone();
            expected.add_lower(&p, &values).unwrap();
            let plan = m.plan_lower(&p).unwrap();
            m.add_planned(&plan, &values);
            let bits = |s: &Symmetric| s.values.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&m), bits(&expected));
            assert_eq!(m.position(1, 2).map(|i| m.values[i]), Some(-0.125));
        }
        let mut outside = SparsityPattern::new(n, n);
        outside.push(3, 1);
        let sparse = Symmetric::sparse(n, [(2, 1)]).unwrap();
        let e = sparse.plan_lower(&outside).unwrap_err();
        assert!(e.contains("(3, 1)"), "{e}");
    }

    #[test]
    fn gram_plans_add_the_products_of_the_kept_rows() {
        let n = 4;
        // Rows: a₀ = (1, −2, 0, 3) at columns 0, 1, 3 (given out of order),
        // a₁ = (0, 0, 5, 0), a₂ = (0, 4, 0, 0) (not kept).
        let mut jac = SparsityPattern::new(3, n);
        let mut vals = Vec::new();
        for (r, c, v) in [
            (0, 3, 3.0),
            (1, 2, 5.0),
            (0, 0, 1.0),
            (2, 1, 4.0),
            (0, 1, -2.0),
        ] {
            jac.push(r, c);
            vals.push(v);
        }
        let rows = [[1.0, -2.0, 0.0, 3.0], [0.0, 0.0, 5.0, 0.0]];
        let weight = 0.5;
        let sparse_entries = [(1, 0), (3, 0), (3, 1)];
        for mut m in [
            Symmetric::dense(n),
            Symmetric::sparse(n, sparse_entries).unwrap(),
        ] {
            let plan = GramPlan::new(&m, &jac).unwrap();
            // A dense storage's plan holds the pattern only (its rows are
            // as long as n in single shooting); a sparse one a position per
            // product: 6 + 1 + 1 for the three rows.
            assert_eq!(plan.entries.len(), vals.len());
            match &plan.landing {
                Landing::Dense { .. } => assert!(!m.is_sparse()),
                Landing::Sparse { positions, .. } => assert_eq!(positions.len(), 8),
            }
            m.add_gram(&plan, &vals, |r| r != 2, weight);
            for i in 0..n {
                for j in 0..n {
                    let want: f64 = rows.iter().map(|a| weight * a[i] * a[j]).sum();
                    let got = m.position(i, j).map_or(0.0, |p| m.values[p]);
                    assert!((got - want).abs() < 1e-15, "({i}, {j}): {got} vs {want}");
                }
            }
        }
        let narrow = Symmetric::sparse(n, [(1, 0)]).unwrap();
        assert!(GramPlan::new(&narrow, &jac).is_err(), "(3, 0) has no place");
    }

    /// Factoring on the free variables solves what restricting and then
    /// factoring solves, in both storages, the fixed entries passing
    /// through; the dense matrix keeps its values, and refactoring it on
    /// another free set (the buffers reused) solves that one's system.
    #[test]
    fn factoring_on_the_free_variables_solves_the_restricted_system() {
        let entries = [
            (0, 0, 4.0),
            (1, 1, 3.0),
            (2, 2, 5.0),
            (3, 3, 2.0),
            (1, 0, 1.0),
            (2, 0, -1.0),
            (3, 1, 0.5),
            (3, 2, 1.5),
        ];
        let pattern = entries.iter().map(|&(r, c, _)| (r, c));
        for mut m in [Symmetric::dense(4), Symmetric::sparse(4, pattern).unwrap()] {
            for &(r, c, v) in &entries {
                m.add(r, c, v).unwrap();
            }
            let before = m.values.clone();
            for free in [
                [true, false, true, true],
                [false, true, true, false],
                [true; 4],
            ] {
                let mut reference = m.clone();
                reference.restrict(&free);
                assert!(reference.factor());
                let mut expected = [1.0, -2.0, 3.0, 0.5];
                assert!(reference.solve(&mut expected));
                let mut got = [1.0, -2.0, 3.0, 0.5];
                assert!(m.factor_on(&free));
                assert!(m.solve(&mut got));
                for j in 0..4 {
                    assert!(
                        (got[j] - expected[j]).abs() <= 1e-14,
                        "{free:?}: {got:?} vs {expected:?}"
                    );
                    if !free[j] {
                        assert_eq!(got[j], [1.0, -2.0, 3.0, 0.5][j]);
                    }
                }
                if !m.is_sparse() {
                    assert_eq!(m.values, before);
                }
            }
        }
    }

    #[test]
    fn restriction_leaves_fixed_variables_at_zero() {
        let mut s = Symmetric::sparse(3, [(1, 0), (2, 1)]).unwrap();
        for (r, c, v) in [
            (0, 0, 2.0),
            (1, 1, 2.0),
            (2, 2, 2.0),
            (1, 0, 1.0),
            (2, 1, 1.0),
        ] {
            s.add(r, c, v).unwrap();
        }
        s.restrict(&[true, false, true]);
        assert!(s.factor());
        let mut b = [2.0, 0.0, 4.0];
        assert!(s.solve(&mut b));
        assert_eq!(b[1], 0.0);
        assert!(
            (b[0] - 1.0).abs() < 1e-14 && (b[2] - 2.0).abs() < 1e-14,
            "{b:?}"
        );
    }
}
