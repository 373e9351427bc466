//! What a calibration gives: one result type for every method, with the
//! method's own part in `extra`, and the error statistics of poses.

use crate::calibrate::Settings;
use crate::calibrate::Sigmas;
use crate::calibrate::uncertainty::Prediction;
use crate::data::Observations;
use crate::identify::Identifiability;
use crate::model::Model;
use crate::robot::Robot;
use crate::solve::{Covariance, Stop};

/// The result of a calibration by any method: the estimate of the unknowns
/// `[xi | extras]` (robot parameters, then what the method adds: ball
/// centres, planes, camera, target points), its uncertainty and how the
/// solve went; `extra` holds what is particular to the method.
#[derive(Clone, Debug)]
pub struct Calibration<X> {
    /// The calibrated robot (same structure as the nominal one).
    pub model: Model,
    /// The nominal robot parameters (SI).
    pub nominal: Vec<f64>,
    /// Names of `[xi | extras]`.
    pub names: Vec<String>,
    /// Their units (`Ratio` for pixels and dimensionless values).
    pub units: Vec<crate::model::Unit>,
    /// Number of robot parameters at the front of `names`.
    pub p: usize,
    /// Starting `[xi | extras]` (after the method's registration or placement).
    pub start: Vec<f64>,
    /// Estimated `[xi | extras]`.
    pub estimate: Vec<f64>,
    /// Identifiability over the unknowns the method lets it analyse.
    pub identifiability: Identifiability,
    /// The identified unknowns, as indices into `names`.
    pub identified: Vec<usize>,
    /// Standard deviations (`None` where not identified).
    pub std: Vec<Option<f64>>,
    /// Covariance of the identified unknowns (`None` where singular).
    pub covariance: Option<Covariance>,
    /// Correlations above the threshold: (i, j, r) with indices into `names`.
    pub correlations: Vec<(usize, usize, f64)>,
    /// Row weights used (SI; pixels for vision).
    pub weights: Sigmas,
    /// Whether they were estimated from the data.
    pub weights_estimated: bool,
    /// A posteriori variance factor RSS / (m - r).
    pub variance_factor: f64,
    /// Why the solver stopped.
    pub stop: Stop,
    /// LM iterations over all passes.
    pub iterations: usize,
    /// Residual evaluations over all passes.
    pub evaluations: usize,
    /// The calibrated robot's own position uncertainty (1 sigma, from the
    /// robot part of the covariance) over the measured configurations:
    /// what to expect of it (`None` where the method does not see the tool
    /// point).
    pub predicted: Option<Prediction>,
    /// What the method cannot see, the length reference, advice, in words.
    pub notes: Vec<String>,
    /// Set when the result cannot be trusted although the solver stopped.
    pub warning: Option<String>,
    /// The settings used.
    pub settings: Settings,
    /// What is particular to the method.
    pub extra: X,
}

impl<X> Calibration<X> {
    /// Whether the result is to be used: the solver converged and no
    /// warning stands against it (a robot implausible in the form the data
    /// can see, a fit that did not reach the data). The command's exit
    /// status follows it.
    pub fn accepted(&self) -> bool {
        self.stop.converged() && self.warning.is_none()
    }

    /// The estimated robot parameters (SI).
    pub fn xi(&self) -> &[f64] {
        &self.estimate[..self.p]
    }

    /// The robot parameters the fit started from (SI).
    pub fn xi_start(&self) -> &[f64] {
        &self.start[..self.p]
    }
}

/// Position and orientation error statistics over a set of poses (SI).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Number of poses.
    pub n: usize,
    /// Mean of |dp| (m).
    pub pos_mean: f64,
    /// Sample standard deviation of |dp| (m).
    pub pos_std: f64,
    /// RMS of |dp| (m).
    pub pos_rms: f64,
    /// Largest |dp| (m).
    pub pos_max: f64,
    /// Mean angle between model and measured orientation (rad).
    pub rot_mean: f64,
    /// Its sample standard deviation (rad).
    pub rot_std: f64,
    /// Its RMS (rad).
    pub rot_rms: f64,
    /// Its maximum (rad).
    pub rot_max: f64,
}

fn summarise(v: &[f64]) -> (f64, f64, f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let max = v.iter().cloned().fold(0.0, f64::max);
    (mean, var.sqrt(), rms, max)
}

/// Per-pose position error |dp| (m) and orientation angle (rad; empty for
/// position-only data) of the model at `xi`.
pub fn pose_errors<R: Robot>(robot: &R, xi: &[f64], obs: &Observations) -> (Vec<f64>, Vec<f64>) {
    let prep = robot.prepare(xi);
    let mut dp = Vec::with_capacity(obs.len());
    let mut da = Vec::with_capacity(obs.len());
    for i in 0..obs.len() {
        let t = robot.pose(&prep, &obs.q[i]);
        dp.push((obs.pos[i] - t.pos).norm());
        if obs.has_orientation() {
            da.push(crate::pose::rotation_angle(&(t.rot.transpose() * obs.rot[i])));
        }
    }
    (dp, da)
}

pub(crate) fn stats_of(dp: &[f64], da: &[f64]) -> ErrorStats {
    let (pos_mean, pos_std, pos_rms, pos_max) = summarise(dp);
    let (rot_mean, rot_std, rot_rms, rot_max) = if da.is_empty() {
        (0.0, 0.0, 0.0, 0.0)
    } else {
        summarise(da)
    };
    ErrorStats {
        n: dp.len(),
        pos_mean,
        pos_std,
        pos_rms,
        pos_max,
        rot_mean,
        rot_std,
        rot_rms,
        rot_max,
    }
}

/// Errors of the model at `xi` against the observations.
pub fn error_stats<R: Robot>(robot: &R, xi: &[f64], obs: &Observations) -> ErrorStats {
    let (dp, da) = pose_errors(robot, xi, obs);
    stats_of(&dp, &da)
}

/// Statistics of one set of poses for the three models.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Comparison {
    /// The nominal model as given.
    pub nominal: ErrorStats,
    /// After the starting-point registration (base and tool frames).
    pub initial: ErrorStats,
    /// The calibrated model.
    pub calibrated: ErrorStats,
}

/// An observation the robust loss down-weighted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outlier {
    /// Index among the fitted observations.
    pub index: usize,
    /// Line in the data file (0 when simulated).
    pub line: usize,
    /// Whitened residual norm.
    pub norm: f64,
    /// Final IRLS weight.
    pub weight: f64,
}
