//! What the network sees at a sample: the inputs computed from the end
//! effector's state, the task's target and the sample's place on the grid
//! (docs/formulation.md §5). Training and planning both take their inputs
//! from here, so a model plans with the inputs it was trained on.

use serde::{Deserialize, Serialize};

/// Where a sample is: the end effector's position and velocity, the task's
/// target, and the sample's index among the task's steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    pub p: [f64; 2],
    pub pd: [f64; 2],
    pub target: [f64; 2],
    /// The sample's index `k` and the task's number of steps `N`.
    pub k: usize,
    pub steps: usize,
}

/// The network's inputs at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Inputs {
    /// `(p, ṗ, p_T)`: the state and the absolute target (the first
    /// models'; a model file that names no inputs has these).
    Target,
    /// `(p, ṗ, p_T − p, k/N)`: the state, the displacement left and the
    /// fraction of the grid already flown. The optimum of the rest of a
    /// task depends on how far the target is, not where, and on how many
    /// steps are left; the fit study of `nefumop evaluate` measures both.
    Remaining,
}

impl Inputs {
    /// Every input set, in the fit study's order.
    pub const ALL: [Inputs; 2] = [Inputs::Target, Inputs::Remaining];

    /// The inputs of the models written before the choice existed.
    pub fn legacy() -> Self {
        Inputs::Target
    }

    /// How many inputs the set has.
    pub fn count(self) -> usize {
        match self {
            Inputs::Target => 6,
            Inputs::Remaining => 7,
        }
    }

    /// The set's name in model files and reports.
    pub fn label(self) -> &'static str {
        match self {
            Inputs::Target => "target",
            Inputs::Remaining => "remaining",
        }
    }

    /// What the set is, for reports.
    pub fn describe(self) -> &'static str {
        match self {
            Inputs::Target => "(p, ṗ, p_T)",
            Inputs::Remaining => "(p, ṗ, p_T − p, k/N)",
        }
    }

    /// The inputs at `s`.
    pub fn of(self, s: &Sample) -> Vec<f64> {
        let [px, py] = s.p;
        let [vx, vy] = s.pd;
        let [tx, ty] = s.target;
        match self {
            Inputs::Target => vec![px, py, vx, vy, tx, ty],
            Inputs::Remaining => {
                let progress = s.k as f64 / s.steps.max(1) as f64;
                vec![px, py, vx, vy, tx - px, ty - py, progress]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_set_has_as_many_inputs_as_it_says() {
        let s = Sample {
            p: [1.0, 2.0],
            pd: [0.1, 0.2],
            target: [1.5, 1.0],
            k: 3,
            steps: 12,
        };
        for set in Inputs::ALL {
            assert_eq!(set.of(&s).len(), set.count(), "{}", set.label());
        }
        assert_eq!(
            Inputs::Remaining.of(&s),
            vec![1.0, 2.0, 0.1, 0.2, 0.5, -1.0, 0.25]
        );
        assert_eq!(Inputs::Target.of(&s), vec![1.0, 2.0, 0.1, 0.2, 1.5, 1.0]);
    }
}
