//! The settings every calibration method shares, and the robust loss.

use crate::calibrate::Sigmas;
use crate::solve::Options;

/// Which robust loss, by name; the threshold defaults to the 99 % quantile
/// of the whitened block norm (chi with 3 or 6 degrees of freedom).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum LossKind {
    /// Plain least squares.
    #[default]
    None,
    /// Huber.
    Huber,
    /// Cauchy.
    Cauchy,
}

impl std::str::FromStr for LossKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" | "squared" => Ok(LossKind::None),
            "huber" => Ok(LossKind::Huber),
            "cauchy" => Ok(LossKind::Cauchy),
            _ => Err(format!("unknown loss `{s}`; use none, huber or cauchy")),
        }
    }
}

/// What every calibration method takes: the measurement standard
/// deviations (estimated where `None`), the rank threshold of the
/// identifiability analysis, the correlations worth reporting and the
/// solver's tolerances. What is particular to a method (the robust loss and
/// the held-out poses of the classical methods, a ball distance, a vision
/// setup) comes with the method.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Position standard deviation (m; pixels for vision); estimated from the data when `None`.
    pub sigma_pos: Option<f64>,
    /// Orientation standard deviation (rad); estimated when `None`.
    pub sigma_rot: Option<f64>,
    /// Rank threshold relative to the largest singular value.
    pub rank_tolerance: f64,
    /// Correlations above this are flagged.
    pub correlation_threshold: f64,
    /// Solver options.
    pub solver: Options,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            sigma_pos: None,
            sigma_rot: None,
            rank_tolerance: 1e-8,
            correlation_threshold: 0.9,
            solver: Options::default(),
        }
    }
}

impl Settings {
    /// The weights for the next fit from robust estimates `est`: the weights
    /// these settings give stay as given, estimates are kept off zero, and
    /// without orientation rows the orientation weight stays `current`'s.
    pub fn weights_from(&self, est: Sigmas, orientation: bool, current: Sigmas) -> Sigmas {
        Sigmas {
            pos: self.sigma_pos.unwrap_or(est.pos.max(1e-12)),
            rot: if orientation {
                self.sigma_rot.unwrap_or(est.rot.max(1e-12))
            } else {
                current.rot
            },
        }
    }
}
