//! `etalon plan`: which configurations to measure, and how many.

use std::fmt::Write;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use etalon::Robot;
use etalon::calibrate::Sigmas;
use etalon::methods::Method;
use etalon::model::Unit;
use etalon::plan::{Criterion, PlanOptions, plan};
use etalon_robots::Kinematics;

use crate::values::{Angle, Length};
use crate::{Failure, Result, RobotArg, load_robot, write};

/// What the plan optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub(crate) enum CriterionArg {
    /// The predicted position accuracy of the calibrated robot on new poses.
    Accuracy,
    /// D-optimality (log det of the information).
    D,
}

#[derive(Args)]
pub(crate) struct PlanArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position or pose.
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Number of configurations to plan.
    #[arg(long)]
    poses: usize,
    /// Random candidates to choose from.
    #[arg(long, default_value_t = 2000)]
    candidates: usize,
    /// Distance kept from the joint limits (e.g. `5deg`; bare: degrees).
    #[arg(long, value_name = "ANGLE", default_value = "5")]
    margin: Angle,
    /// Position noise of the instrument (e.g. `0.05mm`; bare: the length unit); default 0.05 mm.
    #[arg(long, value_name = "LENGTH")]
    noise: Option<Length>,
    /// Orientation noise (e.g. `0.01deg`; bare: degrees).
    #[arg(long, value_name = "ANGLE", default_value = "0.01")]
    noise_rot: Angle,
    /// accuracy (default) or d.
    #[arg(long, value_enum, default_value = "accuracy")]
    criterion: CriterionArg,
    /// Random seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The plan to write (q1..qn in file units), ready for `simulate --q-file`.
    #[arg(long, value_name = "plan.csv")]
    out: PathBuf,
}

pub(crate) fn run(a: PlanArgs) -> Result<()> {
    if !matches!(a.method, Method::Position | Method::Pose) {
        return Err(Failure::Input(format!(
            "plan covers the position and pose methods; for {} it is not done yet",
            a.method
        )));
    }
    let robot = Kinematics::load(load_robot(&a.robot)?);
    let model = robot.model().clone();
    let l = model.units.to_si(Unit::Length);
    let orientation = a.method == Method::Pose;
    let opts = PlanOptions {
        candidates: a.candidates,
        margin: a.margin.si(),
        orientation,
        noise: Sigmas {
            pos: a.noise.map_or(0.05e-3, |v| v.si(l)),
            rot: a.noise_rot.si(),
        },
        criterion: match a.criterion {
            CriterionArg::Accuracy => Criterion::Accuracy,
            CriterionArg::D => Criterion::D,
        },
        seed: a.seed,
    };
    let rows = if orientation { 6 } else { 3 };
    if a.candidates < a.poses {
        return Err(Failure::Input(format!(
            "--candidates {} is fewer than --poses {}",
            a.candidates, a.poses
        )));
    }
    let p = plan(&robot, a.poses, &opts).map_err(|e| Failure::Input(e.to_string()))?;
    let min = p.identifiable.len().div_ceil(rows);
    if a.poses < min {
        return Err(Failure::Input(format!(
            "--poses {}: the {} identifiable parameters need at least {min} {} measurements ({rows} rows each)",
            a.poses,
            p.identifiable.len(),
            a.method
        )));
    }
    let n = model.n_readings();
    let mut csv = String::from("id");
    for k in 1..=n {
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
    write(&a.out, &csv)?;
    let lu = model.units.length_name();
    println!(
        "etalon plan: robot {}, method {}, {} configurations from {} candidates ({:?} criterion), {} identifiable parameters",
        model.name,
        a.method,
        p.configs.len(),
        a.candidates,
        a.criterion,
        p.identifiable.len()
    );
    println!("predicted position uncertainty of the calibrated tool point (1 sigma, RMS over new poses, {lu}):");
    println!("     n      planned       random");
    let mut ns: Vec<usize> = [1, 2, 5, 10, 15, 20, 30, 40, 60, 80, 100, 150, 200]
        .into_iter()
        .filter(|&k| k >= min && k < p.planned.len())
        .collect();
    ns.push(p.planned.len());
    for k in ns {
        let r = p.random.get(k - 1).map_or("-".to_string(), |v| format!("{:.6}", v / l));
        println!("  {k:>4}  {:>11.6}  {r:>11}", p.planned[k - 1] / l);
    }
    if let Some(last) = p.planned.last() {
        match p.random.iter().position(|v| v <= last) {
            Some(i) => println!(
                "random configurations reach the {} planned ones' accuracy at {} poses",
                p.planned.len(),
                i + 1
            ),
            None => println!(
                "random configurations do not reach the {} planned ones' accuracy within {} poses",
                p.planned.len(),
                p.random.len()
            ),
        }
    }
    println!("wrote {}", a.out.display());
    Ok(())
}
