//! The one rule of convergence on a bundled problem: at the ALD's
//! converged point of pkm-line-uniform, each residual broken alone is
//! refused and named, and the solve record says which residuals failed.

mod common;

use common::{bundled_problem, options};
use trajbench::solve::solve;
use trajbench::suite::SolverName;
use trajbench::transcription::transcribe;
use trajbench_solvers::kkt::{evaluate, Residual};
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{Nlp, Status, Tolerances};

#[test]
fn on_a_bundled_problem_each_residual_alone_is_refused_and_named() {
    let p = bundled_problem("pkm-line-uniform");
    let r = solve(&p, &SolverName::Ald.backend(&p), &options(&p), &mut Silent).unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(r.unmet.is_empty());
    assert_eq!(r.tolerances, Some(p.tolerances));
    let nlp = transcribe(&p).unwrap();
    let nlp: &dyn Nlp = nlp.as_ref();
    let tol = p.tolerances;
    let unmet = |w: &[f64], m: &trajbench_solvers::Multipliers, tol: &Tolerances| {
        evaluate(nlp, w, m).unwrap().unmet(tol)
    };
    let (w, m) = (r.w.clone(), r.multipliers.clone());
    assert!(unmet(&w, &m, &tol).is_empty());

    // Stationarity: one equality multiplier off by 1e-2.
    let mut m1 = m.clone();
    m1.lambda[0] += 1e-2;
    assert_eq!(unmet(&w, &m1, &tol), [Residual::Stationarity]);

    // A violated row: the first variable moved by 1e-3 breaks the end
    // conditions; its effect on stationarity (the Hessian's entries times
    // 1e-3) and on complementarity (the active rows' multipliers times
    // their change) is let pass by loose tolerances of those two.
    let mut w2 = w.clone();
    w2[0] += 1e-3;
    let loose = Tolerances {
        stationarity: 0.1,
        complementarity: 0.1,
        ..tol
    };
    assert_eq!(unmet(&w2, &m, &loose), [Residual::Primal]);
    assert!(unmet(&w2, &m, &tol).contains(&Residual::Primal));

    // Complementarity and signs: a variable strictly inside two finite
    // bounds, given the same multiplier on both (the gradient of the
    // Lagrangian does not see it).
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let j = (0..w.len())
        .find(|&j| {
            lo[j].is_finite() && hi[j].is_finite() && w[j] - lo[j] > 1e-2 && hi[j] - w[j] > 1e-2
        })
        .expect("an interior variable with finite bounds");
    let width = hi[j] - lo[j];
    let mut m3 = m.clone();
    m3.z_lo[j] += 1e-3;
    m3.z_hi[j] += 1e-3;
    assert_eq!(unmet(&w, &m3, &tol), [Residual::Complementarity]);
    // Both at −ε: wrong signs, complementarity ε × width within 1e-6.
    let eps = 0.5e-6 / width;
    let mut m4 = m.clone();
    m4.z_lo[j] = -eps;
    m4.z_hi[j] = -eps;
    let strict = Tolerances {
        dual_infeasibility: eps / 10.0,
        ..tol
    };
    assert_eq!(unmet(&w, &m4, &strict), [Residual::DualInfeasibility]);
}

/// A record of a solve that is not converged names what failed.
#[test]
fn a_record_names_the_residuals_that_failed() {
    let mut p = bundled_problem("pkm-line-uniform");
    p.solver.ald.max_outer_iterations = 1;
    let r = solve(&p, &SolverName::Ald.backend(&p), &options(&p), &mut Silent).unwrap();
    assert_ne!(r.status, Status::Converged);
    assert!(!r.unmet.is_empty());
    assert!(r.message.contains("not within tolerance"), "{}", r.message);
    assert!(r.message.contains(r.unmet[0].as_str()), "{}", r.message);
}
