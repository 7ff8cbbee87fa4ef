//! The SQP on the bank of reference NLPs, and its elastic fallback.

use trajbench_solvers::error::EvalError;
use trajbench_solvers::sqp::{HessianKind, SqpSettings};
use trajbench_solvers::testproblems::{all, Reference};
use trajbench_solvers::{
    Backend, History, JacobianStructure, LagrangianHessian, Nlp, NlpDims, SolveOptions,
    SparsityPattern, Status,
};

fn run(nlp: &dyn Nlp, w0: &[f64], s: SqpSettings) -> trajbench_solvers::SolveResult {
    Backend::Sqp(s)
        .solve(nlp, w0, &SolveOptions::default(), &mut History::default())
        .unwrap()
}

#[test]
fn every_reference_problem_reaches_its_optimum_with_either_hessian() {
    // HS071 and the box QP provide a Hessian; the other reference NLPs do
    // not, and for them the exact setting falls back to BFGS.
    for hessian in [HessianKind::Exact, HessianKind::Bfgs] {
        for p in all() {
            let r = run(
                p.nlp(),
                &p.initial_point(),
                SqpSettings {
                    hessian,
                    ..Default::default()
                },
            );
            assert_eq!(
                r.status,
                Status::Converged,
                "{} {hessian:?}: {}",
                p.name(),
                r.message
            );
            let f = p.nlp().objective(&r.w).unwrap();
            assert!(
                (f - p.optimal_objective()).abs() <= 1e-6 * p.optimal_objective().abs().max(1.0),
                "{}: f = {f}",
                p.name()
            );
        }
    }
}

/// `min (x − 1)² + y²` s.t. `x² − 4 = 0`, `x ∈ [0, 3]`, from `x = 0.5`:
/// the linearization asks for `dx = 3.75`, past the bound, so Clarabel
/// finds the first QP primal infeasible; the elastic QP must carry the
/// solve to `x = 2` (with `λ = −1/2`).
struct BoundedRoot {
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Nlp for BoundedRoot {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 2,
            n_eq: 1,
            n_ineq: 0,
        }
    }
    fn lower_bounds(&self) -> &[f64] {
        &self.lo
    }
    fn upper_bounds(&self) -> &[f64] {
        &self.hi
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.5, 0.5]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((x[0] - 1.0).powi(2) + x[1] * x[1])
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = 2.0 * (x[0] - 1.0);
        g[1] = 2.0 * x[1];
        Ok(())
    }
    fn constraints(&self, x: &[f64], c: &mut [f64], _g: &mut [f64]) -> Result<(), EvalError> {
        c[0] = x[0] * x[0] - 4.0;
        Ok(())
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure {
            eq: SparsityPattern::dense(1, 2),
            ineq: SparsityPattern::new(0, 2),
        }
    }
    fn jacobian_values(&self, x: &[f64], jc: &mut [f64], _jg: &mut [f64]) -> Result<(), EvalError> {
        jc[0] = 2.0 * x[0];
        jc[1] = 0.0;
        Ok(())
    }
}

#[test]
fn an_infeasible_qp_goes_through_the_elastic_qp() {
    let p = BoundedRoot {
        lo: [0.0, -1.0],
        hi: [3.0, 1.0],
    };
    let r = run(&p, &p.initial_point(), SqpSettings::default());
    assert!(
        r.history
            .iter()
            .any(|h| h.note.as_deref().is_some_and(|n| n.contains("elastic"))),
        "{:?}",
        r.history
    );
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(
        (r.w[0] - 2.0).abs() < 1e-6 && r.w[1].abs() < 1e-6,
        "{:?}",
        r.w
    );
    assert!((r.multipliers.lambda[0] + 0.5).abs() < 1e-6);
}

/// `min sin(πx/12) cos(πy/16)` s.t. `4x − 3y = 0`, from `(0, 0)`, where
/// the Lagrangian Hessian is exactly zero: a QP with `B = 0` is unbounded
/// along the constraint, so the first step needs a convexified `B`. Along
/// the line `f = ½ sin(πx/6)`, whose minima are at `x = −3 + 12k`
/// (`f = −½`, `λ = −π/96`).
struct FlatStart;

const PI: f64 = std::f64::consts::PI;

impl Nlp for FlatStart {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 2,
            n_eq: 1,
            n_ineq: 0,
        }
    }
    fn lower_bounds(&self) -> &[f64] {
        &[f64::NEG_INFINITY; 2]
    }
    fn upper_bounds(&self) -> &[f64] {
        &[f64::INFINITY; 2]
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        Ok((PI * x[0] / 12.0).sin() * (PI * x[1] / 16.0).cos())
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        let (a, b) = (PI * x[0] / 12.0, PI * x[1] / 16.0);
        g[0] = PI / 12.0 * a.cos() * b.cos();
        g[1] = -PI / 16.0 * a.sin() * b.sin();
        Ok(())
    }
    fn constraints(&self, x: &[f64], c: &mut [f64], _g: &mut [f64]) -> Result<(), EvalError> {
        c[0] = 4.0 * x[0] - 3.0 * x[1];
        Ok(())
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure {
            eq: SparsityPattern::dense(1, 2),
            ineq: SparsityPattern::new(0, 2),
        }
    }
    fn jacobian_values(
        &self,
        _x: &[f64],
        jc: &mut [f64],
        _jg: &mut [f64],
    ) -> Result<(), EvalError> {
        jc[0] = 4.0;
        jc[1] = -3.0;
        Ok(())
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        Some(self)
    }
}

impl LagrangianHessian for FlatStart {
    fn hessian_structure(&self) -> SparsityPattern {
        let mut p = SparsityPattern::new(2, 2);
        p.push(0, 0);
        p.push(1, 0);
        p.push(1, 1);
        p
    }
    fn hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        _lambda: &[f64],
        _mu: &[f64],
        v: &mut [f64],
    ) -> Result<(), EvalError> {
        let (a, b) = (PI * x[0] / 12.0, PI * x[1] / 16.0);
        v[0] = -sigma * (PI / 12.0).powi(2) * a.sin() * b.cos();
        v[1] = -sigma * (PI / 12.0) * (PI / 16.0) * a.cos() * b.sin();
        v[2] = -sigma * (PI / 16.0).powi(2) * a.sin() * b.cos();
        Ok(())
    }
}

#[test]
fn a_start_where_the_hessian_vanishes_still_takes_a_first_step() {
    let p = FlatStart;
    let r = run(&p, &p.initial_point(), SqpSettings::default());
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    // At a minimum on the line (every one, x = −3 + 12k, has f = −½ and
    // λ = −π/96).
    assert!((4.0 * r.w[0] - 3.0 * r.w[1]).abs() < 1e-6, "{:?}", r.w);
    assert!((p.objective(&r.w).unwrap() + 0.5).abs() < 1e-9, "{:?}", r.w);
    assert!((r.multipliers.lambda[0] + PI / 96.0).abs() < 1e-6);
}

#[test]
fn invalid_settings_are_an_error() {
    let p = &all()[0];
    let e = Backend::Sqp(SqpSettings {
        armijo: 0.9,
        ..Default::default()
    })
    .solve(
        p.nlp(),
        &p.initial_point(),
        &SolveOptions::default(),
        &mut History::default(),
    );
    assert!(e.unwrap_err().contains("armijo"));
}

#[allow(dead_code)]
fn _uses(_: &dyn Reference) {}

/// Nocedal & Wright's Example 15.4, the Maratos effect:
/// `min 2(x1² + x2² − 1) − x1` s.t. `x1² + x2² − 1 = 0`, optimum `(1, 0)`
/// with `λ = −3/2`. From a feasible point on the circle the full SQP step
/// raises both `f` and the constraint violation, so the ℓ1 merit rejects
/// it even arbitrarily close to the solution; the second-order
/// correction must be what is accepted, and the fast local convergence
/// kept.
struct Maratos;

impl Nlp for Maratos {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: 2,
            n_eq: 1,
            n_ineq: 0,
        }
    }
    fn lower_bounds(&self) -> &[f64] {
        &[f64::NEG_INFINITY; 2]
    }
    fn upper_bounds(&self) -> &[f64] {
        &[f64::INFINITY; 2]
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.4f64.cos(), 0.4f64.sin()]
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        Ok(2.0 * (x[0] * x[0] + x[1] * x[1] - 1.0) - x[0])
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) -> Result<(), EvalError> {
        g[0] = 4.0 * x[0] - 1.0;
        g[1] = 4.0 * x[1];
        Ok(())
    }
    fn constraints(&self, x: &[f64], c: &mut [f64], _g: &mut [f64]) -> Result<(), EvalError> {
        c[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
        Ok(())
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure {
            eq: SparsityPattern::dense(1, 2),
            ineq: SparsityPattern::new(0, 2),
        }
    }
    fn jacobian_values(&self, x: &[f64], jc: &mut [f64], _jg: &mut [f64]) -> Result<(), EvalError> {
        jc[0] = 2.0 * x[0];
        jc[1] = 2.0 * x[1];
        Ok(())
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        Some(self)
    }
}

impl LagrangianHessian for Maratos {
    fn hessian_structure(&self) -> SparsityPattern {
        let mut p = SparsityPattern::new(2, 2);
        p.rows.extend([0, 1]);
        p.cols.extend([0, 1]);
        p
    }
    fn hessian_values(
        &self,
        _x: &[f64],
        sigma: f64,
        lambda: &[f64],
        _mu: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        values.fill(4.0 * sigma + 2.0 * lambda[0]);
        Ok(())
    }
}

/// Solves the Maratos example with `settings` and checks that it reached
/// the solution (1, 0), with `λ = −3/2`, in at most ten iterations.
fn solve_maratos(settings: SqpSettings) -> trajbench_solvers::SolveResult {
    let r = run(&Maratos, &Maratos.initial_point(), settings);
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(
        (r.w[0] - 1.0).abs() < 1e-6 && r.w[1].abs() < 1e-6,
        "{:?}",
        r.w
    );
    assert!(
        (r.multipliers.lambda[0] + 1.5).abs() < 1e-5,
        "{:?}",
        r.multipliers
    );
    assert!(
        r.iterations.outer <= 10,
        "{} iterations",
        r.iterations.outer
    );
    r
}

#[test]
fn the_maratos_effect_is_overcome_by_the_second_order_correction() {
    // The ℓ1 merit's remedy; the filter (the default) accepts these full
    // steps as they are (below).
    let r = solve_maratos(SqpSettings {
        globalization: trajbench_solvers::sqp::Globalization::Merit,
        ..SqpSettings::default()
    });
    let corrected = r
        .history
        .iter()
        .filter(|h| h.note.as_deref() == Some("second-order correction"))
        .count();
    assert!(corrected > 0, "no step was corrected: {:#?}", r.history);
}

#[test]
fn the_filter_solves_the_maratos_example_without_the_merits_correction() {
    let r = solve_maratos(SqpSettings::default());
    // Neither the merit's correction nor the merit itself was needed.
    assert!(
        r.history.iter().all(|h| h.note.is_none()),
        "{:#?}",
        r.history
    );
}
