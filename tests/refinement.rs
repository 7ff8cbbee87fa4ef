//! Mesh refinement (`solve --refine-from`): a coarse grid's solution
//! carried to a finer grid of the same problem (src/transcription/refine.rs).

mod common;

use trajbench::ocp::{Problem, TimeGrid, TranscriptionKind};
use trajbench::solve::{solve_by_refinement, SolveReport};
use trajbench::suite::SolverName;
use trajbench::transcription::{refine, transcribe, Transcription};
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{Multipliers, Status};

/// `name` in `transcription` on `steps` steps, its step bounds scaled as a
/// refinement scales them.
fn at(name: &str, transcription: TranscriptionKind, steps: usize) -> Problem {
    let mut p = common::bundled_problem(name);
    p.grid.transcription = transcription;
    refine::on_steps(&p, steps)
}

/// The coarse solve of `fine` on `coarse` steps, converged.
fn coarse_solution(fine: &Problem, coarse: usize) -> (Problem, SolveReport) {
    let p = refine::coarse_problem(fine, coarse).unwrap();
    let r = common::solve_with(&p, SolverName::Ald);
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    (p, r)
}

/// The refined start of `fine` from its coarse solution: point and
/// multipliers.
fn refined(fine: &Problem, coarse: usize) -> (Box<dyn Transcription>, Vec<f64>, Multipliers) {
    let (p, r) = coarse_solution(fine, coarse);
    let (from, to) = (transcribe(&p).unwrap(), transcribe(fine).unwrap());
    let (w, m) = refine::refined_start(
        from.as_ref(),
        &r.w,
        &r.multipliers,
        &r.trajectory,
        to.as_ref(),
    )
    .unwrap();
    (to, w, m)
}

/// The largest equality violation of `nlp` at `w`.
fn worst_equality(nlp: &dyn Transcription, w: &[f64]) -> f64 {
    let d = nlp.dims();
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g).unwrap();
    c.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Split into whole sub-steps, a coarse motion is flown exactly: the finer
/// grid's defects and terminal rows are the coarse solution's own (to
/// rounding), on either grid and in either transcription, and the total
/// time is the coarse one's. Split
/// into fractions of steps, the defects stay at the size of the motion's
/// change of acceleration inside a fine step.
#[test]
fn a_refined_point_flies_the_coarse_motion() {
    for (name, grid) in [
        ("pkm-line-uniform", TimeGrid::Uniform),
        ("serial3r-line", TimeGrid::Variable),
    ] {
        for transcription in [
            TranscriptionKind::MultipleShooting,
            TranscriptionKind::SingleShooting,
        ] {
            let fine = at(name, transcription, 60);
            assert_eq!(fine.grid.time_grid, grid);
            let (p, r) = coarse_solution(&fine, 20);
            let to = transcribe(&fine).unwrap();
            let times = refine::node_times(&r.trajectory, 60, grid);
            // Every third fine node is a coarse one.
            for k in 0..=20 {
                assert!((times[3 * k] - r.trajectory.t[k]).abs() <= 1e-12 * r.total_time);
            }
            let w = refine::refined_point(&r.trajectory, &times, to.as_ref());
            let worst = worst_equality(to.as_ref(), &w);
            let own = worst_equality(transcribe(&p).unwrap().as_ref(), &r.w);
            assert!(
                worst <= own + 1e-11,
                "{name} {transcription:?}: {worst:e} against the coarse {own:e}"
            );
            let h = to.controls(&w).h;
            let total: f64 = if h.len() == 1 {
                60.0 * h[0]
            } else {
                h.iter().sum()
            };
            assert!(
                common::rel(total, r.total_time) < 1e-12,
                "{name}: {total} against {}",
                r.total_time
            );
        }
    }
    // 20 → 50: fine steps straddle coarse ones.
    let fine = at("pkm-line-uniform", TranscriptionKind::MultipleShooting, 50);
    let (to, w, _) = refined(&fine, 20);
    let worst = worst_equality(to.as_ref(), &w);
    assert!(worst > 1e-12 && worst < 1e-3, "{worst:e}");
}

/// The carried multipliers leave the refined point far nearer
/// stationarity than none do; and a pointwise row's multiplier, the
/// integral of a density over a step, is scaled to the finer steps: over
/// each constraint family, the fine multipliers sum to what the coarse ones
/// do (a third of each, three times as many), where unscaled they would
/// sum to three times as much.
#[test]
fn refined_multipliers_bring_the_finer_grid_near_stationarity() {
    for name in ["pkm-line-uniform", "serial3r-line-uniform"] {
        let fine = at(name, TranscriptionKind::MultipleShooting, 90);
        let (to, w, m) = refined(&fine, 30);
        let d = to.dims();
        let zero = Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq);
        let with = trajbench_solvers::kkt::evaluate(to.as_ref(), &w, &m).unwrap();
        let without = trajbench_solvers::kkt::evaluate(to.as_ref(), &w, &zero).unwrap();
        assert!(
            with.stationarity < 0.05 * without.stationarity,
            "{name}: {:e} against {:e} without multipliers",
            with.stationarity,
            without.stationarity
        );
        let (coarse, r) = coarse_solution(&fine, 30);
        let from = transcribe(&coarse).unwrap();
        let sums = |t: &dyn Transcription, mu: &[f64]| {
            let mut by: std::collections::BTreeMap<_, f64> = Default::default();
            for (row, &v) in t.rows().ineq.iter().zip(mu) {
                *by.entry(row.family).or_default() += v;
            }
            by
        };
        let (fine_sums, coarse_sums) = (
            sums(to.as_ref(), &m.mu),
            sums(from.as_ref(), &r.multipliers.mu),
        );
        let mut checked = 0;
        for (family, c) in coarse_sums {
            let f = fine_sums[&family];
            if c > 1e-3 {
                assert!(
                    (f - c).abs() <= 0.25 * c,
                    "{name} {family:?}: the fine multipliers sum to {f:e}, the coarse to {c:e}"
                );
                checked += 1;
            }
        }
        assert!(checked > 0, "{name}: no active inequality family");
    }
}

/// A refinement ladder solves the finer grid to the cold solve's optimum,
/// says what each grid took, and continues at the coarser solve's penalty
/// times the ratio of the step counts.
#[test]
fn a_refinement_ladder_solves_the_finer_grid() {
    let fine = at("pkm-line-uniform", TranscriptionKind::MultipleShooting, 90);
    let backend = SolverName::Ald.backend(&fine);
    let r = solve_by_refinement(
        &fine,
        &[10, 30],
        &backend,
        &common::options(&fine),
        &mut Silent,
    )
    .unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(
        r.message.contains("mesh refinement: 10 steps (converged, ")
            && r.message.contains(", then 30 steps (converged, "),
        "{}",
        r.message
    );
    // The counts are every grid's: more than the last solve's own history.
    assert!(
        r.iterations_outer > r.history.len(),
        "{}",
        r.iterations_outer
    );
    let cold = common::solve_with(&fine, SolverName::Ald);
    assert!(
        common::rel(r.objective, cold.objective) < 1e-4,
        "{} against {}",
        r.objective,
        cold.objective
    );
    // The last solve started at the 30-step solve's final penalty × 3.
    let thirty = solve_by_refinement(
        &refine::coarse_problem(&fine, 30).unwrap(),
        &[10],
        &backend,
        &common::options(&fine),
        &mut Silent,
    )
    .unwrap();
    let ended = thirty.history.last().and_then(|h| h.penalty).unwrap();
    let trajbench_solvers::Backend::Ald(ran) = &r.settings else {
        panic!("{:?}", r.settings)
    };
    let started = ran
        .schedule
        .as_ref()
        .and_then(|s| s.initial_penalty)
        .unwrap();
    assert!(
        common::rel(started, 3.0 * ended) < 1e-12,
        "{started} against {ended}"
    );
}

/// Ladders that are not increasing step counts below the problem's, and
/// problems with via points, are refused with the reason, by the library
/// and on the command line.
#[test]
fn a_refinement_that_cannot_be_made_is_refused_with_the_reason() {
    let p = common::bundled_problem("pkm-line-uniform");
    let backend = SolverName::Ald.backend(&p);
    let refuse = |p: &Problem, ladder: &[usize]| {
        solve_by_refinement(p, ladder, &backend, &common::options(p), &mut Silent)
            .unwrap_err()
            .to_string()
    };
    assert!(refuse(&p, &[30]).starts_with("cannot refine: --refine-from 30:"));
    assert!(refuse(&p, &[30]).contains("fewer than the problem's 30"));
    assert!(refuse(&p, &[1]).contains("at least 2 steps"));
    assert!(refuse(&p, &[20, 10]).contains("--refine-from 20,10: give one or more"));
    assert!(refuse(&p, &[]).contains("increasing order"));
    let via = common::bundled_problem("serial3r-via");
    assert!(refuse(&via, &[10]).contains("via points"));

    let file = common::bundled_path("pkm-line-uniform");
    let out = common::trajbench(&[
        "solve".as_ref(),
        file.as_os_str(),
        "--refine-from".as_ref(),
        "40".as_ref(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--refine-from 40") && err.contains("pkm-line-uniform"),
        "{err}"
    );
    let out = common::trajbench_ok(&[
        "solve".as_ref(),
        file.as_os_str(),
        "--refine-from".as_ref(),
        "10".as_ref(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("mesh refinement: 10 steps (converged"),
        "{text}"
    );
}
