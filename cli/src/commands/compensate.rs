//! `etalon compensate`: targets rewritten for a controller that knows only
//! the nominal model (docs/compensation.md).

use std::fmt::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use etalon::compensate::{Options, Status, Target, compensate_xi};
use etalon::data::Table;
use etalon::methods::classical::register;
use etalon::model::Unit;
use etalon::nalgebra::Vector3;
use etalon::{Pose, Robot};
use etalon_robots::Kinematics;
use rand::{Rng, SeedableRng};

use crate::{Failure, Result, RobotArg, load_robot, write};

/// The frame the targets are given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum TargetFrame {
    /// The robot's own frame, the nominal controller's: the calibrated model
    /// is registered onto the nominal one (best fit over the workspace).
    Robot,
    /// The measurement frame of the calibration (the calibrated base as is).
    Measurement,
}

#[derive(Args)]
pub(crate) struct CompensateArgs {
    /// The calibrated robot file.
    #[command(flatten)]
    robot: RobotArg,
    /// The nominal robot file: the model the controller runs.
    #[arg(long, value_name = "nominal.yaml")]
    nominal: String,
    /// Cartesian targets: x,y,z (file length unit) and optionally qw,qx,qy,qz
    /// and q1..qn (the nominal controller's joint values: they choose the branch).
    #[arg(
        long,
        value_name = "targets.csv",
        conflicts_with = "program",
        required_unless_present = "program"
    )]
    targets: Option<PathBuf>,
    /// A joint-space program q1..qn taught on the nominal model: its intended
    /// poses are the nominal FK of its rows.
    #[arg(long, value_name = "joints.csv")]
    program: Option<PathBuf>,
    /// Frame of the targets.
    #[arg(long, value_enum, default_value = "robot")]
    frame: TargetFrame,
    /// Largest condition number of the joint Jacobian before `near singular`.
    #[arg(long, default_value_t = 1e3)]
    max_condition: f64,
    /// The compensated program (CSV).
    #[arg(long, value_name = "compensated.csv")]
    out: PathBuf,
}

/// The rigid transform that takes the calibrated model's world onto the
/// nominal's: the best fit of three points on the tool over 500 poses.
fn registration(cal: &Kinematics, cal_xi: &[f64], nom: &Kinematics) -> Result<Pose> {
    let (cp, np) = (cal.prepare(cal_xi), nom.prepare(&nom.model().xi()));
    let limits = nom.model().reading_limits();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..500 {
        let q: Vec<f64> = limits.iter().map(|(lo, hi)| rng.random_range(*lo..=*hi)).collect();
        let (pc, pn) = (cal.pose(&cp, &q), nom.pose(&np, &q));
        for off in [
            Vector3::zeros(),
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.0, 0.1, 0.0),
        ] {
            a.push(pc.transform_point(&off));
            b.push(pn.transform_point(&off));
        }
    }
    register(&a, &b).ok_or_else(|| Failure::Input("cannot register the calibrated model onto the nominal one".into()))
}

pub(crate) fn run(a: CompensateArgs) -> Result<()> {
    // A calibrated file of a shipped robot runs on its generated code.
    let (cal, cal_xi) = Kinematics::load_calibrated(load_robot(&a.robot)?);
    let nom_arg = RobotArg {
        robot: a.nominal.clone(),
        chain: crate::commands::urdf::ChainArgs {
            base: a.robot.chain.base.clone(),
            tip: a.robot.chain.tip.clone(),
        },
    };
    let nom = Kinematics::load(load_robot(&nom_arg)?);
    let (cm, nm) = (cal.model(), nom.model());
    if cm.n_readings() != nm.n_readings() {
        return Err(Failure::Input(format!(
            "the calibrated robot has {} readings, the nominal {}: they are not the same robot",
            cm.n_readings(),
            nm.n_readings()
        )));
    }
    let ls = cm.units.to_si(Unit::Length);
    let nprep = nom.prepare(&nm.xi());
    let table = match (&a.targets, &a.program) {
        (Some(f), _) | (None, Some(f)) => Table::read(f)?,
        (None, None) => unreachable!("clap requires one"),
    };
    let mut targets: Vec<Target> = Vec::with_capacity(table.len());
    let orientation;
    if a.program.is_some() {
        orientation = true;
        for q in table.readings(nm)? {
            targets.push(Target::pose(nom.pose(&nprep, &q), Some(q)));
        }
    } else {
        let col = |n: &str| table.require(n, "a target is x,y,z[,qw,qx,qy,qz][,q1..qn]");
        let (cx, cy, cz) = (col("x")?, col("y")?, col("z")?);
        let quat = ["qw", "qx", "qy", "qz"].map(|n| table.column(n));
        orientation = quat.iter().any(Option::is_some);
        let quat = if orientation {
            Some(
                ["qw", "qx", "qy", "qz"]
                    .map(col)
                    .into_iter()
                    .collect::<std::result::Result<Vec<_>, _>>()?,
            )
        } else {
            None
        };
        let hints = if table.column("q1").is_some() {
            Some(table.readings(nm)?)
        } else {
            None
        };
        for r in 0..table.len() {
            let p = Vector3::new(table.number(r, cx)?, table.number(r, cy)?, table.number(r, cz)?) * ls;
            let hint = hints.as_ref().map(|h| h[r].clone());
            targets.push(match &quat {
                Some(c) => {
                    let rot = table.unit_quaternion(r, [c[0], c[1], c[2], c[3]])?;
                    Target::pose(Pose::from_parts(rot, p), hint)
                }
                None => Target::position(p, hint),
            });
        }
    }
    // Targets into the calibrated model's world.
    let to_cal = match a.frame {
        TargetFrame::Robot => registration(&cal, &cal_xi, &nom)?.inverse(),
        TargetFrame::Measurement => Pose::identity(),
    };
    for t in &mut targets {
        t.pose = to_cal.compose(&t.pose);
    }
    let opts = Options {
        max_condition: a.max_condition,
        ..Options::default()
    };
    let out = compensate_xi(&cal, &cal_xi, &nom, &nm.xi(), &targets, &opts);
    // The CSV: readings in file units, the filtered target in the nominal frame.
    let n = cm.n_readings();
    let mut s = String::new();
    let qs: Vec<String> = (1..=n).map(|k| format!("q{k}")).collect();
    let _ = write!(s, "row,status,{},x,y,z", qs.join(","));
    if orientation {
        s.push_str(",qw,qx,qy,qz");
    }
    s.push_str(",error_position,error_orientation,condition,iterations\n");
    let au = cm.units.to_si(Unit::Angle);
    for (i, c) in out.iter().enumerate() {
        let q = cm.readings_from_si(&c.q);
        let _ = write!(s, "{},{}", i + 1, c.status.as_str());
        for v in q {
            let _ = write!(s, ",{v:?}");
        }
        let p = c.filtered.pos / ls;
        let _ = write!(s, ",{:?},{:?},{:?}", p.x, p.y, p.z);
        if orientation {
            let [w, x, y, z] = c.filtered.quaternion();
            let _ = write!(s, ",{w:?},{x:?},{y:?},{z:?}");
        }
        let _ = writeln!(
            s,
            ",{:e},{:e},{:.1},{}",
            c.position_error / ls,
            c.orientation_error / au,
            c.condition,
            c.iterations
        );
    }
    write(&a.out, &s)?;
    let count = |st: Status| out.iter().filter(|c| c.status == st).count();
    let bad = out.len() - count(Status::Ok);
    let worst = out
        .iter()
        .filter(|c| c.status == Status::Ok)
        .map(|c| c.position_error)
        .fold(0.0f64, f64::max);
    outln!(
        "etalon: compensated {} targets -> {}: {} ok, {} unreachable, {} near singular, {} limit; largest residual of the ok rows {:.1e} {}; generated code: {}",
        out.len(),
        a.out.display(),
        count(Status::Ok),
        count(Status::Unreachable),
        count(Status::NearSingular),
        count(Status::Limit),
        worst / ls,
        cm.units.length_name(),
        if cal.is_generated() {
            "yes"
        } else {
            "no (interpreted chain)"
        }
    );
    if bad > 0 {
        eprintln!("etalon: {bad} of {} rows are not ok (see the status column)", out.len());
        return Err(Failure::NotConverged);
    }
    Ok(())
}
