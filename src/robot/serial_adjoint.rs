//! Reverse-mode (adjoint) derivatives of the serial arm's kinematics and
//! dynamics in reals: given the adjoint `ȳ` of an output, each function
//! adds `ȳᵀ ∂y/∂x` to the adjoints of its inputs. A weighted sum of a
//! step's outputs then costs a few real evaluations for its whole gradient,
//! where the forward-mode duals cost one pass per block of input
//! directions (`transcription::step_adjoint` composes them; its tests
//! check every function here against the dual numbers and against finite
//! differences).
//!
//! The postures are given by their [`Angles`](super::serial::Angles): the
//! sines and cosines of the absolute link angles `θ_i = q_1 + … + q_i`, whose
//! adjoints `(s̄_i, c̄_i)` [`SerialArm::angles_adjoint`] takes back to `q̄`.

use super::serial::SerialArm;

/// Links whose intermediate values the adjoint keeps on the stack (longer
/// chains use the heap), as the forward functions do.
const LINKS_ON_STACK: usize = 8;

/// Per-link values of the Newton–Euler walk that its adjoint reads, and
/// the adjoints it builds before the walk back.
#[derive(Debug, Clone, Copy, Default)]
struct Link {
    om: f64,
    al: f64,
    o: [f64; 2],
    p_c: [f64; 2],
    force: [f64; 2],
    /// The rigid-body torque's adjoint `τ̄_rb,i`.
    tau_bar: f64,
    /// `Σ_{j≤i} τ̄_j` (the moment's adjoint) and `Σ_{j≤i} Ḡ_j` (the
    /// force's), `Ḡ_j` the adjoint of `G_j = Σ_{k≥j} force_k`.
    moment_bar: f64,
    force_bar: [f64; 2],
    /// `o_i`'s adjoint from its own torque's term `−o_i × G_i`.
    o_bar_tau: [f64; 2],
}

/// A scratch of `n` link records, on the stack for short chains.
fn with_links<R>(n: usize, f: impl FnOnce(&mut [Link]) -> R) -> R {
    if n <= LINKS_ON_STACK {
        let mut stack = [Link::default(); LINKS_ON_STACK];
        f(&mut stack[..n])
    } else {
        let mut heap = vec![Link::default(); n];
        f(&mut heap)
    }
}

/// `x` and `sech²(x)` computed as [`super::tanh`] computes them (accurate at
/// every `x`, finite where `cosh` overflows).
fn tanh_and_slope(x: f64) -> (f64, f64) {
    let (e, m) = ((-2.0 * x.abs()).exp(), (-2.0 * x.abs()).exp_m1());
    let t = (-m / (2.0 + m)).copysign(x);
    (t, 4.0 * e / ((1.0 + e) * (1.0 + e)))
}

impl SerialArm {
    /// `q̄ += ∂θ/∂q ᵀ θ̄` with `θ̄_i = s̄_i cos θ_i − c̄_i sin θ_i`: the
    /// adjoints `bar[i] = (s̄_i, c̄_i)` of the posture's `angles[i] =
    /// (sin θ_i, cos θ_i)` taken back to the joint coordinates.
    pub fn angles_adjoint(&self, angles: &[(f64, f64)], bar: &[(f64, f64)], q_bar: &mut [f64]) {
        let mut suffix = 0.0;
        for i in (0..angles.len()).rev() {
            let ((s, c), (sb, cb)) = (angles[i], bar[i]);
            suffix += sb * c - cb * s;
            q_bar[i] += suffix;
        }
    }

    /// The adjoint of [`SerialArm::end_effector_at`]: `p̄` into the angles'
    /// adjoints.
    pub fn end_effector_adjoint(&self, p_bar: [f64; 2], bar: &mut [(f64, f64)]) {
        for (b, &l) in bar.iter_mut().zip(&self.lengths) {
            b.0 += p_bar[1] * l;
            b.1 += p_bar[0] * l;
        }
    }

    /// The adjoint of [`SerialArm::det_jjt_at`]: `d̄` into the angles'
    /// adjoints.
    pub fn det_jjt_adjoint(&self, angles: &[(f64, f64)], d_bar: f64, bar: &mut [(f64, f64)]) {
        let n = self.dof();
        let p = self.end_effector_at(angles);
        // The forward sums, then their adjoints.
        let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
        let mut o = [0.0, 0.0];
        for i in 0..n {
            let (jx, jy) = (-(p[1] - o[1]), p[0] - o[0]);
            sxx += jx * jx;
            syy += jy * jy;
            sxy += jx * jy;
            let (s, c) = angles[i];
            o = [o[0] + c * self.lengths[i], o[1] + s * self.lengths[i]];
        }
        let (sxx_b, syy_b, sxy_b) = (d_bar * syy, d_bar * sxx, -2.0 * d_bar * sxy);
        // Walk back from the tip: `o_bar` is the adjoint of `o_{i+1}`.
        let mut p_bar = [0.0, 0.0];
        let mut o_bar = [0.0, 0.0];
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
            let jx_b = 2.0 * jx * sxx_b + jy * sxy_b;
            let jy_b = 2.0 * jy * syy_b + jx * sxy_b;
            p_bar[1] -= jx_b;
            o_bar[1] += jx_b;
            p_bar[0] += jy_b;
            o_bar[0] -= jy_b;
        }
        self.end_effector_adjoint(p_bar, bar);
    }

    /// The adjoint of [`SerialArm::motor_torque_at`] (friction included):
    /// `τ̄` into the angles', velocities' and accelerations' adjoints.
    pub fn motor_torque_adjoint(
        &self,
        angles: &[(f64, f64)],
        qd: &[f64],
        qdd: &[f64],
        tau_bar: &[f64],
        bar: &mut [(f64, f64)],
        qd_bar: &mut [f64],
        qdd_bar: &mut [f64],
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
                let (_, slope) = tanh_and_slope(qd[i] / eps);
                qd_bar[i] += tb * g * self.rotor_damping[i]
                    + rb * (self.viscous_friction[i] + self.coulomb_friction[i] * slope / eps);
            }
            self.rigid_body_adjoint(angles, qd, qdd, links, bar, qd_bar, qdd_bar);
        });
    }

    /// The adjoint of [`SerialArm::rigid_body_torque_at`] with gravity, the
    /// torques' adjoints in `links[i].tau_bar`, written from
    /// `τ_i = Σ_{j≥i} moment_j − o_i × Σ_{j≥i} force_j`.
    fn rigid_body_adjoint(
        &self,
        angles: &[(f64, f64)],
        qd: &[f64],
        qdd: &[f64],
        links: &mut [Link],
        bar: &mut [(f64, f64)],
        qd_bar: &mut [f64],
        qdd_bar: &mut [f64],
    ) {
        let n = self.dof();
        // The forward walk, as `SerialArm::forward` takes it.
        let (mut om, mut al) = (0.0, 0.0);
        let mut o = [0.0, 0.0];
        let mut a_o = [0.0, self.gravity];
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
        let mut g = [0.0, 0.0];
        let mut g_bar = [0.0, 0.0];
        for lk in links.iter_mut().rev() {
            g = [g[0] + lk.force[0], g[1] + lk.force[1]];
            let tb = lk.tau_bar;
            lk.o_bar_tau = [-tb * g[1], tb * g[0]];
            // Ḡ_i, kept for the prefix sums below in `force_bar`.
            lk.force_bar = [tb * lk.o[1], -tb * lk.o[0]];
        }
        // Base to tip: moment_j and force_j enter every τ_i with i ≤ j.
        let mut m_bar = 0.0;
        for lk in links.iter_mut() {
            m_bar += lk.tau_bar;
            g_bar = [g_bar[0] + lk.force_bar[0], g_bar[1] + lk.force_bar[1]];
            lk.moment_bar = m_bar;
            lk.force_bar = g_bar;
        }
        // Tip to base through the links' kinematics: `a_o_bar` and `o_bar`
        // are the adjoints of `a_o` and `o` at link i + 1; `om_sum` and
        // `al_sum` the suffix sums of ω̄ and ᾱ, which are q̇̄ and q̈̄.
        let (mut a_o_bar, mut o_bar) = ([0.0, 0.0], [0.0, 0.0]);
        let (mut om_sum, mut al_sum) = (0.0, 0.0);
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
            let a_c_b = [m * f_b[0], m * f_b[1]];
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
            om_sum += 2.0 * lk.om * om2_b;
            al_sum += al_b;
            qd_bar[i] += om_sum;
            qdd_bar[i] += al_sum;
        }
    }
}
