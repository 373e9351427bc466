//! Solve time of each calibration method at 30, 300 and 3,000 poses
//! (configurations) on the PUMA 560: classical pose, ball, plane,
//! self-calibration, vision (fixed camera, free target points) and vision
//! with a board (camera on the robot, no guesses). Data are simulated once per
//! size; the benchmark times `calibrate` alone. Each benchmark is labelled
//! with its number of configurations (planes need at least 75 contacts:
//! one equation each).

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use etalon::Chain;
use etalon::calibrate::Settings;
use etalon::methods::classical::Sigmas;
use etalon::methods::classical::{self, Classical};
use etalon::methods::constrained::{self, Constraint};
use etalon::methods::vision::{self, Mounting, Setup};
use etalon::nalgebra::Vector3;
use etalon_sim::scenes;
use etalon_sim::{self as simulate, ErrorLevels};
use rand::SeedableRng;

fn methods(c: &mut Criterion) {
    let nominal = scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let truth_model = simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng);
    let truth = Chain::new(truth_model.clone());
    let xi = truth_model.xi();
    let settings = Settings::default();
    let mut g = c.benchmark_group("puma560_methods");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    for n in [30usize, 300, 3000] {
        let noise = Sigmas {
            pos: 0.05e-3,
            rot: 0.01f64.to_radians(),
        };
        let configs = simulate::random_configurations(&nominal, n, &mut rng);
        let obs = simulate::measure(&truth, &xi, &configs, true, noise, &mut rng);
        g.bench_with_input(BenchmarkId::new("pose", n), &obs, |b, o| {
            b.iter(|| classical::calibrate(&robot, o, &Classical::pose(), &Settings::default()).unwrap())
        });
        for (name, constraint) in [
            ("ball", Constraint::Ball),
            ("plane", Constraint::Plane),
            ("self", Constraint::Same { orientation: true }),
        ] {
            let data = match constraint {
                Constraint::Ball => {
                    simulate::ball_groups(&truth, &xi, (n / 15).max(2), 15, 0.01e-3, &mut rng).map(|(g, _)| g)
                }
                // One row per contact: planes need at least ~60 contacts.
                Constraint::Plane => {
                    simulate::plane_groups(&truth, &xi, (n / 25).max(3), 25, 0.01e-3, &mut rng).map(|(g, _)| g)
                }
                Constraint::Same { orientation } => simulate::same_pose_groups(
                    &truth,
                    &xi,
                    n / 3,
                    3,
                    orientation,
                    Sigmas {
                        pos: 0.01e-3,
                        rot: 0.002f64.to_radians(),
                    },
                    &mut rng,
                ),
            }
            .unwrap();
            g.bench_with_input(BenchmarkId::new(name, data.len()), &data, |b, d| {
                b.iter(|| constrained::calibrate(&robot, d, constraint, &[], &settings).unwrap())
            });
        }
        // Vision, fixed camera: the target on the tool.
        let mut vt = truth_model.clone();
        let cam = etalon_sim::vision::camera_for(&robot, &nominal.xi(), 1.2, &mut rng);
        etalon::frames::set_pose(&mut vt, etalon::model::FrameRef::Base, &cam);
        let vtruth = Chain::new(vt.clone());
        let points: Vec<Vector3<f64>> = (0..7)
            .flat_map(|i| (0..5).map(move |j| Vector3::new((i as f64 - 3.0) * 0.05, (j as f64 - 2.0) * 0.05, 0.0)))
            .collect();
        let setup = Setup {
            image: (1280.0, 1024.0),
            intrinsics: Some(scenes::VISION_TRUE_K),
            mounting: Mounting::Fixed,
            points,
            board: None,
            fixed: Vec::new(),
        };
        let data = etalon_sim::vision::simulate(&vtruth, &vt.xi(), &setup, n, 0.2, &mut rng).unwrap();
        let guess = Setup {
            intrinsics: Some(scenes::VISION_GUESS_K),
            ..setup.clone()
        };
        g.bench_with_input(BenchmarkId::new("vision", n), &data, |b, d| {
            b.iter(|| vision::calibrate(&robot, d, &guess, &settings).unwrap())
        });
        // Vision, camera on the flange, a checkerboard of unknown pose and
        // no guesses (intrinsics and hand-eye in closed form); its own
        // random stream, so that the cases above keep theirs. The camera is
        // tilted on the flange: one looking along the flange axis puts the
        // tool's alpha at 0, where the Khalil six-tuple cannot turn about
        // y at first order and the solve creeps (56-102 iterations against 3).
        let mut brng = rand_chacha::ChaCha8Rng::seed_from_u64(8 + n as u64);
        let mut tilted = truth_model.clone();
        let mount = etalon::Pose::from_parts(
            etalon::pose::exp_so3(&Vector3::new(0.35, -0.25, 0.6)),
            Vector3::new(0.04, -0.03, 0.12),
        );
        etalon::frames::set_pose(&mut tilted, etalon::model::FrameRef::Tool, &mount);
        let btruth = Chain::new(tilted.clone());
        let board = Setup {
            image: (1280.0, 1024.0),
            intrinsics: Some(scenes::VISION_TRUE_K),
            mounting: Mounting::OnRobot,
            points: etalon::board::grid(8, 6, 0.03),
            board: Some(vision::Board {
                pose: Some([0.35, -0.1, -0.4, 0.0, 0.0, 0.3]),
            }),
            fixed: Vec::new(),
        };
        let data = etalon_sim::vision::simulate(&btruth, &tilted.xi(), &board, n, 0.2, &mut brng).unwrap();
        let blind = Setup {
            intrinsics: None,
            board: Some(vision::Board { pose: None }),
            ..board.clone()
        };
        g.bench_with_input(BenchmarkId::new("vision_board", n), &data, |b, d| {
            b.iter(|| vision::calibrate(&robot, d, &blind, &settings).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, methods);
criterion_main!(benches);
