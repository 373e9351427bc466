//! The default demonstration: perturbed bundled robots, simulated
//! measurements by a tracker 2 m away, calibration by every available
//! method, and the result against the truth.

/// Why a demo scenario cannot run: its calibration failed, or the scenario
/// itself cannot be set up (an unknown robot, a simulation that found no
/// configurations).
#[derive(Clone, Debug, PartialEq)]
pub enum DemoError {
    /// The calibration failed.
    Calibration(CalibrationError),
    /// The scenario cannot be set up.
    Setup(String),
}

impl std::fmt::Display for DemoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DemoError::Calibration(e) => e.fmt(f),
            DemoError::Setup(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for DemoError {}

impl From<CalibrationError> for DemoError {
    fn from(e: CalibrationError) -> Self {
        DemoError::Calibration(e)
    }
}

use std::time::{Duration, Instant};

use rand::SeedableRng;

use etalon::calibrate::{Calibration, CalibrationError, Settings};
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::methods::classical::{self, Classical, ClassicalFit};
use etalon::methods::constrained::{BallDistance, GroupFit};
use etalon::methods::vision::VisionFit;
use etalon::model::{Model, ParamKind, ParamRef};
use etalon::{Chain, Robot};

use crate as simulate;
use crate::ErrorLevels;

/// One simulated experiment.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Bundled robot name.
    pub robot: &'static str,
    /// Measurement method.
    pub method: Method,
    /// Poses fitted.
    pub poses: usize,
    /// Noise (m, rad).
    pub noise: Sigmas,
    /// Distance of the tracker from the robot (m).
    pub distance: f64,
    /// Geometric errors of the true robot.
    pub errors: ErrorLevels,
    /// Where the measured target sits on the flange (tool d and r, m):
    /// a target off the wrist centre is what makes the wrist visible.
    pub target: (f64, f64),
}

impl Scenario {
    /// The reference setup: 50 poses, 0.05 mm and 0.01 degree noise,
    /// tracker 2 m away and rotated, ~1 mm and ~0.1 degree errors.
    pub fn standard(robot: &'static str, method: Method) -> Scenario {
        Scenario {
            robot,
            method,
            poses: 50,
            noise: Sigmas {
                pos: 0.05e-3,
                rot: 0.01f64.to_radians(),
            },
            distance: 2.0,
            errors: ErrorLevels::default(),
            target: (0.05, 0.1),
        }
    }
}

/// What an experiment gave.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The experiment.
    pub scenario: Scenario,
    /// The true robot (in the tracker frame).
    pub truth: Model,
    /// The calibration.
    pub calibration: Calibration<ClassicalFit>,
    /// The truth in the identifiable parameters: the same fit on noise-free
    /// measurements of the same poses on the same identifiable set, with the
    /// dropped parameters where the estimate holds them (what it aims at).
    pub truth_identifiable: Vec<f64>,
    /// Held-out position errors against the truth (noise-free), metres:
    /// (registered nominal RMS, calibrated RMS, calibrated max).
    pub holdout_truth: (f64, f64, f64),
    /// Wall time of the calibration.
    pub time: Duration,
    /// The fitted measurements.
    pub observations: etalon::data::Observations,
    /// Held-out configurations and their true positions.
    pub test: (Vec<Vec<f64>>, Vec<etalon::nalgebra::Vector3<f64>>),
}

impl Outcome {
    /// `(d^2, unknowns)`: the squared Mahalanobis distance of the estimate
    /// from the identifiable truth under the reported covariance.
    pub fn chi_square(&self) -> Option<(f64, usize)> {
        chi_square(
            self.calibration.covariance.as_ref()?,
            self.calibration.xi(),
            &self.truth_identifiable,
        )
    }

    /// Held-out position (RMS, max) against the truth of a parameter vector.
    pub fn holdout_errors(&self, xi: &[f64]) -> (f64, f64) {
        let robot = Chain::new(self.calibration.model.clone());
        truth_errors(&robot, xi, &self.test.0, &self.test.1)
    }
}

/// Position RMS and max of `xi` against true positions.
fn truth_errors(
    robot: &Chain,
    xi: &[f64],
    configs: &[Vec<f64>],
    truth: &[etalon::nalgebra::Vector3<f64>],
) -> (f64, f64) {
    let prep = robot.prepare(xi);
    let e: Vec<f64> = configs
        .iter()
        .zip(truth)
        .map(|(q, t)| (robot.pose(&prep, q).pos - t).norm())
        .collect();
    let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
    (rms, e.iter().cloned().fold(0.0, f64::max))
}

/// Runs one experiment with seed `seed`.
pub fn run(s: &Scenario, seed: u64) -> Result<Outcome, DemoError> {
    let yaml =
        etalon_robots::yaml(s.robot).ok_or_else(|| DemoError::Setup(format!("no bundled robot `{}`", s.robot)))?;
    let mut nominal = Model::from_yaml_str(yaml, s.robot).map_err(|e| DemoError::Setup(e.to_string()))?;
    // The target's nominal place on the flange is part of the robot file.
    for p in nominal.params.iter_mut() {
        match p.at {
            ParamRef::Tool(ParamKind::D) => p.nominal += s.target.0,
            ParamRef::Tool(ParamKind::R) => p.nominal += s.target.1,
            _ => {}
        }
    }
    nominal.tool.d += s.target.0;
    nominal.tool.r += s.target.1;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let orientation = s.method == Method::Pose;
    let simulate::Experiment { truth, configs, obs } =
        simulate::experiment(&nominal, &s.errors, s.distance, s.poses, orientation, s.noise, &mut rng);
    let truth_chain = Chain::new(truth.clone());
    let robot = Chain::new(nominal);
    let settings = Settings::default();
    let options = Classical {
        orientation,
        ..Classical::pose()
    };
    let t0 = Instant::now();
    let cal = classical::calibrate(&robot, &obs, &options, &settings)?;
    let time = t0.elapsed();
    // The identifiable form of the truth.
    let exact = simulate::measure(
        &truth_chain,
        &truth.xi(),
        &configs,
        orientation,
        Sigmas { pos: 0.0, rot: 0.0 },
        &mut rng,
    );
    let (truth_identifiable, _) = classical::refit(
        &robot,
        &exact,
        cal.xi(),
        &cal.identified,
        &classical::FitSpec {
            orientation,
            sigmas: cal.weights,
            loss: etalon::solve::Loss::Squared,
            options: settings.solver,
        },
    );
    let test = simulate::random_configurations(robot.model(), 200, &mut rng);
    let prep = truth_chain.prepare(&truth.xi());
    let truth_pos: Vec<_> = test.iter().map(|q| truth_chain.pose(&prep, q).pos).collect();
    let (before, _) = truth_errors(&robot, cal.xi_start(), &test, &truth_pos);
    let (after, after_max) = truth_errors(&robot, cal.xi(), &test, &truth_pos);
    Ok(Outcome {
        scenario: s.clone(),
        truth,
        calibration: cal,
        truth_identifiable,
        holdout_truth: (before, after, after_max),
        time,
        observations: obs,
        test: (test, truth_pos),
    })
}

/// The experiments of `etalon demo`.
pub fn scenarios() -> Vec<Scenario> {
    vec![
        Scenario::standard("puma560", Method::Position),
        Scenario::standard("puma560", Method::Pose),
        Scenario::standard("panda", Method::Pose),
        Scenario::standard("stanford", Method::Position),
    ]
}

/// (estimate - truth) / std of every identified parameter, with its name.
pub fn z_scores(o: &Outcome) -> Vec<(String, f64)> {
    let cal = &o.calibration;
    z_of(
        &cal.names,
        &cal.estimate,
        &o.truth_identifiable,
        &cal.std,
        cal.identified.iter().copied(),
    )
}

/// Largest |estimate - truth| / std over the identified parameters.
pub fn worst_z(o: &Outcome) -> (f64, String) {
    worst(&z_scores(o))
}

/// The largest |z| of a list of `(name, z)` and its name.
pub fn worst(zs: &[(String, f64)]) -> (f64, String) {
    zs.iter()
        .map(|(n, z)| (z.abs(), n.clone()))
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a })
}

/// A grouped experiment (ball, plane, self-calibration) and its result.
#[derive(Clone, Debug)]
pub struct GroupOutcome {
    /// Robot and method.
    pub robot: &'static str,
    /// The method.
    pub method: Method,
    /// Configurations used.
    pub rows: usize,
    /// The calibration.
    pub calibration: Calibration<GroupFit>,
    /// Held-out position error (RMS, m) against the truth of the nominal
    /// and the calibrated robot, on what the method can see: the gauge
    /// parameters take the truth's values and the rigid placement is aligned.
    pub holdout: (f64, f64),
    /// Wall time of the calibration.
    pub time: Duration,
    /// The true parameter vector.
    pub truth: Vec<f64>,
    /// The truth `[xi | extras]` in the identified unknowns: the same fit
    /// on a noise-free copy of the data.
    pub truth_identifiable: Vec<f64>,
    /// The known distance given between the centres of the first two balls
    /// (m), where one was.
    pub reference_distance: Option<f64>,
}

impl GroupOutcome {
    /// `(name, (estimate - truth) / std)` of every identified robot
    /// parameter, the truth taken in identifiable form (see
    /// [`GroupOutcome::truth_identifiable`]).
    pub fn z_scores(&self) -> Vec<(String, f64)> {
        let cal = &self.calibration;
        z_of(&cal.names, &cal.estimate, &self.truth_identifiable, &cal.std, 0..cal.p)
    }

    /// `(d^2, unknowns)`: the squared Mahalanobis distance of the estimate
    /// from the truth over all identified unknowns under the reported
    /// covariance, chi-square with `unknowns` degrees of freedom when that
    /// covariance is right.
    pub fn chi_square(&self) -> Option<(f64, usize)> {
        chi_square(
            self.calibration.covariance.as_ref()?,
            &self.calibration.estimate,
            &self.truth_identifiable,
        )
    }
}

/// `(name, (estimate - truth) / std)` of the unknowns `ks` that have a std.
fn z_of(
    names: &[String],
    estimate: &[f64],
    truth: &[f64],
    std: &[Option<f64>],
    ks: impl IntoIterator<Item = usize>,
) -> Vec<(String, f64)> {
    ks.into_iter()
        .filter_map(|k| std[k].map(|sd| (names[k].clone(), (estimate[k] - truth[k]) / sd)))
        .collect()
}

fn chi_square(cov: &etalon::solve::Covariance, estimate: &[f64], truth: &[f64]) -> Option<(f64, usize)> {
    let delta: Vec<f64> = estimate.iter().zip(truth).map(|(a, b)| a - b).collect();
    Some((cov.mahalanobis_sq(&delta)?, cov.index.len()))
}

/// The truth in the unknowns a grouped calibration identifies: the same
/// fit (same unknowns, dropped parameters held where the estimate holds
/// them, same weights) on noise-free data of the same configurations, moved
/// by inverse kinematics on the true robot onto the true seats (ball
/// centres, planes; for the same pose the first member's pose). Exact
/// also where a dropped parameter is absorbed other than as a sum (a tool
/// tilt becomes a joint offset through the stylus' lever), which a
/// first-order mapping gets wrong by more than the noise-limited spread.
fn grouped_truth_identifiable(
    robot: &Chain,
    truth: &Chain,
    data: &etalon::data::Groups,
    seats: &[simulate::Seat],
    cal: &Calibration<GroupFit>,
    distance: Vec<(usize, usize, f64, Option<f64>)>,
) -> Result<Vec<f64>, DemoError> {
    use etalon::methods::constrained::{Constraint, GroupProblem};
    let prep = truth.prepare(&truth.model().xi());
    let target = match cal.extra.constraint {
        Constraint::Same { orientation: true } => etalon::ik::Target::Pose,
        _ => etalon::ik::Target::Position,
    };
    // The copies are micrometres from their start: little damping, and
    // enough iterations for a start near a singular wrist.
    let ik = etalon::ik::Options {
        position_tolerance: 1e-12,
        orientation_tolerance: 1e-12,
        damping: 1e-6,
        max_iterations: 1000,
        ..Default::default()
    };
    let mut exact = data.clone();
    for g in 0..data.n_groups() {
        let members = data.members(g);
        let tips: Vec<etalon::pose::Pose> = members.iter().map(|&i| truth.pose(&prep, &data.q[i])).collect();
        for (&i, tip) in members.iter().zip(&tips) {
            let goal = match seats.get(g) {
                Some(simulate::Seat::Ball(c)) => etalon::pose::Pose::from_parts(tip.rot, *c),
                Some(simulate::Seat::Plane { point, normal }) => {
                    etalon::pose::Pose::from_parts(tip.rot, tip.pos - normal * normal.dot(&(tip.pos - point)))
                }
                None => tips[0],
            };
            exact.q[i] = etalon::ik::solve(truth, &prep, &goal, &data.q[i], target, &ik)
                .map_err(|e| DemoError::Setup(format!("noise-free copy of configuration {}: {e}", i + 1)))?;
        }
    }
    let mut pr = GroupProblem::new(
        robot,
        &exact,
        cal.extra.constraint,
        cal.identified.clone(),
        cal.estimate.clone(),
        cal.extra.plane_frames.clone(),
        cal.weights,
    );
    pr.distance = distance;
    let sol = etalon::solve::levenberg_marquardt(&pr, &pr.x0(), etalon::solve::Loss::Squared, &Default::default());
    Ok(pr.combined(&sol.x))
}

/// The robot file of a grouped experiment: a bundled robot with a stylus
/// 50 mm sideways and 100 mm out of the flange (what makes the wrist
/// visible to contacts) and a known link length as the length reference.
pub fn grouped_model(robot: &str) -> Result<Model, DemoError> {
    let yaml = etalon_robots::yaml(robot).ok_or_else(|| DemoError::Setup(format!("no bundled robot `{robot}`")))?;
    let base = Model::from_yaml_str(yaml, robot).map_err(|e| DemoError::Setup(e.to_string()))?;
    let reference = etalon::methods::constrained::longest_joint_length(&base)
        .map(|k| base.free_names()[k].clone())
        .ok_or_else(|| DemoError::Setup("no link length to serve as the length reference".into()))?;
    let mut text: String = yaml
        .lines()
        .filter(|l| !l.starts_with("tool:"))
        .map(|l| format!("{l}\n"))
        .collect();
    text.push_str(&format!(
        "tool: {{ d: 0.05, r: {} }}\nfixed: [{reference}]\n",
        0.1 + base.tool.r
    ));
    Model::from_yaml_str(&text, robot).map_err(|e| DemoError::Setup(e.to_string()))
}

/// Runs a grouped experiment: 4 balls x 15 configurations, 4 planes x 25,
/// or 25 poses x 3 configurations; 0.01 mm play (and 0.002 degree for the
/// same pose); ~1 mm / ~0.1 degree errors.
pub fn run_grouped(robot: &'static str, method: Method, seed: u64) -> Result<GroupOutcome, DemoError> {
    run_grouped_with(robot, method, seed, grouped_model(robot)?, false)
}

/// Ball calibration whose length reference is the known distance between
/// the first two balls' centres (the robot file fixes no length).
pub fn run_ball_distance(robot: &'static str, seed: u64) -> Result<GroupOutcome, DemoError> {
    let mut nominal = grouped_model(robot)?;
    for p in nominal.params.iter_mut() {
        p.fixed = false;
    }
    run_grouped_with(robot, Method::Ball, seed, nominal, true)
}

fn run_grouped_with(
    robot: &'static str,
    method: Method,
    seed: u64,
    nominal: Model,
    ball_distance: bool,
) -> Result<GroupOutcome, DemoError> {
    use etalon::methods::constrained::{self, Constraint};
    let constraint = method
        .constraint()
        .ok_or_else(|| DemoError::Setup(format!("{method} is not a grouped method")))?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let truth_model = simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng);
    let truth = Chain::new(truth_model.clone());
    let xi_true = truth_model.xi();
    let play = 0.01e-3;
    let (groups, per_group) = match constraint {
        Constraint::Ball => (4, 15),
        Constraint::Plane => (4, 25),
        Constraint::Same { .. } => (25, 3),
    };
    let noise = Sigmas {
        pos: play,
        rot: 0.002f64.to_radians(),
    };
    let (data, seats) = simulate::grouped(&truth, &xi_true, constraint, groups, per_group, noise, &mut rng)
        .map_err(DemoError::Setup)?;
    let robot_chain = Chain::new(nominal.clone());
    let mut ball = None;
    let mut distance = Vec::new();
    if ball_distance {
        // The distance between the true centres of the first two balls.
        let d = match (seats[0], seats[1]) {
            (simulate::Seat::Ball(a), simulate::Seat::Ball(b)) => (a - b).norm(),
            _ => return Err(DemoError::Setup("ball seats expected".into())),
        };
        ball = Some(BallDistance {
            a: data.labels[0].clone(),
            b: data.labels[1].clone(),
            distance: d,
            sigma: None,
        });
        distance.push((0, 1, d, None));
    }
    let t0 = Instant::now();
    let cal = constrained::calibrate(&robot_chain, &data, constraint, ball.as_slice(), &Settings::default())?;
    let time = t0.elapsed();
    let gauge = constrained::gauge_parameters(&nominal, constraint);
    let seen = |xi: &[f64]| {
        let mut v = xi.to_vec();
        for &k in &gauge {
            v[k] = xi_true[k];
        }
        v
    };
    let test = simulate::random_configurations(&nominal, 200, &mut rng);
    let aligned = |xi: &[f64]| {
        let (pm, pt) = (robot_chain.prepare(xi), truth.prepare(&xi_true));
        let a: Vec<_> = test.iter().map(|q| robot_chain.pose(&pm, q).pos).collect();
        let b: Vec<_> = test.iter().map(|q| truth.pose(&pt, q).pos).collect();
        let t = etalon::methods::classical::register(&a, &b).unwrap_or_default();
        (a.iter()
            .zip(&b)
            .map(|(p, q)| (t.transform_point(p) - q).norm_squared())
            .sum::<f64>()
            / a.len() as f64)
            .sqrt()
    };
    let holdout = (aligned(&seen(&nominal.xi())), aligned(&seen(&cal.estimate[..cal.p])));
    let reference_distance = distance.first().map(|d| d.2);
    let truth_identifiable = grouped_truth_identifiable(&robot_chain, &truth, &data, &seats, &cal, distance)?;
    Ok(GroupOutcome {
        robot,
        method,
        rows: data.len(),
        calibration: cal,
        holdout,
        time,
        truth: xi_true,
        truth_identifiable,
        reference_distance,
    })
}

/// The grouped experiments of `etalon demo`.
pub fn grouped_scenarios() -> Vec<(&'static str, Method)> {
    vec![
        ("puma560", Method::Ball),
        ("puma560", Method::Plane),
        ("puma560", Method::SelfPose),
        ("panda", Method::SelfPose),
    ]
}

/// True intrinsics of the simulated camera (1280 x 1024 pixels).
pub const VISION_TRUE_K: [f64; 8] = [1000.0, 1000.0, 640.0, 512.0, -0.1, 0.02, 0.0005, -0.0005];
/// The rough guess the calibration starts from (4 % off, no distortion).
pub const VISION_GUESS_K: [f64; 8] = [1040.0, 965.0, 655.0, 500.0, 0.0, 0.0, 0.0, 0.0];

/// A vision experiment and its result.
#[derive(Clone, Debug)]
pub struct VisionOutcome {
    /// The calibration.
    pub calibration: Calibration<VisionFit>,
    /// Poses and observed pixels.
    pub poses: usize,
    /// Observed pixels.
    pub pixels: usize,
    /// Held-out error (RMS, m) of the target points in the camera frame,
    /// model against truth, on 30 further poses drawn like the measured
    /// ones, for the nominal robot with the guessed camera and target and
    /// for the calibrated ones.
    pub holdout: (f64, f64),
    /// The same for the robot-only fit with camera and target known.
    pub known_camera_holdout: f64,
    /// Wall time of the calibration.
    pub time: Duration,
    /// The truth `[xi | intrinsics | points]` in the identified unknowns:
    /// the same fit (same unknowns and weight, the held ones where the
    /// estimate holds them) on the true pixels of the same observations.
    pub truth_identifiable: Vec<f64>,
}

impl VisionOutcome {
    /// `(name, (estimate - truth) / std)` of every identified unknown (robot,
    /// intrinsics, target points).
    pub fn z_scores(&self) -> Vec<(String, f64)> {
        let cal = &self.calibration;
        z_of(
            &cal.names,
            &cal.estimate,
            &self.truth_identifiable,
            &cal.std,
            0..cal.names.len(),
        )
    }

    /// `(d^2, unknowns)`: the squared Mahalanobis distance of the estimate
    /// from the truth over all identified unknowns under the reported
    /// covariance, chi-square with `unknowns` degrees of freedom when that
    /// covariance is right.
    pub fn chi_square(&self) -> Option<(f64, usize)> {
        chi_square(
            self.calibration.covariance.as_ref()?,
            &self.calibration.estimate,
            &self.truth_identifiable,
        )
    }
}

/// A flat grid of 7 x 5 target points, `pitch` apart.
fn target_grid(centre: etalon::nalgebra::Vector3<f64>, pitch: f64) -> Vec<etalon::nalgebra::Vector3<f64>> {
    (0..7)
        .flat_map(|i| {
            (0..5).map(move |j| {
                centre + etalon::nalgebra::Vector3::new((i as f64 - 3.0) * pitch, (j as f64 - 2.0) * pitch, 0.0)
            })
        })
        .collect()
}

/// Runs a vision experiment: ~1 mm / ~0.1 degree robot errors, a camera
/// 1.2 m away (fixed) or on the flange, a 7 x 5 grid (50 mm pitch on the
/// tool, 30 mm fixed in front of the robot) with 0.5 mm flatness errors, 30
/// poses, `noise_px` pixel noise.
pub fn run_vision(
    robot: &'static str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    noise_px: f64,
) -> Result<VisionOutcome, DemoError> {
    use etalon::methods::vision::{self, Mounting, Setup};
    use etalon::nalgebra::Vector3;
    use rand::Rng;
    let nominal = grouped_model(robot)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut truth_model = simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng);
    let robot_chain = Chain::new(nominal.clone());
    let centre = match mounting {
        Mounting::Fixed => Vector3::zeros(),
        Mounting::OnRobot => {
            let prep = robot_chain.prepare(&nominal.xi());
            let configs = simulate::random_configurations(&nominal, 100, &mut rng);
            let c = configs
                .iter()
                .map(|q| robot_chain.pose(&prep, q).pos)
                .sum::<Vector3<f64>>()
                / 100.0;
            // Horizontal, in front of the robot below its mean height.
            Vector3::new(0.45, 0.0, c.z - 0.25)
        }
    };
    if mounting == Mounting::Fixed {
        let cam = crate::vision::camera_for(&robot_chain, &nominal.xi(), 1.2, &mut rng);
        truth_model.set_frame(etalon::model::ParamRef::Base, cam.to_khalil());
    }
    let truth = Chain::new(truth_model.clone());
    let flat = target_grid(centre, if mounting == Mounting::Fixed { 0.05 } else { 0.03 });
    let setup_true = Setup {
        image: (1280.0, 1024.0),
        intrinsics: VISION_TRUE_K,
        mounting,
        points: flat
            .iter()
            .map(|p| p + Vector3::new(0.0, 0.0, rng.random_range(-5e-4..5e-4)))
            .collect(),
        fixed: Vec::new(),
    };
    let data = crate::vision::simulate(&truth, &truth_model.xi(), &setup_true, 30, noise_px, &mut rng)
        .map_err(DemoError::Setup)?;
    let guess = Setup {
        intrinsics: VISION_GUESS_K,
        points: flat,
        ..setup_true.clone()
    };
    let t0 = Instant::now();
    let cal = vision::calibrate(&robot_chain, &data, &guess, &Settings::default())?;
    let time = t0.elapsed();
    let known = Setup {
        fixed: vec!["intrinsics".into(), "distortion".into(), "points".into()],
        ..setup_true.clone()
    };
    let oracle = vision::calibrate(&robot_chain, &data, &known, &Settings::default())?;
    let held_poses = crate::vision::simulate(&truth, &truth_model.xi(), &setup_true, 30, 0.0, &mut rng)
        .map_err(DemoError::Setup)?
        .q;
    let p = cal.p;
    let held_out = |estimate: &[f64]| {
        let pts: Vec<Vector3<f64>> = (0..setup_true.points.len())
            .map(|j| {
                Vector3::new(
                    estimate[p + 8 + 3 * j],
                    estimate[p + 9 + 3 * j],
                    estimate[p + 10 + 3 * j],
                )
            })
            .collect();
        let (pm, pt) = (robot_chain.prepare(&estimate[..p]), truth.prepare(&truth_model.xi()));
        let (mut sum, mut count) = (0.0, 0.0);
        for q in &held_poses {
            let (tm, tt) = (robot_chain.pose(&pm, q), truth.pose(&pt, q));
            for (xm, xt) in pts.iter().zip(&setup_true.points) {
                let (a, b) = match mounting {
                    Mounting::Fixed => (tm.transform_point(xm), tt.transform_point(xt)),
                    Mounting::OnRobot => (tm.inverse().transform_point(xm), tt.inverse().transform_point(xt)),
                };
                sum += (a - b).norm_squared();
                count += 1.0;
            }
        }
        (sum / count).sqrt()
    };
    let holdout = (held_out(&cal.start), held_out(&cal.estimate));
    let known_camera_holdout = held_out(&oracle.estimate);
    // The true pixels of the same observations: each residual of the truth
    // is (observed - true) / sigma.
    let truth_full: Vec<f64> = truth_model
        .xi()
        .into_iter()
        .chain(VISION_TRUE_K)
        .chain(setup_true.points.iter().flat_map(|x| [x.x, x.y, x.z]))
        .collect();
    let mut exact = data.clone();
    let unit = vision::VisionProblem {
        robot: &robot_chain,
        data: &data,
        mounting,
        active: Vec::new(),
        full: truth_full,
        sigma: 1.0,
    };
    let mut r = vec![0.0; etalon::solve::Problem::n_residuals(&unit)];
    etalon::solve::Problem::residuals(&unit, &[], &mut r);
    for (o, d) in exact.obs.iter_mut().zip(r.chunks(2)) {
        o.2 = [o.2[0] - d[0], o.2[1] - d[1]];
    }
    let refit = vision::VisionProblem {
        robot: &robot_chain,
        data: &exact,
        mounting,
        active: cal.identified.clone(),
        full: cal.estimate.clone(),
        sigma: cal.weights.pos,
    };
    let sol =
        etalon::solve::levenberg_marquardt(&refit, &refit.x0(), etalon::solve::Loss::Squared, &Default::default());
    let truth_identifiable = refit.combined(&sol.x);
    Ok(VisionOutcome {
        poses: data.q.len(),
        pixels: data.obs.len(),
        calibration: cal,
        holdout,
        known_camera_holdout,
        time,
        truth_identifiable,
    })
}
