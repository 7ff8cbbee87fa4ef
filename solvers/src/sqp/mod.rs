//! SQP on Clarabel (docs/formulation.md §4.3): a line-search SQP whose QP
//! subproblems (`qp.rs`) Clarabel solves, globalized by a filter
//! (`filter.rs`) backed by the ℓ1 merit function
//! `φ_ν = f + ν(‖c‖₁ + ‖max(g, 0)‖₁)` with Armijo backtracking (or by the
//! merit alone), with an elastic (ℓ1-relaxed) QP whenever a QP is not
//! solved. `B` is the exact Lagrangian Hessian made positive definite, or
//! damped BFGS.
//! Multipliers come from the QP duals; convergence is decided by the
//! common KKT evaluator. The iteration (`state.rs`) is a state of the
//! common driver: its judged point is the one the last step reached, and
//! moving on builds `B`, solves the QP and searches along its step.

mod convexify;
mod filter;
mod qp;
pub mod settings;
mod state;

use std::time::Instant;

pub use settings::{Convexification, Globalization, HessianKind, SqpSettings};

use crate::driver::{drive, Run};
use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::SolveOptions;
use crate::result::{Iterations, Multipliers, SolveResult};
use state::Sqp;

/// Below this primal infeasibility (near a solution, where the duals tell
/// the active set), where `H + ρAᵀA` is not positive definite `B` is the
/// least blend of `H` with its convexification that `ρAᵀA` completes
/// (`BLENDS`), and the merit is non-monotone. (Also
/// requiring a full last step, or stationarity ≤ 1e-3, was tried: either
/// keeps pkm-line-n10 from converging.)
const LOCAL_PHASE: f64 = 1e-4;

/// The blends `t` of `B = H + t(C − H)` between the exact Hessian `H` and
/// its element-wise convexification `C`, tried in turn where `H + ρAᵀA` is
/// not positive definite. Per element, `t` scales each negative eigenvalue
/// by `1 − 2t` (clipped to zero at ½, mirrored at 1) and leaves the positive
/// ones; with the active constraints' `ρAᵀA` a small blend often suffices,
/// and the less `B` departs from `H` the nearer the step is to Newton's.
/// Mirroring at once (t = 1 alone) made the steps converge linearly: on
/// serial3r-line 1000 full steps did not reach 1e-6 stationarity; with
/// these five it converges in 223 (one sweep of the 12 bundled problems:
/// 12 converge, against 10). Only in the local phase: when the far field
/// had no `ρAᵀA` to complete a blend below 1, `B` was nearly singular along
/// the stages' negative curvature there, and with the blends there too
/// pkm-line ended `insufficient_progress` (not tried again since the far
/// field has its `ρAᵀA`).
const BLENDS: [f64; 5] = [0.1, 0.25, 0.5, 0.75, 1.0];

/// A multiplier above this fraction of the largest counts as active.
const ACTIVE_DUAL: f64 = 1e-6;

/// The QP is solved to this fraction of the current KKT error (between
/// Clarabel's default 1e-8 and 1e-11): near a solution the QP duals' error
/// would otherwise be the floor of the stationarity (at the default
/// tolerance about 300 times that tolerance, relative to multipliers of
/// 1e3–1e4), while tight QPs far from it cost Clarabel iterations at
/// large N for nothing — an inexact SQP's forcing sequence.
const QP_FORCING: f64 = 1e-4;

/// In the local phase, an iteration that does not bring the stationarity
/// below this fraction of the last one tightens the QP tolerance a
/// hundredfold (to 1e-11 at most): where the forcing above is not enough,
/// the stall of the stationarity says that the QP duals are its floor.
const STALL_RATIO: f64 = 0.5;
const STALL_TIGHTENING: f64 = 1e-2;
/// Only a stall below this stationarity counts (above it the SQP is still
/// finding its way, and its stationarity goes up and down for other reasons).
const STALL_ZONE: f64 = 1e-3;

/// Merits remembered by the non-monotone line search of the local phase.
const NONMONOTONE_MEMORY: usize = 4;

/// A step lands on a bound it ends within this distance of (relative to
/// the bound's size): Clarabel, an interior-point method, stops just short
/// of a bound its step reaches (within its tolerance, ~1e-8).
const LANDING_BAND: f64 = 1e-7;

/// A feasible point that is not stationary is tried with every variable
/// within this distance of a bound that the Lagrangian's gradient pushes
/// against moved onto it ([`snap_onto_bounds`]). A wider landing band
/// instead (1e-6) kept serial3r-heavy (single shooting) and
/// serial3r-energy-only (multiple shooting) from converging.
const SNAP_BAND: f64 = 1e-5;

/// Gauss–Newton steps at most that bring a snapped point back onto the
/// constraints (one for linear ones).
const RESTORATION_STEPS: usize = 3;

/// Whether `x` lies within `band` of the finite bound `b` (relative to `b`).
fn near_bound(x: f64, b: f64, band: f64) -> bool {
    b.is_finite() && (x - b).abs() <= band * b.abs().max(1.0)
}

/// `out`: `w` with every variable that lies within [`SNAP_BAND`] of a bound,
/// but not on it, and that the gradient `r` of the Lagrangian pushes against
/// that bound, moved onto it. Returns whether any was moved.
fn snap_onto_bounds(w: &[f64], r: &[f64], lo: &[f64], hi: &[f64], out: &mut [f64]) -> bool {
    let mut moved = false;
    for j in 0..w.len() {
        out[j] = w[j];
        for (b, pushes) in [(lo[j], r[j] > 0.0), (hi[j], r[j] < 0.0)] {
            if pushes && w[j] != b && near_bound(w[j], b, SNAP_BAND) {
                out[j] = b;
                moved = true;
            }
        }
    }
    moved
}

/// `wt`: the point `w + α d` projected into the bounds, each variable that
/// ends within [`LANDING_BAND`] of a bound placed on it.
fn land(w: &[f64], d: &[f64], alpha: f64, lo: &[f64], hi: &[f64], wt: &mut [f64]) {
    for j in 0..w.len() {
        let x = (w[j] + alpha * d[j]).clamp(lo[j], hi[j]);
        wt[j] = if near_bound(x, lo[j], LANDING_BAND) {
            lo[j]
        } else if near_bound(x, hi[j], LANDING_BAND) {
            hi[j]
        } else {
            x
        };
    }
}

/// `‖c‖₁ + ‖max(g, 0)‖₁`.
fn infeasibility_l1(c: &[f64], g: &[f64]) -> f64 {
    c.iter().map(|v| v.abs()).sum::<f64>() + g.iter().map(|v| v.max(0.0)).sum::<f64>()
}

/// The point's evaluations.
struct Eval {
    f: f64,
    c: Vec<f64>,
    g: Vec<f64>,
}

fn evaluate(nlp: &dyn Nlp, w: &[f64], e: &mut Eval) -> Result<(), EvalError> {
    e.f = nlp.objective(w)?;
    nlp.constraints(w, &mut e.c, &mut e.g)?;
    if !e.f.is_finite() || e.c.iter().chain(&e.g).any(|v| !v.is_finite()) {
        return Err(EvalError::NonFinite {
            quantity: crate::Quantity::Objective,
            index: 0,
        });
    }
    Ok(())
}

/// Solves `nlp` from `w0` (projected into the bounds), the multipliers
/// starting at `warm` when given (else zero).
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    warm: Option<&Multipliers>,
    settings: &SqpSettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    crate::options::check_start(nlp, w0, options)?;
    let run = Run::new(options, observer);
    let mut state = Sqp::new(nlp, w0, warm, settings, run.deadline)?;
    Ok(drive(&mut state, run))
}

/// One QP solve, timed and counted (an inner iteration; Clarabel's
/// interior-point iterations).
fn timed_qp(
    qps: &mut qp::QpWorkspace,
    lin: &qp::Linearization<'_>,
    settings: &SqpSettings,
    tolerance: f64,
    qp_time: &mut std::time::Duration,
    iterations: &mut Iterations,
) -> Option<qp::QpStep> {
    let t = Instant::now();
    let step = qps.solve(
        lin,
        settings.elastic_penalty,
        settings.qp_max_iterations,
        tolerance,
    );
    *qp_time += t.elapsed();
    iterations.qp = qps.interior_iterations;
    iterations.inner += 1;
    step
}

/// Powell's damped BFGS update of the dense `B` (stays positive definite).
fn damped_bfgs(b: &mut [f64], n: usize, s: &[f64], y: &[f64]) {
    let bs: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| b[i * n + j] * s[j]).sum())
        .collect();
    let sbs: f64 = s.iter().zip(&bs).map(|(a, b)| a * b).sum();
    if !(sbs > 0.0) {
        return;
    }
    let sy: f64 = s.iter().zip(y).map(|(a, b)| a * b).sum();
    let theta = if sy >= 0.2 * sbs {
        1.0
    } else {
        0.8 * sbs / (sbs - sy)
    };
    let r: Vec<f64> = (0..n)
        .map(|i| theta * y[i] + (1.0 - theta) * bs[i])
        .collect();
    let sr: f64 = s.iter().zip(&r).map(|(a, b)| a * b).sum();
    if !(sr > 0.0) {
        return;
    }
    for i in 0..n {
        for j in 0..n {
            b[i * n + j] += r[i] * r[j] / sr - bs[i] * bs[j] / sbs;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_variables_pushed_against_a_near_bound_are_snapped() {
        let lo = [0.0, 0.0, 0.0, f64::NEG_INFINITY, 0.0];
        let hi = [3.0, 3.0, 3.0, 3.0, 1.0];
        // Just inside hi, pushed up; just inside hi, pulled down; on lo;
        // just inside an infinite lo with r pushing down; far from both.
        let w = [3.0 - 3.5e-7, 3.0 - 3.5e-7, 0.0, -1e-30, 0.5];
        let r = [-1.0, 1.0, 1.0, 1.0, -1.0];
        let mut out = [f64::NAN; 5];
        assert!(snap_onto_bounds(&w, &r, &lo, &hi, &mut out));
        assert_eq!(out, [3.0, w[1], 0.0, w[3], 0.5]);
        // Beyond the band (relative to the bound's size): untouched.
        let w = [3.0 - 4.0 * SNAP_BAND, 0.5, 0.0, 0.0, 0.5];
        assert!(!snap_onto_bounds(&w, &r, &lo, &hi, &mut out));
        assert_eq!(out, w);
    }
}
