//! The whole `etalon calibrate` process, PUMA 560 full pose, as a user runs
//! it: the binary started on a robot file and a CSV, writing the calibrated
//! robot and the JSON report, at 50, 1,000 and 10,000 poses; beside it the
//! floor of any process on this machine (`/bin/true`) and of this binary
//! (`etalon --version`). The same work without the process start is the
//! `pipeline` of `cargo bench -p etalon-tests --bench calibration`. The
//! binary is the bench profile's: the release build plus line tables.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use etalon::Model;
use etalon::methods::classical::Sigmas;
use etalon_sim::{self as simulate, ErrorLevels};
use rand::SeedableRng;

const ETALON: &str = env!("CARGO_BIN_EXE_etalon");

fn run(program: &str, args: &[&str]) {
    let status = Command::new(program)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .expect("starts");
    assert!(status.success(), "{program} {args:?}: {status}");
}

fn write_data(nominal: &Model, n: usize, path: &Path) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let noise = Sigmas {
        pos: 0.05e-3,
        rot: 0.01f64.to_radians(),
    };
    let e = simulate::experiment(nominal, &ErrorLevels::default(), 2.0, n, true, noise, &mut rng);
    std::fs::write(path, e.obs.to_csv(nominal)).unwrap();
}

fn process(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("etalon-process-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let yaml = etalon_robots::yaml("puma560").unwrap();
    let robot_file = dir.join("puma560.yaml");
    std::fs::write(&robot_file, yaml).unwrap();
    let nominal = Model::from_yaml_str(yaml, "puma560.yaml").unwrap();
    let mut g = c.benchmark_group("puma560_pose_calibrate_process");
    g.measurement_time(Duration::from_secs(4)).sample_size(30);
    if Path::new("/bin/true").exists() {
        g.bench_function("bin_true", |b| b.iter(|| run("/bin/true", &[])));
    }
    g.bench_function("etalon_version", |b| b.iter(|| run(ETALON, &["--version"])));
    let (out, report) = (dir.join("calibrated.yaml"), dir.join("report.json"));
    for n in [50usize, 1000, 10000] {
        let data = dir.join(format!("poses{n}.csv"));
        write_data(&nominal, n, &data);
        let args = [
            "calibrate",
            "--robot",
            robot_file.to_str().unwrap(),
            "--method",
            "pose",
            "--data",
            data.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
        ];
        g.bench_function(BenchmarkId::new("calibrate", n), |b| b.iter(|| run(ETALON, &args)));
    }
    g.finish();
    std::fs::remove_dir_all(&dir).ok();
}

criterion_group!(benches, process);
criterion_main!(benches);
