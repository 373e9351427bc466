//! `etalon calibrate`: the calibrated robot and its report from measurements.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use etalon::calibrate::{self, LossKind, Settings};
use etalon::data::Observations;
use etalon::methods::Method;
use etalon::methods::classical::{self, Classical};
use etalon::methods::constrained::{BallDistance, Consistency, Constraint, consistency};
use etalon::methods::vision;
use etalon::model::Unit;
use etalon::{Model, Robot, report};
use etalon_robots::Kinematics;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde_json::json;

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
    /// The robot file's `fixed` flags, per parameter, before `--only`.
    #[arg(skip)]
    file_fixed: Vec<bool>,
    /// What choosing the base's and tool's form changed, for the report.
    #[arg(skip)]
    frame_notes: Vec<String>,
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

/// Options a method does not take are an error, not silently ignored.
fn check_method_options(a: &CalibrateArgs) -> Result<()> {
    let m = a.method;
    let classical = matches!(m, Method::Position | Method::Pose);
    let grouped = m.constraint().is_some();
    let checks: [(&str, bool, bool, &str); 10] = [
        ("--invert-poses", a.invert_poses, m == Method::Pose, "pose"),
        (
            "--holdout",
            a.holdout != 0.0,
            classical || grouped || m == Method::Vision,
            "position, pose, ball, plane, self and vision",
        ),
        (
            "--folds",
            a.folds.is_some(),
            classical || grouped || m == Method::Vision,
            "position, pose, ball, plane, self and vision",
        ),
        ("--loss", a.loss != LossKind::None, classical, "position and pose"),
        ("--select", a.select.is_some(), classical, "position and pose"),
        (
            "--loss-threshold",
            a.loss_threshold.is_some(),
            classical,
            "position and pose",
        ),
        ("--setup", a.setup.is_some(), m == Method::Vision, "vision"),
        ("--setup-out", a.setup_out.is_some(), m == Method::Vision, "vision"),
        (
            "--ball-distance",
            !a.ball_distance.is_empty(),
            m == Method::Ball,
            "ball",
        ),
        (
            "--sigma-rot",
            a.sigma_rot.is_some(),
            matches!(m, Method::Pose | Method::SelfPose),
            "pose and self",
        ),
    ];
    for (option, given, taken, methods) in checks {
        if given && !taken {
            return Err(Failure::Input(format!(
                "{option} is not an option of method {m} (only of {methods})"
            )));
        }
    }
    Ok(())
}

/// The calibrated robot as it is written: with `--only`, the parameters it
/// held are held for this run alone, and the file keeps the `fixed:` list
/// of the robot file it came from.
fn as_written(a: &CalibrateArgs, calibrated: &Model) -> Model {
    let mut m = calibrated.clone();
    for (p, &fixed) in m.params.iter_mut().zip(&a.file_fixed) {
        p.fixed = fixed;
    }
    m
}

pub(crate) fn run(mut a: CalibrateArgs) -> Result<()> {
    let t0 = Instant::now();
    check_method_options(&a)?;
    let mut model = load_robot(&a.robot)?;
    a.file_fixed = model.params.iter().map(|p| p.fixed).collect();
    if !a.only.is_empty() {
        let only: Vec<&str> = a.only.iter().map(String::as_str).collect();
        model.hold_all_but(&only).map_err(Failure::Input)?;
    }
    progress(&format!("reading {}", a.data.display()));
    if a.method == Method::Vision {
        return calibrate_vision(&mut a, model);
    }
    let Some(constraint) = a.method.constraint() else {
        return calibrate_classical(&mut a, model, t0);
    };
    // A free frame is estimated in the form that is well conditioned at its
    // nominal pose (Khalil's six-tuple is singular where the z axes are
    // parallel): see `etalon::frames`.
    let (model, notes) = crate::conditioned(&model);
    a.frame_notes = notes;
    let robot = Kinematics::load(model);
    calibrate_groups(&a, &robot, constraint)
}

/// Classical calibration (position or pose) of `file` (the robot file,
/// with `--only` applied).
fn calibrate_classical(a: &mut CalibrateArgs, file: Model, t0: Instant) -> Result<()> {
    let orientation = a.method == Method::Pose;
    let obs = Observations::read(&a.data, &file, orientation)?;
    // An instrument on the robot measuring a fixed target: the inverse is
    // the end effector in the target's frame (then the world).
    let obs = if a.invert_poses { obs.inverted() } else { obs };
    // Each free frame is estimated in the form that is well conditioned where
    // the start puts it (the base registered on the measurements, which may
    // see it turned any way): see `etalon::frames`.
    let started = {
        let robot = Kinematics::load(file.clone());
        let (xi0, _) = classical::initial_xi(&robot, &obs, &file.xi());
        file.with_xi(&xi0)
    };
    let (model, notes) = etalon::frames::condition(&file, Some(&started));
    a.frame_notes = notes;
    let a = &*a;
    let robot = &Kinematics::load(model.clone());
    if !(0.0..0.9).contains(&a.holdout) {
        return Err(Failure::Input(format!("--holdout {} must be in [0, 0.9)", a.holdout)));
    }
    let l = model.units.to_si(Unit::Length);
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
    let settings = Settings {
        sigma_pos: a.sigma_pos.map(|v| v.si(l)),
        sigma_rot: a.sigma_rot.map(Angle::si),
        rank_tolerance: a.rank_tolerance,
        ..Settings::default()
    };
    let options = Classical {
        orientation,
        loss: a.loss,
        loss_threshold: a.loss_threshold,
        holdout: a.holdout,
        seed: a.seed,
        prior: Vec::new(),
        start: None,
    };
    let select = a.select.as_deref().unwrap_or("prior");
    let selection = if select == "cv" {
        if a.holdout != 0.0 {
            return Err(Failure::Input(
                "--select cv chooses by cross-validation over every pose; use --folds K, not --holdout".into(),
            ));
        }
        let k = a.folds.unwrap_or(5);
        if k < 2 || k > obs.len() {
            return Err(Failure::Input(format!(
                "--folds {k} must be between 2 and the number of poses ({})",
                obs.len()
            )));
        }
        progress(&format!("selecting the parameters by {k}-fold cross-validation"));
        Some(etalon::select::select(robot, &obs, &options, &settings, k)?)
    } else {
        None
    };
    // The gear ratios' prior, from a fit of every identifiable parameter;
    // that fit is the result where the prior would not change it.
    let (gear_prior, full) = if select == "prior" {
        progress(&format!("calibrating {} on {} poses", model.name, obs.len()));
        let full = classical::calibrate(robot, &obs, &options, &settings)?;
        let g = etalon::select::gear_prior_of(&model, &full);
        match g {
            Some(g) if g.changes_fit() => (Some(g), None),
            g => (g, Some(full)),
        }
    } else {
        (None, None)
    };
    let (options, settings, held_robot) = match (&selection, &gear_prior) {
        (Some(s), _) if !s.held().is_empty() => (options, settings, Some(Kinematics::load(s.restrict(&model)))),
        (_, Some(g)) if full.is_none() => {
            let (m, o, s) = g.apply(&model, &options, &settings);
            let held = (!g.held().is_empty()).then(|| Kinematics::load(m));
            (o, s, held)
        }
        _ => (options, settings, None),
    };
    let robot = held_robot.as_ref().unwrap_or(robot);
    let mut cal = match full {
        Some(full) => full,
        None => {
            if gear_prior.is_some() {
                progress("calibrating again with the gear ratios' prior");
            } else {
                progress(&format!("calibrating {} on {} poses", model.name, obs.len()));
            }
            classical::calibrate(robot, &obs, &options, &settings)?
        }
    };
    if let Some(g) = gear_prior.as_ref().filter(|g| g.tau > 0.0 && g.changes_fit()) {
        // The weights the prior is weighed against come from the full fit:
        // estimated there unless given.
        cal.weights_estimated = g.weights_estimated;
    }
    cal.notes.splice(0..0, a.frame_notes.iter().cloned());
    let cv = match a.folds {
        Some(k) if k < 2 || k > obs.len() => {
            return Err(Failure::Input(format!(
                "--folds {k} must be between 2 and the number of poses ({})",
                obs.len()
            )));
        }
        Some(k) => {
            progress(&format!("{k}-fold cross-validation"));
            Some((k, classical::cross_validate(robot, &obs, &options, &settings, k)?))
        }
        None => None,
    };
    let mut json = report::calibration_json(&cal, &model);
    if let Some(sel) = &selection {
        json["selection"] = report::selection_json(&model, sel);
    }
    if let Some(g) = &gear_prior {
        json["gear_prior"] = report::gear_prior_json(g);
    }
    if let Some((k, s)) = &cv {
        json["cross_validation"] = json!({ "folds": k, "errors": report::stats_json(&model, s) });
    }
    json["data"] = json!(a.data.display().to_string());
    json["kinematics"] = json!(if robot.is_generated() {
        "generated"
    } else {
        "interpreted"
    });
    json["seconds"] = json!(t0.elapsed().as_secs_f64());
    if let Some(out) = &a.out {
        let mut header = vec![
            format!(
                "Calibrated by etalon from {} ({} method, {} poses).",
                a.data.display(),
                a.method,
                cal.extra.fit.calibrated.n
            ),
            format!(
                "Position error {:.4} {} RMS (nominal {:.4}); unidentifiable parameters kept at their nominal values.",
                cal.extra.fit.calibrated.pos_rms / l,
                model.units.length_name(),
                cal.extra.fit.nominal.pos_rms / l
            ),
        ];
        if !cal.stop.converged() {
            header.push(format!("WARNING: the solver did not converge: {}", cal.stop.describe()));
        }
        if let Some(w) = &cal.warning {
            header.push(format!("WARNING: {w}"));
        }
        write(out, &as_written(a, &cal.model).to_yaml(&header))?;
    }
    if let Some(r) = &a.report {
        write(r, &serde_json::to_string_pretty(&json)?)?;
    }
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Input(format!("cannot create `{}`: {e}", dir.display())))?;
        // Errors over every pose (held-out ones too), in mm and mrad.
        let errors = |xi: &[f64]| {
            let (dp, da) = calibrate::pose_errors(robot, xi, &obs);
            let milli = |v: Vec<f64>| v.into_iter().map(|x| x * 1e3).collect::<Vec<_>>();
            (milli(dp), milli(da))
        };
        let (pb, ob) = errors(cal.xi_start());
        let (pa, oa) = errors(cal.xi());
        let mut plots = vec![
            (
                "position_per_pose.svg",
                plot::bars(
                    "Position error per pose: registered nominal vs calibrated",
                    "mm",
                    &pb,
                    &pa,
                ),
            ),
            (
                "position_histogram.svg",
                plot::histogram("Position error histogram", "mm", &pb, &pa),
            ),
        ];
        if orientation {
            plots.push((
                "orientation_per_pose.svg",
                plot::bars("Orientation error per pose", "mrad", &ob, &oa),
            ));
            plots.push((
                "orientation_histogram.svg",
                plot::histogram("Orientation error histogram", "mrad", &ob, &oa),
            ));
        }
        for (file, svg) in plots {
            write(&dir.join(file), &svg.map_err(Failure::Input)?)?;
        }
    }
    print_result(a, &json, cal.accepted(), || {
        let mut text = report::calibration_text(&cal, &model);
        if let Some(sel) = &selection {
            text.push_str(&report::selection_text(&model, sel, orientation));
        }
        if let Some(g) = &gear_prior {
            text.push_str(&report::gear_prior_text(g));
        }
        if let Some((k, s)) = &cv {
            text.push_str(&report::cross_validation_text(
                &model,
                *k,
                s,
                &cal.extra.fit.calibrated,
                orientation,
            ));
            text.push('\n');
        }
        text
    })
}

/// The result on standard output (the JSON report or the readable text,
/// then the files written), and the exit status of a calibration.
fn print_result(
    a: &CalibrateArgs,
    json: &serde_json::Value,
    converged: bool,
    text: impl FnOnce() -> String,
) -> Result<()> {
    if a.json {
        outln!("{}", serde_json::to_string_pretty(json)?);
    } else {
        out!("{}", text());
        for path in [&a.out, &a.setup_out, &a.report].into_iter().flatten() {
            outln!("wrote {}", path.display());
        }
        if let Some(dir) = &a.plot {
            outln!("wrote plots in {}", dir.display());
        }
    }
    if converged { Ok(()) } else { Err(Failure::NotConverged) }
}

fn calibrate_groups(
    a: &CalibrateArgs,
    robot: &Kinematics,
    constraint: etalon::methods::constrained::Constraint,
) -> Result<()> {
    let model = robot.model().clone();
    let data = etalon::data::Groups::read(&a.data, &model, a.method.group_column())?;
    let l = model.units.to_si(Unit::Length);
    let ball_distance: Vec<BallDistance> = a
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
    let settings = Settings {
        sigma_pos: a.sigma_pos.map(|v| v.si(l)),
        sigma_rot: a.sigma_rot.map(Angle::si),
        rank_tolerance: a.rank_tolerance,
        ..Settings::default()
    };
    // Whole groups held out (a ball, a plane, a pose group), measured in the
    // form the constraint shows without its unknowns.
    let n_groups = data.n_groups();
    let (order, n_test) = holdout_split(a, n_groups, "groups", 2)?;
    let (test_groups, train_groups) = order.split_at(n_test);
    let mut train_sorted = train_groups.to_vec();
    train_sorted.sort_unstable();
    let fit_data = if n_test > 0 {
        data.subset(&train_sorted)
    } else {
        data.clone()
    };
    for d in &ball_distance {
        for label in [&d.a, &d.b] {
            if !data.labels.contains(label) {
                return Err(Failure::Input(
                    etalon::calibrate::CalibrationError::UnknownBall {
                        label: label.clone(),
                        balls: data.labels.clone(),
                    }
                    .to_string(),
                ));
            }
        }
    }
    // A distance refers to two balls: it counts where both are fitted.
    let distances_in = |g: &etalon::data::Groups| -> Vec<BallDistance> {
        ball_distance
            .iter()
            .filter(|d| g.labels.contains(&d.a) && g.labels.contains(&d.b))
            .cloned()
            .collect()
    };
    progress(&format!(
        "calibrating {} on {} configurations",
        model.name,
        fit_data.len()
    ));
    let mut cal =
        etalon::methods::constrained::calibrate(robot, &fit_data, constraint, &distances_in(&fit_data), &settings)?;
    cal.notes.splice(0..0, a.frame_notes.iter().cloned());
    let mut json = report::group_calibration_json(&cal, &model);
    let mut extra_text = String::new();
    let lu = model.units.length_name();
    let figure = |c: &Consistency| {
        let mut v = json!({ "groups": c.groups, "configurations": c.configurations, "position_rms": c.pos_rms / l });
        if let Some(r) = c.rot_rms {
            v["orientation_rms_deg"] = json!(r.to_degrees());
        }
        v
    };
    let line = |label: &str, c: &Consistency| {
        format!(
            "  {label:<22} {:>10.6} {lu}{}\n",
            c.pos_rms / l,
            c.rot_rms
                .map_or(String::new(), |r| format!("   {:>9.5} deg", r.to_degrees()))
        )
    };
    if n_test > 0 {
        let mut tg = test_groups.to_vec();
        tg.sort_unstable();
        let test = data.subset(&tg);
        let before = consistency(robot, &model.xi(), &test, constraint);
        let after = consistency(robot, cal.xi(), &test, constraint);
        json["holdout"] = json!({
            "measure": constraint.consistency_name(),
            "groups": tg.iter().map(|&g| data.labels[g].clone()).collect::<Vec<_>>(),
            "nominal": figure(&before),
            "calibrated": figure(&after),
        });
        extra_text.push_str(&format!(
            "Held-out groups ({} of {n_groups}: {}), RMS {}:\n",
            tg.len(),
            tg.iter()
                .map(|&g| data.labels[g].as_str())
                .collect::<Vec<_>>()
                .join(", "),
            constraint.consistency_name()
        ));
        extra_text.push_str(&line("nominal", &before));
        extra_text.push_str(&line("calibrated", &after));
    }
    if let Some(k) = a.folds {
        if k < 2 || k > n_groups {
            return Err(Failure::Input(format!(
                "--folds {k} must be between 2 and the number of groups ({n_groups})"
            )));
        }
        progress(&format!("{k}-fold cross-validation over groups"));
        // Each fold's groups measured by the model fitted to the others.
        let (mut sp, mut sr, mut n) = (0.0, 0.0, 0usize);
        for f in 0..k {
            let held: Vec<usize> = order.iter().copied().skip(f).step_by(k).collect();
            let mut rest: Vec<usize> = order.iter().copied().filter(|g| !held.contains(g)).collect();
            rest.sort_unstable();
            let fit = data.subset(&rest);
            let fold =
                etalon::methods::constrained::calibrate(robot, &fit, constraint, &distances_in(&fit), &settings)?;
            let c = consistency(robot, fold.xi(), &data.subset(&held), constraint);
            sp += c.pos_rms.powi(2) * c.configurations as f64;
            sr += c.rot_rms.unwrap_or(0.0).powi(2) * c.configurations as f64;
            n += c.configurations;
        }
        let pooled = Consistency {
            groups: n_groups,
            configurations: n,
            pos_rms: (sp / n as f64).sqrt(),
            rot_rms: constraint_has_orientation(constraint).then(|| (sr / n as f64).sqrt()),
        };
        json["cross_validation"] =
            json!({ "folds": k, "measure": constraint.consistency_name(), "calibrated": figure(&pooled) });
        extra_text.push_str(&format!(
            "{k}-fold cross-validation over groups, RMS {}:\n",
            constraint.consistency_name()
        ));
        extra_text.push_str(&line("calibrated", &pooled));
    }
    if let Some(out) = &a.out {
        let mut header = vec![format!(
            "Calibrated by etalon from {} ({} method, {} configurations).",
            a.data.display(),
            a.method,
            fit_data.len()
        )];
        header.extend(cal.notes.iter().cloned());
        if !cal.accepted() {
            header.push(format!(
                "WARNING: {}",
                cal.warning.clone().unwrap_or_else(|| cal.stop.describe().into())
            ));
        }
        write(out, &as_written(a, &cal.model).to_yaml(&header))?;
    }
    if let Some(r) = &a.report {
        write(r, &serde_json::to_string_pretty(&json)?)?;
    }
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Input(format!("cannot create `{}`: {e}", dir.display())))?;
        // The fitted groups in the form the constraint shows without its
        // unknowns, nominal against calibrated, in mm.
        let errors = |xi: &[f64]| -> Vec<f64> {
            etalon::methods::constrained::configuration_errors(robot, xi, &fit_data, constraint)
                .into_iter()
                .map(|e| e * 1e3)
                .collect()
        };
        let (eb, ea) = (errors(cal.xi_start()), errors(cal.xi()));
        let per_group = |e: &[f64]| -> Vec<f64> {
            (0..fit_data.n_groups())
                .map(|g| {
                    let m = fit_data.members(g);
                    (m.iter().map(|&i| e[i] * e[i]).sum::<f64>() / m.len().max(1) as f64).sqrt()
                })
                .collect()
        };
        let what = constraint.consistency_name();
        let group = match a.method.group_column() {
            "pair" => "pose group",
            g => g,
        };
        let nominal = "before (nominal)";
        for (file, svg) in [
            (
                "per_group.svg",
                plot::bars_over(
                    &format!("RMS {what}, per {group}"),
                    group,
                    nominal,
                    "mm",
                    &per_group(&eb),
                    &per_group(&ea),
                ),
            ),
            (
                "histogram.svg",
                plot::histogram_of(
                    &format!("Histogram of the {what} (per configuration)"),
                    nominal,
                    "mm",
                    &eb,
                    &ea,
                ),
            ),
        ] {
            write(&dir.join(file), &svg.map_err(Failure::Input)?)?;
        }
    }
    print_result(a, &json, cal.accepted(), || {
        report::group_calibration_text(&cal, &model, fit_data.len()) + &extra_text
    })
}

/// Whole items (groups, images) held out by `--holdout`: the items in the
/// seeded shuffled order (the folds use it too) and how many of its first
/// are held out, leaving at least `keep` to fit.
fn holdout_split(a: &CalibrateArgs, n: usize, what: &str, keep: usize) -> Result<(Vec<usize>, usize)> {
    let mut order: Vec<usize> = (0..n).collect();
    order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(a.seed));
    if !(0.0..0.9).contains(&a.holdout) {
        return Err(Failure::Input(format!("--holdout {} must be in [0, 0.9)", a.holdout)));
    }
    if a.holdout == 0.0 {
        return Ok((order, 0));
    }
    if n <= keep {
        return Err(Failure::Input(format!(
            "--holdout holds out whole {what}: {} has {n}, at least {} are needed",
            a.data.display(),
            keep + 1
        )));
    }
    let n_test = ((a.holdout * n as f64).round() as usize).clamp(1, n - keep);
    Ok((order, n_test))
}

fn constraint_has_orientation(c: Constraint) -> bool {
    c == Constraint::Same { orientation: true }
}

/// Vision calibration of `file` (the robot file, with `--only` applied).
fn calibrate_vision(a: &mut CalibrateArgs, file: Model) -> Result<()> {
    let model = file;
    let setup_path = a.setup.as_ref().ok_or_else(|| {
        Failure::Input(
            "method vision needs --setup setup.yaml (image, mounting, a board or target points, intrinsics)".into(),
        )
    })?;
    let setup = etalon::methods::vision::Setup::read(setup_path, &model)?;
    let data = etalon::methods::vision::VisionData::read(&a.data, &model, &setup)?;
    if a.sigma_pos.is_some_and(Length::has_unit) {
        return Err(Failure::Input(
            "--sigma-pos is the pixel noise for method vision: a number without a unit".into(),
        ));
    }
    let settings = Settings {
        sigma_pos: a.sigma_pos.map(Length::value),
        rank_tolerance: a.rank_tolerance,
        ..Settings::default()
    };
    // Whole images held out, measured by their reprojection from the
    // readings alone.
    let n_images = data.q.len();
    let (order, n_test) = holdout_split(a, n_images, "images", 3)?;
    let (test, train) = order.split_at(n_test);
    let (mut test, mut train) = (test.to_vec(), train.to_vec());
    test.sort_unstable();
    train.sort_unstable();
    let fit_data = if n_test > 0 { data.subset(&train) } else { data.clone() };
    // Each free frame is estimated in the form that is well conditioned where
    // the closed-form start puts it (a fixed camera sees the robot's x along
    // its optical axis as often as not): see `etalon::frames`. A start that
    // fails is reported by the calibration itself.
    let started = etalon::methods::vision::started_model(&Kinematics::load(model.clone()), &fit_data, &setup).ok();
    let (model, notes) = etalon::frames::condition(&model, started.as_ref());
    a.frame_notes = notes;
    let a = &*a;
    let robot = &Kinematics::load(model.clone());
    progress(&format!(
        "calibrating {} on {} observed points",
        model.name,
        fit_data.obs.len()
    ));
    let mut cal = etalon::methods::vision::calibrate(robot, &fit_data, &setup, &settings)?;
    cal.notes.splice(0..0, a.frame_notes.iter().cloned());
    let mut json = report::vision_calibration_json(&cal, &model);
    let mut extra_text = String::new();
    if n_test > 0 {
        let held = data.subset(&test);
        let before = vision::reprojection_rms(robot, &held, &setup, &cal.start);
        let after = vision::reprojection_rms(robot, &held, &setup, &cal.estimate);
        json["holdout"] = json!({
            "measure": "reprojection RMS (px)",
            "images": held.labels,
            "start": before,
            "calibrated": after,
        });
        extra_text.push_str(&format!(
            "Held-out images ({} of {n_images}: {}), reprojection RMS:\n  start      {before:>10.3} px\n  calibrated {after:>10.3} px\n",
            held.labels.len(),
            held.labels.join(", ")
        ));
    }
    if let Some(k) = a.folds {
        if k < 2 || k > n_images {
            return Err(Failure::Input(format!(
                "--folds {k} must be between 2 and the number of images ({n_images})"
            )));
        }
        progress(&format!("{k}-fold cross-validation over images"));
        // Each fold's images predicted by the model fitted to the others.
        let (mut sum, mut count) = (0.0, 0usize);
        for f in 0..k {
            let mut held: Vec<usize> = order.iter().copied().skip(f).step_by(k).collect();
            held.sort_unstable();
            let rest: Vec<usize> = (0..n_images).filter(|i| !held.contains(i)).collect();
            let fold = etalon::methods::vision::calibrate(robot, &data.subset(&rest), &setup, &settings)?;
            let test = data.subset(&held);
            let rms = vision::reprojection_rms(robot, &test, &setup, &fold.estimate);
            sum += rms * rms * test.obs.len() as f64;
            count += test.obs.len();
        }
        let pooled = (sum / count as f64).sqrt();
        json["cross_validation"] = json!({ "folds": k, "measure": "reprojection RMS (px)", "calibrated": pooled });
        extra_text.push_str(&format!(
            "{k}-fold cross-validation over images, reprojection RMS:\n  calibrated {pooled:>10.3} px\n"
        ));
    }
    let data = fit_data;
    let header = vec![format!(
        "Calibrated by etalon from {} (vision, {} poses).",
        a.data.display(),
        data.q.len()
    )];
    if let Some(out) = &a.out {
        let mut h = header.clone();
        h.extend(cal.notes.iter().cloned());
        write(out, &as_written(a, &cal.model).to_yaml(&h))?;
    }
    if let Some(out) = &a.setup_out {
        write(
            out,
            &setup.to_yaml(
                &model,
                &vision::intrinsics(&cal),
                &vision::points(&cal),
                vision::board_pose(&cal),
                &header,
            ),
        )?;
    }
    if let Some(r) = &a.report {
        write(r, &serde_json::to_string_pretty(&json)?)?;
    }
    if let Some(dir) = &a.plot {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Input(format!("cannot create `{}`: {e}", dir.display())))?;
        // Pixel errors of the fitted images, at the start and calibrated.
        let (eb, ea) = (
            vision::pixel_errors(robot, &data, &setup, &cal.start),
            vision::pixel_errors(robot, &data, &setup, &cal.estimate),
        );
        let per_image = |e: &[f64]| -> Vec<f64> {
            let mut sum = vec![(0.0, 0usize); data.q.len()];
            for (o, v) in data.obs.iter().zip(e) {
                sum[o.0].0 += v * v;
                sum[o.0].1 += 1;
            }
            sum.iter().map(|(s, n)| (s / (*n).max(1) as f64).sqrt()).collect()
        };
        let start = "before (start)";
        for (file, svg) in [
            (
                "reprojection_per_image.svg",
                plot::bars_over(
                    "Reprojection error per image (RMS): start vs calibrated",
                    "image",
                    start,
                    "px",
                    &per_image(&eb),
                    &per_image(&ea),
                ),
            ),
            (
                "reprojection_histogram.svg",
                // A point the start put behind the camera is no bin.
                plot::histogram_of(
                    "Reprojection error histogram (per point)",
                    start,
                    "px",
                    &eb.iter().copied().filter(|v| *v < 1e5).collect::<Vec<_>>(),
                    &ea,
                ),
            ),
        ] {
            write(&dir.join(file), &svg.map_err(Failure::Input)?)?;
        }
    }
    print_result(a, &json, cal.accepted(), || {
        report::vision_calibration_text(&cal, &model, data.q.len(), data.obs.len()) + &extra_text
    })
}
