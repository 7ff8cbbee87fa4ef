//! The optimal-control problem (docs/formulation.md §2) and its initial guess (§3).

pub mod guess;
mod problem;

pub use problem::{
    Cost, Elbow, Grid, GuessProfile, GuessSpec, Interval, Limits, Problem, Quadrature,
    SolverSettings, Target, Task, TimeGrid, TranscriptionKind, ViaPoint,
};
