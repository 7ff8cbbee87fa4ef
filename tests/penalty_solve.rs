//! The penalty baseline on a bundled problem: the model only ever sees
//! points inside the bounds (a plain bound penalty once ended at negative
//! step lengths, where the energy is unbounded below), so it stops feasible
//! and near the ALD's optimum, without converging in stationarity.

use trajbench::solve::solve;
use trajbench_solvers::ald::AldSettings;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::penalty::PenaltySettings;
use trajbench_solvers::Backend;

mod common;

#[test]
fn the_penalty_method_stays_in_the_bounds_and_ends_feasible_near_the_ald_optimum() {
    let p = common::bundled_problem("pkm-line");
    let options = common::options(&p);
    let r = solve(
        &p,
        &Backend::Penalty(PenaltySettings::default()),
        &options,
        &mut Silent,
    )
    .unwrap();
    let (h_min, h_max) = (p.limits.step.min, p.limits.step.max);
    assert!(
        r.trajectory.h.iter().all(|&h| (h_min..=h_max).contains(&h)),
        "{:?}",
        r.trajectory.h
    );
    assert!(r.kkt.primal_infeasibility <= 1e-6, "{}", r.message);
    let ald = solve(
        &p,
        &Backend::Ald(AldSettings::default()),
        &options,
        &mut Silent,
    )
    .unwrap();
    assert_eq!(ald.status, trajbench_solvers::Status::Converged);
    let gap = (r.objective - ald.objective) / ald.objective.abs();
    assert!(
        (0.0..1e-2).contains(&gap),
        "penalty {} vs ALD {}",
        r.objective,
        ald.objective
    );
    // Every penalty value is in the history with what its subproblem did.
    assert!(r.history.iter().all(|h| h.penalty.is_some()
        && h.note
            .as_deref()
            .is_some_and(|n| n.contains("argmin L-BFGS"))));
}
