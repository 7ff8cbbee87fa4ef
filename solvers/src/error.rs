//! Typed evaluation errors. A failed or non-finite evaluation is an `Err`;
//! how a solve *ends* is a [`crate::Status`], never an error.

use std::fmt;

/// Which quantity of an NLP an error refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Variables,
    Objective,
    Gradient,
    Equalities,
    Inequalities,
    Jacobian,
    Hessian,
    Multipliers,
}

impl fmt::Display for Quantity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = match self {
            Quantity::Variables => "the point w",
            Quantity::Objective => "the objective f",
            Quantity::Gradient => "the gradient of f",
            Quantity::Equalities => "the equality constraints c",
            Quantity::Inequalities => "the inequality constraints g",
            Quantity::Jacobian => "a constraint Jacobian",
            Quantity::Hessian => "the Lagrangian Hessian",
            Quantity::Multipliers => "the multipliers",
        };
        f.write_str(s)
    }
}

/// An evaluation of an NLP that could not be carried out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// A value is NaN or infinite (entry `index` of `quantity`).
    #[error("{quantity} is not finite at entry {index}")]
    NonFinite { quantity: Quantity, index: usize },
    /// A slice handed to the NLP has the wrong length.
    #[error("{quantity} has length {got}, expected {expected}")]
    Dimension {
        quantity: Quantity,
        expected: usize,
        got: usize,
    },
    /// The model cannot be evaluated at this point (e.g. a closed chain that
    /// cannot be assembled); the message says why.
    #[error("model evaluation failed: {0}")]
    Model(String),
    /// The NLP does not provide this capability (e.g. no Hessian).
    #[error("the problem does not provide {0}")]
    NotProvided(Quantity),
}

/// Returns `Err(NonFinite)` naming the first non-finite entry of `values`.
pub fn check_finite(quantity: Quantity, values: &[f64]) -> Result<(), EvalError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EvalError::NonFinite { quantity, index }),
        None => Ok(()),
    }
}

/// Returns `Err(Dimension)` unless `got == expected`.
pub fn check_len(quantity: Quantity, expected: usize, got: usize) -> Result<(), EvalError> {
    if expected == got {
        Ok(())
    } else {
        Err(EvalError::Dimension {
            quantity,
            expected,
            got,
        })
    }
}
