//! The exact Lagrangian Hessian of the multiple-shooting transcription.
//! Each step's outputs depend on its own local input `z_k` only (a defect's
//! `x_{k+1}` term is linear), so
//!
//! ```text
//!     ∇²L = Σ_k E_kᵀ ∇²_z(ω_kᵀ y_k) E_k ,
//! ```
//!
//! `E_k` picking step k's variable columns: block diagonal, the blocks of
//! consecutive steps disjoint (on a uniform grid they share the one `h`).

use std::collections::BTreeMap;

use trajbench_solvers::error::{check_finite, check_len};
use trajbench_solvers::{EvalError, Quantity, SparsityPattern};

use crate::transcription::step_adjoint::HessianScratch;

use super::MultipleShooting;

/// The lower-triangle pattern and where each step's local entries go.
pub(super) struct HessianPlan {
    pattern: SparsityPattern,
    /// Per step: `(a, b, index)`, local inputs `a, b` whose entry is value `index`.
    entries: Vec<Vec<(usize, usize, usize)>>,
}

impl HessianPlan {
    /// From the variable local inputs of every step, `(input, column)`.
    pub(super) fn new(n_vars: usize, z_cols: &[Vec<(usize, usize)>]) -> Self {
        let mut index: BTreeMap<(usize, usize), usize> = BTreeMap::new();
        let mut order = Vec::new();
        let mut entries = Vec::with_capacity(z_cols.len());
        for cols in z_cols {
            let mut step = Vec::new();
            for &(a, ca) in cols {
                for &(b, cb) in cols {
                    if ca >= cb {
                        let next = order.len();
                        let idx = *index.entry((ca, cb)).or_insert_with(|| {
                            order.push((ca, cb));
                            next
                        });
                        step.push((a, b, idx));
                    }
                }
            }
            entries.push(step);
        }
        let mut pattern = SparsityPattern::new(n_vars, n_vars);
        for (r, c) in order {
            pattern.push(r, c);
        }
        Self { pattern, entries }
    }
}

pub(crate) struct HessianWorkspace {
    z: Vec<f64>,
    omega: Vec<f64>,
    step: HessianScratch,
    hk: Vec<f64>,
}

crate::transcription::shared::step_sum_hessian!(MultipleShooting);

impl MultipleShooting {
    /// The lower-triangle pattern of the Hessian.
    fn hessian_pattern(&self) -> SparsityPattern {
        self.hessian.pattern.clone()
    }

    /// `Σ_k E_kᵀ H_k E_k`, each `H_k` convexified when `convex`.
    fn sum_local_hessians(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        convex: bool,
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        check_len(Quantity::Hessian, self.hessian.pattern.nnz(), values.len())?;
        check_len(Quantity::Multipliers, self.rows.eq.len(), lambda.len())?;
        check_len(Quantity::Multipliers, self.rows.ineq.len(), mu.len())?;
        // The values check the point and the model's domain.
        drop(self.values(w)?);
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        let mut guard = self.hws.borrow_mut();
        let hs = guard.get_or_insert_with(|| HessianWorkspace {
            z: vec![0.0; ni],
            omega: vec![0.0; m],
            step: HessianScratch::new(self.layout.n),
            hk: vec![0.0; ni * ni],
        });
        let model = self.model();
        values.fill(0.0);
        for (k, entries) in self.hessian.entries.iter().enumerate() {
            self.step_weights(k, sigma, lambda, mu, &mut hs.omega);
            self.fill_z(&mut hs.z, w, k);
            model.weighted_hessian(&hs.z, &hs.omega, &mut hs.step, &mut hs.hk);
            if convex {
                crate::transcription::shared::mirror_eigenvalues(&mut hs.hk, ni);
            }
            for &(a, b, idx) in entries {
                values[idx] += hs.hk[a * ni + b];
            }
        }
        check_finite(Quantity::Hessian, values)
    }
}
