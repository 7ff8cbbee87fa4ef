//! What both transcriptions compute the same way from the steps' local
//! outputs `y_k` and derivatives `∂y_k/∂z_k`: the objective, the row
//! values, the weights of the outputs in `σf + λᵀc + μᵀg`, and the local
//! gradient `(∂y_k/∂z_k)ᵀ ω_k`.

use trajbench_solvers::error::{check_finite, check_len};
use trajbench_solvers::{EvalError, Quantity};

use super::rows::{Row, Rows, Source};
use super::step::Outputs;
use crate::robot::Robot;

/// For each step, the rows fed by its outputs: `(output, is_eq, row)`.
pub(super) fn step_rows(rows: &Rows, steps: usize) -> Vec<Vec<(usize, bool, usize)>> {
    let mut out = vec![Vec::new(); steps];
    for (is_eq, list) in [(true, &rows.eq), (false, &rows.ineq)] {
        for (r, row) in list.iter().enumerate() {
            if let Source::Local { step, output } = row.source {
                out[step].push((output, is_eq, r));
            }
        }
    }
    out
}

/// `f = Σ_k E_k` from the outputs `y` (`m` per step).
pub(super) fn objective(y: &[f64], m: usize, steps: usize) -> Result<f64, EvalError> {
    let f: f64 = (0..steps).map(|k| y[k * m + Outputs::COST]).sum();
    // Finite stage costs can still sum to ∞ (absurd weights).
    check_finite(Quantity::Objective, &[f])?;
    Ok(f)
}

/// Whether every equality of `rows` reads an output that follows from its
/// step's end state alone ([`Outputs::is_end_state`]): then
/// `Nlp::equality_constraints` needs no inverse dynamics.
pub(super) fn equalities_from_end_states(rows: &Rows, outputs: Outputs) -> bool {
    rows.eq.iter().all(|row| match row.source {
        Source::Local { output, .. } => outputs.is_end_state(output),
        Source::TotalTime => false,
    })
}

/// `c` from end states alone (rows [`equalities_from_end_states`] accepts):
/// row `r` reads its output from `end_state(step)`, the state `x_{k+1}`
/// of its step, and `value(r, y)` scales it.
pub(super) fn equalities_at_end_states<'a>(
    rows: &Rows,
    outputs: Outputs,
    robot: &Robot,
    c: &mut [f64],
    end_state: impl Fn(usize) -> &'a [f64],
    value: impl Fn(&Row, f64) -> f64,
) -> Result<(), EvalError> {
    check_len(Quantity::Equalities, rows.eq.len(), c.len())?;
    for (row, ci) in rows.eq.iter().zip(c.iter_mut()) {
        let Source::Local { step, output } = row.source else {
            unreachable!("checked by equalities_from_end_states");
        };
        *ci = value(row, outputs.from_end_state(output, end_state(step), robot));
    }
    check_finite(Quantity::Equalities, c)
}

/// `c` and `g`, each row's value given by `value`.
pub(super) fn constraints(
    rows: &Rows,
    c: &mut [f64],
    g: &mut [f64],
    value: impl Fn(&Row) -> f64,
) -> Result<(), EvalError> {
    check_len(Quantity::Equalities, rows.eq.len(), c.len())?;
    check_len(Quantity::Inequalities, rows.ineq.len(), g.len())?;
    for (list, out, quantity) in [
        (&rows.eq, c, Quantity::Equalities),
        (&rows.ineq, g, Quantity::Inequalities),
    ] {
        for (row, o) in list.iter().zip(out.iter_mut()) {
            *o = value(row);
        }
        check_finite(quantity, out)?;
    }
    Ok(())
}

/// The weights `ω` of one step's outputs in `σf + λᵀc + μᵀg` from the
/// rows it feeds (`step_rows`, see [`step_rows`]).
pub(super) fn row_weights(
    rows: &Rows,
    step_rows: &[(usize, bool, usize)],
    sigma: f64,
    lambda: &[f64],
    mu: &[f64],
    omega: &mut [f64],
) {
    omega.fill(0.0);
    omega[Outputs::COST] = sigma;
    for &(o, is_eq, r) in step_rows {
        let (row, y) = if is_eq {
            (&rows.eq[r], lambda[r])
        } else {
            (&rows.ineq[r], mu[r])
        };
        omega[o] += y * row.slope();
    }
}

/// `gz = (∂y/∂z)ᵀ ω` from one step's local Jacobian `dyk` (row-major,
/// `gz.len()` inputs per output).
pub(super) fn local_gradient(omega: &[f64], dyk: &[f64], gz: &mut [f64]) {
    let ni = gz.len();
    gz.fill(0.0);
    for (o, &wo) in omega.iter().enumerate() {
        if wo != 0.0 {
            for (g, d) in gz.iter_mut().zip(&dyk[o * ni..(o + 1) * ni]) {
                *g += wo * d;
            }
        }
    }
}

/// `LagrangianHessian` for a transcription whose Lagrangian Hessian is a sum
/// of step Hessians: the type has `hessian_pattern()` and
/// `sum_local_hessians(w, σ, λ, μ, convex, values)`; the exact Hessian is
/// that sum, its element-wise convexification the same sum with each
/// step's eigenvalues mirrored ([`mirror_eigenvalues`]).
macro_rules! step_sum_hessian {
    ($t:ty) => {
        impl trajbench_solvers::LagrangianHessian for $t {
            fn hessian_structure(&self) -> trajbench_solvers::SparsityPattern {
                self.hessian_pattern()
            }

            fn hessian_values(
                &self,
                w: &[f64],
                sigma: f64,
                lambda: &[f64],
                mu: &[f64],
                values: &mut [f64],
            ) -> Result<(), trajbench_solvers::EvalError> {
                self.sum_local_hessians(w, sigma, lambda, mu, false, values)
            }

            fn convex_hessian_values(
                &self,
                w: &[f64],
                sigma: f64,
                lambda: &[f64],
                mu: &[f64],
                values: &mut [f64],
            ) -> Result<bool, trajbench_solvers::EvalError> {
                self.sum_local_hessians(w, sigma, lambda, mu, true, values)?;
                Ok(true)
            }
        }
    };
}
pub(super) use step_sum_hessian;

/// The smallest eigenvalue of a convexified local Hessian, relative to its
/// largest magnitude (keeps each block positive definite, not merely
/// semidefinite, without changing its scale).
const CONVEX_FLOOR: f64 = 1e-8;

/// Replaces the symmetric local Hessian `hk` (row-major, `ni × ni`) by
/// `V |Λ| Vᵀ`, its eigenvalues by their absolute values floored at
/// [`CONVEX_FLOOR`] of the largest (see `LagrangianHessian::convex_hessian_values`).
pub(super) fn mirror_eigenvalues(hk: &mut [f64], ni: usize) {
    let m = nalgebra::DMatrix::from_row_slice(ni, ni, hk);
    let eig = nalgebra::SymmetricEigen::new(m);
    let scale = eig.eigenvalues.amax();
    let floor = CONVEX_FLOOR * scale;
    let vals = eig.eigenvalues.map(|l| l.abs().max(floor));
    let v = &eig.eigenvectors;
    for a in 0..ni {
        for b in 0..ni {
            hk[a * ni + b] = (0..ni).map(|i| v[(a, i)] * vals[i] * v[(b, i)]).sum();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirroring_replaces_the_eigenvalues_by_their_magnitudes() {
        // [[0, 1], [1, 0]] has eigenvalues ±1 (vectors (1, ±1)/√2): |·| gives I.
        // Block-diagonal with a positive 2: that block is untouched.
        let mut h = vec![0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 2.0];
        mirror_eigenvalues(&mut h, 3);
        let want = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0];
        for (a, b) in h.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-14, "{h:?}");
        }
        // A singular positive semidefinite matrix gets the floor on its null
        // space: diag(4, 0) → diag(4, 4e-8).
        let mut h = vec![4.0, 0.0, 0.0, 0.0];
        mirror_eigenvalues(&mut h, 2);
        assert!((h[0] - 4.0).abs() <= 1e-14 && (h[3] - 4.0 * CONVEX_FLOOR).abs() <= 1e-20);
        assert!(h[1].abs() <= 1e-14 && h[2].abs() <= 1e-14);
        // A zero block stays zero.
        let mut h = vec![0.0; 4];
        mirror_eigenvalues(&mut h, 2);
        assert_eq!(h, vec![0.0; 4]);
    }
}
