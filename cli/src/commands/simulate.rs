//! `etalon simulate`: a perturbed robot measured by a simulated instrument.

use std::path::PathBuf;

use clap::Args;
use etalon::methods::Method;
use etalon::methods::constrained::Constraint;
use etalon::model::Unit;
use etalon_sim::ErrorLevels;
use etalon_sim::workflow::{SimulateRequest, simulate};

use crate::sites::SiteArgs;
use crate::values::{Angle, Length};
use crate::{Result, RobotArg, load_robot, write};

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
    etalon_sim::workflow::check_counts(a.method, a.poses, a.q_file.is_some())?;
    let sites = a.sites.sites(a.method, l)?;
    let request = SimulateRequest {
        method: a.method,
        poses: a.poses,
        q_file: a.q_file.clone(),
        sites,
        noise: a.noise.map(|v| v.si(l)),
        noise_rot: a.noise_rot.map(Angle::si),
        levels: ErrorLevels {
            length: a.length_error.map_or(1e-3, |v| v.si(l)),
            angle: a.angle_error.si(),
            gear: a.gear_error,
        },
        distance: a.distance.map_or(2.0, |v| v.si(l)),
        setup: a.setup.clone(),
        noise_px: a.noise_px,
        groups: a.groups,
        seed: a.seed,
    };
    let sim = simulate(&nominal, &request)?;
    for n in &sim.notes {
        outln!("{n}");
    }
    for w in &sim.warnings {
        eprintln!("etalon: {w}");
    }
    write(&a.out, &sim.csv)?;
    // What the measurements were simulated with, for the summary line.
    let unit = nominal.units.length_name();
    let used = match (sim.position_noise, a.method.constraint()) {
        (None, _) => format!("pixel noise {} px", a.noise_px),
        (Some(play), Some(Constraint::Same { orientation: true })) => format!(
            "play {} {unit}, {} deg",
            play / l,
            a.noise_rot.unwrap_or(SELF_NOISE_ROT)
        ),
        (Some(play), Some(_)) => format!("play {} {unit}", play / l),
        (Some(noise), None) if a.method == Method::Pose => format!(
            "noise {} {unit}, {} deg",
            noise / l,
            a.noise_rot.unwrap_or(DEFAULT_NOISE_ROT)
        ),
        (Some(noise), None) => format!("noise {} {unit}", noise / l),
    };
    if let Some(t) = &a.truth {
        let header = vec![
            format!(
                "True robot simulated by etalon from {} (seed {}).",
                a.robot.robot, a.seed
            ),
            format!(
                "Errors: lengths {} m, angles {} deg, gear {} (standard deviations); instrument {} m away.",
                request.levels.length, a.angle_error, request.levels.gear, request.distance
            ),
        ];
        write(t, &sim.truth.to_yaml(&header))?;
    }
    outln!(
        "simulated {} {} measurements of {} ({used}) -> {}",
        sim.measured,
        a.method,
        nominal.name,
        a.out.display()
    );
    Ok(())
}
