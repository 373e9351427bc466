//! `etalon simulate`: a perturbed robot measured by a simulated instrument.

use std::path::PathBuf;

use clap::Args;
use etalon::Chain;
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::model::Unit;
use etalon_sim::{self as simulate, ErrorLevels};
use rand::SeedableRng;

use crate::sites::SiteArgs;
use crate::values::{Angle, Length};
use crate::{Failure, Result, RobotArg, load_robot, write};

/// Orientation noise of the classical methods' instruments when none is given.
const DEFAULT_NOISE_ROT: Angle = Angle::deg(etalon::defaults::TRACKER_NOISE_ROT_DEG);
/// Orientation repeatability of a docking (self-calibration) when none is given.
const SELF_NOISE_ROT: Angle = Angle::deg(etalon::defaults::SELF_NOISE_ROT_DEG);

#[derive(Args)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position, pose, vision, ball, plane, self or self-position.
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Number of poses (configurations).
    #[arg(long, default_value_t = 50)]
    poses: usize,
    /// The configurations to measure (q1..qn, file units: a plan) instead of
    /// random ones; methods position and pose, and ball and plane with the
    /// plan's `ball` / `plane` column and the sites (--ball, --plane): each
    /// contact is made from its planned configuration.
    #[arg(long, value_name = "plan.csv", conflicts_with = "poses")]
    q_file: Option<PathBuf>,
    #[command(flatten)]
    sites: SiteArgs,
    /// Position noise (standard deviation per coordinate, e.g. `0.05mm`; a bare number is in the
    /// robot file's length unit); default 0.05 mm, for ball, plane and self the play of the contact,
    /// 0.01 mm.
    #[arg(long, value_name = "LENGTH")]
    noise: Option<Length>,
    /// Orientation noise (standard deviation per component, e.g. `0.2mrad`; a bare number is in
    /// degrees); default 0.01 degree, for self-calibration 0.002 degree.
    #[arg(long, value_name = "ANGLE")]
    noise_rot: Option<Angle>,
    /// Standard deviation of length errors of the true robot (e.g. `1mm`; bare: length unit);
    /// default 1 mm.
    #[arg(long, value_name = "LENGTH")]
    length_error: Option<Length>,
    /// Standard deviation of angle errors of the true robot (e.g. `0.1deg`; bare: degrees).
    #[arg(long, value_name = "ANGLE", default_value = "0.1")]
    angle_error: Angle,
    /// Relative standard deviation of gear-ratio errors.
    #[arg(long, default_value_t = 1e-3)]
    gear_error: f64,
    /// Distance of the instrument from the robot (e.g. `2m`; bare: length unit); default 2 m.
    /// 0 keeps the world frame.
    #[arg(long, value_name = "LENGTH")]
    distance: Option<Length>,
    /// Camera and target setup (method vision): taken as the true camera and target.
    #[arg(long, value_name = "setup.yaml")]
    setup: Option<PathBuf>,
    /// Pixel noise (method vision), standard deviation.
    #[arg(long, default_value_t = etalon::defaults::PIXEL_NOISE)]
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

pub(crate) fn run(a: SimulateArgs) -> Result<()> {
    let nominal = load_robot(&a.robot)?;
    let l = nominal.units.to_si(Unit::Length);
    if a.poses == 0 {
        return Err(Failure::Input("--poses must be at least 1".into()));
    }
    if a.q_file.is_some()
        && !matches!(
            a.method,
            Method::Position | Method::Pose | Method::Vision | Method::Ball | Method::Plane
        )
    {
        return Err(Failure::Input(format!(
            "--q-file measures given configurations with the position, pose, vision, ball and plane methods; {} chooses its own (common poses)",
            a.method
        )));
    }
    let sites = a.sites.sites(a.method, l)?;
    if a.q_file.is_some() && a.method.constraint().is_some() && sites.is_empty() {
        return Err(Failure::Input(format!(
            "--q-file with method {}: give the sites the plan was made for (--{} ...)",
            a.method,
            a.method.group_column()
        )));
    }
    if a.q_file.is_none() && a.method == Method::Plane && !sites.is_empty() {
        return Err(Failure::Input(
            "--plane: given planes are touched where a plan says (--q-file from `etalon plan --method plane`)".into(),
        ));
    }
    let levels = ErrorLevels {
        length: a.length_error.map_or(1e-3, |v| v.si(l)),
        angle: a.angle_error.si(),
        gear: a.gear_error,
    };
    let noise = Sigmas {
        pos: a.noise.map_or(etalon::defaults::TRACKER_NOISE_POS, |v| v.si(l)),
        rot: a.noise_rot.unwrap_or(DEFAULT_NOISE_ROT).si(),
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
    let unit = nominal.units.length_name();
    // What the measurements were simulated with, for the summary line.
    let used;
    let mut measured = a.poses;
    let distance = a.distance.map_or(2.0, |v| v.si(l));
    let instrument = simulate::instrument_frame(distance, &mut rng);
    let mut truth = simulate::perturb(&nominal, &levels, &mut rng);
    if distance > 0.0 && matches!(a.method, Method::Position | Method::Pose) {
        truth = simulate::in_instrument_frame(&truth, &instrument);
    }
    let mut chain = Chain::new(truth.clone());
    if a.method == Method::Vision {
        let path = a.setup.as_ref().ok_or_else(|| {
            Failure::Input(
                "method vision needs --setup setup.yaml (image, mounting, a board or target points, intrinsics)".into(),
            )
        })?;
        let setup = etalon::methods::vision::Setup::read(path, &nominal)?;
        let identity_base = nominal.base.values == [0.0; 6];
        if a.q_file.is_some() && setup.mounting == etalon::methods::vision::Mounting::Fixed && identity_base {
            return Err(Failure::Input(
                "--q-file with a fixed camera: the robot file's base must place the camera (camera_T_0), as the plan did; it is the identity".into(),
            ));
        }
        if setup.mounting == etalon::methods::vision::Mounting::Fixed && identity_base {
            // A fixed camera must look at the robot: place it 1.2 m away.
            let cam = etalon_sim::vision::camera_for(&Chain::new(nominal.clone()), &nominal.xi(), 1.2, &mut rng);
            etalon::frames::set_pose(&mut truth, etalon::model::FrameRef::Base, &cam);
            chain = Chain::new(truth.clone());
            outln!(
                "the robot file's base is the identity: the simulated camera is placed 1.2 m from the workspace (see the truth file)"
            );
        }
        let data = match &a.q_file {
            Some(f) => {
                let q = etalon::data::Table::read(f)?.readings(&nominal)?;
                if q.is_empty() {
                    return Err(Failure::Input(format!("{}: no configurations", f.display())));
                }
                let (data, left_out) =
                    etalon_sim::vision::simulate_at(&chain, &truth.xi(), &setup, &q, a.noise_px, &mut rng)
                        .map_err(Failure::Input)?;
                if !left_out.is_empty() {
                    let rows: Vec<String> = left_out.iter().map(|i| (i + 1).to_string()).collect();
                    eprintln!(
                        "etalon: note: {} of {} configurations of {} see fewer than 6 target points on the simulated robot and are left out (rows {})",
                        left_out.len(),
                        q.len(),
                        f.display(),
                        rows.join(", ")
                    );
                }
                if data.q.is_empty() {
                    return Err(Failure::Input(format!(
                        "{}: no configuration sees 6 target points",
                        f.display()
                    )));
                }
                measured = data.q.len();
                data
            }
            None => etalon_sim::vision::simulate(&chain, &truth.xi(), &setup, a.poses, a.noise_px, &mut rng)
                .map_err(Failure::Input)?,
        };
        write(&a.out, &data.to_csv(&nominal))?;
        used = format!("pixel noise {} px", a.noise_px);
    } else if let Some(constraint) = a.method.constraint() {
        // Contacts and dockings: the noise is the seat's play or the
        // docking's repeatability (default 0.01 mm, and 0.002 degree).
        let play = a.noise.map_or(etalon::defaults::CONTACT_PLAY, |v| v.si(l));
        let rot_given = a.noise_rot.unwrap_or(SELF_NOISE_ROT);
        let rot = rot_given.si();
        let groups = a.groups.unwrap_or(match constraint {
            etalon::methods::constrained::Constraint::Same { .. } => (a.poses / 3).max(1),
            _ => 4,
        });
        let per = (a.poses / groups).max(2);
        let xi = truth.xi();
        let data = match constraint {
            _ if a.q_file.is_some() => {
                let f = a.q_file.as_ref().expect("given");
                let plan = etalon::data::Groups::read(f, &nominal, a.method.group_column())?;
                if plan.is_empty() {
                    return Err(Failure::Input(format!("{}: no configurations", f.display())));
                }
                simulate::contacts_from_plan(&chain, &xi, &plan, &sites, play, &mut rng)
                    .map_err(|e| format!("{}: {e}", f.display()))
            }
            etalon::methods::constrained::Constraint::Ball if !sites.is_empty() => {
                let centres: Vec<_> = sites
                    .iter()
                    .map(|(_, s)| match s {
                        etalon::plan::Site::Ball(c) => *c,
                        _ => unreachable!("balls"),
                    })
                    .collect();
                let per = (a.poses / centres.len()).max(2);
                simulate::ball_groups_at(&chain, &xi, &centres, per, play, &mut rng)
            }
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
        if !sites.is_empty() {
            measured = data.len();
        }
        write(&a.out, &data.to_csv(&nominal, a.method.group_column()))?;
        used = match constraint {
            etalon::methods::constrained::Constraint::Same { orientation: true } => {
                format!("play {} {unit}, {rot_given} deg", play / l)
            }
            _ => format!("play {} {unit}", play / l),
        };
    } else {
        let configs = match &a.q_file {
            Some(f) => {
                let q = etalon::data::Table::read(f)?.readings(&nominal)?;
                if q.is_empty() {
                    return Err(Failure::Input(format!("{}: no configurations", f.display())));
                }
                q
            }
            None => simulate::random_configurations(&nominal, a.poses, &mut rng),
        };
        measured = configs.len();
        let obs = simulate::measure(&chain, &truth.xi(), &configs, a.method == Method::Pose, noise, &mut rng);
        write(&a.out, &obs.to_csv(&nominal))?;
        used = if a.method == Method::Pose {
            format!(
                "noise {} {unit}, {} deg",
                noise.pos / l,
                a.noise_rot.unwrap_or(DEFAULT_NOISE_ROT)
            )
        } else {
            format!("noise {} {unit}", noise.pos / l)
        };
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
    outln!(
        "simulated {} {} measurements of {} ({used}) -> {}",
        measured,
        a.method,
        nominal.name,
        a.out.display()
    );
    Ok(())
}
