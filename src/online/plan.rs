//! Planning online with a trained model: from the start at rest, query the
//! network for `(τ_k, h_k)` at each sample, turn the effort into the step's
//! acceleration with the robot model (`τ = ID(q, q̇, v)` is affine in `v`),
//! and step the double integrator of the transcription (T4.54). The plan is
//! then judged like any point of the problem: the same summary, the same
//! trajectory schema as a solve.

use std::time::Instant;

use num_dual::Dual64;
use serde::Serialize;
use trajbench_solvers::dense::{lu_in_place, lu_solve};
use trajbench_solvers::{least_squares, Nlp};

use super::features::Sample;
use super::train::Model;
use crate::metrics::summarize;
use crate::ocp::{Problem, Target};
use crate::solve::SavedViolation;
use crate::trajectory::Trajectory;
use crate::transcription::{Family, SingleShooting};

/// The worst scaled violation of any row or bound of `nlp` at `w`
/// (the common evaluator's primal infeasibility), or `None` if `w` cannot
/// be evaluated.
fn nlp_violation(nlp: &SingleShooting, w: &[f64]) -> Option<f64> {
    let d = nlp.dims();
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g).ok()?;
    Some(trajbench_solvers::kkt::primal_infeasibility(nlp, w, &c, &g))
}

/// The step-length stretches (by 1.15 each) the terminal repair tries
/// before it gives up.
const REPAIR_STRETCHES: usize = 40;

/// A planned trajectory and what it is worth.
#[derive(Debug, Clone, Serialize)]
pub struct PlanReport {
    pub problem: String,
    pub solver: &'static str,
    pub objective: f64,
    pub total_time: f64,
    pub energy: f64,
    /// `‖p(q_N) − p_T‖` (m).
    pub final_position_error: f64,
    /// The same before the terminal repair ([`super::repair`]): the
    /// network's own plan (absent where that plan leaves the model's
    /// domain and cannot be evaluated).
    pub unrepaired_final_position_error: Option<f64>,
    /// Whether the terminal repair ran (and how it failed, if it did).
    pub repair: String,
    /// Steps where the robot's inertia was singular, whose acceleration
    /// was set to zero.
    pub singular_steps: usize,
    /// Worst scaled violation of any row or bound.
    pub max_violation: f64,
    pub violations: Vec<SavedViolation>,
    /// Mean wall time of one network query plus one step (s).
    pub query_time_per_step_s: f64,
    /// Wall time of the whole plan: every query and step, and the repair
    /// (s).
    pub planning_time_s: f64,
    pub w: Vec<f64>,
    pub trajectory: Trajectory,
}

/// Solves `a v = r` (small dense, LU with partial pivoting); `None` if a
/// pivot vanishes.
fn solve_dense(mut a: Vec<f64>, mut r: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    let mut piv = vec![0; n];
    if !lu_in_place(&mut a, n, &mut piv) {
        return None;
    }
    let mut tmp = vec![0.0; n];
    lu_solve(&a, n, &piv, &mut r, &mut tmp);
    Some(r)
}

/// Plans `problem` (its start, target, grid and limits) with `model`, and
/// repairs the plan's end onto the target at rest
/// ([`super::repair::repair_terminal`]).
pub fn plan(model: &Model, problem: &Problem) -> Result<PlanReport, String> {
    plan_with(model, problem, true)
}

/// [`plan`], with the terminal repair or without it (`repair = false`:
/// the network's own plan).
pub fn plan_with(model: &Model, problem: &Problem, repair: bool) -> Result<PlanReport, String> {
    let robot = &problem.robot;
    let n = robot.dof();
    if model.n_actuators != robot.n_actuators() {
        return Err(format!(
            "the model has {} actuators, the problem's robot {}",
            model.n_actuators,
            robot.n_actuators()
        ));
    }
    let nlp = SingleShooting::new(problem).map_err(|e| e.to_string())?;
    let layout = nlp.layout();
    let target = match &problem.task.target {
        Target::Position(p) => *p,
        Target::Joints(q) => robot.end_effector(q),
    };
    let (lo, hi) = (nlp.lower_bounds().to_vec(), nlp.upper_bounds().to_vec());
    let mut w = nlp.initial_point();
    let mut q = problem.task.start.clone();
    let mut qd = vec![0.0; n];
    let mut out = vec![0.0; n + 1];
    let zeros = vec![0.0; n];
    let t0 = Instant::now();
    let mut singular_steps = 0;
    let mut integrator = super::repair::Integrator::new(n);
    let mut vk = vec![0.0; n];
    for k in 0..layout.steps {
        let qq: Vec<Dual64> = q
            .iter()
            .zip(&qd)
            .map(|(&a, &b)| Dual64::new(a, b))
            .collect();
        let p = robot.end_effector(&qq);
        let x = model.settings.inputs.of(&Sample {
            p: [p[0].re, p[1].re],
            pd: [p[0].eps, p[1].eps],
            target,
            k,
            steps: layout.steps,
        });
        model.query(&x, &mut out);
        let mut tau = out[..n].to_vec();
        if let Some(lim) = &problem.limits.effort {
            for j in 0..n {
                tau[j] = tau[j].clamp(lim.min[j], lim.max[j]);
            }
        }
        let hc = layout.h_col(k);
        let h = out[n].clamp(lo[hc], hi[hc]);
        // τ = A v + b with b = ID(q, q̇, 0) and A's columns ID(q, q̇, e_i) − b.
        let mut b = vec![0.0; n];
        robot.inverse_dynamics(&q, &qd, &zeros, &mut b);
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            let mut e = zeros.clone();
            e[i] = 1.0;
            let mut col = vec![0.0; n];
            robot.inverse_dynamics(&q, &qd, &e, &mut col);
            for r in 0..n {
                a[r * n + i] = col[r] - b[r];
            }
        }
        let rhs: Vec<f64> = (0..n).map(|r| tau[r] - b[r]).collect();
        // Where the inertia is singular (a plan that strays to the edge of
        // the manipulator's workspace) no effort fixes the acceleration: the
        // step coasts, and the repair and the judgement see it.
        let v = solve_dense(a, rhs, n).unwrap_or_else(|| {
            singular_steps += 1;
            vec![0.0; n]
        });
        for j in 0..n {
            let c = layout.v_col(k, j);
            w[c] = v[j].clamp(lo[c], hi[c]);
        }
        w[hc] = h;
        for j in 0..n {
            vk[j] = w[layout.v_col(k, j)];
        }
        integrator.step(&mut q, &mut qd, &vk, h);
    }
    let per_step = t0.elapsed().as_secs_f64() / layout.steps as f64;
    let unrepaired = w.clone();
    let repair = if repair {
        repaired(problem, &nlp, &mut w)
    } else {
        "not asked for".to_string()
    };
    let planning_time_s = t0.elapsed().as_secs_f64();
    // The network's own plan may leave the model's domain (the
    // manipulator's closed chain no longer assembles) where the repaired
    // one does not: its end is then not a number to report.
    let unrepaired_final_position_error = Trajectory::of(&nlp, &unrepaired)
        .ok()
        .and_then(|tr| tr.ee.last().copied())
        .map(|end| (end[0] - target[0]).hypot(end[1] - target[1]))
        .filter(|e| e.is_finite());
    let summary = summarize(&nlp, &w).map_err(|e| format!("the plan cannot be evaluated: {e}"))?;
    let trajectory = Trajectory::of(&nlp, &w).map_err(|e| e.to_string())?;
    let end = trajectory.ee.last().copied().unwrap_or([f64::NAN; 2]);
    let final_position_error = (end[0] - target[0]).hypot(end[1] - target[1]);
    let violations = summary
        .violations
        .iter()
        .filter(|v| v.family != Family::AccelerationBound || v.scaled > 0.0)
        .map(SavedViolation::from)
        .collect();
    Ok(PlanReport {
        problem: problem.name.clone(),
        solver: "nefumop",
        objective: summary.objective,
        total_time: summary.total_time,
        energy: summary.energy,
        final_position_error,
        unrepaired_final_position_error,
        repair,
        singular_steps,
        max_violation: summary.max_violation,
        violations,
        query_time_per_step_s: per_step,
        planning_time_s,
        w,
        trajectory,
    })
}

/// Repairs the plan `w` of `nlp` onto `problem`'s target at rest
/// ([`super::repair::repair_terminal`]), stretching its steps where the
/// limits ask: the first stretch (by 1.15) whose repaired plan meets every
/// limit, bisected down to within 1 % of the least such stretch; else the
/// first that ends on the target. Says what it did.
fn repaired(problem: &Problem, nlp: &SingleShooting, w: &mut Vec<f64>) -> String {
    let layout = nlp.layout();
    let n = problem.robot.dof();
    let (lo, hi) = (nlp.lower_bounds().to_vec(), nlp.upper_bounds().to_vec());
    let steps = layout.steps;
    let v: Vec<f64> = (0..steps)
        .flat_map(|k| (0..n).map(move |j| (k, j)))
        .map(|(k, j)| w[layout.v_col(k, j)])
        .collect();
    let h: Vec<f64> = (0..steps).map(|k| w[layout.h_col(k)]).collect();
    let bound = |b: &[f64]| -> Vec<f64> {
        (0..steps)
            .flat_map(|k| (0..n).map(move |j| (k, j)))
            .map(|(k, j)| b[layout.v_col(k, j)])
            .collect()
    };
    let (vlo, vhi) = (bound(&lo), bound(&hi));
    // Slower if need be: every step s times as long and the
    // accelerations 1/s² of theirs fly the same path (h²v is kept), with
    // 1/s² of the accelerations left to repair; up to the step bounds
    // and T_max.
    // The first stretch whose repaired plan meets every limit, else the
    // first that ends on the target.
    let place = |w: &mut [f64], vs: &[f64], hs: &[f64]| {
        for k in 0..steps {
            for j in 0..n {
                w[layout.v_col(k, j)] = vs[k * n + j];
            }
            w[layout.h_col(k)] = hs[k];
        }
    };
    // One stretch tried: the repaired plan and whether it meets every
    // limit, or why it could not be repaired.
    let attempt = |stretch: f64| -> Option<Result<(Vec<f64>, bool), String>> {
        let hs: Vec<f64> = (0..steps)
            .map(|k| (h[k] * stretch).clamp(lo[layout.h_col(k)], hi[layout.h_col(k)]))
            .collect();
        if problem
            .limits
            .total_time_max
            .is_some_and(|t| hs.iter().sum::<f64>() > t)
        {
            return None;
        }
        let mut vs: Vec<f64> = v.iter().map(|x| x / (stretch * stretch)).collect();
        Some(
            super::repair::repair_terminal(problem, &mut vs, &hs, &vlo, &vhi).map(|()| {
                let mut trial = w.clone();
                place(&mut trial, &vs, &hs);
                let within = nlp_violation(nlp, &trial)
                    .is_some_and(|worst| worst <= problem.tolerances.primal);
                (trial, within)
            }),
        )
    };
    let mut outcome: Result<(Vec<f64>, f64, bool), String> = Err(String::new());
    let mut below = None;
    for stretch in (0..REPAIR_STRETCHES).map(|i| 1.15f64.powi(i as i32)) {
        let Some(tried) = attempt(stretch) else { break };
        match tried {
            Ok((trial, within)) => {
                if within || outcome.is_err() {
                    outcome = Ok((trial, stretch, within));
                }
                if within {
                    break;
                }
                below = Some(stretch);
            }
            Err(e) => {
                if outcome.is_err() {
                    outcome = Err(e);
                }
                below = Some(stretch);
            }
        }
    }
    // The least stretch that meets every limit, to within 1 %: bisected
    // between the last that did not and the first that did.
    if let (Ok((_, mut high, true)), Some(mut low)) = (&outcome, below) {
        let high_start = high;
        while high / low > 1.01 {
            let mid = (low * high).sqrt();
            match attempt(mid) {
                Some(Ok((trial, true))) => {
                    outcome = Ok((trial, mid, true));
                    high = mid;
                }
                _ => low = mid,
            }
        }
        debug_assert!(high <= high_start);
    }
    match outcome {
        Ok((trial, stretch, within)) => {
            *w = trial;
            let slower = if stretch > 1.0 {
                format!(", every step {stretch:.3} times as long")
            } else {
                String::new()
            };
            let limits = if within {
                ""
            } else {
                "; a limit is still violated"
            };
            format!("repaired{slower}{limits}")
        }
        Err(e) => format!("not repaired: {e}"),
    }
}

/// The initial guess a trained model gives the transcribed problem `to`:
/// its plan from the problem's start to its target, as the point of `to`
/// that flies it ([`crate::warm::point_of`]), with notes on the plan (how
/// far from the target it ends, its worst violation), and the
/// least-squares multipliers at that point (`None` where they cannot be
/// formed). On a uniform grid the plan's step lengths are replaced by their
/// mean. The plan's violations are the solve's to remove.
pub fn learned_guess(
    model: &Model,
    to: &dyn crate::transcription::Transcription,
) -> Result<crate::warm::WarmStart, String> {
    let problem = to.problem();
    let planned = plan(model, problem)?;
    let mut tr = planned.trajectory.clone();
    if problem.grid.time_grid == crate::ocp::TimeGrid::Uniform && !tr.h.is_empty() {
        let mean = tr.h.iter().sum::<f64>() / tr.h.len() as f64;
        tr.h.iter_mut().for_each(|h| *h = mean);
    }
    let (w, mut notes) = crate::warm::point_of(&tr, &planned.problem, to)?;
    notes.insert(
        0,
        format!(
            "the model's plan ends {:.3e} m from the target, its worst scaled violation {:.3e}",
            planned.final_position_error, planned.max_violation
        ),
    );
    // The plan is repaired onto the constraints, and near an optimum: the
    // multipliers that best make the Lagrangian stationary there start
    // the solve too (from zero, the augmented Lagrangian's first
    // subproblems pull such a start away and climb back).
    let mut r = vec![0.0; w.len()];
    let multipliers = match to.gradient(&w, &mut r) {
        Ok(()) => least_squares::at(to, &w, &mut r, problem.tolerances.primal).map(|(_, m)| m),
        Err(_) => None,
    };
    if multipliers.is_none() {
        notes.push("no least-squares multipliers at the plan: they start at zero".into());
    }
    Ok(crate::warm::WarmStart {
        w,
        multipliers,
        notes,
    })
}
