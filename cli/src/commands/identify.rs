//! `etalon identify`: what a method can identify, from data or a planned design.

use std::path::PathBuf;

use clap::Args;
use etalon::calibrate::{self, Settings};
use etalon::data::Observations;
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::model::Unit;
use etalon::{Model, Robot, report};
use etalon_robots::Kinematics;
use etalon_sim::{self as simulate};
use rand::SeedableRng;
use serde_json::json;

use crate::values::{Angle, Length};
use crate::{Failure, Result, RobotArg, load_robot};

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
    let (model, notes) = crate::conditioned(&load_robot(&a.robot)?);
    for n in notes {
        eprintln!("etalon: note: {n}");
    }
    let robot = Kinematics::load(model);
    let model = robot.model();
    let orientation = a.method == Method::Pose;
    if a.method == Method::Vision {
        let setup_path = a
            .setup
            .as_ref()
            .ok_or_else(|| Failure::Input("method vision needs --setup setup.yaml".into()))?;
        let data_path = a
            .data
            .as_ref()
            .ok_or_else(|| Failure::Input("method vision needs --data (pose,point,u,v,q1..qn)".into()))?;
        let setup = etalon::methods::vision::Setup::read(setup_path, model)?;
        let data = etalon::methods::vision::VisionData::read(data_path, model, &setup)?;
        let settings = Settings {
            rank_tolerance: a.rank_tolerance,
            sigma_pos: Some(1.0),
            solver: etalon::solve::Options {
                max_iterations: 0,
                ..Default::default()
            },
            ..Settings::default()
        };
        let cal = etalon::methods::vision::calibrate(&robot, &data, &setup, &settings)?;
        if a.json {
            let mut v = report::identifiability_json(&cal.identifiability);
            v["robot"] = json!(model.name);
            v["method"] = json!("vision");
            v["notes"] = json!(cal.notes);
            outln!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            out!(
                "{}",
                report::identifiability_text(
                    &cal.identifiability,
                    &format!(
                        "etalon identify: robot {}, method vision, from {}",
                        model.name,
                        data_path.display()
                    )
                )
            );
            for n in &cal.notes {
                outln!("note: {n}");
            }
        }
        return Ok(());
    }
    if let Some(constraint) = a.method.constraint() {
        let (data, source) = match &a.data {
            Some(path) => (
                etalon::data::Groups::read(path, model, a.method.group_column())?,
                path.display().to_string(),
            ),
            None => {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(etalon::defaults::DESIGN_SEED);
                let xi = model.xi();
                let groups = (a.poses / 10).max(2);
                let data = match constraint {
                    etalon::methods::constrained::Constraint::Ball => {
                        simulate::ball_groups(&robot, &xi, groups, 10, 0.0, &mut rng).map(|(g, _)| g)
                    }
                    etalon::methods::constrained::Constraint::Plane => {
                        simulate::plane_groups(&robot, &xi, groups, 10, 0.0, &mut rng).map(|(g, _)| g)
                    }
                    etalon::methods::constrained::Constraint::Same { orientation } => simulate::same_pose_groups(
                        &robot,
                        &xi,
                        a.poses / 3,
                        3,
                        orientation,
                        Sigmas { pos: 0.0, rot: 0.0 },
                        &mut rng,
                    ),
                }
                .map_err(Failure::Input)?;
                (
                    data,
                    format!("{} simulated configurations of the nominal robot", a.poses),
                )
            }
        };
        let (id, notes) = etalon::methods::constrained::identifiability(&robot, &data, constraint, a.rank_tolerance);
        return print_identifiability(&a, model, &id, &source, &notes, &[], json!({}));
    }
    let l = model.units.to_si(Unit::Length);
    let noise = Sigmas {
        pos: a.noise.map_or(etalon::defaults::TRACKER_NOISE_POS, |v| v.si(l)),
        rot: a.noise_rot.si(),
    };
    if !(noise.pos.is_finite() && noise.pos > 0.0 && noise.rot.is_finite() && noise.rot > 0.0) {
        return Err(Failure::Input(
            "--noise and --noise-rot must be positive numbers".into(),
        ));
    }
    let (obs, xi, source) = match &a.data {
        Some(path) => {
            let obs = Observations::read(path, model, orientation)?;
            let (xi, _) = etalon::methods::classical::initial_xi(&robot, &obs, &model.xi());
            (obs, xi, path.display().to_string())
        }
        None => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(etalon::defaults::DESIGN_SEED);
            let configs = simulate::random_configurations(model, a.poses.max(1), &mut rng);
            let xi = model.xi();
            let obs = simulate::measure(
                &robot,
                &xi,
                &configs,
                orientation,
                Sigmas { pos: 0.0, rot: 0.0 },
                &mut rng,
            );
            (
                obs,
                xi,
                format!("{} random configurations within the joint limits", a.poses.max(1)),
            )
        }
    };
    // One linearisation serves the analysis and the expected accuracy.
    let parts = calibrate::RegressorParts::new(&robot, &obs, &xi, orientation);
    let w = parts.weighted(etalon::defaults::ANALYSIS_WEIGHTS);
    let typical = etalon::identify::robot_typical_errors(model);
    let id = etalon::identify::analyse(&w, &model.free_names(), &typical, obs.len(), a.rank_tolerance);
    let expected = parts.expected_accuracy(&robot, &obs.q, &id.kept, noise);
    let notes = report::method_notes(&id);
    let mut lines =
        vec!["weights for this analysis: 1 mm per position coordinate, 1 mrad per orientation component".to_string()];
    let noise_words = if orientation {
        format!(
            "{} and {}",
            report::human::length(noise.pos),
            report::human::angle(noise.rot)
        )
    } else {
        report::human::length(noise.pos)
    };
    if let Some(e) = expected {
        lines.push(format!(
            "expected position uncertainty after calibrating on these poses with noise {noise_words} (1 sigma): RMS {}, max {}",
            report::human::length(e.rms),
            report::human::length(e.max)
        ));
    }
    let extra = json!({
        "expected_position_std": expected.map(|e| json!({"rms": e.rms / l, "max": e.max / l, "unit": model.units.length_name()})),
        "planned_noise": { "position": noise.pos / l, "orientation_deg": a.noise_rot.degrees() },
    });
    print_identifiability(&a, model, &id, &source, &notes, &lines, extra)
}

/// The identifiability report, as JSON or text with its notes.
fn print_identifiability(
    a: &IdentifyArgs,
    model: &Model,
    id: &etalon::identify::Identifiability,
    source: &str,
    notes: &[String],
    lines: &[String],
    extra: serde_json::Value,
) -> Result<()> {
    if a.json {
        let mut v = report::identifiability_json(id);
        v["robot"] = json!(model.name);
        v["method"] = json!(a.method.name());
        v["source"] = json!(source);
        v["notes"] = json!(notes);
        if let serde_json::Value::Object(fields) = extra {
            for (k, x) in fields {
                v[k] = x;
            }
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let title = format!(
            "etalon identify: robot {}, method {}, from {source}",
            model.name, a.method
        );
        out!("{}", report::identifiability_text(id, &title));
        for n in notes {
            outln!("note: {n}");
        }
        for line in lines {
            outln!("{line}");
        }
    }
    Ok(())
}
