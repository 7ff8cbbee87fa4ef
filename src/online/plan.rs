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

/// The step-length stretches (by [`STRETCH`] each) the terminal repair
/// tries before it gives up.
const REPAIR_STRETCHES: usize = 40;

/// The factor between the stretches the terminal repair tries.
const STRETCH: f64 = 1.15;

/// The stretches past the least one that meets every limit over which the
/// repair minimizes the objective: up to this many times it.
const STRETCH_SPAN: f64 = 2.0;

/// A stretch tried by the repair: its repaired plan and whether it meets
/// every limit, or why it could not be repaired; `None` past `T_max`.
type Attempt = Option<Result<(Vec<f64>, bool), String>>;

/// The stretch in `[least, STRETCH_SPAN · least]` whose repaired plan has
/// the least objective among those that meet every limit (golden section
/// to within 1 %, the objective taken as unimodal in the stretch), with
/// that plan; `least` is a stretch that meets every limit and `plan` its
/// repaired plan.
fn least_objective(
    least: f64,
    plan: Vec<f64>,
    attempt: &dyn Fn(f64) -> Attempt,
    nlp: &SingleShooting,
) -> (f64, Vec<f64>) {
    let value = |s: f64| -> Option<(f64, Vec<f64>)> {
        match attempt(s) {
            Some(Ok((trial, true))) => Some((nlp.objective(&trial).ok()?, trial)),
            _ => None,
        }
    };
    let j0 = nlp.objective(&plan).unwrap_or(f64::INFINITY);
    let mut best = (least, j0, plan);
    let j = |s: f64, best: &mut (f64, f64, Vec<f64>)| -> f64 {
        match value(s) {
            Some((v, trial)) => {
                if v < best.1 {
                    *best = (s, v, trial);
                }
                v
            }
            None => f64::INFINITY,
        }
    };
    // Golden section in log(stretch).
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (least.ln(), (STRETCH_SPAN * least).ln());
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut jc, mut jd) = (j(c.exp(), &mut best), j(d.exp(), &mut best));
    while b - a > 0.01f64.ln_1p() {
        if jc <= jd {
            b = d;
            (d, jd) = (c, jc);
            c = b - g * (b - a);
            jc = j(c.exp(), &mut best);
        } else {
            a = c;
            (c, jc) = (d, jd);
            d = a + g * (b - a);
            jd = j(d.exp(), &mut best);
        }
    }
    (best.0, best.2)
}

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
/// ([`super::repair::repair_terminal`]), every step scaled by one
/// stretch: the least stretch whose repaired plan meets every limit
/// (searched from 1 by factors of [`STRETCH`], slower where a limit is
/// broken and faster where none is, then bisected to within 1 %), then the
/// stretch of least objective from it ([`least_objective`]); else the
/// first stretch that ends on the target. Says what it did.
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
    // The repaired plan at stretch `s` if it meets every limit.
    let meets = |s: f64| match attempt(s) {
        Some(Ok((plan, true))) => Some(plan),
        _ => None,
    };
    // The fallback where no stretch meets every limit: the first tried
    // that ends on the target, else why none does.
    let mut fallback: Result<(Vec<f64>, f64), String> = Err(String::new());
    let mut note = |s: f64, tried: &Attempt| match tried {
        Some(Ok((trial, _))) if fallback.is_err() => fallback = Ok((trial.clone(), s)),
        Some(Err(e)) if fallback.is_err() => fallback = Err(e.clone()),
        _ => {}
    };
    // A bracket [low, high] of the least stretch that meets every limit,
    // with the plan at `high`: from 1 outwards by factors of 1.15, slower
    // until one meets them, or faster while they still hold.
    let first = attempt(1.0);
    note(1.0, &first);
    let mut bracket: Option<(f64, f64, Vec<f64>)> = None;
    if let Some(Ok((plan, true))) = first {
        let (mut high, mut plan) = (1.0, plan);
        let mut low = None;
        for i in 1..=REPAIR_STRETCHES {
            let s = STRETCH.powi(-(i as i32));
            match meets(s) {
                Some(p) => (high, plan) = (s, p),
                None => {
                    low = Some(s);
                    break;
                }
            }
        }
        bracket = Some((low.unwrap_or(high), high, plan));
    } else {
        let mut low = 1.0;
        for i in 1..REPAIR_STRETCHES {
            let s = STRETCH.powi(i as i32);
            let tried = attempt(s);
            match tried {
                None => break, // past T_max
                Some(Ok((plan, true))) => {
                    bracket = Some((low, s, plan));
                    break;
                }
                _ => {
                    note(s, &tried);
                    low = s;
                }
            }
        }
    }
    let outcome: Result<(Vec<f64>, f64, bool), String> = match bracket {
        Some((mut low, mut high, mut plan)) => {
            // The least stretch within 1 %, bisected.
            while high / low > 1.01 {
                let mid = (low * high).sqrt();
                match meets(mid) {
                    Some(p) => (high, plan) = (mid, p),
                    None => low = mid,
                }
            }
            let (s, trial) = least_objective(high, plan, &attempt, nlp);
            Ok((trial, s, true))
        }
        None => fallback.map(|(trial, s)| (trial, s, false)),
    };
    match outcome {
        Ok((trial, stretch, within)) => {
            *w = trial;
            let slower = if stretch != 1.0 {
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
    let mut start = start_on(&planned.trajectory, &planned.problem, to)?;
    start.notes.insert(
        0,
        format!(
            "the model's plan ends {:.3e} m from the target, its worst scaled violation {:.3e}",
            planned.final_position_error, planned.max_violation
        ),
    );
    Ok(start)
}

/// The start for `to` that flies the trajectory `tr` (of the problem named
/// `of`) — a plan, or any point near an optimum — with the least-squares
/// multipliers at its point. On a uniform grid the step lengths are
/// replaced by their mean.
pub fn start_on(
    tr: &Trajectory,
    of: &str,
    to: &dyn crate::transcription::Transcription,
) -> Result<crate::warm::WarmStart, String> {
    let problem = to.problem();
    let mut tr = tr.clone();
    if problem.grid.time_grid == crate::ocp::TimeGrid::Uniform && !tr.h.is_empty() {
        let mean = tr.h.iter().sum::<f64>() / tr.h.len() as f64;
        tr.h.iter_mut().for_each(|h| *h = mean);
    }
    let (w, mut notes) = crate::warm::point_of(&tr, of, to)?;
    // The start is on the constraints, and near an optimum: the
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The repair's choice of time scale: over the stretches that meet the
    /// limits (here every stretch from `least` on), the plan of least
    /// objective within 1 % of the stretch, found from the least one. The
    /// file's guess flown faster costs more energy and slower more time, so
    /// the least objective lies inside the span.
    #[test]
    fn the_repair_takes_the_stretch_of_least_objective() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/pkm-line.toml");
        let p = crate::problem::load(&path).unwrap();
        let nlp = SingleShooting::new(&p).unwrap();
        let layout = nlp.layout();
        let n = p.robot.dof();
        let w0 = nlp.initial_point();
        let stretched = |s: f64| {
            let mut w = w0.clone();
            for k in 0..layout.steps {
                w[layout.h_col(k)] *= s;
                for j in 0..n {
                    w[layout.v_col(k, j)] /= s * s;
                }
            }
            w
        };
        let objective = |s: f64| nlp.objective(&stretched(s)).unwrap();
        let grid = |from: f64, span: f64| {
            (0..=400)
                .map(move |i| from * span.powf(i as f64 / 400.0))
                .min_by(|a, b| objective(*a).total_cmp(&objective(*b)))
                .unwrap()
        };
        let wide = grid(0.05, 100.0);
        assert!(wide > 0.06 && wide < 4.9, "a minimum inside: {wide}");
        let least = wide / 1.4;
        let attempt = |s: f64| -> Attempt { Some(Ok((stretched(s), s >= least))) };
        let (s, w) = least_objective(least, stretched(least), &attempt, &nlp);
        assert!((least..=2.0 * least).contains(&s), "{s}");
        assert_eq!(w, stretched(s));
        let finest = grid(least, 2.0);
        assert!(objective(s) < objective(least));
        assert!(
            (s / finest - 1.0).abs() < 0.02,
            "golden section at {s}, the grid's least at {finest}"
        );
    }
}
