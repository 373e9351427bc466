//! `etalon plan`: which configurations to measure, and how many.

use std::fmt::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use etalon::Robot;
use etalon::calibrate::Sigmas;
use etalon::methods::Method;
use etalon::model::Unit;
use etalon::plan::{Criterion, PlanOptions, Sight, plan, plan_contacts};
use etalon_robots::Kinematics;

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
    #[arg(long, default_value_t = 0.2)]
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
    if !matches!(
        a.method,
        Method::Position | Method::Pose | Method::Vision | Method::Ball | Method::Plane
    ) {
        return Err(Failure::Input(format!(
            "plan covers the position, pose, vision, ball and plane methods; for {} it is not done yet",
            a.method
        )));
    }
    let vision = a.method == Method::Vision;
    if vision && !a.instrument.is_empty() {
        return Err(Failure::Input(
            "--instrument places a tracker; a vision plan's instrument is the camera of --setup".into(),
        ));
    }
    let candidates = a.candidates.unwrap_or(if vision { 1000 } else { 2000 });
    let (model, notes) = crate::conditioned(&load_robot(&a.robot)?);
    for n in notes {
        eprintln!("etalon: note: {n}");
    }
    let robot = Kinematics::load(model);
    let model = robot.model().clone();
    let l = model.units.to_si(Unit::Length);
    let orientation = a.method == Method::Pose;
    let opts = PlanOptions {
        candidates,
        margin: a.margin.si(),
        orientation,
        noise: Sigmas {
            pos: a.noise.map_or(etalon::defaults::TRACKER_NOISE_POS, |v| v.si(l)),
            rot: a.noise_rot.si(),
        },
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
            [x, y, z] => {
                let range = a.instrument_range.map_or(f64::INFINITY, |v| v.si(l));
                let cone = a.sight_cone.map(|c| c.si());
                if range.is_nan() || range <= 0.0 || cone.is_some_and(|c| !c.is_finite() || c <= 0.0) {
                    return Err(Failure::Input(
                        "--instrument-range and --sight-cone must be positive".into(),
                    ));
                }
                Some(Sight {
                    position: etalon::nalgebra::Vector3::new(x.si(l), y.si(l), z.si(l)),
                    range,
                    cone,
                })
            }
            v => {
                return Err(Failure::Input(format!(
                    "--instrument takes three values X,Y,Z, not {}",
                    v.len()
                )));
            }
        },
        workspace: match a.workspace.as_slice() {
            [] => None,
            b if b.len() == 6 => {
                let v: Vec<f64> = b.iter().map(|x| x.si(l)).collect();
                if (0..3).any(|i| v[2 * i].partial_cmp(&v[2 * i + 1]) != Some(std::cmp::Ordering::Less)) {
                    return Err(Failure::Input(format!(
                        "--box: each minimum must be below its maximum (x {}..{}, y {}..{}, z {}..{})",
                        v[0], v[1], v[2], v[3], v[4], v[5]
                    )));
                }
                Some([v[0], v[1], v[2], v[3], v[4], v[5]])
            }
            b => {
                return Err(Failure::Input(format!(
                    "--box takes six values xmin,xmax,ymin,ymax,zmin,zmax, not {}",
                    b.len()
                )));
            }
        },
    };
    if candidates < a.poses {
        return Err(Failure::Input(format!(
            "--candidates {candidates} is fewer than --poses {}",
            a.poses
        )));
    }
    let sites = a.sites.sites(a.method, l)?;
    let grouped = a.method.constraint().is_some();
    if grouped && sites.is_empty() {
        return Err(Failure::Input(format!(
            "method {} plans contacts where they can be made: give each {} (--{} ...)",
            a.method,
            a.method.group_column(),
            a.method.group_column()
        )));
    }
    let setup = match (&a.setup, vision) {
        (Some(path), true) => Some(etalon::methods::vision::Setup::read(path, &model)?),
        (None, true) => {
            return Err(Failure::Input(
                "method vision needs --setup setup.yaml (image, intrinsics, mounting, a board or target points)".into(),
            ));
        }
        _ => None,
    };
    let (p, rows, site_unknowns) = if let Some(setup) = &setup {
        let p = etalon::plan::plan_vision(&robot, a.poses, setup, a.noise_px, &opts)
            .map_err(|e| Failure::Input(e.to_string()))?;
        (p, 0, 0)
    } else if grouped {
        let p = plan_contacts(&robot, a.poses, &sites, &opts).map_err(|e| Failure::Input(e.to_string()))?;
        (p, if a.method == Method::Ball { 3 } else { 1 }, 3 * sites.len())
    } else {
        let p = plan(&robot, a.poses, &opts).map_err(|e| Failure::Input(e.to_string()))?;
        (p, if orientation { 6 } else { 3 }, 0)
    };
    let min = if vision {
        match p.determined {
            Some(m) => m,
            None => {
                return Err(Failure::Input(format!(
                    "--poses {}: {} images do not determine the {} identifiable unknowns (robot, camera, target); plan more",
                    a.poses,
                    a.poses,
                    p.identifiable.len()
                )));
            }
        }
    } else {
        (p.identifiable.len() + site_unknowns).div_ceil(rows)
    };
    if a.poses < min {
        let sites_too = if grouped {
            let n = sites.len();
            format!(
                " and the {site_unknowns} unknowns of {n} {}",
                if n == 1 { "site" } else { "sites" }
            )
        } else {
            String::new()
        };
        return Err(Failure::Input(format!(
            "--poses {}: the {} identifiable parameters{sites_too} need at least {min} {} measurements ({rows} rows each)",
            a.poses,
            p.identifiable.len(),
            a.method
        )));
    }
    let csv = if grouped {
        let groups = etalon::data::Groups {
            group: p
                .labels
                .iter()
                .map(|l| sites.iter().position(|(s, _)| s == l).expect("a planned site"))
                .collect(),
            labels: sites.iter().map(|(l, _)| l.clone()).collect(),
            q: p.configs.clone(),
            lines: vec![0; p.configs.len()],
        };
        groups.to_csv(&model, a.method.group_column())
    } else {
        let mut csv = String::from("id");
        for k in 1..=model.n_readings() {
            let _ = write!(csv, ",q{k}");
        }
        csv.push('\n');
        for (i, q) in p.configs.iter().enumerate() {
            let _ = write!(csv, "{}", i + 1);
            for v in model.readings_from_si(q) {
                let _ = write!(csv, ",{v:?}");
            }
            csv.push('\n');
        }
        csv
    };
    write(&a.out, &csv)?;
    outln!(
        "etalon plan: robot {}, method {}, {} configurations from {} candidates (criterion {}), {} identifiable {}",
        model.name,
        a.method,
        p.configs.len(),
        p.candidates,
        // As the option is written: `--criterion accuracy`.
        a.criterion
            .to_possible_value()
            .map_or(String::new(), |v| v.get_name().to_string()),
        p.identifiable.len(),
        if vision {
            "unknowns (robot, camera, target)"
        } else {
            "parameters"
        }
    );
    // Read by a person: mm, four significant digits (the CSV keeps file units).
    let mm = |v: f64| etalon::report::human::significant(v * 1e3, 4);
    outln!("predicted position uncertainty of the calibrated tool point (1 sigma, RMS over new poses, mm):");
    outln!("     n      planned       random");
    let mut ns: Vec<usize> = [1, 2, 5, 10, 15, 20, 30, 40, 60, 80, 100, 150, 200]
        .into_iter()
        .filter(|&k| k >= min && k < p.planned.len())
        .collect();
    ns.push(p.planned.len());
    for k in ns {
        let r = p.random.get(k - 1).map_or("-".to_string(), |&v| mm(v));
        outln!("  {k:>4}  {:>11}  {r:>11}", mm(p.planned[k - 1]));
    }
    if let Some(last) = p.planned.last() {
        match p.random.iter().position(|v| v <= last) {
            Some(i) => outln!(
                "random configurations reach the {} planned ones' accuracy at {} poses",
                p.planned.len(),
                i + 1
            ),
            None => outln!(
                "random configurations do not reach the {} planned ones' accuracy within {} poses",
                p.planned.len(),
                p.random.len()
            ),
        }
    }
    if let (Some(b), Some(&last)) = (p.bound, p.planned.last()) {
        let by = (last / b - 1.0) * 100.0;
        outln!(
            "no {} of the candidates predict below {}: the plan's {} is {}",
            p.planned.len(),
            etalon::report::human::length(b),
            etalon::report::human::length(last),
            if by >= 0.0 {
                format!("{by:.1} % above")
            } else {
                format!("{:.1} % below, moved off the candidates", -by)
            }
        );
    }
    if let Some(path) = &a.plot {
        let mm = |v: &[f64]| -> Vec<(f64, f64)> {
            v.iter()
                .enumerate()
                .skip(min.saturating_sub(1))
                .map(|(k, x)| ((k + 1) as f64, x * 1e3))
                .collect()
        };
        let svg = crate::plot::curves(
            &format!(
                "Predicted accuracy of the calibrated {} against the number of poses",
                model.name
            ),
            "mm",
            ("planned", &mm(&p.planned)),
            ("random", &mm(&p.random)),
        )
        .map_err(Failure::Input)?;
        write(path, &svg)?;
    }
    outln!("wrote {}", a.out.display());
    if let Some(path) = &a.plot {
        outln!("wrote {}", path.display());
    }
    Ok(())
}
