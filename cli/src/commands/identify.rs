//! `etalon identify`: what a method can identify, from data or a planned design.

use std::path::PathBuf;

use clap::Args;
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::model::Unit;
use etalon::workflow::{self, IdentifyRequest};
use etalon_robots::Shipped;

use crate::values::{Angle, Length};
use crate::{Result, RobotArg, load_robot};

#[derive(Args)]
pub(crate) struct IdentifyArgs {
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
    #[arg(long, value_name = "LENGTH")]
    noise: Option<Length>,
    /// Orientation noise of the planned measurements (e.g. `0.2mrad`; bare: degrees).
    #[arg(long, value_name = "ANGLE", default_value = "0.01")]
    noise_rot: Angle,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub(crate) fn run(a: IdentifyArgs) -> Result<()> {
    let model = load_robot(&a.robot)?;
    let l = model.units.to_si(Unit::Length);
    let noise = Sigmas {
        pos: a.noise.map_or(etalon::defaults::TRACKER_NOISE_POS, |v| v.si(l)),
        rot: a.noise_rot.si(),
    };
    let request = IdentifyRequest {
        method: a.method,
        data: a.data,
        data_text: None,
        poses: a.poses,
        setup: a.setup,
        rank_tolerance: a.rank_tolerance,
        noise,
    };
    let found = workflow::identify(&Shipped, model, &request)?;
    for n in &found.frame_notes {
        eprintln!("etalon: note: {n}");
    }
    if a.json {
        outln!("{}", found.json_text());
    } else {
        out!("{}", found.text());
    }
    Ok(())
}
