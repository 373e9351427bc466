//! Vision with a rigid board of known geometry and unknown pose (a
//! checkerboard), both mountings: from a rough guess (intrinsics 4 % off,
//! the mount and the board's pose 3 mm / 0.5 degree off) and from no guess
//! at all (intrinsics by Zhang's closed form, board poses per image, the
//! hand-eye equation AX = XB, the camera refined alone, then the bundle).

use etalon::methods::vision::{self, Mounting};
use etalon_sim::demo::{self, BoardOutcome};
use etalon_sim::scenes;

const TRUE_K: [f64; 8] = scenes::VISION_TRUE_K;

fn report(label: &str, o: &BoardOutcome) {
    let cal = &o.vision.calibration;
    let k = vision::intrinsics(cal);
    println!(
        "{label}: {} of {} identifiable, reprojection {:.2} -> {:.3} px, start off by {:.2} mm / {:.3} deg, held-out {:.4} mm (camera and board known: {:.4} mm), fx {:.2} fy {:.2} cx {:.2} cy {:.2}",
        cal.identifiability.rank(),
        cal.names.len(),
        cal.extra.reprojection_rms.0,
        cal.extra.reprojection_rms.1,
        o.start_error.0 * 1e3,
        o.start_error.1.to_degrees(),
        o.vision.holdout.1 * 1e3,
        o.vision.known_camera_holdout * 1e3,
        k[0],
        k[1],
        k[2],
        k[3]
    );
}

/// The z-scores of the frames a board calibration places: the board (in
/// the world, or on the flange as the tool), the camera (its mount as the
/// tool, or its placement as the base).
fn frame_z(o: &BoardOutcome) -> Vec<(String, f64)> {
    o.vision
        .z_scores()
        .into_iter()
        .filter(|(n, _)| n.starts_with("board.") || n.starts_with("tool.") || n.starts_with("base."))
        .collect()
}

fn check(robot: &'static str, mounting: Mounting, seed: u64) {
    let with = demo::run_board(robot, mounting, seed, 0.2, true).expect("runs");
    let blind = demo::run_board(robot, mounting, seed, 0.2, false).expect("runs");
    for (label, o) in [("guess", &with), ("no guess", &blind)] {
        report(&format!("{robot} {mounting:?} {label}"), o);
        let cal = &o.vision.calibration;
        assert!(cal.accepted(), "{label}: {:?} {:?}", cal.stop, cal.warning);
        let k = vision::intrinsics(cal);
        for i in 0..4 {
            assert!(
                (k[i] - TRUE_K[i]).abs() < 0.005 * TRUE_K[i],
                "{label}: {} = {} against {}",
                etalon::camera::INTRINSICS[i],
                k[i],
                TRUE_K[i]
            );
        }
        // At the noise-limited optimum: every identified unknown against
        // the truth in identifiable form through the reported covariance,
        // d^2/k ~ 1 (k ~ 50, standard deviation 0.2) and no single z past 4.
        let zs = o.vision.z_scores();
        let worst = zs.iter().map(|(_, z)| z.abs()).fold(0.0, f64::max);
        let (d2, dof) = o.vision.chi_square().expect("a covariance");
        println!("  worst |z| {worst:.2} over {}, d^2/k {:.3}", zs.len(), d2 / dof as f64);
        assert!(
            worst < 4.0,
            "{label}: an unknown {worst:.2} standard deviations from the truth"
        );
        assert!(
            (0.6..1.5).contains(&(d2 / dof as f64)),
            "{label}: d^2/k = {}",
            d2 / dof as f64
        );
    }
    // No guess converges as with a guess: to the same estimate.
    let (a, b) = (&with.vision.calibration, &blind.vision.calibration);
    let worst = (0..a.names.len())
        .filter_map(|i| a.std[i].map(|s| (a.estimate[i] - b.estimate[i]).abs() / s))
        .fold(0.0, f64::max);
    assert!(
        worst < 1e-3,
        "the runs with and without a guess differ by {worst} standard deviations"
    );
    // The closed-form start alone lands within a few mm and a degree of
    // the truth (the robot's own ~1 mm / 0.1 degree errors included;
    // measured 1.0-5.8 mm and 0.2-0.5 degree over seeds 30..35).
    assert!(
        blind.start_error.0 < 10e-3 && blind.start_error.1 < 1f64.to_radians(),
        "closed-form start off by {:.2} mm / {:.3} deg",
        blind.start_error.0 * 1e3,
        blind.start_error.1.to_degrees()
    );
    // Without noise the truth comes back from no guess; with noise the
    // error scales with it, which a bias or a local minimum would not.
    let exact = demo::run_board(robot, mounting, seed, 0.0, false).expect("runs");
    let half = demo::run_board(robot, mounting, seed, 0.1, false).expect("runs");
    let (held, h_exact, h_half) = (blind.vision.holdout.1, exact.vision.holdout.1, half.vision.holdout.1);
    println!(
        "  held-out without noise {:.2e} mm, with 0.1 px {:.4} mm, with 0.2 px {:.4} mm",
        h_exact * 1e3,
        h_half * 1e3,
        held * 1e3
    );
    assert!(h_exact < 1e-5, "noise-free held-out {h_exact} m");
    assert!(
        (1.3..3.0).contains(&(held / h_half)),
        "held-out at 0.2 px / at 0.1 px = {}",
        held / h_half
    );
}

#[test]
fn board_on_the_flange_seen_by_a_fixed_camera() {
    check("panda", Mounting::Fixed, 21);
}

#[test]
fn camera_on_the_robot_sees_a_board() {
    check("panda", Mounting::OnRobot, 22);
}

/// The board's pose and the hand-eye transform against the truth through
/// their reported standard deviations, pooled over seeds and both
/// mountings: every |z| within 3.5 (80 z-scores: 4 % to see one past
/// 3.5 by chance) and their RMS near 1 (0.6..1.4), which a covariance off
/// by a factor of 2 would miss.
#[test]
fn board_and_hand_eye_within_their_reported_uncertainty() {
    let mut zs = Vec::new();
    for seed in 40..44 {
        for mounting in [Mounting::Fixed, Mounting::OnRobot] {
            let o = demo::run_board("panda", mounting, seed, 0.2, false).expect("runs");
            assert!(o.vision.calibration.accepted(), "seed {seed} {mounting:?}");
            zs.extend(
                frame_z(&o)
                    .into_iter()
                    .map(|(n, z)| (format!("{seed} {mounting:?} {n}"), z)),
            );
        }
    }
    let rms = (zs.iter().map(|(_, z)| z * z).sum::<f64>() / zs.len() as f64).sqrt();
    let (name, worst) = zs
        .iter()
        .fold(("", 0.0), |a, (n, z)| if z.abs() > a.1 { (n, z.abs()) } else { a });
    println!("{} frame z-scores: RMS {rms:.2}, worst {worst:.2} ({name})", zs.len());
    assert!(worst < 3.5, "{name} is {worst:.2} standard deviations from the truth");
    assert!((0.6..1.4).contains(&rms), "RMS z {rms}");
}

/// An image whose board pose cannot be computed (its observed corners on
/// one line: the board seen edge-on, or a detection that kept one row) is
/// an error naming the image and its line in the data file.
#[test]
fn a_degenerate_view_is_named() {
    use etalon::Chain;
    use etalon::calibrate::CalibrationError;
    use etalon::methods::vision::{Board, Setup};
    use rand::SeedableRng;
    let nominal = scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let setup = Setup {
        image: (1280.0, 1024.0),
        intrinsics: Some(TRUE_K),
        mounting: Mounting::OnRobot,
        points: etalon::board::grid(8, 6, 0.03),
        board: Some(Board {
            pose: Some([0.35, -0.1, -0.4, 0.0, 0.0, 0.3]),
        }),
        fixed: Vec::new(),
    };
    let mut data = etalon_sim::vision::simulate(&robot, &nominal.xi(), &setup, 8, 0.2, &mut rng).expect("simulated");
    for (i, o) in data.obs.iter_mut().enumerate() {
        o.3 = i + 2;
    }
    // Pose 3 keeps only corners of the board's first row.
    data.obs.retain(|o| o.0 != 2 || o.1 < 8);
    let line = data
        .obs
        .iter()
        .find(|o| o.0 == 2)
        .expect("a corner of the first row seen")
        .3;
    let blind = Setup {
        intrinsics: None,
        board: Some(Board { pose: None }),
        ..setup.clone()
    };
    for s in [&setup, &blind] {
        let e = vision::calibrate(&robot, &data, s, &Default::default()).expect_err("a degenerate view");
        assert!(
            matches!(&e, CalibrationError::BoardView { pose, line: l, .. } if pose == "3" && *l == line),
            "{e}"
        );
        assert!(e.to_string().contains("pose `3`"), "{e}");
    }
}

/// A board-pose log (camera-from-board per image, as solvePnP gives it)
/// calibrates, with `--method pose` and the poses inverted, to the model the
/// pixels give: the camera's pose in the board frame predicted by both fits
/// over the measured configurations agrees to within the error each has
/// against the truth, and both are near the truth.
#[test]
fn a_board_pose_log_calibrates_like_the_pixels() {
    use etalon::methods::classical::{self, Classical};
    use etalon::nalgebra::Vector3;
    use etalon::{Chain, Robot};
    let o = demo::run_board("panda", Mounting::OnRobot, 23, 0.2, true).expect("runs");
    let pixels = &o.vision.calibration;
    let k = vision::intrinsics(pixels);
    let shape = etalon::board::shape(&o.setup.points).unwrap();
    // The log: each image's board pose from its pixels alone, with the
    // calibrated camera (what a user's PnP step gives).
    let (mut pos, mut rot) = (Vec::new(), Vec::new());
    for i in 0..o.data.q.len() {
        let seen: Vec<_> = o.data.obs.iter().filter(|x| x.0 == i).collect();
        let pts: Vec<Vector3<f64>> = seen.iter().map(|x| o.setup.points[x.1]).collect();
        let xy: Vec<(f64, f64)> = seen
            .iter()
            .map(|x| ((x.2[0] - k[2]) / k[0], (x.2[1] - k[3]) / k[1]))
            .collect();
        let c0 = etalon::board::pose_in_camera(shape, &pts, &xy).expect("a view");
        let flat: Vec<(usize, usize, [f64; 2])> = seen.iter().map(|x| (0, x.1, x.2)).collect();
        let (_, c) = etalon::board::refine_views(&o.setup.points, &flat, k, &[c0], true).expect("refined");
        // Measured: the camera (tool) in the board (measurement) frame.
        let cam_in_board = c[0].inverse();
        pos.push(cam_in_board.pos);
        rot.push(cam_in_board.rot);
    }
    let log = etalon::data::Observations {
        q: o.data.q.clone(),
        pos,
        rot,
        lines: vec![0; o.data.q.len()],
    };
    let robot = Chain::new(o.nominal.clone());
    let fit = classical::calibrate(&robot, &log, &Classical::pose(), &Default::default()).expect("calibrates");
    assert!(fit.accepted(), "{:?} {:?}", fit.stop, fit.warning);
    // Camera in the board frame, predicted: by the pixel fit through its
    // board pose, by the log fit directly, and by the truth.
    let board = etalon::pose::pose_of_vector(&vision::board_pose(pixels).unwrap());
    let truth_board = etalon::pose::pose_of_vector(&o.setup.board.as_ref().unwrap().pose.unwrap());
    let (a, b, t) = (
        Chain::new(pixels.model.clone()),
        Chain::new(fit.model.clone()),
        Chain::new(o.truth.clone()),
    );
    let (pa, pb, pt) = (
        a.prepare(&pixels.model.xi()),
        b.prepare(&fit.model.xi()),
        t.prepare(&o.truth.xi()),
    );
    let rms = |f: &dyn Fn(&[f64]) -> etalon::Pose, g: &dyn Fn(&[f64]) -> etalon::Pose| {
        let (mut dp, mut da) = (0.0, 0.0);
        for q in &o.data.q {
            let (x, y) = (f(q), g(q));
            dp += (x.pos - y.pos).norm_squared();
            da += etalon::pose::rotation_angle(&(x.rot.transpose() * y.rot)).powi(2);
        }
        let n = o.data.q.len() as f64;
        ((dp / n).sqrt(), (da / n).sqrt())
    };
    let by_pixels = |q: &[f64]| board.inverse().compose(&a.pose(&pa, q));
    let by_log = |q: &[f64]| b.pose(&pb, q);
    let by_truth = |q: &[f64]| truth_board.inverse().compose(&t.pose(&pt, q));
    let (pix, lg, between) = (
        rms(&by_pixels, &by_truth),
        rms(&by_log, &by_truth),
        rms(&by_pixels, &by_log),
    );
    println!(
        "camera in the board frame against the truth: pixels {:.4} mm / {:.4} deg, log {:.4} mm / {:.4} deg; between them {:.4} mm / {:.4} deg",
        pix.0 * 1e3,
        pix.1.to_degrees(),
        lg.0 * 1e3,
        lg.1.to_degrees(),
        between.0 * 1e3,
        between.1.to_degrees()
    );
    // The log carries more noise than its pixels: a pose from one image is
    // worst along the line of sight (depth), and the pose fit weighs each
    // coordinate alike (measured 0.11 mm from the pixels, 0.34 mm from the
    // log, seed 23); a wrong inversion or frame would be off by centimetres.
    assert!(
        pix.0 < 0.2e-3 && lg.0 < 0.5e-3,
        "pixels {} m, log {} m off the truth",
        pix.0,
        lg.0
    );
    assert!(between.0 < 2.0 * pix.0.max(lg.0), "the fits differ by {} m", between.0);
}
