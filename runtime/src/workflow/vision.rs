//! The vision workflow: the setup and pixels read, the frames' form where
//! the closed-form start puts them, whole images held out and
//! cross-validated by their reprojection from the readings alone.

use crate::calibrate::Settings;
use crate::methods::vision::{self, Setup, VisionData};
use crate::model::Model;
use crate::robot::Robot;

use super::outcome::{Fit, ImageHoldout, Outcome, Plot, PlotKind};
use super::split::{folds, holdout_split};
use super::{Error, Load, Request};

pub(super) fn calibrate<L: Load>(
    load: &L,
    model: Model,
    request: &Request,
    progress: &dyn Fn(&str),
) -> Result<Outcome, Error> {
    let setup_path = request.setup.as_ref().ok_or_else(|| {
        Error::Input(
            "method vision needs --setup setup.yaml (image, mounting, a board or target points, intrinsics)".into(),
        )
    })?;
    let setup = Setup::read(setup_path, &model)?;
    let table = request.table()?;
    let data = VisionData::from_table(&table, &model, &setup)?;
    let data_notes = table.reading_notes(&model);
    let settings = Settings {
        sigma_pos: request.sigma_pos,
        rank_tolerance: request.rank_tolerance,
        ..Settings::default()
    };
    let n_images = data.q.len();
    let (order, n_test) = holdout_split(request, n_images, "images", 3)?;
    let (test, train) = order.split_at(n_test);
    let (mut test, mut train) = (test.to_vec(), train.to_vec());
    test.sort_unstable();
    train.sort_unstable();
    let fit_data = if n_test > 0 { data.subset(&train) } else { data.clone() };
    // Each free frame is estimated in the form that is well conditioned where
    // the closed-form start puts it (a fixed camera sees the robot's x along
    // its optical axis as often as not): see `crate::frames`. A start that
    // fails is reported by the calibration itself.
    let started = vision::started_model(&load.load(model.clone()), &fit_data, &setup).ok();
    let (model, frame_notes) = crate::frames::condition(&model, started.as_ref());
    let robot = &load.load(model.clone());
    progress(&format!(
        "calibrating {} on {} observed points",
        model.name,
        fit_data.obs.len()
    ));
    let mut cal = vision::calibrate(robot, &fit_data, &setup, &settings)?;
    cal.notes.splice(0..0, data_notes.into_iter().chain(frame_notes));
    let holdout = (n_test > 0).then(|| {
        let held = data.subset(&test);
        ImageHoldout {
            start: vision::reprojection_rms(robot, &held, &setup, &cal.start),
            calibrated: vision::reprojection_rms(robot, &held, &setup, &cal.estimate),
            of: n_images,
            labels: held.labels,
        }
    });
    let cross_validation = match request.folds {
        Some(k) => {
            let folds = folds(&order, k, "images")?;
            progress(&format!("{k}-fold cross-validation over images"));
            // Each fold's images predicted by the model fitted to the others.
            let (mut sum, mut count) = (0.0, 0usize);
            for (held, rest) in folds {
                let fold = vision::calibrate(robot, &data.subset(&rest), &setup, &settings)?;
                let test = data.subset(&held);
                let rms = vision::reprojection_rms(robot, &test, &setup, &fold.estimate);
                sum += rms * rms * test.obs.len() as f64;
                count += test.obs.len();
            }
            Some((k, (sum / count as f64).sqrt()))
        }
        None => None,
    };
    let plots = if request.plots {
        plots(robot, &cal, &fit_data, &setup)
    } else {
        Vec::new()
    };
    let fit = Fit::Vision {
        cal,
        setup,
        images: fit_data.q.len(),
        points: fit_data.obs.len(),
        holdout,
        cross_validation,
    };
    Ok(Outcome::new(request, load.is_generated(robot), model, fit, plots))
}

/// Pixel errors of the fitted images, at the start and calibrated.
fn plots<R: Robot>(
    robot: &R,
    cal: &crate::calibrate::Calibration<vision::VisionFit>,
    data: &VisionData,
    setup: &Setup,
) -> Vec<Plot> {
    let (eb, ea) = (
        vision::pixel_errors(robot, data, setup, &cal.start),
        vision::pixel_errors(robot, data, setup, &cal.estimate),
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
    vec![
        Plot::new(
            "reprojection_per_image.svg",
            PlotKind::Bars { x: "image" },
            "Reprojection error per image (RMS): start vs calibrated",
            start,
            "px",
            per_image(&eb),
            per_image(&ea),
        ),
        // A point the start put behind the camera is no bin.
        Plot::new(
            "reprojection_histogram.svg",
            PlotKind::Histogram,
            "Reprojection error histogram (per point)",
            start,
            "px",
            eb.iter().copied().filter(|v| *v < 1e5).collect(),
            ea,
        ),
    ]
}
