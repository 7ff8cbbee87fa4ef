//! Two small quadratic programs solved analytically:
//! `min ½‖x − a‖²` with `a = (0.5, 0, 1)`.
//!
//! * [`EqualityQp`]: s.t. `x1 + x2 + x3 = 1`. Then `x = a − λ·1` with
//!   `λ = (Σa − 1)/3 = 1/6`: `x* = (1/3, −1/6, 5/6)`, `f* = 1/24`.
//! * [`MixedQp`]: adds `g = −x2 ≤ 0` and the bound `x3 ≤ 0.7`. Both are
//!   active: `x* = (0.3, 0, 0.7)`, `λ = 0.2`, `μ = 0.2`, `z_hi,3 = 0.1`,
//!   `f* = 0.065`.

use crate::error::EvalError;
use crate::nlp::{JacobianStructure, Nlp, NlpDims};
use crate::result::Multipliers;
use crate::sparse::SparsityPattern;

use super::Reference;

const A: [f64; 3] = [0.5, 0.0, 1.0];

/// The quadratic program with or without its inequality and bound.
struct Qp {
    with_inequality: bool,
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Qp {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 3,
            n_eq: 1,
            n_ineq: usize::from(self.with_inequality),
        }
    }
    fn objective(&self, x: &[f64]) -> f64 {
        0.5 * x.iter().zip(A).map(|(x, a)| (x - a) * (x - a)).sum::<f64>()
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        for j in 0..3 {
            g[j] = x[j] - A[j];
        }
    }
    fn constraints(&self, x: &[f64], c: &mut [f64], g: &mut [f64]) {
        c[0] = x[0] + x[1] + x[2] - 1.0;
        if self.with_inequality {
            g[0] = -x[1];
        }
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        let mut ineq = SparsityPattern::new(self.dims().n_ineq, 3);
        if self.with_inequality {
            ineq.push(0, 1);
        }
        JacobianStructure {
            eq: SparsityPattern::dense(1, 3),
            ineq,
        }
    }
    fn jacobian_values(&self, jc: &mut [f64], jg: &mut [f64]) {
        jc.fill(1.0);
        if self.with_inequality {
            jg[0] = -1.0;
        }
    }
}

macro_rules! qp_nlp {
    ($ty:ident) => {
        impl Nlp for $ty {
            fn dims(&self) -> NlpDims {
                self.0.dims()
            }
            fn lower_bounds(&self) -> &[f64] {
                &self.0.lo
            }
            fn upper_bounds(&self) -> &[f64] {
                &self.0.hi
            }
            fn initial_point(&self) -> Vec<f64> {
                vec![0.0; 3]
            }
            fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
                Ok(self.0.objective(x))
            }
            fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
                self.0.gradient(x, g);
                Ok(())
            }
            fn constraints(
                &self,
                x: &[f64],
                c: &mut [f64],
                g: &mut [f64],
            ) -> Result<(), EvalError> {
                self.0.constraints(x, c, g);
                Ok(())
            }
            fn jacobian_structure(&self) -> JacobianStructure {
                self.0.jacobian_structure()
            }
            fn jacobian_values(
                &self,
                _x: &[f64],
                jc: &mut [f64],
                jg: &mut [f64],
            ) -> Result<(), EvalError> {
                self.0.jacobian_values(jc, jg);
                Ok(())
            }
        }
    };
}

/// `min ½‖x − a‖²` s.t. `x1 + x2 + x3 = 1`.
pub struct EqualityQp(Qp);

impl EqualityQp {
    pub fn new() -> Self {
        Self(Qp {
            with_inequality: false,
            lo: [f64::NEG_INFINITY; 3],
            hi: [f64::INFINITY; 3],
        })
    }
}

impl Default for EqualityQp {
    fn default() -> Self {
        Self::new()
    }
}

/// `min ½‖x − a‖²` s.t. `x1 + x2 + x3 = 1`, `−x2 ≤ 0`, `x3 ≤ 0.7`.
pub struct MixedQp(Qp);

impl MixedQp {
    pub fn new() -> Self {
        Self(Qp {
            with_inequality: true,
            lo: [f64::NEG_INFINITY; 3],
            hi: [f64::INFINITY, f64::INFINITY, 0.7],
        })
    }
}

impl Default for MixedQp {
    fn default() -> Self {
        Self::new()
    }
}

qp_nlp!(EqualityQp);
qp_nlp!(MixedQp);

impl Reference for EqualityQp {
    fn name(&self) -> &'static str {
        "equality_qp"
    }
    fn nlp(&self) -> &dyn Nlp {
        self
    }
    fn solution(&self) -> Vec<f64> {
        vec![1.0 / 3.0, -1.0 / 6.0, 5.0 / 6.0]
    }
    fn multipliers(&self) -> Multipliers {
        let mut m = Multipliers::zeros(3, 1, 0);
        m.lambda[0] = 1.0 / 6.0;
        m
    }
    fn optimal_objective(&self) -> f64 {
        1.0 / 24.0
    }
}

impl Reference for MixedQp {
    fn name(&self) -> &'static str {
        "mixed_qp"
    }
    fn nlp(&self) -> &dyn Nlp {
        self
    }
    fn solution(&self) -> Vec<f64> {
        vec![0.3, 0.0, 0.7]
    }
    fn multipliers(&self) -> Multipliers {
        let mut m = Multipliers::zeros(3, 1, 1);
        m.lambda[0] = 0.2;
        m.mu[0] = 0.2;
        m.z_hi[2] = 0.1;
        m
    }
    fn optimal_objective(&self) -> f64 {
        0.065
    }
}
