//! The simulated experiments of `etalon demo` (and of the test suite):
//! perturbed bundled robots measured by a tracker 2 m away, by contacts,
//! dockings and cameras, calibrated by every method, each result judged
//! against its truth ([`crate::oracle`]) in its scene ([`crate::scenes`]).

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
use etalon::methods::constrained::{BallDistance, ConstrainedFit};
use etalon::methods::vision::VisionFit;
use etalon::model::{Model, ParamKind, ParamRef};
use etalon::{Chain, Robot};

use crate as simulate;
use crate::ErrorLevels;
use crate::{oracle, scenes};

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
    /// `(name, (estimate - truth) / std)` of every identified parameter,
    /// the truth taken in identifiable form.
    pub fn z_scores(&self) -> Vec<(String, f64)> {
        let cal = &self.calibration;
        oracle::z_scores(
            &cal.names,
            &cal.estimate,
            &self.truth_identifiable,
            &cal.std,
            cal.identified.iter().copied(),
        )
    }

    /// `(d^2, unknowns)`: the squared Mahalanobis distance of the estimate
    /// from the identifiable truth under the reported covariance.
    pub fn chi_square(&self) -> Option<(f64, usize)> {
        oracle::chi_square(
            self.calibration.covariance.as_ref()?,
            self.calibration.xi(),
            &self.truth_identifiable,
        )
    }

    /// Held-out position (RMS, max) against the truth of a parameter vector.
    pub fn holdout_errors(&self, xi: &[f64]) -> (f64, f64) {
        let robot = Chain::new(self.calibration.model.clone());
        oracle::position_errors(&robot, xi, &self.test.0, &self.test.1)
    }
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
    let truth_identifiable = oracle::classical_truth(&robot, &truth_chain, &configs, orientation, &cal);
    let test = simulate::random_configurations(robot.model(), 200, &mut rng);
    let prep = truth_chain.prepare(&truth.xi());
    let truth_pos: Vec<_> = test.iter().map(|q| truth_chain.pose(&prep, q).pos).collect();
    let (before, _) = oracle::position_errors(&robot, cal.xi_start(), &test, &truth_pos);
    let (after, after_max) = oracle::position_errors(&robot, cal.xi(), &test, &truth_pos);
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

/// A grouped experiment (ball, plane, self-calibration) and its result.
#[derive(Clone, Debug)]
pub struct ConstrainedOutcome {
    /// Robot and method.
    pub robot: &'static str,
    /// The method.
    pub method: Method,
    /// Configurations used.
    pub rows: usize,
    /// The calibration.
    pub calibration: Calibration<ConstrainedFit>,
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

impl ConstrainedOutcome {
    /// `(name, (estimate - truth) / std)` of every identified robot
    /// parameter, the truth taken in identifiable form (see
    /// [`ConstrainedOutcome::truth_identifiable`]).
    pub fn z_scores(&self) -> Vec<(String, f64)> {
        let cal = &self.calibration;
        oracle::z_scores(&cal.names, &cal.estimate, &self.truth_identifiable, &cal.std, 0..cal.p)
    }

    /// `(d^2, unknowns)`: the squared Mahalanobis distance of the estimate
    /// from the truth over all identified unknowns under the reported
    /// covariance, chi-square with `unknowns` degrees of freedom when that
    /// covariance is right.
    pub fn chi_square(&self) -> Option<(f64, usize)> {
        oracle::chi_square(
            self.calibration.covariance.as_ref()?,
            &self.calibration.estimate,
            &self.truth_identifiable,
        )
    }
}

/// Runs a grouped experiment: 4 balls x 15 configurations, 4 planes x 25,
/// or 25 poses x 3 configurations; 0.01 mm play (and 0.002 degree for the
/// same pose); ~1 mm / ~0.1 degree errors.
pub fn run_constrained(robot: &'static str, method: Method, seed: u64) -> Result<ConstrainedOutcome, DemoError> {
    run_constrained_with(
        robot,
        method,
        seed,
        scenes::stylus_model(robot).map_err(DemoError::Setup)?,
        false,
    )
}

/// Ball calibration whose length reference is the known distance between
/// the first two balls' centres (the robot file fixes no length).
pub fn run_ball_distance(robot: &'static str, seed: u64) -> Result<ConstrainedOutcome, DemoError> {
    let mut nominal = scenes::stylus_model(robot).map_err(DemoError::Setup)?;
    for p in nominal.params.iter_mut() {
        p.fixed = false;
    }
    run_constrained_with(robot, Method::Ball, seed, nominal, true)
}

fn run_constrained_with(
    robot: &'static str,
    method: Method,
    seed: u64,
    nominal: Model,
    ball_distance: bool,
) -> Result<ConstrainedOutcome, DemoError> {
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
    let truth_identifiable =
        oracle::constrained_truth(&robot_chain, &truth, &data, &seats, &cal, distance).map_err(DemoError::Setup)?;
    Ok(ConstrainedOutcome {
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
pub fn constrained_scenarios() -> Vec<(&'static str, Method)> {
    vec![
        ("puma560", Method::Ball),
        ("puma560", Method::Plane),
        ("puma560", Method::SelfPose),
        ("panda", Method::SelfPose),
    ]
}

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
        oracle::z_scores(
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
        oracle::chi_square(
            self.calibration.covariance.as_ref()?,
            &self.calibration.estimate,
            &self.truth_identifiable,
        )
    }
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
    let nominal = scenes::stylus_model_in(robot, form).map_err(DemoError::Setup)?;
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
    let flat = scenes::target_grid(centre, if mounting == Mounting::Fixed { 0.05 } else { 0.03 });
    let setup_true = Setup {
        image: (1280.0, 1024.0),
        intrinsics: Some(scenes::VISION_TRUE_K),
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
        intrinsics: Some(scenes::VISION_GUESS_K),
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
    run_board_case(robot, mounting, seed, noise_px, guess, &scenes::BoardCase::default())
}

/// [`run_board`] with the variations of `case`.
pub fn run_board_case(
    robot: &'static str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    noise_px: f64,
    guess: bool,
    case: &scenes::BoardCase,
) -> Result<BoardOutcome, DemoError> {
    use etalon::methods::vision::{self, Mounting};
    let (scene, mut rng) = scenes::board_scene(robot, mounting, seed, guess, case).map_err(DemoError::Setup)?;
    let scenes::BoardScene {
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
    let truth_identifiable =
        oracle::vision_truth(&robot_chain, truth_model, setup_true, &data, &cal).map_err(DemoError::Setup)?;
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
