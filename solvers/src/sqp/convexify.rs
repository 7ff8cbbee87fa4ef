//! Making the QP's `B` positive definite without spoiling the Newton step.
//!
//! At a KKT point that satisfies the second-order sufficient conditions, the
//! Lagrangian Hessian `H` is positive definite only on the null space of the
//! active constraints' gradients `A` (equalities, active inequalities,
//! active bounds). By Finsler's lemma `H + ρAᵀA` is then positive definite
//! for `ρ` large enough, and — because the QP holds `A d` fixed on its
//! active set (`J_c d = −c`, `J_a d = −g_a`, `d_j = bound − w_j`) — adding
//! `½ρ‖Ad‖²` to the QP's objective adds a constant: the step stays the
//! exact-Hessian SQP step, whose local convergence is quadratic. Its
//! multipliers are the QP's less `ρ` times the rows' values
//! (`QpStep::remove_augmentation`): left as they were, they would carry
//! an error `ρc` that grows with `ρ`. When no
//! `ρ` of the sequence works (far from a solution, or a wrong active-set
//! guess) the step must change: the SQP then asks the problem for its
//! element-wise convexification `C` (`LagrangianHessian::convex_hessian_values`)
//! and passes blends `H + t(C − H)`, `t` increasing, through here again
//! until one needs no shift; a shift `δI` is the fallback (and the whole of
//! it with `convexification = "shift"`).

use crate::symmetric::Symmetric;

/// What [`convexify`] did to `B`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Modification {
    /// `H` was positive definite.
    None,
    /// `H + ρAᵀA` (ρ relative to `max|H_ii| / max|(AᵀA)_ii|`).
    Augmented { rho: f64 },
    /// `H + ρAᵀA + δI` (δ relative to `max|H_ii|`).
    Shifted { rho: f64, delta: f64 },
    /// `H + t(C − H)` (+ `ρAᵀA`), `C` the problem's element-wise
    /// convexification of `H` (`LagrangianHessian::convex_hessian_values`),
    /// `t = blend ∈ (0, 1]`.
    ElementWise { blend: f64 },
}

/// What [`convexify`] made of `B`, and the absolute weight `ρ_abs` of `AᵀA`
/// in it (`ρ` times the diagonals' ratio; 0 when `AᵀA` was not added),
/// which the QP's multipliers need (`QpStep::remove_augmentation`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convexified {
    pub modification: Modification,
    pub gram_weight: f64,
}

/// Makes `b = H` positive definite as `H + ρG + δI` with `g = G = AᵀA`
/// (the same storage as `b`), trying `ρ` before `δ` (`δ` only if
/// `may_shift`); `trial` is scratch of that storage. `None`, with `b`
/// untouched, if no `ρ` works and shifting is not allowed, or if even the
/// largest shift fails (a non-finite `H`).
pub fn convexify(
    b: &mut Symmetric,
    g: &Symmetric,
    trial: &mut Symmetric,
    may_shift: bool,
) -> Option<Convexified> {
    let h_scale = b.max_diagonal(|_| true, 1.0);
    let g_scale = g.max_diagonal(|_| true, 0.0);
    let ratio = if g_scale > 0.0 {
        h_scale / g_scale
    } else {
        0.0
    };
    let mut try_with = |rho: f64, delta: f64, b: &mut Symmetric| {
        trial.combine(b, rho * ratio, g, delta * h_scale);
        let ok = trial.factor();
        if ok {
            b.values.copy_from_slice(&trial.values);
        }
        ok
    };
    let done = |modification, rho: f64| Convexified {
        modification,
        gram_weight: rho * ratio,
    };
    if try_with(0.0, 0.0, b) {
        return Some(done(Modification::None, 0.0));
    }
    // Up to 1e8: with the multipliers corrected, a large ρ costs the step
    // nothing. At 1e4 at most, the arm at N = 1000 (multiple shooting) found
    // none near its solution and took 145 iterations on blends, which
    // converge linearly; with 1e6 and 1e8 it takes 18.
    let rhos: &[f64] = if ratio > 0.0 {
        &[1e-2, 1.0, 1e2, 1e4, 1e6, 1e8]
    } else {
        &[]
    };
    for &rho in rhos {
        if try_with(rho, 0.0, b) {
            return Some(done(Modification::Augmented { rho }, rho));
        }
    }
    if !may_shift {
        return None;
    }
    let rho = rhos.last().copied().unwrap_or(0.0);
    // The smallest shift of a grid three per decade apart (a shift larger
    // than needed slows the convergence; the attempts are cheap). A
    // Hessian that is exactly zero (a start on a flat point of the
    // Lagrangian) has no scale for a shift: the least one that factors
    // would be the grid's 1e-8, and the step ∇f/1e-8; it gets the
    // identity instead, the first matrix of a quasi-Newton method.
    let first = if b.values.iter().all(|&v| v == 0.0) {
        0
    } else {
        -24
    };
    for k in first..=6 {
        let delta = 10f64.powf(k as f64 / 3.0);
        if try_with(rho, delta, b) {
            return Some(done(Modification::Shifted { rho, delta }, rho));
        }
    }
    // The grid's shifts are relative to the largest diagonal entry; large
    // multipliers on bilinear rows put the curvature off the diagonal
    // (HS108 after a step to a very infeasible point: multipliers of 5e5
    // on `x₃x₉ ≥ 0` and `−x₅x₉ ≥ 0`, diagonal entries of 35), and none
    // sufficed. Twice Gershgorin's bound always does, for a finite `H`.
    trial.combine(b, rho * ratio, g, 0.0);
    let bound = trial.gershgorin();
    if !(bound.is_finite() && bound > 0.0) {
        return None;
    }
    trial.shift(2.0 * bound);
    if !trial.factor() {
        return None;
    }
    b.values.copy_from_slice(&trial.values);
    let delta = 2.0 * bound / h_scale;
    Some(done(Modification::Shifted { rho, delta }, rho))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_hessian_indefinite_off_the_constraint_null_space_is_augmented_not_shifted() {
        // H = diag(1, −1), the constraint x₂ = 0: A = (0 1). H is positive
        // on the null space (x₁ axis); H + ρAᵀA is positive definite for ρ > 1.
        for sparse in [false, true] {
            let make = |d0: f64, d1: f64| {
                let mut m = if sparse {
                    Symmetric::sparse(2, []).unwrap()
                } else {
                    Symmetric::dense(2)
                };
                m.add(0, 0, d0).unwrap();
                m.add(1, 1, d1).unwrap();
                m
            };
            let g = make(0.0, 1.0);
            let mut s = make(0.0, 0.0);
            let mut b = make(1.0, -1.0);
            let m = convexify(&mut b, &g, &mut s, true).unwrap();
            assert_eq!(m.modification, Modification::Augmented { rho: 1e2 });
            // ρ relative to max|H_ii| / max|(AᵀA)_ii| = 1.
            assert_eq!(m.gram_weight, 1e2);
            assert_eq!(b.diagonal(0), 1.0, "the null-space curvature is untouched");
            // Indefinite on the null space: only a shift helps, and without
            // leave to shift there is none, `b` untouched.
            let mut b = make(-1.0, 1.0);
            assert!(convexify(&mut b, &g, &mut s, false).is_none());
            assert_eq!((b.diagonal(0), b.diagonal(1)), (-1.0, 1.0));
            let m = convexify(&mut b, &g, &mut s, true).unwrap().modification;
            assert!(matches!(m, Modification::Shifted { .. }), "{m:?}");
            let mut b = make(2.0, 3.0);
            let m = convexify(&mut b, &g, &mut s, true).unwrap();
            assert_eq!((m.modification, m.gram_weight), (Modification::None, 0.0));
        }
    }

    /// Curvature off the diagonal: `H = [[1, 1e6], [1e6, 1]]` (eigenvalues
    /// 1 ± 1e6) is not made positive definite by any shift of the grid,
    /// which ends at 100 times the largest diagonal entry; Gershgorin's
    /// bound (1e6 + 1) gives one, in either storage.
    #[test]
    fn curvature_off_the_diagonal_is_shifted_by_gershgorins_bound() {
        for sparse in [false, true] {
            let mut b = if sparse {
                Symmetric::sparse(2, [(1, 0)]).unwrap()
            } else {
                Symmetric::dense(2)
            };
            b.add(0, 0, 1.0).unwrap();
            b.add(1, 1, 1.0).unwrap();
            b.add(1, 0, 1e6).unwrap();
            assert_eq!(b.gershgorin(), 1e6 + 1.0);
            let (g, mut s) = (b.clone(), b.clone());
            let mut g = g;
            g.fill_zero();
            let m = convexify(&mut b, &g, &mut s, true).unwrap();
            let Modification::Shifted { delta, .. } = m.modification else {
                panic!("{m:?}")
            };
            assert_eq!(delta, 2.0 * (1e6 + 1.0));
            assert_eq!(b.diagonal(0), 1.0 + 2.0 * (1e6 + 1.0));
        }
    }
}
