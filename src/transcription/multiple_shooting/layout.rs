//! Where each variable of the multiple-shooting transcription lives in `w`
//! (docs/formulation.md §2.1). Step k's block holds its start state (for k ≥ 1),
//! its control and, on a variable grid, its step length:
//!
//! ```text
//!     w = (v_0, h_0,  x_1, v_1, h_1,  …,  x_{N−1}, v_{N−1}, h_{N−1},  x_N^free [, h])
//! ```
//!
//! The start state `x_0` is fixed and is no variable; of the end state only
//! the components the task leaves free are variables — the end position
//! `q_N` for a Cartesian target (the end velocity is zero, a joint target
//! fixes `q_N` too). A fixed component is a constant of the transcription
//! rather than a variable with equal bounds: the same problem, without a
//! pair of bound rows with an empty interior in the SQP's QP.

use crate::ocp::guess::Controls;
use crate::ocp::TimeGrid;
use crate::transcription::layout::{gather_controls, scatter_controls};

/// The column layout of the multiple-shooting variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MsLayout {
    /// Degrees of freedom `n`.
    pub n: usize,
    /// Steps `N`.
    pub steps: usize,
    pub grid: TimeGrid,
    /// Whether `q_N` is a variable (a Cartesian target).
    pub free_end_position: bool,
}

impl MsLayout {
    /// The layout of `problem`'s multiple-shooting variables.
    pub fn of(problem: &crate::ocp::Problem) -> Self {
        Self {
            n: problem.robot.dof(),
            steps: problem.grid.steps,
            grid: problem.grid.time_grid,
            free_end_position: matches!(problem.task.target, crate::ocp::Target::Position(_)),
        }
    }

    /// Step-length columns per block: 1 on a variable grid, 0 on a uniform one.
    fn hv(&self) -> usize {
        usize::from(self.grid == TimeGrid::Variable)
    }

    /// Columns of a block with a state: `x_k`, `v_k` and `h_k`.
    fn stride(&self) -> usize {
        3 * self.n + self.hv()
    }

    /// The first column of step k's block (k = N: the free end state).
    fn block(&self, k: usize) -> usize {
        if k == 0 {
            0
        } else {
            self.n + self.hv() + (k - 1) * self.stride()
        }
    }

    /// Variables of the end state.
    fn end_vars(&self) -> usize {
        if self.free_end_position {
            self.n
        } else {
            0
        }
    }

    pub fn n_vars(&self) -> usize {
        self.block(self.steps) + self.end_vars() + usize::from(self.grid == TimeGrid::Uniform)
    }

    /// Column of component `i` (`q` then `q̇`) of the state `x_k`, `None`
    /// where that component is fixed (all of `x_0`, the fixed part of `x_N`).
    pub fn x_col(&self, k: usize, i: usize) -> Option<usize> {
        debug_assert!(k <= self.steps && i < 2 * self.n);
        if k == 0 || (k == self.steps && i >= self.end_vars()) {
            None
        } else {
            Some(self.block(k) + i)
        }
    }

    /// Column of `v_{k,j}`.
    pub fn v_col(&self, k: usize, j: usize) -> usize {
        if k == 0 {
            j
        } else {
            self.block(k) + 2 * self.n + j
        }
    }

    /// Column of `h_k` (the one shared `h` on a uniform grid).
    pub fn h_col(&self, k: usize) -> usize {
        match self.grid {
            TimeGrid::Variable => self.v_col(k, self.n),
            TimeGrid::Uniform => self.n_vars() - 1,
        }
    }

    /// Column of local input `i` of step k, `z_k = (x_k, v_k, h_k)`
    /// (`None` for a fixed state component).
    pub fn z_col(&self, k: usize, i: usize) -> Option<usize> {
        let n = self.n;
        if i < 2 * n {
            self.x_col(k, i)
        } else if i < 3 * n {
            Some(self.v_col(k, i - 2 * n))
        } else {
            Some(self.h_col(k))
        }
    }

    /// `w` from controls and the states `x_0..x_N` (row-major, `2n` each)
    /// they fly; a uniform grid takes `h_0`.
    pub fn to_w(&self, c: &Controls, states: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut w = vec![0.0; self.n_vars()];
        scatter_controls(
            c,
            n,
            self.steps,
            |k, j| self.v_col(k, j),
            |k| self.h_col(k),
            &mut w,
        );
        for k in 1..=self.steps {
            for i in 0..2 * n {
                if let Some(col) = self.x_col(k, i) {
                    w[col] = states[k * 2 * n + i];
                }
            }
        }
        w
    }

    /// Controls from `w`.
    pub fn controls(&self, w: &[f64]) -> Controls {
        gather_controls(
            w,
            self.n,
            self.steps,
            |k, j| self.v_col(k, j),
            |k| self.h_col(k),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every variable has exactly one role, and the layout round-trips.
    #[test]
    fn columns_are_a_partition_and_round_trip() {
        for grid in [TimeGrid::Variable, TimeGrid::Uniform] {
            for free_end_position in [false, true] {
                let l = MsLayout {
                    n: 3,
                    steps: 4,
                    grid,
                    free_end_position,
                };
                let mut seen = vec![0usize; l.n_vars()];
                for k in 0..l.steps {
                    (0..l.n).for_each(|j| seen[l.v_col(k, j)] += 1);
                    if grid == TimeGrid::Variable || k == 0 {
                        seen[l.h_col(k)] += 1;
                    }
                }
                for k in 0..=l.steps {
                    for i in 0..2 * l.n {
                        if let Some(c) = l.x_col(k, i) {
                            seen[c] += 1;
                        }
                    }
                }
                assert!(
                    seen.iter().all(|&s| s == 1),
                    "{grid:?} {free_end_position}: {seen:?}"
                );
                let c = Controls {
                    v: (0..12).map(|i| i as f64).collect(),
                    h: vec![0.5; 4],
                };
                let states: Vec<f64> = (0..5 * 6).map(|i| 100.0 + i as f64).collect();
                let w = l.to_w(&c, &states);
                assert_eq!(l.controls(&w), c);
                assert_eq!(w[l.x_col(2, 4).unwrap()], states[2 * 6 + 4]);
            }
        }
    }
}
