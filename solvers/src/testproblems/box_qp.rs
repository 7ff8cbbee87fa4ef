//! A coupled quadratic on a box, started on a bound where the gradient
//! points into the box but the Newton direction points out:
//! `min ½xᵀHx + bᵀx` with `H = [[2, 1.9], [1.9, 2]]`, `b = (−2, −3)`,
//! `0 ≤ x ≤ 10`, from `x₀ = (0, 1)`. There `∇f = (−0.1, −1)` while
//! `−H⁻¹∇f ≈ (−4.36, 4.64)`. The unconstrained minimizer `−H⁻¹b ≈
//! (−4.36, 5.64)` lies outside the box; at `x* = (0, 1.5)` the lower bound
//! on `x₁` is active with `∂f/∂x₁ = 1.9·1.5 − 2 = 0.85 = z_lo,1`;
//! `f* = −2.25`.

use crate::error::EvalError;
use crate::nlp::{LagrangianHessian, Nlp};
use crate::result::Multipliers;
use crate::sparse::SparsityPattern;

use super::Reference;

const H: [[f64; 2]; 2] = [[2.0, 1.9], [1.9, 2.0]];
const B: [f64; 2] = [-2.0, -3.0];

/// The coupled box-constrained quadratic.
pub struct BoxQp {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl BoxQp {
    pub fn new() -> Self {
        Self {
            lo: [0.0; 2],
            hi: [10.0; 2],
        }
    }

    /// The same quadratic on the box `[lo, hi]` (its [`Reference`]
    /// solution stays the default box's): on `[−10, 10]²` the unconstrained
    /// minimizer `(−4.36, 5.64)` is inside.
    pub fn with_box(lo: [f64; 2], hi: [f64; 2]) -> Self {
        Self { lo, hi }
    }
}

impl Default for BoxQp {
    fn default() -> Self {
        Self::new()
    }
}

impl Nlp for BoxQp {
    bounds_only!(2);
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0, 1.0]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        let mut f = 0.0;
        for i in 0..2 {
            f += B[i] * x[i];
            for j in 0..2 {
                f += 0.5 * x[i] * H[i][j] * x[j];
            }
        }
        Ok(f)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        for i in 0..2 {
            g[i] = B[i] + H[i][0] * x[0] + H[i][1] * x[1];
        }
        Ok(())
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        Some(self)
    }
}

/// `σH`, lower triangle, row-major.
impl LagrangianHessian for BoxQp {
    fn hessian_structure(&self) -> SparsityPattern {
        let mut p = SparsityPattern::new(2, 2);
        for (r, c) in [(0, 0), (1, 0), (1, 1)] {
            p.push(r, c);
        }
        p
    }
    fn hessian_values(
        &self,
        _x: &[f64],
        sigma: f64,
        _lambda: &[f64],
        _mu: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values[0] = sigma * H[0][0];
        values[1] = sigma * H[1][0];
        values[2] = sigma * H[1][1];
        Ok(())
    }
}

impl Reference for BoxQp {
    fn name(&self) -> &'static str {
        "box_qp"
    }
    fn nlp(&self) -> &dyn Nlp {
        self
    }
    fn solution(&self) -> Vec<f64> {
        vec![0.0, 1.5]
    }
    fn multipliers(&self) -> Multipliers {
        let mut m = Multipliers::zeros(2, 0, 0);
        m.z_lo[0] = 0.85;
        m
    }
    fn optimal_objective(&self) -> f64 {
        -2.25
    }
}
