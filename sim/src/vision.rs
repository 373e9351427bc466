//! Simulated camera experiments: where a fixed camera looks from, and the
//! pixels of target points seen by it or by a camera on the robot.

use etalon::Robot;
use etalon::camera::project;
use etalon::methods::vision::{Mounting, Setup, VisionData};
use etalon::nalgebra::Vector3;
use etalon::plan::random_configurations as configurations;
use etalon::plan::tilted;
use etalon::pose::{Pose, frame_z};

/// Where a fixed camera looks at the robot from: `camera_T_0`, the camera
/// `distance` from the centre of the workspace (mean tool position over
/// random configurations), from the front, above and to the side.
pub fn camera_for<R: Robot>(robot: &R, xi_without_base: &[f64], distance: f64, rng: &mut impl rand::Rng) -> Pose {
    let prep = robot.prepare(xi_without_base);
    let configs = configurations(robot.model(), 100, rng);
    let c0 = configs.iter().map(|q| robot.pose(&prep, q).pos).sum::<Vector3<f64>>() / configs.len() as f64;
    let dir = Vector3::new(0.6, 0.5, 0.62).normalize();
    let cam = c0 + dir * distance;
    let z = (c0 - cam).normalize();
    frame_z(cam, z, 0.0).inverse()
}

/// Simulated pixels of `setup_true`'s points (a board's placed by its
/// pose in the world, or on the flange as the tool frame) for `n` poses of the true
/// robot: target poses facing the fixed camera, or camera poses looking at
/// the fixed target, reached by inverse kinematics; points behind the
/// camera, outside the image or on the target's back are dropped; poses
/// with fewer than 6 visible points are not kept. Noise `noise_px`.
pub fn simulate<R: Robot>(
    robot: &R,
    xi: &[f64],
    setup_true: &Setup,
    n: usize,
    noise_px: f64,
    rng: &mut impl rand::Rng,
) -> Result<VisionData, String> {
    let prep = robot.prepare(xi);
    let k = setup_true
        .intrinsics
        .ok_or("the simulation needs the camera's intrinsics (intrinsics: in the setup)")?;
    let points = setup_true.target_points();
    let centre = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let mut d = VisionData::default();
    let opts = etalon::ik::Options::default();
    let mut attempts = 0;
    while d.q.len() < n {
        attempts += 1;
        if attempts > 50 * n {
            return Err(format!("could only find {} of {n} poses seeing the target", d.q.len()));
        }
        // The goal pose of the end effector (measurement frame).
        let goal = match setup_true.mounting {
            Mounting::Fixed => {
                // Target 0.8 to 1.5 m in front of the camera, facing it,
                // tilted up to 40 degrees: depth and tilt variety separate
                // the focal length from the distance.
                let pos = Vector3::new(
                    rng.random_range(-0.25..0.25),
                    rng.random_range(-0.2..0.2),
                    rng.random_range(0.8..1.5),
                );
                let z = tilted(-pos.normalize(), 40f64.to_radians(), rng);
                frame_z(pos, z, rng.random_range(0.0..std::f64::consts::TAU))
                    .compose(&Pose::translation(-centre.x, -centre.y, -centre.z))
            }
            Mounting::OnRobot => {
                // Camera 0.3 to 0.6 m above the target, looking at it from
                // up to 35 degrees off the vertical.
                let pos = centre
                    + Vector3::new(
                        rng.random_range(-0.2..0.2),
                        rng.random_range(-0.2..0.2),
                        rng.random_range(0.3..0.6),
                    );
                let aim = centre + Vector3::new(rng.random_range(-0.03..0.03), rng.random_range(-0.03..0.03), 0.0);
                let z = tilted((aim - pos).normalize(), 10f64.to_radians(), rng);
                frame_z(pos, z, rng.random_range(0.0..std::f64::consts::TAU))
            }
        };
        let q0 = configurations(robot.model(), 1, rng).remove(0);
        let Ok(q) = etalon::ik::solve(robot, &prep, &goal, &q0, etalon::ik::Target::Pose, &opts) else {
            continue;
        };
        let pose = robot.pose(&prep, &q);
        let seen = observe(setup_true, &k, &points, &pose, noise_px, rng);
        if seen.len() < 6 {
            continue;
        }
        let p = d.q.len();
        d.labels.push((p + 1).to_string());
        d.q.push(q);
        for (j, uv) in seen {
            d.obs.push((p, j, uv, 0));
        }
    }
    Ok(d)
}

/// The noisy pixels of the target `points` seen at measurement pose `pose`
/// (`Setup::view`): in front of the camera, on the target's face, inside
/// the image.
fn observe(
    setup: &Setup,
    k: &[f64; 8],
    points: &[Vector3<f64>],
    pose: &Pose,
    noise_px: f64,
    rng: &mut impl rand::Rng,
) -> Vec<(usize, [f64; 2])> {
    let normal = setup.target_normal();
    let mut seen = Vec::new();
    for (j, x) in points.iter().enumerate() {
        let (pc, facing) = setup.view(pose, x, &normal);
        let Some(pr) = project(k, &pc) else { continue };
        let g = |rng: &mut dyn rand::RngCore| {
            use rand_distr::Distribution;
            rand_distr::Normal::new(0.0, noise_px.max(1e-300)).map_or(0.0, |n| n.sample(rng))
        };
        let uv = [pr.uv[0] + g(rng), pr.uv[1] + g(rng)];
        if facing > 0.0 && setup.in_image(&uv) {
            seen.push((j, uv));
        }
    }
    seen
}

/// Simulated pixels of `setup_true`'s points at the given readings of the
/// true robot (a plan's, `etalon plan --method vision`), noise `noise_px`;
/// a configuration that sees fewer than 6 points is left out, and its
/// index (0-based) returned. Labels are the configurations' 1-based
/// indices.
pub fn simulate_at<R: Robot>(
    robot: &R,
    xi: &[f64],
    setup_true: &Setup,
    configs: &[Vec<f64>],
    noise_px: f64,
    rng: &mut impl rand::Rng,
) -> Result<(VisionData, Vec<usize>), String> {
    let prep = robot.prepare(xi);
    let k = setup_true
        .intrinsics
        .ok_or("the simulation needs the camera's intrinsics (intrinsics: in the setup)")?;
    let points = setup_true.target_points();
    let mut d = VisionData::default();
    let mut left_out = Vec::new();
    for (i, q) in configs.iter().enumerate() {
        let seen = observe(setup_true, &k, &points, &robot.pose(&prep, q), noise_px, rng);
        if seen.len() < 6 {
            left_out.push(i);
            continue;
        }
        let p = d.q.len();
        d.labels.push((i + 1).to_string());
        d.q.push(q.clone());
        for (j, uv) in seen {
            d.obs.push((p, j, uv, 0));
        }
    }
    Ok((d, left_out))
}
