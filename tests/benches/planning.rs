//! Plan time: 40 position configurations of a 7-axis arm (Panda, generated
//! code) chosen from 5,000 candidates by the accuracy criterion and by D
//! (issue target: under 2 s on 2 cores).

use std::hint::black_box;

use criterion::{Criterion as Bench, criterion_group, criterion_main};
use etalon::plan::{Criterion, PlanOptions, plan};
use etalon_robots::Panda;

fn bench(c: &mut Bench) {
    // The command's defaults (accuracy criterion, 0.05 mm noise, seed 1).
    let opts = PlanOptions {
        candidates: 5000,
        ..PlanOptions::default()
    };
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.bench_function("panda_40_of_5000_accuracy", |b| {
        b.iter(|| plan(&Panda, black_box(40), &opts).expect("plans"))
    });
    let d = PlanOptions {
        criterion: Criterion::D,
        ..opts
    };
    g.bench_function("panda_40_of_5000_d", |b| {
        b.iter(|| plan(&Panda, black_box(40), &d).expect("plans"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
