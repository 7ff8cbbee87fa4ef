//! The Powell–Hestenes–Rockafellar augmented Lagrangian (T3.14, T4.49–T4.50)
//!
//! ```text
//! Φ(w) = f + λᵀc + (ρ/2)‖c‖² + (1/(2ρ)) Σ_i [max(0, μ_i + ρ g_i)² − μ_i²]
//! ∇Φ(w) = ∇f + J_cᵀ(λ + ρc) + J_gᵀ max(0, μ + ρg)
//! ```
//!
//! Each inequality has its own penalty `ρ_i = ρ s_i` (every `s_i = 1`
//! unless the inequalities keep their own: [`PenaltyRows`](super::PenaltyRows));
//! in the inequalities' terms `ρ` above stands for each row's.
//!
//! In the projected variant the equalities it projects
//! ([`Merit::projected`]) have their penalty left out: `Φ` keeps only
//! `λᵀc`, `λ` the least-squares multipliers that the inner loop tracks
//! (`Tangent::track_multipliers`). On `c = 0` that term vanishes; it
//! matters between points restored to slightly different residuals —
//! without it, a trial point restored from the iterate's `‖c‖ ≈ 1e-8` to
//! 1e-16 changes `Φ` by the first-order term of that normal move, which
//! the line search's model along the tangent direction does not see, and
//! the search backtracks to nothing — and in `∇Φ`, whose differences (the
//! L-BFGS pairs) then carry the curvature `Σ λ_i ∇²c_i` of the constraint
//! surface.

use crate::error::EvalError;
use crate::nlp::Nlp;

/// Multipliers, penalty and scratch of the augmented Lagrangian.
pub struct Merit {
    /// The penalty: the equalities', and the largest of the inequalities'.
    pub rho: f64,
    /// Each inequality's penalty relative to `rho` (in `(0, 1]`):
    /// `ρ_i = rho · s_i`.
    pub scale_ineq: Vec<f64>,
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    /// The equalities kept by projection (the projected variant), which
    /// have no penalty term: all `false` in the plain variant.
    pub projected: Vec<bool>,
    y_eq: Vec<f64>,
    y_ineq: Vec<f64>,
}

/// A point with everything the inner loop needs of it.
pub struct Point {
    pub w: Vec<f64>,
    pub f: f64,
    pub phi: f64,
    pub c: Vec<f64>,
    pub g: Vec<f64>,
    pub grad: Vec<f64>,
}

impl Point {
    pub fn new(n: usize, n_eq: usize, n_ineq: usize) -> Self {
        Self {
            w: vec![0.0; n],
            f: 0.0,
            phi: 0.0,
            c: vec![0.0; n_eq],
            g: vec![0.0; n_ineq],
            grad: vec![0.0; n],
        }
    }
}

impl Merit {
    /// Every equality penalized (`equalities`) or every one projected.
    pub fn new(n_eq: usize, n_ineq: usize, rho: f64, equalities: bool) -> Self {
        Self {
            rho,
            scale_ineq: vec![1.0; n_ineq],
            lambda: vec![0.0; n_eq],
            mu: vec![0.0; n_ineq],
            projected: vec![!equalities; n_eq],
            y_eq: vec![0.0; n_eq],
            y_ineq: vec![0.0; n_ineq],
        }
    }

    /// Inequality `i`'s penalty `ρ s_i`.
    pub fn rho_ineq(&self, i: usize) -> f64 {
        self.rho * self.scale_ineq[i]
    }

    /// Evaluates `f`, `c`, `g` and `Φ` at `p.w`.
    pub fn value(&self, nlp: &dyn Nlp, p: &mut Point) -> Result<(), EvalError> {
        p.f = nlp.objective(&p.w)?;
        nlp.constraints(&p.w, &mut p.c, &mut p.g)?;
        let mut phi = p.f;
        for ((l, c), &projected) in self.lambda.iter().zip(&p.c).zip(&self.projected) {
            let penalty = if projected { 0.0 } else { 0.5 * self.rho };
            phi += l * c + penalty * c * c;
        }
        for (i, (m, g)) in self.mu.iter().zip(&p.g).enumerate() {
            let rho = self.rho_ineq(i);
            let t = (m + rho * g).max(0.0);
            phi += (t * t - m * m) / (2.0 * rho);
        }
        if !phi.is_finite() {
            return Err(EvalError::NonFinite {
                quantity: crate::Quantity::Objective,
                index: 0,
            });
        }
        p.phi = phi;
        Ok(())
    }

    /// Evaluates `∇Φ` at `p.w` (after [`Merit::value`] at the same point).
    pub fn gradient(&mut self, nlp: &dyn Nlp, p: &mut Point) -> Result<(), EvalError> {
        self.first_order_multipliers(&p.c, &p.g);
        nlp.lagrangian_gradient(&p.w, 1.0, &self.y_eq, &self.y_ineq, &mut p.grad)
    }

    /// The first-order multiplier estimates `λ + ρc` (`λ` in the projected
    /// variant), `max(0, μ + ρg)` at `c, g`, kept in the scratch and
    /// returned.
    pub fn first_order_multipliers(&mut self, c: &[f64], g: &[f64]) -> (&[f64], &[f64]) {
        for i in 0..c.len() {
            self.y_eq[i] = if self.projected[i] {
                self.lambda[i]
            } else {
                self.lambda[i] + self.rho * c[i]
            };
        }
        for i in 0..g.len() {
            self.y_ineq[i] = (self.mu[i] + self.rho_ineq(i) * g[i]).max(0.0);
        }
        (&self.y_eq, &self.y_ineq)
    }

    /// The multiplier update `λ ← λ + ρc`, `μ ← max(0, μ + ρg)`.
    pub fn update_multipliers(&mut self, c: &[f64], g: &[f64]) {
        self.first_order_multipliers(c, g);
        self.lambda.copy_from_slice(&self.y_eq);
        self.mu.copy_from_slice(&self.y_ineq);
    }

    /// The violation measure of the outer loop:
    /// `max(‖c‖_∞, max_i |max(g_i, −μ_i/ρ)|)` (it vanishes exactly at a
    /// feasible, complementary point).
    pub fn violation(&self, c: &[f64], g: &[f64]) -> f64 {
        let ce = c.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        (0..g.len()).fold(ce, |a, i| a.max(self.ineq_violation(i, g[i])))
    }

    /// Inequality `i`'s term of [`Merit::violation`] at `g_i`:
    /// `|max(g_i, −μ_i/ρ_i)|`.
    pub fn ineq_violation(&self, i: usize, g: f64) -> f64 {
        g.max(-self.mu[i] / self.rho_ineq(i)).abs()
    }

    /// The penalty raised to `rho`. With `own` (the inequalities' own
    /// penalties, [`PenaltyRows::Violated`](super::PenaltyRows::Violated)),
    /// an inequality whose violation at `g` is within `eta` keeps its
    /// penalty (its scale falls by the raise's factor), and a violated one
    /// takes the new penalty (scale 1); the equalities always take it.
    pub fn raise(&mut self, rho: f64, g: &[f64], eta: f64, own: bool) {
        if own {
            let factor = rho / self.rho;
            for i in 0..g.len() {
                self.scale_ineq[i] = if self.ineq_violation(i, g[i]) <= eta {
                    self.scale_ineq[i] / factor
                } else {
                    1.0
                };
            }
        }
        self.rho = rho;
    }

    /// ‖(λ, μ)‖_∞.
    pub fn multiplier_norm(&self) -> f64 {
        self.lambda
            .iter()
            .chain(&self.mu)
            .fold(0.0f64, |a, v| a.max(v.abs()))
    }
}

/// The unit tests' point: HS071 at `w = (1.2, 4.5, 3.9, 1.4)` with
/// `λ = 0.3`, `μ = 0.8`, `ρ = 7` (the inequality active in `Φ`), `Φ` and
/// `∇Φ` evaluated, the equalities penalized or not (`equalities`).
#[cfg(test)]
pub fn hs071_test_point(nlp: &crate::testproblems::Hs071, equalities: bool) -> (Merit, Point) {
    let mut merit = Merit::new(1, 1, 7.0, equalities);
    merit.lambda[0] = 0.3;
    merit.mu[0] = 0.8;
    let mut p = Point::new(4, 1, 1);
    p.w = vec![1.2, 4.5, 3.9, 1.4];
    merit.value(nlp, &mut p).unwrap();
    merit.gradient(nlp, &mut p).unwrap();
    (merit, p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::Hs071;

    /// With the inequality at its own penalty, `∇Φ` agrees with central
    /// differences of `Φ` (the inequality active at `0.5ρ`).
    #[test]
    fn the_gradient_with_the_rows_own_penalties_agrees_with_differences() {
        let nlp = Hs071::new();
        let mut merit = Merit::new(1, 1, 7.0, true);
        merit.lambda[0] = 0.3;
        merit.mu[0] = 40.0;
        merit.scale_ineq[0] = 0.5;
        let mut p = Point::new(4, 1, 1);
        p.w = vec![1.2, 4.5, 3.9, 1.4];
        merit.value(&nlp, &mut p).unwrap();
        assert!(merit.mu[0] + merit.rho_ineq(0) * p.g[0] > 0.0, "active");
        merit.gradient(&nlp, &mut p).unwrap();
        let h = 1e-6;
        for j in 0..4 {
            let phi = |x: f64| {
                let mut q = Point::new(4, 1, 1);
                q.w = p.w.clone();
                q.w[j] += x;
                merit.value(&nlp, &mut q).unwrap();
                q.phi
            };
            let fd = (phi(h) - phi(-h)) / (2.0 * h);
            assert!(
                (fd - p.grad[j]).abs() <= 1e-6 * (1.0 + fd.abs()),
                "∂Φ/∂w_{j}: {} vs {fd}",
                p.grad[j]
            );
        }
    }

    /// With the inequalities' own penalties, a raise leaves the penalty of
    /// an inequality within `η` where it was and gives a violated one the
    /// new penalty, even one that had kept a smaller one; the equalities
    /// take it. Without, every row takes it.
    #[test]
    fn a_raise_keeps_the_penalty_of_the_satisfied_inequalities() {
        let mut merit = Merit::new(1, 3, 30.0, true);
        merit.scale_ineq = vec![1.0, 1.0, 0.1];
        let g = [-1.0, 2e-2, 3e-2];
        merit.raise(300.0, &g, 1e-4, true);
        assert_eq!(merit.rho, 300.0);
        let got: Vec<f64> = (0..3).map(|i| merit.rho_ineq(i)).collect();
        for (got, want) in got.iter().zip([30.0, 300.0, 300.0]) {
            assert!((got - want).abs() <= 1e-12 * want, "{got:?}");
        }
        merit.raise(3000.0, &g, 1e-4, false);
        let got: Vec<f64> = (0..3).map(|i| merit.rho_ineq(i)).collect();
        for (got, want) in got.iter().zip([300.0, 3000.0, 3000.0]) {
            assert!((got - want).abs() <= 1e-9 * want, "{got:?}");
        }
    }
}
