//! Full solves per problem × backend. The ALD's target (issue 3) is well
//! under 50 ms on pkm-line and serial3r-line; sample sizes are kept small
//! so that `cargo bench` stays within minutes.

use criterion::{criterion_group, criterion_main, Criterion};
use trajbench::solve::solve;
use trajbench_solvers::ald::{AldSettings, Variant};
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
        g.sample_size(10);
        // The projected variant takes over a minute on the arm and does not
        // converge on pkm-line; it is timed on pkm-line-uniform only.
        let variants: &[Variant] = if name == "pkm-line-uniform" {
            &[Variant::Plain, Variant::Projected]
        } else {
            &[Variant::Plain]
        };
        for &variant in variants {
            let backend = Backend::Ald(AldSettings {
                variant,
                ..Default::default()
            });
            g.bench_function(format!("ald-{variant:?}").to_lowercase(), |b| {
                b.iter(|| solve(&p, &backend, &options, &mut Silent).unwrap())
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
