//! The same problem and settings give bit-identical results (timings
//! aside), for every backend. A solve runs on one thread; `dataset` solves
//! tasks in parallel, one per thread, and gives the same data on any
//! number of threads (tests/dataset.rs, and for IPOPT, whose solves a lock
//! serializes, tests/ipopt_backend.rs).

use trajbench::solve::solve;
use trajbench_solvers::ald::AldSettings;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::penalty::PenaltySettings;
use trajbench_solvers::sqp::SqpSettings;
use trajbench_solvers::Backend;

mod common;

#[test]
fn repeated_solves_are_bit_identical() {
    let p = common::bundled_problem("pkm-line-n10");
    let options = common::options(&p);
    let mut backends = vec![
        Backend::Ald(AldSettings::default()),
        Backend::Sqp(SqpSettings {
            max_iterations: 30,
            ..Default::default()
        }),
        Backend::Penalty(PenaltySettings::default()),
    ];
    if common::have_ipopt() {
        backends.push(Backend::Ipopt(Default::default()));
    }
    for backend in backends {
        let a = solve(&p, &backend, &options, &mut Silent).unwrap();
        let b = solve(&p, &backend, &options, &mut Silent).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.w), bits(&b.w), "{}", backend.name());
        assert_eq!(a.objective.to_bits(), b.objective.to_bits());
        assert_eq!(bits(&a.multipliers.lambda), bits(&b.multipliers.lambda));
        assert_eq!(bits(&a.multipliers.mu), bits(&b.multipliers.mu));
        assert_eq!(
            (a.iterations_outer, a.iterations_inner),
            (b.iterations_outer, b.iterations_inner)
        );
        assert_eq!(a.status, b.status);
    }
}
