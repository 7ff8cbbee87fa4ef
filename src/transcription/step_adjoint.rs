//! The gradient of a weighted sum of one step's outputs, `∇_z (ωᵀ y(z))`,
//! by reverse mode (the robots' adjoint code): what single shooting's
//! adjoint sweep needs of each step for the Lagrangian's gradient, and,
//! run in first-order duals seeded along each input, the step's Hessian
//! `∇²_z (ωᵀ y)` one column per pass (forward over reverse), for both
//! transcriptions. The forward-mode Jacobian ([`StepModel::jacobian`])
//! costs about 6 real evaluations of the step for the arm's 10 inputs, the
//! adjoint about 2; the hyper-dual Hessian, which the tests keep as the
//! reference, 55 passes of about 2.4 each (docs/speed-history.md).

use num_dual::Dual64;

use super::step::{double_integrator, split_input_bars, split_inputs, Outputs, StepModel};
use crate::robot::{c, EndBars, ParallelManipulator, Real, Robot, SerialArm};

/// The buffers of [`StepModel::weighted_gradient`] for a robot of `n`
/// joints, allocated once per transcription.
#[derive(Debug, Clone)]
pub(crate) struct AdjointScratch<T = f64> {
    x1: Vec<T>,
    tau0: Vec<T>,
    tau1: Vec<T>,
    q1_bar: Vec<T>,
    qd1_bar: Vec<T>,
    tau0_bar: Vec<T>,
    tau1_bar: Vec<T>,
    angles0_bar: Vec<(T, T)>,
    angles1_bar: Vec<(T, T)>,
}

impl<T: Real> AdjointScratch<T> {
    pub fn new(n: usize) -> Self {
        let z = c::<T>(0.0);
        Self {
            x1: vec![z; 2 * n],
            tau0: vec![z; n],
            tau1: vec![z; n],
            q1_bar: vec![z; n],
            qd1_bar: vec![z; n],
            tau0_bar: vec![z; n],
            tau1_bar: vec![z; n],
            angles0_bar: vec![(z, z); n],
            angles1_bar: vec![(z, z); n],
        }
    }
}

/// The buffers of [`StepModel::weighted_hessian`]: the adjoint's in duals,
/// and the seeded inputs, the weights and the gradient.
#[derive(Debug, Clone)]
pub(crate) struct HessianScratch {
    adjoint: AdjointScratch<Dual64>,
    z: Vec<Dual64>,
    omega: Vec<Dual64>,
    gz: Vec<Dual64>,
}

impl HessianScratch {
    /// For a robot of `n` joints.
    pub fn new(n: usize) -> Self {
        let o = Outputs { n };
        let (ni, m) = (o.n_inputs(), o.len());
        let z = Dual64::from_re(0.0);
        Self {
            adjoint: AdjointScratch::new(n),
            z: vec![z; ni],
            omega: vec![z; m],
            gz: vec![z; ni],
        }
    }
}

impl StepModel<'_> {
    /// The local Hessian `hk = ∇²_z (ωᵀ y(z))` (row-major, `ni × ni`):
    /// column `i` is the derivative of the adjoint gradient along input `i`
    /// (the gradient in duals), and the two halves of the (exactly
    /// symmetric) matrix are averaged.
    pub(crate) fn weighted_hessian(
        &self,
        z: &[f64],
        omega: &[f64],
        scratch: &mut HessianScratch,
        hk: &mut [f64],
    ) {
        let ni = z.len();
        for (d, &w) in scratch.omega.iter_mut().zip(omega) {
            *d = Dual64::from_re(w);
        }
        for col in 0..ni {
            for (i, d) in scratch.z.iter_mut().enumerate() {
                *d = Dual64::new(z[i], f64::from(u8::from(i == col)));
            }
            let s = &mut *scratch;
            self.weighted_gradient(&s.z, &s.omega, &mut s.adjoint, &mut s.gz);
            for (row, g) in scratch.gz.iter().enumerate() {
                hk[row * ni + col] = g.eps;
            }
        }
        for a in 0..ni {
            for b in a + 1..ni {
                let m = 0.5 * (hk[a * ni + b] + hk[b * ni + a]);
                hk[a * ni + b] = m;
                hk[b * ni + a] = m;
            }
        }
    }

    /// The stage cost's adjoint: `l̄` into `q̄`, `q̇̄`, `τ̄`, and the
    /// singularity term's `d̄` of `det(JJᵀ) = det` (returned).
    #[allow(clippy::too_many_arguments)]
    fn stage_cost_adjoint<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        tau: &[T],
        det: T,
        l_bar: T,
        q_bar: &mut [T],
        qd_bar: &mut [T],
        tau_bar: &mut [T],
    ) -> T {
        let c = self.cost;
        for j in 0..q.len() {
            tau_bar[j] += l_bar * c.effort_weights[j] * tau[j];
            qd_bar[j] += l_bar * c.rate_weights[j] * qd[j];
        }
        if let Some((w, centre)) = &c.centring {
            for j in 0..q.len() {
                q_bar[j] += l_bar * w[j] * (q[j] - centre[j]);
            }
        }
        if c.singularity_weight > 0.0 {
            -l_bar * c.singularity_weight / (det * det)
        } else {
            T::from(0.0)
        }
    }

    /// `gz = ∇_z (ωᵀ y(z))` (length [`Outputs::n_inputs`]) in the scalar
    /// `T`, by the robot's adjoint code.
    pub(crate) fn weighted_gradient<T: Real>(
        &self,
        z: &[T],
        omega: &[T],
        sc: &mut AdjointScratch<T>,
        gz: &mut [T],
    ) {
        match self.robot {
            Robot::Serial(arm) => self.serial_gradient(arm, z, omega, sc, gz),
            Robot::Parallel(pkm) => self.parallel_gradient(pkm, z, omega, sc, gz),
        }
    }

    /// The step cost `h l0` or `h (l0 + l1)/2` (trapezoid): the adjoints of
    /// `l0` and `l1` and the cost's share of `h̄`.
    fn cost_bars<T: Real>(&self, h: T, w_cost: T, l0: T, l1: impl FnOnce() -> T) -> (T, T, T) {
        if self.quadrature == crate::ocp::Quadrature::Trapezoid {
            let l1 = l1();
            (h * w_cost * 0.5, h * w_cost * 0.5, w_cost * (l0 + l1) * 0.5)
        } else {
            (h * w_cost, T::from(0.0), w_cost * l0)
        }
    }

    /// The end state's adjoints `(q̄_{k+1}, q̇̄_{k+1})` taken back through
    /// `q_{k+1} = q_k + h q̇_k + ½ h² v_k`, `q̇_{k+1} = q̇_k + h v_k` into
    /// `gz = (q̄_k, q̇̄_k, v̄_k, h̄)`, `h_bar` the rest of `h̄`.
    fn double_integrator_adjoint<T: Real>(
        z: &[T],
        q1_bar: &[T],
        qd1_bar: &[T],
        mut h_bar: T,
        gz: &mut [T],
    ) {
        let n = q1_bar.len();
        let h = z[3 * n];
        for j in 0..n {
            let (qd0, v) = (z[n + j], z[2 * n + j]);
            gz[j] += q1_bar[j];
            gz[n + j] += h * q1_bar[j] + qd1_bar[j];
            gz[2 * n + j] += h * h * q1_bar[j] * 0.5 + h * qd1_bar[j];
            h_bar += q1_bar[j] * (qd0 + h * v) + qd1_bar[j] * v;
        }
        gz[3 * n] = h_bar;
    }

    fn parallel_gradient<T: Real>(
        &self,
        pkm: &ParallelManipulator,
        z: &[T],
        omega: &[T],
        sc: &mut AdjointScratch<T>,
        gz: &mut [T],
    ) {
        let n = 2;
        let o = Outputs { n };
        let (q0, qd0, v, h) = split_inputs(z, n);
        // The forward values the adjoint reads.
        double_integrator(z, &mut sc.x1);
        let (q1, qd1) = sc.x1.split_at(n);
        let (tau0, tau1) = (&mut sc.tau0, &mut sc.tau1);
        pkm.slider_forces(q0, qd0, v, tau0);
        let mut rates = [T::from(0.0); 2];
        let (_, d1) = pkm.end_of_step(q1, qd1, v, tau1, &mut rates);
        let d0 = pkm.jacobian_determinant(q0);
        let l0 = self.stage_cost_with(q0, qd0, tau0, || d0 * d0);
        let (l0_bar, l1_bar, h_bar) = self.cost_bars(h, omega[Outputs::COST], l0, || {
            self.stage_cost_with(q1, qd1, tau1, || d1 * d1)
        });
        let zero = T::from(0.0);
        gz.fill(zero);
        let (q1_bar, qd1_bar) = (&mut sc.q1_bar, &mut sc.qd1_bar);
        let (tau0_bar, tau1_bar) = (&mut sc.tau0_bar, &mut sc.tau1_bar);
        for j in 0..n {
            // The tip is the platform, `p = q`.
            q1_bar[j] = omega[o.q_next(j)] + omega[o.ee_next(j)];
            qd1_bar[j] = omega[o.qd_next(j)];
            tau0_bar[j] = omega[o.tau_minus(j)];
            tau1_bar[j] = omega[o.tau_plus(j)];
        }
        let (gq0, gqd0, gv) = split_input_bars(gz, n);
        // The cost's `det(JJᵀ) = (det J)²` at either end.
        let m0_bar = self.stage_cost_adjoint(q0, qd0, tau0, d0 * d0, l0_bar, gq0, gqd0, tau0_bar);
        let m1_bar = if self.quadrature == crate::ocp::Quadrature::Trapezoid {
            self.stage_cost_adjoint(q1, qd1, tau1, d1 * d1, l1_bar, q1_bar, qd1_bar, tau1_bar)
        } else {
            zero
        };
        let start = EndBars {
            tau: [tau0_bar[0], tau0_bar[1]],
            rates: [zero, zero],
            margin: zero,
            det: m0_bar * d0 * 2.0,
        };
        pkm.end_adjoint(q0, qd0, v, &start, gq0, gqd0, gv);
        let end = EndBars {
            tau: [tau1_bar[0], tau1_bar[1]],
            rates: [omega[o.rate_next(0)], omega[o.rate_next(1)]],
            margin: omega[o.margin_next(0)],
            det: (omega[o.margin_next(1)] + m1_bar) * d1 * 2.0,
        };
        pkm.end_adjoint(q1, qd1, v, &end, q1_bar, qd1_bar, gv);
        Self::double_integrator_adjoint(z, q1_bar, qd1_bar, h_bar, gz);
    }

    fn serial_gradient<T: Real>(
        &self,
        arm: &SerialArm,
        z: &[T],
        omega: &[T],
        sc: &mut AdjointScratch<T>,
        gz: &mut [T],
    ) {
        let n = arm.dof();
        let o = Outputs { n };
        let (q0, qd0, v, h) = split_inputs(z, n);
        // The forward values the adjoint reads.
        double_integrator(z, &mut sc.x1);
        let (q1, qd1) = sc.x1.split_at(n);
        let (a0, a1) = (arm.angles(q0), arm.angles(q1));
        let (a0, a1) = (a0.get(), a1.get());
        let (tau0, tau1) = (&mut sc.tau0, &mut sc.tau1);
        arm.motor_torque_at(a0, qd0, v, tau0);
        arm.motor_torque_at(a1, qd1, v, tau1);
        let singular = self.cost.singularity_weight > 0.0;
        let det = |a: &[(T, T)]| {
            if singular {
                arm.det_jjt_at(a)
            } else {
                T::from(1.0)
            }
        };
        let (det0, det1) = (det(a0), det(a1));
        let trapezoid = self.quadrature == crate::ocp::Quadrature::Trapezoid;
        let l0 = self.stage_cost_with(q0, qd0, tau0, || det0);
        let (l0_bar, l1_bar, h_bar) = self.cost_bars(h, omega[Outputs::COST], l0, || {
            self.stage_cost_with(q1, qd1, tau1, || det1)
        });
        // Adjoints of the step's two ends.
        let (gq0, gqd0, gv) = split_input_bars(gz, n);
        let zero = T::from(0.0);
        gq0.fill(zero);
        gqd0.fill(zero);
        gv.fill(zero);
        let (q1_bar, qd1_bar) = (&mut sc.q1_bar, &mut sc.qd1_bar);
        let (tau0_bar, tau1_bar) = (&mut sc.tau0_bar, &mut sc.tau1_bar);
        for j in 0..n {
            q1_bar[j] = omega[o.q_next(j)];
            qd1_bar[j] = omega[o.qd_next(j)] + omega[o.rate_next(j)];
            tau0_bar[j] = omega[o.tau_minus(j)];
            tau1_bar[j] = omega[o.tau_plus(j)];
        }
        let (bar0, bar1) = (&mut sc.angles0_bar, &mut sc.angles1_bar);
        bar0.fill((zero, zero));
        bar1.fill((zero, zero));
        let d0_bar = self.stage_cost_adjoint(q0, qd0, tau0, det0, l0_bar, gq0, gqd0, tau0_bar);
        let d1_bar = if trapezoid {
            self.stage_cost_adjoint(q1, qd1, tau1, det1, l1_bar, q1_bar, qd1_bar, tau1_bar)
        } else {
            zero
        };
        if singular {
            arm.det_jjt_adjoint(a0, d0_bar, bar0);
            arm.det_jjt_adjoint(a1, d1_bar, bar1);
        }
        arm.end_effector_adjoint([omega[o.ee_next(0)], omega[o.ee_next(1)]], bar1);
        arm.motor_torque_adjoint(a0, qd0, v, tau0_bar, bar0, gqd0, gv);
        arm.motor_torque_adjoint(a1, qd1, v, tau1_bar, bar1, qd1_bar, gv);
        arm.angles_adjoint(a0, bar0, gq0);
        arm.angles_adjoint(a1, bar1, q1_bar);
        Self::double_integrator_adjoint(z, q1_bar, qd1_bar, h_bar, gz);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transcription::step::JacobianScratch;
    use num_dual::HyperDual64;

    /// Every bundled problem, both robots, and generated arms of 2 and of 10
    /// links (more than the adjoint keeps on the stack): the adjoint
    /// gradient of a weighted sum of the outputs, and its Hessian, against
    /// the forward-mode duals and against central differences, at inputs
    /// spread around the problem's scale, with every output weighted.
    #[test]
    fn the_adjoint_gradient_and_hessian_match_the_duals_and_differences() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
        let mut arms: Vec<(String, crate::ocp::Problem)> = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let p = crate::problem::load(&path).unwrap();
                arms.push((path.display().to_string(), p));
            }
        }
        for links in [2, 10] {
            let case = crate::scaling::cases::arm_text(links, 5);
            let p = crate::problem::parse(&case.text, &case.name, &case.name).unwrap();
            arms.push((case.name, p));
        }
        let mut checked = 0;
        for (label, loaded) in &arms {
            // The file as it is, and with the terms no bundled file has:
            // joint centring, and the arm's rotors behind other gear ratios.
            let mut extended = loaded.clone();
            let n = extended.robot.dof();
            extended.cost.centring = Some((
                (0..n).map(|j| 0.5 + 0.1 * j as f64).collect(),
                (0..n).map(|j| 0.2 * j as f64 - 0.1).collect(),
            ));
            if let Robot::Serial(arm) = &mut extended.robot {
                arm.gear_ratio = (0..n).map(|j| 3.0 + j as f64).collect();
                arm.rotor_inertia = (0..n).map(|j| 1e-3 * (1.0 + j as f64)).collect();
                arm.rotor_damping = (0..n).map(|j| 2e-3 * (1.0 + j as f64)).collect();
            }
            for (p, quadrature) in [
                (loaded, crate::ocp::Quadrature::Left),
                (loaded, crate::ocp::Quadrature::Trapezoid),
                (&extended, crate::ocp::Quadrature::Trapezoid),
            ] {
                let model = StepModel {
                    robot: &p.robot,
                    cost: &p.cost,
                    quadrature,
                };
                let n = p.robot.dof();
                let o = Outputs { n };
                let ni = o.n_inputs();
                for seed in 0..4 {
                    let s = seed as f64;
                    let z: Vec<f64> = (0..ni)
                        .map(|i| match i {
                            // About the task's start (inside the
                            // manipulator's reach).
                            i if i < n => p.task.start[i] + 0.05 * ((i as f64 + s) * 1.7).sin(),
                            // The last seed's velocities are within the
                            // Coulomb smoothing's width, where tanh bends.
                            i if i < 2 * n => {
                                let speed = if seed == 3 { 0.004 } else { 1.5 };
                                speed * ((i as f64 * 0.9 + s) * 2.3).cos()
                            }
                            i if i < 3 * n => 4.0 * ((i as f64 + 2.0 * s) * 0.7).sin(),
                            _ => 0.03 + 0.01 * s,
                        })
                        .collect();
                    let omega: Vec<f64> = (0..o.len())
                        .map(|i| ((i as f64 + 0.5 + s) * 1.3).sin())
                        .collect();
                    let mut gz = vec![0.0; ni];
                    let mut adjoint = AdjointScratch::new(n);
                    model.weighted_gradient(&z, &omega, &mut adjoint, &mut gz);
                    let mut scratch = JacobianScratch::new(ni, o.len());
                    let mut dy = vec![0.0; ni * o.len()];
                    model.jacobian(&z, &mut scratch, &mut dy);
                    let phi = |z: &[f64]| {
                        let mut y = vec![0.0; o.len()];
                        model.eval(z, &mut y);
                        y.iter().zip(&omega).map(|(a, b)| a * b).sum::<f64>()
                    };
                    for i in 0..ni {
                        let dual: f64 = (0..o.len()).map(|r| omega[r] * dy[r * ni + i]).sum();
                        let scale = dual.abs().max(1.0);
                        assert!(
                            (gz[i] - dual).abs() <= 1e-11 * scale,
                            "{}: input {i}: adjoint {} against duals {dual}",
                            label,
                            gz[i]
                        );
                        // The differences are the looser check (the
                        // manipulator's forces lose about five digits to
                        // them at this step); the duals are the tight one.
                        let e = 1e-6 * z[i].abs().max(1e-2);
                        let (mut zp, mut zm) = (z.clone(), z.clone());
                        zp[i] += e;
                        zm[i] -= e;
                        let fd = (phi(&zp) - phi(&zm)) / (2.0 * e);
                        assert!(
                            (gz[i] - fd).abs() <= 1e-4 * scale,
                            "{}: input {i}: adjoint {} against differences {fd}",
                            label,
                            gz[i]
                        );
                    }
                    // The Hessian, forward over reverse, against the
                    // hyper-duals and against differences of the gradient.
                    let mut hs = HessianScratch::new(n);
                    let mut hk = vec![0.0; ni * ni];
                    model.weighted_hessian(&z, &omega, &mut hs, &mut hk);
                    let mut hz = vec![HyperDual64::from(0.0); ni];
                    let mut hy = vec![HyperDual64::from(0.0); o.len()];
                    let mut hyper = vec![0.0; ni * ni];
                    model.hyper_dual_hessian(&z, &omega, &mut hz, &mut hy, &mut hyper);
                    let hscale = hyper.iter().fold(1.0f64, |a, v| a.max(v.abs()));
                    for col in 0..ni {
                        let e = 1e-6 * z[col].abs().max(1e-2);
                        let (mut zp, mut zm) = (z.clone(), z.clone());
                        zp[col] += e;
                        zm[col] -= e;
                        let (mut gp, mut gm) = (vec![0.0; ni], vec![0.0; ni]);
                        model.weighted_gradient(&zp, &omega, &mut adjoint, &mut gp);
                        model.weighted_gradient(&zm, &omega, &mut adjoint, &mut gm);
                        for row in 0..ni {
                            let h = hk[row * ni + col];
                            let exact = hyper[row * ni + col];
                            assert!(
                                (h - exact).abs() <= 1e-10 * hscale,
                                "{}: Hessian ({row}, {col}): adjoint {h} against hyper-duals {exact}",
                                label
                            );
                            let fd = (gp[row] - gm[row]) / (2.0 * e);
                            assert!(
                                (h - fd).abs() <= 1e-4 * hscale,
                                "{}: Hessian ({row}, {col}): adjoint {h} against differences {fd}",
                                label
                            );
                        }
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked >= 4 * 3 * 14, "only {checked} cases checked");
    }
}
