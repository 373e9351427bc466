//! `etalon fk`: the pose (and joint Jacobian) for given readings.

use std::path::PathBuf;

use clap::Args;
use etalon::Robot;
use etalon::calibrate::{EXTRAPOLATION, Forecast};
use etalon::data::Table;
use etalon::model::Unit;
use etalon::report::human;
use etalon_robots::Kinematics;
use serde_json::json;

use crate::{Failure, Result, RobotArg, load_robot};

#[derive(Args)]
pub(crate) struct FkArgs {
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

pub(crate) fn run(a: FkArgs) -> Result<()> {
    let robot = Kinematics::load(load_robot(&a.robot)?);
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
    let xi = model.xi();
    let prep = robot.prepare(&xi);
    // A calibrated robot file says how well it predicts each configuration.
    let forecast = Forecast::of(model).map(|f| (f.std(&robot, &xi, &configs), f));
    let ls = 1.0 / model.units.to_si(Unit::Length);
    let scales = model.reading_scales();
    let mut jac = vec![[0.0; 6]; n];
    for (i, q) in configs.iter().enumerate() {
        let predicted = forecast
            .as_ref()
            .map(|(std, f)| (std[i], f.beyond(std[i]), f.measured()));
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
                    .map(|k| jac[k][r] * scales[k] * if r < 3 { ls } else { 1.0 })
                    .collect()
            })
            .collect();
        if a.json {
            let mut obj =
                json!({ "q": model.readings_from_si(q), "T": rows, "length_unit": model.units.length_name() });
            if a.jacobian {
                obj["jacobian"] = json!(jrows);
            }
            if let Some((std, beyond, _)) = predicted {
                obj["predicted_std"] = json!(std * ls);
                obj["beyond_measured"] = json!(beyond);
            }
            outln!("{obj}");
        } else {
            let qf: Vec<String> = model.readings_from_si(q).iter().map(|v| format!("{v}")).collect();
            outln!("q = [{}]", qf.join(", "));
            for r in &rows {
                outln!("  {:>14.9} {:>14.9} {:>14.9} {:>14.9}", r[0], r[1], r[2], r[3]);
            }
            if let Some((std, beyond, there)) = predicted {
                let (std, there) = (human::length(std), human::length(there));
                if beyond {
                    outln!(
                        "  predicted position deviation {std}: BEYOND what the calibration measured (over {EXTRAPOLATION} x the {there} it reached there); measure near here and calibrate again"
                    );
                } else {
                    outln!("  predicted position deviation {std} (the calibration reached {there} where it measured)");
                }
            }
            if a.jacobian {
                outln!(
                    "  joint Jacobian (rows dx dy dz [{}], wx wy wz [rad], per reading unit):",
                    model.units.length_name()
                );
                for r in &jrows {
                    let cells: Vec<String> = r.iter().map(|v| format!("{v:>12.6}")).collect();
                    outln!("  {}", cells.join(" "));
                }
            }
        }
    }
    Ok(())
}
