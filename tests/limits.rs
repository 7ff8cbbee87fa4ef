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
    // serial3r-via takes 0.35 s or more with every backend (the ALD, the
    // fastest, in the committed bench); serial3r-line's ALD solve came
    // within 0.2 s of the limit once the step derivatives were adjoint code.
    let p = common::bundled_problem("serial3r-via");
    let options = SolveOptions {
        tolerances: p.tolerances,
        max_time: Some(Duration::from_millis(200)),
    };
    let w0 = trajbench::transcription::transcribe(&p)
        .unwrap()
        .initial_point();
    let mut backends = vec![
        Backend::Ald(AldSettings::default()),
        Backend::Sqp(SqpSettings::default()),
        Backend::Penalty(PenaltySettings::default()),
    ];
    if common::have_ipopt() {
        backends.push(Backend::Ipopt(Default::default()));
    }
    for backend in backends {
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
        // The point it returns is one it reached, not the start, and the
        // history has its iterations.
        assert_ne!(r.w, w0, "{}", backend.name());
        assert!(!r.history.is_empty(), "{}", backend.name());
    }
}

#[test]
fn iteration_limits_stop_every_backend_with_max_iterations() {
    let p = common::bundled_problem("pkm-line");
    let options = common::options(&p);
    let mut backends = vec![
        (
            Backend::Ald(AldSettings {
                max_outer_iterations: 1,
                polish: false,
                ..Default::default()
            }),
            1,
        ),
        (
            Backend::Sqp(SqpSettings {
                max_iterations: 2,
                ..Default::default()
            }),
            2,
        ),
        (
            Backend::Penalty(PenaltySettings {
                max_outer_iterations: 2,
                ..Default::default()
            }),
            2,
        ),
    ];
    if common::have_ipopt() {
        let s = trajbench_solvers::ipopt::IpoptSettings {
            max_iter: Some(3),
            ..Default::default()
        };
        backends.push((Backend::Ipopt(s), 3));
    }
    for (backend, limit) in backends {
        let r = solve(&p, &backend, &options, &mut Silent).unwrap();
        assert_eq!(
            r.status,
            Status::MaxIterations,
            "{}: {}",
            backend.name(),
            r.message
        );
        // Exactly the limit's iterations ran.
        assert_eq!(r.iterations_outer, limit, "{}", backend.name());
    }
}

/// A wide arm in multiple shooting, whose one Hessian evaluation outlasts
/// the limit many times over: the ALD does not start it (it took 100 s
/// under a 1 s limit), and its Newton direction, whose Gram products would
/// not fit in memory, gives way to L-BFGS instead of aborting; the SQP
/// refuses the problem with the reason.
#[test]
fn a_two_hundred_link_arm_keeps_a_one_second_limit() {
    let case = trajbench::scaling::cases::arm_text(200, 30);
    let mut p = trajbench::problem::parse(&case.text, &case.name, &case.name).unwrap();
    p.grid.transcription = trajbench::ocp::TranscriptionKind::MultipleShooting;
    let options = SolveOptions {
        tolerances: p.tolerances,
        max_time: Some(Duration::from_secs(1)),
    };
    let t0 = Instant::now();
    let r = solve(
        &p,
        &Backend::Ald(AldSettings::default()),
        &options,
        &mut Silent,
    )
    .unwrap();
    let took = t0.elapsed();
    assert_eq!(r.status, Status::MaxTime, "{}", r.message);
    assert!(
        took < Duration::from_secs(10),
        "the 1 s limit took {took:?}"
    );
    let e = solve(
        &p,
        &Backend::Sqp(SqpSettings::default()),
        &options,
        &mut Silent,
    )
    .unwrap_err();
    assert!(e.to_string().contains("Gram products"), "{e}");
}
