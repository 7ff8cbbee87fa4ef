//! What a point is worth, in the terms of docs/formulation.md §2: objective, total
//! time, energy, the worst violation of each constraint family (scaled and
//! physical) and the peak effort ratio per actuator.

use serde::Serialize;
use trajbench_solvers::EvalError;

use crate::ocp::Quadrature;
use crate::trajectory::Trajectory;
use crate::transcription::{Family, StepModel, Transcription};

/// The worst violation of one constraint family.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FamilyViolation {
    pub family: Family,
    pub label: &'static str,
    /// Worst scaled (dimensionless) violation; 0 if satisfied.
    pub scaled: f64,
    /// The same violation in physical units.
    pub physical: f64,
    pub unit: &'static str,
    /// The sample (or step) where it occurs.
    pub sample: Option<usize>,
}

/// The figures of a point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointSummary {
    pub objective: f64,
    /// `T = Σ h_k` (s).
    pub total_time: f64,
    /// The quadrature of `½τᵀUτ + ½q̇ᵀQq̇` (docs/formulation.md §2.2).
    pub energy: f64,
    /// Worst scaled violation of any row or bound.
    pub max_violation: f64,
    /// One entry per constraint family of the problem, rows then bounds.
    pub violations: Vec<FamilyViolation>,
    /// Per actuator, the peak of `τ/τ_max` (τ ≥ 0) or `τ/τ_min` (τ < 0) over
    /// the efforts that are limited; `None` without effort limits.
    pub peak_effort_ratio: Option<Vec<f64>>,
}

/// The energy of each step of a trajectory under the problem's quadrature.
pub fn step_energies(model: &StepModel<'_>, traj: &Trajectory) -> Vec<f64> {
    (0..traj.h.len())
        .map(|k| {
            let e0 = model.energy_rate(&traj.qd[k], &traj.tau[k]);
            match model.quadrature {
                Quadrature::Trapezoid => {
                    0.5 * traj.h[k] * (e0 + model.energy_rate(&traj.qd[k + 1], &traj.tau_end[k]))
                }
                Quadrature::Left => traj.h[k] * e0,
            }
        })
        .collect()
}

/// The energy of a trajectory under the problem's quadrature.
pub fn energy(model: &StepModel<'_>, traj: &Trajectory) -> f64 {
    step_energies(model, traj).iter().sum()
}

/// Summarizes the point `w` of `nlp`.
pub fn summarize(nlp: &dyn Transcription, w: &[f64]) -> Result<PointSummary, EvalError> {
    let problem = nlp.problem();
    let traj = Trajectory::of(nlp, w)?;
    let model = StepModel {
        robot: &problem.robot,
        cost: &problem.cost,
        quadrature: problem.grid.quadrature,
    };
    let objective = nlp.objective(w)?;
    let d = nlp.dims();
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g)?;

    let mut violations: Vec<FamilyViolation> = Vec::new();
    let mut note = |family: Family, scaled: f64, physical: f64, sample: usize| {
        let entry = match violations.iter_mut().find(|v| v.family == family) {
            Some(e) => e,
            None => {
                violations.push(FamilyViolation {
                    family,
                    label: family.label(),
                    scaled: 0.0,
                    physical: 0.0,
                    unit: family.unit_in(problem),
                    sample: None,
                });
                violations.last_mut().unwrap()
            }
        };
        if scaled > entry.scaled {
            entry.scaled = scaled;
            entry.physical = physical;
            entry.sample = Some(sample);
        }
    };
    let rows = nlp.rows();
    for (row, v) in rows.eq.iter().zip(&c) {
        note(row.family, v.abs(), v.abs() * row.scale, row.sample);
    }
    for (row, v) in rows.ineq.iter().zip(&g) {
        note(row.family, v.max(0.0), v.max(0.0) * row.scale, row.sample);
    }
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    for b in nlp.bound_roles() {
        let viol = (lo[b.col] - w[b.col]).max(w[b.col] - hi[b.col]).max(0.0);
        note(b.family, viol / b.scale, viol, b.sample);
    }
    let max_violation = violations.iter().map(|v| v.scaled).fold(0.0, f64::max);

    let peak_effort_ratio = problem.limits.effort.as_ref().map(|lim| {
        let n = problem.robot.dof();
        let mut peak = vec![0.0f64; n];
        let ends: Vec<&Vec<Vec<f64>>> = match problem.grid.quadrature {
            Quadrature::Trapezoid => vec![&traj.tau, &traj.tau_end],
            Quadrature::Left => vec![&traj.tau],
        };
        for taus in ends {
            for tau in taus {
                for j in 0..n {
                    let r = if tau[j] >= 0.0 {
                        tau[j] / lim.max[j]
                    } else {
                        tau[j] / lim.min[j]
                    };
                    peak[j] = peak[j].max(r);
                }
            }
        }
        peak
    });
    Ok(PointSummary {
        objective,
        total_time: traj.total_time(),
        energy: energy(&model, &traj),
        max_violation,
        violations,
        peak_effort_ratio,
    })
}
