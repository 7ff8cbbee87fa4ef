//! Full solves per problem × backend on the four straight-line problems
//! (both robots, variable and uniform grids; not the SQP on serial3r-line),
//! plus the ALD's projected variant (ALDP) and the ALD and the SQP in
//! multiple shooting on the uniform grids. Ten samples each,
//! a short warm-up: about five minutes on this 2-core machine, so that the
//! whole `cargo bench` takes about eight (measured 9 min 50 s with the SQP
//! on serial3r-line). IPOPT, where its library is installed, on pkm-line
//! and serial3r-line in both transcriptions (its multiple shooting is the
//! faster), the reference the others' times are read against. Every
//! bundled problem × backend is timed by the suite's own
//! `trajbench bench problems/` (reports/seed).
//!
//! Each timed solve must end as its first solve did, and every backend but
//! the penalty method must converge: a regression that made a backend stop
//! early would otherwise look like a speed-up. The penalty method is timed
//! to its own end, the largest penalty (`insufficient_progress` on these
//! problems: feasible, not stationary).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use trajbench::ocp::TranscriptionKind;
use trajbench::solve::solve;
use trajbench::suite::SolverName;
use trajbench_solvers::ald::Variant;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{Backend, SolveOptions, Status};

/// `backend` on `p`: its first solve's status, checked (see the module
/// doc), then the timed solves, each checked to end the same way.
fn time_solve(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    label: &str,
    p: &trajbench::ocp::Problem,
    backend: &Backend,
    options: &SolveOptions,
) {
    let first = solve(p, backend, options, &mut Silent).unwrap();
    let expected = match backend {
        Backend::Penalty(_) => first.status,
        _ => Status::Converged,
    };
    assert_eq!(
        first.status, expected,
        "{} {label}: {}",
        p.name, first.message
    );
    g.bench_function(label, |b| {
        b.iter(|| {
            let r = solve(p, backend, options, &mut Silent).unwrap();
            assert_eq!(r.status, expected, "{} {label}: {}", p.name, r.message);
            r
        })
    });
}

fn bench(c: &mut Criterion) {
    for name in [
        "pkm-line",
        "pkm-line-uniform",
        "serial3r-line",
        "serial3r-line-uniform",
    ] {
        let path = format!("{}/problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let p = trajbench::problem::load(std::path::Path::new(&path)).unwrap();
        let options = SolveOptions {
            tolerances: p.tolerances,
            max_time: None,
        };
        let mut g = c.benchmark_group(format!("solve/{name}"));
        g.sample_size(10).warm_up_time(Duration::from_millis(100));
        // The SQP on serial3r-line (200 iterations, 10 s a solve) alone
        // would take two minutes of the ten; reports/seed times it.
        let mut backends: Vec<(String, Backend)> = SolverName::ALL
            .iter()
            .filter(|&&s| !(name == "serial3r-line" && s == SolverName::Sqp))
            .map(|s| (s.to_string(), s.backend(&p)))
            .collect();
        // The projected variant, in single shooting (like every backend
        // above; multiple shooting follows for two of them).
        let mut s = p.solver.ald.clone();
        s.variant = Variant::Projected;
        backends.push(("ald-projected".into(), Backend::Ald(s)));
        for (label, backend) in &backends {
            time_solve(&mut g, label, &p, backend, &options);
        }
        if !name.ends_with("-uniform") {
            match trajbench_solvers::ipopt::available() {
                Ok(()) => {
                    let backend = SolverName::Ipopt.backend(&p);
                    time_solve(&mut g, "ipopt", &p, &backend, &options);
                    let mut ms = p.clone();
                    ms.grid.transcription = TranscriptionKind::MultipleShooting;
                    time_solve(&mut g, "ipopt-multiple-shooting", &ms, &backend, &options);
                }
                Err(e) => eprintln!("IPOPT not timed: {e}"),
            }
        }
        // Multiple shooting on the uniform grids, by the two backends that
        // converge there (`trajbench scale` times it as N grows).
        if name.ends_with("-uniform") {
            let mut ms = p.clone();
            ms.grid.transcription = TranscriptionKind::MultipleShooting;
            for s in [SolverName::Ald, SolverName::Sqp] {
                let backend = s.backend(&ms);
                time_solve(
                    &mut g,
                    &format!("{s}-multiple-shooting"),
                    &ms,
                    &backend,
                    &options,
                );
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
