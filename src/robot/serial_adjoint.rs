//! Reverse-mode (adjoint) derivatives of the serial arm's kinematics and
//! dynamics: given the adjoint `ȳ` of an output, each function adds
//! `ȳᵀ ∂y/∂x` to the adjoints of its inputs. A weighted sum of a step's
//! outputs then costs a few real evaluations for its whole gradient, where
//! the forward-mode duals cost one pass per block of input directions
//! (`transcription::step_adjoint` composes them; its tests check every
//! function here against the dual numbers and against finite differences).
//! The functions are generic in the scalar like the forward ones: in
//! first-order duals seeded along one input, the adjoint gives one column
//! of the Hessian (forward over reverse).
//!
//! The postures are given by their [`Angles`](super::serial::Angles): the
//! sines and cosines of the absolute link angles `θ_i = q_1 + … + q_i`, whose
//! adjoints `(s̄_i, c̄_i)` [`SerialArm::angles_adjoint`] takes back to `q̄`.

use super::serial::SerialArm;
use super::{c, Real};

/// Links whose intermediate values the adjoint keeps on the stack (longer
/// chains use the heap), as the forward functions do.
const LINKS_ON_STACK: usize = 8;

/// Per-link values of the Newton–Euler walk that its adjoint reads, and
/// the adjoints it builds before the walk back.
#[derive(Debug, Clone, Copy)]
struct Link<T> {
    om: T,
    al: T,
    o: [T; 2],
    p_c: [T; 2],
    force: [T; 2],
    /// The rigid-body torque's adjoint `τ̄_rb,i`.
    tau_bar: T,
    /// `Σ_{j≤i} τ̄_j` (the moment's adjoint) and `Σ_{j≤i} Ḡ_j` (the
    /// force's), `Ḡ_j` the adjoint of `G_j = Σ_{k≥j} force_k`.
    moment_bar: T,
    force_bar: [T; 2],
    /// `o_i`'s adjoint from its own torque's term `−o_i × G_i`.
    o_bar_tau: [T; 2],
}

impl<T: Real> Link<T> {
    fn zero() -> Self {
        let z = c::<T>(0.0);
        Self {
            om: z,
            al: z,
            o: [z, z],
            p_c: [z, z],
            force: [z, z],
            tau_bar: z,
            moment_bar: z,
            force_bar: [z, z],
            o_bar_tau: [z, z],
        }
    }
}

/// A scratch of `n` link records, on the stack for short chains.
fn with_links<T: Real, R>(n: usize, f: impl FnOnce(&mut [Link<T>]) -> R) -> R {
    if n <= LINKS_ON_STACK {
        let mut stack = [Link::zero(); LINKS_ON_STACK];
        f(&mut stack[..n])
    } else {
        let mut heap = vec![Link::zero(); n];
        f(&mut heap)
    }
}

/// `sech²(x)`, the slope of [`super::tanh`], by the same device: about the
/// real part `r`, `t′ + t″δ` with `t′ = 4e/(1 + e)²`, `e = exp(−2|r|)`
/// (accurate at every `r`, where `1 − tanh²` is not), exact for reals and
/// first-order duals (`δ² = 0`); higher orders take `1 − tanh²`.
fn sech2<T: Real>(x: T) -> T {
    if T::NDERIV > 1 {
        let t = x.tanh();
        return c::<T>(1.0) - t * t;
    }
    let r = x.re();
    let (e, m) = ((-2.0 * r.abs()).exp(), (-2.0 * r.abs()).exp_m1());
    let t = (-m / (2.0 + m)).copysign(r);
    let d1 = 4.0 * e / ((1.0 + e) * (1.0 + e));
    let d2 = -2.0 * t * d1;
    T::from(d1) + (x - r) * d2
}

impl SerialArm {
    /// `q̄ += ∂θ/∂q ᵀ θ̄` with `θ̄_i = s̄_i cos θ_i − c̄_i sin θ_i`: the
    /// adjoints `bar[i] = (s̄_i, c̄_i)` of the posture's `angles[i] =
    /// (sin θ_i, cos θ_i)` taken back to the joint coordinates.
    pub fn angles_adjoint<T: Real>(&self, angles: &[(T, T)], bar: &[(T, T)], q_bar: &mut [T]) {
        let mut suffix = c::<T>(0.0);
        for i in (0..angles.len()).rev() {
            let ((s, c), (sb, cb)) = (angles[i], bar[i]);
            suffix += sb * c - cb * s;
            q_bar[i] += suffix;
        }
    }

    /// The adjoint of [`SerialArm::end_effector_at`]: `p̄` into the angles'
    /// adjoints.
    pub fn end_effector_adjoint<T: Real>(&self, p_bar: [T; 2], bar: &mut [(T, T)]) {
        for (b, &l) in bar.iter_mut().zip(&self.lengths) {
            b.0 += p_bar[1] * l;
            b.1 += p_bar[0] * l;
        }
    }

    /// The adjoint of [`SerialArm::det_jjt_at`]: `d̄` into the angles'
    /// adjoints.
    pub fn det_jjt_adjoint<T: Real>(&self, angles: &[(T, T)], d_bar: T, bar: &mut [(T, T)]) {
        let n = self.dof();
        let z = c::<T>(0.0);
        let p = self.end_effector_at(angles);
        // The forward sums, then their adjoints.
        let (mut sxx, mut syy, mut sxy) = (z, z, z);
        let mut o = [z, z];
        for i in 0..n {
            let (jx, jy) = (-(p[1] - o[1]), p[0] - o[0]);
            sxx += jx * jx;
            syy += jy * jy;
            sxy += jx * jy;
            let (s, c) = angles[i];
            o = [o[0] + c * self.lengths[i], o[1] + s * self.lengths[i]];
        }
        let (sxx_b, syy_b, sxy_b) = (d_bar * syy, d_bar * sxx, d_bar * sxy * -2.0);
        // Walk back from the tip: `o_bar` is the adjoint of `o_{i+1}`.
        let mut p_bar = [z, z];
        let mut o_bar = [z, z];
        for i in (0..n).rev() {
            let (s, c) = angles[i];
            let l = self.lengths[i];
            // o_{i+1} = o_i + L_i (c_i, s_i).
            bar[i].1 += o_bar[0] * l;
            bar[i].0 += o_bar[1] * l;
            // o_i from the sum before link i.
            let oi = [o[0] - c * l, o[1] - s * l];
            o = oi;
            let (jx, jy) = (-(p[1] - oi[1]), p[0] - oi[0]);
            let jx_b = jx * sxx_b * 2.0 + jy * sxy_b;
            let jy_b = jy * syy_b * 2.0 + jx * sxy_b;
            p_bar[1] -= jx_b;
            o_bar[1] += jx_b;
            p_bar[0] += jy_b;
            o_bar[0] -= jy_b;
        }
        self.end_effector_adjoint(p_bar, bar);
    }

    /// The adjoint of [`SerialArm::motor_torque_at`] (friction included):
    /// `τ̄` into the angles', velocities' and accelerations' adjoints.
    pub fn motor_torque_adjoint<T: Real>(
        &self,
        angles: &[(T, T)],
        qd: &[T],
        qdd: &[T],
        tau_bar: &[T],
        bar: &mut [(T, T)],
        qd_bar: &mut [T],
        qdd_bar: &mut [T],
    ) {
        let n = self.dof();
        with_links(n, |links| {
            // τ_m = τ/n_i + n_i J_m q̈ + n_i b_m q̇, τ = τ_rb + F_v q̇ + F_c tanh(q̇/ε).
            let eps = self.coulomb_smoothing;
            for i in 0..n {
                let (g, tb) = (self.gear_ratio[i], tau_bar[i]);
                let rb = tb / g;
                links[i].tau_bar = rb;
                qdd_bar[i] += tb * g * self.rotor_inertia[i];
                let slope = sech2(qd[i] / eps);
                qd_bar[i] += tb * g * self.rotor_damping[i]
                    + rb * (slope * (self.coulomb_friction[i] / eps) + self.viscous_friction[i]);
            }
            self.rigid_body_adjoint(angles, qd, qdd, links, bar, qd_bar, qdd_bar);
        });
    }

    /// The adjoint of [`SerialArm::rigid_body_torque_at`] with gravity, the
    /// torques' adjoints in `links[i].tau_bar`, written from
    /// `τ_i = Σ_{j≥i} moment_j − o_i × Σ_{j≥i} force_j`.
    #[allow(clippy::too_many_arguments)]
    fn rigid_body_adjoint<T: Real>(
        &self,
        angles: &[(T, T)],
        qd: &[T],
        qdd: &[T],
        links: &mut [Link<T>],
        bar: &mut [(T, T)],
        qd_bar: &mut [T],
        qdd_bar: &mut [T],
    ) {
        let n = self.dof();
        let z = c::<T>(0.0);
        // The forward walk, as `SerialArm::forward` takes it.
        let (mut om, mut al) = (z, z);
        let mut o = [z, z];
        let mut a_o = [z, c::<T>(self.gravity)];
        for (i, lk) in links.iter_mut().enumerate() {
            om += qd[i];
            al += qdd[i];
            let (s, c) = angles[i];
            let (l, m) = (self.lengths[i], self.masses[i]);
            let om2 = om * om;
            let acc = [al * -s - om2 * c, al * c - om2 * s];
            let a_c = [a_o[0] + acc[0] * (0.5 * l), a_o[1] + acc[1] * (0.5 * l)];
            lk.om = om;
            lk.al = al;
            lk.o = o;
            lk.p_c = [o[0] + c * (0.5 * l), o[1] + s * (0.5 * l)];
            lk.force = [a_c[0] * m, a_c[1] * m];
            a_o = [a_o[0] + acc[0] * l, a_o[1] + acc[1] * l];
            o = [o[0] + c * l, o[1] + s * l];
        }
        // Tip to base: G_i = Σ_{j≥i} force_j enters τ_i as −o_i × G_i
        // (`o_i0 G_i1 − o_i1 G_i0`).
        let mut g = [z, z];
        let mut g_bar = [z, z];
        for lk in links.iter_mut().rev() {
            g = [g[0] + lk.force[0], g[1] + lk.force[1]];
            let tb = lk.tau_bar;
            lk.o_bar_tau = [-tb * g[1], tb * g[0]];
            // Ḡ_i, kept for the prefix sums below in `force_bar`.
            lk.force_bar = [tb * lk.o[1], -tb * lk.o[0]];
        }
        // Base to tip: moment_j and force_j enter every τ_i with i ≤ j.
        let mut m_bar = z;
        for lk in links.iter_mut() {
            m_bar += lk.tau_bar;
            g_bar = [g_bar[0] + lk.force_bar[0], g_bar[1] + lk.force_bar[1]];
            lk.moment_bar = m_bar;
            lk.force_bar = g_bar;
        }
        // Tip to base through the links' kinematics: `a_o_bar` and `o_bar`
        // are the adjoints of `a_o` and `o` at link i + 1; `om_sum` and
        // `al_sum` the suffix sums of ω̄ and ᾱ, which are q̇̄ and q̈̄.
        let (mut a_o_bar, mut o_bar) = ([z, z], [z, z]);
        let (mut om_sum, mut al_sum) = (z, z);
        for i in (0..n).rev() {
            let lk = links[i];
            let (s, c) = angles[i];
            let (l, m) = (self.lengths[i], self.masses[i]);
            let om2 = lk.om * lk.om;
            let (nrm, e) = ([-s, c], [c, s]);
            // moment = α I + p_c × force.
            let mb = lk.moment_bar;
            let mut al_b = mb * self.inertias[i];
            let p_c_b = [mb * lk.force[1], -mb * lk.force[0]];
            let f_b = [
                lk.force_bar[0] - mb * lk.p_c[1],
                lk.force_bar[1] + mb * lk.p_c[0],
            ];
            // force = m a_c; a_c = a_o + (α n − ω² e) L/2 and
            // a_o(i+1) = a_o + (α n − ω² e) L.
            let a_c_b = [f_b[0] * m, f_b[1] * m];
            let w = [
                a_c_b[0] * (0.5 * l) + a_o_bar[0] * l,
                a_c_b[1] * (0.5 * l) + a_o_bar[1] * l,
            ];
            al_b += w[0] * nrm[0] + w[1] * nrm[1];
            let om2_b = -(w[0] * e[0] + w[1] * e[1]);
            let nrm_b = [w[0] * lk.al, w[1] * lk.al];
            // p_c = o + e L/2; o(i+1) = o + e L.
            let e_b = [
                -w[0] * om2 + p_c_b[0] * (0.5 * l) + o_bar[0] * l,
                -w[1] * om2 + p_c_b[1] * (0.5 * l) + o_bar[1] * l,
            ];
            o_bar = [
                o_bar[0] + p_c_b[0] + lk.o_bar_tau[0],
                o_bar[1] + p_c_b[1] + lk.o_bar_tau[1],
            ];
            a_o_bar = [a_o_bar[0] + a_c_b[0], a_o_bar[1] + a_c_b[1]];
            // e = (c, s), n = (−s, c).
            bar[i].1 += e_b[0] + nrm_b[1];
            bar[i].0 += e_b[1] - nrm_b[0];
            // ω_i = ω_{i−1} + q̇_i, α likewise.
            om_sum += lk.om * om2_b * 2.0;
            al_sum += al_b;
            qd_bar[i] += om_sum;
            qdd_bar[i] += al_sum;
        }
    }
}
