//! Classical calibration of the PUMA 560 (full pose, tracker 2 m away,
//! 0.05 mm / 0.01 degree noise) at 50, 1,000 and 10,000 poses, with the
//! interpreted chain (what the command-line tool uses for robot files it
//! does not ship) and with the generated code (what it uses for the
//! shipped robots). The whole-process time of `etalon calibrate` is measured
//! outside (see README, "Performance").

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use etalon::calibrate::{self, Settings};
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::simulate::{self, ErrorLevels};
use etalon::{Chain, Robot};
use etalon_robots::Puma560;
use rand::SeedableRng;

fn data(n: usize) -> etalon::data::Observations {
    let nominal = Puma560.model().clone();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let instrument = simulate::instrument_frame(2.0, &mut rng);
    let truth = simulate::in_instrument_frame(
        &simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng),
        &instrument,
    );
    let configs = simulate::configurations(&nominal, n, &mut rng);
    let noise = Sigmas {
        pos: 0.05e-3,
        rot: 0.01f64.to_radians(),
    };
    simulate::measure(&Chain::new(truth.clone()), &truth.xi(), &configs, true, noise, &mut rng)
}

fn calibration(c: &mut Criterion) {
    let settings = Settings {
        method: Method::Pose,
        ..Settings::default()
    };
    let chain = Chain::new(Puma560.model().clone());
    let mut g = c.benchmark_group("puma560_pose_calibration");
    g.measurement_time(Duration::from_secs(4)).sample_size(20);
    for n in [50usize, 1000, 10000] {
        let obs = data(n);
        g.bench_with_input(BenchmarkId::new("interpreted", n), &obs, |b, obs| {
            b.iter(|| calibrate::calibrate(&chain, black_box(obs), &settings).expect("calibrates"))
        });
        g.bench_with_input(BenchmarkId::new("generated", n), &obs, |b, obs| {
            b.iter(|| calibrate::calibrate(&Puma560, black_box(obs), &settings).expect("calibrates"))
        });
    }
    g.finish();
}

criterion_group!(benches, calibration);
criterion_main!(benches);
