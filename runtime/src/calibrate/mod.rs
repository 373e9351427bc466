//! Calibration: one driver for every method ([`driver`]), the settings they
//! share, the weights of the residual blocks, the uncertainty of the result
//! and the one result type. The methods themselves (`crate::methods`) bring
//! their residuals and their start.

pub mod driver;
pub mod error;
pub mod regressor;
pub mod result;
pub mod settings;
pub mod uncertainty;
pub mod weights;

pub use driver::{Experiment, Unknowns, calibrate, unknowns_of, with_unknowns};
pub use error::CalibrationError;
pub use regressor::RegressorParts;
pub use result::{Calibration, Comparison, ErrorStats, Outlier, error_stats, pose_errors};
pub use settings::{LossKind, Settings};
pub use uncertainty::{Prediction, position_std, predict};
pub use weights::{Sigmas, robust_sigma, settle_weights, weight_change};

use crate::model::{Model, ParamRef};

/// Joint parameters that moved beyond what a real robot differs from its
/// table: lengths by more than 10 % of the robot's size plus 10 mm, angles
/// by more than 15 degrees, gear ratios by more than 10 %. Base and tool are
/// not checked: the base is the instrument's frame, the tool often a guess.
pub fn implausible_parameters(model: &Model, nominal: &[f64], xi: &[f64]) -> Vec<String> {
    let size: f64 =
        model.joints.iter().map(|j| j.d.abs() + j.r.abs()).sum::<f64>() + model.tool.d.abs() + model.tool.r.abs();
    let mut out = Vec::new();
    for (k, p) in model.free_params().enumerate() {
        if !matches!(p.at, ParamRef::Joint(..)) {
            continue;
        }
        let d = (xi[k] - nominal[k]).abs();
        let bad = match p.unit() {
            crate::model::Unit::Length => d > 0.1 * size + 0.01,
            crate::model::Unit::Angle => d > 15f64.to_radians(),
            crate::model::Unit::Ratio => d > 0.1 * nominal[k].abs(),
        };
        if bad {
            out.push(format!("{} from {:.6} to {:.6} (SI)", p.name, nominal[k], xi[k]));
        }
    }
    out
}

/// A calibrated robot still off by more than this fraction of the spread of
/// the measured positions has not reached the data.
pub const IMPLAUSIBLE_FRACTION: f64 = 0.05;
