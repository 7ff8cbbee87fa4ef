use trajbench_solvers::ald::*;
use trajbench_solvers::testproblems::*;
use trajbench_solvers::*;
fn main() {
    for p in all() {
        for variant in [Variant::Plain, Variant::Projected] {
            let mut h = History::default();
            let r = Backend::Ald(AldSettings {
                variant,
                ..Default::default()
            })
            .solve(
                p.nlp(),
                &p.initial_point(),
                &SolveOptions::default(),
                &mut h,
            )
            .unwrap();
            println!(
                "{} {:?}: {} {} w={:?} f={} outer={} inner={} lam={:?} mu={:?} zlo={:?} zhi={:?}",
                p.name(),
                variant,
                r.status,
                r.message,
                r.w,
                p.nlp().objective(&r.w).unwrap(),
                r.iterations.outer,
                r.iterations.inner,
                r.multipliers.lambda,
                r.multipliers.mu,
                r.multipliers.z_lo,
                r.multipliers.z_hi
            );
        }
    }
}
