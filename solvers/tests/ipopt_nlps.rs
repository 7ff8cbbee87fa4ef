//! IPOPT on the bank of reference NLPs. These tests need IPOPT's shared
//! library. Where it cannot be loaded they pass with a note on standard
//! error, so that the README's test command works on a machine without
//! it, unless `TRAJBENCH_REQUIRE_IPOPT=1` says that the library must be
//! there: CI installs it and sets that, so that they run on every
//! submission.

use trajbench_solvers::ipopt::{self, HessianApproximation, IpoptSettings};
use trajbench_solvers::testproblems::{all, Reference};
use trajbench_solvers::{kkt, Backend, History, Observer, SolveOptions, SolveResult, Status};

/// Whether IPOPT can run here; panics where it cannot and it is required.
fn have_ipopt() -> bool {
    match ipopt::available() {
        Ok(()) => true,
        Err(e) if std::env::var_os("TRAJBENCH_REQUIRE_IPOPT").is_some() => panic!("{e}"),
        Err(e) => {
            eprintln!("IPOPT test skipped: {e}");
            false
        }
    }
}

/// IPOPT with `settings` on the reference problem `p` from its start, with
/// the default options.
fn solve(p: &dyn Reference, settings: IpoptSettings) -> Result<SolveResult, String> {
    Backend::Ipopt(settings).solve(
        p.nlp(),
        &p.initial_point(),
        &SolveOptions::default(),
        &mut History::default(),
    )
}

#[test]
fn every_reference_problem_reaches_its_optimum() {
    if !have_ipopt() {
        return;
    }
    for hessian in [
        HessianApproximation::Exact,
        HessianApproximation::LimitedMemory,
    ] {
        for p in all() {
            let has_hessian = p.nlp().hessian().is_some();
            if hessian == HessianApproximation::Exact && !has_hessian {
                continue;
            }
            let backend = Backend::Ipopt(IpoptSettings {
                hessian_approximation: hessian,
                ..Default::default()
            });
            let mut h = History::default();
            let r = backend
                .solve(
                    p.nlp(),
                    &p.initial_point(),
                    &SolveOptions::default(),
                    &mut h,
                )
                .unwrap();
            let name = p.name();
            assert_eq!(
                r.status,
                Status::Converged,
                "{name} {hessian:?}: {}",
                r.message
            );
            let k = kkt::evaluate(p.nlp(), &r.w, &r.multipliers).unwrap();
            let tol = SolveOptions::default().tolerances;
            assert!(k.is_converged(&tol), "{name} {hessian:?}: {k:?}");
            let f = k.objective;
            let f_star = p.optimal_objective();
            assert!(
                (f - f_star).abs() <= 1e-6 * f_star.abs().max(1.0),
                "{name} {hessian:?}: f = {f}, f* = {f_star}"
            );
            for (j, (a, b)) in r.w.iter().zip(p.solution()).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                    "{name}: w[{j}] = {a}, w* = {b}"
                );
            }
            // The history has one record per iteration, iteration 0 first.
            assert_eq!(h.records.len(), r.iterations.outer + 1, "{name}");
            assert_eq!(h.records[0].outer, 0);
            assert!(h.records.iter().all(|rec| rec.barrier.is_some()), "{name}");
            // The counting wrapper saw IPOPT's evaluations.
            assert!(
                r.evaluations.objective > 0 && r.evaluations.gradient > 0,
                "{name}"
            );
        }
    }
}

#[test]
fn the_multipliers_are_the_reference_ones() {
    if !have_ipopt() {
        return;
    }
    for p in all() {
        let r = solve(p.as_ref(), IpoptSettings::default()).unwrap();
        let want = p.multipliers();
        let pairs = [
            ("λ", &r.multipliers.lambda, &want.lambda),
            ("μ", &r.multipliers.mu, &want.mu),
            ("z_lo", &r.multipliers.z_lo, &want.z_lo),
            ("z_hi", &r.multipliers.z_hi, &want.z_hi),
        ];
        for (what, got, want) in pairs {
            for (i, (a, b)) in got.iter().zip(want.iter()).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                    "{}: {what}[{i}] = {a}, reference {b}",
                    p.name()
                );
            }
        }
    }
}

#[test]
fn the_iteration_limit_is_honoured() {
    if !have_ipopt() {
        return;
    }
    let p = &all()[0];
    let settings = IpoptSettings {
        max_iter: Some(2),
        ..Default::default()
    };
    let r = solve(p.as_ref(), settings).unwrap();
    assert_eq!(r.status, Status::MaxIterations, "{}", r.message);
    assert_eq!(r.iterations.outer, 2);
}

/// Counts the records and stops nothing; the deadline alone ends the solve.
struct Count(usize);

impl Observer for Count {
    fn observe(&mut self, _record: &trajbench_solvers::IterationRecord) {
        self.0 += 1;
    }
}

#[test]
fn a_passed_deadline_stops_at_the_first_iteration() {
    if !have_ipopt() {
        return;
    }
    let p = &all()[0];
    let options = SolveOptions {
        max_time: Some(std::time::Duration::ZERO),
        ..Default::default()
    };
    let mut count = Count(0);
    let r = Backend::Ipopt(IpoptSettings::default())
        .solve(p.nlp(), &p.initial_point(), &options, &mut count)
        .unwrap();
    assert_eq!(r.status, Status::MaxTime, "{}", r.message);
    assert_eq!(count.0, 1);
}

#[test]
fn an_option_ipopt_lacks_is_an_error_that_names_it() {
    if !have_ipopt() {
        return;
    }
    let p = &all()[0];
    // Debian's and Ubuntu's IPOPT have no HSL solver.
    let settings = IpoptSettings {
        linear_solver: Some(ipopt::LinearSolver::Wsmp),
        ..Default::default()
    };
    let e = solve(p.as_ref(), settings).unwrap_err();
    assert!(e.contains("IPOPT"), "{e}");
}

#[test]
fn the_version_is_known() {
    if !have_ipopt() {
        return;
    }
    let v = ipopt::version().unwrap();
    assert!(v.starts_with('3'), "{v}");
}
