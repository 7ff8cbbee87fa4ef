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
        // the solve's 1e-6, so it may stop at max iterations short of that.
        let f = p.nlp().objective(&r.w).unwrap();
        assert!(
            (f - p.optimal_objective()).abs() <= 1e-4 * p.optimal_objective().abs().max(1.0),
            "{}: {} f = {f}",
            p.name(),
            r.message
        );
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
