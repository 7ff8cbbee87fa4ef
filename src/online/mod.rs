//! The online planner of the thesis's second part (docs/formulation.md §5): datasets
//! of offline optima that cover the workspace, subtractive clustering, the
//! Tsukamoto neuro-fuzzy network trained by the hybrid rule, and planning
//! with it.

pub mod clustering;
pub mod dataset;
pub mod evaluate;
pub mod features;
pub mod fit_study;
pub mod plan;
pub mod repair;
pub mod rng;
pub mod tasks;
pub mod train;
pub mod tsukamoto;
