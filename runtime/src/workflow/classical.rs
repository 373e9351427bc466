//! The classical methods' workflow (position, pose): frame form at the
//! registered start, model selection (the gear prior, all, cv), held-out
//! poses and folds.

use crate::calibrate::{self, Settings};
use crate::data::Observations;
use crate::methods::Method;
use crate::methods::classical::{self, Classical};
use crate::model::Model;
use crate::robot::Robot;
use crate::select;

use super::outcome::{Fit, Outcome, Plot, PlotKind};
use super::split::fold_count;
use super::{Error, Load, Request, Select};

pub(super) fn calibrate<L: Load>(
    load: &L,
    file: Model,
    request: &Request,
    progress: &dyn Fn(&str),
) -> Result<Outcome, Error> {
    let orientation = request.method == Method::Pose;
    let table = request.table()?;
    let obs = Observations::from_table(&table, &file, orientation)?;
    let data_notes = table.reading_notes(&file);
    // An instrument on the robot measuring a fixed target: the inverse is
    // the end effector in the target's frame (then the world).
    let obs = if request.invert_poses { obs.inverted() } else { obs };
    // Each free frame is estimated in the form that is well conditioned where
    // the start puts it (the base registered on the measurements, which may
    // see it turned any way): see `crate::frames`.
    let started = {
        let robot = load.load(file.clone());
        let (xi0, _) = classical::initial_xi(&robot, &obs, &file.xi());
        file.with_xi(&xi0)
    };
    let (model, frame_notes) = crate::frames::condition(&file, Some(&started));
    let robot = &load.load(model.clone());
    let settings = Settings {
        sigma_pos: request.sigma_pos,
        sigma_rot: request.sigma_rot,
        rank_tolerance: request.rank_tolerance,
        ..Settings::default()
    };
    let options = Classical {
        orientation,
        loss: request.loss,
        loss_threshold: request.loss_threshold,
        holdout: request.holdout,
        seed: request.seed,
        prior: Vec::new(),
        start: None,
    };
    let check_folds = |k: usize| fold_count(k, obs.len(), "poses");
    let select = request.selection();
    let selection = if select == Select::Cv {
        if request.holdout != 0.0 {
            return Err(Error::Input(
                "--select cv chooses by cross-validation over every pose; use --folds K, not --holdout".into(),
            ));
        }
        let k = check_folds(request.folds.unwrap_or(5))?;
        progress(&format!("selecting the parameters by {k}-fold cross-validation"));
        Some(select::select(robot, &obs, &options, &settings, k)?)
    } else {
        None
    };
    // The gear ratios' prior, from a fit of every identifiable parameter;
    // that fit is the result where the prior would not change it.
    let (gear_prior, full) = if select == Select::Prior {
        progress(&format!("calibrating {} on {} poses", model.name, obs.len()));
        let full = classical::calibrate(robot, &obs, &options, &settings)?;
        match select::gear_prior_of(&model, &full) {
            Some(g) if g.changes_fit() => (Some(g), None),
            g => (g, Some(full)),
        }
    } else {
        (None, None)
    };
    let (options, settings, held_robot) = match (&selection, &gear_prior) {
        (Some(s), _) if !s.held().is_empty() => (options, settings, Some(load.load(s.restrict(&model)))),
        (_, Some(g)) if full.is_none() => {
            let (m, o, s) = g.apply(&model, &options, &settings);
            let held = (!g.held().is_empty()).then(|| load.load(m));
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
    cal.notes.splice(0..0, data_notes.into_iter().chain(frame_notes));
    let cross_validation = match request.folds {
        Some(k) => {
            let k = check_folds(k)?;
            progress(&format!("{k}-fold cross-validation"));
            Some((k, classical::cross_validate(robot, &obs, &options, &settings, k)?))
        }
        None => None,
    };
    let plots = if request.plots {
        plots(robot, &cal, &obs, orientation)
    } else {
        Vec::new()
    };
    let fit = Fit::Classical {
        cal,
        selection,
        gear_prior,
        cross_validation,
    };
    Ok(Outcome::new(request, load.is_generated(robot), model, fit, plots))
}

/// Errors over every pose (held-out ones too), in mm and mrad: registered
/// nominal against calibrated.
fn plots<R: Robot>(
    robot: &R,
    cal: &calibrate::Calibration<classical::ClassicalFit>,
    obs: &Observations,
    orientation: bool,
) -> Vec<Plot> {
    let errors = |xi: &[f64]| {
        let (dp, da) = calibrate::pose_errors(robot, xi, obs);
        let milli = |v: Vec<f64>| v.into_iter().map(|x| x * 1e3).collect::<Vec<_>>();
        (milli(dp), milli(da))
    };
    let (pb, ob) = errors(cal.xi_start());
    let (pa, oa) = errors(cal.xi());
    let nominal = super::outcome::NOMINAL;
    let mut plots = vec![
        Plot::new(
            "position_per_pose.svg",
            PlotKind::Bars { x: "pose" },
            "Position error per pose: registered nominal vs calibrated",
            nominal,
            "mm",
            pb.clone(),
            pa.clone(),
        ),
        Plot::new(
            "position_histogram.svg",
            PlotKind::Histogram,
            "Position error histogram",
            nominal,
            "mm",
            pb,
            pa,
        ),
    ];
    if orientation {
        plots.push(Plot::new(
            "orientation_per_pose.svg",
            PlotKind::Bars { x: "pose" },
            "Orientation error per pose",
            nominal,
            "mrad",
            ob.clone(),
            oa.clone(),
        ));
        plots.push(Plot::new(
            "orientation_histogram.svg",
            PlotKind::Histogram,
            "Orientation error histogram",
            nominal,
            "mrad",
            ob,
            oa,
        ));
    }
    plots
}
