//! Small dense linear algebra, in place and allocation-free: what the
//! backends need for systems of a few dozen unknowns.

/// Cholesky factorization `A = L Lᵀ` of the symmetric positive definite
/// `n × n` row-major `a`, in place (the lower triangle becomes `L`).
/// Returns `false` if `a` is not numerically positive definite.
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
pub fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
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
        let mut s = tmp[i];
        for k in 0..i {
            s -= lu[i * n + k] * tmp[k];
        }
        tmp[i] = s;
    }
    for i in (0..n).rev() {
        let mut s = tmp[i];
        for k in i + 1..n {
            s -= lu[i * n + k] * tmp[k];
        }
        tmp[i] = s / lu[i * n + i];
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
