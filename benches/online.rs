//! The online planner's speed targets: training on 2000 rows,
//! one query of the network, and a whole plan (query + step per sample).
//! Data: the committed `reports/online/data.csv` (the serial arm).

use std::path::Path;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use trajbench::online::plan::plan;
use trajbench::online::train::{train, Dataset, TrainSettings};

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut data = Dataset::read(&root.join("reports/online/data.csv")).unwrap();
    data.truncate(2000);
    let mut g = c.benchmark_group("online");
    g.sample_size(10);
    g.bench_function("train-2000-rows-20-epochs", |b| {
        b.iter(|| train(&data, &TrainSettings::default()).unwrap())
    });
    let model = train(&data, &TrainSettings::default()).unwrap();
    let x = data.features(model.settings.inputs, 17);
    let mut out = vec![0.0; model.n_actuators + 1];
    g.bench_function("query", |b| {
        b.iter(|| {
            model.query(black_box(&x), &mut out);
            black_box(out[0])
        })
    });
    let problem = trajbench::problem::load(&root.join("problems/serial3r-line.toml")).unwrap();
    g.bench_function("plan-serial3r-line-30-steps", |b| {
        b.iter(|| plan(&model, &problem).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
