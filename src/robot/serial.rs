//! The planar serial nR arm (docs/formulation.md §1.1), for any n ≥ 2.

use super::{c, Real};

/// A planar chain of `n` revolute joints about the plane normal. Link `i`
/// has length `L_i`, mass `m_i`, its centre of mass at mid-link and moment of
/// inertia `I_i` about it. Gravity `g` acts along −y.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialArm {
    /// `L_i` (m).
    pub lengths: Vec<f64>,
    /// `m_i` (kg).
    pub masses: Vec<f64>,
    /// `I_i` about the centre of mass (kg m²).
    pub inertias: Vec<f64>,
    /// Viscous friction `F_v,i` (N m s).
    pub viscous_friction: Vec<f64>,
    /// Coulomb friction `F_c,i` (N m).
    pub coulomb_friction: Vec<f64>,
    /// `ε_c` of the smoothed sign `tanh(q̇/ε_c)` (rad/s).
    pub coulomb_smoothing: f64,
    /// Gravitational acceleration along −y (m/s²).
    pub gravity: f64,
    /// Gear ratios `n_i` (1 = direct drive).
    pub gear_ratio: Vec<f64>,
    /// Rotor inertias `J_m,i` (kg m²).
    pub rotor_inertia: Vec<f64>,
    /// Rotor viscous damping `b_m,i` (N m s).
    pub rotor_damping: Vec<f64>,
}

/// Links whose joint origins ([`SerialArm::rigid_body_torque`]) and link
/// angles ([`Angles`]) are kept on the stack (longer chains use the heap).
const LINKS_ON_STACK: usize = 8;

/// One link's kinematics during the forward recursion.
struct LinkState<T> {
    /// Origin (joint) of the link.
    o: [T; 2],
    /// `I_i α_i + p_c,i × m_i a_c,i`: the link's moment about the world origin.
    moment: T,
    /// `m_i a_c,i`.
    force: [T; 2],
}

/// `(sin θ_i, cos θ_i)` of the absolute link angles `θ_i = q_1 + … + q_i`
/// of one posture: every kinematic quantity of the arm is built from them,
/// and a step evaluates several at the same posture (efforts, end-effector
/// position, manipulability), so they are computed once
/// ([`SerialArm::angles`]). Chains of up to `LINKS_ON_STACK` links keep
/// them on the stack.
#[derive(Debug, Clone)]
pub struct Angles<T> {
    stack: [(T, T); LINKS_ON_STACK],
    heap: Vec<(T, T)>,
    n: usize,
}

impl<T: Copy> Angles<T> {
    /// `(sin θ_i, cos θ_i)`, base to tip.
    pub fn get(&self) -> &[(T, T)] {
        if self.n <= LINKS_ON_STACK {
            &self.stack[..self.n]
        } else {
            &self.heap
        }
    }
}

#[inline]
fn cross<T: Real>(a: [T; 2], b: [T; 2]) -> T {
    a[0] * b[1] - a[1] * b[0]
}

impl SerialArm {
    pub fn dof(&self) -> usize {
        self.lengths.len()
    }

    /// The link angles' sines and cosines at `q` ([`Angles`]).
    pub fn angles<T: Real>(&self, q: &[T]) -> Angles<T> {
        let z = c::<T>(0.0);
        let n = self.dof();
        let mut a = Angles {
            stack: [(z, z); LINKS_ON_STACK],
            heap: Vec::new(),
            n,
        };
        if n > LINKS_ON_STACK {
            a.heap.resize(n, (z, z));
        }
        let slots: &mut [(T, T)] = if n <= LINKS_ON_STACK {
            &mut a.stack[..n]
        } else {
            &mut a.heap
        };
        let mut th = z;
        for (slot, qi) in slots.iter_mut().zip(q) {
            th += *qi;
            *slot = th.sin_cos();
        }
        a
    }

    /// `p(q) = (Σ L_i cos θ_i, Σ L_i sin θ_i)`, `θ_i = q_1 + … + q_i` (T5.1).
    pub fn end_effector<T: Real>(&self, q: &[T]) -> [T; 2] {
        self.end_effector_at(self.angles(q).get())
    }

    /// [`SerialArm::end_effector`] from the posture's [`Angles`].
    pub fn end_effector_at<T: Real>(&self, angles: &[(T, T)]) -> [T; 2] {
        let (mut x, mut y) = (c::<T>(0.0), c::<T>(0.0));
        for (&(s, co), &l) in angles.iter().zip(&self.lengths) {
            x += co * l;
            y += s * l;
        }
        [x, y]
    }

    /// Walks the chain base to tip and hands each link's state to `visit`.
    /// The base is given the upward acceleration `g` so that gravity enters
    /// the inertial forces (the usual Newton–Euler device).
    fn forward<T: Real>(
        &self,
        angles: &[(T, T)],
        qd: &[T],
        qdd: &[T],
        g: f64,
        mut visit: impl FnMut(usize, &LinkState<T>),
    ) {
        let z = c::<T>(0.0);
        let (mut om, mut al) = (z, z);
        let mut o = [z, z];
        let mut a_o = [z, c::<T>(g)];
        for i in 0..self.dof() {
            om += qd[i];
            al += qdd[i];
            let (s, co) = angles[i];
            let (l, m) = (self.lengths[i], self.masses[i]);
            let e = [co, s];
            let nrm = [-s, co];
            let om2 = om * om;
            // a_c = a_o + α (L/2) n − ω² (L/2) e, and likewise at the tip.
            let a_c = [
                a_o[0] + (al * nrm[0] - om2 * e[0]) * (0.5 * l),
                a_o[1] + (al * nrm[1] - om2 * e[1]) * (0.5 * l),
            ];
            let p_c = [o[0] + e[0] * (0.5 * l), o[1] + e[1] * (0.5 * l)];
            let force = [a_c[0] * m, a_c[1] * m];
            let moment = al * self.inertias[i] + cross(p_c, force);
            visit(i, &LinkState { o, moment, force });
            a_o = [
                a_o[0] + (al * nrm[0] - om2 * e[0]) * l,
                a_o[1] + (al * nrm[1] - om2 * e[1]) * l,
            ];
            o = [o[0] + e[0] * l, o[1] + e[1] * l];
        }
    }

    /// Rigid-body inverse dynamics `M q̈ + C q̇ + G` of the planar chain by
    /// Newton–Euler: the torque of joint i balances the moments of links
    /// i..n about the joint,
    /// `τ_i = Σ_{j≥i} [I_j α_j + (p_c,j − o_i) × m_j a_c,j]`.
    /// With the totals `M, F` of the links' moments (about the world origin)
    /// and forces, and their sums `M_<i, F_<i` over the links before i,
    /// `τ_i = (M − o_i × F) − (M_<i − o_i × F_<i)`: the second term and the
    /// origins `o_i` are known during the one walk along the chain, the
    /// first only after it.
    pub fn rigid_body_torque<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        gravity: bool,
        tau: &mut [T],
    ) {
        self.rigid_body_torque_at(self.angles(q).get(), qd, qdd, gravity, tau);
    }

    /// [`SerialArm::rigid_body_torque`] from the posture's [`Angles`].
    pub fn rigid_body_torque_at<T: Real>(
        &self,
        angles: &[(T, T)],
        qd: &[T],
        qdd: &[T],
        gravity: bool,
        tau: &mut [T],
    ) {
        let g = if gravity { self.gravity } else { 0.0 };
        let z = c::<T>(0.0);
        let n = self.dof();
        let mut stack = [[z, z]; LINKS_ON_STACK];
        let mut heap = Vec::new();
        let origins: &mut [[T; 2]] = if n <= LINKS_ON_STACK {
            &mut stack[..n]
        } else {
            heap.resize(n, [z, z]);
            &mut heap
        };
        let (mut m_pre, mut f_pre) = (z, [z, z]);
        self.forward(angles, qd, qdd, g, |i, s| {
            origins[i] = s.o;
            tau[i] = m_pre - cross(s.o, f_pre);
            m_pre += s.moment;
            f_pre = [f_pre[0] + s.force[0], f_pre[1] + s.force[1]];
        });
        for (t, &o) in tau.iter_mut().zip(origins.iter()) {
            *t = (m_pre - cross(o, f_pre)) - *t;
        }
    }

    /// Joint torque `M q̈ + C q̇ + G + F(q̇)`, with the friction of T5.3,
    /// `F = F_v q̇ + F_c tanh(q̇/ε_c)`, if `friction`.
    pub fn joint_torque<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        friction: bool,
        tau: &mut [T],
    ) {
        self.joint_torque_at(self.angles(q).get(), qd, qdd, friction, tau);
    }

    /// [`SerialArm::joint_torque`] from the posture's [`Angles`].
    pub fn joint_torque_at<T: Real>(
        &self,
        angles: &[(T, T)],
        qd: &[T],
        qdd: &[T],
        friction: bool,
        tau: &mut [T],
    ) {
        self.rigid_body_torque_at(angles, qd, qdd, true, tau);
        if friction {
            for i in 0..self.dof() {
                tau[i] += qd[i] * self.viscous_friction[i]
                    + super::tanh(qd[i] / self.coulomb_smoothing) * self.coulomb_friction[i];
            }
        }
    }

    /// Motor torques `τ_m,i = τ_i/n_i + n_i J_m,i q̈_i + n_i b_m,i q̇_i`
    /// (T5.B4–B8), friction included.
    pub fn motor_torque<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], tau: &mut [T]) {
        self.motor_torque_at(self.angles(q).get(), qd, qdd, tau);
    }

    /// [`SerialArm::motor_torque`] from the posture's [`Angles`].
    pub fn motor_torque_at<T: Real>(&self, angles: &[(T, T)], qd: &[T], qdd: &[T], tau: &mut [T]) {
        self.joint_torque_at(angles, qd, qdd, true, tau);
        for i in 0..self.dof() {
            let n = self.gear_ratio[i];
            tau[i] = tau[i] / n
                + qdd[i] * (n * self.rotor_inertia[i])
                + qd[i] * (n * self.rotor_damping[i]);
        }
    }

    /// `det(J Jᵀ)` with column j of the EE Jacobian `ẑ × (p − o_j)`.
    pub fn det_jjt<T: Real>(&self, q: &[T]) -> T {
        self.det_jjt_at(self.angles(q).get())
    }

    /// [`SerialArm::det_jjt`] from the posture's [`Angles`].
    pub fn det_jjt_at<T: Real>(&self, angles: &[(T, T)]) -> T {
        let p = self.end_effector_at(angles);
        let z = c::<T>(0.0);
        let (mut sxx, mut syy, mut sxy) = (z, z, z);
        let mut o = [z, z];
        for i in 0..self.dof() {
            let jx = -(p[1] - o[1]);
            let jy = p[0] - o[0];
            sxx += jx * jx;
            syy += jy * jy;
            sxy += jx * jy;
            let (s, co) = angles[i];
            o = [o[0] + co * self.lengths[i], o[1] + s * self.lengths[i]];
        }
        sxx * syy - sxy * sxy
    }

    /// `V = g Σ m_i y_c,i`.
    pub fn potential_energy<T: Real>(&self, q: &[T]) -> T {
        let z = c::<T>(0.0);
        let (mut th, mut y, mut v) = (z, z, z);
        for i in 0..self.dof() {
            th += q[i];
            let s = th.sin();
            v += (y + s * (0.5 * self.lengths[i])) * (self.masses[i] * self.gravity);
            y += s * self.lengths[i];
        }
        v
    }
}

impl SerialArm {
    /// Inverse kinematics for a Cartesian point (docs/formulation.md §3): for n = 2
    /// the two-link solution with `sign(q_2) = elbow`; for n = 3 the wrist
    /// `p − L_3 (cos φ, sin φ)` is solved for `(q_1, q_2)` and
    /// `q_3 = φ − q_1 − q_2`. `None` if the point (or wrist) is out of reach
    /// or n > 3.
    pub fn inverse_kinematics(
        &self,
        p: [f64; 2],
        orientation: f64,
        elbow: f64,
    ) -> Option<Vec<f64>> {
        let n = self.dof();
        let (w, l1, l2) = match n {
            2 => (p, self.lengths[0], self.lengths[1]),
            3 => {
                let l3 = self.lengths[2];
                (
                    [p[0] - l3 * orientation.cos(), p[1] - l3 * orientation.sin()],
                    self.lengths[0],
                    self.lengths[1],
                )
            }
            _ => return None,
        };
        let r2 = w[0] * w[0] + w[1] * w[1];
        let c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if !(-1.0..=1.0).contains(&c2) {
            return None;
        }
        let q2 = elbow.signum() * c2.acos();
        let q1 = w[1].atan2(w[0]) - (l2 * q2.sin()).atan2(l1 + l2 * q2.cos());
        let mut q = vec![q1, q2];
        if n == 3 {
            q.push(orientation - q1 - q2);
        }
        Some(q)
    }

    /// The inner and outer radius of the reachable annulus.
    pub fn reach_annulus(&self) -> (f64, f64) {
        let sum: f64 = self.lengths.iter().sum();
        let longest = self.lengths.iter().cloned().fold(0.0, f64::max);
        ((2.0 * longest - sum).max(0.0), sum)
    }
}
