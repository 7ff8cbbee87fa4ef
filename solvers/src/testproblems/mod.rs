//! A bank of small NLPs with known solutions and multipliers (as Clarabel's
//! `tests/basic_qp.rs` or `argmin-testfunctions`), run against every backend
//! and used to test the KKT evaluator.

/// The `Nlp` methods of a problem on `n` variables with bounds (fields
/// `lo`, `hi`) and no constraint rows.
macro_rules! bounds_only {
    ($n:expr) => {
        fn dims(&self) -> $crate::nlp::NlpDims {
            $crate::nlp::NlpDims {
                n_vars: $n,
                n_eq: 0,
                n_ineq: 0,
            }
        }
        fn lower_bounds(&self) -> &[f64] {
            &self.lo
        }
        fn upper_bounds(&self) -> &[f64] {
            &self.hi
        }
        fn constraints(
            &self,
            _x: &[f64],
            _c: &mut [f64],
            _g: &mut [f64],
        ) -> Result<(), $crate::error::EvalError> {
            Ok(())
        }
        fn jacobian_structure(&self) -> $crate::nlp::JacobianStructure {
            $crate::nlp::JacobianStructure {
                eq: $crate::sparse::SparsityPattern::new(0, $n),
                ineq: $crate::sparse::SparsityPattern::new(0, $n),
            }
        }
        fn jacobian_values(
            &self,
            _x: &[f64],
            _jc: &mut [f64],
            _jg: &mut [f64],
        ) -> Result<(), $crate::error::EvalError> {
            Ok(())
        }
    };
}

pub mod auto;
mod box_qp;
pub mod classic;
mod hs071;
mod qp;
mod rosenbrock;

pub use box_qp::BoxQp;
pub use hs071::Hs071;
pub use qp::{EqualityQp, MixedQp};
pub use rosenbrock::BoundedRosenbrock;

use crate::nlp::Nlp;
use crate::result::Multipliers;

/// A reference problem: an NLP with its known optimum.
pub trait Reference: Nlp {
    fn name(&self) -> &'static str;
    fn nlp(&self) -> &dyn Nlp;
    /// The optimal point `w*`.
    fn solution(&self) -> Vec<f64>;
    /// The multipliers at `w*` (docs/formulation.md §2.5 convention).
    fn multipliers(&self) -> Multipliers;
    /// `f(w*)`.
    fn optimal_objective(&self) -> f64;
}

/// Every reference problem of the bank.
pub fn all() -> Vec<Box<dyn Reference>> {
    vec![
        Box::new(Hs071::new()),
        Box::new(EqualityQp::new()),
        Box::new(MixedQp::new()),
        Box::new(BoundedRosenbrock::new()),
        Box::new(BoxQp::new()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::derivative_check::{check_first_derivatives, check_hessian};

    #[test]
    fn reference_derivatives_agree_with_finite_differences() {
        for p in all() {
            for w in [p.initial_point(), p.solution()] {
                let r = check_first_derivatives(p.nlp(), &w, 1e-6).unwrap();
                assert!(r.max_rel_error() < 1e-6, "{}: {r:?}", p.name());
            }
        }
    }

    #[test]
    fn reference_hessians_agree_with_differences_of_the_gradient() {
        for p in all() {
            if p.nlp().hessian().is_none() {
                continue;
            }
            for w in [p.initial_point(), p.solution()] {
                let (e, at) = check_hessian(p.nlp(), &w, 1.3, &[0.7], &[0.4], 1e-6).unwrap();
                assert!(e < 1e-6, "{}: {e:.2e} at {at:?}", p.name());
            }
        }
    }
}
