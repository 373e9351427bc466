//! Forward kinematics and Jacobians: generated code against the interpreted
//! chain and against central differences, for the PUMA 560 and the Panda.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use etalon::{Chain, Robot};
use etalon_robots::{Panda, Puma560};
use etalon_tests::{perturbed_xi, random_readings, rng};

fn bench_robot<R: Robot>(c: &mut Criterion, label: &str, robot: &R) {
    let model = robot.model().clone();
    let chain = Chain::new(model.clone());
    let mut r = rng(42);
    let xi = perturbed_xi(&model, &mut r);
    let qs: Vec<Vec<f64>> = (0..64).map(|_| random_readings(&model, &mut r)).collect();
    let prep = robot.prepare(&xi);
    let cprep = chain.prepare(&xi);
    let p = robot.n_params();
    let n = robot.n_readings();
    let mut jac = vec![[0.0; 6]; p];
    let mut jq = vec![[0.0; 6]; n];
    let mut g = c.benchmark_group(label);
    let mut i = 0;
    let mut next = || {
        i = (i + 1) % qs.len();
        i
    };
    g.bench_function("generated_fk", |b| {
        b.iter(|| robot.pose(black_box(&prep), black_box(&qs[next()])))
    });
    g.bench_function("generated_prepare", |b| b.iter(|| robot.prepare(black_box(&xi))));
    g.bench_function("generated_fk_with_prepare", |b| {
        b.iter(|| robot.pose(&robot.prepare(black_box(&xi)), black_box(&qs[next()])))
    });
    g.bench_function("generated_fk_param_jacobian", |b| {
        b.iter(|| robot.pose_param_jacobian(black_box(&prep), black_box(&qs[next()]), &mut jac))
    });
    g.bench_function("generated_joint_jacobian", |b| {
        b.iter(|| robot.pose_joint_jacobian(black_box(&prep), black_box(&qs[next()]), &mut jq))
    });
    g.bench_function("interpreted_fk", |b| {
        b.iter(|| chain.pose(black_box(&cprep), black_box(&qs[next()])))
    });
    g.bench_function("interpreted_fk_param_jacobian", |b| {
        b.iter(|| chain.pose_param_jacobian(black_box(&cprep), black_box(&qs[next()]), &mut jac))
    });
    // Central differences of the generated FK: 2P poses, each re-prepared.
    g.bench_function("central_difference_param_jacobian", |b| {
        b.iter(|| {
            let q = &qs[next()];
            let mut x = xi.clone();
            for k in 0..p {
                let v = x[k];
                x[k] = v + 1e-6;
                let plus = robot.pose(&robot.prepare(&x), q);
                x[k] = v - 1e-6;
                let minus = robot.pose(&robot.prepare(&x), q);
                x[k] = v;
                jac[k][0] = (plus.pos.x - minus.pos.x) * 5e5;
                black_box(&minus);
            }
        })
    });
    g.finish();
}

/// Poses of 1,024 configurations: one at a time (`pose`), four lanes at a
/// time (`poses`), and the floor of the scalar path, the library's
/// `sin_cos` of every joint angle of the same readings. Criterion reports
/// the time per batch; divide by 1,024 for a pose.
macro_rules! bench_batch {
    ($c:expr, $label:expr, $ty:ty, $n:expr) => {{
        let model = <$ty>::robot_model().clone();
        let mut r = rng(42);
        let xi = perturbed_xi(&model, &mut r);
        let qs: Vec<[f64; $n]> = (0..1024)
            .map(|_| random_readings(&model, &mut r).try_into().expect("n readings"))
            .collect();
        let prep = <$ty>::prepare(&xi.clone().try_into().expect("P values"));
        let mut out = vec![etalon::Pose::identity(); qs.len()];
        let mut g = $c.benchmark_group(concat!($label, "_batch_1024"));
        g.bench_function("scalar_fk", |b| {
            b.iter(|| {
                for (q, o) in black_box(&qs).iter().zip(out.iter_mut()) {
                    *o = prep.pose(q);
                }
            })
        });
        g.bench_function("batched_fk", |b| b.iter(|| prep.poses(black_box(&qs), &mut out)));
        g.bench_function("floor_scalar_sin_cos", |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for q in black_box(&qs) {
                    for &v in q {
                        let (s, c) = v.sin_cos();
                        acc += s + c;
                    }
                }
                acc
            })
        });
        g.finish();
    }};
}

fn kinematics(c: &mut Criterion) {
    bench_robot(c, "puma560", &Puma560);
    bench_robot(c, "panda", &Panda);
    bench_batch!(c, "puma560", Puma560, 6);
    bench_batch!(c, "panda", Panda, 7);
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = kinematics
}
criterion_main!(benches);
