//! The trajectory a point `w` flies, in the JSON schema that every solve,
//! check and planner writes (`t, q, qd, ee` at the N+1 samples; `v, h` per
//! step; `tau = τ_k⁻` and `tau_end = τ_k⁺`, docs/formulation.md §2.1).

use serde::{Deserialize, Serialize};
use trajbench_solvers::EvalError;

use crate::transcription::{Outputs, Transcription};

/// A sampled trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Sample times `t_k` (s), `N + 1`.
    pub t: Vec<f64>,
    /// Coordinates `q_k`, `N + 1`.
    pub q: Vec<Vec<f64>>,
    /// Velocities `q̇_k`, `N + 1`.
    pub qd: Vec<Vec<f64>>,
    /// Accelerations `v_k`, `N`.
    pub v: Vec<Vec<f64>>,
    /// Efforts `τ_k⁻` at each step's start, `N`.
    pub tau: Vec<Vec<f64>>,
    /// Efforts `τ_k⁺` at each step's end, `N`.
    pub tau_end: Vec<Vec<f64>>,
    /// Step lengths `h_k` (s), `N`.
    pub h: Vec<f64>,
    /// End-effector positions `p(q_k)` (m), `N + 1`.
    pub ee: Vec<[f64; 2]>,
}

impl Trajectory {
    /// The trajectory of `w`: the states the transcription has at `w`
    /// (single shooting: its rollout; multiple shooting: its state
    /// variables) and the efforts of every step.
    pub fn of(nlp: &dyn Transcription, w: &[f64]) -> Result<Self, EvalError> {
        let (x, y) = nlp.samples(w)?;
        let problem = nlp.problem();
        let robot = &problem.robot;
        let (n, steps) = (robot.dof(), problem.grid.steps);
        let o = Outputs { n };
        let m = o.len();
        let controls = nlp.controls(w);
        let mut t = vec![0.0; steps + 1];
        for k in 0..steps {
            t[k + 1] = t[k] + controls.h[k];
        }
        let q: Vec<Vec<f64>> = (0..=steps)
            .map(|k| x[k * 2 * n..k * 2 * n + n].to_vec())
            .collect();
        let qd = (0..=steps)
            .map(|k| x[k * 2 * n + n..(k + 1) * 2 * n].to_vec())
            .collect();
        let ee = q.iter().map(|qk| robot.end_effector(qk)).collect();
        let pick = |f: fn(&Outputs, usize) -> usize| -> Vec<Vec<f64>> {
            (0..steps)
                .map(|k| (0..n).map(|j| y[k * m + f(&o, j)]).collect())
                .collect()
        };
        Ok(Self {
            t,
            q,
            qd,
            v: controls.v.chunks(n).map(|c| c.to_vec()).collect(),
            tau: pick(Outputs::tau_minus),
            tau_end: pick(Outputs::tau_plus),
            h: controls.h,
            ee,
        })
    }

    /// Total time `T = Σ h_k`.
    pub fn total_time(&self) -> f64 {
        *self.t.last().unwrap_or(&0.0)
    }
}
