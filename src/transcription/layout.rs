//! Where each control lives in the decision vector `w` (docs/formulation.md §2.1):
//! `w = (v_0, h_0, …, v_{N−1}, h_{N−1})` on a variable grid,
//! `w = (v_0, …, v_{N−1}, h)` on a uniform grid.

use crate::ocp::guess::Controls;
use crate::ocp::TimeGrid;

/// The column layout of the controls.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Degrees of freedom `n`.
    pub n: usize,
    /// Steps `N`.
    pub steps: usize,
    pub grid: TimeGrid,
}

impl Layout {
    /// The layout of `problem`'s single-shooting controls.
    pub fn of(problem: &crate::ocp::Problem) -> Self {
        Self {
            n: problem.robot.dof(),
            steps: problem.grid.steps,
            grid: problem.grid.time_grid,
        }
    }

    pub fn n_vars(&self) -> usize {
        match self.grid {
            TimeGrid::Variable => self.steps * (self.n + 1),
            TimeGrid::Uniform => self.steps * self.n + 1,
        }
    }

    /// Column of `v_{k,j}`.
    pub fn v_col(&self, k: usize, j: usize) -> usize {
        match self.grid {
            TimeGrid::Variable => k * (self.n + 1) + j,
            TimeGrid::Uniform => k * self.n + j,
        }
    }

    /// Column of `h_k` (the one shared `h` on a uniform grid).
    pub fn h_col(&self, k: usize) -> usize {
        match self.grid {
            TimeGrid::Variable => k * (self.n + 1) + self.n,
            TimeGrid::Uniform => self.steps * self.n,
        }
    }

    /// The columns `[0, prefix_end(k))` belong to steps `0..k` (on a
    /// uniform grid the shared `h` column is not among them).
    pub fn prefix_end(&self, k: usize) -> usize {
        match self.grid {
            TimeGrid::Variable => k * (self.n + 1),
            TimeGrid::Uniform => k * self.n,
        }
    }

    /// The shared step-length column of a uniform grid.
    pub fn shared_h(&self) -> Option<usize> {
        match self.grid {
            TimeGrid::Variable => None,
            TimeGrid::Uniform => Some(self.steps * self.n),
        }
    }

    /// `w` from controls (a uniform grid takes `h_0`).
    pub fn to_w(&self, c: &Controls) -> Vec<f64> {
        let mut w = vec![0.0; self.n_vars()];
        scatter_controls(
            c,
            self.n,
            self.steps,
            |k, j| self.v_col(k, j),
            |k| self.h_col(k),
            &mut w,
        );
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

/// Writes the controls into `w` at the columns `v_col`, `h_col` give (a
/// uniform grid, whose `h_col` is one column, ends with `h_{N−1}`, equal
/// to the others).
pub(crate) fn scatter_controls(
    c: &Controls,
    n: usize,
    steps: usize,
    v_col: impl Fn(usize, usize) -> usize,
    h_col: impl Fn(usize) -> usize,
    w: &mut [f64],
) {
    for k in 0..steps {
        for j in 0..n {
            w[v_col(k, j)] = c.v[k * n + j];
        }
        w[h_col(k)] = c.h[k];
    }
}

/// The controls of `w`, read at the columns `v_col`, `h_col` give.
pub(crate) fn gather_controls(
    w: &[f64],
    n: usize,
    steps: usize,
    v_col: impl Fn(usize, usize) -> usize,
    h_col: impl Fn(usize) -> usize,
) -> Controls {
    let mut v = vec![0.0; steps * n];
    let mut h = vec![0.0; steps];
    for k in 0..steps {
        for j in 0..n {
            v[k * n + j] = w[v_col(k, j)];
        }
        h[k] = w[h_col(k)];
    }
    Controls { v, h }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_round_trip() {
        for grid in [TimeGrid::Variable, TimeGrid::Uniform] {
            let l = Layout {
                n: 3,
                steps: 4,
                grid,
            };
            let c = Controls {
                v: (0..12).map(|i| i as f64).collect(),
                h: vec![0.5; 4],
            };
            let w = l.to_w(&c);
            assert_eq!(w.len(), l.n_vars());
            assert_eq!(l.controls(&w), c);
            assert_eq!(
                l.prefix_end(4) + usize::from(grid == TimeGrid::Uniform),
                l.n_vars()
            );
        }
    }
}
