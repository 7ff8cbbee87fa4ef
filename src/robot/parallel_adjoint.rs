//! Reverse-mode (adjoint) derivatives of the parallel manipulator's
//! kinematics and dynamics, as `serial_adjoint` has them for the arm:
//! given the adjoint of an output, each function adds its share to the
//! adjoints of the inputs; generic in the scalar, so that in first-order
//! duals it gives Hessian columns. `transcription::step_adjoint` composes
//! them and its tests check them against the dual numbers and differences.

use super::parallel::ParallelManipulator;
use super::{c, Real};

/// What one step end needs of the adjoint: the slider forces' adjoints
/// `τ̄`, the slider rates' `ṙ̄`, and the adjoints of the leg margin
/// `s_1 s_2` and of `det J`.
pub struct EndBars<T> {
    pub tau: [T; 2],
    pub rates: [T; 2],
    pub margin: T,
    pub det: T,
}

impl ParallelManipulator {
    /// The adjoint of one step end's slider forces `τ = J⁻ᵀ F(q, q̇, q̈)`,
    /// slider rates `J q̇`, leg margin and `det J` (what `end_of_step` and
    /// `slider_forces` compute): `bars` into `q̄`, `q̇̄`, `q̈̄`.
    pub fn end_adjoint<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        bars: &EndBars<T>,
        q_bar: &mut [T],
        qd_bar: &mut [T],
        qdd_bar: &mut [T],
    ) {
        let legs = self.legs(q);
        let (u, s, [j1, j2]) = (legs.u, legs.s, legs.j);
        let (mp, ms, ml) = (self.platform_mass, self.slider_mass, self.leg_mass);
        let b = ms + ml / 3.0;
        let cc = ms + ml / 2.0;
        let m_yy = mp + 2.0 * ms + 2.0 * ml;
        let l2 = self.leg_length.powi(2);
        let g = self.gravity;
        // The forward values.
        let m_xx = (j1 * j1 + j2 * j2) * b + (mp + 2.0 / 3.0 * ml);
        let m_xy = (j1 + j2) * cc;
        let s3 = [s[0].powi(3), s[1].powi(3)];
        let w = qd[0] * qd[0] * (-l2);
        let cx = w * (j1 / s3[0] + j2 / s3[1]) * b;
        let cy = w * (s3[0].recip() + s3[1].recip()) * cc;
        let f = [
            m_xx * qdd[0] + m_xy * qdd[1] + cx + m_xy * g,
            m_xy * qdd[0] + qdd[1] * m_yy + cy + c::<T>(m_yy * g),
        ];
        let det = j1 - j2;
        // τ_0 = (F_0 − j2 F_1)/det, τ_1 = (j1 F_1 − F_0)/det.
        let [t0b, t1b] = bars.tau;
        let (tau0, tau1) = ((f[0] - j2 * f[1]) / det, (j1 * f[1] - f[0]) / det);
        let f_bar = [(t0b - t1b) / det, (t1b * j1 - t0b * j2) / det];
        let det_bar = bars.det - (t0b * tau0 + t1b * tau1) / det;
        let mut j_bar = [t1b * f[1] / det + det_bar, -t0b * f[1] / det - det_bar];
        // The generalized force.
        let m_xx_bar = f_bar[0] * qdd[0];
        let m_xy_bar = f_bar[0] * qdd[1] + f_bar[0] * g + f_bar[1] * qdd[0];
        qdd_bar[0] += f_bar[0] * m_xx + f_bar[1] * m_xy;
        qdd_bar[1] += f_bar[0] * m_xy + f_bar[1] * m_yy;
        let (cx_bar, cy_bar) = (f_bar[0], f_bar[1]);
        j_bar[0] += m_xx_bar * j1 * (2.0 * b) + m_xy_bar * cc;
        j_bar[1] += m_xx_bar * j2 * (2.0 * b) + m_xy_bar * cc;
        let w_bar =
            cx_bar * (j1 / s3[0] + j2 / s3[1]) * b + cy_bar * (s3[0].recip() + s3[1].recip()) * cc;
        j_bar[0] += cx_bar * w * b / s3[0];
        j_bar[1] += cx_bar * w * b / s3[1];
        let s3_bar = [
            -(cx_bar * w * b * j1 + cy_bar * w * cc) / (s3[0] * s3[0]),
            -(cx_bar * w * b * j2 + cy_bar * w * cc) / (s3[1] * s3[1]),
        ];
        qd_bar[0] += w_bar * qd[0] * (-2.0 * l2);
        // Rates J q̇: r_i = j_i q̇_0 + q̇_1.
        let [r0b, r1b] = bars.rates;
        j_bar[0] += r0b * qd[0];
        j_bar[1] += r1b * qd[0];
        qd_bar[0] += r0b * j1 + r1b * j2;
        qd_bar[1] += r0b + r1b;
        // The margin s_1 s_2, s³, and j_i = −u_i/s_i.
        let mut s_bar = [
            bars.margin * s[1] + s3_bar[0] * s[0] * s[0] * 3.0,
            bars.margin * s[0] + s3_bar[1] * s[1] * s[1] * 3.0,
        ];
        let mut u_bar = [-j_bar[0] / s[0], -j_bar[1] / s[1]];
        s_bar[0] += j_bar[0] * u[0] / (s[0] * s[0]);
        s_bar[1] += j_bar[1] * u[1] / (s[1] * s[1]);
        // s_i = sqrt(L² − u_i²).
        u_bar[0] -= s_bar[0] * u[0] / s[0];
        u_bar[1] -= s_bar[1] * u[1] / s[1];
        // u_i = x ± (r − R).
        q_bar[0] += u_bar[0] + u_bar[1];
    }
}
