//! Robot models (FORMULATION §1), generic over the scalar type so that every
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
mod serial;

pub use parallel::ParallelManipulator;
pub use serial::SerialArm;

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
    /// the leg length `L` for the manipulator (FORMULATION §2.4 scales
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
