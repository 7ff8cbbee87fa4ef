//! # trajbench
//!
//! Multi-objective optimal trajectory planning for robot manipulators
//! (Khoukhi 2007), and a comparison of NLP solver backends on it. This crate
//! holds the robot models, the optimal-control problem, its transcription to
//! the NLP interface of `trajbench-solvers`, problem files and the CLI.
//! `docs/formulation.md` states the mathematics it implements.

pub mod fsio;
pub mod memory;
pub mod metrics;
pub mod ocp;
pub mod online;
pub mod pareto;
pub mod problem;
pub mod report;
pub mod robot;
pub mod scaling;
pub mod solve;
pub mod suite;
pub mod trajectory;
pub mod transcription;
pub mod warm;
