//! The online planner of the thesis's second part (FORMULATION §5): datasets
//! of offline optima that cover the workspace, and the subtractive
//! clustering that seeds the neuro-fuzzy network's rules.

pub mod clustering;
pub mod dataset;
pub mod rng;
pub mod tasks;
