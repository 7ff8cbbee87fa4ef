//! The Rosenbrock function with an active bound:
//! `min 100 (x2 − x1²)² + (1 − x1)²` s.t. `−1.5 ≤ x1 ≤ 0.5`, `x2 ∈ [−1, 2]`.
//! At `x* = (0.5, 0.25)` the upper bound on `x1` is active with
//! `∂f/∂x1 = −2(1 − 0.5) = −1`, hence `z_hi,1 = 1`; `f* = 0.25`.

use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::result::Multipliers;

use super::Reference;

/// Bound-constrained Rosenbrock.
pub struct BoundedRosenbrock {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl BoundedRosenbrock {
    pub fn new() -> Self {
        Self {
            lo: [-1.5, -1.0],
            hi: [0.5, 2.0],
        }
    }
}

impl Default for BoundedRosenbrock {
    fn default() -> Self {
        Self::new()
    }
}

impl Nlp for BoundedRosenbrock {
    bounds_only!(2);
    fn initial_point(&self) -> Vec<f64> {
        vec![-1.2, 1.0]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(100.0 * (x[1] - x[0] * x[0]).powi(2) + (1.0 - x[0]).powi(2))
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
        g[1] = 200.0 * (x[1] - x[0] * x[0]);
        Ok(())
    }
}

impl Reference for BoundedRosenbrock {
    fn name(&self) -> &'static str {
        "bounded_rosenbrock"
    }
    fn nlp(&self) -> &dyn Nlp {
        self
    }
    fn solution(&self) -> Vec<f64> {
        vec![0.5, 0.25]
    }
    fn multipliers(&self) -> Multipliers {
        let mut m = Multipliers::zeros(2, 0, 0);
        m.z_hi[0] = 1.0;
        m
    }
    fn optimal_objective(&self) -> f64 {
        0.25
    }
}
