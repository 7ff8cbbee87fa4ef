//! Settings of the penalty backend (`[solver.penalty]` in a problem file).

use serde::{Deserialize, Serialize};

/// Settings of the quadratic-penalty backend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PenaltySettings {
    /// Initial penalty `ρ_0`.
    pub initial_penalty: f64,
    /// Factor by which `ρ` grows after each subproblem.
    pub penalty_factor: f64,
    /// The largest penalty tried.
    pub max_penalty: f64,
    /// L-BFGS memory of argmin's solver.
    pub lbfgs_memory: usize,
    /// argmin iterations per subproblem at most.
    pub max_inner_iterations: u64,
    /// Subproblems (penalty values) at most; the default is above the
    /// number that `ρ_0 → ρ_max` takes, so that `max_penalty` ends a
    /// default solve.
    pub max_outer_iterations: usize,
}

impl Default for PenaltySettings {
    fn default() -> Self {
        Self {
            initial_penalty: 10.0,
            penalty_factor: 10.0,
            max_penalty: 1e10,
            lbfgs_memory: 10,
            max_inner_iterations: 2_000,
            max_outer_iterations: 100,
        }
    }
}

impl PenaltySettings {
    /// Checks every setting; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("initial_penalty", self.initial_penalty),
            ("max_penalty", self.max_penalty),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if !(self.penalty_factor.is_finite() && self.penalty_factor > 1.0) {
            return Err(format!(
                "penalty_factor must be > 1, got {}",
                self.penalty_factor
            ));
        }
        if self.lbfgs_memory == 0 {
            return Err("lbfgs_memory must be at least 1".into());
        }
        let most = crate::ald::settings::MAX_LBFGS_MEMORY;
        if self.lbfgs_memory > most {
            return Err(format!(
                "lbfgs_memory must be at most {most}, got {}",
                self.lbfgs_memory
            ));
        }
        if self.max_outer_iterations == 0 {
            return Err("max_outer_iterations must be at least 1".into());
        }
        if self.max_inner_iterations == 0 {
            return Err("max_inner_iterations must be at least 1".into());
        }
        Ok(())
    }
}
