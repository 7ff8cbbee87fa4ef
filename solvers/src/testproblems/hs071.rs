//! Hock–Schittkowski problem 71 (the IPOPT tutorial problem):
//!
//! ```text
//! min x1 x4 (x1 + x2 + x3) + x3
//! s.t. x1 x2 x3 x4 ≥ 25,  x1² + x2² + x3² + x4² = 40,  1 ≤ x ≤ 5
//! ```
//!
//! with `f* = 17.0140173`. In this crate's form `c = Σx² − 40 = 0` and
//! `g = 25 − x1x2x3x4 ≤ 0`.

use crate::error::EvalError;
use crate::nlp::{JacobianStructure, LagrangianHessian, Nlp, NlpDims};
use crate::result::Multipliers;
use crate::sparse::SparsityPattern;

use super::Reference;

/// HS071.
pub struct Hs071 {
    lo: [f64; 4],
    hi: [f64; 4],
}

impl Hs071 {
    pub fn new() -> Self {
        Self {
            lo: [1.0; 4],
            hi: [5.0; 4],
        }
    }

    /// The same functions on the box `[lo, hi]` (its [`Reference`]
    /// solution stays the default box's): on `[1, 2]⁴`, where `x·x ≤ 16`,
    /// the equality `x·x = 40` cannot be met.
    pub fn with_box(lo: [f64; 4], hi: [f64; 4]) -> Self {
        Self { lo, hi }
    }
}

impl Default for Hs071 {
    fn default() -> Self {
        Self::new()
    }
}

impl Nlp for Hs071 {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 4,
            n_eq: 1,
            n_ineq: 1,
        }
    }
    fn lower_bounds(&self) -> &[f64] {
        &self.lo
    }
    fn upper_bounds(&self) -> &[f64] {
        &self.hi
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![1.0, 5.0, 5.0, 1.0]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        Ok(())
    }
    fn constraints(&self, x: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError> {
        c[0] = x.iter().map(|v| v * v).sum::<f64>() - 40.0;
        g[0] = 25.0 - x.iter().product::<f64>();
        Ok(())
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure {
            eq: SparsityPattern::dense(1, 4),
            ineq: SparsityPattern::dense(1, 4),
        }
    }
    fn jacobian_values(&self, x: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError> {
        for j in 0..4 {
            jc[j] = 2.0 * x[j];
            jg[j] = -(0..4).filter(|&i| i != j).map(|i| x[i]).product::<f64>();
        }
        Ok(())
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        Some(self)
    }
}

/// `σ∇²f + λ∇²c + μ∇²g`, lower triangle, row-major.
impl LagrangianHessian for Hs071 {
    fn hessian_structure(&self) -> SparsityPattern {
        SparsityPattern::lower_triangle(4)
    }
    fn hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        // f = x1 x4 (x1 + x2 + x3) + x3.
        let mut hf = [[0.0; 4]; 4];
        hf[0][0] = 2.0 * x[3];
        hf[1][0] = x[3];
        hf[2][0] = x[3];
        hf[3][0] = 2.0 * x[0] + x[1] + x[2];
        hf[3][1] = x[0];
        hf[3][2] = x[0];
        let mut k = 0;
        for i in 0..4 {
            for j in 0..=i {
                // c = Σ x² − 40: ∇²c = 2I. g = 25 − Π x: ∂²g/∂xi∂xj = −Π_{l≠i,j} x_l.
                let c = if i == j { 2.0 } else { 0.0 };
                let g = if i == j {
                    0.0
                } else {
                    -(0..4)
                        .filter(|&l| l != i && l != j)
                        .map(|l| x[l])
                        .product::<f64>()
                };
                values[k] = sigma * hf[i][j] + lambda[0] * c + mu[0] * g;
                k += 1;
            }
        }
        Ok(())
    }
}

impl Reference for Hs071 {
    fn name(&self) -> &'static str {
        "hs071"
    }
    fn nlp(&self) -> &dyn Nlp {
        self
    }
    fn solution(&self) -> Vec<f64> {
        vec![
            1.0,
            4.742999637264417,
            3.821149984184874,
            1.3794082931726723,
        ]
    }
    fn multipliers(&self) -> Multipliers {
        let mut m = Multipliers::zeros(4, 1, 1);
        m.lambda[0] = 0.16146856677050586;
        m.mu[0] = 0.5522936601207269;
        m.z_lo[0] = 1.0878712286669412;
        m
    }
    fn optimal_objective(&self) -> f64 {
        17.014017289156303
    }
}
