//! The 2-DOF planar parallel manipulator of Liu, Wang & Wang (2004), as
//! docs/formulation.md §1.2 states it: the platform translates, `q = p = (x, y)`;
//! slider i moves along `x = ±R` at height `y_i = y + s_i`; leg i of length
//! `L` joins it to the platform point `(x ± r, y)`.

use super::{c, Real};

/// Geometry and masses of the manipulator.
#[derive(Debug, Clone, PartialEq)]
pub struct ParallelManipulator {
    /// Platform half-width `r` (m).
    pub platform_radius: f64,
    /// Half the distance between the slider lines, `R` (m).
    pub base_radius: f64,
    /// Leg length `L` (m).
    pub leg_length: f64,
    /// Platform mass `m_p` (kg).
    pub platform_mass: f64,
    /// Mass of one slider `m_s` (kg).
    pub slider_mass: f64,
    /// Mass of one leg `m_l` (kg): two slender rods of `m_l/2`.
    pub leg_mass: f64,
    /// Gravitational acceleration along −y (m/s²).
    pub gravity: f64,
}

/// The leg quantities at a platform position.
pub(super) struct Legs<T> {
    /// `u_1 = x + r − R`, `u_2 = x − r + R`.
    pub(super) u: [T; 2],
    /// `s_i = sqrt(L² − u_i²)`.
    pub(super) s: [T; 2],
    /// `J_i1 = −u_i / s_i` (T4.66–T4.68).
    pub(super) j: [T; 2],
}

impl<T: Real> Legs<T> {
    /// The type-1 margin `s_1 s_2`.
    fn margin(&self) -> T {
        self.s[0] * self.s[1]
    }

    /// `det J = J_11 − J_21`.
    fn det(&self) -> T {
        self.j[0] - self.j[1]
    }

    /// Slider rates `ẏ = J ṗ`.
    fn rates(&self, qd: &[T], out: &mut [T]) {
        out[0] = self.j[0] * qd[0] + qd[1];
        out[1] = self.j[1] * qd[0] + qd[1];
    }
}

impl ParallelManipulator {
    pub(super) fn legs<T: Real>(&self, q: &[T]) -> Legs<T> {
        let (r, big_r, l2) = (
            self.platform_radius,
            self.base_radius,
            self.leg_length.powi(2),
        );
        let u = [q[0] + (r - big_r), q[0] - (r - big_r)];
        let s = [
            (c::<T>(l2) - u[0] * u[0]).sqrt(),
            (c::<T>(l2) - u[1] * u[1]).sqrt(),
        ];
        Legs {
            u,
            s,
            j: [-u[0] / s[0], -u[1] / s[1]],
        }
    }

    /// Slider heights `y_i = y + s_i`.
    pub fn slider_positions<T: Real>(&self, q: &[T]) -> [T; 2] {
        let legs = self.legs(q);
        [q[1] + legs.s[0], q[1] + legs.s[1]]
    }

    /// `det J = J_11 − J_21` of the manipulator Jacobian `J = [[J_11, 1], [J_21, 1]]`.
    pub fn jacobian_determinant<T: Real>(&self, q: &[T]) -> T {
        self.legs(q).det()
    }

    /// The type-1 margin `(y − y_1)(y − y_2) = s_1 s_2` (T4.73).
    pub fn leg_margin<T: Real>(&self, q: &[T]) -> T {
        self.legs(q).margin()
    }

    /// Slider rates `ẏ = J ṗ`.
    pub fn slider_rates<T: Real>(&self, q: &[T], qd: &[T], out: &mut [T]) {
        self.legs(q).rates(qd, out);
    }

    /// The task-space generalized force `F = M p̈ + C ṗ + G` of §1.2.
    pub fn generalized_force<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], out: &mut [T]) {
        self.force_with(&self.legs(q), qd, qdd, out);
    }

    /// [`Self::generalized_force`] with the legs at `q` already known.
    fn force_with<T: Real>(&self, legs: &Legs<T>, qd: &[T], qdd: &[T], out: &mut [T]) {
        let [j1, j2] = legs.j;
        let (mp, ms, ml) = (self.platform_mass, self.slider_mass, self.leg_mass);
        let b = ms + ml / 3.0;
        let cc = ms + ml / 2.0;
        let m_yy = mp + 2.0 * ms + 2.0 * ml;
        let m_xx = (j1 * j1 + j2 * j2) * b + (mp + 2.0 / 3.0 * ml);
        let m_xy = (j1 + j2) * cc;
        let s3 = [legs.s[0].powi(3), legs.s[1].powi(3)];
        let w = qd[0] * qd[0] * (-self.leg_length.powi(2));
        let cx = w * (j1 / s3[0] + j2 / s3[1]) * b;
        let cy = w * (s3[0].recip() + s3[1].recip()) * cc;
        out[0] = m_xx * qdd[0] + m_xy * qdd[1] + cx + m_xy * self.gravity;
        out[1] = m_xy * qdd[0] + qdd[1] * m_yy + cy + c::<T>(m_yy * self.gravity);
    }

    /// Slider forces `τ = J⁻ᵀ F`:
    /// `τ_1 = (F_x − J_21 F_y)/(J_11 − J_21)`, `τ_2 = (J_11 F_y − F_x)/(J_11 − J_21)`.
    pub fn slider_forces<T: Real>(&self, q: &[T], qd: &[T], qdd: &[T], out: &mut [T]) {
        self.forces_with(&self.legs(q), qd, qdd, out);
    }

    /// [`Self::slider_forces`] with the legs at `q` already known.
    fn forces_with<T: Real>(&self, legs: &Legs<T>, qd: &[T], qdd: &[T], out: &mut [T]) {
        let mut f = [c::<T>(0.0); 2];
        self.force_with(legs, qd, qdd, &mut f);
        let [j1, j2] = legs.j;
        let det = legs.det();
        out[0] = (f[0] - j2 * f[1]) / det;
        out[1] = (j1 * f[1] - f[0]) / det;
    }

    /// What a step needs at its end state, from one computation of the legs:
    /// the slider forces (into `forces`), the slider rates (into `rates`),
    /// and the leg margin and `det J`, returned.
    pub fn end_of_step<T: Real>(
        &self,
        q: &[T],
        qd: &[T],
        qdd: &[T],
        forces: &mut [T],
        rates: &mut [T],
    ) -> (T, T) {
        let legs = self.legs(q);
        self.forces_with(&legs, qd, qdd, forces);
        legs.rates(qd, rates);
        (legs.margin(), legs.det())
    }

    /// `V = g [m_p y + m_s (y_1 + y_2) + (m_l/2)((y + y_1) + (y + y_2))]`.
    pub fn potential_energy<T: Real>(&self, q: &[T]) -> T {
        let [y1, y2] = self.slider_positions(q);
        let y = q[1];
        (y * self.platform_mass
            + (y1 + y2) * self.slider_mass
            + (y * 2.0 + y1 + y2) * (0.5 * self.leg_mass))
            * self.gravity
    }
}
