//! Robot models (docs/formulation.md §1), generic over the scalar type so that every
//! derivative the optimizer sees is exact (forward-mode dual numbers of
//! `num-dual`, no finite differences).
//!
//! A robot has generalized coordinates `q ∈ Rⁿ`, an end-effector position
//! `p(q) ∈ R²` and an inverse dynamics split in two steps:
//!
//! * the generalized force `M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q̇)` (T3.1, T5.2),
//! * the actuator efforts that are limited and costed (motor torques behind
//!   a gear for the serial arm, T5.B4–B8; slider forces `τ = J⁻ᵀ F` for the
//!   parallel manipulator).

mod parallel;
mod parallel_adjoint;
mod serial;
mod serial_adjoint;

pub use parallel::ParallelManipulator;
pub use parallel_adjoint::EndBars;
pub use serial::{Angles, SerialArm};

use num_dual::DualNum;

/// The scalar types the models are written for: `f64` and the dual numbers
/// of `num-dual` over `f64`.
pub trait Real: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Real for T {}

/// Lifts an `f64` constant into the scalar type.
#[inline]
pub(crate) fn c<T: Real>(v: f64) -> T {
    T::from(v)
}

/// `tanh(x)` from two real exponentials: the Taylor expansion
/// `t + t′δ + ½t″δ²` about the real part `r` (`δ = x − r`), exact for the
/// scalars the model is evaluated in — reals, first-order duals (gradients,
/// Jacobians) and hyper-duals (Hessians), where `δ³ = 0`. With
/// `e = exp(−2|r|)` and `m = expm1(−2|r|)`: `|t| = −m/(2 + m)` and
/// `t′ = sech² r = 4e/(1 + e)²`, both accurate to a few ulps at every `r`
/// (`1 − t²` and `1 + m` are not, for large `|r|`), and finite where `cosh`
/// overflows. num-dual's `tanh` of a dual is `sinh/cosh`: four libm calls
/// and a dual division, 13 % of serial3r-line's ALD solve (perf).
/// Higher-order scalars take num-dual's.
pub(crate) fn tanh<T: Real>(x: T) -> T {
    if T::NDERIV > 2 {
        return x.tanh();
    }
    let r = x.re();
    let (e, m) = ((-2.0 * r.abs()).exp(), (-2.0 * r.abs()).exp_m1());
    let t = (-m / (2.0 + m)).copysign(r);
    let d1 = 4.0 * e / ((1.0 + e) * (1.0 + e));
    let d2 = -2.0 * t * d1;
    let delta = x - r;
    T::from(t) + delta * d1 + delta * delta * (0.5 * d2)
}

/// The robots of the thesis.
#[derive(Debug, Clone, PartialEq)]
pub enum Robot {
    /// The planar serial nR arm (§1.1).
    Serial(SerialArm),
    /// The 2-DOF planar parallel manipulator (§1.2).
    Parallel(ParallelManipulator),
}

impl Robot {
    /// Number of generalized coordinates `n`.
    pub fn dof(&self) -> usize {
        match self {
            Robot::Serial(a) => a.dof(),
            Robot::Parallel(_) => 2,
        }
    }

    /// Number of actuators (equal to `n` for both robots).
    pub fn n_actuators(&self) -> usize {
        self.dof()
    }

    /// A length that sets the scale of the workspace: `Σ L_i` for the arm,
    /// the leg length `L` for the manipulator (docs/formulation.md §2.4 scales
    /// position rows by it when there is no workspace box).
    pub fn reach(&self) -> f64 {
        match self {
            Robot::Serial(a) => a.lengths.iter().sum(),
            Robot::Parallel(p) => p.leg_length,
        }
    }

    /// The end-effector position `p(q)` (T5.1; `p = q` for the manipulator).
    pub fn end_effector<T: Real>(&self, q: &[T]) -> [T; 2] {
        match self {
            Robot::Serial(a) => a.end_effector(q),
            Robot::Parallel(_) => [q[0], q[1]],
        }
    }

    /// The generalized force `M q̈ + C q̇ + G (+ F(q̇) if `friction`)`.
    pub fn generalized_force<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        friction: bool,
        out: &mut [T],
    ) {
        match self {
            Robot::Serial(a) => a.joint_torque(q, qd, qdd, friction, out),
            Robot::Parallel(p) => p.generalized_force(q, qd, qdd, out),
        }
    }

    /// The actuator efforts `τ = ID(q, q̇, q̈)` that are limited and costed
    /// (motor torques for the arm, slider forces for the manipulator).
    pub fn inverse_dynamics<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], out: &mut [T]) {
        match self {
            Robot::Serial(a) => a.motor_torque(q, qd, qdd, out),
            Robot::Parallel(p) => p.slider_forces(q, qd, qdd, out),
        }
    }

    /// The actuator rates `l̇ = J_a(q) q̇` (`J_a = I` for the arm, `J` for
    /// the manipulator).
    pub fn actuator_rates<T: Real>(&self, q: &[T], qd: &[T], out: &mut [T]) {
        match self {
            Robot::Serial(_) => out.copy_from_slice(qd),
            Robot::Parallel(p) => p.slider_rates(q, qd, out),
        }
    }

    /// `det(J Jᵀ)` of the end-effector Jacobian (T3.11); its inverse is the
    /// singularity function `ϖ(q)`.
    pub fn manipulability_squared<T: Real>(&self, q: &[T]) -> T {
        match self {
            Robot::Serial(a) => a.det_jjt(q),
            Robot::Parallel(p) => {
                let d = p.jacobian_determinant(q);
                d * d
            }
        }
    }

    /// The potential energy `V(q)` with `G = ∂V/∂q`.
    pub fn potential_energy<T: Real>(&self, q: &[T]) -> T {
        match self {
            Robot::Serial(a) => a.potential_energy(q),
            Robot::Parallel(p) => p.potential_energy(q),
        }
    }

    /// The mass matrix `M(q)` (row-major `n × n`), column `j` being the
    /// generalized force of the unit acceleration `e_j` at rest, less gravity.
    pub fn mass_matrix<T: Real>(&self, q: &[T]) -> Vec<T> {
        let n = self.dof();
        let zero = vec![c::<T>(0.0); n];
        let mut g = vec![c::<T>(0.0); n];
        self.generalized_force(q, &zero, &zero, false, &mut g);
        let mut m = vec![c::<T>(0.0); n * n];
        let mut e = zero.clone();
        let mut col = vec![c::<T>(0.0); n];
        for j in 0..n {
            e[j] = c(1.0);
            self.generalized_force(q, &zero, &e, false, &mut col);
            e[j] = c(0.0);
            for i in 0..n {
                m[i * n + j] = col[i] - g[i];
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use num_dual::{Dual64, DualNum, HyperDual64};

    /// The expansion agrees with num-dual's `sinh/cosh` in value and in
    /// first and second derivatives, and stays finite where `cosh`
    /// overflows (|x| > 710; the smoothed sign's argument is `q̇/ε_c`). At
    /// x = −5.99 it matches the doubles nearest 40-digit values (mpmath) to
    /// 2 ulps, where num-dual's derivatives are off by 7e-12 relative
    /// (`sinh/cosh` differentiated); hence the looser tolerance against
    /// num-dual.
    #[test]
    fn the_expanded_tanh_agrees_with_num_duals_in_value_and_two_derivatives() {
        for k in -40..=40 {
            let x = 0.15 * f64::from(k) + 0.01;
            let close = |u: f64, v: f64| (u - v).abs() <= 1e-10 * v.abs();
            let (a, b) = (super::tanh(x), x.tanh());
            assert!(close(a, b), "{x}: {a} vs {b}");
            let (a, b) = (super::tanh(Dual64::new(x, 1.0)), Dual64::new(x, 1.0).tanh());
            assert!(
                close(a.re, b.re) && close(a.eps, b.eps),
                "{x}: {a:?} vs {b:?}"
            );
            let h = HyperDual64::new(x, 1.0, 1.0, 0.0);
            let (a, b) = (super::tanh(h), h.tanh());
            for (u, v) in [
                (a.re, b.re),
                (a.eps1, b.eps1),
                (a.eps2, b.eps2),
                (a.eps1eps2, b.eps1eps2),
            ] {
                assert!(close(u, v), "{x}: {a:?} vs {b:?}");
            }
        }
        let exact = super::tanh(HyperDual64::new(-5.99, 1.0, 1.0, 0.0));
        for (u, v) in [
            (exact.re, -0.999_987_463_411_231),
            (exact.eps1, 2.507_302_037_199_643_8e-5),
            (exact.eps1eps2, 5.014_541_208_370_168e-5),
        ] {
            assert!((u - v).abs() <= 4.5e-16 * v.abs(), "{u} vs {v}");
        }
        let far = super::tanh(HyperDual64::new(-800.0, 1.0, 1.0, 0.0));
        assert_eq!((far.re, far.eps1, far.eps1eps2), (-1.0, 0.0, 0.0));
        assert!(HyperDual64::new(-800.0, 1.0, 1.0, 0.0).tanh().re.is_nan());
    }
}
