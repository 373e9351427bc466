//! The simulated robots and scenes the experiments are made in: a bundled
//! robot with a stylus and a length reference (the grouped methods and
//! vision), the camera's true and guessed intrinsics, the target grids and
//! the rigid-board scenes (a fixed camera and a board on the flange, or a
//! camera on the flange and a board in front of the robot).

use etalon::Chain;
use etalon::Robot;
use etalon::model::{FrameRef, Model};
use rand::SeedableRng;

use crate as simulate;
use crate::ErrorLevels;

/// The robot file of a constrained (or vision) experiment: a bundled robot with a stylus
/// 50 mm sideways and 100 mm out of the flange (what makes the wrist
/// visible to contacts) and a known link length as the length reference.
pub fn stylus_model(robot: &str) -> Result<Model, String> {
    stylus_model_in(robot, etalon::model::FrameForm::XyzRpy)
}

/// [`stylus_model`] with the stylus written in `form` (`x: 0.05, z: ..` or
/// Khalil's `d: 0.05, r: ..`, the same transform).
pub fn stylus_model_in(robot: &str, form: etalon::model::FrameForm) -> Result<Model, String> {
    let yaml = etalon_robots::yaml(robot).ok_or_else(|| format!("no bundled robot `{robot}`"))?;
    let base = Model::from_yaml_str(yaml, robot).map_err(|e| e.to_string())?;
    let reference = etalon::methods::constrained::longest_joint_length(&base)
        .map(|k| base.free_names()[k].clone())
        .ok_or_else(|| "no link length to serve as the length reference".to_string())?;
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
    Model::from_yaml_str(&text, robot).map_err(|e| e.to_string())
}

/// True intrinsics of the simulated camera (1280 x 1024 pixels).
pub const VISION_TRUE_K: [f64; 8] = [1000.0, 1000.0, 640.0, 512.0, -0.1, 0.02, 0.0005, -0.0005];
/// The rough guess the calibration starts from (4 % off, no distortion).
pub const VISION_GUESS_K: [f64; 8] = [1040.0, 965.0, 655.0, 500.0, 0.0, 0.0, 0.0, 0.0];

/// A flat grid of 7 x 5 target points, `pitch` apart.
pub fn target_grid(centre: etalon::nalgebra::Vector3<f64>, pitch: f64) -> Vec<etalon::nalgebra::Vector3<f64>> {
    (0..7)
        .flat_map(|i| {
            (0..5).map(move |j| {
                centre + etalon::nalgebra::Vector3::new((i as f64 - 3.0) * pitch, (j as f64 - 2.0) * pitch, 0.0)
            })
        })
        .collect()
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

/// Variations of [`run_board`](crate::demo::run_board).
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

/// A rigid-board vision scene as [`run_board`](crate::demo::run_board) builds it: the robot file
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

/// The scene of [`run_board_case`](crate::demo::run_board_case) for `seed`, and the random generator
/// that goes on to simulate its images.
pub fn board_scene(
    robot: &str,
    mounting: etalon::methods::vision::Mounting,
    seed: u64,
    guess: bool,
    case: &BoardCase,
) -> Result<(BoardScene, rand_chacha::ChaCha8Rng), String> {
    use etalon::methods::vision::{self, Board, Mounting, Setup};
    use etalon::nalgebra::Vector3;
    let yaml = etalon_robots::yaml(robot).ok_or_else(|| format!("no bundled robot `{robot}`"))?;
    let mut text: String = yaml
        .lines()
        .filter(|l| !l.starts_with("tool:"))
        .map(|l| format!("{l}\n"))
        .collect();
    if case.tool_form == etalon::model::FrameForm::Khalil {
        text.push_str("tool: { r: 0 }\n");
    }
    let blind = Model::from_yaml_str(&text, robot).map_err(|e| e.to_string())?;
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
