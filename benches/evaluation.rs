//! One evaluation of f, ∇f, the constraints, the Jacobians and the
//! Lagrangian Hessian per bundled problem, at its initial guess. The
//! transcription caches the rollout of the last point, so each iteration
//! alternates between two points to measure a fresh evaluation.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use trajbench::transcription::SingleShooting;
use trajbench_solvers::{LagrangianHessian, Nlp};

fn problems() -> Vec<(String, SingleShooting)> {
    let mut files: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/problems"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .iter()
        .map(|f| {
            let p = trajbench::problem::load(f).unwrap();
            (p.name.clone(), SingleShooting::new(&p).unwrap())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for (name, nlp) in problems() {
        let d = nlp.dims();
        let w0 = nlp.initial_point();
        let mut w1 = w0.clone();
        w1[0] += 1e-9;
        let pts = [w0, w1];
        let mut g = c.benchmark_group(name);
        // 12 problems × 5 evaluations: short windows keep `cargo bench`
        // (with the solve benches) under 10 minutes.
        g.sample_size(30)
            .warm_up_time(std::time::Duration::from_millis(500))
            .measurement_time(std::time::Duration::from_secs(2));
        let mut i = 0;
        g.bench_function("objective", |b| {
            b.iter(|| {
                i ^= 1;
                black_box(nlp.objective(&pts[i]).unwrap())
            })
        });
        let mut grad = vec![0.0; d.n_vars];
        g.bench_function("gradient", |b| {
            b.iter(|| {
                i ^= 1;
                nlp.gradient(&pts[i], &mut grad).unwrap()
            })
        });
        let (mut cv, mut gv) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
        g.bench_function("constraints", |b| {
            b.iter(|| {
                i ^= 1;
                nlp.constraints(&pts[i], &mut cv, &mut gv).unwrap()
            })
        });
        let s = nlp.jacobian_structure();
        let (mut jc, mut jg) = (vec![0.0; s.eq.nnz()], vec![0.0; s.ineq.nnz()]);
        g.bench_function("jacobians", |b| {
            b.iter(|| {
                i ^= 1;
                nlp.jacobian_values(&pts[i], &mut jc, &mut jg).unwrap()
            })
        });
        let hs = nlp.hessian_structure();
        let mut hv = vec![0.0; hs.nnz()];
        let (lam, mu) = (vec![0.5; d.n_eq], vec![0.5; d.n_ineq]);
        g.bench_function("hessian", |b| {
            b.iter(|| {
                i ^= 1;
                nlp.hessian_values(&pts[i], 1.0, &lam, &mu, &mut hv)
                    .unwrap()
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
