//! The SQP's convexification of an indefinite exact Hessian is selectable:
//! the element-wise one (the default) and the shift both reach the
//! uniform-grid manipulator's optimum, and the history says which was used.

mod common;

use common::bundled_problem;
use trajbench::ocp::{Problem, TranscriptionKind};
use trajbench::solve::solve;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::sqp::Convexification;
use trajbench_solvers::{Backend, Status};

#[test]
fn both_convexifications_reach_the_uniform_grid_optimum() {
    let problem = bundled_problem("pkm-line-uniform");
    let options = common::options(&problem);
    let run = |convexification| {
        let mut settings = problem.solver.sqp.clone();
        settings.convexification = convexification;
        let r = solve(&problem, &Backend::Sqp(settings), &options, &mut Silent).unwrap();
        assert_eq!(
            r.status,
            Status::Converged,
            "{convexification:?}: {}",
            r.message
        );
        let notes = |what: &str| {
            r.history
                .iter()
                .filter(|h| h.note.as_deref().is_some_and(|n| n.contains(what)))
                .count()
        };
        (r.objective, notes("element-wise"), notes("·I"))
    };
    let (f_element, element_notes, _) = run(Convexification::ElementWise);
    let (f_shift, shift_element_notes, shift_notes) = run(Convexification::Shift);
    assert!(
        element_notes > 0,
        "the element-wise convexification was never used"
    );
    assert_eq!(shift_element_notes, 0);
    assert!(shift_notes > 0, "the shift was never used");
    let rel = (f_element - f_shift).abs() / f_shift.abs();
    assert!(rel <= 1e-8, "{f_element} vs {f_shift}");
}

/// With the filter (the default), the multiple-shooting SQP reaches a KKT
/// point of the via-point manipulator in under 200 iterations, which the
/// ℓ1 merit alone does not.
#[test]
fn the_filter_sqp_converges_on_the_via_point_manipulator_in_multiple_shooting() {
    let mut problem = bundled_problem("pkm-via");
    problem.grid.transcription = TranscriptionKind::MultipleShooting;
    let options = common::options(&problem);
    let backend = Backend::Sqp(problem.solver.sqp.clone());
    let r = solve(&problem, &backend, &options, &mut Silent).unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(
        r.iterations_outer < 200,
        "{} iterations",
        r.iterations_outer
    );
}

/// The scaling study's serial3r-line-uniform at N = 100 (step bounds
/// scaled by 30/N), in multiple shooting. The SQP counted every variable
/// a QP had placed on its bound as held in `H + ρAᵀA`, even one that the
/// Lagrangian's gradient pulled off it: it reached the optimum in 16
/// iterations and then sat there, an acceleration on its bound with a pull
/// of 3.5e-6 and stationarity 3.5e-6, until its 1 000 iterations (60 s).
#[test]
fn the_sqp_releases_a_placed_bound_that_the_gradient_pulls_off() {
    let path = common::bundled_path("serial3r-line-uniform");
    let text = std::fs::read_to_string(&path).unwrap();
    let case = trajbench::scaling::cases::with_steps(&text, "serial3r-line-uniform", 100).unwrap();
    let mut problem = trajbench::problem::parse(&case.text, "n100.toml", "n100").unwrap();
    problem.grid.transcription = TranscriptionKind::MultipleShooting;
    let options = common::options(&problem);
    let backend = Backend::Sqp(problem.solver.sqp.clone());
    let r = solve(&problem, &backend, &options, &mut Silent).unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(r.iterations_outer < 50, "{} iterations", r.iterations_outer);
}

/// The notes of the history of the SQP with the problem's settings, which
/// must converge.
fn converged_sqp_notes(problem: &Problem) -> Vec<String> {
    let options = common::options(problem);
    let r = solve(
        problem,
        &Backend::Sqp(problem.solver.sqp.clone()),
        &options,
        &mut Silent,
    )
    .unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    r.history.into_iter().filter_map(|h| h.note).collect()
}

/// Near a solution the SQP blends the exact Hessian with its element-wise
/// convexification no more than needed (`B = H + t(C − H)`, the least `t`
/// of a sequence): on the uniform-grid arm blends below the mirror (t < 1)
/// are used and the SQP converges.
#[test]
fn near_a_solution_the_sqp_uses_blends_short_of_the_mirror_and_converges() {
    let notes = converged_sqp_notes(&bundled_problem("serial3r-line-uniform"));
    let partial = notes
        .iter()
        .filter(|n| {
            [
                "B = H + 0.1·",
                "B = H + 0.25·",
                "B = H + 0.5·",
                "B = H + 0.75·",
            ]
            .iter()
            .any(|b| n.starts_with(b))
        })
        .count();
    assert!(partial > 0, "no blend below 1 was used");
}

/// Where even the mirror `C` needs a shift, `B` is `C + δI`, and the
/// history says so rather than `H + δI`: on the uniform-grid arm in
/// multiple shooting, far from the solution, every blend needs the
/// smallest shift (the mirror is only semidefinite there). The SQP
/// converges.
#[test]
fn a_shifted_mirror_is_reported_as_such() {
    let mut problem = bundled_problem("serial3r-line-uniform");
    problem.grid.transcription = TranscriptionKind::MultipleShooting;
    let notes = converged_sqp_notes(&problem);
    assert!(
        notes
            .iter()
            .any(|n| n.starts_with("B = H + 1·(C − H) + ") && n.contains("·I (relative)")),
        "{notes:?}"
    );
}

/// Clarabel's interior-point step stops short of a bound by its tolerance
/// over the bound's dual: on the scaling study's arm at N = 10 in multiple
/// shooting one acceleration once sat 3.5e-7 inside its bound, outside the
/// landing band, for 1000 iterations (stationarity 1.9e-3, no bound
/// multiplier). Placed on the bound the point is a KKT point, and the SQP
/// converged in 15 iterations, the last by that placement; with the
/// variables its steps place on bounds held in `AᵀA` it converges in 14
/// without it. Either way it converges in tens of iterations, not 1000
/// (the unit tests of `snap_onto_bounds` and the classic set's HS032 keep
/// the placement itself).
#[test]
fn a_feasible_point_just_inside_a_bound_is_placed_on_it() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/regressions/arm-n10-stops-inside-bound.toml");
    let problem = common::load(&path);
    let options = common::options(&problem);
    let backend = Backend::Sqp(problem.solver.sqp.clone());
    let r = solve(&problem, &backend, &options, &mut Silent).unwrap();
    assert_eq!(r.status, Status::Converged, "{}", r.message);
    assert!(
        r.iterations_outer < 100,
        "{} iterations",
        r.iterations_outer
    );
}
