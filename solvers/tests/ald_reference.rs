//! The ALD on the bank of reference NLPs: each reaches its known optimum.

use trajbench_solvers::ald::{AldSettings, InnerDirection, Preset, Variant};
use trajbench_solvers::testproblems::{all, Hs071, Reference};
use trajbench_solvers::{Backend, History, SolveOptions, Status};

fn run(p: &dyn Reference, settings: AldSettings) -> trajbench_solvers::SolveResult {
    let mut h = History::default();
    Backend::Ald(settings)
        .solve(
            p.nlp(),
            &p.initial_point(),
            &SolveOptions::default(),
            &mut h,
        )
        .unwrap()
}

#[test]
fn every_reference_problem_reaches_its_optimum_with_both_variants_and_both_inner_directions() {
    for (variant, inner) in [
        (Variant::Plain, InnerDirection::Lbfgs),
        (Variant::Projected, InnerDirection::Lbfgs),
        (Variant::Plain, InnerDirection::Newton),
    ] {
        for p in all() {
            let r = run(
                p.as_ref(),
                AldSettings {
                    variant,
                    inner,
                    ..Default::default()
                },
            );
            assert_eq!(
                r.status,
                Status::Converged,
                "{} {variant:?} {inner:?}: {}",
                p.name(),
                r.message
            );
            let f = p.nlp().objective(&r.w).unwrap();
            assert!(
                (f - p.optimal_objective()).abs() <= 1e-6 * p.optimal_objective().abs().max(1.0),
                "{} {variant:?}: f = {f}",
                p.name()
            );
            for (a, b) in r.w.iter().zip(p.solution()) {
                assert!((a - b).abs() < 1e-4, "{} {variant:?}: {:?}", p.name(), r.w);
            }
            assert!(r.evaluations.objective > 0 && !r.history.is_empty());
        }
    }
}

#[test]
fn the_thesis_preset_also_solves_the_reference_problems() {
    for p in all() {
        let r = run(
            p.as_ref(),
            AldSettings {
                preset: Preset::Thesis,
                ..Default::default()
            },
        );
        // The thesis's final tolerances are 1e-5: its KKT point is judged by
        // the solve's 1e-6, so it may stop at max iterations short of that;
        // wherever it stops, it is at the optimum: objective, point and
        // multipliers.
        let f = p.nlp().objective(&r.w).unwrap();
        assert!(
            (f - p.optimal_objective()).abs() <= 1e-6 * p.optimal_objective().abs().max(1.0),
            "{}: {} f = {f}",
            p.name(),
            r.message
        );
        assert!(
            matches!(r.status, Status::Converged | Status::MaxIterations),
            "{}: {}",
            p.name(),
            r.message
        );
        for (j, (a, b)) in r.w.iter().zip(p.solution()).enumerate() {
            assert!(
                (a - b).abs() <= 1e-4 * b.abs().max(1.0),
                "{}: w[{j}] = {a}, w* = {b}",
                p.name()
            );
        }
        let want = p.multipliers();
        for (a, b) in r
            .multipliers
            .lambda
            .iter()
            .zip(&want.lambda)
            .chain(r.multipliers.mu.iter().zip(&want.mu))
        {
            assert!(
                (a - b).abs() <= 1e-3 * b.abs().max(1.0),
                "{}: {a} against {b}",
                p.name()
            );
        }
    }
}

#[test]
fn invalid_settings_are_an_error_not_a_panic() {
    let p = &all()[0];
    let s = AldSettings {
        lbfgs_memory: 0,
        ..Default::default()
    };
    let e = Backend::Ald(s).solve(
        p.nlp(),
        &p.initial_point(),
        &SolveOptions::default(),
        &mut History::default(),
    );
    assert!(e.unwrap_err().contains("lbfgs_memory"));
}

/// The projected variant needs a start on the equalities. Where its
/// restoration cannot reach them within the bounds it stops at once with
/// a status that is neither `converged` nor a claim of infeasibility, and
/// says why; the plain variant runs and finds the problem infeasible.
#[test]
fn a_start_the_projected_variant_cannot_restore_is_reported_not_iterated_on() {
    let nlp = Hs071::with_box([1.0; 4], [2.0; 4]);
    let solve = |variant| {
        let mut h = History::default();
        Backend::Ald(AldSettings {
            variant,
            ..Default::default()
        })
        .solve(&nlp, &[1.5; 4], &SolveOptions::default(), &mut h)
        .unwrap()
    };
    let r = solve(Variant::Projected);
    assert_eq!(r.status, Status::InsufficientProgress, "{}", r.message);
    assert!(
        r.message.contains("could not restore the start"),
        "{}",
        r.message
    );
    assert_eq!(r.iterations.inner, 0);
    assert!(r.w.iter().all(|x| (1.0..=2.0).contains(x)), "{:?}", r.w);
    let plain = solve(Variant::Plain);
    assert_eq!(plain.status, Status::Infeasible, "{}", plain.message);
}

/// Keeps every outer and inner record.
#[derive(Default)]
struct Recorder {
    outer: Vec<trajbench_solvers::IterationRecord>,
    inner: Vec<trajbench_solvers::InnerRecord>,
}

impl trajbench_solvers::Observer for Recorder {
    fn observe(&mut self, record: &trajbench_solvers::IterationRecord) {
        self.outer.push(record.clone());
    }
    fn observe_inner(&mut self, record: &trajbench_solvers::InnerRecord) {
        self.inner.push(*record);
    }
}

/// The inner records tell each subproblem's steps in order, as many as its
/// outer record counts: each starts from a point whose measure is above
/// the tolerance (else the subproblem would have stopped), with a positive
/// step, at least one trial point and no more free variables than there
/// are; in the plain variant `Φ` does not rise within a subproblem beyond
/// Armijo's rounding allowance (the projected one moves its multipliers,
/// and so `Φ`, between steps).
#[test]
fn the_inner_records_tell_every_accepted_step_of_each_subproblem() {
    for (variant, inner) in [
        (Variant::Plain, InnerDirection::Lbfgs),
        (Variant::Plain, InnerDirection::Preconditioned),
        (Variant::Plain, InnerDirection::Newton),
        (Variant::Projected, InnerDirection::Lbfgs),
    ] {
        for p in all() {
            let mut rec = Recorder::default();
            let settings = AldSettings {
                variant,
                inner,
                ..Default::default()
            };
            let r = Backend::Ald(settings)
                .solve(
                    p.nlp(),
                    &p.initial_point(),
                    &SolveOptions::default(),
                    &mut rec,
                )
                .unwrap();
            let label = format!("{} {variant:?} {inner:?}", p.name());
            assert_eq!(r.status, Status::Converged, "{label}: {}", r.message);
            assert_eq!(rec.inner.len(), r.iterations.inner, "{label}");
            assert!(!rec.inner.is_empty(), "{label}");
            let n = p.initial_point().len();
            for o in &rec.outer {
                let steps: Vec<_> = rec.inner.iter().filter(|i| i.outer == o.outer).collect();
                assert_eq!(steps.len(), o.inner, "{label}, outer {}", o.outer);
                for (k, s) in steps.iter().enumerate() {
                    assert_eq!(s.iteration, k, "{label}: {s:?}");
                    assert!(
                        s.measure > s.tolerance && s.tolerance > 0.0,
                        "{label}: {s:?}"
                    );
                    assert!(
                        s.step > 0.0 && s.trials >= 1 && s.free <= n,
                        "{label}: {s:?}"
                    );
                }
                if variant == Variant::Plain {
                    for w in steps.windows(2) {
                        let slack = 10.0 * f64::EPSILON * w[0].merit.abs();
                        assert!(w[1].merit <= w[0].merit + slack, "{label}: {w:?}");
                    }
                }
            }
        }
    }
}
