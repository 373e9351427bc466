//! The grouped methods' workflow (ball, plane, self): whole groups held
//! out and cross-validated, measured in the form the constraint shows
//! without its unknowns.

use crate::calibrate::{CalibrationError, Settings};
use crate::data::Groups;
use crate::methods::constrained::{self, BallDistance, Consistency, Constraint, consistency};
use crate::model::Model;
use crate::robot::Robot;

use super::outcome::{Fit, GroupHoldout, Outcome, Plot, PlotKind};
use super::split::{folds, holdout_split};
use super::{Error, Load, Request};

pub(super) fn calibrate<L: Load>(
    load: &L,
    model: Model,
    request: &Request,
    constraint: Constraint,
    progress: &dyn Fn(&str),
) -> Result<Outcome, Error> {
    // A free frame is estimated in the form that is well conditioned at its
    // nominal pose (Khalil's six-tuple is singular where the z axes are
    // parallel): see `crate::frames`.
    let (model, frame_notes) = crate::frames::condition(&model, None);
    let robot = &load.load(model.clone());
    let table = request.table()?;
    let data = Groups::from_table(&table, &model, request.method.group_column())?;
    let data_notes = table.reading_notes(&model);
    let settings = Settings {
        sigma_pos: request.sigma_pos,
        sigma_rot: request.sigma_rot,
        rank_tolerance: request.rank_tolerance,
        ..Settings::default()
    };
    // Whole groups held out (a ball, a plane, a pose group).
    let n_groups = data.n_groups();
    let (order, n_test) = holdout_split(request, n_groups, "groups", 2)?;
    let (test_groups, train_groups) = order.split_at(n_test);
    let mut train_sorted = train_groups.to_vec();
    train_sorted.sort_unstable();
    let fit_data = if n_test > 0 {
        data.subset(&train_sorted)
    } else {
        data.clone()
    };
    for d in &request.ball_distances {
        for label in [&d.a, &d.b] {
            if !data.labels.contains(label) {
                return Err(CalibrationError::UnknownBall {
                    label: label.clone(),
                    balls: data.labels.clone(),
                }
                .into());
            }
        }
    }
    // A distance refers to two balls: it counts where both are fitted.
    let distances_in = |g: &Groups| -> Vec<BallDistance> {
        request
            .ball_distances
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
    let mut cal = constrained::calibrate(robot, &fit_data, constraint, &distances_in(&fit_data), &settings)?;
    cal.notes.splice(0..0, data_notes.into_iter().chain(frame_notes));
    let holdout = (n_test > 0).then(|| {
        let mut groups = test_groups.to_vec();
        groups.sort_unstable();
        let test = data.subset(&groups);
        GroupHoldout {
            labels: groups.iter().map(|&g| data.labels[g].clone()).collect(),
            of: n_groups,
            nominal: consistency(robot, &model.xi(), &test, constraint),
            calibrated: consistency(robot, cal.xi(), &test, constraint),
        }
    });
    let cross_validation = match request.folds {
        Some(k) => {
            let folds = folds(&order, k, "groups")?;
            progress(&format!("{k}-fold cross-validation over groups"));
            // Each fold's groups measured by the model fitted to the others.
            let (mut sp, mut sr, mut n) = (0.0, 0.0, 0usize);
            for (held, rest) in folds {
                let fit = data.subset(&rest);
                let fold = constrained::calibrate(robot, &fit, constraint, &distances_in(&fit), &settings)?;
                let c = consistency(robot, fold.xi(), &data.subset(&held), constraint);
                sp += c.pos_rms.powi(2) * c.configurations as f64;
                sr += c.rot_rms.unwrap_or(0.0).powi(2) * c.configurations as f64;
                n += c.configurations;
            }
            Some((
                k,
                Consistency {
                    groups: n_groups,
                    configurations: n,
                    pos_rms: (sp / n as f64).sqrt(),
                    rot_rms: (constraint == Constraint::Same { orientation: true }).then(|| (sr / n as f64).sqrt()),
                },
            ))
        }
        None => None,
    };
    let plots = if request.plots {
        plots(robot, &cal, &fit_data, constraint, request)
    } else {
        Vec::new()
    };
    let fit = Fit::Constrained {
        cal,
        constraint,
        configurations: fit_data.len(),
        holdout,
        cross_validation,
    };
    Ok(Outcome::new(request, load.is_generated(robot), model, fit, plots))
}

/// The fitted groups in the form the constraint shows without its
/// unknowns, nominal against calibrated, in mm.
fn plots<R: Robot>(
    robot: &R,
    cal: &crate::calibrate::Calibration<constrained::ConstrainedFit>,
    fit_data: &Groups,
    constraint: Constraint,
    request: &Request,
) -> Vec<Plot> {
    let errors = |xi: &[f64]| -> Vec<f64> {
        constrained::configuration_errors(robot, xi, fit_data, constraint)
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
    let group = match request.method.group_column() {
        "pair" => "pose group",
        g => g,
    };
    let nominal = "before (nominal)";
    vec![
        Plot::new(
            "per_group.svg",
            PlotKind::Bars { x: group },
            &format!("RMS {what}, per {group}"),
            nominal,
            "mm",
            per_group(&eb),
            per_group(&ea),
        ),
        Plot::new(
            "histogram.svg",
            PlotKind::Histogram,
            &format!("Histogram of the {what} (per configuration)"),
            nominal,
            "mm",
            eb,
            ea,
        ),
    ]
}
