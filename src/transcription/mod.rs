//! Transcriptions of the optimal-control problem to the NLP interface of
//! `trajbench-solvers` (FORMULATION §2.1, §2.4).

pub mod layout;
pub mod rows;
mod single_shooting;
pub mod step;

pub use layout::Layout;
pub use rows::{Family, Row, Rows, Source};
pub use single_shooting::{SingleShooting, MAX_JACOBIAN_NNZ};
pub use step::{Outputs, StepModel};

/// A problem that cannot be transcribed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TranscriptionError {
    #[error("the transcription would need a Jacobian of {nnz} nonzeros, above the limit of {limit}: use fewer steps")]
    TooLarge { nnz: usize, limit: usize },
}
