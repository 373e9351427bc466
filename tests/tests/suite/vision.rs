//! Vision-based calibration: camera fixed in the world looking at a target
//! on the robot, and camera on the robot looking at a fixed target; the
//! robot, the intrinsics (with distortion) and the target points estimated
//! together, from rough guesses (intrinsics off by 4 %, no distortion, a
//! flat grid for the points, the fixed camera's placement unknown).

use etalon::methods::vision::{self, Mounting};
use etalon_sim::{demo, scenes};

const TRUE_K: [f64; 8] = scenes::VISION_TRUE_K;

fn run(
    robot: &'static str,
    mounting: Mounting,
    seed: u64,
    noise_px: f64,
) -> (etalon::calibrate::Calibration<vision::VisionFit>, f64, f64) {
    let o = demo::run_vision(robot, mounting, seed, noise_px).expect("runs");
    (o.calibration, o.holdout.1, o.known_camera_holdout)
}

fn check(robot: &'static str, mounting: Mounting, seed: u64) {
    let o = demo::run_vision(robot, mounting, seed, 0.2).expect("runs");
    let (held, reference) = (o.holdout.1, o.known_camera_holdout);
    let cal = &o.calibration;
    let k = vision::intrinsics(cal);
    println!(
        "{robot} {mounting:?}: {} of {} identifiable, reprojection {:.2} -> {:.3} px, held-out {:.4} mm (camera and target known: {:.4} mm), fx {:.2} fy {:.2} cx {:.2} cy {:.2} k1 {:.4}",
        cal.identifiability.rank(),
        cal.names.len(),
        cal.extra.reprojection_rms.0,
        cal.extra.reprojection_rms.1,
        held * 1e3,
        reference * 1e3,
        k[0],
        k[1],
        k[2],
        k[3],
        k[4]
    );
    assert!(cal.accepted(), "{:?} {:?}", cal.stop, cal.warning);
    for i in 0..4 {
        assert!(
            (k[i] - TRUE_K[i]).abs() < 0.005 * TRUE_K[i],
            "{} = {} against {}",
            etalon::camera::INTRINSICS[i],
            k[i],
            TRUE_K[i]
        );
    }
    assert!(
        (cal.extra.reprojection_rms.1 - 0.2).abs() < 0.05,
        "final reprojection RMS {} px against 0.2 px noise",
        cal.extra.reprojection_rms.1
    );
    // Near the noise-limited optimum: least squares is that optimum when it
    // reaches the global minimum without bias. Without noise the truth comes
    // back: within 10 micrometres, against millimetres of nominal error (a
    // parameter dropped as redundant that is only nearly so, j3.r beside
    // j2.r on the PUMA's nearly parallel axes with the true beta, leaves ~2
    // um; the Panda comes back to 1e-8 mm). With noise the error scales with
    // it (halving the noise roughly halves the error), which a bias or a
    // local minimum would not.
    // Every identified unknown (robot, intrinsics, target points) against
    // the truth in identifiable form (the same fit on the true pixels),
    // and the whole estimate through the reported covariance: its squared
    // Mahalanobis distance over k ~ 140 unknowns has mean k and standard
    // deviation sqrt(2k) when the covariance is right (measured d^2/k 0.94
    // to 1.03 over seeds 100..110 in each setup). With ~140 z-scores one
    // beyond 3 is common, so the single z is held to 4 (0.9 % by chance).
    let zs = o.z_scores();
    let (worst, name) = zs
        .iter()
        .map(|(n, z)| (z.abs(), n.as_str()))
        .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a });
    let (d2, dof) = o.chi_square().expect("a covariance");
    println!(
        "  worst |z| {worst:.2} ({name}) over {}, d^2/k {:.3} (k = {dof})",
        zs.len(),
        d2 / dof as f64
    );
    assert!(worst < 4.0, "{name} is {worst:.2} standard deviations from the truth");
    assert!(
        (0.6..1.5).contains(&(d2 / dof as f64)),
        "d^2/k = {}: the covariance is off",
        d2 / dof as f64
    );
    // A camera on the robot: the predicted uncertainty of the calibrated
    // camera position against the held-out error of the target points seen
    // from it (RMS). That error adds the camera's turn times the distance
    // and the points' own error, so it may be a few times the prediction
    // (measured 1.0 and 2.3) but not far below it. A fixed camera sees the
    // target, not the tool point: no prediction.
    match (mounting, cal.predicted) {
        (Mounting::OnRobot, Some(p)) => {
            println!("  predicted {:.4} mm, held-out {:.4} mm", p.rms * 1e3, held * 1e3);
            assert!(
                (0.4..4.0).contains(&(held / p.rms)),
                "held-out {held} m against predicted {} m",
                p.rms
            );
        }
        (Mounting::Fixed, None) => {}
        (m, p) => panic!("{m:?}: prediction {p:?}"),
    }
    let (_, exact, _) = run(robot, mounting, seed, 0.0);
    let (_, half, _) = run(robot, mounting, seed, 0.1);
    println!(
        "  held-out without noise {:.2e} mm, with 0.1 px {:.4} mm",
        exact * 1e3,
        half * 1e3
    );
    assert!(exact < 1e-5, "noise-free held-out {exact} m");
    let ratio = held / half;
    assert!((1.3..3.0).contains(&ratio), "held-out at 0.2 px / at 0.1 px = {ratio}");
    assert!(held < 2e-3, "held-out {held} m");
}

#[test]
fn fixed_camera_puma560() {
    check("puma560", Mounting::Fixed, 1);
}
#[test]
fn fixed_camera_panda() {
    check("panda", Mounting::Fixed, 2);
}
#[test]
fn camera_on_puma560() {
    check("puma560", Mounting::OnRobot, 3);
}
#[test]
fn camera_on_panda() {
    check("panda", Mounting::OnRobot, 4);
}

/// The full residual Jacobian (robot, intrinsics and points, both
/// mountings, and a board placed in the world by a pose of its own) against
/// central differences.
#[test]
fn residual_jacobian_matches_central_differences() {
    use etalon::Chain;
    use etalon::methods::vision::{Board, Setup, VisionProblem};
    use etalon::nalgebra::Vector3;
    use rand::SeedableRng;
    let nominal = scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    for (mounting, board) in [
        (Mounting::Fixed, false),
        (Mounting::OnRobot, false),
        (Mounting::OnRobot, true),
    ] {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut model = nominal.clone();
        let centre = if mounting == Mounting::Fixed {
            let cam = etalon_sim::vision::camera_for(&robot, &nominal.xi(), 1.2, &mut rng);
            etalon::frames::set_pose(&mut model, etalon::model::FrameRef::Base, &cam);
            Vector3::zeros()
        } else {
            Vector3::new(0.45, 0.0, -0.4)
        };
        let placed = Chain::new(model.clone());
        // A board: its points about its own origin, its pose (a turn of
        // 0.4 rad, away from the rotation vector's zero) puts them at `centre`.
        let pose = [centre.x, centre.y, centre.z, 0.3, -0.2, 0.2];
        let origin = if board { Vector3::zeros() } else { centre };
        let points: Vec<Vector3<f64>> = (0..7)
            .flat_map(|i| {
                (0..5).map(move |j| origin + Vector3::new((i as f64 - 3.0) * 0.04, (j as f64 - 2.0) * 0.04, 0.0))
            })
            .collect();
        let setup = Setup {
            image: (1280.0, 1024.0),
            intrinsics: Some(scenes::VISION_TRUE_K),
            mounting,
            points: points.clone(),
            board: board.then_some(Board { pose: Some(pose) }),
            fixed: Vec::new(),
        };
        let data = etalon_sim::vision::simulate(&placed, &model.xi(), &setup, 4, 0.2, &mut rng).expect("simulated");
        let full: Vec<f64> = model
            .xi()
            .into_iter()
            .chain(scenes::VISION_TRUE_K)
            .chain(points.iter().flat_map(|p| [p.x + 1e-3, p.y, p.z - 1e-3]))
            .chain(pose.into_iter().filter(|_| board).map(|v| v + 1e-3))
            .collect();
        let pr = VisionProblem {
            robot: &placed,
            data: &data,
            mounting,
            active: (0..full.len()).collect(),
            full: full.clone(),
            sigma: 0.5,
            board_pose: board,
        };
        // Steps relative to the unknown's size (focal lengths are ~1000).
        let worst = etalon_tests::worst_jacobian_error(&pr, &pr.x0(), |_, v| 1e-6 * v.abs().max(1e-2));
        // Whitened residuals reach ~1e3 and the smallest steps are 1e-8, so
        // rounding alone gives eps |r| / h ~ 2e-5 (relative); a wrong axis,
        // sign or chain-rule term gives O(1).
        assert!(
            worst < 1e-4,
            "{mounting:?} (board {board}): Jacobian differs from central differences by {worst:e}"
        );
    }
}

/// A camera looking along the flange axis, a board in front of the robot,
/// 100 images, no guesses: the robot file's tool (the flange) written in
/// Khalil's form is at its singularity (no parameter turns the camera about
/// its y at first order) and the bundle creeps; in the `x .. yaw` form,
/// which `calibrate` chooses for such a file (`etalon::frames::condition`),
/// it converges in a few iterations, to the noise.
#[test]
fn a_camera_along_the_flange_axis_converges_in_the_x_yaw_form() {
    use etalon::model::FrameForm;
    let flange = etalon::Model::from_yaml_str(
        "name: a\ntool: { r: 0 }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n",
        "a.yaml",
    )
    .unwrap();
    assert_eq!(etalon::frames::condition(&flange, None).0.tool.form, FrameForm::XyzRpy);
    for (robot, seed) in [("panda", 61), ("puma560", 62), ("panda", 63)] {
        let case = |tool_form| scenes::BoardCase {
            images: 100,
            on_axis: true,
            tool_form,
        };
        let run = |form| demo::run_board_case(robot, Mounting::OnRobot, seed, 0.2, false, &case(form)).unwrap();
        let (o, k) = (run(FrameForm::XyzRpy), run(FrameForm::Khalil));
        let (c, ck) = (&o.vision.calibration, &k.vision.calibration);
        println!(
            "{robot} seed {seed}: x..yaw {} iterations, reprojection {:.4} px, {:?}; Khalil: {} iterations, {:.4} px, {:?}",
            c.iterations, c.extra.reprojection_rms.1, c.stop, ck.iterations, ck.extra.reprojection_rms.1, ck.stop
        );
        assert!(c.accepted(), "{:?} {:?}", c.stop, c.warning);
        assert!(c.iterations <= 12, "{} iterations", c.iterations);
        // At the noise: 0.2 px per coordinate.
        assert!(c.extra.reprojection_rms.1 < 0.21, "{}", c.extra.reprojection_rms.1);
    }
}
