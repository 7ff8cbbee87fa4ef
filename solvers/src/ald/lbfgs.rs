//! L-BFGS memory and the two-loop recursion (T4.64–T4.65), allocated once.

/// The last `m` pairs `(s, y)` and the product `H q` they define.
pub struct Lbfgs {
    m: usize,
    n: usize,
    s: Vec<f64>,
    y: Vec<f64>,
    rho: Vec<f64>,
    alpha: Vec<f64>,
    /// Number of stored pairs.
    len: usize,
    /// Slot of the newest pair.
    newest: usize,
    /// Scaling `γ = sᵀy / yᵀDy` of the initial matrix `H_0 = γ D`.
    gamma: f64,
    /// The diagonal `D` of the initial matrix (variable scales squared).
    diag: Vec<f64>,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Lbfgs {
    pub fn new(m: usize, n: usize) -> Self {
        Self {
            m,
            n,
            s: vec![0.0; m * n],
            y: vec![0.0; m * n],
            rho: vec![0.0; m],
            alpha: vec![0.0; m],
            len: 0,
            newest: 0,
            gamma: 1.0,
            diag: vec![1.0; n],
        }
    }

    /// Sets the diagonal `D` of the initial matrix `H_0 = γ D`: the squared
    /// typical scale of each variable, so that variables of very different
    /// scales (step lengths and accelerations) start well conditioned.
    pub fn set_scales(&mut self, scale: &[f64]) {
        for (d, s) in self.diag.iter_mut().zip(scale) {
            *d = s * s;
        }
    }

    /// `D` (for tests).
    #[cfg(test)]
    pub(crate) fn diagonal(&self) -> &[f64] {
        &self.diag
    }

    /// The mean of `D`.
    pub fn mean_diag(&self) -> f64 {
        self.diag.iter().sum::<f64>() / self.n.max(1) as f64
    }

    pub fn reset(&mut self) {
        self.len = 0;
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores `(s, y)` if it has enough positive curvature
    /// (`sᵀy > 1e-10 ‖s‖ ‖y‖`); returns whether it was stored.
    pub fn push(&mut self, s: &[f64], y: &[f64]) -> bool {
        let sy = dot(s, y);
        let yy: f64 = y.iter().zip(&self.diag).map(|(y, d)| y * y * d).sum();
        let ss: f64 = s.iter().zip(&self.diag).map(|(s, d)| s * s / d).sum();
        if !(sy > 1e-10 * (ss * yy).sqrt()) || !sy.is_finite() {
            return false;
        }
        let slot = if self.len == 0 {
            0
        } else {
            (self.newest + 1) % self.m
        };
        self.s[slot * self.n..(slot + 1) * self.n].copy_from_slice(s);
        self.y[slot * self.n..(slot + 1) * self.n].copy_from_slice(y);
        self.rho[slot] = 1.0 / sy;
        self.newest = slot;
        self.len = (self.len + 1).min(self.m);
        self.gamma = sy / yy;
        true
    }

    /// `d = H q` by the two-loop recursion; with no pairs, `d = γ0 q`.
    pub fn apply(&mut self, q: &[f64], d: &mut [f64], gamma0: f64) {
        d.copy_from_slice(q);
        self.first_loop(d);
        let g = if self.len == 0 { gamma0 } else { self.gamma };
        d.iter_mut()
            .zip(&self.diag)
            .for_each(|(v, dj)| *v *= g * dj);
        self.second_loop(d);
    }

    /// `d = H q` by the two-loop recursion with the initial matrix `H_0`
    /// applied by `h0` (in place, unscaled): L-BFGS preconditioned by `H_0`.
    pub fn apply_with(&mut self, q: &[f64], d: &mut [f64], h0: impl FnOnce(&mut [f64])) {
        d.copy_from_slice(q);
        self.first_loop(d);
        h0(d);
        self.second_loop(d);
    }

    /// The recursion's first loop, newest pair first: `d ← d − α_i y_i`.
    fn first_loop(&mut self, d: &mut [f64]) {
        let n = self.n;
        for t in 0..self.len {
            let i = (self.newest + self.m - t) % self.m;
            let a = self.rho[i] * dot(&self.s[i * n..(i + 1) * n], d);
            self.alpha[i] = a;
            for (dj, yj) in d.iter_mut().zip(&self.y[i * n..(i + 1) * n]) {
                *dj -= a * yj;
            }
        }
    }

    /// The second loop, oldest pair first: `d ← d + (α_i − β_i) s_i`.
    fn second_loop(&self, d: &mut [f64]) {
        let n = self.n;
        for t in (0..self.len).rev() {
            let i = (self.newest + self.m - t) % self.m;
            let b = self.rho[i] * dot(&self.y[i * n..(i + 1) * n], d);
            let a = self.alpha[i];
            for (dj, sj) in d.iter_mut().zip(&self.s[i * n..(i + 1) * n]) {
                *dj += (a - b) * sj;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a quadratic, BFGS from n A-conjugate steps with exact curvature
    /// reproduces the inverse Hessian (quadratic termination), and every
    /// stored pair satisfies the secant condition `H y = s`.
    #[test]
    fn two_loop_inverts_a_quadratic() {
        let a = [[3.0, 1.0], [1.0, 2.0]];
        let mul = |s: [f64; 2]| {
            [
                a[0][0] * s[0] + a[0][1] * s[1],
                a[1][0] * s[0] + a[1][1] * s[1],
            ]
        };
        let mut h = Lbfgs::new(5, 2);
        // s2 ⟂_A s1: s2ᵀ A s1 = (1, −3)·(3, 1) = 0.
        for s in [[1.0, 0.0], [1.0, -3.0]] {
            assert!(h.push(&s, &mul(s)));
        }
        let mut d = [0.0; 2];
        h.apply(&[1.0, 0.0], &mut d, 1.0);
        // A⁻¹ e1 = (2, −1)/5.
        assert!(
            (d[0] - 0.4).abs() < 1e-12 && (d[1] + 0.2).abs() < 1e-12,
            "{d:?}"
        );
        for s in [[1.0, 0.0], [1.0, -3.0]] {
            h.apply(&mul(s), &mut d, 1.0);
            assert!((d[0] - s[0]).abs() < 1e-12 && (d[1] - s[1]).abs() < 1e-12);
        }
        assert!(!h.push(&[1.0, 0.0], &[-1.0, 0.0]));
    }
}
