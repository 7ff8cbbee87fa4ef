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
    /// Scaling `γ = sᵀy / yᵀy` of the initial matrix `H_0 = γ I`.
    gamma: f64,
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
        }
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
        let yy = dot(y, y);
        let ss = dot(s, s);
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
        let n = self.n;
        for t in 0..self.len {
            let i = (self.newest + self.m - t) % self.m;
            let a = self.rho[i] * dot(&self.s[i * n..(i + 1) * n], d);
            self.alpha[i] = a;
            for (dj, yj) in d.iter_mut().zip(&self.y[i * n..(i + 1) * n]) {
                *dj -= a * yj;
            }
        }
        let g = if self.len == 0 { gamma0 } else { self.gamma };
        d.iter_mut().for_each(|v| *v *= g);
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

    /// On a quadratic, L-BFGS with n pairs of exact curvature reproduces the
    /// inverse Hessian on the span of the pairs.
    #[test]
    fn two_loop_inverts_a_quadratic() {
        let a = [[3.0, 1.0], [1.0, 2.0]];
        let mut h = Lbfgs::new(5, 2);
        for s in [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]] {
            let y = [
                a[0][0] * s[0] + a[0][1] * s[1],
                a[1][0] * s[0] + a[1][1] * s[1],
            ];
            assert!(h.push(&s, &y));
        }
        let mut d = [0.0; 2];
        h.apply(&[1.0, 0.0], &mut d, 1.0);
        // A⁻¹ e1 = (2, −1)/5.
        assert!(
            (d[0] - 0.4).abs() < 1e-12 && (d[1] + 0.2).abs() < 1e-12,
            "{d:?}"
        );
        assert!(!h.push(&[1.0, 0.0], &[-1.0, 0.0]));
    }
}
