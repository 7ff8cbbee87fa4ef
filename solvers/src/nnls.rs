//! Least squares with sign constraints on some unknowns (Lawson & Hanson,
//! *Solving Least Squares Problems*, 1974, ch. 23):
//!
//! ```text
//!     min ‖E u − f‖₂   subject to   u_j ≥ 0 for every constrained j,
//! ```
//!
//! by the active-set method: the unknowns in the passive set `P` are
//! solved for by unconstrained least squares, a constrained one enters `P`
//! while the residual's correlation `Eᵀ(f − E u)` with it is positive, and
//! one whose least-squares value turns nonpositive leaves it along the
//! segment that keeps every other unknown feasible. The unconstrained
//! unknowns are in `P` from the start and never leave.
//!
//! Dense, for the few dozen unknowns of a multiplier estimate at a
//! degenerate point (where the constraints' gradients are linearly
//! dependent and the multipliers form a polytope: plain least squares
//! then picks a point of the affine hull that can have negative entries,
//! while a nonnegative one exists).

use crate::dense::dot;

/// The solution `u` of the problem above; `e` is column-major (`cols`
/// columns of `rows` entries), `constrained[j]` says whether `u_j ≥ 0`.
/// `None` if a least-squares subproblem cannot be solved (non-finite
/// data) or the method does not settle within its iteration limit.
pub fn solve(e: &[f64], rows: usize, constrained: &[bool], f: &[f64]) -> Option<Vec<f64>> {
    let cols = constrained.len();
    debug_assert_eq!(e.len(), rows * cols);
    debug_assert_eq!(f.len(), rows);
    let col = |j: usize| &e[j * rows..(j + 1) * rows];
    let scale = (0..cols)
        .map(|j| dot(col(j), col(j)))
        .fold(0.0f64, f64::max)
        .max(f64::MIN_POSITIVE);
    // The correlation below which an unknown does not enter: rounding
    // in `Eᵀ(f − E u)`.
    let tol = 1e-12 * scale.sqrt() * dot(f, f).sqrt().max(1.0);
    let mut passive: Vec<bool> = constrained.iter().map(|&c| !c).collect();
    let mut u = vec![0.0; cols];
    if passive.iter().any(|&p| p) {
        u = least_squares(e, rows, &passive, f, scale)?;
    }
    let mut residual = vec![0.0; rows];
    for _ in 0..3 * cols + 3 {
        residual.copy_from_slice(f);
        for (j, &uj) in u.iter().enumerate() {
            if uj != 0.0 {
                for (r, &v) in residual.iter_mut().zip(col(j)) {
                    *r -= v * uj;
                }
            }
        }
        let entering = (0..cols)
            .filter(|&j| !passive[j])
            .map(|j| (j, dot(col(j), &residual)))
            .filter(|&(_, w)| w > tol)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((t, _)) = entering else {
            return Some(u);
        };
        passive[t] = true;
        // Inner loop: back along the segment while an entry turns
        // nonpositive.
        loop {
            let z = least_squares(e, rows, &passive, f, scale)?;
            let blocking = (0..cols)
                .filter(|&j| passive[j] && constrained[j] && z[j] <= 0.0)
                .map(|j| (j, u[j] / (u[j] - z[j])))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((_, alpha)) = blocking else {
                u = z;
                break;
            };
            for j in 0..cols {
                if passive[j] {
                    u[j] += alpha * (z[j] - u[j]);
                }
            }
            for j in 0..cols {
                if passive[j] && constrained[j] && u[j] <= 1e-14 * (1.0 + z[j].abs()) {
                    passive[j] = false;
                    u[j] = 0.0;
                }
            }
        }
    }
    None
}

/// The least-squares solution over the unknowns in `passive` (zero
/// elsewhere), by Householder QR of their columns. Not by the normal
/// equations: at a degenerate point the columns are nearly dependent, the
/// normal equations square their condition number, and the ridge that
/// would keep them factorable damps exactly the directions the solution
/// needs. A column whose diagonal in `R` falls below `1e-13` of the
/// largest column norm depends on the ones before it and gets zero.
fn least_squares(
    e: &[f64],
    rows: usize,
    passive: &[bool],
    f: &[f64],
    scale: f64,
) -> Option<Vec<f64>> {
    let idx: Vec<usize> = (0..passive.len()).filter(|&j| passive[j]).collect();
    let k = idx.len();
    let mut a: Vec<f64> = idx
        .iter()
        .flat_map(|&j| e[j * rows..(j + 1) * rows].iter().copied())
        .collect();
    let mut b = f.to_vec();
    let tiny = 1e-13 * scale.sqrt();
    let mut rank_ok = vec![true; k];
    for c in 0..k.min(rows) {
        let (done, rest) = a.split_at_mut((c + 1) * rows);
        let col = &mut done[c * rows..];
        let norm = dot(&col[c..], &col[c..]).sqrt();
        if norm <= tiny {
            rank_ok[c] = false;
            continue;
        }
        // v = x + sign(x₀)‖x‖e₀, H = I − 2vvᵀ/vᵀv; R_cc = −sign(x₀)‖x‖.
        let alpha = if col[c] >= 0.0 { -norm } else { norm };
        col[c] -= alpha;
        let vtv = dot(&col[c..], &col[c..]);
        let apply = |x: &mut [f64]| {
            let s = 2.0 * dot(&col[c..], &x[c..]) / vtv;
            for (xi, vi) in x[c..].iter_mut().zip(&col[c..]) {
                *xi -= s * vi;
            }
        };
        for other in rest.chunks_exact_mut(rows) {
            apply(other);
        }
        apply(&mut b);
        // Store R's diagonal where v began (v itself is no longer needed).
        col[c] = alpha;
    }
    for c in rows..k {
        rank_ok[c] = false;
    }
    let mut z = vec![0.0; k];
    for c in (0..k).rev() {
        if !rank_ok[c] {
            continue;
        }
        let mut v = b[c];
        for q in c + 1..k {
            v -= a[q * rows + c] * z[q];
        }
        z[c] = v / a[c * rows + c];
    }
    let mut u = vec![0.0; passive.len()];
    for (p, &i) in idx.iter().enumerate() {
        u[i] = z[p];
    }
    u.iter().all(|v| v.is_finite()).then_some(u)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residual_norm(e: &[f64], rows: usize, u: &[f64], f: &[f64]) -> f64 {
        let mut r = f.to_vec();
        for (j, &uj) in u.iter().enumerate() {
            for i in 0..rows {
                r[i] -= e[j * rows + i] * uj;
            }
        }
        dot(&r, &r).sqrt()
    }

    /// Lawson & Hanson's optimality conditions at the returned `u`:
    /// feasible, the residual's correlation zero on the passive unknowns
    /// and nonpositive on the constrained ones at zero.
    fn assert_optimal(e: &[f64], rows: usize, constrained: &[bool], f: &[f64], u: &[f64]) {
        let mut r = f.to_vec();
        for (j, &uj) in u.iter().enumerate() {
            for i in 0..rows {
                r[i] -= e[j * rows + i] * uj;
            }
        }
        for (j, &c) in constrained.iter().enumerate() {
            let w = dot(&e[j * rows..(j + 1) * rows], &r);
            if c {
                assert!(u[j] >= 0.0, "u = {u:?}");
            }
            if !c || u[j] > 0.0 {
                assert!(w.abs() < 1e-9, "correlation {w} of unknown {j}, u = {u:?}");
            } else {
                assert!(
                    w < 1e-9,
                    "correlation {w} of unknown {j} at zero, u = {u:?}"
                );
            }
        }
    }

    /// An unconstrained minimizer with a negative entry: the constrained
    /// one is at zero there and the others re-solved, and it satisfies the
    /// optimality conditions.
    #[test]
    fn a_negative_least_squares_entry_is_held_at_zero() {
        // E = I (3 × 3), f = (1, −2, 3): u = (1, 0, 3).
        let e = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let f = [1.0, -2.0, 3.0];
        let c = [true; 3];
        let u = solve(&e, 3, &c, &f).unwrap();
        assert_eq!(u[1], 0.0);
        assert!(
            (u[0] - 1.0).abs() < 1e-12 && (u[2] - 3.0).abs() < 1e-12,
            "{u:?}"
        );
        // The same entry unconstrained goes negative.
        let u = solve(&e, 3, &[true, false, true], &f).unwrap();
        assert!((u[1] + 2.0).abs() < 1e-12, "{u:?}");
    }

    /// Linearly dependent columns (a degenerate vertex's multipliers): the
    /// residual can be made zero with nonnegative entries, though plain
    /// least squares (the least-norm solution) has a negative one.
    #[test]
    fn dependent_columns_admit_a_nonnegative_exact_solution() {
        // Columns a = (1, 0), b = (0, 1), c = a + b; f = (3, 1) = 3a + b
        // = 2a + c = …
        let e = [1.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let f = [3.0, 1.0];
        let u = solve(&e, 2, &[true; 3], &f).unwrap();
        assert!(u.iter().all(|&v| v >= 0.0), "{u:?}");
        assert!(residual_norm(&e, 2, &u, &f) < 1e-10, "{u:?}");
        // Where f lies outside the cone, the residual is the distance to it
        // and the conditions hold.
        let f = [-1.0, 2.0];
        let u = solve(&e, 2, &[true; 3], &f).unwrap();
        assert_optimal(&e, 2, &[true; 3], &f, &u);
        assert!((residual_norm(&e, 2, &u, &f) - 1.0).abs() < 1e-10, "{u:?}");
    }

    /// Random problems with mixed constraints: the conditions hold.
    #[test]
    fn random_problems_satisfy_the_optimality_conditions() {
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..200 {
            let (rows, cols) = (6, 5);
            let e: Vec<f64> = (0..rows * cols).map(|_| next()).collect();
            let f: Vec<f64> = (0..rows).map(|_| next()).collect();
            let c: Vec<bool> = (0..cols).map(|_| next() > -0.6).collect();
            let u = solve(&e, rows, &c, &f).unwrap();
            assert_optimal(&e, rows, &c, &f, &u);
        }
    }
}
