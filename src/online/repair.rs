//! The terminal repair of a plan: the smallest change of the plan's
//! accelerations that ends the motion at rest on the target, its step
//! lengths kept.
//!
//! With the step lengths fixed the double integrator (T4.54) is linear in
//! the accelerations. From rest, joint by joint,
//!
//! ```text
//!     q̇_N = Σ_i h_i v_i,        q_N = q_0 + Σ_i c_i v_i,   c_i = h_i (t_N − t_{i+1}) + ½ h_i²,
//! ```
//!
//! so the change `Δv_{·j}` of least norm that moves `(q_N, q̇_N)` of joint
//! `j` by `(a_j, b_j)` is `[h c] G⁻¹ (b_j, a_j)`, `G` the 2 × 2 Gram matrix
//! of `h` and `c`. A joint target gives `a = q_T − q_N` at once; an
//! end-effector target `p(q_N) = p_T` is met by Gauss–Newton on the
//! posture, `a` the least-norm solution of `J(q_N) a = p_T − p(q_N)` (the
//! redundant arm's free posture moves least). Microseconds for the bundled
//! robots. Nothing else is enforced: the efforts, rates and accelerations
//! of the repaired plan are judged as any point's.

use crate::ocp::{Problem, Target};

/// Gauss–Newton steps on the end-effector target, at most.
const MAX_STEPS: usize = 8;
/// The end-effector error (m) at which the repair stops.
const POSITION_TOLERANCE: f64 = 1e-12;

/// Steps of the transcription's double integrator
/// (`transcription::step::double_integrator`, T4.54), with its
/// packed input and output kept between steps (no allocation per step).
pub struct Integrator {
    z: Vec<f64>,
    next: Vec<f64>,
}

impl Integrator {
    pub fn new(n: usize) -> Self {
        Self {
            z: vec![0.0; 3 * n + 1],
            next: vec![0.0; 2 * n],
        }
    }

    /// `(q, q̇)` moved by the acceleration `v` over `h`, in place.
    pub fn step(&mut self, q: &mut [f64], qd: &mut [f64], v: &[f64], h: f64) {
        let n = q.len();
        self.z[..n].copy_from_slice(q);
        self.z[n..2 * n].copy_from_slice(qd);
        self.z[2 * n..3 * n].copy_from_slice(v);
        self.z[3 * n] = h;
        crate::transcription::step::double_integrator(&self.z, &mut self.next);
        q.copy_from_slice(&self.next[..n]);
        qd.copy_from_slice(&self.next[n..]);
    }
}

/// The terminal state of the double integrator from `q0` at rest under
/// `v` (step-major, `n` joints) and `h`.
fn terminal(q0: &[f64], v: &[f64], h: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = q0.len();
    let (mut q, mut qd) = (q0.to_vec(), vec![0.0; n]);
    let mut integrator = Integrator::new(n);
    for (k, &hk) in h.iter().enumerate() {
        integrator.step(&mut q, &mut qd, &v[k * n..(k + 1) * n], hk);
    }
    (q, qd)
}

/// Moves the accelerations `v` (step-major, within `[lo, hi]` entry by
/// entry) so that the motion from `problem`'s start under the step lengths
/// `h` ends at rest on its target. An entry that the least-norm change
/// would push past its bound is held at the bound and the others carry the
/// rest (an active set, joint by joint). `Err` when the free entries leave
/// no room (fewer than two, or a degenerate Gram matrix) or the posture's
/// Jacobian is singular.
pub fn repair_terminal(
    problem: &Problem,
    v: &mut [f64],
    h: &[f64],
    lo: &[f64],
    hi: &[f64],
) -> Result<(), String> {
    let n = problem.robot.dof();
    let total: f64 = h.iter().sum();
    let mut after = total;
    let c: Vec<f64> = h
        .iter()
        .map(|&hi| {
            after -= hi;
            hi * after + 0.5 * hi * hi
        })
        .collect();
    let q0 = &problem.task.start;
    for _ in 0..MAX_STEPS {
        let (q, qd) = terminal(q0, v, h);
        let dq: Vec<f64> = match &problem.task.target {
            Target::Joints(qt) => qt.iter().zip(&q).map(|(a, b)| a - b).collect(),
            Target::Position(pt) => {
                let p = problem.robot.end_effector(&q);
                let r = [pt[0] - p[0], pt[1] - p[1]];
                if r[0].hypot(r[1]) <= POSITION_TOLERANCE && qd.iter().all(|x| x.abs() < 1e-14) {
                    return Ok(());
                }
                least_norm_posture_step(problem, &q, r)?
            }
        };
        for j in 0..n {
            shift_joint(v, j, n, h, &c, (dq[j], -qd[j]), lo, hi)?;
        }
        if matches!(problem.task.target, Target::Joints(_)) {
            return Ok(());
        }
    }
    Ok(())
}

/// Moves joint `j`'s end by `(Δq, Δq̇)` along the least-norm change of its
/// accelerations, holding at their bounds the entries that would cross them.
#[allow(clippy::too_many_arguments)]
fn shift_joint(
    v: &mut [f64],
    j: usize,
    n: usize,
    h: &[f64],
    c: &[f64],
    (mut dq, mut dqd): (f64, f64),
    lo: &[f64],
    hi: &[f64],
) -> Result<(), String> {
    let steps = h.len();
    let mut free = vec![true; steps];
    for _ in 0..=steps {
        let sum = |f: &dyn Fn(usize) -> f64| (0..steps).filter(|&k| free[k]).map(f).sum::<f64>();
        let (ghh, ghc, gcc) = (
            sum(&|k| h[k] * h[k]),
            sum(&|k| h[k] * c[k]),
            sum(&|k| c[k] * c[k]),
        );
        let det = ghh * gcc - ghc * ghc;
        if free.iter().filter(|&&f| f).count() < 2 || !(det > 1e-14 * ghh * gcc) {
            return Err(
                "the plan's free accelerations leave no room to repair its end within their bounds"
                    .into(),
            );
        }
        let y_h = (gcc * dqd - ghc * dq) / det;
        let y_c = (ghh * dq - ghc * dqd) / det;
        let mut clamped = false;
        let open: Vec<usize> = (0..steps).filter(|&k| free[k]).collect();
        for k in open {
            let i = k * n + j;
            let new = v[i] + y_h * h[k] + y_c * c[k];
            if new < lo[i] || new > hi[i] {
                // Held at its bound: what it moves is no longer asked of the rest.
                let held = new.clamp(lo[i], hi[i]);
                dq -= c[k] * (held - v[i]);
                dqd -= h[k] * (held - v[i]);
                v[i] = held;
                free[k] = false;
                clamped = true;
            }
        }
        if !clamped {
            for k in (0..steps).filter(|&k| free[k]) {
                v[k * n + j] += y_h * h[k] + y_c * c[k];
            }
            return Ok(());
        }
    }
    Err("the repair found no set of free accelerations".into())
}

/// The least-norm `a` with `J(q) a = r`, `J` the 2 × n end-effector
/// Jacobian.
fn least_norm_posture_step(problem: &Problem, q: &[f64], r: [f64; 2]) -> Result<Vec<f64>, String> {
    let n = q.len();
    // The Jacobian's columns by dual numbers, one joint at a time.
    let mut j = [vec![0.0; n], vec![0.0; n]];
    for i in 0..n {
        let qq: Vec<num_dual::Dual64> = q
            .iter()
            .enumerate()
            .map(|(l, &x)| num_dual::Dual64::new(x, if l == i { 1.0 } else { 0.0 }))
            .collect();
        let p = problem.robot.end_effector(&qq);
        j[0][i] = p[0].eps;
        j[1][i] = p[1].eps;
    }
    // J Jᵀ (2 × 2) y = r, a = Jᵀ y.
    let (mut m00, mut m01, mut m11) = (0.0, 0.0, 0.0);
    for i in 0..n {
        m00 += j[0][i] * j[0][i];
        m01 += j[0][i] * j[1][i];
        m11 += j[1][i] * j[1][i];
    }
    let det = m00 * m11 - m01 * m01;
    if !(det.abs() > 1e-12 * (m00 * m11).max(1e-300)) {
        return Err("the end effector's Jacobian is singular at the plan's end".into());
    }
    let y = [
        (m11 * r[0] - m01 * r[1]) / det,
        (m00 * r[1] - m01 * r[0]) / det,
    ];
    Ok((0..n).map(|i| j[0][i] * y[0] + j[1][i] * y[1]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The repaired motion ends at rest on the target, whatever the plan's
    /// end was, on both robots.
    #[test]
    fn a_repaired_plan_ends_at_rest_on_the_target() {
        for name in ["serial3r-line", "pkm-line"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("problems")
                .join(format!("{name}.toml"));
            let p = crate::problem::load(&path).unwrap();
            let (n, steps) = (p.robot.dof(), p.grid.steps);
            let h: Vec<f64> = (0..steps).map(|k| 0.02 + 0.001 * k as f64).collect();
            let mut v: Vec<f64> = (0..steps * n)
                .map(|i| ((i * 7 % 11) as f64 - 5.0) * 0.1)
                .collect();
            // Bounds too tight for the motion are an error, not a panic.
            let tight = (vec![-0.01; steps * n], vec![0.01; steps * n]);
            let mut w = v.clone();
            assert!(repair_terminal(&p, &mut w, &h, &tight.0, &tight.1).is_err());
            let (lo, hi) = (vec![-20.0; steps * n], vec![20.0; steps * n]);
            repair_terminal(&p, &mut v, &h, &lo, &hi).unwrap();
            assert!(
                v.iter().all(|x| (-20.0..=20.0).contains(x)),
                "{name}: a bound is crossed"
            );
            let (q, qd) = terminal(&p.task.start, &v, &h);
            assert!(qd.iter().all(|x| x.abs() < 1e-12), "{name}: q̇_N = {qd:?}");
            let end = p.robot.end_effector(&q);
            let target = match &p.task.target {
                Target::Position(t) => *t,
                Target::Joints(qt) => p.robot.end_effector(qt),
            };
            let err = (end[0] - target[0]).hypot(end[1] - target[1]);
            assert!(err < 1e-10, "{name}: the end is {err} m from the target");
        }
    }
}
