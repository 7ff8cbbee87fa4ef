//! Every backend honours its wall-time and iteration limits and returns
//! the best point it has, with the status that says why it stopped.

use std::time::{Duration, Instant};

use trajbench::solve::solve;
use trajbench_solvers::ald::AldSettings;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::penalty::PenaltySettings;
use trajbench_solvers::sqp::SqpSettings;
use trajbench_solvers::{Backend, SolveOptions, Status};

mod common;

#[test]
fn wall_time_limits_stop_every_backend_with_max_time() {
    // serial3r-line takes several seconds with either backend.
    let p = common::bundled_problem("serial3r-line");
    let options = SolveOptions {
        tolerances: p.tolerances,
        max_time: Some(Duration::from_millis(200)),
    };
    for backend in [
        Backend::Ald(AldSettings::default()),
        Backend::Sqp(SqpSettings::default()),
        Backend::Penalty(PenaltySettings::default()),
    ] {
        let t0 = Instant::now();
        let r = solve(&p, &backend, &options, &mut Silent).unwrap();
        let took = t0.elapsed();
        assert_eq!(
            r.status,
            Status::MaxTime,
            "{}: {}",
            backend.name(),
            r.message
        );
        assert!(
            took < Duration::from_secs(2),
            "{}: {took:?}",
            backend.name()
        );
        assert!(r.objective.is_finite() && r.trajectory.h.len() == p.grid.steps);
    }
}

#[test]
fn iteration_limits_stop_every_backend_with_max_iterations() {
    let p = common::bundled_problem("pkm-line");
    let options = common::options(&p);
    for backend in [
        Backend::Ald(AldSettings {
            max_outer_iterations: 1,
            polish: false,
            ..Default::default()
        }),
        Backend::Sqp(SqpSettings {
            max_iterations: 2,
            ..Default::default()
        }),
        Backend::Penalty(PenaltySettings {
            max_outer_iterations: 2,
            ..Default::default()
        }),
    ] {
        let r = solve(&p, &backend, &options, &mut Silent).unwrap();
        assert_eq!(
            r.status,
            Status::MaxIterations,
            "{}: {}",
            backend.name(),
            r.message
        );
        assert!(r.objective.is_finite());
    }
}
