//! Helpers shared by the integration tests: random configurations and
//! parameter perturbations, finite differences of poses.

pub mod contract;
pub mod real;

use etalon::nalgebra::Vector3;
use etalon::pose::vee;
use etalon::{Model, Pose, Robot};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded generator.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Readings drawn uniformly within the joint limits (SI).
pub fn random_readings(model: &Model, rng: &mut impl Rng) -> Vec<f64> {
    model
        .reading_limits()
        .iter()
        .map(|&(lo, hi)| rng.random_range(lo..=hi))
        .collect()
}

/// The nominal vector with every parameter perturbed: 10 mm on lengths,
/// 3 degrees on angles, 2 % on gear ratios.
pub fn perturbed_xi(model: &Model, rng: &mut impl Rng) -> Vec<f64> {
    model
        .free_params()
        .map(|p| {
            let v = model.value(p.at);
            let s = match p.unit() {
                etalon::model::Unit::Length => 0.01,
                etalon::model::Unit::Angle => 0.05,
                etalon::model::Unit::Ratio => 0.02,
            };
            v + rng.random_range(-s..=s)
        })
        .collect()
}

/// The twist `[dp; dw]` between two poses a step `2h` apart, by central
/// differences: dp = (p+ - p-)/2h, \[dw\]x = (R+ - R-)/2h R^T.
pub fn central_twist(plus: &Pose, minus: &Pose, at: &Pose, h: f64) -> [f64; 6] {
    let dp: Vector3<f64> = (plus.pos - minus.pos) / (2.0 * h);
    let dr = (plus.rot - minus.rot) / (2.0 * h) * at.rot.transpose();
    let w = vee(&dr);
    [dp.x, dp.y, dp.z, w.x, w.y, w.z]
}

/// Largest absolute difference of two twists.
pub fn max_diff(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Largest absolute entry difference of two poses (4 x 4).
pub fn pose_diff(a: &Pose, b: &Pose) -> f64 {
    (a.to_matrix4() - b.to_matrix4()).abs().max()
}

/// Finite-difference column of parameter `k` for robot `r`.
pub fn fd_param_column<R: Robot>(r: &R, xi: &[f64], q: &[f64], k: usize, h: f64) -> [f64; 6] {
    let at = r.pose(&r.prepare(xi), q);
    let mut x = xi.to_vec();
    x[k] += h;
    let plus = r.pose(&r.prepare(&x), q);
    x[k] -= 2.0 * h;
    let minus = r.pose(&r.prepare(&x), q);
    central_twist(&plus, &minus, &at, h)
}

/// Finite-difference column of reading `k`.
pub fn fd_joint_column<R: Robot>(r: &R, xi: &[f64], q: &[f64], k: usize, h: f64) -> [f64; 6] {
    let prep = r.prepare(xi);
    let at = r.pose(&prep, q);
    let mut y = q.to_vec();
    y[k] += h;
    let plus = r.pose(&prep, &y);
    y[k] -= 2.0 * h;
    let minus = r.pose(&prep, &y);
    central_twist(&plus, &minus, &at, h)
}

/// Largest relative difference `|fd - J| / (1 + |fd|)` over all entries
/// between the analytic Jacobian of a least-squares problem at `x` (from
/// `linearize`) and central differences of its residuals, with step
/// `step(unknown, value)`.
pub fn worst_jacobian_error<P: etalon::solve::Problem>(pr: &P, x: &[f64], step: impl Fn(usize, f64) -> f64) -> f64 {
    let (m, n, b) = (pr.n_residuals(), pr.n_unknowns(), pr.block_rows());
    let mut jac = vec![0.0; m * n];
    pr.linearize(x, 0..pr.n_blocks(), &mut |k, _, j| {
        jac[k * b * n..(k + 1) * b * n].copy_from_slice(&j[..b * n]);
    });
    let mut worst: f64 = 0.0;
    for c in 0..n {
        let h = step(c, x[c]);
        let mut xs = x.to_vec();
        xs[c] += h;
        let mut rp = vec![0.0; m];
        pr.residuals(&xs, &mut rp);
        xs[c] -= 2.0 * h;
        let mut rm = vec![0.0; m];
        pr.residuals(&xs, &mut rm);
        for row in 0..m {
            let fd = (rp[row] - rm[row]) / (2.0 * h);
            worst = worst.max((fd - jac[row * n + c]).abs() / (1.0 + fd.abs()));
        }
    }
    worst
}

/// `(true, predicted)` sums over `configs` of the squared position error of
/// the calibrated `xi` against `truth(q)` and of its predicted variance from
/// `cov`: equal in expectation when the covariance is right.
pub fn position_error_and_prediction<R: Robot>(
    robot: &R,
    xi: &[f64],
    cov: &etalon::solve::Covariance,
    configs: &[Vec<f64>],
    truth: impl Fn(usize, &[f64]) -> Vector3<f64>,
) -> (f64, f64) {
    let sd = etalon::calibrate::position_std(robot, xi, cov, configs);
    let prep = robot.prepare(xi);
    configs
        .iter()
        .zip(&sd)
        .enumerate()
        .fold((0.0, 0.0), |(a, p), (i, (q, s))| {
            (a + (robot.pose(&prep, q).pos - truth(i, q)).norm_squared(), p + s * s)
        })
}

/// Held-out RMS position error (m) of a classical calibration against the
/// truth: a robot perturbed from `nominal` (~1 mm / ~0.1 degree / 0.1 %)
/// seen by an instrument 2 m away, measured at `configs` with `noise` (the
/// weights given), calibrated, then compared on 300 new configurations;
/// everything drawn from `seed`.
pub fn held_out_error(
    nominal: &Model,
    configs: &[Vec<f64>],
    orientation: bool,
    noise: etalon::calibrate::Sigmas,
    seed: u64,
) -> Result<f64, etalon::calibrate::CalibrationError> {
    use etalon::Chain;
    use etalon::methods::classical::{self, Classical};
    use etalon_sim::{ErrorLevels, in_instrument_frame, instrument_frame, measure, perturb};
    let mut r = rng(seed);
    let instrument = instrument_frame(2.0, &mut r);
    let truth = in_instrument_frame(&perturb(nominal, &ErrorLevels::default(), &mut r), &instrument);
    let tc = Chain::new(truth.clone());
    let obs = measure(&tc, &truth.xi(), configs, orientation, noise, &mut r);
    let settings = etalon::calibrate::Settings {
        sigma_pos: Some(noise.pos),
        sigma_rot: orientation.then_some(noise.rot),
        ..Default::default()
    };
    let options = if orientation {
        Classical::pose()
    } else {
        Classical::position()
    };
    let cal = classical::calibrate(&Chain::new(nominal.clone()), &obs, &options, &settings)?;
    let cc = Chain::new(cal.model.clone());
    let (cp, tp) = (cc.prepare(&cal.model.xi()), tc.prepare(&truth.xi()));
    let test = etalon::plan::random_configurations(nominal, 300, &mut r);
    let ms = test
        .iter()
        .map(|q| (cc.pose(&cp, q).pos - tc.pose(&tp, q).pos).norm_squared())
        .sum::<f64>()
        / test.len() as f64;
    Ok(ms.sqrt())
}

/// The rigid-board scene the vision planning measurements use (`seed` 7 of
/// `etalon_sim::scenes::board_scene`, the guesses given): for a fixed camera
/// the robot file's base is where the camera is (a plan needs it), the
/// board's guessed pose on the flange in the setup.
pub fn vision_plan_scene(robot: &str, mounting: etalon::methods::vision::Mounting) -> etalon_sim::scenes::BoardScene {
    use etalon::methods::vision::Mounting;
    let (mut scene, _) =
        etalon_sim::scenes::board_scene(robot, mounting, 7, true, &Default::default()).expect("a scene");
    if mounting == Mounting::Fixed {
        let camera = Pose::of_frame6(&scene.truth.base);
        etalon::frames::set_pose(&mut scene.nominal, etalon::model::FrameRef::Base, &camera);
    }
    scene
}

/// Held-out RMS position error (m) of a vision calibration against the
/// truth: a robot perturbed from `scene.nominal` (~1 mm / ~0.1 degree, the
/// scene's true mount), images at `configs` (or `random` images as the
/// simulator draws them) with 0.2 px noise, calibrated from the scene's
/// guesses, then compared on 300 new configurations; everything drawn from
/// `seed`. The tool point is the camera on the robot (its gauge, a world
/// no camera measures, given the truth's values so that the calibrated and
/// the true robot share their world) or the board's frame seen by the fixed
/// camera.
pub fn vision_held_out_error(
    scene: &etalon_sim::scenes::BoardScene,
    configs: Option<&[Vec<f64>]>,
    random: usize,
    seed: u64,
) -> Result<f64, String> {
    use etalon::Chain;
    use etalon::methods::constrained::{Constraint, gauge_parameters};
    use etalon::methods::vision::{self, Mounting};
    let mut r = rng(seed);
    let mut truth = etalon_sim::perturb(&scene.nominal, &etalon_sim::ErrorLevels::default(), &mut r);
    etalon::frames::set_pose(&mut truth, etalon::model::FrameRef::Tool, &scene.mount);
    let mut xi = scene.nominal.xi();
    if scene.setup_true.mounting == Mounting::OnRobot {
        let t = truth.xi();
        for k in gauge_parameters(&scene.nominal, Constraint::Ball) {
            xi[k] = t[k];
        }
    }
    let nominal = scene.nominal.with_xi(&xi);
    let tc = Chain::new(truth.clone());
    let data = match configs {
        Some(q) => etalon_sim::vision::simulate_at(&tc, &truth.xi(), &scene.setup_true, q, 0.2, &mut r)?.0,
        None => etalon_sim::vision::simulate(&tc, &truth.xi(), &scene.setup_true, random, 0.2, &mut r)?,
    };
    let nc = Chain::new(nominal.clone());
    let cal = vision::calibrate(&nc, &data, &scene.setup_guess, &Default::default()).map_err(|e| e.to_string())?;
    let fitted = nominal.with_xi(&cal.estimate[..cal.p]);
    let fc = Chain::new(fitted.clone());
    let (fp, tp) = (fc.prepare(&fitted.xi()), tc.prepare(&truth.xi()));
    let test = etalon::plan::random_configurations(&nominal, 300, &mut r);
    let ms = test
        .iter()
        .map(|q| (fc.pose(&fp, q).pos - tc.pose(&tp, q).pos).norm_squared())
        .sum::<f64>()
        / test.len() as f64;
    Ok(ms.sqrt())
}
