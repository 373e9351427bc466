//! `etalon calibrate`: the calibrated robot and its report from measurements.

use std::path::PathBuf;

use clap::Args;
use etalon::calibrate::LossKind;
use etalon::methods::Method;
use etalon::methods::constrained::BallDistance;
use etalon::model::Unit;
use etalon::workflow::{self, Outcome, PlotKind, Request, Select};
use etalon_robots::Shipped;

use crate::values::{Angle, Length};
use crate::{Failure, Result, RobotArg, load_robot, plot, progress, write};

#[derive(Args)]
pub(crate) struct CalibrateArgs {
    #[command(flatten)]
    robot: RobotArg,
    /// position, pose, vision, ball, plane, self or self-position.
    #[arg(long, default_value = "pose")]
    method: Method,
    /// Measurements (CSV: q1..qn, x,y,z[, qw,qx,qy,qz]).
    #[arg(long, value_name = "data.csv")]
    data: PathBuf,
    /// Calibrated robot to write (YAML, same schema).
    #[arg(long, value_name = "calibrated.yaml")]
    out: Option<PathBuf>,
    /// Known distance between two balls' centres (method ball), the length
    /// reference: A,B,D (e.g. `1,2,50mm`; bare: the length unit), held
    /// exactly, or A,B,D,SIGMA with its standard uncertainty. Repeat it for
    /// several (one per placement of a plate, say).
    #[arg(long, value_name = "A,B,D[,SIGMA]")]
    ball_distance: Vec<String>,
    /// Camera and target setup with the initial guesses (method vision).
    #[arg(long, value_name = "setup.yaml")]
    setup: Option<PathBuf>,
    /// Calibrated camera and target to write (method vision, setup schema).
    #[arg(long, value_name = "camera.yaml")]
    setup_out: Option<PathBuf>,
    /// JSON report to write.
    #[arg(long, value_name = "report.json")]
    report: Option<PathBuf>,
    /// Folder for SVG plots of the residuals before and after.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Robust loss: none, huber or cauchy.
    #[arg(long, default_value = "none")]
    loss: LossKind,
    /// Robust loss threshold on the whitened residual norm of a pose.
    #[arg(long)]
    loss_threshold: Option<f64>,
    /// Position standard deviation (e.g. `0.05mm`; bare: the robot file's length unit; method
    /// vision: pixels); estimated from the data if absent.
    #[arg(long, value_name = "LENGTH")]
    sigma_pos: Option<Length>,
    /// Orientation standard deviation (e.g. `0.01deg`, `0.2mrad`; bare: degrees); estimated from
    /// the data if absent.
    #[arg(long, value_name = "ANGLE")]
    sigma_rot: Option<Angle>,
    /// Fraction of the poses kept out of the fit for validation.
    #[arg(long, default_value_t = 0.0)]
    holdout: f64,
    /// Seed of the held-out split and of the cross-validation folds.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Also K-fold cross-validate: each pose predicted by a model calibrated without it.
    #[arg(long, value_name = "K")]
    folds: Option<usize>,
    /// Refit only these parameters and hold the rest where the robot file
    /// has them, e.g. `base,tool` to re-register a calibrated robot after
    /// the instrument or the tool moved (names or kinds as in `fixed:`).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    only: Vec<String>,
    /// Rank threshold relative to the largest singular value.
    #[arg(long, default_value_t = 1e-8)]
    rank_tolerance: f64,
    /// How much of the model the data support (methods position and pose):
    /// `prior` (default): the gear ratios get a prior whose width is
    /// estimated from the data (empirical Bayes; none where the data show no
    /// gear error: the gears are then held); `all`: every identifiable
    /// parameter, plain least squares; `cv`: the set, nested strongest
    /// first or with the gears held, whose K-fold cross-validated
    /// prediction of left-out poses beats all's by more than its standard
    /// error (--folds K, default 5).
    #[arg(long, value_parser = ["prior", "all", "cv"])]
    select: Option<String>,
    /// Print the report as JSON instead of the summary.
    #[arg(long)]
    json: bool,
    /// Method pose: each measured pose is the target in the instrument's
    /// frame with the instrument on the robot (a camera on the flange and
    /// the board's pose in it, as solvePnP gives it): invert them, the
    /// target's frame is then the world and the instrument the tool.
    #[arg(long)]
    invert_poses: bool,
}

/// The request the options make, in SI units of `model` (the robot file).
fn request(a: &CalibrateArgs, model: &etalon::Model) -> Result<Request> {
    if a.setup_out.is_some() && a.method != Method::Vision {
        return Err(Failure::Input(format!(
            "--setup-out is not an option of method {} (only of vision)",
            a.method
        )));
    }
    let l = model.units.to_si(Unit::Length);
    // Values as given, checked before their conversion so that the message
    // names what the user wrote.
    for (name, v) in [
        ("--sigma-pos", a.sigma_pos.map(Length::value)),
        ("--sigma-rot", a.sigma_rot.map(Angle::degrees)),
        ("--loss-threshold", a.loss_threshold),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(Failure::Input(format!("{name} must be a positive number, not {v}")));
        }
    }
    let sigma_pos = if a.method == Method::Vision {
        if a.sigma_pos.is_some_and(Length::has_unit) {
            return Err(Failure::Input(
                "--sigma-pos is the pixel noise for method vision: a number without a unit".into(),
            ));
        }
        a.sigma_pos.map(Length::value)
    } else {
        a.sigma_pos.map(|v| v.si(l))
    };
    let ball_distances = a
        .ball_distance
        .iter()
        .map(|text| {
            let parts: Vec<&str> = text.split(',').map(str::trim).collect();
            let length = |t: &str| -> Result<f64> {
                let v: Length = t
                    .parse()
                    .map_err(|e| Failure::Input(format!("--ball-distance `{text}`: {e}")))?;
                Ok(v.si(l))
            };
            match parts.as_slice() {
                [x, y, d] | [x, y, d, _] => Ok(BallDistance {
                    a: x.to_string(),
                    b: y.to_string(),
                    distance: length(d)?,
                    sigma: parts.get(3).map(|s| length(s)).transpose()?,
                }),
                _ => Err(Failure::Input(format!(
                    "--ball-distance takes A,B,D or A,B,D,SIGMA, not `{text}`"
                ))),
            }
        })
        .collect::<Result<_>>()?;
    Ok(Request {
        method: a.method,
        data: a.data.clone(),
        data_text: None,
        setup: a.setup.clone(),
        ball_distances,
        loss: a.loss,
        loss_threshold: a.loss_threshold,
        sigma_pos,
        sigma_rot: a.sigma_rot.map(Angle::si),
        holdout: a.holdout,
        seed: a.seed,
        folds: a.folds,
        only: a.only.clone(),
        rank_tolerance: a.rank_tolerance,
        select: a
            .select
            .as_deref()
            .map(|s| s.parse::<Select>())
            .transpose()
            .map_err(Failure::Input)?,
        invert_poses: a.invert_poses,
        plots: a.plot.is_some(),
    })
}

pub(crate) fn run(a: CalibrateArgs) -> Result<()> {
    let model = load_robot(&a.robot)?;
    let request = request(&a, &model)?;
    let outcome = workflow::calibrate_with_progress(&Shipped, model, &request, &progress)?;
    outcome.write(a.out.as_deref(), a.setup_out.as_deref(), a.report.as_deref())?;
    if let Some(dir) = &a.plot {
        write_plots(dir, &outcome)?;
    }
    print_result(&a, &outcome)
}

/// The outcome's before/after plots as SVG files in `dir`.
fn write_plots(dir: &std::path::Path, outcome: &Outcome) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Failure::Input(format!("cannot create `{}`: {e}", dir.display())))?;
    for p in &outcome.plots {
        let svg = match p.kind {
            PlotKind::Bars { x } => plot::bars_over(&p.title, x, p.before_label, p.unit, &p.before, &p.after),
            PlotKind::Histogram => plot::histogram_of(&p.title, p.before_label, p.unit, &p.before, &p.after),
        };
        write(&dir.join(p.file), &svg.map_err(Failure::Input)?)?;
    }
    Ok(())
}

/// The result on standard output (the JSON report or the readable text,
/// then the files written), and the exit status of a calibration.
fn print_result(a: &CalibrateArgs, outcome: &Outcome) -> Result<()> {
    if a.json {
        outln!("{}", outcome.json_text());
    } else {
        out!("{}", outcome.text());
        for path in [&a.out, &a.setup_out, &a.report].into_iter().flatten() {
            outln!("wrote {}", path.display());
        }
        if let Some(dir) = &a.plot {
            outln!("wrote plots in {}", dir.display());
        }
    }
    if outcome.accepted() {
        Ok(())
    } else {
        Err(Failure::NotConverged)
    }
}
