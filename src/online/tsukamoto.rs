//! The Tsukamoto neuro-fuzzy network (thesis T6.27–T6.36, docs/formulation.md §5).
//!
//! Rule `j` has Gaussian memberships `μ_jl(x_l) = exp(−(x_l − a_jl)²/(2b_jl²))`,
//! firing strength `α_j = Π_l μ_jl(x_l)` and normalized strength
//! `β_j = α_j / Σ_i α_i`. Each output `t` has a monotone logistic consequent
//! `f_jt(z) = 1/(1 + exp(−ρ_jt(z − σ_jt)))`, whose inverse at the firing
//! strength gives the rule's output, and
//!
//! ```text
//!     o_t = Σ_j β_j f_jt⁻¹(α_j),   f⁻¹(α) = σ + κ L(α),   κ = 1/ρ,   L(α) = ln(α/(1 − α)).
//! ```
//!
//! `o_t` is linear in `(σ_jt, κ_jt)`: least squares fits them
//! ([`Network::fit_consequents`]); Levenberg–Marquardt moves the premises
//! `(a, b)` with the consequents held ([`Network::premise_step`]) — the
//! hybrid rule of T6.36. `α` is kept in `[ALPHA_MIN, 1 − ALPHA_MIN]` so that
//! `L` stays finite at a rule's centre. Inputs and outputs are in the unit
//! hypercube of the training data ([`Scaling`]).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

/// The clamp of the firing strengths.
pub const ALPHA_MIN: f64 = 1e-9;

/// An affine map of each column to `[0, 1]` (a constant column to 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    pub min: Vec<f64>,
    pub max: Vec<f64>,
}

impl Scaling {
    pub fn fit(rows: &[Vec<f64>]) -> Self {
        let (_, min, max) = super::clustering::normalize(rows);
        Self { min, max }
    }
    fn span(&self, l: usize) -> f64 {
        let s = self.max[l] - self.min[l];
        if s > 0.0 {
            s
        } else {
            1.0
        }
    }
    pub fn to_unit(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .enumerate()
            .map(|(l, v)| (v - self.min[l]) / self.span(l))
            .collect()
    }
    pub fn from_unit(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .enumerate()
            .map(|(l, v)| self.min[l] + v * self.span(l))
            .collect()
    }
}

/// One rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rule {
    /// Membership centres `a_j` and widths `b_j`, one per input.
    pub centre: Vec<f64>,
    pub width: Vec<f64>,
    /// Consequents `σ_jt` and `κ_jt = 1/ρ_jt`, one per output.
    pub sigma: Vec<f64>,
    pub kappa: Vec<f64>,
}

/// The network, in unit-hypercube coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Network {
    pub rules: Vec<Rule>,
    pub n_inputs: usize,
    pub n_outputs: usize,
}

/// Firing strengths of one input.
struct Firing {
    alpha: Vec<f64>,
    /// Whether `α_j` was clamped (its derivative is then 0).
    clamped: Vec<bool>,
    sum: f64,
}

fn logit(a: f64) -> f64 {
    (a / (1.0 - a)).ln()
}

impl Network {
    /// Rules at `centres` (inputs only) with widths `widths`, consequents 0.
    pub fn new(centres: Vec<Vec<f64>>, widths: Vec<f64>, n_outputs: usize) -> Self {
        let n_inputs = widths.len();
        let rules = centres
            .into_iter()
            .map(|c| Rule {
                centre: c,
                width: widths.clone(),
                sigma: vec![0.0; n_outputs],
                kappa: vec![0.0; n_outputs],
            })
            .collect();
        Self {
            rules,
            n_inputs,
            n_outputs,
        }
    }

    fn firing(&self, x: &[f64]) -> Firing {
        let mut alpha = Vec::with_capacity(self.rules.len());
        let mut clamped = Vec::with_capacity(self.rules.len());
        for r in &self.rules {
            let s: f64 = (0..self.n_inputs)
                .map(|l| {
                    let d = x[l] - r.centre[l];
                    d * d / (2.0 * r.width[l] * r.width[l])
                })
                .sum();
            let a = (-s).exp();
            let c = a.clamp(ALPHA_MIN, 1.0 - ALPHA_MIN);
            clamped.push(c != a);
            alpha.push(c);
        }
        let sum = alpha.iter().sum();
        Firing {
            alpha,
            clamped,
            sum,
        }
    }

    /// The outputs `o` at the input `x` (unit coordinates).
    pub fn eval(&self, x: &[f64], out: &mut [f64]) {
        let f = self.firing(x);
        out.fill(0.0);
        for (r, &a) in self.rules.iter().zip(&f.alpha) {
            let (b, l) = (a / f.sum, logit(a));
            for t in 0..self.n_outputs {
                out[t] += b * (r.sigma[t] + r.kappa[t] * l);
            }
        }
    }

    /// The regressors of the consequents at `x`: `β_j` then `β_j L_j`.
    fn regressors(&self, x: &[f64]) -> Vec<f64> {
        let f = self.firing(x);
        let j = self.rules.len();
        let mut phi = vec![0.0; 2 * j];
        for (i, &a) in f.alpha.iter().enumerate() {
            phi[i] = a / f.sum;
            phi[j + i] = a / f.sum * logit(a);
        }
        phi
    }

    /// Least squares (ridge `lambda`) for every `(σ_jt, κ_jt)` with the
    /// premises held.
    pub fn fit_consequents(
        &mut self,
        xs: &[Vec<f64>],
        ys: &[Vec<f64>],
        lambda: f64,
    ) -> Result<(), String> {
        let j = self.rules.len();
        let mut a = DMatrix::<f64>::zeros(2 * j, 2 * j);
        let mut rhs = DMatrix::<f64>::zeros(2 * j, self.n_outputs);
        for (x, y) in xs.iter().zip(ys) {
            let phi = DVector::from_vec(self.regressors(x));
            a.ger(1.0, &phi, &phi, 1.0);
            for t in 0..self.n_outputs {
                for p in 0..2 * j {
                    rhs[(p, t)] += phi[p] * y[t];
                }
            }
        }
        for p in 0..2 * j {
            a[(p, p)] += lambda;
        }
        let chol = a
            .cholesky()
            .ok_or("the consequents' normal equations are singular")?;
        let theta = chol.solve(&rhs);
        for (i, r) in self.rules.iter_mut().enumerate() {
            for t in 0..self.n_outputs {
                r.sigma[t] = theta[(i, t)];
                r.kappa[t] = theta[(j + i, t)];
            }
        }
        Ok(())
    }

    /// The number of premise parameters (`a` then `b` of each rule).
    pub fn n_premises(&self) -> usize {
        2 * self.rules.len() * self.n_inputs
    }

    /// `∂o_t/∂θ` for every premise parameter θ (rule-major: `a_j`, then
    /// `b_j`), written into `jac[t][p]`.
    ///
    /// With `S = Σα`, `g_jt = σ_jt + κ_jt L(α_j)`:
    /// `∂o_t/∂α_j = (g_jt − o_t + κ_jt/(1 − α_j)) / S`, and
    /// `∂α_j/∂a_jl = α_j (x_l − a_jl)/b_jl²`, `∂α_j/∂b_jl = α_j (x_l − a_jl)²/b_jl³`.
    pub fn premise_jacobian(&self, x: &[f64], jac: &mut [Vec<f64>]) {
        let f = self.firing(x);
        let mut o = vec![0.0; self.n_outputs];
        self.eval(x, &mut o);
        let d = self.n_inputs;
        for (j, r) in self.rules.iter().enumerate() {
            let a = f.alpha[j];
            for t in 0..self.n_outputs {
                let g = r.sigma[t] + r.kappa[t] * logit(a);
                let do_da = if f.clamped[j] {
                    0.0
                } else {
                    (g - o[t] + r.kappa[t] / (1.0 - a)) / f.sum
                };
                for l in 0..d {
                    let dx = x[l] - r.centre[l];
                    let w = r.width[l];
                    jac[t][2 * j * d + l] = do_da * a * dx / (w * w);
                    jac[t][2 * j * d + d + l] = do_da * a * dx * dx / (w * w * w);
                }
            }
        }
    }

    /// Adds `delta` to the premises (same order as the Jacobian); widths
    /// stay above `1e-3`.
    fn move_premises(&mut self, delta: &[f64]) {
        let d = self.n_inputs;
        for (j, r) in self.rules.iter_mut().enumerate() {
            for l in 0..d {
                r.centre[l] += delta[2 * j * d + l];
                r.width[l] = (r.width[l] + delta[2 * j * d + d + l]).max(1e-3);
            }
        }
    }

    /// `½ Σ_k ‖o(x_k) − y_k‖²`.
    pub fn loss(&self, xs: &[Vec<f64>], ys: &[Vec<f64>]) -> f64 {
        let mut o = vec![0.0; self.n_outputs];
        xs.iter()
            .zip(ys)
            .map(|(x, y)| {
                self.eval(x, &mut o);
                0.5 * o.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>()
            })
            .sum()
    }

    /// One Levenberg–Marquardt step on the premises with damping `mu`
    /// (raised ×10 until the loss falls, at most 8 times). Returns the new
    /// damping (lowered ×0.3 after a success) and whether a step was taken.
    pub fn premise_step(&mut self, xs: &[Vec<f64>], ys: &[Vec<f64>], mu: f64) -> (f64, bool) {
        let p = self.n_premises();
        let t_out = self.n_outputs;
        // The residuals' Jacobian as one matrix, so that JᵀJ is one blocked
        // product (faer) rather than a rank-1 update per residual.
        let mut jm = faer::Mat::<f64>::zeros(xs.len() * t_out, p);
        let mut r = faer::Mat::<f64>::zeros(xs.len() * t_out, 1);
        let mut jac = vec![vec![0.0; p]; t_out];
        let mut o = vec![0.0; t_out];
        for (k, (x, y)) in xs.iter().zip(ys).enumerate() {
            self.eval(x, &mut o);
            self.premise_jacobian(x, &mut jac);
            for t in 0..t_out {
                let row = k * t_out + t;
                r[(row, 0)] = o[t] - y[t];
                for (c, v) in jac[t].iter().enumerate() {
                    jm[(row, c)] = *v;
                }
            }
        }
        // Only the lower half of the symmetric JᵀJ: half the flops.
        let mut g = faer::Mat::<f64>::zeros(p, p);
        faer::linalg::matmul::triangular::matmul(
            g.as_mut(),
            faer::linalg::matmul::triangular::BlockStructure::TriangularLower,
            faer::Accum::Replace,
            jm.transpose(),
            faer::linalg::matmul::triangular::BlockStructure::Rectangular,
            jm.as_ref(),
            faer::linalg::matmul::triangular::BlockStructure::Rectangular,
            1.0,
            faer::Par::rayon(0),
        );
        let gr = jm.transpose() * &r;
        let jtj = DMatrix::<f64>::from_fn(p, p, |i, j| if i >= j { g[(i, j)] } else { g[(j, i)] });
        let jtr = DVector::<f64>::from_fn(p, |i, _| gr[(i, 0)]);
        let before = self.loss(xs, ys);
        let mut mu = mu;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for i in 0..p {
                a[(i, i)] += mu * (1.0 + jtj[(i, i)]);
            }
            if let Some(ch) = a.cholesky() {
                let step = -ch.solve(&jtr);
                let mut trial = self.clone();
                trial.move_premises(step.as_slice());
                if trial.loss(xs, ys) < before {
                    *self = trial;
                    return ((mu * 0.3).max(1e-12), true);
                }
            }
            mu *= 10.0;
        }
        (mu, false)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy() -> Network {
        let mut n = Network::new(
            vec![vec![0.2, 0.3], vec![0.7, 0.6], vec![0.4, 0.9]],
            vec![0.3, 0.25],
            2,
        );
        for (j, r) in n.rules.iter_mut().enumerate() {
            r.sigma = vec![0.1 * j as f64, -0.2 + 0.3 * j as f64];
            r.kappa = vec![0.05, -0.02 * j as f64];
            r.width = vec![0.3 + 0.05 * j as f64, 0.25];
        }
        n
    }

    /// The outputs of `net` on a `nx × ny` grid of the unit square.
    fn grid_data(net: &Network, nx: usize, ny: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let xs: Vec<Vec<f64>> = (0..nx * ny)
            .map(|i| {
                vec![
                    (i % nx) as f64 / (nx - 1) as f64,
                    (i / nx) as f64 / (ny - 1) as f64,
                ]
            })
            .collect();
        let ys = xs
            .iter()
            .map(|x| {
                let mut o = vec![0.0; net.n_outputs];
                net.eval(x, &mut o);
                o
            })
            .collect();
        (xs, ys)
    }

    #[test]
    fn the_premise_jacobian_agrees_with_central_differences() {
        let n = toy();
        let x = [0.45, 0.5];
        let p = n.n_premises();
        let mut jac = vec![vec![0.0; p]; 2];
        n.premise_jacobian(&x, &mut jac);
        let h = 1e-6;
        for k in 0..p {
            let mut e = vec![0.0; p];
            e[k] = h;
            let (mut plus, mut minus) = (n.clone(), n.clone());
            plus.move_premises(&e);
            e[k] = -h;
            minus.move_premises(&e);
            let (mut op, mut om) = (vec![0.0; 2], vec![0.0; 2]);
            plus.eval(&x, &mut op);
            minus.eval(&x, &mut om);
            for t in 0..2 {
                let fd = (op[t] - om[t]) / (2.0 * h);
                assert!(
                    (fd - jac[t][k]).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "output {t}, parameter {k}: {} vs {fd}",
                    jac[t][k]
                );
            }
        }
    }

    #[test]
    fn least_squares_recovers_consequents_that_generated_the_data() {
        let truth = toy();
        let (xs, ys) = grid_data(&truth, 20, 10);
        let mut fit = truth.clone();
        for r in &mut fit.rules {
            r.sigma = vec![0.0; 2];
            r.kappa = vec![0.0; 2];
        }
        fit.fit_consequents(&xs, &ys, 1e-12).unwrap();
        assert!(fit.loss(&xs, &ys) < 1e-12, "{}", fit.loss(&xs, &ys));
    }

    #[test]
    fn levenberg_marquardt_lowers_the_loss_of_misplaced_premises() {
        let truth = toy();
        let (xs, ys) = grid_data(&truth, 15, 10);
        let mut fit = truth.clone();
        for r in &mut fit.rules {
            r.centre[0] += 0.08;
            r.width[1] *= 1.3;
        }
        let start = fit.loss(&xs, &ys);
        let mut mu = 1e-2;
        for _ in 0..10 {
            fit.fit_consequents(&xs, &ys, 1e-12).unwrap();
            mu = fit.premise_step(&xs, &ys, mu).0;
        }
        let end = fit.loss(&xs, &ys);
        assert!(end < 0.1 * start, "{start} → {end}");
    }
}
