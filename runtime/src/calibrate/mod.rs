//! Calibration: one driver for every method ([`driver`]), the settings they
//! share, the weights of the residual blocks, the uncertainty of the result
//! and the one result type. The methods themselves (`crate::methods`) bring
//! their residuals and their start.

pub mod driver;
pub mod error;
pub mod plausibility;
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
pub use uncertainty::{
    EXTRAPOLATION, Forecast, LackOfFit, Prediction, chi_square_tail, file_uncertainty, position_std, predict,
};
pub use weights::{Sigmas, robust_sigma, settle_weights, weight_change};

/// A calibrated robot still off by more than this fraction of the spread of
/// the measured positions has not reached the data.
pub const IMPLAUSIBLE_FRACTION: f64 = 0.05;
