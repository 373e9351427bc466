//! Calibrates the robot this crate compiles (`robots/puma560.yaml` of the
//! workspace) from a measurement file, through `etalon::workflow`: the same
//! steps, files and report as `etalon calibrate --robot robots/puma560.yaml`.
//!
//! ```text
//! calibrate-crate METHOD DATA.csv OUT.yaml REPORT.json
//!     [--setup SETUP.yaml] [--setup-out CAMERA.yaml] [--ball-distance A,B,METRES]
//! ```
//!
//! Exit status 0 for an accepted calibration, 1 for one that is not (its
//! files are written, marked so), 2 for bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use etalon::Robot;
use etalon::methods::constrained::BallDistance;
use etalon::workflow::{self, Compiled, Request};

/// The robot, compiled from its table: forward kinematics and analytic
/// derivatives, unrolled.
#[etalon::robot("../../robots/puma560.yaml")]
pub struct Puma;

fn main() -> ExitCode {
    match run(std::env::args().skip(1).collect()) {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::from(1),
        Err(e) => {
            eprintln!("calibrate-crate: error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Calibrates as the arguments say; whether the result is accepted.
fn run(args: Vec<String>) -> Result<bool, String> {
    let usage = "usage: calibrate-crate METHOD DATA.csv OUT.yaml REPORT.json [--setup S] [--setup-out S] [--ball-distance A,B,D]";
    let [method, data, out, report, options @ ..] = args.as_slice() else {
        return Err(usage.into());
    };
    let mut request = Request::new(method.parse()?, data);
    let mut setup_out = None;
    let mut rest = options.iter();
    while let Some(option) = rest.next() {
        let value = rest.next().ok_or_else(|| format!("{option} needs a value; {usage}"))?;
        match option.as_str() {
            "--setup" => request.setup = Some(PathBuf::from(value)),
            "--setup-out" => setup_out = Some(PathBuf::from(value)),
            "--ball-distance" => {
                let [a, b, d] = value.split(',').collect::<Vec<_>>()[..] else {
                    return Err(format!("--ball-distance takes A,B,D (metres), not `{value}`"));
                };
                request.ball_distances.push(BallDistance {
                    a: a.into(),
                    b: b.into(),
                    distance: d.parse().map_err(|e| format!("--ball-distance `{value}`: {e}"))?,
                    sigma: None,
                });
            }
            _ => return Err(format!("unknown option `{option}`; {usage}")),
        }
    }
    // The compiled code runs wherever the calibration estimates the robot's
    // own table; a frame rewritten in another form runs on the chain.
    let outcome = workflow::calibrate(&Compiled::Generated(Puma), Puma.model().clone(), &request)
        .map_err(|e| e.to_string())?;
    print!("{}", outcome.text());
    outcome
        .write(Some(out.as_ref()), setup_out.as_deref(), Some(report.as_ref()))
        .map_err(|e| e.to_string())?;
    Ok(outcome.accepted())
}
