//! `etalon`: the command-line tool. Exit status 0 on success, 1 when a solve
//! did not converge (its report is still written, marked so), 2 for bad
//! usage or bad input.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use etalon::calibrate::{self, LossKind, Settings};
use etalon::data::{Observations, Table};
use etalon::io::write_atomic;
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::model::Unit;
use etalon::simulate::{self, ErrorLevels};
use etalon::{Chain, Model, Robot, report};
use rand::SeedableRng;
use serde_json::json;

#[derive(Parser)]
#[command(name = "etalon", version, about = "Geometric calibration of serial robots", long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Pose (and Jacobian) of the end effector for given readings.
    Fk(FkArgs),
    /// Simulate a perturbed robot measured by an instrument; write data and truth.
    Simulate(SimulateArgs),
    /// Identifiability report: what a method can identify, from data or random poses.
    Identify(IdentifyArgs),
    /// Calibrate a robot from measurements; write the calibrated robot and a report.
    Calibrate(CalibrateArgs),
    /// Simulate and calibrate bundled robots with every available method.
    Demo(DemoArgs),
}

#[derive(Args)]
struct RobotArg {
    /// Robot file (YAML), or the name of a bundled robot (puma560, panda, ...).
    #[arg(long, value_name = "R.yaml")]
    robot: String,
}

#[derive(Args)]
struct FkArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// Readings q1,q2,... in the robot file's units.
    #[arg(
        long,
        value_name = "Q1,Q2,...",
        allow_hyphen_values = true,
        conflicts_with = "q_file"
    )]
    q: Option<String>,
    /// CSV file with columns q1..qn (one configuration per row).
    #[arg(long, value_name = "readings.csv")]
    q_file: Option<PathBuf>,
    /// Also print the 6 x n joint Jacobian (rows: dx dy dz in length unit, then wx wy wz in rad, per reading unit).
    #[arg(long)]
    jacobian: bool,
    /// One JSON object per line and configuration.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct SimulateArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position, pose, vision, ball, plane, self or self-position.
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Number of poses (configurations).
    #[arg(long, default_value_t = 50)]
    poses: usize,
    /// Position noise (standard deviation per coordinate, robot file length unit); default 0.05 mm,
    /// for ball, plane and self the play of the contact, 0.01 mm.
    #[arg(long)]
    noise: Option<f64>,
    /// Orientation noise (standard deviation per component, degrees).
    #[arg(long, default_value_t = 0.01)]
    noise_rot: f64,
    /// Standard deviation of length errors of the true robot (length unit); default 1 mm.
    #[arg(long)]
    length_error: Option<f64>,
    /// Standard deviation of angle errors of the true robot (degrees).
    #[arg(long, default_value_t = 0.1)]
    angle_error: f64,
    /// Relative standard deviation of gear-ratio errors.
    #[arg(long, default_value_t = 1e-3)]
    gear_error: f64,
    /// Distance of the instrument from the robot (length unit); default 2 m. 0 keeps the world frame.
    #[arg(long)]
    distance: Option<f64>,
    /// Camera and target setup (method vision): taken as the true camera and target.
    #[arg(long, value_name = "setup.yaml")]
    setup: Option<PathBuf>,
    /// Pixel noise (method vision), standard deviation.
    #[arg(long, default_value_t = 0.2)]
    noise_px: f64,
    /// Number of balls, planes or common poses (ball, plane, self); the poses are shared among them.
    #[arg(long)]
    groups: Option<usize>,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Measurement file to write (CSV).
    #[arg(long, value_name = "data.csv")]
    out: PathBuf,
    /// True robot to write (YAML, same schema).
    #[arg(long, value_name = "true.yaml")]
    truth: Option<PathBuf>,
}

#[derive(Args)]
struct IdentifyArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position, pose, vision, ball, plane, self or self-position.
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Measurements; without them, random configurations within the joint limits.
    #[arg(long, value_name = "data.csv")]
    data: Option<PathBuf>,
    /// Number of random configurations without data.
    #[arg(long, default_value_t = 100)]
    poses: usize,
    /// Camera and target setup (method vision).
    #[arg(long, value_name = "setup.yaml")]
    setup: Option<PathBuf>,
    /// Rank threshold relative to the largest singular value.
    #[arg(long, default_value_t = 1e-8)]
    rank_tolerance: f64,
    /// Position noise of the planned measurements (position, pose: for the
    /// expected accuracy), standard deviation per coordinate in the robot
    /// file's length unit; default 0.05 mm.
    #[arg(long)]
    noise: Option<f64>,
    /// Orientation noise of the planned measurements, degrees.
    #[arg(long, default_value_t = 0.01)]
    noise_rot: f64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct CalibrateArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position, pose, vision, ball, plane, self or self-position.
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Measurements (CSV: q1..qn, x,y,z[, qw,qx,qy,qz]).
    #[arg(long, value_name = "data.csv")]
    data: PathBuf,
    /// Calibrated robot to write (YAML, same schema).
    #[arg(long, value_name = "calibrated.yaml")]
    out: Option<PathBuf>,
    /// Known distance between two balls' centres (method ball), the length reference: A,B,D (D in the length unit).
    #[arg(long, value_name = "A,B,D")]
    ball_distance: Option<String>,
    /// Camera and target setup with the initial guesses (method vision).
    #[arg(long, value_name = "setup.yaml")]
    setup: Option<PathBuf>,
    /// Calibrated camera and target to write (method vision, setup schema).
    #[arg(long, value_name = "camera.yaml")]
    setup_out: Option<PathBuf>,
    /// JSON report to write.
    #[arg(long, value_name = "report.json")]
    report: Option<PathBuf>,
    /// Folder for SVG plots of the residuals before and after.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Robust loss: none, huber or cauchy.
    #[arg(long, default_value = "none")]
    loss: LossKind,
    /// Robust loss threshold on the whitened residual norm of a pose.
    #[arg(long)]
    loss_threshold: Option<f64>,
    /// Position standard deviation (length unit); estimated from the data if absent.
    #[arg(long)]
    sigma_pos: Option<f64>,
    /// Orientation standard deviation (degrees); estimated from the data if absent.
    #[arg(long)]
    sigma_rot: Option<f64>,
    /// Fraction of the poses kept out of the fit for validation.
    #[arg(long, default_value_t = 0.0)]
    holdout: f64,
    /// Seed of the held-out split and of the cross-validation folds.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also K-fold cross-validate: each pose predicted by a model calibrated without it.
    #[arg(long, value_name = "K")]
    folds: Option<usize>,
    /// Rank threshold relative to the largest singular value.
    #[arg(long, default_value_t = 1e-8)]
    rank_tolerance: f64,
    /// Print the report as JSON instead of the summary.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct DemoArgs {
    /// Random seed.
    #[arg(long, default_value_t = 2026)]
    seed: u64,
}

/// A failure with its exit status.
enum Failure {
    /// Bad usage or input: exit 2.
    Input(String),
    /// The solve did not converge: exit 1 (outputs written).
    NotConverged,
}

impl<E: std::fmt::Display> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Input(e.to_string())
    }
}

type Result<T> = std::result::Result<T, Failure>;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Fk(a) => fk(a),
        Command::Simulate(a) => simulate(a),
        Command::Identify(a) => identify(a),
        Command::Calibrate(a) => calibrate(a),
        Command::Demo(a) => demo(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::NotConverged) => ExitCode::from(1),
        Err(Failure::Input(m)) => {
            eprintln!("etalon: error: {m}");
            ExitCode::from(2)
        }
    }
}

fn progress(msg: &str) {
    if std::io::stderr().is_terminal() {
        eprintln!("etalon: {msg}");
    }
}

/// The shipped robots, compiled by the macro: a robot file equal to one of
/// them (by name and content) runs on generated code.
mod compiled {
    #[etalon::robot("../robots/puma560.yaml")]
    pub struct Puma560;
    #[etalon::robot("../robots/rx90.yaml")]
    pub struct Rx90;
    #[etalon::robot("../robots/panda.yaml")]
    pub struct Panda;
    #[etalon::robot("../robots/iiwa7.yaml")]
    pub struct Iiwa7;
    #[etalon::robot("../robots/irb120.yaml")]
    pub struct Irb120;
    #[etalon::robot("../robots/meca500.yaml")]
    pub struct Meca500;
    #[etalon::robot("../robots/ur5e.yaml")]
    pub struct Ur5e;
    #[etalon::robot("../robots/scara.yaml")]
    pub struct Scara;
    #[etalon::robot("../robots/stanford.yaml")]
    pub struct Stanford;
    #[etalon::robot("../robots/positioner_2axis.yaml")]
    pub struct Positioner2Axis;
}

/// `$body` with `$r` bound to the compiled shipped robot equal to `$model`
/// where there is one (the name is compared first, so only that robot's
/// table is parsed), else to `$chain`; `$g` says which.
macro_rules! on_compiled {
    ($model:expr, $chain:expr, |$r:ident, $g:ident| $body:expr) => {{
        let model: &Model = $model;
        macro_rules! try_robot {
            ($t:ident, $name:literal) => {
                if model.name == $name && compiled::$t.model() == model {
                    let ($r, $g) = (&compiled::$t, true);
                    return $body;
                }
            };
        }
        (|| {
            try_robot!(Puma560, "puma560");
            try_robot!(Rx90, "rx90");
            try_robot!(Panda, "panda");
            try_robot!(Iiwa7, "iiwa7");
            try_robot!(Irb120, "irb120");
            try_robot!(Meca500, "meca500");
            try_robot!(Ur5e, "ur5e");
            try_robot!(Scara, "scara");
            try_robot!(Stanford, "stanford");
            try_robot!(Positioner2Axis, "positioner_2axis");
            let ($r, $g) = ($chain, false);
            $body
        })()
    }};
}

fn load_robot(arg: &RobotArg) -> Result<Chain> {
    let path = Path::new(&arg.robot);
    let model = if path.exists() || arg.robot.ends_with(".yaml") || arg.robot.ends_with(".yml") {
        Model::from_file(path)?
    } else if let Some(yaml) = etalon::bundled::yaml(&arg.robot) {
        Model::from_yaml_str(yaml, &format!("{} (bundled)", arg.robot))?
    } else {
        let names: Vec<&str> = etalon::bundled::ROBOTS.iter().map(|(n, _)| *n).collect();
        return Err(Failure::Input(format!(
            "no robot file `{}` and no bundled robot of that name (bundled: {})",
            arg.robot,
            names.join(", ")
        )));
    };
    Ok(Chain::new(model))
}

fn write(path: &Path, text: &str) -> Result<()> {
    write_atomic(path, text.as_bytes()).map_err(|e| Failure::Input(format!("cannot write `{}`: {e}", path.display())))
}

fn fk(a: FkArgs) -> Result<()> {
    let robot = load_robot(&a.robot)?;
    let model = robot.model();
    let n = model.n_readings();
    let configs: Vec<Vec<f64>> = match (&a.q, &a.q_file) {
        (Some(text), _) => {
            let vals: Vec<f64> = text
                .split(',')
                .enumerate()
                .map(|(i, t)| {
                    t.trim().parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                        Failure::Input(format!("--q: value {} `{}` is not a finite number", i + 1, t.trim()))
                    })
                })
                .collect::<Result<_>>()?;
            if vals.len() != n {
                return Err(Failure::Input(format!(
                    "--q has {} values; robot `{}` has {n} readings",
                    vals.len(),
                    model.name
                )));
            }
            vec![model.readings_to_si(&vals)]
        }
        (None, Some(file)) => Table::read(file)?.readings(model)?,
        (None, None) => return Err(Failure::Input("give the readings with --q or --q-file".into())),
    };
    let prep = robot.prepare(&model.xi());
    let ls = 1.0 / model.units.to_si(Unit::Length);
    let moving = model.moving_joints();
    let mut jac = vec![[0.0; 6]; n];
    for q in &configs {
        let pose = robot.pose_joint_jacobian(&prep, q, &mut jac);
        let mut t = pose.to_matrix4();
        for r in 0..3 {
            t[(r, 3)] *= ls;
        }
        let rows: Vec<Vec<f64>> = (0..4).map(|r| (0..4).map(|c| t[(r, c)]).collect()).collect();
        // Jacobian per file reading unit, lengths in the file's unit.
        let jrows: Vec<Vec<f64>> = (0..6)
            .map(|r| {
                (0..n)
                    .map(|k| {
                        let per = model.units.to_si(model.joints[moving[k]].sigma.reading_unit());
                        jac[k][r] * per * if r < 3 { ls } else { 1.0 }
                    })
                    .collect()
            })
            .collect();
        if a.json {
            let mut obj =
                json!({ "q": model.readings_from_si(q), "T": rows, "length_unit": model.units.length_name() });
            if a.jacobian {
                obj["jacobian"] = json!(jrows);
            }
            println!("{obj}");
        } else {
            let qf: Vec<String> = model.readings_from_si(q).iter().map(|v| format!("{v}")).collect();
            println!("q = [{}]", qf.join(", "));
            for r in &rows {
                println!("  {:>14.9} {:>14.9} {:>14.9} {:>14.9}", r[0], r[1], r[2], r[3]);
            }
            if a.jacobian {
                println!(
                    "  joint Jacobian (rows dx dy dz [{}], wx wy wz [rad], per reading unit):",
                    model.units.length_name()
                );
                for r in &jrows {
                    let cells: Vec<String> = r.iter().map(|v| format!("{v:>12.6}")).collect();
                    println!("  {}", cells.join(" "));
                }
            }
        }
    }
    Ok(())
}

fn simulate(a: SimulateArgs) -> Result<()> {
    let robot = load_robot(&a.robot)?;
    let nominal = robot.model().clone();
    let l = nominal.units.to_si(Unit::Length);
    if a.poses == 0 {
        return Err(Failure::Input("--poses must be at least 1".into()));
    }
    let levels = ErrorLevels {
        length: a.length_error.map_or(1e-3, |v| v * l),
        angle: a.angle_error.to_radians(),
        gear: a.gear_error,
    };
    let noise = Sigmas {
        pos: a.noise.map_or(0.05e-3, |v| v * l),
        rot: a.noise_rot.to_radians(),
    };
    if [levels.length, levels.angle, levels.gear, noise.pos, noise.rot]
        .iter()
        .any(|v| !v.is_finite() || *v < 0.0)
    {
        return Err(Failure::Input(
            "noise and error levels must be finite and not negative".into(),
        ));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let distance = a.distance.map_or(2.0, |v| v * l);
    let instrument = simulate::instrument_frame(distance, &mut rng);
    let mut truth = simulate::perturb(&nominal, &levels, &mut rng);
    if distance > 0.0 && matches!(a.method, Method::Position | Method::Pose) {
        truth = simulate::in_instrument_frame(&truth, &instrument);
    }
    let mut chain = Chain::new(truth.clone());
    if a.method == Method::Vision {
        let path = a.setup.as_ref().ok_or_else(|| {
            Failure::Input("method vision needs --setup setup.yaml (image, intrinsics, mounting, points)".into())
        })?;
        let setup = etalon::methods::vision::Setup::read(path, &nominal)?;
        if setup.mounting == etalon::methods::vision::Mounting::Fixed
            && nominal.base == etalon::model::Frame6::default()
        {
            // A fixed camera must look at the robot: place it 1.2 m away.
            let cam = etalon::methods::vision::camera_for(&Chain::new(nominal.clone()), &nominal.xi(), 1.2, &mut rng);
            for (k, v) in etalon::model::ParamKind::FRAME6.iter().zip(cam.to_khalil()) {
                truth.set_value(etalon::model::ParamRef::Base(*k), v);
            }
            chain = Chain::new(truth.clone());
            println!(
                "the robot file's base is the identity: the simulated camera is placed 1.2 m from the workspace (see the truth file)"
            );
        }
        let data = etalon::methods::vision::simulate(&chain, &truth.xi(), &setup, a.poses, a.noise_px, &mut rng)
            .map_err(Failure::Input)?;
        write(&a.out, &data.to_csv(&nominal))?;
    } else if let Some(constraint) = a.method.constraint() {
        // Contacts and dockings: the noise is the seat's play or the
        // docking's repeatability (default 0.01 mm, and 0.002 degree).
        let play = a.noise.map_or(0.01e-3, |v| v * l);
        let rot = if a.noise_rot == 0.01 {
            0.002f64.to_radians()
        } else {
            a.noise_rot.to_radians()
        };
        let groups = a.groups.unwrap_or(match constraint {
            etalon::methods::constrained::Constraint::Same { .. } => (a.poses / 3).max(1),
            _ => 4,
        });
        let per = (a.poses / groups).max(2);
        let xi = truth.xi();
        let data = match constraint {
            etalon::methods::constrained::Constraint::Ball => {
                simulate::ball_groups(&chain, &xi, groups, per, play, &mut rng).map(|(g, _)| g)
            }
            etalon::methods::constrained::Constraint::Plane => {
                simulate::plane_groups(&chain, &xi, groups, per, play, &mut rng).map(|(g, _)| g)
            }
            etalon::methods::constrained::Constraint::Same { orientation } => simulate::same_pose_groups(
                &chain,
                &xi,
                groups,
                per,
                orientation,
                Sigmas { pos: play, rot },
                &mut rng,
            ),
        }
        .map_err(Failure::Input)?;
        write(&a.out, &data.to_csv(&nominal, a.method.group_column()))?;
    } else {
        let configs = simulate::configurations(&nominal, a.poses, &mut rng);
        let obs = simulate::measure(&chain, &truth.xi(), &configs, a.method == Method::Pose, noise, &mut rng);
        write(&a.out, &obs.to_csv(&nominal))?;
    }
    if let Some(t) = &a.truth {
        let header = vec![
            format!(
                "True robot simulated by etalon from {} (seed {}).",
                a.robot.robot, a.seed
            ),
            format!(
                "Errors: lengths {} m, angles {} deg, gear {} (standard deviations); instrument {} m away.",
                levels.length, a.angle_error, levels.gear, distance
            ),
        ];
        write(t, &truth.to_yaml(&header))?;
    }
    println!(
        "simulated {} {} measurements of {} (noise {} {} , {} deg) -> {}",
        a.poses,
        a.method,
        nominal.name,
        noise.pos / l,
        nominal.units.length_name(),
        a.noise_rot,
        a.out.display()
    );
    Ok(())
}

fn identify(a: IdentifyArgs) -> Result<()> {
    let robot = load_robot(&a.robot)?;
    let model = robot.model();
    let orientation = a.method == Method::Pose;
    if a.method == Method::Vision {
        let setup_path = a
            .setup
            .as_ref()
            .ok_or_else(|| Failure::Input("method vision needs --setup setup.yaml".into()))?;
        let data_path = a
            .data
            .as_ref()
            .ok_or_else(|| Failure::Input("method vision needs --data (pose,point,u,v,q1..qn)".into()))?;
        let setup = etalon::methods::vision::Setup::read(setup_path, model)?;
        let data = etalon::methods::vision::VisionData::read(data_path, model, &setup)?;
        let settings = Settings {
            rank_tolerance: a.rank_tolerance,
            sigma_pos: Some(1.0),
            solver: etalon::solve::Options {
                max_iterations: 0,
                ..Default::default()
            },
            ..Settings::default()
        };
        let cal = etalon::methods::vision::calibrate(&robot, &data, &setup, &settings)?;
        if a.json {
            let mut v = report::identifiability_json(&cal.identifiability);
            v["robot"] = json!(model.name);
            v["method"] = json!("vision");
            v["notes"] = json!(cal.notes);
            println!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            print!(
                "{}",
                report::identifiability_text(
                    &cal.identifiability,
                    &format!(
                        "etalon identify: robot {}, method vision, from {}",
                        model.name,
                        data_path.display()
                    )
                )
            );
            for n in &cal.notes {
                println!("note: {n}");
            }
        }
        return Ok(());
    }
    if let Some(constraint) = a.method.constraint() {
        let (data, source) = match &a.data {
            Some(path) => (
                etalon::data::Groups::read(path, model, a.method.group_column())?,
                path.display().to_string(),
            ),
            None => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
                let xi = model.xi();
                let groups = (a.poses / 10).max(2);
                let data = match constraint {
                    etalon::methods::constrained::Constraint::Ball => {
                        simulate::ball_groups(&robot, &xi, groups, 10, 0.0, &mut rng).map(|(g, _)| g)
                    }
                    etalon::methods::constrained::Constraint::Plane => {
                        simulate::plane_groups(&robot, &xi, groups, 10, 0.0, &mut rng).map(|(g, _)| g)
                    }
                    etalon::methods::constrained::Constraint::Same { orientation } => simulate::same_pose_groups(
                        &robot,
                        &xi,
                        a.poses / 3,
                        3,
                        orientation,
                        Sigmas { pos: 0.0, rot: 0.0 },
                        &mut rng,
                    ),
                }
                .map_err(Failure::Input)?;
                (
                    data,
                    format!("{} simulated configurations of the nominal robot", a.poses),
                )
            }
        };
        let (id, notes) = etalon::methods::constrained::identifiability(&robot, &data, constraint, a.rank_tolerance);
        return print_identifiability(&a, model, &id, &source, &notes, &[], json!({}));
    }
    let l = model.units.to_si(Unit::Length);
    let noise = Sigmas {
        pos: a.noise.map_or(0.05e-3, |v| v * l),
        rot: a.noise_rot.to_radians(),
    };
    if !(noise.pos.is_finite() && noise.pos > 0.0 && noise.rot.is_finite() && noise.rot > 0.0) {
        return Err(Failure::Input(
            "--noise and --noise-rot must be positive numbers".into(),
        ));
    }
    let (obs, xi, source) = match &a.data {
        Some(path) => {
            let obs = Observations::read(path, model, orientation)?;
            let (xi, _) = etalon::methods::classical::initial_xi(&robot, &obs, &model.xi());
            (obs, xi, path.display().to_string())
        }
        None => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let configs = simulate::configurations(model, a.poses.max(1), &mut rng);
            let xi = model.xi();
            let obs = simulate::measure(
                &robot,
                &xi,
                &configs,
                orientation,
                Sigmas { pos: 0.0, rot: 0.0 },
                &mut rng,
            );
            (
                obs,
                xi,
                format!("{} random configurations within the joint limits", a.poses.max(1)),
            )
        }
    };
    // One linearisation serves the analysis and the expected accuracy.
    let parts = calibrate::RegressorParts::new(&robot, &obs, &xi, orientation);
    let w = parts.weighted(Sigmas { pos: 1e-3, rot: 1e-3 });
    let id = etalon::identify::analyse(&w, &model.free_names(), obs.len(), a.rank_tolerance);
    let expected = parts.expected_accuracy(&robot, &obs.q, &id.kept, noise);
    let notes = report::method_notes(&id);
    let mut lines =
        vec!["weights for this analysis: 1 mm per position coordinate, 1 mrad per orientation component".to_string()];
    let noise_words = if orientation {
        format!(
            "{} {} and {} deg",
            noise.pos / l,
            model.units.length_name(),
            a.noise_rot
        )
    } else {
        format!("{} {}", noise.pos / l, model.units.length_name())
    };
    if let Some(e) = expected {
        lines.push(format!(
            "expected position uncertainty after calibrating on these poses with noise {noise_words} (1 sigma): RMS {:.6}, max {:.6} {}",
            e.rms / l,
            e.max / l,
            model.units.length_name()
        ));
    }
    let extra = json!({
        "expected_position_std": expected.map(|e| json!({"rms": e.rms / l, "max": e.max / l, "unit": model.units.length_name()})),
        "planned_noise": { "position": noise.pos / l, "orientation_deg": a.noise_rot },
    });
    print_identifiability(&a, model, &id, &source, &notes, &lines, extra)
}

/// The identifiability report, as JSON or text with its notes.
fn print_identifiability(
    a: &IdentifyArgs,
    model: &Model,
    id: &etalon::identify::Identifiability,
    source: &str,
    notes: &[String],
    lines: &[String],
    extra: serde_json::Value,
) -> Result<()> {
    if a.json {
        let mut v = report::identifiability_json(id);
        v["robot"] = json!(model.name);
        v["method"] = json!(a.method.name());
        v["source"] = json!(source);
        v["notes"] = json!(notes);
        if let serde_json::Value::Object(fields) = extra {
            for (k, x) in fields {
                v[k] = x;
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let title = format!(
            "etalon identify: robot {}, method {}, from {source}",
            model.name, a.method
        );
        print!("{}", report::identifiability_text(id, &title));
        for n in notes {
            println!("note: {n}");
        }
        for line in lines {
            println!("{line}");
        }
    }
    Ok(())
}

/// Options a method does not take are an error, not silently ignored.
fn check_method_options(a: &CalibrateArgs) -> Result<()> {
    let m = a.method;
    let classical = matches!(m, Method::Position | Method::Pose);
    let checks: [(&str, bool, bool, &str); 9] = [
        ("--plot", a.plot.is_some(), classical, "position and pose"),
        ("--holdout", a.holdout != 0.0, classical, "position and pose"),
        ("--folds", a.folds.is_some(), classical, "position and pose"),
        ("--loss", a.loss != LossKind::None, classical, "position and pose"),
        (
            "--loss-threshold",
            a.loss_threshold.is_some(),
            classical,
            "position and pose",
        ),
        ("--setup", a.setup.is_some(), m == Method::Vision, "vision"),
        ("--setup-out", a.setup_out.is_some(), m == Method::Vision, "vision"),
        ("--ball-distance", a.ball_distance.is_some(), m == Method::Ball, "ball"),
        (
            "--sigma-rot",
            a.sigma_rot.is_some(),
            matches!(m, Method::Pose | Method::SelfPose),
            "pose and self",
        ),
    ];
    for (option, given, taken, methods) in checks {
        if given && !taken {
            return Err(Failure::Input(format!(
                "{option} is not an option of method {m} (only of {methods})"
            )));
        }
    }
    Ok(())
}

fn calibrate(a: CalibrateArgs) -> Result<()> {
    let t0 = Instant::now();
    check_method_options(&a)?;
    let robot = load_robot(&a.robot)?;
    progress(&format!("reading {}", a.data.display()));
    if let Some(constraint) = a.method.constraint() {
        return calibrate_groups(&a, &robot, constraint);
    }
    if a.method == Method::Vision {
        return calibrate_vision(&a, &robot);
    }
    on_compiled!(robot.model(), &robot, |r, generated| calibrate_classical(
        &a, r, generated, t0
    ))
}

/// Classical calibration (position or pose) on `robot`: the generated code
/// of a shipped robot, or the interpreted chain.
fn calibrate_classical<R: Robot>(a: &CalibrateArgs, robot: &R, generated: bool, t0: Instant) -> Result<()> {
    let model = robot.model().clone();
    let orientation = a.method == Method::Pose;
    let obs = Observations::read(&a.data, &model, orientation)?;
    if !(0.0..0.9).contains(&a.holdout) {
        return Err(Failure::Input(format!("--holdout {} must be in [0, 0.9)", a.holdout)));
    }
    let l = model.units.to_si(Unit::Length);
    for (name, v) in [
        ("--sigma-pos", a.sigma_pos),
        ("--sigma-rot", a.sigma_rot),
        ("--loss-threshold", a.loss_threshold),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(Failure::Input(format!("{name} must be a positive number, not {v}")));
        }
    }
    let settings = Settings {
        method: a.method,
        loss: a.loss,
        loss_threshold: a.loss_threshold,
        sigma_pos: a.sigma_pos.map(|v| v * l),
        sigma_rot: a.sigma_rot.map(f64::to_radians),
        holdout: a.holdout,
        seed: a.seed,
        rank_tolerance: a.rank_tolerance,
        ..Settings::default()
    };
    progress(&format!("calibrating {} on {} poses", model.name, obs.len()));
    let cal = calibrate::calibrate(robot, &obs, &settings)?;
    let cv = match a.folds {
        Some(k) if k < 2 || k > obs.len() => {
            return Err(Failure::Input(format!(
                "--folds {k} must be between 2 and the number of poses ({})",
                obs.len()
            )));
        }
        Some(k) => {
            progress(&format!("{k}-fold cross-validation"));
            Some((k, calibrate::cross_validate(robot, &obs, &settings, k)?))
        }
        None => None,
    };
    let mut json = report::calibration_json(&cal, &model);
    if let Some((k, s)) = &cv {
        json["cross_validation"] = json!({ "folds": k, "errors": report::stats_json(&model, s) });
    }
    json["data"] = json!(a.data.display().to_string());
    json["kinematics"] = json!(if generated { "generated" } else { "interpreted" });
    json["seconds"] = json!(t0.elapsed().as_secs_f64());
    if let Some(out) = &a.out {
        let mut header = vec![
            format!(
                "Calibrated by etalon from {} ({} method, {} poses).",
                a.data.display(),
                a.method,
                cal.fit.calibrated.n
            ),
            format!(
                "Position error {:.4} {} RMS (nominal {:.4}); unidentifiable parameters kept at their nominal values.",
                cal.fit.calibrated.pos_rms / l,
                model.units.length_name(),
                cal.fit.nominal.pos_rms / l
            ),
        ];
        if !cal.stop.converged() {
            header.push(format!("WARNING: the solver did not converge: {}", cal.stop.describe()));
        }
        if let Some(w) = &cal.warning {
            header.push(format!("WARNING: {w}"));
        }
        write(out, &cal.model.to_yaml(&header))?;
    }
    if let Some(r) = &a.report {
        write(r, &serde_json::to_string_pretty(&json)?)?;
    }
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Input(format!("cannot create `{}`: {e}", dir.display())))?;
        let fitted = obs.subset(&(0..obs.len()).collect::<Vec<_>>());
        let errors = |xi: &[f64]| -> (Vec<f64>, Vec<f64>) {
            let prep = robot.prepare(xi);
            let mut p = Vec::new();
            let mut o = Vec::new();
            for i in 0..fitted.len() {
                let t = robot.pose(&prep, &fitted.q[i]);
                p.push((fitted.pos[i] - t.pos).norm() / l);
                if orientation {
                    o.push(etalon::pose::rotation_angle(&(t.rot.transpose() * fitted.rot[i])).to_degrees());
                }
            }
            (p, o)
        };
        let (pb, ob) = errors(&cal.xi_initial);
        let (pa, oa) = errors(&cal.xi);
        let lu = model.units.length_name();
        write(
            &dir.join("position_per_pose.svg"),
            &etalon::plot::bars(
                "Position error per pose: registered nominal vs calibrated",
                lu,
                &pb,
                &pa,
            ),
        )?;
        write(
            &dir.join("position_histogram.svg"),
            &etalon::plot::histogram("Position error histogram", lu, &pb, &pa),
        )?;
        if orientation {
            write(
                &dir.join("orientation_per_pose.svg"),
                &etalon::plot::bars("Orientation error per pose", "deg", &ob, &oa),
            )?;
            write(
                &dir.join("orientation_histogram.svg"),
                &etalon::plot::histogram("Orientation error histogram", "deg", &ob, &oa),
            )?;
        }
    }
    print_result(a, &json, cal.converged(), || {
        let mut text = report::calibration_text(&cal, &model);
        if let Some((k, s)) = &cv {
            text.push_str(&report::cross_validation_text(
                &model,
                *k,
                s,
                &cal.fit.calibrated,
                orientation,
            ));
            text.push('\n');
        }
        text
    })
}

/// The result on standard output (the JSON report or the readable text,
/// then the files written), and the exit status of a calibration.
fn print_result(
    a: &CalibrateArgs,
    json: &serde_json::Value,
    converged: bool,
    text: impl FnOnce() -> String,
) -> Result<()> {
    if a.json {
        println!("{}", serde_json::to_string_pretty(json)?);
    } else {
        print!("{}", text());
        for path in [&a.out, &a.setup_out, &a.report].into_iter().flatten() {
            println!("wrote {}", path.display());
        }
        if let Some(dir) = &a.plot {
            println!("wrote plots in {}", dir.display());
        }
    }
    if converged { Ok(()) } else { Err(Failure::NotConverged) }
}

fn calibrate_groups(
    a: &CalibrateArgs,
    robot: &Chain,
    constraint: etalon::methods::constrained::Constraint,
) -> Result<()> {
    let model = robot.model().clone();
    let data = etalon::data::Groups::read(&a.data, &model, a.method.group_column())?;
    let l = model.units.to_si(Unit::Length);
    let ball_distance = match &a.ball_distance {
        None => None,
        Some(text) => {
            let parts: Vec<&str> = text.split(',').map(str::trim).collect();
            match parts.as_slice() {
                [x, y, d] => {
                    let d: f64 = d
                        .parse()
                        .map_err(|_| Failure::Input(format!("--ball-distance: `{d}` is not a number")))?;
                    Some((x.to_string(), y.to_string(), d * l))
                }
                _ => return Err(Failure::Input(format!("--ball-distance takes A,B,D, not `{text}`"))),
            }
        }
    };
    let settings = Settings {
        method: a.method,
        sigma_pos: a.sigma_pos.map(|v| v * l),
        sigma_rot: a.sigma_rot.map(f64::to_radians),
        rank_tolerance: a.rank_tolerance,
        ball_distance,
        ..Settings::default()
    };
    progress(&format!("calibrating {} on {} configurations", model.name, data.len()));
    let cal = etalon::methods::constrained::calibrate(robot, &data, constraint, &settings)?;
    let json = report::group_calibration_json(&cal, &model);
    if let Some(out) = &a.out {
        let mut header = vec![format!(
            "Calibrated by etalon from {} ({} method, {} configurations).",
            a.data.display(),
            a.method,
            data.len()
        )];
        header.extend(cal.notes.iter().cloned());
        if !cal.converged() {
            header.push(format!(
                "WARNING: {}",
                cal.warning.clone().unwrap_or_else(|| cal.stop.describe().into())
            ));
        }
        write(out, &cal.model.to_yaml(&header))?;
    }
    if let Some(r) = &a.report {
        write(r, &serde_json::to_string_pretty(&json)?)?;
    }
    print_result(a, &json, cal.converged(), || {
        report::group_calibration_text(&cal, &model, data.len())
    })
}

fn calibrate_vision(a: &CalibrateArgs, robot: &Chain) -> Result<()> {
    let model = robot.model().clone();
    let setup_path = a.setup.as_ref().ok_or_else(|| {
        Failure::Input("method vision needs --setup setup.yaml (image, intrinsics, mounting, points)".into())
    })?;
    let setup = etalon::methods::vision::Setup::read(setup_path, &model)?;
    let data = etalon::methods::vision::VisionData::read(&a.data, &model, &setup)?;
    let settings = Settings {
        method: Method::Vision,
        sigma_pos: a.sigma_pos,
        rank_tolerance: a.rank_tolerance,
        ..Settings::default()
    };
    progress(&format!(
        "calibrating {} on {} observed points",
        model.name,
        data.obs.len()
    ));
    let cal = etalon::methods::vision::calibrate(robot, &data, &setup, &settings)?;
    let json = report::vision_calibration_json(&cal, &model);
    let header = vec![format!(
        "Calibrated by etalon from {} (vision, {} poses).",
        a.data.display(),
        data.q.len()
    )];
    if let Some(out) = &a.out {
        let mut h = header.clone();
        h.extend(cal.notes.iter().cloned());
        write(out, &cal.model.to_yaml(&h))?;
    }
    if let Some(out) = &a.setup_out {
        write(out, &setup.to_yaml(&model, &cal.intrinsics(), &cal.points(), &header))?;
    }
    if let Some(r) = &a.report {
        write(r, &serde_json::to_string_pretty(&json)?)?;
    }
    print_result(a, &json, cal.converged(), || {
        report::vision_calibration_text(&cal, &model, data.q.len(), data.obs.len())
    })
}

fn demo(a: DemoArgs) -> Result<()> {
    println!(
        "etalon demo: bundled robots with ~1 mm and ~0.1 deg errors; classical methods measured by a tracker 2 m away"
    );
    println!(
        "and rotated (noise 0.05 mm, 0.01 deg, 50 poses); ball, plane and self-calibration from contacts and dockings;"
    );
    println!("200 held-out poses compared with the truth.\n");
    let mut rows = Vec::new();
    for (i, s) in etalon::demo::scenarios().iter().enumerate() {
        progress(&format!("{} / {}", s.robot, s.method));
        let o = etalon::demo::run(s, a.seed + i as u64)?;
        let cal = &o.calibration;
        let (before, after, max) = o.holdout_truth;
        let (z, zname) = etalon::demo::worst_z(&o);
        rows.push(format!(
            "  {:<10} {:<9} {:>5} {:>6}/{:<3} {:>10.3} {:>10.4} {:>9.4} {:<21} {:>8.1} ms{}",
            s.robot,
            s.method.name(),
            s.poses,
            cal.identifiability.rank(),
            cal.names.len(),
            before * 1e3,
            after * 1e3,
            max * 1e3,
            format!("{z:.2} ({zname})"),
            o.time.as_secs_f64() * 1e3,
            if cal.converged() { "" } else { "  NOT CONVERGED" }
        ));
        if i == 1 {
            println!(
                "Recovered parameters of {} ({}), against the truth in identifiable form:",
                s.robot, s.method
            );
            println!(
                "  {:<12} {:>12} {:>12} {:>12} {:>10} {:>7}",
                "parameter", "nominal", "truth", "estimate", "std", "z"
            );
            for (name, zv) in etalon::demo::z_scores(&o)
                .iter()
                .filter(|(n, _)| n.starts_with('j'))
                .take(14)
            {
                let k = cal.names.iter().position(|x| x == name).expect("a free parameter");
                let p = cal.model.free_params().nth(k).expect("free");
                let f = |v: f64| {
                    if p.unit() == Unit::Angle {
                        v.to_degrees()
                    } else if p.unit() == Unit::Length {
                        v * 1e3
                    } else {
                        v
                    }
                };
                let unit = match p.unit() {
                    Unit::Angle => "deg",
                    Unit::Length => "mm",
                    Unit::Ratio => "",
                };
                println!(
                    "  {:<12} {:>12.5} {:>12.5} {:>12.5} {:>10.2e} {:>7.2} {unit}",
                    name,
                    f(cal.xi_nominal[k]),
                    f(o.truth_identifiable[k]),
                    f(cal.xi[k]),
                    f(cal.std[k].unwrap_or(f64::NAN)),
                    zv
                );
            }
            println!("  ... ({} identified parameters in all)\n", cal.identifiability.rank());
        }
    }
    for (i, (robot, method)) in etalon::demo::grouped_scenarios().into_iter().enumerate() {
        progress(&format!("{robot} / {method}"));
        let o = etalon::demo::run_grouped(robot, method, a.seed + 100 + i as u64)?;
        let cal = &o.calibration;
        let (z, zname) = etalon::demo::worst(&o.z_scores());
        rows.push(format!(
            "  {:<10} {:<9} {:>5} {:>6}/{:<3} {:>10.3} {:>10.4} {:>9} {:<21} {:>8.1} ms{}",
            robot,
            method.name(),
            o.rows,
            cal.identifiability.rank(),
            cal.names.len(),
            o.holdout.0 * 1e3,
            o.holdout.1 * 1e3,
            "-",
            format!("{z:.2} ({zname})"),
            o.time.as_secs_f64() * 1e3,
            if cal.converged() { "" } else { "  NOT CONVERGED" }
        ));
    }
    for (i, (robot, mounting)) in [
        ("puma560", etalon::methods::vision::Mounting::Fixed),
        ("puma560", etalon::methods::vision::Mounting::OnRobot),
    ]
    .into_iter()
    .enumerate()
    {
        progress(&format!("{robot} / vision {mounting:?}"));
        let o = etalon::demo::run_vision(robot, mounting, a.seed + 200 + i as u64, 0.2)?;
        let cal = &o.calibration;
        let k = cal.intrinsics();
        let worst_k = (0..4)
            .map(|j| ((k[j] - etalon::demo::VISION_TRUE_K[j]) / etalon::demo::VISION_TRUE_K[j]).abs())
            .fold(0.0, f64::max);
        let (z, zname) = etalon::demo::worst(&o.z_scores());
        rows.push(format!(
            "  {:<10} {:<9} {:>5} {:>6}/{:<3} {:>10.3} {:>10.4} {:>9} {:<21} {:>8.1} ms  K {:.2} %{}",
            robot,
            if mounting == etalon::methods::vision::Mounting::Fixed {
                "vision-f"
            } else {
                "vision-r"
            },
            o.poses,
            cal.identifiability.rank(),
            cal.names.len(),
            o.holdout.0 * 1e3,
            o.holdout.1 * 1e3,
            "-",
            format!("{z:.2} ({zname})"),
            o.time.as_secs_f64() * 1e3,
            worst_k * 100.0,
            if cal.converged() { "" } else { "  NOT CONVERGED" }
        ));
    }
    println!("Held-out position error against the truth (mm):");
    println!(
        "  {:<10} {:<9} {:>5} {:>10} {:>10} {:>10} {:>9} {:<21} {:>11}",
        "robot", "method", "poses", "identified", "before RMS", "after RMS", "after max", "worst |z|", "time"
    );
    for r in rows {
        println!("{r}");
    }
    println!(
        "\n'before' is the nominal robot with its base registered on the tracker (for the other methods: aligned on\nwhat they can see); |z| is |estimate - truth| / std over the identified unknowns, the truth in identifiable\nform; K is the worst of fx, fy, cx, cy against the true camera."
    );
    Ok(())
}
