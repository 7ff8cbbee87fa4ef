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
    if all_finite(values) {
        return Ok(());
    }
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(EvalError::NonFinite { quantity, index }),
        None => Ok(()),
    }
}

/// Whether every entry is finite, without a branch per entry: `v · 0` is
/// zero for a finite `v` and NaN for an infinite or NaN one, and the sums
/// of eight lanes vectorize (every evaluation of every backend is checked,
/// Jacobians of tens of thousands of entries among them; the scan that
/// stopped at the first bad entry was 8 % of the ALD's instructions on
/// pkm-line-n10).
fn all_finite(values: &[f64]) -> bool {
    const LANES: usize = 8;
    let mut acc = [0.0f64; LANES];
    let chunks = values.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (a, v) in acc.iter_mut().zip(chunk) {
            *a += v * 0.0;
        }
    }
    acc.iter().sum::<f64>() == 0.0 && rest.iter().all(|v| v.is_finite())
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_non_finite_entry_is_found_in_the_lanes_and_the_remainder() {
        for len in [0, 1, 7, 8, 9, 16, 21] {
            let mut v: Vec<f64> = (0..len).map(|i| (i as f64 - 3.0) * 1e300).collect();
            assert!(check_finite(Quantity::Jacobian, &v).is_ok(), "len {len}");
            for at in 0..len {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let keep = v[at];
                    v[at] = bad;
                    assert_eq!(
                        check_finite(Quantity::Jacobian, &v),
                        Err(EvalError::NonFinite {
                            quantity: Quantity::Jacobian,
                            index: at
                        }),
                        "len {len}, {bad} at {at}"
                    );
                    v[at] = keep;
                }
            }
        }
    }
}
