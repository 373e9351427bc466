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

use etalon::model::FrameRef;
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
    /// The issue's reference setup: 50 poses, 0.05 mm and 0.01 degree noise,
    /// tracker 2 m away and rotated, ~1 mm and ~0.1 degree errors.
    pub fn standard(robot: &'static str, method: Method) -> Scenario {
        Scenario {
            robot,
            method,
            poses: 50,
            noise: etalon::defaults::tracker_noise(),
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
    // Along the flange's x and z: d and r in Khalil's form, x and z in the other.
    let (along_x, along_z) = match nominal.tool.form {
        etalon::model::FrameForm::Khalil => (ParamKind::D, ParamKind::R),
        etalon::model::FrameForm::XyzRpy => (ParamKind::X, ParamKind::Z),
    };
    for p in nominal.params.iter_mut() {
        if p.at == ParamRef::Tool(along_x) {
            p.nominal += s.target.0;
        } else if p.at == ParamRef::Tool(along_z) {
            p.nominal += s.target.1;
        }
    }
    for (k, add) in [(along_x, s.target.0), (along_z, s.target.1)] {
        let at = ParamRef::Tool(k);
        nominal.set_value(at, nominal.value(at) + add);
    }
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
    grouped_model_in(robot, etalon::model::FrameForm::XyzRpy)
}

/// [`grouped_model`] with the stylus written in `form` (`x: 0.05, z: ..` or
/// Khalil's `d: 0.05, r: ..`, the same transform).
pub fn grouped_model_in(robot: &str, form: etalon::model::FrameForm) -> Result<Model, DemoError> {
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
    let keys = match form {
        etalon::model::FrameForm::XyzRpy => ("x", "z"),
        etalon::model::FrameForm::Khalil => ("d", "r"),
    };
    text.push_str(&format!(
        "tool: {{ {}: 0.05, {}: {} }}\nfixed: [{reference}]\n",
        keys.0,
        keys.1,
        0.1 + etalon::Pose::of_frame6(&base.tool).pos.z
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
    let play = etalon::defaults::CONTACT_PLAY;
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
    run_vision_in(robot, mounting, seed, noise_px, etalon::model::FrameForm::XyzRpy)
}

/// [`run_vision`] with the robot file's tool written in `form`: Khalil's
/// puts a camera looking along the flange axis at its singularity.
pub fn run_vision_in(
    robot: &'static str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    noise_px: f64,
    form: etalon::model::FrameForm,
) -> Result<VisionOutcome, DemoError> {
    use etalon::methods::vision::{Mounting, Setup};
    use etalon::nalgebra::Vector3;
    use rand::Rng;
    let nominal = grouped_model_in(robot, form)?;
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
        etalon::frames::set_pose(&mut truth_model, etalon::model::FrameRef::Base, &cam);
    }
    let truth = Chain::new(truth_model.clone());
    let flat = target_grid(centre, if mounting == Mounting::Fixed { 0.05 } else { 0.03 });
    let setup_true = Setup {
        image: (1280.0, 1024.0),
        intrinsics: Some(VISION_TRUE_K),
        mounting,
        points: flat
            .iter()
            .map(|p| p + Vector3::new(0.0, 0.0, rng.random_range(-5e-4..5e-4)))
            .collect(),
        board: None,
        fixed: Vec::new(),
    };
    let data = crate::vision::simulate(&truth, &truth_model.xi(), &setup_true, 30, noise_px, &mut rng)
        .map_err(DemoError::Setup)?;
    let guess = Setup {
        intrinsics: Some(VISION_GUESS_K),
        points: flat,
        ..setup_true.clone()
    };
    let known = Setup {
        fixed: vec!["intrinsics".into(), "distortion".into(), "points".into()],
        ..setup_true.clone()
    };
    evaluate_vision(&nominal, &truth_model, &setup_true, &guess, &known, data, &mut rng)
}

/// A rigid-board experiment and its result.
#[derive(Clone, Debug)]
pub struct BoardOutcome {
    /// The vision outcome (held-out error, z-scores).
    pub vision: VisionOutcome,
    /// The closed-form start's error against the truth (before the bundle),
    /// the worse of the two frames it starts (the camera mount and the
    /// board in the world, or the board on the flange and the camera
    /// placement): position (m) and angle (rad).
    pub start_error: (f64, f64),
    /// The robot file the calibration started from.
    pub nominal: Model,
    /// The simulated robot (its tool the true mount, its base the true
    /// camera placement for a fixed camera).
    pub truth: Model,
    /// The simulated setup (true intrinsics and board pose).
    pub setup: etalon::methods::vision::Setup,
    /// The pixels.
    pub data: etalon::methods::vision::VisionData,
}

/// The pose of a rotation vector and a translation.
fn pose_rt(w: [f64; 3], t: [f64; 3]) -> etalon::Pose {
    etalon::Pose::from_parts(
        etalon::pose::exp_so3(&etalon::nalgebra::Vector3::from(w)),
        etalon::nalgebra::Vector3::from(t),
    )
}

/// `truth` moved by `mm` millimetres and `deg` degrees in random directions.
fn nudged(truth: &etalon::Pose, mm: f64, deg: f64, rng: &mut impl rand::Rng) -> etalon::Pose {
    use etalon::nalgebra::Vector3;
    let mut dir = || {
        Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize()
    };
    let (dt, dw) = (dir() * mm * 1e-3, dir() * deg.to_radians());
    etalon::Pose::from_parts(truth.rot * etalon::pose::exp_so3(&dw), truth.pos + dt)
}

/// Runs a vision experiment with a rigid 8 x 6 board of known geometry and
/// unknown pose: ~1 mm / ~0.1 degree robot errors, a fixed camera 1.2 m
/// away looking at a board on the flange (50 mm pitch), or a camera on the
/// flange looking at a board in front of the robot (30 mm pitch), 30 poses,
/// With `guess` the setup has intrinsics 4 % off without distortion, the
/// robot file the mount (camera, or board on the flange) 3 mm / 0.5 degree
/// off the truth and the setup the board's pose as far off; without it the
/// setup gives neither intrinsics nor pose and the robot file's tool is the
/// flange, so the closed forms start the fit.
pub fn run_board(
    robot: &'static str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    noise_px: f64,
    guess: bool,
) -> Result<BoardOutcome, DemoError> {
    run_board_case(robot, mounting, seed, noise_px, guess, &BoardCase::default())
}

/// Variations of [`run_board`].
#[derive(Clone, Copy, Debug)]
pub struct BoardCase {
    /// Images measured.
    pub images: usize,
    /// A camera on the robot looking along the flange axis (its mount
    /// turns only about that axis) instead of tilted off it.
    pub on_axis: bool,
    /// The form of the robot file's tool (the flange).
    pub tool_form: etalon::model::FrameForm,
}

impl Default for BoardCase {
    fn default() -> Self {
        BoardCase {
            images: 30,
            on_axis: false,
            tool_form: etalon::model::FrameForm::XyzRpy,
        }
    }
}

/// A rigid-board vision scene as [`run_board`] builds it: the robot file
/// the calibration starts from, the simulated truth, and the setups.
#[derive(Clone, Debug)]
pub struct BoardScene {
    /// The robot file (its tool the flange, or the mount's guess).
    pub nominal: Model,
    /// The simulated robot (its tool the true mount, its base the true
    /// camera placement for a fixed camera).
    pub truth: Model,
    /// The true camera and board.
    pub setup_true: etalon::methods::vision::Setup,
    /// What the calibration is told: the guesses, or neither intrinsics
    /// nor pose.
    pub setup_guess: etalon::methods::vision::Setup,
    /// The true camera and board, held (the robot-only fit).
    pub setup_known: etalon::methods::vision::Setup,
    /// The true mount (camera on the flange, or board on the flange).
    pub mount: etalon::Pose,
    /// The board's true pose in the world (a camera on the robot).
    pub board_world: Option<etalon::Pose>,
}

/// The scene of [`run_board_case`] for `seed`, and the random generator
/// that goes on to simulate its images.
pub fn board_scene(
    robot: &str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    guess: bool,
    case: &BoardCase,
) -> Result<(BoardScene, rand_chacha::ChaCha8Rng), DemoError> {
    use etalon::methods::vision::{self, Board, Mounting, Setup};
    use etalon::nalgebra::Vector3;
    let yaml = etalon_robots::yaml(robot).ok_or_else(|| DemoError::Setup(format!("no bundled robot `{robot}`")))?;
    let mut text: String = yaml
        .lines()
        .filter(|l| !l.starts_with("tool:"))
        .map(|l| format!("{l}\n"))
        .collect();
    if case.tool_form == etalon::model::FrameForm::Khalil {
        text.push_str("tool: { r: 0 }\n");
    }
    let blind = Model::from_yaml_str(&text, robot).map_err(|e| DemoError::Setup(e.to_string()))?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut truth_model = simulate::perturb(&blind, &ErrorLevels::default(), &mut rng);
    let chain = Chain::new(blind.clone());
    let (mount, board_points, board_world) = match mounting {
        Mounting::Fixed => {
            let cam = crate::vision::camera_for(&chain, &blind.xi(), 1.2, &mut rng);
            etalon::frames::set_pose(&mut truth_model, FrameRef::Base, &cam);
            // A 0.35 x 0.25 m board on a bracket, tilted on the flange.
            let on_flange =
                pose_rt([0.3, 0.2, -0.4], [0.0, 0.0, 0.06]).compose(&etalon::Pose::translation(-0.175, -0.125, 0.0));
            (on_flange, etalon::board::grid(8, 6, 0.05), None)
        }
        Mounting::OnRobot => {
            let prep = chain.prepare(&blind.xi());
            let configs = simulate::random_configurations(&blind, 100, &mut rng);
            let c = configs.iter().map(|q| chain.pose(&prep, q).pos).sum::<Vector3<f64>>() / 100.0;
            let centre = Vector3::new(0.45, 0.0, c.z - 0.35);
            // Nearly horizontal in front of the robot, turned about the vertical.
            let world =
                pose_rt([0.05, -0.04, 0.3], centre.into()).compose(&etalon::Pose::translation(-0.105, -0.075, 0.0));
            let turn = if case.on_axis {
                [0.0, 0.0, 0.6]
            } else {
                [0.35, -0.25, 0.6]
            };
            let camera = pose_rt(turn, [0.04, -0.03, 0.12]);
            (camera, etalon::board::grid(8, 6, 0.03), Some(world))
        }
    };
    etalon::frames::set_pose(&mut truth_model, FrameRef::Tool, &mount);
    let (mount_guess, board_guess) = (
        nudged(&mount, 3.0, 0.5, &mut rng),
        board_world.map(|b| nudged(&b, 3.0, 0.5, &mut rng)),
    );
    let setup_true = Setup {
        image: (1280.0, 1024.0),
        intrinsics: Some(VISION_TRUE_K),
        mounting,
        points: board_points,
        board: Some(Board {
            pose: board_world.map(|b| vision::vector_of_pose(&b)),
        }),
        fixed: Vec::new(),
    };
    let mut nominal = blind.clone();
    let pose_guess = match (guess, mounting) {
        (false, _) => None,
        (true, Mounting::Fixed) => Some(mount_guess),
        (true, Mounting::OnRobot) => {
            etalon::frames::set_pose(&mut nominal, FrameRef::Tool, &mount_guess);
            board_guess
        }
    };
    let guess_setup = Setup {
        intrinsics: guess.then_some(VISION_GUESS_K),
        board: Some(Board {
            pose: pose_guess.map(|b| vision::vector_of_pose(&b)),
        }),
        ..setup_true.clone()
    };
    let known = Setup {
        fixed: if mounting == Mounting::OnRobot {
            vec!["intrinsics".into(), "distortion".into(), "board".into()]
        } else {
            vec!["intrinsics".into(), "distortion".into()]
        },
        ..setup_true.clone()
    };
    Ok((
        BoardScene {
            nominal,
            truth: truth_model,
            setup_true,
            setup_guess: guess_setup,
            setup_known: known,
            mount,
            board_world,
        },
        rng,
    ))
}

/// [`run_board`] with the variations of `case`.
pub fn run_board_case(
    robot: &'static str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    noise_px: f64,
    guess: bool,
    case: &BoardCase,
) -> Result<BoardOutcome, DemoError> {
    use etalon::methods::vision::{self, Mounting};
    let (scene, mut rng) = board_scene(robot, mounting, seed, guess, case)?;
    let BoardScene {
        nominal,
        truth: truth_model,
        setup_true,
        setup_guess: guess_setup,
        setup_known: known,
        mount,
        board_world,
    } = scene;
    let truth = Chain::new(truth_model.clone());
    let data = crate::vision::simulate(&truth, &truth_model.xi(), &setup_true, case.images, noise_px, &mut rng)
        .map_err(DemoError::Setup)?;
    let o = evaluate_vision(
        &nominal,
        &truth_model,
        &setup_true,
        &guess_setup,
        &known,
        data.clone(),
        &mut rng,
    )?;
    // The start's frames against the truth.
    let cal = &o.calibration;
    let start = nominal.with_xi(&cal.start[..cal.p]);
    let err = |a: &etalon::Pose, b: &etalon::Pose| {
        (
            (a.pos - b.pos).norm(),
            etalon::pose::rotation_angle(&(a.rot.transpose() * b.rot)),
        )
    };
    let e1 = err(&etalon::Pose::of_frame6(&start.tool), &mount);
    let e2 = match mounting {
        Mounting::Fixed => err(
            &etalon::Pose::of_frame6(&start.base),
            &etalon::Pose::of_frame6(&truth_model.base),
        ),
        Mounting::OnRobot => {
            let b = vision::pose_of_vector(&std::array::from_fn(|i| {
                cal.start[cal.p + 8 + 3 * setup_true.points.len() + i]
            }));
            err(&b, &board_world.unwrap_or_default())
        }
    };
    Ok(BoardOutcome {
        vision: o,
        start_error: (e1.0.max(e2.0), e1.1.max(e2.1)),
        nominal,
        truth: truth_model,
        setup: setup_true,
        data,
    })
}

/// Calibrates `data` from `guess` and from `known` (camera and target as
/// simulated, held) and measures both against the truth.
fn evaluate_vision(
    nominal: &Model,
    truth_model: &Model,
    setup_true: &etalon::methods::vision::Setup,
    guess: &etalon::methods::vision::Setup,
    known: &etalon::methods::vision::Setup,
    data: etalon::methods::vision::VisionData,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<VisionOutcome, DemoError> {
    use etalon::methods::vision::{self, Mounting};
    use etalon::nalgebra::Vector3;
    let mounting = setup_true.mounting;
    let robot_chain = Chain::new(nominal.clone());
    let truth = Chain::new(truth_model.clone());
    let t0 = Instant::now();
    let cal = vision::calibrate(&robot_chain, &data, guess, &Settings::default())?;
    let time = t0.elapsed();
    let oracle = vision::calibrate(&robot_chain, &data, known, &Settings::default())?;
    let held_poses = crate::vision::simulate(&truth, &truth_model.xi(), setup_true, 30, 0.0, rng)
        .map_err(DemoError::Setup)?
        .q;
    let p = cal.p;
    let n_points = setup_true.points.len();
    let board = setup_true.board_unknowns();
    let true_points = setup_true.target_points();
    let held_out = |estimate: &[f64]| {
        let mut pts: Vec<Vector3<f64>> = (0..n_points)
            .map(|j| {
                Vector3::new(
                    estimate[p + 8 + 3 * j],
                    estimate[p + 9 + 3 * j],
                    estimate[p + 10 + 3 * j],
                )
            })
            .collect();
        if board {
            let b = vision::pose_of_vector(&std::array::from_fn(|i| estimate[p + 8 + 3 * n_points + i]));
            pts.iter_mut().for_each(|x| *x = b.transform_point(x));
        }
        let (pm, pt) = (robot_chain.prepare(&estimate[..p]), truth.prepare(&truth_model.xi()));
        let (mut sum, mut count) = (0.0, 0.0);
        for q in &held_poses {
            let (tm, tt) = (robot_chain.pose(&pm, q), truth.pose(&pt, q));
            for (xm, xt) in pts.iter().zip(&true_points) {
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
        .chain(
            setup_true
                .board
                .iter()
                .filter(|_| board)
                .flat_map(|b| b.pose.unwrap_or_default()),
        )
        .collect();
    let mut exact = data.clone();
    let unit = vision::VisionProblem {
        robot: &robot_chain,
        data: &data,
        mounting,
        active: Vec::new(),
        full: truth_full,
        sigma: 1.0,
        board_pose: board,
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
        board_pose: board,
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
