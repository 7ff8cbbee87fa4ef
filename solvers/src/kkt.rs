//! The one KKT evaluator of docs/formulation.md §2.5. Every backend returns
//! `(w, λ, μ, z)`; this module — never the backend — computes the residuals
//! that reports and statuses are based on.
//!
//! With `r = ∇f + J_cᵀλ + J_gᵀμ − z_lo + z_hi`:
//!
//! * stationarity `‖r‖_∞ / s_d`, `s_d = max(1, ‖(λ, μ, z)‖₁ / (100 · count))`
//!   (IPOPT's scaling; `count` is the number of multipliers);
//! * primal infeasibility `max(‖c‖_∞, ‖max(g, 0)‖_∞, bound violation)`;
//! * complementarity `max(max_i |μ_i g_i|, max_j |z_j (w_j − bound_j)|)`;
//! * dual infeasibility `max(0, −min μ, −min z)`; a nonzero multiplier of an
//!   infinite bound counts here too (the bound does not exist).

use serde::{Deserialize, Serialize};

use crate::error::{check_finite, check_len, EvalError, Quantity};
use crate::nlp::Nlp;
use crate::result::Multipliers;

/// Convergence tolerances: a point is converged when each of its four
/// KKT residuals is within its tolerance ([`KktResiduals::unmet`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tolerances {
    /// Largest admissible scaled constraint or bound violation.
    pub primal: f64,
    /// Largest admissible scaled stationarity residual.
    pub stationarity: f64,
    /// Largest admissible complementarity `|μᵢ gᵢ|`, `|zⱼ (wⱼ − boundⱼ)|`
    /// (the rows are scaled, so this is dimensionless too).
    pub complementarity: f64,
    /// Largest admissible multiplier of the wrong sign (a negative `μ` or
    /// `z`, or any multiplier of an infinite bound).
    pub dual_infeasibility: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Self {
            primal: 1e-6,
            stationarity: 1e-6,
            complementarity: 1e-6,
            dual_infeasibility: 1e-6,
        }
    }
}

/// The largest tolerance a file may set: a looser one would call almost
/// any point converged (the initial guess, say).
pub const MAX_TOLERANCE: f64 = 1e-1;

impl Tolerances {
    /// Checks that every tolerance is finite, positive and at most
    /// [`MAX_TOLERANCE`]; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in self.named() {
            if !(v.is_finite() && v > 0.0 && v <= MAX_TOLERANCE) {
                return Err(format!("{name} must be in (0, {MAX_TOLERANCE}], got {v}"));
            }
        }
        Ok(())
    }

    fn named(&self) -> [(&'static str, f64); 4] {
        [
            ("primal", self.primal),
            ("stationarity", self.stationarity),
            ("complementarity", self.complementarity),
            ("dual_infeasibility", self.dual_infeasibility),
        ]
    }
}

/// One of the four residuals that convergence is judged by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Residual {
    Primal,
    Stationarity,
    Complementarity,
    DualInfeasibility,
}

impl Residual {
    pub fn as_str(self) -> &'static str {
        match self {
            Residual::Primal => "primal infeasibility",
            Residual::Stationarity => "stationarity",
            Residual::Complementarity => "complementarity",
            Residual::DualInfeasibility => "dual infeasibility (a multiplier of the wrong sign)",
        }
    }
}

impl std::fmt::Display for Residual {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The KKT residuals at a point with its multipliers (the default: all
/// zero, no worst entry).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KktResiduals {
    pub objective: f64,
    /// `‖r‖_∞ / s_d`.
    pub stationarity: f64,
    /// `‖r‖_∞`.
    pub stationarity_unscaled: f64,
    /// The scaling `s_d ≥ 1`.
    pub dual_scaling: f64,
    pub primal_infeasibility: f64,
    pub max_eq_violation: f64,
    pub max_ineq_violation: f64,
    pub max_bound_violation: f64,
    /// `max(complementarity_ineq, complementarity_bound)`.
    pub complementarity: f64,
    pub complementarity_ineq: f64,
    pub complementarity_bound: f64,
    pub dual_infeasibility: f64,
    /// Index of the worst equality row, if any row is violated.
    pub worst_eq: Option<usize>,
    /// Index of the worst inequality row, if any row is violated.
    pub worst_ineq: Option<usize>,
    /// Index of the worst bound, if any bound is violated.
    pub worst_bound: Option<usize>,
    /// Index of the largest stationarity entry.
    pub worst_stationarity: Option<usize>,
}

impl KktResiduals {
    /// IPOPT's "overall NLP error": the largest of stationarity, primal
    /// infeasibility, complementarity and dual infeasibility.
    pub fn overall_error(&self) -> f64 {
        self.stationarity
            .max(self.primal_infeasibility)
            .max(self.complementarity)
            .max(self.dual_infeasibility)
    }

    /// The residuals above their tolerances, in the order primal,
    /// stationarity, complementarity, dual infeasibility; empty at a
    /// converged point. A NaN residual counts as unmet.
    pub fn unmet(&self, tol: &Tolerances) -> Vec<Residual> {
        [
            (Residual::Primal, self.primal_infeasibility, tol.primal),
            (Residual::Stationarity, self.stationarity, tol.stationarity),
            (
                Residual::Complementarity,
                self.complementarity,
                tol.complementarity,
            ),
            (
                Residual::DualInfeasibility,
                self.dual_infeasibility,
                tol.dual_infeasibility,
            ),
        ]
        .into_iter()
        .filter(|&(_, v, t)| !(v <= t))
        .map(|(r, _, _)| r)
        .collect()
    }

    /// Whether the point counts as converged (docs/formulation.md §2.5): every
    /// residual within its tolerance. The one rule of convergence: the
    /// backends stop by it and the suite's status is decided by it.
    pub fn is_converged(&self, tol: &Tolerances) -> bool {
        self.unmet(tol).is_empty()
    }
}

/// Largest entry and its index (`None` if every entry is ≤ 0).
fn max_positive(values: impl Iterator<Item = f64>) -> (f64, Option<usize>) {
    let mut best = (0.0, None);
    for (i, v) in values.enumerate() {
        if v > best.0 {
            best = (v, Some(i));
        }
    }
    best
}

/// The largest violation of `c = 0`, of `g ≤ 0` and of the bounds at `w`,
/// each with where it is (0 and `None` where nothing is violated).
struct Violations {
    eq: (f64, Option<usize>),
    ineq: (f64, Option<usize>),
    bound: (f64, Option<usize>),
}

impl Violations {
    fn at(lo: &[f64], hi: &[f64], w: &[f64], c: &[f64], g: &[f64]) -> Self {
        Self {
            eq: max_positive(c.iter().map(|v| v.abs())),
            ineq: max_positive(g.iter().copied()),
            bound: max_positive((0..w.len()).map(|j| (lo[j] - w[j]).max(w[j] - hi[j]))),
        }
    }

    fn max(&self) -> f64 {
        self.eq.0.max(self.ineq.0).max(self.bound.0)
    }
}

/// The primal infeasibility of [`evaluate`] at `w` from the constraint
/// values `c`, `g` there, without the rest of the residuals.
pub fn primal_infeasibility(nlp: &dyn Nlp, w: &[f64], c: &[f64], g: &[f64]) -> f64 {
    Violations::at(nlp.lower_bounds(), nlp.upper_bounds(), w, c, g).max()
}

/// Computes the KKT residuals of `nlp` at `w` with multipliers `m`.
pub fn evaluate(nlp: &dyn Nlp, w: &[f64], m: &Multipliers) -> Result<KktResiduals, EvalError> {
    let d = nlp.dims();
    check_len(Quantity::Variables, d.n_vars, w.len())?;
    check_len(Quantity::Multipliers, d.n_eq, m.lambda.len())?;
    check_len(Quantity::Multipliers, d.n_ineq, m.mu.len())?;
    check_len(Quantity::Multipliers, d.n_vars, m.z_lo.len())?;
    check_len(Quantity::Multipliers, d.n_vars, m.z_hi.len())?;
    check_finite(Quantity::Variables, w)?;
    for v in [&m.lambda, &m.mu, &m.z_lo, &m.z_hi] {
        check_finite(Quantity::Multipliers, v)?;
    }
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());

    let objective = nlp.objective(w)?;
    if !objective.is_finite() {
        return Err(EvalError::NonFinite {
            quantity: Quantity::Objective,
            index: 0,
        });
    }
    let mut c = vec![0.0; d.n_eq];
    let mut g = vec![0.0; d.n_ineq];
    nlp.constraints(w, &mut c, &mut g)?;
    check_finite(Quantity::Equalities, &c)?;
    check_finite(Quantity::Inequalities, &g)?;

    // Stationarity.
    let mut r = vec![0.0; d.n_vars];
    nlp.lagrangian_gradient(w, 1.0, &m.lambda, &m.mu, &mut r)?;
    check_finite(Quantity::Gradient, &r)?;
    for j in 0..d.n_vars {
        r[j] += m.z_hi[j] - m.z_lo[j];
    }
    let (stationarity_unscaled, worst_stationarity) = max_positive(r.iter().map(|v| v.abs()));
    let count = d.n_eq + d.n_ineq + 2 * d.n_vars;
    let l1: f64 = [&m.lambda, &m.mu, &m.z_lo, &m.z_hi]
        .iter()
        .flat_map(|v| v.iter())
        .map(|v| v.abs())
        .sum();
    let dual_scaling = if count == 0 {
        1.0
    } else {
        (l1 / (100.0 * count as f64)).max(1.0)
    };

    let violations = Violations::at(lo, hi, w, &c, &g);
    let primal_infeasibility = violations.max();
    let Violations {
        eq: (max_eq_violation, worst_eq),
        ineq: (max_ineq_violation, worst_ineq),
        bound: (max_bound_violation, worst_bound),
    } = violations;

    // Complementarity and multiplier signs.
    let complementarity_ineq =
        m.mu.iter()
            .zip(&g)
            .map(|(mu, g)| (mu * g).abs())
            .fold(0.0, f64::max);
    let mut complementarity_bound: f64 = 0.0;
    let mut dual_infeasibility: f64 = 0.0;
    for v in m.mu.iter() {
        dual_infeasibility = dual_infeasibility.max(-v);
    }
    for j in 0..d.n_vars {
        for (z, bound) in [(m.z_lo[j], lo[j]), (m.z_hi[j], hi[j])] {
            dual_infeasibility = dual_infeasibility.max(-z);
            if bound.is_finite() {
                complementarity_bound = complementarity_bound.max((z * (w[j] - bound)).abs());
            } else {
                dual_infeasibility = dual_infeasibility.max(z.abs());
            }
        }
    }

    Ok(KktResiduals {
        objective,
        stationarity: stationarity_unscaled / dual_scaling,
        stationarity_unscaled,
        dual_scaling,
        primal_infeasibility,
        max_eq_violation,
        max_ineq_violation,
        max_bound_violation,
        complementarity: complementarity_ineq.max(complementarity_bound),
        complementarity_ineq,
        complementarity_bound,
        dual_infeasibility,
        worst_eq,
        worst_ineq,
        worst_bound,
        worst_stationarity,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::{EqualityQp, Hs071, MixedQp, Reference};

    fn at_solution(p: &dyn Reference) -> (Vec<f64>, Multipliers) {
        (p.solution(), p.multipliers())
    }

    fn assert_clean(p: &dyn Reference, tol: f64) -> KktResiduals {
        let (w, m) = at_solution(p);
        let k = evaluate(p.nlp(), &w, &m).unwrap();
        assert!(
            k.stationarity <= tol,
            "{}: stationarity {}",
            p.name(),
            k.stationarity
        );
        assert!(
            k.primal_infeasibility <= tol,
            "{}: primal {}",
            p.name(),
            k.primal_infeasibility
        );
        assert!(
            k.complementarity <= tol,
            "{}: compl {}",
            p.name(),
            k.complementarity
        );
        assert_eq!(k.dual_infeasibility, 0.0);
        assert!((k.objective - p.optimal_objective()).abs() <= tol);
        k
    }

    #[test]
    fn residuals_vanish_at_known_solutions() {
        assert_clean(&Hs071::new(), 1e-6);
        assert_clean(&EqualityQp::new(), 1e-14);
        assert_clean(&MixedQp::new(), 1e-14);
    }

    #[test]
    fn perturbed_point_shows_in_primal_and_stationarity() {
        let p = MixedQp::new();
        let (mut w, m) = at_solution(&p);
        w[0] += 1e-3; // breaks x1 + x2 + x3 = 1 and stationarity in x1
        let k = evaluate(&p, &w, &m).unwrap();
        assert!((k.max_eq_violation - 1e-3).abs() < 1e-12);
        assert_eq!(k.worst_eq, Some(0));
        assert!((k.stationarity - 1e-3).abs() < 1e-12);
        assert_eq!(k.worst_stationarity, Some(0));
        assert_eq!(k.max_ineq_violation, 0.0);
        assert_eq!(k.max_bound_violation, 0.0);
    }

    /// The primal infeasibility alone (the polish's early rejection) is the
    /// worst violation, worked out by hand: at `x* = (0.3, 0, 0.7)`, `x1`
    /// moved by 1e-3 breaks `x1 + x2 + x3 = 1` by 1e-3; `x2` by −0.02 breaks
    /// that row and `−x2 ≤ 0` by 0.02; `x3` by 0.3 breaks the row and the
    /// bound `x3 ≤ 0.7` by 0.3.
    #[test]
    fn primal_infeasibility_alone_is_the_worst_violation() {
        let p = MixedQp::new();
        let (w0, m) = at_solution(&p);
        let d = p.dims();
        for (j, dw, worst) in [(0, 1e-3, 1e-3), (1, -0.02, 0.02), (2, 0.3, 0.3)] {
            let mut w = w0.clone();
            w[j] += dw;
            let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
            p.constraints(&w, &mut c, &mut g).unwrap();
            let alone = primal_infeasibility(&p, &w, &c, &g);
            assert!((alone - worst).abs() < 1e-12, "x{j}: {alone}");
            let k = evaluate(&p, &w, &m).unwrap();
            assert!((k.primal_infeasibility - worst).abs() < 1e-12, "x{j}");
        }
    }

    #[test]
    fn perturbed_inequality_multiplier_shows_in_stationarity() {
        let p = MixedQp::new();
        let (w, mut m) = at_solution(&p);
        m.mu[0] += 0.05;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!(k.primal_infeasibility < 1e-14);
        assert!((k.stationarity - 0.05).abs() < 1e-12);
        assert_eq!(k.worst_stationarity, Some(1)); // g = −x2 acts on x2
        assert!(k.complementarity < 1e-14); // the row is active: g = 0
    }

    #[test]
    fn wrong_sign_multiplier_is_dual_infeasible_and_inactive_one_breaks_complementarity() {
        let p = MixedQp::new();
        let (mut w, mut m) = at_solution(&p);
        m.mu[0] = -0.2;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!((k.dual_infeasibility - 0.2).abs() < 1e-15);
        // Move x2 off its inequality (feasibly) with the multiplier kept.
        let (_, m0) = at_solution(&p);
        m = m0;
        w[1] = 0.1;
        w[0] = 0.2;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!((k.complementarity_ineq - 0.2 * 0.1).abs() < 1e-15);
        assert_eq!(k.primal_infeasibility, 0.0);
    }

    #[test]
    fn bound_multiplier_perturbations_are_located() {
        let p = MixedQp::new();
        let (mut w, mut m) = at_solution(&p);
        m.z_hi[2] += 0.01;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!((k.stationarity - 0.01).abs() < 1e-12);
        assert_eq!(k.worst_stationarity, Some(2));
        w[2] = 0.75; // past the bound x3 ≤ 0.7
        let k = evaluate(&p, &w, &m).unwrap();
        assert!((k.max_bound_violation - 0.05).abs() < 1e-12);
        assert_eq!(k.worst_bound, Some(2));
        assert!(k.complementarity_bound > 0.0);
        // A multiplier on an infinite bound is not admissible.
        let (w, mut m) = at_solution(&p);
        m.z_lo[0] = 0.3;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!(k.dual_infeasibility >= 0.3);
    }

    #[test]
    fn hs071_perturbations_are_positive() {
        let p = Hs071::new();
        let (mut w, mut m) = at_solution(&p);
        m.lambda[0] *= 1.1;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!(k.stationarity > 1e-3);
        w[3] += 1e-2;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!(k.max_eq_violation > 1e-2);
    }

    #[test]
    fn large_multipliers_are_scaled() {
        let p = EqualityQp::new();
        let (w, mut m) = at_solution(&p);
        // count = 1 + 0 + 2·3 = 7 multipliers; ‖·‖₁ = 7e5 gives s_d = 1000.
        m.lambda[0] = 7e5;
        let k = evaluate(&p, &w, &m).unwrap();
        assert!((k.dual_scaling - 1000.0).abs() < 1e-9);
        assert!((k.stationarity - k.stationarity_unscaled / 1000.0).abs() < 1e-12);
    }

    /// The rule of convergence names exactly the residual that a point,
    /// optimal in every other respect, breaks.
    #[test]
    fn each_residual_alone_is_refused_and_named() {
        let tol = Tolerances::default();
        let unmet = |p: &dyn Nlp, w: &[f64], m: &Multipliers, tol: &Tolerances| {
            evaluate(p, w, m).unwrap().unmet(tol)
        };
        let p = MixedQp::new();
        let (w, m) = at_solution(&p);
        assert!(unmet(&p, &w, &m, &tol).is_empty());

        // Stationarity: λ off by 1e-3 (the rows stay satisfied).
        let mut m1 = m.clone();
        m1.lambda[0] += 1e-3;
        assert_eq!(unmet(&p, &w, &m1, &tol), [Residual::Stationarity]);

        // A violated row: x1 moved by δ breaks the equality, and the
        // multipliers moved with it keep the gradient of the Lagrangian at
        // zero (λ, μ by −δ, z_hi,3 by +δ), the active rows active.
        let d = 1e-3;
        let mut w2 = w.clone();
        w2[0] += d;
        let mut m2 = m.clone();
        m2.lambda[0] -= d;
        m2.mu[0] -= d;
        m2.z_hi[2] += d;
        assert_eq!(unmet(&p, &w2, &m2, &tol), [Residual::Primal]);

        // A multiplier of an infinite bound (x1 has none), on both sides
        // so that the gradient does not see it.
        let mut m3 = m.clone();
        m3.z_lo[0] = 1e-3;
        m3.z_hi[0] = 1e-3;
        assert_eq!(unmet(&p, &w, &m3, &tol), [Residual::DualInfeasibility]);

        // Complementarity: the box QP's interior x2 = 1.5 of [0, 10] given
        // equal multipliers on both its bounds.
        let b = crate::testproblems::BoxQp::new();
        let (wb, mut mb) = (b.solution(), b.multipliers());
        assert!(unmet(&b, &wb, &mb, &tol).is_empty());
        mb.z_lo[1] += 1e-3;
        mb.z_hi[1] += 1e-3;
        assert_eq!(unmet(&b, &wb, &mb, &tol), [Residual::Complementarity]);

        // A negative multiplier: both of x2's bound multipliers at −5e-8
        // (the gradient unchanged; complementarity 5e-8 × 8.5 within 1e-6),
        // refused by a sign tolerance of 1e-8.
        let (wb, mut mb) = (b.solution(), b.multipliers());
        mb.z_lo[1] = -5e-8;
        mb.z_hi[1] = -5e-8;
        let strict = Tolerances {
            dual_infeasibility: 1e-8,
            ..tol
        };
        assert_eq!(unmet(&b, &wb, &mb, &strict), [Residual::DualInfeasibility]);
        assert!(unmet(&b, &wb, &mb, &tol).is_empty());
    }

    #[test]
    fn a_nan_residual_is_never_converged() {
        let p = MixedQp::new();
        let (w, m) = at_solution(&p);
        let mut k = evaluate(&p, &w, &m).unwrap();
        k.complementarity = f64::NAN;
        assert_eq!(k.unmet(&Tolerances::default()), [Residual::Complementarity]);
    }

    #[test]
    fn tolerances_must_be_positive_and_at_most_a_tenth() {
        for (field, v) in [
            ("primal", 0.0),
            ("stationarity", 1e308),
            ("complementarity", f64::NAN),
            ("dual_infeasibility", -1.0),
        ] {
            let mut t = Tolerances::default();
            match field {
                "primal" => t.primal = v,
                "stationarity" => t.stationarity = v,
                "complementarity" => t.complementarity = v,
                _ => t.dual_infeasibility = v,
            }
            let e = t.validate().unwrap_err();
            assert!(e.starts_with(field), "{e}");
        }
        assert!(Tolerances::default().validate().is_ok());
    }

    #[test]
    fn non_finite_inputs_are_typed_errors() {
        let p = Hs071::new();
        let (mut w, m) = at_solution(&p);
        w[1] = f64::NAN;
        assert_eq!(
            evaluate(&p, &w, &m).unwrap_err(),
            EvalError::NonFinite {
                quantity: Quantity::Variables,
                index: 1
            }
        );
        let w = vec![1.0; 3];
        assert!(matches!(
            evaluate(&p, &w, &m),
            Err(EvalError::Dimension { .. })
        ));
    }
}
