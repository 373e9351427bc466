//! Compensation throughput: 100,000 targets of a 6-axis arm (generated code)
//! taught on the nominal model, compensated with a calibrated model, on the
//! interpreted chain and on the generated code.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use etalon::Robot;
use etalon::compensate::{Options, Target, compensate, compensate_xi};
use etalon_robots::{Kinematics, Puma560};
use etalon_tests::{random_readings, rng};
use rand::Rng;

fn bench(c: &mut Criterion) {
    let m = Puma560.model().clone();
    let mut r = rng(3);
    // A calibrated robot: the table off by 1 mm / 1 mrad, gears by 1e-3.
    let xi: Vec<f64> = m.xi().iter().map(|v| v + r.random_range(-1e-3..1e-3)).collect();
    let calibrated = Kinematics::load(m.with_xi(&xi));
    let np = Puma560.prepare(&m.xi());
    let targets: Vec<Target> = (0..100_000)
        .map(|_| {
            let q = random_readings(&m, &mut r);
            Target::pose(Puma560.pose(&np, &q), Some(q))
        })
        .collect();
    let mut g = c.benchmark_group("compensate");
    g.sample_size(10);
    g.bench_function("puma560_100k_targets", |b| {
        b.iter(|| compensate(&calibrated, &Puma560, black_box(&targets), &Options::default()))
    });
    // The calibrated model on the generated code: the compiled type with the
    // calibrated parameter vector.
    g.bench_function("puma560_100k_targets_generated", |b| {
        b.iter(|| {
            compensate_xi(
                &Puma560,
                &xi,
                &Puma560,
                &m.xi(),
                black_box(&targets),
                &Options::default(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
