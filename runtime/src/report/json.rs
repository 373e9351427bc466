//! Typed reports that serialise to the JSON the command-line tool writes.
//!
//! Each report is built from a result by `of` and derives `Serialize`; the
//! `*_json` functions return it as a [`serde_json::Value`] (keys sorted), to
//! which the tool adds what only it knows (data file, timings).

use serde::Serialize;
use serde_json::Value;

use super::{in_file_units, length_scale, method_name, unit_name};
use crate::calibrate::Outlier;
use crate::calibrate::{Calibration, Comparison, ErrorStats, LossKind, Prediction};
use crate::identify::{Absorbed, Identifiability};
use crate::methods::classical::ClassicalFit;
use crate::methods::constrained::ConstrainedFit;
use crate::methods::vision::{self, VisionFit};
use crate::model::Model;

/// Mean, standard deviation, RMS and largest value, with their unit.
#[derive(Clone, Debug, Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation.
    pub std: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest value.
    pub max: f64,
    /// Unit of the four values.
    pub unit: &'static str,
}

/// Error statistics: position in the file's length unit, orientation in degrees.
#[derive(Clone, Debug, Serialize)]
pub struct Stats {
    /// Number of poses.
    pub poses: usize,
    /// Position error.
    pub position: Spread,
    /// Orientation error.
    pub orientation: Spread,
}

impl Stats {
    /// The statistics in the units of `model`.
    pub fn of(model: &Model, s: &ErrorStats) -> Self {
        let l = length_scale(model);
        Stats {
            poses: s.n,
            position: Spread {
                mean: s.pos_mean * l,
                std: s.pos_std * l,
                rms: s.pos_rms * l,
                max: s.pos_max * l,
                unit: model.units.length_name(),
            },
            orientation: Spread {
                mean: s.rot_mean.to_degrees(),
                std: s.rot_std.to_degrees(),
                rms: s.rot_rms.to_degrees(),
                max: s.rot_max.to_degrees(),
                unit: "deg",
            },
        }
    }
}

/// The errors of the nominal, the registered nominal and the calibrated model.
#[derive(Clone, Debug, Serialize)]
pub struct ComparisonReport {
    /// The nominal model as the file gives it.
    pub nominal: Stats,
    /// The nominal model after base (and tool) registration: where the fit
    /// starts (`start` in every method's held-out report).
    pub start: Stats,
    /// The calibrated model.
    pub calibrated: Stats,
}

impl ComparisonReport {
    /// The comparison in the units of `model`.
    pub fn of(model: &Model, c: &Comparison) -> Self {
        ComparisonReport {
            nominal: Stats::of(model, &c.nominal),
            start: Stats::of(model, &c.initial),
            calibrated: Stats::of(model, &c.calibrated),
        }
    }
}

/// The errors of held-out poses, keyed as every method's held-out report:
/// what is measured, the start's figure and the calibrated one (and the
/// nominal's before registration).
#[derive(Clone, Debug, Serialize)]
pub struct HoldoutReport {
    /// What is measured.
    pub measure: &'static str,
    /// The nominal, the start and the calibrated model's errors.
    #[serde(flatten)]
    pub errors: ComparisonReport,
}

/// What a classical held-out or cross-validated figure measures.
pub fn classical_measure(cal: &Calibration<ClassicalFit>) -> &'static str {
    if cal.extra.options.orientation {
        "position and orientation error of each pose"
    } else {
        "position error of each pose"
    }
}

/// A kept parameter that takes part of a dropped one's effect.
#[derive(Clone, Debug, Serialize)]
pub struct Absorber {
    /// The kept parameter.
    pub name: String,
    /// d(kept) = coefficient d(dropped), in SI units.
    pub coefficient: f64,
}

/// A parameter the measurements cannot identify.
#[derive(Clone, Debug, Serialize)]
pub struct Unidentifiable {
    /// The parameter.
    pub name: String,
    /// Why, in words.
    pub why: String,
    /// The kept parameters that take its effect (empty: it has none).
    pub absorbed_by: Vec<Absorber>,
}

/// The observability indices O1 to O5.
#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct Observability {
    /// Geometric mean of the singular values over sqrt(N) (Borm and Menq).
    pub O1: f64,
    /// Smallest over largest singular value (inverse condition number).
    pub O2: f64,
    /// Smallest singular value.
    pub O3: f64,
    /// Smallest squared over largest singular value (noise amplification).
    pub O4: f64,
    /// 1 / sum(1 / s_i).
    pub O5: f64,
}

/// An identifiability analysis.
#[derive(Clone, Debug, Serialize)]
pub struct IdentifiabilityReport {
    /// Parameters analysed.
    pub parameters: usize,
    /// The identifiable ones, by name.
    pub identifiable: Vec<String>,
    /// The others, with what absorbs them.
    pub unidentifiable: Vec<Unidentifiable>,
    /// Numerical rank of the scaled regressor.
    pub rank: usize,
    /// Scalar observations.
    pub observations: usize,
    /// Condition number of the identifiable columns (null when infinite).
    pub condition_number: Option<f64>,
    /// Observability indices.
    pub observability: Observability,
    /// Singular values of the scaled regressor, largest first.
    pub singular_values: Vec<f64>,
    /// Relative tolerance of the rank decision.
    pub rank_tolerance: f64,
}

impl IdentifiabilityReport {
    /// The report of an analysis.
    pub fn of(id: &Identifiability) -> Self {
        let o = id.observability();
        IdentifiabilityReport {
            parameters: id.names.len(),
            identifiable: id.kept.iter().map(|&k| id.names[k].clone()).collect(),
            unidentifiable: id
                .dropped
                .iter()
                .map(|d| Unidentifiable {
                    name: id.names[d.index].clone(),
                    why: id.describe(d),
                    absorbed_by: match &d.absorbed {
                        Absorbed::NoEffect => Vec::new(),
                        Absorbed::By(l) => l
                            .iter()
                            .map(|&(k, coefficient)| Absorber {
                                name: id.names[k].clone(),
                                coefficient,
                            })
                            .collect(),
                    },
                })
                .collect(),
            rank: id.rank(),
            observations: id.observations,
            condition_number: finite(id.condition()),
            observability: Observability {
                O1: o[0],
                O2: o[1],
                O3: o[2],
                O4: o[3],
                O5: o[4],
            },
            singular_values: id.singular_values.clone(),
            rank_tolerance: id.tolerance,
        }
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

/// The predicted position uncertainty of the calibrated tool point (1 sigma).
#[derive(Clone, Debug, Serialize)]
pub struct PredictionReport {
    /// RMS over the configurations.
    pub rms: f64,
    /// Largest.
    pub max: f64,
    /// The file's length unit.
    pub unit: &'static str,
}

impl PredictionReport {
    fn of(p: Option<Prediction>, model: &Model) -> Option<Self> {
        let l = length_scale(model);
        p.map(|p| PredictionReport {
            rms: p.rms * l,
            max: p.max * l,
            unit: model.units.length_name(),
        })
    }
}

/// What every calibration report holds: the solver's verdict, the
/// identifiability analysis and the predicted uncertainty.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// The robot's name.
    pub robot: String,
    /// Whether the solver converged (a warning may still say the result
    /// is not to be used).
    pub converged: bool,
    /// Whether the result is to be used: converged, and no warning (the
    /// command's exit status follows it).
    pub accepted: bool,
    /// A warning the user must read, if any.
    pub warning: Option<String>,
    /// Why the solver stopped.
    pub stop_reason: &'static str,
    /// Solver iterations.
    pub iterations: usize,
    /// A posteriori variance factor (null when there is no redundancy).
    pub variance_factor: Option<f64>,
    /// Predicted position uncertainty.
    pub predicted_position_std: Option<PredictionReport>,
    /// The identifiability analysis.
    pub identifiability: IdentifiabilityReport,
}

impl Outcome {
    /// The outcome of any calibration of `nominal`.
    pub fn of<X>(cal: &Calibration<X>, nominal: &Model) -> Self {
        Outcome {
            robot: nominal.name.clone(),
            converged: cal.stop.converged(),
            accepted: cal.accepted(),
            warning: cal.warning.clone(),
            stop_reason: cal.stop.describe(),
            iterations: cal.iterations,
            variance_factor: finite(cal.variance_factor),
            predicted_position_std: PredictionReport::of(cal.predicted, nominal),
            identifiability: IdentifiabilityReport::of(&cal.identifiability),
        }
    }
}

/// An estimated quantity of any calibration (a robot parameter, a ball
/// centre, a camera intrinsic, a board's pose), in file units: one row type
/// for every method.
#[derive(Clone, Debug, Serialize)]
pub struct ParameterRow {
    /// Its name (`j2.alpha`, `ball[1].x`, `fx`, `board.rz`).
    pub name: String,
    /// Its unit: the file's length or angle unit, `px` for a camera's
    /// focal lengths and principal point, empty for a ratio.
    pub unit: &'static str,
    /// The robot file's value (null for what the method adds).
    pub nominal: Option<f64>,
    /// The start of the fit (after registration or closed-form start).
    pub start: f64,
    /// The estimate.
    pub estimate: f64,
    /// Its standard deviation (null where held).
    pub std: Option<f64>,
    /// `identified`, or `held` (at its start: not identifiable, or held
    /// by the data's evidence).
    pub status: &'static str,
}

impl ParameterRow {
    /// Row `k` of `cal`'s unknowns.
    pub fn of<X>(cal: &Calibration<X>, nominal: &Model, k: usize) -> ParameterRow {
        let unit = cal.units[k];
        let f = |v: f64| in_file_units(nominal, unit, v);
        ParameterRow {
            name: cal.names[k].clone(),
            unit: unit_name(nominal, unit),
            nominal: cal.nominal.get(k).map(|&v| f(v)),
            start: f(cal.start[k]),
            estimate: f(cal.estimate[k]),
            std: cal.std[k].map(f),
            status: if cal.identified.contains(&k) {
                "identified"
            } else {
                "held"
            },
        }
    }
}

/// Two estimates whose correlation passes the threshold.
#[derive(Clone, Debug, Serialize)]
pub struct Correlation {
    /// First parameter.
    pub a: String,
    /// Second parameter.
    pub b: String,
    /// Correlation coefficient.
    pub r: f64,
}

/// A pose down-weighted by the robust loss.
#[derive(Clone, Debug, Serialize)]
pub struct OutlierRow {
    /// 0-based index among the fitted poses.
    pub index: usize,
    /// Line in the data file.
    pub line: usize,
    /// Norm of its whitened residual.
    pub whitened_norm: f64,
    /// Its final weight.
    pub weight: f64,
}

impl From<&Outlier> for OutlierRow {
    fn from(o: &Outlier) -> Self {
        OutlierRow {
            index: o.index,
            line: o.line,
            whitened_norm: o.norm,
            weight: o.weight,
        }
    }
}

/// The weights of a classical calibration.
#[derive(Clone, Debug, Serialize)]
pub struct ClassicalWeights {
    /// Position sigma, in `sigma_position_unit`.
    pub sigma_position: f64,
    /// The file's length unit.
    pub sigma_position_unit: &'static str,
    /// Orientation sigma in degrees.
    pub sigma_orientation_deg: f64,
    /// Whether the sigmas were estimated from the data.
    pub estimated_from_data: bool,
}

/// How the start was registered.
#[derive(Clone, Debug, Serialize)]
pub struct StartReport {
    /// The base frame was registered to the data.
    pub base_registered: bool,
    /// The tool frame was registered to the data.
    pub tool_registered: bool,
    /// What the registration did, in words.
    pub notes: Vec<String>,
}

/// A classical (position or pose) calibration.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationReport {
    /// What every calibration reports.
    #[serde(flatten)]
    pub outcome: Outcome,
    /// `position` or `pose`.
    pub method: &'static str,
    /// Residual evaluations.
    pub evaluations: usize,
    /// The robust loss.
    pub loss: LossKind,
    /// The weights.
    pub weights: ClassicalWeights,
    /// The start.
    pub start: StartReport,
    /// Notes of the calibration (the frames' form, a re-analysis).
    pub notes: Vec<String>,
    /// Parameters the robot file holds.
    pub fixed_in_robot_file: Vec<String>,
    /// Every free parameter.
    pub parameters: Vec<ParameterRow>,
    /// Strong correlations.
    pub correlations: Vec<Correlation>,
    /// Errors on the fitted poses.
    pub fit: ComparisonReport,
    /// Errors on the held-out poses (absent without a holdout, as in every
    /// method's report).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub holdout: Option<HoldoutReport>,
    /// Down-weighted poses.
    pub outliers: Vec<OutlierRow>,
    /// The lack-of-fit test and the error to expect on new poses.
    pub lack_of_fit: Option<LackOfFitReport>,
}

/// What the model cannot explain (file length unit).
#[derive(Clone, Debug, Serialize)]
pub struct LackOfFitReport {
    /// Residual degrees of freedom.
    pub dof: usize,
    /// chi^2 / dof of the weighted residuals.
    pub chi2_per_dof: f64,
    /// P(chi^2 at least this large | model right, stated noise true); null
    /// when the noise was estimated from the residuals.
    pub p_value: Option<f64>,
    /// Position scatter per coordinate beyond the stated noise, where found.
    pub unexplained_position: Option<f64>,
    /// Residual position scatter per coordinate.
    pub residual_position: f64,
    /// Expected 3D RMS position error of a new pose measured the same way.
    pub expected_new_position_rms: f64,
    /// The length unit.
    pub unit: &'static str,
}

impl CalibrationReport {
    /// The report of a classical calibration of `nominal`.
    pub fn of(cal: &Calibration<ClassicalFit>, nominal: &Model) -> Self {
        let parameters = (0..cal.names.len())
            .map(|k| ParameterRow::of(cal, nominal, k))
            .collect();
        let r = &cal.extra.registration;
        CalibrationReport {
            outcome: Outcome::of(cal, nominal),
            method: method_name(cal),
            evaluations: cal.evaluations,
            loss: cal.extra.options.loss,
            weights: ClassicalWeights {
                sigma_position: cal.weights.pos * length_scale(nominal),
                sigma_position_unit: nominal.units.length_name(),
                sigma_orientation_deg: cal.weights.rot.to_degrees(),
                estimated_from_data: cal.weights_estimated,
            },
            start: StartReport {
                base_registered: r.base_registered,
                tool_registered: r.tool_registered,
                notes: r.notes.clone(),
            },
            notes: cal.notes.clone(),
            fixed_in_robot_file: nominal
                .params
                .iter()
                .filter(|p| p.fixed)
                .map(|p| p.name.clone())
                .collect(),
            parameters,
            correlations: correlations(cal),
            fit: ComparisonReport::of(nominal, &cal.extra.fit),
            holdout: cal.extra.holdout.as_ref().map(|h| HoldoutReport {
                measure: classical_measure(cal),
                errors: ComparisonReport::of(nominal, h),
            }),
            outliers: cal.extra.outliers.iter().map(OutlierRow::from).collect(),
            lack_of_fit: cal.lack_of_fit().map(|f| {
                let l = length_scale(nominal);
                LackOfFitReport {
                    dof: f.dof,
                    chi2_per_dof: f.chi2_per_dof,
                    p_value: f.p_value,
                    unexplained_position: f.unexplained_pos.map(|u| u * l),
                    residual_position: f.residual_pos * l,
                    expected_new_position_rms: f.expected_new_pos_rms * l,
                    unit: nominal.units.length_name(),
                }
            }),
        }
    }
}

fn correlations<X>(cal: &Calibration<X>) -> Vec<Correlation> {
    cal.correlations
        .iter()
        .map(|&(a, b, r)| Correlation {
            a: cal.names[a].clone(),
            b: cal.names[b].clone(),
            r,
        })
        .collect()
}

/// The weights of a constrained or self-calibration.
#[derive(Clone, Debug, Serialize)]
pub struct GroupWeights {
    /// Position sigma in the file's length unit.
    pub sigma: f64,
    /// Orientation sigma in degrees.
    pub sigma_orientation_deg: f64,
    /// Whether the sigmas were estimated from the data.
    pub estimated_from_data: bool,
}

/// Residual RMS at the start and at the end, in SI units.
#[derive(Clone, Debug, Serialize)]
pub struct ResidualRms {
    /// At the start.
    pub start: f64,
    /// After calibration.
    pub calibrated: f64,
    /// `SI`.
    pub unit: &'static str,
}

/// A constrained (ball, plane) or self-calibration.
#[derive(Clone, Debug, Serialize)]
pub struct GroupCalibrationReport {
    /// What every calibration reports.
    #[serde(flatten)]
    pub outcome: Outcome,
    /// `ball`, `plane` or `self`.
    pub constraint: &'static str,
    /// The weights.
    pub weights: GroupWeights,
    /// Residual RMS.
    pub residual_rms: ResidualRms,
    /// What the user should know.
    pub notes: Vec<String>,
    /// Every estimated quantity.
    pub parameters: Vec<ParameterRow>,
}

impl GroupCalibrationReport {
    /// The report of a constrained or self-calibration of `nominal`.
    pub fn of(cal: &Calibration<ConstrainedFit>, nominal: &Model) -> Self {
        GroupCalibrationReport {
            outcome: Outcome::of(cal, nominal),
            constraint: cal.extra.constraint.method_name(),
            weights: GroupWeights {
                sigma: cal.weights.pos * length_scale(nominal),
                sigma_orientation_deg: cal.weights.rot.to_degrees(),
                estimated_from_data: cal.weights_estimated,
            },
            residual_rms: ResidualRms {
                start: cal.extra.residual_rms.0,
                calibrated: cal.extra.residual_rms.1,
                unit: "SI",
            },
            notes: cal.notes.clone(),
            parameters: (0..cal.names.len())
                .map(|k| ParameterRow::of(cal, nominal, k))
                .collect(),
        }
    }
}

/// Reprojection RMS in pixels at the start and at the end.
#[derive(Clone, Debug, Serialize)]
pub struct Reprojection {
    /// At the start.
    pub start: f64,
    /// After calibration.
    pub calibrated: f64,
}

/// A vision calibration.
#[derive(Clone, Debug, Serialize)]
pub struct VisionCalibrationReport {
    /// What every calibration reports.
    #[serde(flatten)]
    pub outcome: Outcome,
    /// `vision`.
    pub method: &'static str,
    /// Pixel sigma.
    pub sigma_px: f64,
    /// Whether it was estimated from the data.
    pub sigma_estimated_from_data: bool,
    /// Reprojection RMS.
    pub reprojection_rms_px: Reprojection,
    /// Camera intrinsics.
    pub intrinsics: Vec<ParameterRow>,
    /// Target points in the file's length unit (a board's in its own frame).
    pub points: Vec<[f64; 3]>,
    /// A board's pose in the world (`board.x` .. `board.rz`: translation
    /// in the file's length unit, rotation vector in its angle unit), for
    /// a board seen by a camera on the robot.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub board: Vec<ParameterRow>,
    /// What the user should know.
    pub notes: Vec<String>,
    /// The robot's free parameters.
    pub parameters: Vec<ParameterRow>,
}

impl VisionCalibrationReport {
    /// The report of a vision calibration of `nominal`.
    pub fn of(cal: &Calibration<VisionFit>, nominal: &Model) -> Self {
        let l = length_scale(nominal);
        let k = vision::intrinsics(cal);
        let row = |i: usize| ParameterRow::of(cal, nominal, i);
        VisionCalibrationReport {
            outcome: Outcome::of(cal, nominal),
            method: "vision",
            sigma_px: cal.weights.pos,
            sigma_estimated_from_data: cal.weights_estimated,
            reprojection_rms_px: Reprojection {
                start: cal.extra.reprojection_rms.0,
                calibrated: cal.extra.reprojection_rms.1,
            },
            intrinsics: crate::camera::INTRINSICS
                .iter()
                .enumerate()
                .map(|(i, &name)| {
                    // fx, fy, cx, cy in pixels, then the distortion.
                    let mut row = ParameterRow::of(cal, nominal, cal.p + i);
                    row.name = name.into();
                    row.unit = if i < 4 { "px" } else { "" };
                    row.nominal = None;
                    row.estimate = k[i];
                    row
                })
                .collect(),
            points: vision::points(cal)
                .iter()
                .map(|p| [p.x * l, p.y * l, p.z * l])
                .collect(),
            board: (0..cal.names.len())
                .filter(|&i| cal.names[i].starts_with("board."))
                .map(row)
                .collect(),
            notes: cal.notes.clone(),
            parameters: (0..cal.p).map(row).collect(),
        }
    }
}

/// One nested set of a model selection, errors in file units.
#[derive(Clone, Debug, Serialize)]
pub struct SelectionStep {
    /// What the set is (`12 of 28`: the first 12 of `order`; `gears held`).
    pub label: String,
    /// Free joint parameters.
    pub joints: usize,
    /// Mean squared whitened prediction error per pose.
    pub score: f64,
    /// Its standard error.
    pub standard_error: f64,
    /// RMS position error of the cross-validated predictions.
    pub position_rms: f64,
    /// RMS orientation error (degrees; 0 for positions only).
    pub orientation_rms: f64,
}

/// A model selection by cross-validation over nested sets.
#[derive(Clone, Debug, Serialize)]
pub struct SelectionReport {
    /// Number of folds.
    pub folds: usize,
    /// Base and tool parameters, free in every set.
    pub always: Vec<String>,
    /// The identifiable joint parameters, strongest first.
    pub order: Vec<String>,
    /// The sets evaluated.
    pub steps: Vec<SelectionStep>,
    /// Joint parameters fitted.
    pub chosen_joints: usize,
    /// Identifiable joint parameters held at their nominal values.
    pub held: Vec<String>,
    /// Length unit of the position errors.
    pub length_unit: String,
}

impl SelectionReport {
    /// The report of `sel` in the units of `model`.
    pub fn of(model: &Model, sel: &crate::select::Selection) -> Self {
        let l = length_scale(model);
        SelectionReport {
            folds: sel.folds,
            always: sel.always.clone(),
            order: sel.order.clone(),
            steps: sel
                .steps
                .iter()
                .map(|s| SelectionStep {
                    label: s.label.clone(),
                    joints: s.joints,
                    score: s.score,
                    standard_error: s.standard_error,
                    position_rms: s.position_rms * l,
                    orientation_rms: s.orientation_rms.to_degrees(),
                })
                .collect(),
            chosen_joints: sel.joints(),
            held: sel.held().to_vec(),
            length_unit: model.units.length_name().to_string(),
        }
    }
}

/// The gear ratios' prior estimated from the data.
#[derive(Clone, Debug, Serialize)]
pub struct GearPriorReport {
    /// The free gear ratios.
    pub gears: Vec<String>,
    /// The full fit's relative estimates `g / g0 - 1` (null where it does
    /// not identify the gear).
    pub estimate: Vec<Option<f64>>,
    /// Relative prior standard deviation used (0: the gears are held).
    pub tau: f64,
    /// The maximum of the marginal likelihood, significant or not.
    pub tau_ml: f64,
    /// `2 ln` of the marginal likelihood ratio against no gear error.
    pub evidence: f64,
    /// Its p-value.
    pub p_value: f64,
    /// Gear ratios held at their nominal values.
    pub held: Vec<String>,
    /// The prior's largest first-order change of an estimate, in its
    /// standard deviations (null where the gears are held).
    pub pull: Option<f64>,
    /// Whether the fit was made with the prior (or the gears held); false
    /// where the prior would not change it.
    pub refitted: bool,
}

impl GearPriorReport {
    /// The report of `g`.
    pub fn of(g: &crate::select::GearPrior) -> Self {
        GearPriorReport {
            gears: g.gears.clone(),
            estimate: g.estimate.clone(),
            tau: g.tau,
            tau_ml: g.tau_ml,
            evidence: g.evidence,
            p_value: g.p_value,
            held: g.held().to_vec(),
            pull: g.pull.is_finite().then_some(g.pull),
            refitted: g.changes_fit(),
        }
    }
}

/// JSON of the gear ratios' prior.
pub fn gear_prior_json(g: &crate::select::GearPrior) -> Value {
    value(GearPriorReport::of(g))
}

/// JSON of a model selection.
pub fn selection_json(model: &Model, sel: &crate::select::Selection) -> Value {
    value(SelectionReport::of(model, sel))
}

fn value(report: impl Serialize) -> Value {
    serde_json::to_value(report).expect("reports hold only strings, numbers and their lists")
}

/// JSON of error statistics, in file length units and degrees.
pub fn stats_json(model: &Model, s: &ErrorStats) -> Value {
    value(Stats::of(model, s))
}

/// JSON of an identifiability report.
pub fn identifiability_json(id: &Identifiability) -> Value {
    value(IdentifiabilityReport::of(id))
}

/// JSON of a classical calibration.
pub fn classical_calibration_json(cal: &Calibration<ClassicalFit>, nominal: &Model) -> Value {
    value(CalibrationReport::of(cal, nominal))
}

/// JSON of a constrained or self-calibration.
pub fn constrained_calibration_json(cal: &Calibration<ConstrainedFit>, nominal: &Model) -> Value {
    value(GroupCalibrationReport::of(cal, nominal))
}

/// JSON of a vision calibration.
pub fn vision_calibration_json(cal: &Calibration<VisionFit>, nominal: &Model) -> Value {
    value(VisionCalibrationReport::of(cal, nominal))
}
