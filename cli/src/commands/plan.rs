//! `etalon plan`: which configurations to measure, and how many.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use etalon::calibrate::Sigmas;
use etalon::methods::Method;
use etalon::model::Unit;
use etalon::plan::{Criterion, Sight};
use etalon::workflow::{self, PlanRequest};
use etalon_robots::Shipped;

use crate::sites::SiteArgs;
use crate::values::{Angle, Length};
use crate::{Failure, Result, RobotArg, load_robot, write};

/// What the plan optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum CriterionArg {
    /// The predicted position accuracy of the calibrated robot on new poses.
    Accuracy,
    /// D-optimality (log det of the information).
    D,
    /// Borm and Menq's O1 (the parameters' effects as independent as can
    /// be, whatever their size).
    O1,
}

#[derive(Args)]
pub(crate) struct PlanArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position, pose, vision (images of the --setup target), ball (at the
    /// --ball centres) or plane (on the --plane patches).
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Camera and target (method vision): image size, intrinsics (a guess),
    /// mounting, the board or points; a board seen by a camera on the robot
    /// needs its pose guess, a fixed camera is where the robot file's base
    /// says (camera_T_0).
    #[arg(long, value_name = "setup.yaml")]
    setup: Option<PathBuf>,
    /// Pixel noise (method vision), standard deviation.
    #[arg(long, default_value_t = etalon::defaults::PIXEL_NOISE)]
    noise_px: f64,
    #[command(flatten)]
    sites: SiteArgs,
    /// Number of configurations to plan.
    #[arg(long)]
    poses: usize,
    /// Candidates to choose from (default 2000; vision 1000, each an image
    /// of the whole target).
    #[arg(long)]
    candidates: Option<usize>,
    /// Distance kept from the joint limits (e.g. `5deg`; bare: degrees).
    #[arg(long, value_name = "ANGLE", default_value = "5")]
    margin: Angle,
    /// Position noise of the instrument (e.g. `0.05mm`; bare: the length unit); default 0.05 mm.
    #[arg(long, value_name = "LENGTH")]
    noise: Option<Length>,
    /// Orientation noise (e.g. `0.01deg`; bare: degrees).
    #[arg(long, value_name = "ANGLE", default_value = "0.01")]
    noise_rot: Angle,
    /// accuracy (default), d or o1.
    #[arg(long, value_enum, default_value = "accuracy")]
    criterion: CriterionArg,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Keep the chosen configurations on the candidates (by default they
    /// are then moved, a joint at a time, where that improves the
    /// criterion; position, pose and vision).
    #[arg(long)]
    no_refine: bool,
    /// Also say how close the plan comes to the best any --poses of the
    /// candidates could predict (an approximate design problem: seconds;
    /// position, pose and vision).
    #[arg(long)]
    bound: bool,
    /// Where the tool point must be: xmin,xmax,ymin,ymax,zmin,zmax in the
    /// robot's world frame (e.g. `0.3,0.6,-0.2,0.2,0.1,0.5`; bare: the
    /// length unit, or each with its unit); the accuracy is predicted there.
    #[arg(long = "box", value_name = "X0,X1,Y0,Y1,Z0,Z1", value_delimiter = ',')]
    workspace: Vec<Length>,
    /// Where the instrument stands (a laser tracker), X,Y,Z in the robot's
    /// world frame (bare: the length unit): only configurations it sees
    /// are planned (see --instrument-range, --sight-cone).
    #[arg(long, value_name = "X,Y,Z", value_delimiter = ',')]
    instrument: Vec<Length>,
    /// The farthest the instrument measures (e.g. `6m`); default: any
    /// distance.
    #[arg(long, value_name = "LENGTH", requires = "instrument")]
    instrument_range: Option<Length>,
    /// The largest angle between the tool's z axis (the reflector's axis)
    /// and the line to the instrument (e.g. `30deg`; bare: degrees);
    /// default: any.
    #[arg(long, value_name = "ANGLE", requires = "instrument")]
    sight_cone: Option<Angle>,
    /// An SVG of the predicted accuracy against the number of poses,
    /// planned and random (mm).
    #[arg(long, value_name = "curve.svg")]
    plot: Option<PathBuf>,
    /// The plan to write (q1..qn in file units), ready for `simulate --q-file`.
    #[arg(long, value_name = "plan.csv")]
    out: PathBuf,
}

pub(crate) fn run(a: PlanArgs) -> Result<()> {
    let model = load_robot(&a.robot)?;
    let l = model.units.to_si(Unit::Length);
    let request = PlanRequest {
        method: a.method,
        poses: a.poses,
        candidates: a.candidates,
        margin: a.margin.si(),
        noise: Sigmas {
            pos: a.noise.map_or(etalon::defaults::TRACKER_NOISE_POS, |v| v.si(l)),
            rot: a.noise_rot.si(),
        },
        noise_px: a.noise_px,
        criterion: match a.criterion {
            CriterionArg::Accuracy => Criterion::Accuracy,
            CriterionArg::D => Criterion::D,
            CriterionArg::O1 => Criterion::O1,
        },
        seed: a.seed,
        refine: !a.no_refine,
        bound: a.bound,
        sight: match a.instrument.as_slice() {
            [] => None,
            [x, y, z] => Some(Sight {
                position: etalon::nalgebra::Vector3::new(x.si(l), y.si(l), z.si(l)),
                range: a.instrument_range.map_or(f64::INFINITY, |v| v.si(l)),
                cone: a.sight_cone.map(|c| c.si()),
            }),
            v => {
                return Err(Failure::Input(format!(
                    "--instrument takes three values X,Y,Z, not {}",
                    v.len()
                )));
            }
        },
        workspace: match a.workspace.as_slice() {
            [] => None,
            [x0, x1, y0, y1, z0, z1] => Some([x0, x1, y0, y1, z0, z1].map(|v| v.si(l))),
            b => {
                return Err(Failure::Input(format!(
                    "--box takes six values xmin,xmax,ymin,ymax,zmin,zmax, not {}",
                    b.len()
                )));
            }
        },
        sites: a.sites.sites(a.method, l)?,
        setup: a.setup.clone(),
    };
    let planned = workflow::plan(&Shipped, model, &request)?;
    for n in &planned.frame_notes {
        eprintln!("etalon: note: {n}");
    }
    write(&a.out, &planned.csv())?;
    out!("{}", planned.text());
    if let Some(path) = &a.plot {
        let c = planned.curves();
        let svg = crate::plot::curves(&c.title, "mm", ("planned", &c.planned), ("random", &c.random))
            .map_err(Failure::Input)?;
        write(path, &svg)?;
    }
    outln!("wrote {}", a.out.display());
    if let Some(path) = &a.plot {
        outln!("wrote {}", path.display());
    }
    Ok(())
}
