//! # trajbench-solvers
//!
//! The solver side of trajbench. This crate knows nothing of robots: it
//! defines the nonlinear program (NLP)
//!
//! ```text
//!     min f(w)   s.t.  c(w) = 0,  g(w) ≤ 0,  lo ≤ w ≤ hi
//! ```
//!
//! as the [`Nlp`] trait (docs/formulation.md §2.4), the evaluation-counting wrapper
//! [`Counted`], the result that every backend returns ([`SolveResult`]), the
//! one KKT evaluator that every backend is judged by ([`kkt::evaluate`],
//! docs/formulation.md §2.5), a derivative checker and a bank of small reference NLPs
//! with known solutions ([`testproblems`]).

pub mod ald;
pub mod backend;
pub mod bounds;
pub mod counting;
pub mod dense;
pub mod derivative_check;
mod driver;
pub mod error;
pub mod infeasibility;
pub mod ipopt;
pub mod kkt;
pub mod least_squares;
pub mod nlp;
pub mod nnls;
pub mod observer;
pub mod options;
pub mod penalty;
pub mod result;
pub mod sparse;
pub mod sqp;
pub mod symmetric;
pub mod testproblems;

pub use backend::Backend;
pub use counting::Counted;
pub use error::{EvalError, Quantity};
pub use kkt::{KktResiduals, Tolerances};
pub use nlp::{JacobianStructure, LagrangianHessian, Nlp, NlpDims};
pub use observer::{History, InnerRecord, Observer};
pub use options::SolveOptions;
pub use result::{
    EvalCounts, IterationRecord, Iterations, Multipliers, Phase, PhaseTimings, SolveResult, Status,
};
pub use sparse::SparsityPattern;
