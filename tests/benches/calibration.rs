//! Classical calibration of the PUMA 560 (full pose, tracker 2 m away,
//! 0.05 mm / 0.01 degree noise) at 50, 1,000 and 10,000 poses, with the
//! interpreted chain (what the command-line tool uses for robot files it
//! does not ship) and with the generated code (what it uses for the
//! shipped robots); and the whole pipeline of `etalon calibrate --robot
//! puma560.yaml --method pose --data D --out O --report J` after the process
//! has started: robot file read and parsed, CSV read, identifiability,
//! solve, reports, both files written (synced, renamed). The process start
//! itself is measured by `cargo bench -p etalon-cli --bench process`.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use etalon::calibrate::Settings;
use etalon::data::Observations;
use etalon::methods::classical::Sigmas;
use etalon::methods::classical::{self, Classical};
use etalon::report;
use etalon::{Chain, Model, Robot};
use etalon_robots::Puma560;
use etalon_sim::{self as simulate, ErrorLevels};
use rand::SeedableRng;

fn data(n: usize) -> etalon::data::Observations {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let noise = Sigmas {
        pos: 0.05e-3,
        rot: 0.01f64.to_radians(),
    };
    simulate::experiment(Puma560.model(), &ErrorLevels::default(), 2.0, n, true, noise, &mut rng).obs
}

fn calibration(c: &mut Criterion) {
    let settings = Settings::default();
    let options = Classical::pose();
    let chain = Chain::new(Puma560.model().clone());
    let mut g = c.benchmark_group("puma560_pose_calibration");
    g.measurement_time(Duration::from_secs(4)).sample_size(20);
    for n in [50usize, 1000, 10000] {
        let obs = data(n);
        g.bench_with_input(BenchmarkId::new("interpreted", n), &obs, |b, obs| {
            b.iter(|| classical::calibrate(&chain, black_box(obs), &options, &settings).expect("calibrates"))
        });
        g.bench_with_input(BenchmarkId::new("generated", n), &obs, |b, obs| {
            b.iter(|| classical::calibrate(&Puma560, black_box(obs), &options, &settings).expect("calibrates"))
        });
    }
    g.finish();
}

/// What `etalon calibrate` does between its arguments and its exit.
fn run_pipeline(robot_file: &Path, data_file: &Path, out: &Path, report_file: &Path, settings: &Settings) {
    let model = Model::from_file(robot_file).expect("robot file");
    // The command-line tool runs a robot file equal to a shipped robot on
    // its generated code; the comparison is part of its work.
    assert!(model.name == "puma560" && Puma560.model() == &model);
    let obs = Observations::read(data_file, &model, true).expect("data");
    let cal = classical::calibrate(&Puma560, &obs, &Classical::pose(), settings).expect("calibrates");
    let json = report::classical_calibration_json(&cal, &model);
    let text = report::classical_calibration_text(&cal, &model);
    let header = [format!("Calibrated by etalon from {}.", data_file.display())];
    etalon::io::write_atomic(out, cal.model.to_yaml(&header).as_bytes()).expect("writes");
    etalon::io::write_atomic(report_file, serde_json::to_string_pretty(&json).unwrap().as_bytes()).expect("writes");
    black_box(text);
}

fn pipeline(c: &mut Criterion) {
    let settings = Settings::default();
    let dir = std::env::temp_dir().join(format!("etalon-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let robot_file = dir.join("puma560.yaml");
    std::fs::write(&robot_file, etalon_robots::yaml("puma560").unwrap()).unwrap();
    let mut g = c.benchmark_group("puma560_pose_calibrate_command");
    g.measurement_time(Duration::from_secs(4)).sample_size(20);
    for n in [50usize, 1000, 10000] {
        let data_file = dir.join(format!("poses{n}.csv"));
        std::fs::write(&data_file, data(n).to_csv(Puma560.model())).unwrap();
        let (out, report_file) = (dir.join("calibrated.yaml"), dir.join("report.json"));
        g.bench_function(BenchmarkId::new("pipeline", n), |b| {
            b.iter(|| run_pipeline(&robot_file, &data_file, &out, &report_file, &settings))
        });
    }
    g.finish();
    std::fs::remove_dir_all(&dir).ok();
}

criterion_group!(benches, calibration, pipeline);
criterion_main!(benches);
