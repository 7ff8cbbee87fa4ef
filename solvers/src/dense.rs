//! Small dense linear algebra, in place and allocation-free: what the
//! backends need for systems of a few dozen unknowns.

/// Cholesky factorization `A = L Lᵀ` of the symmetric positive definite
/// `n × n` row-major `a`, in place (the lower triangle becomes `L`).
/// Returns `false` if `a` is not numerically positive definite.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let rest = &mut a[j * n..n * n];
        let (row_j, below) = rest.split_at_mut(n);
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        row_j[j] = d;
        for row_i in below.chunks_exact_mut(n) {
            row_i[j] = (row_i[j] - dot(&row_i[..j], &row_j[..j])) / d;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let row = &l[i * n..i * n + i];
        b[i] = (b[i] - dot(row, &b[..i])) / l[i * n + i];
    }
    // Lᵀ x = y by columns of Lᵀ (rows of L): contiguous updates.
    for i in (0..n).rev() {
        b[i] /= l[i * n + i];
        let (head, tail) = b.split_at_mut(i);
        let xi = tail[0];
        for (bk, lik) in head.iter_mut().zip(&l[i * n..i * n + i]) {
            *bk -= lik * xi;
        }
    }
}

/// `Σ_k a_k b_k` over the shorter of the two, in eight interleaved partial
/// sums: a single running sum is a chain of dependent additions that
/// neither pipelines nor vectorizes (the factorizations' and solves' inner
/// loop).
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    const LANES: usize = 8;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let mut s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_an_spd_system() {
        let mut a = vec![4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let orig = a.clone();
        assert!(cholesky_in_place(&mut a, 3));
        let mut x = vec![1.0, 2.0, 3.0];
        cholesky_solve(&a, 3, &mut x);
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| orig[i * 3 + j] * x[j]).sum();
            assert!((r - (i + 1) as f64).abs() < 1e-12);
        }
        let mut bad = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_in_place(&mut bad, 2));
    }

    /// An SPD system of 19 unknowns (two blocks of eight and a remainder
    /// in every long dot product): `A = BBᵀ + I`, `B_ij = sin(i + 2j)`.
    #[test]
    fn solves_a_larger_spd_system() {
        let n = 19;
        let b = |i: usize, j: usize| ((i + 2 * j) as f64).sin();
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                a[i * n + j] =
                    (0..n).map(|k| b(i, k) * b(j, k)).sum::<f64>() + f64::from(u8::from(i == j));
            }
        }
        let orig = a.clone();
        assert!(cholesky_in_place(&mut a, n));
        let rhs: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        let mut x = rhs.clone();
        cholesky_solve(&a, n, &mut x);
        for i in 0..n {
            let r: f64 = (0..n).map(|j| orig[i * n + j] * x[j]).sum();
            assert!((r - rhs[i]).abs() < 1e-10 * rhs[i], "row {i}: {r}");
        }
        let mut lu = orig.clone();
        let (mut piv, mut tmp) = (vec![0; n], vec![0.0; n]);
        assert!(lu_in_place(&mut lu, n, &mut piv));
        let mut y = rhs.clone();
        lu_solve(&lu, n, &piv, &mut y, &mut tmp);
        for i in 0..n {
            assert!((y[i] - x[i]).abs() < 1e-10 * (1.0 + x[i].abs()));
        }
        // Indefinite: the last pivot fails.
        let mut indefinite = orig;
        indefinite[n * n - 1] -= 1e3;
        assert!(!cholesky_in_place(&mut indefinite, n));
        assert_eq!(
            dot(&[1.0; 19], &(0..19).map(f64::from).collect::<Vec<_>>()),
            171.0
        );
    }
}

/// LU factorization with partial pivoting of the `n × n` row-major `a`, in
/// place; `piv` receives the row permutation. Returns `false` if a pivot is
/// exactly zero or not finite.
pub fn lu_in_place(a: &mut [f64], n: usize, piv: &mut [usize]) -> bool {
    for (i, p) in piv.iter_mut().enumerate().take(n) {
        *p = i;
    }
    for k in 0..n {
        let (mut best, mut arg) = (0.0f64, k);
        for i in k..n {
            let v = a[i * n + k].abs();
            if v > best {
                best = v;
                arg = i;
            }
        }
        if !(best > 0.0 && best.is_finite()) {
            return false;
        }
        if arg != k {
            for j in 0..n {
                a.swap(k * n + j, arg * n + j);
            }
            piv.swap(k, arg);
        }
        let d = a[k * n + k];
        for i in k + 1..n {
            let f = a[i * n + k] / d;
            a[i * n + k] = f;
            if f != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= f * a[k * n + j];
                }
            }
        }
    }
    true
}

/// Solves `A x = b` with the factors of [`lu_in_place`]; `b` becomes `x`,
/// `tmp` is scratch of length `n`.
pub fn lu_solve(lu: &[f64], n: usize, piv: &[usize], b: &mut [f64], tmp: &mut [f64]) {
    for i in 0..n {
        tmp[i] = b[piv[i]];
    }
    for i in 0..n {
        tmp[i] -= dot(&lu[i * n..i * n + i], &tmp[..i]);
    }
    for i in (0..n).rev() {
        tmp[i] = (tmp[i] - dot(&lu[i * n + i + 1..(i + 1) * n], &tmp[i + 1..n])) / lu[i * n + i];
    }
    b[..n].copy_from_slice(&tmp[..n]);
}

#[cfg(test)]
mod lu_tests {
    use super::*;

    #[test]
    fn lu_solves_an_indefinite_system() {
        // A KKT matrix [[2, 0, 1], [0, -1, 1], [1, 1, 0]].
        let a0 = vec![2.0, 0.0, 1.0, 0.0, -1.0, 1.0, 1.0, 1.0, 0.0];
        let mut a = a0.clone();
        let mut piv = [0; 3];
        assert!(lu_in_place(&mut a, 3, &mut piv));
        let mut b = vec![1.0, 2.0, 3.0];
        let mut tmp = vec![0.0; 3];
        lu_solve(&a, 3, &piv, &mut b, &mut tmp);
        for i in 0..3 {
            let r: f64 = (0..3).map(|j| a0[i * 3 + j] * b[j]).sum();
            assert!((r - (i + 1) as f64).abs() < 1e-12);
        }
    }
}
