//! Mesh refinement: a problem solved on `N_c` steps starts the same
//! problem on `N > N_c` steps (`trajbench solve --refine-from N_c`).
//!
//! The coarse problem is the fine one with `N_c` steps and its step-length
//! bounds scaled by `N/N_c`, so that the same total times stay reachable
//! (as the scaling study scales them). Its solution carries over in
//! continuous-time terms, whatever the two transcriptions:
//!
//! * **the point**: the fine nodes sit at the coarse grid's node times read
//!   at the fractional index `k·N_c/N` (so a uniform grid stays uniform,
//!   and a variable grid keeps its density); the states there are the
//!   coarse motion's (piecewise-constant accelerations, exact), and each
//!   fine step's acceleration is its velocity change over its length (its
//!   average, inside the bounds wherever the coarse ones are);
//! * **the multipliers**, read as functions of time and interpolated
//!   linearly between the coarse samples: a state adjoint (a costate) and a
//!   step length's bound multiplier keep their size; the multiplier of a
//!   row or bound that holds at one sample or step (limits, accelerations)
//!   is the integral of a multiplier density over a step, and is scaled by
//!   the ratio of the steps' lengths there; the terminal rows and the total
//!   time keep theirs.
//!
//! Via points are placed at sample indices, which a refinement would have
//! to move: a problem with via points is refused.

use std::collections::HashMap;

use trajbench_solvers::{EvalError, Multipliers};

use super::rows::{Family, Row, Source};
use super::{SharedMultipliers, Transcription};
use crate::ocp::guess::Controls;
use crate::ocp::{Problem, TimeGrid};
use crate::trajectory::Trajectory;

/// `problem` on `steps` steps, its step-length bounds scaled by
/// `N/steps`: the coarse problem of a refinement to `problem`. Refused for
/// `steps` not in `2..N`, and for a problem with via points.
pub fn coarse_problem(problem: &Problem, steps: usize) -> Result<Problem, String> {
    let n = problem.grid.steps;
    if steps < 2 || steps >= n {
        return Err(format!(
            "--refine-from {steps}: the coarse grid needs at least 2 steps and fewer than the problem's {n}"
        ));
    }
    if !problem.task.via.is_empty() {
        return Err(format!(
            "--refine-from: {} has via points, which sit at sample indices that a refinement would move",
            problem.name
        ));
    }
    Ok(on_steps(problem, steps))
}

/// `problem` on `steps` steps, its step-length bounds scaled by
/// `N/steps` so that the same total times stay reachable (coarser or
/// finer, unchecked).
pub fn on_steps(problem: &Problem, steps: usize) -> Problem {
    let mut p = problem.clone();
    let factor = p.grid.steps as f64 / steps as f64;
    p.grid.steps = steps;
    p.limits.step.min *= factor;
    p.limits.step.max *= factor;
    p
}

/// The start of `to` from `from`'s solution `w` (multipliers `m`,
/// trajectory `tr`): the point that flies the coarse motion through
/// `to`'s nodes ([`node_times`], [`refined_point`]) and the multipliers
/// carried to them ([`refined_multipliers`]).
pub fn refined_start(
    from: &dyn Transcription,
    w: &[f64],
    m: &Multipliers,
    tr: &Trajectory,
    to: &dyn Transcription,
) -> Result<(Vec<f64>, Multipliers), EvalError> {
    let grid = &to.problem().grid;
    let times = node_times(tr, grid.steps, grid.time_grid);
    let point = refined_point(tr, &times, to);
    let multipliers = refined_multipliers(from, w, m, tr, &times, to)?;
    Ok((point, multipliers))
}

/// The times of `steps + 1` nodes on the coarse trajectory `tr`'s grid:
/// node `k` at the fractional coarse index `k·N_c/N` (exactly `k·T/N` on
/// a uniform grid).
pub fn node_times(tr: &Trajectory, steps: usize, grid: TimeGrid) -> Vec<f64> {
    let coarse = tr.h.len();
    let total = tr.t[coarse];
    (0..=steps)
        .map(|k| match grid {
            TimeGrid::Uniform => total * k as f64 / steps as f64,
            TimeGrid::Variable => {
                let x = (k * coarse) as f64 / steps as f64;
                let j = (x.floor() as usize).min(coarse - 1);
                tr.t[j] + (x - j as f64) * tr.h[j]
            }
        })
        .collect()
}

/// The point of `to` (a problem of `times.len() − 1` steps) that flies the
/// coarse trajectory `tr` through the node times `times` ([`node_times`]),
/// within `to`'s bounds.
pub fn refined_point(tr: &Trajectory, times: &[f64], to: &dyn Transcription) -> Vec<f64> {
    let problem = to.problem();
    let n = problem.robot.dof();
    let steps = times.len() - 1;
    let nodes: Vec<(Vec<f64>, Vec<f64>)> = times.iter().map(|&t| motion_at(tr, t)).collect();
    let h: Vec<f64> = match problem.grid.time_grid {
        TimeGrid::Uniform => vec![times[steps] / steps as f64; steps],
        TimeGrid::Variable => times.windows(2).map(|w| w[1] - w[0]).collect(),
    };
    let mut v = Vec::with_capacity(steps * n);
    for k in 0..steps {
        for j in 0..n {
            v.push((nodes[k + 1].1[j] - nodes[k].1[j]) / h[k]);
        }
    }
    let states: Vec<f64> = nodes
        .iter()
        .flat_map(|(q, qd)| q.iter().chain(qd).copied())
        .collect();
    let mut w = to.point(&Controls { v, h }, &states);
    for (x, (&lo, &hi)) in w
        .iter_mut()
        .zip(to.lower_bounds().iter().zip(to.upper_bounds()))
    {
        *x = x.clamp(lo, hi);
    }
    w
}

/// The multipliers of `to` from those of `from` at its solution `w`
/// (trajectory `tr`), the fine nodes at `times` (see the module's account).
pub fn refined_multipliers(
    from: &dyn Transcription,
    w: &[f64],
    m: &Multipliers,
    tr: &Trajectory,
    times: &[f64],
    to: &dyn Transcription,
) -> Result<Multipliers, EvalError> {
    let coarse = from.shared_multipliers(w, m)?;
    let (a, b) = (from.problem(), to.problem());
    let n = b.robot.dof();
    let (nc, nf) = (a.grid.steps, b.grid.steps);
    if coarse.lambda.len() != shared_equalities(to) {
        return Err(EvalError::Model(format!(
            "a refinement of {} keeps its terminal rows: {} here, {} there",
            a.name,
            coarse.lambda.len(),
            shared_equalities(to)
        )));
    }
    let fine_h: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    // The ratio of the fine step's length to the coarse one's at time t.
    let ratio = |t: f64| length_at(times, &fine_h, t) / length_at(&tr.t, &tr.h, t);
    let mid = |t: &[f64], k: usize| 0.5 * (t[k] + t[k + 1]);

    // Each constraint series of the coarse rows, in time.
    let mut series: HashMap<SeriesKey, Vec<(f64, f64)>> = HashMap::new();
    for (r, &mu) in from.rows().ineq.iter().zip(&coarse.mu) {
        series
            .entry(series_key(r))
            .or_default()
            .push((tr.t[r.sample.min(nc)], mu));
    }
    let mu = to
        .rows()
        .ineq
        .iter()
        .map(|row| {
            let t = times[row.sample.min(nf)];
            let value = series
                .get(&series_key(row))
                .map_or(0.0, |s| interpolate(s, t));
            if pointwise(row.family) {
                value * ratio(t)
            } else {
                value
            }
        })
        .collect();

    let controls = |z: &[f64]| {
        let per_coordinate: Vec<Vec<(f64, f64)>> = (0..n)
            .map(|j| (0..nc).map(|s| (mid(&tr.t, s), z[s * n + j])).collect())
            .collect();
        let mut out = Vec::with_capacity(nf * n + nf);
        for k in 0..nf {
            let t = mid(times, k);
            out.extend(per_coordinate.iter().map(|s| interpolate(s, t) * ratio(t)));
        }
        let hs = &z[nc * n..];
        match b.grid.time_grid {
            // One step length: its multiplier sums every step's share.
            TimeGrid::Uniform => out.push(hs.iter().sum::<f64>() * nf as f64 / nc as f64),
            TimeGrid::Variable => {
                // A uniform coarse grid's one step length shares its bound
                // multiplier among its steps.
                let per_step: Vec<(f64, f64)> = if hs.len() == nc {
                    (0..nc).map(|s| (mid(&tr.t, s), hs[s])).collect()
                } else {
                    vec![(0.0, hs.iter().sum::<f64>() / nc as f64)]
                };
                out.extend((0..nf).map(|k| interpolate(&per_step, mid(times, k))));
            }
        }
        out
    };

    let nx = 2 * n;
    let per_state: Vec<Vec<(f64, f64)>> = (0..nx)
        .map(|i| {
            (1..=nc)
                .map(|s| (tr.t[s], coarse.adjoints[(s - 1) * nx + i]))
                .collect()
        })
        .collect();
    let adjoints = (1..=nf)
        .flat_map(|k| per_state.iter().map(move |s| interpolate(s, times[k])))
        .collect();

    Ok(to.multipliers_from(&SharedMultipliers {
        lambda: coarse.lambda.clone(),
        mu,
        z_lo: controls(&coarse.z_lo),
        z_hi: controls(&coarse.z_hi),
        adjoints,
    }))
}

/// The coarse motion's coordinates and velocities at time `t` (clamped to
/// the motion): the step holding `t`, flown from its start at its constant
/// acceleration.
fn motion_at(tr: &Trajectory, t: f64) -> (Vec<f64>, Vec<f64>) {
    let steps = tr.h.len();
    let j = step_at(&tr.t, t);
    let s = (t - tr.t[j]).clamp(0.0, tr.h[j]);
    if j == steps - 1 && s >= tr.h[j] {
        return (tr.q[steps].clone(), tr.qd[steps].clone());
    }
    let q = (0..tr.q[j].len())
        .map(|i| tr.q[j][i] + s * tr.qd[j][i] + 0.5 * s * s * tr.v[j][i])
        .collect();
    let qd = (0..tr.qd[j].len())
        .map(|i| tr.qd[j][i] + s * tr.v[j][i])
        .collect();
    (q, qd)
}

/// The step of the grid with node times `t` that holds time `x` (the first
/// or last outside them).
fn step_at(t: &[f64], x: f64) -> usize {
    let steps = t.len() - 1;
    t[1..steps].partition_point(|&tk| tk <= x).min(steps - 1)
}

/// The length of the step holding time `x`.
fn length_at(t: &[f64], h: &[f64], x: f64) -> f64 {
    h[step_at(t, x)]
}

/// The series `(t, y)` (in increasing `t`) read at `x`: linear between its
/// points, its end values beyond them; 0 for an empty series.
fn interpolate(series: &[(f64, f64)], x: f64) -> f64 {
    match series {
        [] => 0.0,
        [(_, y)] => *y,
        _ => {
            let i = series.partition_point(|&(t, _)| t <= x);
            if i == 0 {
                return series[0].1;
            }
            if i == series.len() {
                return series[i - 1].1;
            }
            let ((t0, y0), (t1, y1)) = (series[i - 1], series[i]);
            if t1 > t0 {
                y0 + (y1 - y0) * (x - t0) / (t1 - t0)
            } else {
                y1
            }
        }
    }
}

/// A constraint series: rows of one family, output, side and component,
/// at different samples.
type SeriesKey = (Family, Option<usize>, bool, usize);

/// The series `r` is a sample of.
fn series_key(r: &Row) -> SeriesKey {
    let output = match r.source {
        Source::Local { output, .. } => Some(output),
        Source::TotalTime => None,
    };
    (r.family, output, r.sign > 0.0, r.component)
}

/// Whether a family's rows hold at single samples of the motion, so that
/// their multipliers integrate a density over a step.
fn pointwise(family: Family) -> bool {
    !matches!(
        family,
        Family::TerminalPosition | Family::TerminalVelocity | Family::ViaPoint | Family::TotalTime
    )
}

/// The equality rows both transcriptions share (all but the defects).
fn shared_equalities(t: &dyn Transcription) -> usize {
    t.rows()
        .eq
        .iter()
        .filter(|r| r.family != Family::Defect)
        .count()
}
