//! `etalon compensate`: targets rewritten for a controller that knows only
//! the nominal model (docs/compensation.md), by `etalon::workflow::compensate`.

use etalon::calibrate::Forecast;
use std::path::PathBuf;

use clap::{Args, ValueEnum};
use etalon::Robot;
use etalon::compensate::{Options, Status};
use etalon::model::Unit;
use etalon::workflow;
use etalon_robots::Kinematics;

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

pub(crate) fn run(a: CompensateArgs) -> Result<()> {
    // A calibrated file of a shipped robot runs on its generated code.
    let file = load_robot(&a.robot)?;
    let forecast = Forecast::of(&file);
    let (cal, cal_xi) = Kinematics::load_calibrated(file);
    let nom_arg = RobotArg {
        robot: a.nominal.clone(),
        chain: crate::commands::urdf::ChainArgs {
            base: a.robot.chain.base.clone(),
            tip: a.robot.chain.tip.clone(),
        },
    };
    let nom = Kinematics::load(load_robot(&nom_arg)?);
    let targets = match (&a.targets, &a.program) {
        (Some(f), _) => workflow::Targets::Cartesian(f),
        (None, Some(f)) => workflow::Targets::Program(f),
        (None, None) => unreachable!("clap requires one"),
    };
    let frame = match a.frame {
        TargetFrame::Robot => workflow::TargetFrame::Robot,
        TargetFrame::Measurement => workflow::TargetFrame::Measurement,
    };
    let opts = Options {
        max_condition: a.max_condition,
        ..Options::default()
    };
    let mut out = workflow::compensate(&cal, &cal_xi, &nom, targets, frame, &opts)?;
    if let (None, Some(f)) = (&out.forecast, forecast) {
        out.set_forecast(f, &cal, &cal_xi);
    }
    let cm = cal.model();
    let ls = cm.units.to_si(Unit::Length);
    write(&a.out, &out.csv())?;
    let count = |st: Status| out.count(st);
    let n = out.rows.len();
    let bad = n - count(Status::Ok);
    let worst = out.worst_ok();
    outln!(
        "etalon: compensated {} targets -> {}: {} ok, {} unreachable, {} near singular, {} limit; largest residual of the ok rows {:.1e} {}; generated code: {}",
        n,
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
    if let Some(w) = out.tool_text() {
        eprintln!("etalon: {w}");
    }
    if let Some(f) = out.forecast_text() {
        outln!("etalon: {f}");
    }
    if bad > 0 {
        eprintln!("etalon: {bad} of {} rows are not ok (see the status column)", n);
        return Err(Failure::NotConverged);
    }
    Ok(())
}
