//! The same problem and settings give bit-identical results (timings
//! aside), for every backend. A solve runs on one thread; `dataset` solves
//! tasks in parallel, one per thread, and gives the same data on any
//! number of threads (checked here, and for IPOPT, whose solves a lock
//! serializes, in tests/ipopt_backend.rs).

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

/// `dataset` solves its tasks in parallel, one per thread: the data do not
/// depend on the number of threads.
#[test]
fn a_dataset_is_the_same_on_one_thread_and_on_two() {
    let dir = tempfile::tempdir().unwrap();
    let problem = common::bundled_path("pkm-line-n10");
    let mut csv = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("data-{threads}.csv"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_trajbench"))
            .args(["dataset", problem.to_str().unwrap(), "--tasks", "6", "--seed", "2"])
            .args(["--out", out.to_str().unwrap()])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("on {threads} threads")), "{err}");
        csv.push(std::fs::read_to_string(&out).unwrap());
    }
    assert_eq!(csv[0], csv[1]);
    assert!(csv[0].lines().count() > 6);
}
