//! The local function of one step (docs/formulation.md §2.1–§2.2). Every cost term
//! and every constraint row of the problem is a function of exactly one
//! step's local input `z_k = (q_k, q̇_k, v_k, h_k)`; this module evaluates
//! all of them, generically in the scalar so that their derivatives with
//! respect to `z_k` are exact.

use num_dual::DualSVec64;
#[cfg(test)]
use num_dual::HyperDual64;

use crate::ocp::{Cost, Quadrature};
use crate::robot::{Real, Robot};

/// The widths (directions per forward-mode pass) that
/// [`StepModel::jacobian`] can use: a pass costs about one plus its width in
/// real evaluations, and [`JacobianScratch::new`] takes the width that
/// costs least for the step's inputs — 8 for the manipulator's 7 inputs (one
/// pass), 10 for the 3R arm's 10 (one pass instead of two of 8: callgrind,
/// the ALD on serial3r-line-uniform, 5.40 → 4.48 G instructions in the step
/// Jacobians; a width of 12 took 5.15 G).
const NARROW: usize = 8;
const WIDE: usize = 10;

/// Dual-number scratch of [`StepModel::jacobian`] for the chosen width:
/// the inputs `z` and the outputs `y` of one step.
#[derive(Debug, Clone)]
pub(crate) enum JacobianScratch {
    Narrow(Vec<DualSVec64<NARROW>>, Vec<DualSVec64<NARROW>>),
    Wide(Vec<DualSVec64<WIDE>>, Vec<DualSVec64<WIDE>>),
}

impl JacobianScratch {
    /// Scratch for `inputs` inputs and `outputs` outputs, at the cheaper
    /// width (`⌈inputs/width⌉ · (1 + width)`; the narrow one on a tie).
    pub fn new(inputs: usize, outputs: usize) -> Self {
        fn zeros<const W: usize>(len: usize) -> Vec<DualSVec64<W>> {
            vec![DualSVec64::from_re(0.0); len]
        }
        let cost = |width: usize| inputs.div_ceil(width) * (1 + width);
        if cost(WIDE) < cost(NARROW) {
            Self::Wide(zeros(inputs), zeros(outputs))
        } else {
            Self::Narrow(zeros(inputs), zeros(outputs))
        }
    }
}

/// The positions of the local outputs `y_k` (physical units).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Outputs {
    pub n: usize,
}

impl Outputs {
    /// The step's cost `E_k` (its share of the objective).
    pub const COST: usize = 0;
    /// `τ_k⁻ = ID(q_k, q̇_k, v_k)`.
    pub fn tau_minus(&self, j: usize) -> usize {
        1 + j
    }
    /// `τ_k⁺ = ID(q_{k+1}, q̇_{k+1}, v_k)`.
    pub fn tau_plus(&self, j: usize) -> usize {
        1 + self.n + j
    }
    /// `q_{k+1} = q_k + h q̇_k + ½ h² v_k`.
    pub fn q_next(&self, j: usize) -> usize {
        1 + 2 * self.n + j
    }
    /// `q̇_{k+1} = q̇_k + h v_k`.
    pub fn qd_next(&self, j: usize) -> usize {
        1 + 3 * self.n + j
    }
    /// Actuator rates `J_a(q_{k+1}) q̇_{k+1}`.
    pub fn rate_next(&self, j: usize) -> usize {
        1 + 4 * self.n + j
    }
    /// End-effector position `p(q_{k+1})`.
    pub fn ee_next(&self, axis: usize) -> usize {
        1 + 5 * self.n + axis
    }
    /// Parallel manipulator at `q_{k+1}`: `s_1 s_2` (i = 0), `det J²` (i = 1).
    pub fn margin_next(&self, i: usize) -> usize {
        3 + 5 * self.n + i
    }
    #[allow(clippy::len_without_is_empty)]
    pub fn len(&self) -> usize {
        5 + 5 * self.n
    }
    /// Local inputs `z = (q, q̇, v, h)`: `3n + 1`.
    pub fn n_inputs(&self) -> usize {
        3 * self.n + 1
    }

    /// Whether `output` follows from the step's end state alone (`q_{k+1}`,
    /// `q̇_{k+1}`, the tip position), without the inverse dynamics.
    pub fn is_end_state(&self, output: usize) -> bool {
        (self.q_next(0)..self.rate_next(0)).contains(&output)
            || output == self.ee_next(0)
            || output == self.ee_next(1)
    }

    /// Output `output` (one [`Outputs::is_end_state`] accepts) from the end
    /// state `x1 = (q_{k+1}, q̇_{k+1})`, as the step function computes it.
    pub fn from_end_state(&self, output: usize, x1: &[f64], robot: &Robot) -> f64 {
        if output < self.rate_next(0) {
            x1[output - self.q_next(0)]
        } else {
            robot.end_effector(&x1[..self.n])[output - self.ee_next(0)]
        }
    }
}

/// What the step function needs of the problem.
#[derive(Debug, Clone, Copy)]
pub struct StepModel<'a> {
    pub robot: &'a Robot,
    pub cost: &'a Cost,
    pub quadrature: Quadrature,
}

impl StepModel<'_> {
    /// The stage cost (T3.13, T4.48, T6.19)
    /// `ℓ = ½τᵀUτ + ½q̇ᵀQq̇ + ι + δϖ(q) + ½(q − q̄)ᵀW(q − q̄)`, `ϖ = 1/det(JJᵀ)`.
    pub fn stage_cost<T: Real>(&self, q: &[T], qd: &[T], tau: &[T]) -> T {
        self.stage_cost_with(q, qd, tau, || self.robot.manipulability_squared(q))
    }

    /// [`StepModel::stage_cost`] with `det(JJᵀ)` from `manipulability`
    /// (called only if the singularity weight is positive).
    pub(crate) fn stage_cost_with<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        tau: &[T],
        manipulability: impl FnOnce() -> T,
    ) -> T {
        let c = self.cost;
        let mut l = T::from(c.time_weight);
        for j in 0..q.len() {
            l += tau[j] * tau[j] * (0.5 * c.effort_weights[j])
                + qd[j] * qd[j] * (0.5 * c.rate_weights[j]);
        }
        if c.singularity_weight > 0.0 {
            l += manipulability().recip() * c.singularity_weight;
        }
        if let Some((w, centre)) = &c.centring {
            for j in 0..q.len() {
                let d = q[j] - centre[j];
                l += d * d * (0.5 * w[j]);
            }
        }
        l
    }

    /// The energy integrand `½τᵀUτ + ½q̇ᵀQq̇` (what reports call energy).
    pub fn energy_rate(&self, qd: &[f64], tau: &[f64]) -> f64 {
        let c = self.cost;
        (0..qd.len())
            .map(|j| {
                0.5 * (c.effort_weights[j] * tau[j] * tau[j] + c.rate_weights[j] * qd[j] * qd[j])
            })
            .sum()
    }

    /// Evaluates every local output of one step into `out` (length
    /// [`Outputs::len`]) from `z = (q_k, q̇_k, v_k, h_k)`.
    pub fn eval<T: Real>(&self, z: &[T], out: &mut [T]) {
        let n = self.robot.dof();
        let o = Outputs { n };
        let (q0, qd0, v, h) = split_inputs(z, n);
        // Exact double-integrator step (T4.54).
        double_integrator(z, &mut out[o.q_next(0)..o.rate_next(0)]);
        let (head, tail) = out.split_at_mut(1 + 2 * n);
        let (x1, tail) = tail.split_at_mut(2 * n);
        let (q1, qd1) = x1.split_at(n);
        let (cost, taus) = head.split_at_mut(1);
        let (tau0, tau1) = taus.split_at_mut(n);
        let trapezoid = self.quadrature == Quadrature::Trapezoid;
        // Efforts at both ends of the step, with the step's acceleration
        // (T4.52), the end state's outputs and the stage costs at both ends.
        let (p, margins, l0, l1) = match self.robot {
            // The manipulator's end-state outputs share its legs.
            Robot::Parallel(pkm) => {
                self.robot.inverse_dynamics(q0, qd0, v, tau0);
                let (margin, d) = pkm.end_of_step(q1, qd1, v, tau1, &mut tail[..n]);
                let l0 = self.stage_cost(q0, qd0, tau0);
                let l1 = trapezoid.then(|| self.stage_cost(q1, qd1, tau1));
                (self.robot.end_effector(q1), [margin, d * d], l0, l1)
            }
            // Each end's link angles serve its efforts, position and cost.
            Robot::Serial(arm) => {
                let (a0, a1) = (arm.angles(q0), arm.angles(q1));
                let (a0, a1) = (a0.get(), a1.get());
                arm.motor_torque_at(a0, qd0, v, tau0);
                arm.motor_torque_at(a1, qd1, v, tau1);
                self.robot.actuator_rates(q1, qd1, &mut tail[..n]);
                let l0 = self.stage_cost_with(q0, qd0, tau0, || arm.det_jjt_at(a0));
                let l1 =
                    trapezoid.then(|| self.stage_cost_with(q1, qd1, tau1, || arm.det_jjt_at(a1)));
                let zero = T::from(0.0);
                (arm.end_effector_at(a1), [zero, zero], l0, l1)
            }
        };
        tail[n] = p[0];
        tail[n + 1] = p[1];
        tail[n + 2] = margins[0];
        tail[n + 3] = margins[1];
        cost[Outputs::COST] = match l1 {
            Some(l1) => h * 0.5 * (l0 + l1),
            None => h * l0,
        };
    }
}

/// A step's inputs `z = (q_k, q̇_k, v_k, h_k)` for `n` joints.
pub(crate) fn split_inputs<T: Copy>(z: &[T], n: usize) -> (&[T], &[T], &[T], T) {
    let (q0, rest) = z.split_at(n);
    let (qd0, rest) = rest.split_at(n);
    let (v, h) = rest.split_at(n);
    (q0, qd0, v, h[0])
}

/// The adjoints `(q̄_k, q̇̄_k, v̄_k)` of a step's inputs in `gz` (its
/// `h̄_k`, the last entry, left out), for `n` joints.
pub(crate) fn split_input_bars<T>(gz: &mut [T], n: usize) -> (&mut [T], &mut [T], &mut [T]) {
    let (q0, rest) = gz.split_at_mut(n);
    let (qd0, rest) = rest.split_at_mut(n);
    let (v, _) = rest.split_at_mut(n);
    (q0, qd0, v)
}

/// The end state `x_{k+1} = (q_{k+1}, q̇_{k+1})` of a step from its inputs
/// `z = (q_k, q̇_k, v_k, h_k)`: the exact double-integrator step (T4.54),
/// `q_{k+1} = q_k + h q̇_k + ½ h² v_k`, `q̇_{k+1} = q̇_k + h v_k`.
pub(crate) fn double_integrator<T: Real>(z: &[T], next: &mut [T]) {
    let n = (z.len() - 1) / 3;
    let (q0, qd0, v, h) = split_inputs(z, n);
    for j in 0..n {
        next[j] = q0[j] + h * qd0[j] + h * h * v[j] * 0.5;
        next[n + j] = qd0[j] + h * v[j];
    }
}

impl StepModel<'_> {
    /// The local Jacobian `∂y/∂z` at `z` into `dy` (row-major, one row of
    /// `z.len()` per output), by forward-mode dual numbers, as many input
    /// directions per pass as the scratch's width.
    pub(crate) fn jacobian(&self, z: &[f64], scratch: &mut JacobianScratch, dy: &mut [f64]) {
        match scratch {
            JacobianScratch::Narrow(zd, yd) => self.jacobian_in_passes(z, zd, yd, dy),
            JacobianScratch::Wide(zd, yd) => self.jacobian_in_passes(z, zd, yd, dy),
        }
    }

    fn jacobian_in_passes<const W: usize>(
        &self,
        z: &[f64],
        zd: &mut [DualSVec64<W>],
        yd: &mut [DualSVec64<W>],
        dy: &mut [f64],
    ) {
        let ni = z.len();
        for c0 in (0..ni).step_by(W) {
            for (i, d) in zd.iter_mut().enumerate() {
                let re = DualSVec64::<W>::from_re(z[i]);
                *d = if (c0..c0 + W).contains(&i) {
                    re.derivative(i - c0)
                } else {
                    re
                };
            }
            self.eval(zd, yd);
            let width = W.min(ni - c0);
            for (o, yo) in yd.iter().enumerate() {
                let row = &mut dy[o * ni + c0..o * ni + c0 + width];
                match &yo.eps.0 {
                    Some(e) => row.iter_mut().enumerate().for_each(|(l, r)| *r = e[l]),
                    None => row.fill(0.0),
                }
            }
        }
    }

    /// The local Hessian `∇²_z (ωᵀy)` at `z` into `hk` (row-major, `ni × ni`),
    /// by hyper-dual numbers, one pair of input directions per evaluation:
    /// the reference the adjoint Hessian ([`StepModel::weighted_hessian`])
    /// is tested against. `hz` and `hy` are scratch of the lengths of `z`
    /// and of the outputs.
    #[cfg(test)]
    pub(crate) fn hyper_dual_hessian(
        &self,
        z: &[f64],
        omega: &[f64],
        hz: &mut [HyperDual64],
        hy: &mut [HyperDual64],
        hk: &mut [f64],
    ) {
        let ni = z.len();
        for a in 0..ni {
            for b in a..ni {
                for (i, d) in hz.iter_mut().enumerate() {
                    *d = HyperDual64::new(
                        z[i],
                        f64::from(u8::from(i == a)),
                        f64::from(u8::from(i == b)),
                        0.0,
                    );
                }
                self.eval(hz, hy);
                let h: f64 = omega
                    .iter()
                    .zip(hy.iter())
                    .map(|(w, y)| w * y.eps1eps2)
                    .sum();
                hk[a * ni + b] = h;
                hk[b * ni + a] = h;
            }
        }
    }
}

impl Outputs {
    /// A name for local output `o`, for messages.
    pub fn name(&self, o: usize) -> String {
        let n = self.n;
        match o {
            0 => "step cost".into(),
            o if o < 1 + n => format!("effort τ⁻[{}]", o - 1),
            o if o < 1 + 2 * n => format!("effort τ⁺[{}]", o - 1 - n),
            o if o < 1 + 3 * n => format!("coordinate q[{}]", o - 1 - 2 * n),
            o if o < 1 + 4 * n => format!("velocity q̇[{}]", o - 1 - 3 * n),
            o if o < 1 + 5 * n => format!("actuator rate[{}]", o - 1 - 4 * n),
            o if o < 3 + 5 * n => format!("end-effector position[{}]", o - 1 - 5 * n),
            o => format!("singularity margin[{}]", o - 3 - 5 * n),
        }
    }
}
