//! Making the QP's `B` positive definite without spoiling the Newton step.
//!
//! At a KKT point that satisfies the second-order sufficient conditions, the
//! Lagrangian Hessian `H` is positive definite only on the null space of the
//! active constraints' gradients `A` (equalities, active inequalities,
//! active bounds). By Finsler's lemma `H + ρAᵀA` is then positive definite
//! for `ρ` large enough, and — because the QP holds `A d` fixed on its
//! active set (`J_c d = −c`, `J_a d = −g_a`, `d_j = bound − w_j`) — adding
//! `½ρ‖Ad‖²` to the QP's objective adds a constant: the step stays the
//! exact-Hessian SQP step, whose local convergence is quadratic. A shift
//! `δI` (which changes the step, and slows convergence to linear) is the
//! fallback when no `ρ` of the sequence works (far from a solution, or a
//! wrong active-set guess).

use crate::dense::cholesky_in_place;

/// What [`convexify`] did to `B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Modification {
    /// `H` was positive definite.
    None,
    /// `H + ρAᵀA` (ρ relative to `max|H_ii| / max|(AᵀA)_ii|`).
    Augmented { rho: f64 },
    /// `H + ρAᵀA + δI` (δ relative to `max|H_ii|`).
    Shifted { rho: f64, delta: f64 },
}

/// Makes `b = H` positive definite as `H + ρG + δI` with `g = G = AᵀA`
/// (dense, `n × n`), trying `ρ` before `δ`. `None` if even the largest
/// shift fails (a non-finite `H`).
pub fn convexify(b: &mut [f64], g: &[f64], n: usize, scratch: &mut [f64]) -> Option<Modification> {
    let h_scale = (0..n).map(|i| b[i * n + i].abs()).fold(1.0, f64::max);
    let g_scale = (0..n).map(|i| g[i * n + i]).fold(0.0, f64::max);
    let ratio = if g_scale > 0.0 {
        h_scale / g_scale
    } else {
        0.0
    };
    let try_with = |rho: f64, delta: f64, scratch: &mut [f64]| {
        for i in 0..n * n {
            scratch[i] = b[i] + rho * ratio * g[i];
        }
        for i in 0..n {
            scratch[i * n + i] += delta * h_scale;
        }
        cholesky_in_place(scratch, n)
    };
    let apply = |rho: f64, delta: f64, b: &mut [f64]| {
        for i in 0..n * n {
            b[i] += rho * ratio * g[i];
        }
        for i in 0..n {
            b[i * n + i] += delta * h_scale;
        }
    };
    if try_with(0.0, 0.0, scratch) {
        return Some(Modification::None);
    }
    let rhos: &[f64] = if ratio > 0.0 {
        &[1e-2, 1.0, 1e2, 1e4]
    } else {
        &[]
    };
    for &rho in rhos {
        if try_with(rho, 0.0, scratch) {
            apply(rho, 0.0, b);
            return Some(Modification::Augmented { rho });
        }
    }
    let rho = rhos.last().copied().unwrap_or(0.0);
    // The smallest shift of a grid three per decade apart (a shift larger
    // than needed slows the convergence; the attempts are cheap).
    for k in -24..=6 {
        let delta = 10f64.powf(k as f64 / 3.0);
        if try_with(rho, delta, scratch) {
            apply(rho, delta, b);
            return Some(Modification::Shifted { rho, delta });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hessian_indefinite_off_the_constraint_null_space_is_augmented_not_shifted() {
        // H = diag(1, −1), the constraint x₂ = 0: A = (0 1). H is positive
        // on the null space (x₁ axis); H + ρAᵀA is positive definite for ρ > 1.
        let mut b = vec![1.0, 0.0, 0.0, -1.0];
        let g = vec![0.0, 0.0, 0.0, 1.0];
        let mut s = vec![0.0; 4];
        let m = convexify(&mut b, &g, 2, &mut s).unwrap();
        assert_eq!(m, Modification::Augmented { rho: 1e2 });
        assert_eq!(b[0], 1.0, "the null-space curvature is untouched");
        // Indefinite on the null space: only a shift helps.
        let mut b = vec![-1.0, 0.0, 0.0, 1.0];
        let m = convexify(&mut b, &g, 2, &mut s).unwrap();
        assert!(matches!(m, Modification::Shifted { .. }), "{m:?}");
        let mut b = vec![2.0, 0.0, 0.0, 3.0];
        assert_eq!(convexify(&mut b, &g, 2, &mut s), Some(Modification::None));
    }
}
