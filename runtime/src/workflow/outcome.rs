//! What a calibration workflow gives: the calibrated robot, its report as
//! text and JSON from the same values, the files as the command writes
//! them, and the series of its before/after plots.

use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::calibrate::{Calibration, ErrorStats, file_uncertainty};
use crate::methods::Method;
use crate::methods::classical::ClassicalFit;
use crate::methods::constrained::{Consistency, ConstrainedFit, Constraint};
use crate::methods::vision::{self, Setup, VisionFit};
use crate::model::{Model, Unit};
use crate::report;
use crate::select::{GearPrior, Selection};

use super::{Error, Request};

/// What the before series of the classical plots is.
pub(super) const NOMINAL: &str = "before (nominal, registered)";

/// Groups held out of a grouped fit, measured in the form the constraint
/// shows without its unknowns.
#[derive(Clone, Debug)]
pub struct GroupHoldout {
    /// Their labels.
    pub labels: Vec<String>,
    /// Of how many groups.
    pub of: usize,
    /// The nominal robot's consistency with them.
    pub nominal: Consistency,
    /// The calibrated robot's.
    pub calibrated: Consistency,
}

/// Images held out of a vision fit, reprojected from the readings alone.
#[derive(Clone, Debug)]
pub struct ImageHoldout {
    /// Their labels.
    pub labels: Vec<String>,
    /// Of how many images.
    pub of: usize,
    /// Reprojection RMS (px) at the start.
    pub start: f64,
    /// Reprojection RMS (px) calibrated.
    pub calibrated: f64,
}

/// The method's part of an [`Outcome`].
// One per calibration run: boxing the larger variants would save nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Fit {
    /// Position or pose measured.
    Classical {
        /// The calibration.
        cal: Calibration<ClassicalFit>,
        /// The cross-validated selection (`Select::Cv`).
        selection: Option<Selection>,
        /// The gear ratios' prior (`Select::Prior`, where a gear is identified).
        gear_prior: Option<GearPrior>,
        /// K and the K-fold cross-validated errors.
        cross_validation: Option<(usize, ErrorStats)>,
    },
    /// Ball, plane or self-calibration.
    Constrained {
        /// The calibration.
        cal: Calibration<ConstrainedFit>,
        /// The constraint.
        constraint: Constraint,
        /// Configurations fitted.
        configurations: usize,
        /// Groups held out.
        holdout: Option<GroupHoldout>,
        /// K and the pooled consistency of the folds' held-out groups.
        cross_validation: Option<(usize, Consistency)>,
    },
    /// Pixels of target points.
    Vision {
        /// The calibration.
        cal: Calibration<VisionFit>,
        /// The setup read (the guesses).
        setup: Setup,
        /// Images fitted.
        images: usize,
        /// Points observed in them.
        points: usize,
        /// Images held out.
        holdout: Option<ImageHoldout>,
        /// K and the pooled reprojection RMS (px) of the folds' held-out images.
        cross_validation: Option<(usize, f64)>,
    },
}

/// How a [`Plot`] draws its two series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotKind {
    /// A bar per item (1-based), the items named `x` (pose, image, group).
    Bars {
        /// What an item is.
        x: &'static str,
    },
    /// Histograms on shared bins.
    Histogram,
}

/// A before/after plot's data: what the command draws as SVG.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// File name in the plot folder.
    pub file: &'static str,
    /// Bars or histogram.
    pub kind: PlotKind,
    /// Title.
    pub title: String,
    /// What the first series is (the nominal, the start).
    pub before_label: &'static str,
    /// Unit of the values.
    pub unit: &'static str,
    /// Before the calibration.
    pub before: Vec<f64>,
    /// Calibrated.
    pub after: Vec<f64>,
}

impl Plot {
    pub(super) fn new(
        file: &'static str,
        kind: PlotKind,
        title: &str,
        before_label: &'static str,
        unit: &'static str,
        before: Vec<f64>,
        after: Vec<f64>,
    ) -> Plot {
        Plot {
            file,
            kind,
            title: title.into(),
            before_label,
            unit,
            before,
            after,
        }
    }
}

/// A finished calibration workflow.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The method.
    pub method: Method,
    /// The measurement file, as named in the request.
    pub data: PathBuf,
    /// Whether the final fit ran on generated code.
    pub generated: bool,
    /// The model as estimated (the robot file with its frames in the form
    /// the calibration chose): the report's nominal.
    pub model: Model,
    /// The calibrated robot as it is written: the robot file's `fixed:`
    /// flags, whatever `only` held for the run.
    pub written: Model,
    /// The method's results.
    pub fit: Fit,
    /// The before/after plots' series, where the request asked for them.
    pub plots: Vec<Plot>,
}

/// The calibrated robot as written: `cal`'s model with this calibration's
/// uncertainty, never one inherited from the robot file it started from;
/// but a partial re-fit (`keep`: `--only base,tool` of a calibrated file, a
/// new day's registration) keeps the file's, which covers the joints it
/// leaves alone and the span their calibration measured.
fn written<X>(cal: &Calibration<X>, keep: bool) -> Model {
    let kept = if keep { cal.model.uncertainty.clone() } else { None };
    Model {
        uncertainty: kept.or_else(|| file_uncertainty(cal.covariance.as_ref(), &cal.names, cal.p, cal.predicted)),
        ..cal.model.clone()
    }
}

impl Outcome {
    /// The outcome of `request`: `model` as estimated, the method's `fit`
    /// (its calibrated robot is the one written), on generated code or not.
    pub(super) fn new(request: &Request, generated: bool, model: Model, fit: Fit, plots: Vec<Plot>) -> Outcome {
        let keep = !request.only.is_empty();
        let written = match &fit {
            Fit::Classical { cal, .. } => written(cal, keep),
            Fit::Constrained { cal, .. } => written(cal, keep),
            Fit::Vision { cal, .. } => written(cal, keep),
        };
        Outcome {
            method: request.method,
            data: request.data.clone(),
            generated,
            model,
            written,
            fit,
            plots,
        }
    }

    /// Whether the result is to be used: the solver converged and no
    /// warning stands against it. The command's exit status follows it.
    pub fn accepted(&self) -> bool {
        match &self.fit {
            Fit::Classical { cal, .. } => cal.accepted(),
            Fit::Constrained { cal, .. } => cal.accepted(),
            Fit::Vision { cal, .. } => cal.accepted(),
        }
    }

    /// The calibrated robot.
    pub fn calibrated(&self) -> &Model {
        &self.written
    }

    /// The calibrated parameters (SI, in the order of the estimated model's
    /// free parameters).
    pub fn xi(&self) -> &[f64] {
        match &self.fit {
            Fit::Classical { cal, .. } => cal.xi(),
            Fit::Constrained { cal, .. } => cal.xi(),
            Fit::Vision { cal, .. } => cal.xi(),
        }
    }

    fn notes_and_state(&self) -> (&[String], bool, &str, Option<&String>) {
        match &self.fit {
            Fit::Classical { cal, .. } => (
                &cal.notes,
                cal.stop.converged(),
                cal.stop.describe(),
                cal.warning.as_ref(),
            ),
            Fit::Constrained { cal, .. } => (
                &cal.notes,
                cal.stop.converged(),
                cal.stop.describe(),
                cal.warning.as_ref(),
            ),
            Fit::Vision { cal, .. } => (
                &cal.notes,
                cal.stop.converged(),
                cal.stop.describe(),
                cal.warning.as_ref(),
            ),
        }
    }

    /// The first line of a written file's header: where the calibration
    /// came from.
    fn provenance(&self) -> String {
        let data = self.data.display();
        match &self.fit {
            Fit::Classical { cal, .. } => format!(
                "Calibrated by etalon from {data} ({} method, {} poses).",
                self.method, cal.extra.fit.calibrated.n
            ),
            Fit::Constrained { configurations, .. } => format!(
                "Calibrated by etalon from {data} ({} method, {configurations} configurations).",
                self.method
            ),
            Fit::Vision { images, .. } => format!("Calibrated by etalon from {data} (vision, {images} poses)."),
        }
    }

    /// The warnings a written file carries where the result is not to be
    /// used.
    fn warnings(&self) -> Vec<String> {
        let (_, converged, stop, warning) = self.notes_and_state();
        let mut w = Vec::new();
        if !converged {
            w.push(format!("WARNING: the solver did not converge: {stop}"));
        }
        if let Some(m) = warning {
            w.push(format!("WARNING: {m}"));
        }
        w
    }

    /// The header of the written robot file: where it came from, the fit's
    /// position error (classical), the method's notes, the warnings.
    pub fn header(&self) -> Vec<String> {
        let mut header = vec![self.provenance()];
        if let Fit::Classical { cal, .. } = &self.fit {
            let l = self.model.units.to_si(Unit::Length);
            header.push(format!(
                "Position error {:.4} {} RMS (nominal {:.4}); unidentifiable parameters kept at their nominal values.",
                cal.extra.fit.calibrated.pos_rms / l,
                self.model.units.length_name(),
                cal.extra.fit.nominal.pos_rms / l
            ));
        }
        header.extend(self.notes_and_state().0.iter().cloned());
        header.extend(self.warnings());
        header
    }

    /// The calibrated robot file, with its header: what `etalon calibrate
    /// --out` writes.
    pub fn robot_yaml(&self) -> String {
        self.written.to_yaml(&self.header())
    }

    /// The calibrated camera and target in the setup's schema (method
    /// vision): what `--setup-out` writes.
    pub fn setup_yaml(&self) -> Option<String> {
        let Fit::Vision { cal, setup, .. } = &self.fit else {
            return None;
        };
        let mut header = vec![self.provenance()];
        header.extend(self.warnings());
        Some(setup.to_yaml(
            &self.model,
            &vision::intrinsics(cal),
            &vision::points(cal),
            vision::board_pose(cal),
            &header,
        ))
    }

    /// The report a person reads.
    pub fn text(&self) -> String {
        let model = &self.model;
        match &self.fit {
            Fit::Classical {
                cal,
                selection,
                gear_prior,
                cross_validation,
            } => {
                let orientation = self.method == Method::Pose;
                let mut text = report::classical_calibration_text(cal, model);
                if let Some(sel) = selection {
                    text.push_str(&report::selection_text(sel, orientation));
                }
                if let Some(g) = gear_prior {
                    text.push_str(&report::gear_prior_text(g));
                }
                if let Some((k, s)) = cross_validation {
                    text.push_str(&report::cross_validation_text(
                        *k,
                        s,
                        &cal.extra.fit.calibrated,
                        orientation,
                    ));
                    text.push('\n');
                }
                text
            }
            Fit::Constrained {
                cal,
                constraint,
                configurations,
                holdout,
                cross_validation,
            } => {
                let line = |label: &str, c: &Consistency| {
                    format!(
                        "  {label:<22} {:>12}{}\n",
                        report::human::length(c.pos_rms),
                        c.rot_rms
                            .map_or(String::new(), |r| format!("   {:>12}", report::human::angle(r)))
                    )
                };
                let mut text = report::constrained_calibration_text(cal, model, *configurations);
                if let Some(h) = holdout {
                    text.push_str(&format!(
                        "Held-out groups ({} of {}: {}), RMS {}:\n",
                        h.labels.len(),
                        h.of,
                        h.labels.join(", "),
                        constraint.consistency_name()
                    ));
                    text.push_str(&line("nominal", &h.nominal));
                    text.push_str(&line("calibrated", &h.calibrated));
                }
                if let Some((k, pooled)) = cross_validation {
                    text.push_str(&format!(
                        "{k}-fold cross-validation over groups, RMS {}:\n",
                        constraint.consistency_name()
                    ));
                    text.push_str(&line("calibrated", pooled));
                }
                text
            }
            Fit::Vision {
                cal,
                images,
                points,
                holdout,
                cross_validation,
                ..
            } => {
                let mut text = report::vision_calibration_text(cal, model, *images, *points);
                if let Some(h) = holdout {
                    text.push_str(&format!(
                        "Held-out images ({} of {}: {}), reprojection RMS:\n  start      {:>10.3} px\n  calibrated {:>10.3} px\n",
                        h.labels.len(),
                        h.of,
                        h.labels.join(", "),
                        h.start,
                        h.calibrated
                    ));
                }
                if let Some((k, pooled)) = cross_validation {
                    text.push_str(&format!(
                        "{k}-fold cross-validation over images, reprojection RMS:\n  calibrated {pooled:>10.3} px\n"
                    ));
                }
                text
            }
        }
    }

    /// The report for tools: every method's report has `method`, `data`
    /// and `kinematics` beside its own keys.
    pub fn json(&self) -> Value {
        let model = &self.model;
        let mut json = match &self.fit {
            Fit::Classical {
                cal,
                selection,
                gear_prior,
                cross_validation,
            } => {
                let mut json = report::classical_calibration_json(cal, model);
                if let Some(sel) = selection {
                    json["selection"] = report::selection_json(model, sel);
                }
                if let Some(g) = gear_prior {
                    json["gear_prior"] = report::gear_prior_json(g);
                }
                if let Some((k, s)) = cross_validation {
                    json["cross_validation"] = json!({
                        "folds": k,
                        "measure": report::json::classical_measure(cal),
                        "calibrated": report::stats_json(model, s),
                    });
                }
                json
            }
            Fit::Constrained {
                cal,
                constraint,
                holdout,
                cross_validation,
                ..
            } => {
                let l = model.units.to_si(Unit::Length);
                let figure = |c: &Consistency| {
                    let mut v = json!({ "groups": c.groups, "configurations": c.configurations, "position_rms": c.pos_rms / l });
                    if let Some(r) = c.rot_rms {
                        v["orientation_rms_deg"] = json!(r.to_degrees());
                    }
                    v
                };
                let mut json = report::constrained_calibration_json(cal, model);
                if let Some(h) = holdout {
                    json["holdout"] = json!({
                        "measure": constraint.consistency_name(),
                        "groups": h.labels,
                        "start": figure(&h.nominal),
                        "calibrated": figure(&h.calibrated),
                    });
                }
                if let Some((k, pooled)) = cross_validation {
                    json["cross_validation"] =
                        json!({ "folds": k, "measure": constraint.consistency_name(), "calibrated": figure(pooled) });
                }
                json
            }
            Fit::Vision {
                cal,
                holdout,
                cross_validation,
                ..
            } => {
                let mut json = report::vision_calibration_json(cal, model);
                if let Some(h) = holdout {
                    json["holdout"] = json!({
                        "measure": "reprojection RMS (px)",
                        "images": h.labels,
                        "start": h.start,
                        "calibrated": h.calibrated,
                    });
                }
                if let Some((k, pooled)) = cross_validation {
                    json["cross_validation"] =
                        json!({ "folds": k, "measure": "reprojection RMS (px)", "calibrated": pooled });
                }
                json
            }
        };
        json["method"] = json!(self.method.name());
        json["data"] = json!(self.data.display().to_string());
        json["kinematics"] = json!(if self.generated { "generated" } else { "interpreted" });
        json
    }

    /// The JSON report as the command writes it.
    pub fn json_text(&self) -> String {
        serde_json::to_string_pretty(&self.json()).expect("a report serialises")
    }

    /// Writes the calibrated robot file, the calibrated setup (vision) and
    /// the JSON report where a path is given, in that order, each whole or
    /// not at all; an error names the file.
    pub fn write(&self, robot: Option<&Path>, setup: Option<&Path>, report: Option<&Path>) -> Result<(), Error> {
        let put = |path: &Path, text: String| {
            crate::io::write_atomic(path, text.as_bytes()).map_err(|source| Error::Write {
                path: path.to_path_buf(),
                source,
            })
        };
        // Each text is made only where its file is asked for.
        if let Some(path) = robot {
            put(path, self.robot_yaml())?;
        }
        if let Some(path) = setup
            && let Some(text) = self.setup_yaml()
        {
            put(path, text)?;
        }
        if let Some(path) = report {
            put(path, self.json_text())?;
        }
        Ok(())
    }
}
