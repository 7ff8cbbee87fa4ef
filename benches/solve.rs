//! Full solves per problem × backend on the four straight-line problems
//! (both robots, variable and uniform grids; not the SQP on serial3r-line),
//! plus the ALD's projected variant (ALDP) and the ALD and the SQP in
//! multiple shooting on the uniform grids. Ten samples each,
//! a short warm-up: about five minutes on this 2-core machine, so that the
//! whole `cargo bench` takes about eight (measured 9 min 50 s with the SQP
//! on serial3r-line). Every bundled problem × backend is timed by the
//! suite's own `trajbench bench problems/` (reports/seed).

use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use trajbench::ocp::TranscriptionKind;
use trajbench::solve::solve;
use trajbench::suite::SolverName;
use trajbench_solvers::ald::Variant;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{Backend, SolveOptions};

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
            g.bench_function(label.as_str(), |b| {
                b.iter(|| solve(&p, backend, &options, &mut Silent).unwrap())
            });
        }
        // Multiple shooting on the uniform grids, by the two backends that
        // converge there (`trajbench scale` times it as N grows).
        if name.ends_with("-uniform") {
            let mut ms = p.clone();
            ms.grid.transcription = TranscriptionKind::MultipleShooting;
            for s in [SolverName::Ald, SolverName::Sqp] {
                let backend = s.backend(&ms);
                g.bench_function(format!("{s}-multiple-shooting"), |b| {
                    b.iter(|| solve(&ms, &backend, &options, &mut Silent).unwrap())
                });
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
