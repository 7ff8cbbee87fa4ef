//! The exact Lagrangian Hessian of the single-shooting transcription.
//!
//! With `L(w) = Σ_k ω̂_kᵀ y_k(z_k)` — the weights `ω̂_k` of step k's outputs
//! including the adjoint of its next state, as in the gradient — the
//! second-order chain rule gives
//!
//! ```text
//!     ∇²L = Σ_k S̃_kᵀ H_k S̃_k,   H_k = ∇²_z (ω̂_kᵀ y_k),   S̃_k = ∂z_k/∂w,
//! ```
//!
//! since the rollout's curvature enters through the adjoint weights on
//! `x_{k+1}`. `H_k` comes from `StepModel::weighted_hessian` (the step's
//! adjoint code in dual numbers). The Hessian of single shooting is dense;
//! its lower triangle is returned.

use trajbench_solvers::error::{check_finite, check_len};
use trajbench_solvers::{EvalError, Quantity, SparsityPattern};

use super::SingleShooting;
use crate::transcription::step_adjoint::HessianScratch;

/// The largest number of variables whose dense Hessian is formed.
pub const MAX_HESSIAN_VARS: usize = 5_000;

pub(crate) struct HessianWorkspace {
    /// `ω̂_k` of every step, `N × m`.
    omega: Vec<f64>,
    step: HessianScratch,
    /// `H_k`, `ni × ni`.
    hk: Vec<f64>,
    /// `S̃_k` on its columns, `ni × cols`, and `H_k S̃_k`.
    t: Vec<f64>,
    ht: Vec<f64>,
    /// The dense Hessian, `n_vars × n_vars`.
    acc: Vec<f64>,
}

crate::transcription::shared::step_sum_hessian!(SingleShooting);

impl SingleShooting {
    /// The lower-triangle pattern of the Hessian.
    fn hessian_pattern(&self) -> SparsityPattern {
        let nv = self.layout.n_vars();
        let mut p = SparsityPattern::new(nv, nv);
        for r in 0..nv {
            for c in 0..=r {
                p.push(r, c);
            }
        }
        p
    }

    /// `Σ_k S̃_kᵀ H_k S̃_k`, each `H_k` convexified when `convex`.
    fn sum_local_hessians(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        convex: bool,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let l = self.layout;
        let (n, nx, nv) = (l.n, 2 * l.n, l.n_vars());
        if nv > MAX_HESSIAN_VARS {
            return Err(EvalError::Model(format!(
                "the dense single-shooting Hessian of {nv} variables is above the limit of {MAX_HESSIAN_VARS}"
            )));
        }
        check_len(Quantity::Hessian, nv * (nv + 1) / 2, values.len())?;
        check_len(Quantity::Multipliers, self.rows.eq.len(), lambda.len())?;
        check_len(Quantity::Multipliers, self.rows.ineq.len(), mu.len())?;
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        let mut guard = self.derivatives(w)?;
        let ws = &mut *guard;
        let mut hguard = self.hws.borrow_mut();
        let hs = hguard.get_or_insert_with(|| HessianWorkspace {
            omega: vec![0.0; l.steps * m],
            step: HessianScratch::new(self.layout.n),
            hk: vec![0.0; ni * ni],
            t: vec![0.0; ni * nv],
            ht: vec![0.0; ni * nv],
            acc: vec![0.0; nv * nv],
        });

        // Backward: the weights ω̂_k, as in the gradient.
        ws.adj.fill(0.0);
        for k in (0..l.steps).rev() {
            let omega = &mut hs.omega[k * m..(k + 1) * m];
            self.step_weights(k, sigma, lambda, mu, &ws.adj, omega);
            let dyk = &ws.dy[k * m * ni..(k + 1) * m * ni];
            crate::transcription::shared::local_gradient(omega, dyk, &mut ws.gz);
            ws.adj.copy_from_slice(&ws.gz[..nx]);
        }

        // Forward: H += S̃_kᵀ H_k S̃_k.
        let model = self.model();
        hs.acc.fill(0.0);
        ws.s.fill(0.0);
        for k in 0..l.steps {
            self.fill_z(&mut ws.z, &ws.x, w, k);
            let omega = &hs.omega[k * m..(k + 1) * m];
            model.weighted_hessian(&ws.z, omega, &mut hs.step, &mut hs.hk);
            if convex {
                crate::transcription::shared::mirror_eigenvalues(&mut hs.hk, ni);
            }
            // Columns of S̃_k: the steps 0..=k (and the shared h).
            let cols = l.prefix_end(k + 1);
            let shared = l.shared_h();
            let nc = cols + usize::from(shared.is_some());
            let col = |c: usize| if c < cols { c } else { shared.unwrap_or(0) };
            // S_k depends on the columns of steps 0..k only (and the shared
            // h); its buffer's other columns are stale and must not be read.
            let pe = l.prefix_end(k);
            for i in 0..ni {
                for c in 0..nc {
                    let g = col(c);
                    let depends = c < pe || c >= cols;
                    hs.t[i * nc + c] = if i < nx && depends {
                        ws.s[i * nv + g]
                    } else {
                        0.0
                    };
                }
            }
            for j in 0..n {
                hs.t[(nx + j) * nc + l.v_col(k, j)] = 1.0;
            }
            let hc = if shared.is_some() { cols } else { l.h_col(k) };
            hs.t[3 * n * nc + hc] = 1.0;
            // H_k S̃_k, row by row as combinations of S̃_k's rows (contiguous).
            let (t, ht) = (&hs.t[..ni * nc], &mut hs.ht[..ni * nc]);
            ht.fill(0.0);
            for (i, ht_i) in ht.chunks_exact_mut(nc).enumerate() {
                for (j, t_j) in t.chunks_exact(nc).enumerate() {
                    let h = hs.hk[i * ni + j];
                    if h != 0.0 {
                        ht_i.iter_mut().zip(t_j).for_each(|(a, b)| *a += h * b);
                    }
                }
            }
            // The lower triangle of S̃_kᵀ (H_k S̃_k) = Σ_i t_iᵀ (H_k S̃_k)_i,
            // one row update per nonzero of S̃_k's row i (the rows of v_k,
            // h_k are unit vectors, and the current step's columns are zero
            // in the state rows). The shared h is the last variable: its row
            // takes every column, the others stop at the diagonal.
            for (t_i, ht_i) in t.chunks_exact(nc).zip(ht.chunks_exact(nc)) {
                for (c1, &a) in t_i.iter().enumerate() {
                    if a == 0.0 {
                        continue;
                    }
                    let g1 = col(c1);
                    let row = &mut hs.acc[g1 * nv..g1 * nv + nv];
                    let upto = if c1 < cols { c1 + 1 } else { cols };
                    row[..upto]
                        .iter_mut()
                        .zip(&ht_i[..upto])
                        .for_each(|(r, b)| *r += a * b);
                    if c1 >= cols {
                        row[g1] += a * ht_i[c1];
                    }
                }
            }
            let dyk = &ws.dy[k * m * ni..(k + 1) * m * ni];
            self.advance_sensitivity(k, dyk, &ws.s, &mut ws.s_next);
            std::mem::swap(&mut ws.s, &mut ws.s_next);
        }
        let mut idx = 0;
        for r in 0..nv {
            for c in 0..=r {
                values[idx] = hs.acc[r * nv + c];
                idx += 1;
            }
        }
        check_finite(Quantity::Hessian, values)
    }
}
