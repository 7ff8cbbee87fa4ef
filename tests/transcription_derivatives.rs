//! Every gradient, Jacobian and Lagrangian Hessian of every bundled problem,
//! in both transcriptions, agrees with central finite differences at random
//! points (docs/formulation.md §2.4; issue: relative error ≤ 1e-6); the equalities
//! evaluated alone agree with the full evaluation.

mod common;

use common::{bundled, load};
use trajbench::ocp::Problem;
use trajbench::ocp::TimeGrid;
use trajbench::online::rng::SplitMix64;
use trajbench::transcription::{convert, MultipleShooting, SingleShooting, Transcription};
use trajbench_solvers::derivative_check::check_first_derivatives;
use trajbench_solvers::Nlp;

/// A random point near the initial guess, inside the bounds, where the
/// model can be evaluated (the manipulator assemblable), drawn again until
/// it is.
fn random_point(nlp: &SingleShooting, rng: &mut SplitMix64) -> Vec<f64> {
    for _ in 0..100 {
        let w = draw_point(nlp, rng);
        if nlp.objective(&w).is_ok() {
            return w;
        }
    }
    panic!("no evaluable random point in 100 draws");
}

fn draw_point(nlp: &SingleShooting, rng: &mut SplitMix64) -> Vec<f64> {
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let layout = nlp.layout();
    let mut w = nlp.initial_point();
    let total: f64 = (0..layout.steps).map(|k| w[layout.h_col(k)]).sum();
    for k in 0..layout.steps {
        // Keep the drift of the rollout to about 5 cm (or 0.05 rad), so
        // that the manipulator stays assemblable.
        let h = w[layout.h_col(k)];
        for j in 0..layout.n {
            let c = layout.v_col(k, j);
            let span = if hi[c].is_finite() { hi[c] } else { 1.0 };
            let amp = (0.3 * span).min(0.05 / (h * total));
            w[c] = (w[c] + amp * rng.range(-1.0, 1.0)).clamp(lo[c], hi[c]);
        }
        let c = layout.h_col(k);
        w[c] = (w[c] * (1.0 + 0.2 * rng.range(-1.0, 1.0))).clamp(lo[c], hi[c]);
    }
    w
}

/// The multiple-shooting point of a random single-shooting point, its
/// states moved off the rollout (so that the defects are not zero).
fn random_ms_point(ss: &SingleShooting, ms: &MultipleShooting, rng: &mut SplitMix64) -> Vec<f64> {
    let mut w = convert(ss, &random_point(ss, rng), ms).unwrap();
    let l = ms.layout();
    for k in 1..=l.steps {
        for i in 0..2 * l.n {
            if let Some(c) = l.x_col(k, i) {
                w[c] += 1e-3 * rng.range(-1.0, 1.0);
            }
        }
    }
    w
}

/// Both transcriptions of `problem` and three points of each: the initial
/// guess and two random points.
fn points(problem: &Problem, rng: &mut SplitMix64) -> Vec<(Box<dyn Transcription>, Vec<f64>)> {
    let ss = SingleShooting::new(problem).unwrap();
    let ms = MultipleShooting::new(problem).unwrap();
    let mut out: Vec<(Box<dyn Transcription>, Vec<f64>)> = Vec::new();
    for trial in 0..3 {
        let (a, b) = if trial == 0 {
            (ss.initial_point(), ms.initial_point())
        } else {
            (random_point(&ss, rng), random_ms_point(&ss, &ms, rng))
        };
        out.push((Box::new(SingleShooting::new(problem).unwrap()), a));
        out.push((Box::new(MultipleShooting::new(problem).unwrap()), b));
    }
    out
}

/// Multipliers on every row: `λ` in (−1, 1), `μ` in [0, 1).
fn random_multipliers(d: trajbench_solvers::NlpDims, rng: &mut SplitMix64) -> (Vec<f64>, Vec<f64>) {
    let lambda = (0..d.n_eq).map(|_| rng.range(-1.0, 1.0)).collect();
    let mu = (0..d.n_ineq).map(|_| rng.range(-1.0, 1.0).abs()).collect();
    (lambda, mu)
}

#[test]
fn every_bundled_problem_has_exact_first_derivatives() {
    let mut rng = SplitMix64::new(2007);
    for path in bundled() {
        let problem = load(&path);
        for (nlp, w) in points(&problem, &mut rng) {
            let r = check_first_derivatives(nlp.as_ref(), &w, 1e-6).unwrap();
            assert!(
                r.max_rel_error() <= 1e-6,
                "{} ({}): {r:?}",
                problem.name,
                nlp.kind().label()
            );
        }
    }
}

/// The derivative check itself can fail: a wrong Jacobian entry is caught.
#[test]
fn derivative_check_detects_a_wrong_derivative() {
    struct Broken(SingleShooting);
    impl Nlp for Broken {
        fn dims(&self) -> trajbench_solvers::NlpDims {
            self.0.dims()
        }
        fn lower_bounds(&self) -> &[f64] {
            self.0.lower_bounds()
        }
        fn upper_bounds(&self) -> &[f64] {
            self.0.upper_bounds()
        }
        fn initial_point(&self) -> Vec<f64> {
            self.0.initial_point()
        }
        fn objective(&self, w: &[f64]) -> Result<f64, trajbench_solvers::EvalError> {
            self.0.objective(w)
        }
        fn gradient(&self, w: &[f64], g: &mut [f64]) -> Result<(), trajbench_solvers::EvalError> {
            self.0.gradient(w, g)?;
            g[0] *= 1.0 + 1e-4;
            Ok(())
        }
        fn constraints(
            &self,
            w: &[f64],
            c: &mut [f64],
            g: &mut [f64],
        ) -> Result<(), trajbench_solvers::EvalError> {
            self.0.constraints(w, c, g)
        }
        fn jacobian_structure(&self) -> trajbench_solvers::JacobianStructure {
            self.0.jacobian_structure()
        }
        fn jacobian_values(
            &self,
            w: &[f64],
            a: &mut [f64],
            b: &mut [f64],
        ) -> Result<(), trajbench_solvers::EvalError> {
            self.0.jacobian_values(w, a, b)
        }
    }
    let p = common::bundled_problem("pkm-line");
    let b = Broken(SingleShooting::new(&p).unwrap());
    let r = check_first_derivatives(&b, &b.initial_point(), 1e-6).unwrap();
    assert!(r.gradient.0 > 1e-6);
}

#[test]
fn jacobian_patterns_are_valid_and_uniform_grids_share_one_step() {
    for path in bundled() {
        let problem = load(&path);
        let ms = MultipleShooting::new(&problem).unwrap();
        let s = ms.jacobian_structure();
        s.eq.validate().unwrap();
        s.ineq.validate().unwrap();
        let h = trajbench_solvers::Nlp::hessian(&ms)
            .unwrap()
            .hessian_structure();
        h.validate().unwrap();
        assert!(h.rows.iter().zip(&h.cols).all(|(r, c)| r >= c));
        let nlp = SingleShooting::new(&problem).unwrap();
        let s = nlp.jacobian_structure();
        s.eq.validate().unwrap();
        s.ineq.validate().unwrap();
        let d = nlp.dims();
        let n = problem.robot.dof();
        let steps = problem.grid.steps;
        match problem.grid.time_grid {
            TimeGrid::Variable => assert_eq!(d.n_vars, steps * (n + 1)),
            TimeGrid::Uniform => assert_eq!(d.n_vars, steps * n + 1),
        }
    }
}

/// The exact Lagrangian Hessian agrees with central differences of the
/// Lagrangian gradient, on every bundled problem, with multipliers on
/// every row.
#[test]
fn every_bundled_problem_has_an_exact_lagrangian_hessian() {
    use trajbench_solvers::derivative_check::check_hessian;
    let mut rng = SplitMix64::new(71);
    for path in bundled() {
        let problem = load(&path);
        for (nlp, w) in points(&problem, &mut rng).into_iter().take(4) {
            let d = nlp.dims();
            let (lambda, mu) = random_multipliers(d, &mut rng);
            let (err, at) = check_hessian(nlp.as_ref(), &w, 0.8, &lambda, &mu, 1e-6).unwrap();
            assert!(
                err <= 1e-5,
                "{} ({}): error {err:.2e} at {at:?}",
                problem.name,
                nlp.kind().label()
            );
        }
    }
}

/// The element-wise convexified Hessian (`convex_hessian_values`, the SQP's
/// stand-in for an indefinite Hessian) is positive semidefinite and lies
/// above the exact one (`C − H = Σ E_kᵀ (|H_k| − H_k) E_k ⪰ 0`), in both
/// transcriptions; and the exact Hessians of these points are indefinite
/// often enough that the convexification is exercised.
#[test]
fn the_element_wise_convexified_hessian_is_positive_semidefinite_and_above_the_exact() {
    use nalgebra::{DMatrix, SymmetricEigen};
    let mut rng = SplitMix64::new(1983);
    let mut indefinite = 0;
    for path in bundled() {
        let problem = load(&path);
        for (nlp, w) in points(&problem, &mut rng).into_iter().take(4) {
            let d = nlp.dims();
            let (lambda, mu) = random_multipliers(d, &mut rng);
            let h = Nlp::hessian(nlp.as_ref()).unwrap();
            let pattern = h.hessian_structure();
            let dense = |values: &[f64]| {
                let mut m = DMatrix::zeros(d.n_vars, d.n_vars);
                for ((&r, &c), &v) in pattern.rows.iter().zip(&pattern.cols).zip(values) {
                    m[(r, c)] += v;
                    if r != c {
                        m[(c, r)] += v;
                    }
                }
                m
            };
            let mut exact = vec![0.0; pattern.nnz()];
            let mut convex = exact.clone();
            h.hessian_values(&w, 1.0, &lambda, &mu, &mut exact).unwrap();
            assert!(h
                .convex_hessian_values(&w, 1.0, &lambda, &mu, &mut convex)
                .unwrap());
            let (he, ce) = (dense(&exact), dense(&convex));
            let min_max = |m: DMatrix<f64>| {
                let e = SymmetricEigen::new(m).eigenvalues;
                (e.min(), e.amax())
            };
            let (h_min, _) = min_max(he.clone());
            let (c_min, c_max) = min_max(ce.clone());
            let (g_min, _) = min_max(ce - he);
            let what = format!("{} ({})", problem.name, nlp.kind().label());
            assert!(
                c_min >= -1e-9 * c_max,
                "{what}: C has eigenvalue {c_min:e} (max {c_max:e})"
            );
            assert!(
                g_min >= -1e-9 * c_max,
                "{what}: C − H has eigenvalue {g_min:e}"
            );
            indefinite += usize::from(h_min < -1e-6 * c_max);
        }
    }
    assert!(
        indefinite >= 10,
        "only {indefinite} indefinite exact Hessians"
    );
}

/// The equalities alone (`Nlp::equality_constraints`: in single shooting
/// the rollout without the efforts' inverse dynamics) are those of the
/// full evaluation, bit for bit, in both transcriptions, at the guess and
/// at random points: first with nothing cached, then with the point in
/// the cache.
#[test]
fn the_equalities_alone_are_those_of_the_full_evaluation_bit_for_bit() {
    let mut rng = SplitMix64::new(18);
    for path in bundled() {
        let problem = load(&path);
        for (nlp, w) in points(&problem, &mut rng) {
            let d = nlp.dims();
            let eval = |full: bool| {
                let (mut c, mut g) = (vec![f64::NAN; d.n_eq], vec![0.0; d.n_ineq]);
                if full {
                    nlp.constraints(&w, &mut c, &mut g).unwrap();
                } else {
                    nlp.equality_constraints(&w, &mut c, &mut g).unwrap();
                }
                c.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            };
            let alone = eval(false);
            let full = eval(true);
            let cached = eval(false);
            let label = nlp.kind().label();
            assert_eq!(alone, full, "{} ({label})", problem.name);
            assert_eq!(cached, full, "{} ({label})", problem.name);
        }
    }
}
