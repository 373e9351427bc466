//! What a calibration is asked to do: the options of `etalon calibrate`,
//! in SI units, with the command's defaults.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::calibrate::LossKind;
use crate::data::{DataError, Table};
use crate::methods::Method;
use crate::methods::constrained::BallDistance;

use super::Error;

/// How much of the model the data support (methods position and pose).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Select {
    /// The gear ratios get a prior whose width is estimated from the data
    /// (empirical Bayes; the gears are held where the data show no gear
    /// error). The default.
    #[default]
    Prior,
    /// Every identifiable parameter, plain least squares.
    All,
    /// The nested set, strongest first or with the gears held, whose K-fold
    /// cross-validated prediction of left-out poses beats all's by more
    /// than its standard error (`folds` K, default 5).
    Cv,
}

impl Select {
    /// Name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Select::Prior => "prior",
            Select::All => "all",
            Select::Cv => "cv",
        }
    }
}

impl fmt::Display for Select {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Select {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "prior" => Ok(Select::Prior),
            "all" => Ok(Select::All),
            "cv" => Ok(Select::Cv),
            _ => Err(format!("unknown selection `{s}`; use prior, all or cv")),
        }
    }
}

/// A calibration's inputs beside the robot: the method, the measurement
/// file and the options, as `etalon calibrate` takes them. Lengths and
/// angles are SI (metres, radians); a vision fit's `sigma_pos` is pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// What the measurements are.
    pub method: Method,
    /// The measurement file (CSV), named in the report and the header as given.
    pub data: PathBuf,
    /// The measurements' CSV text when they are not in a file (arrays from
    /// Python, a log already in memory): read instead of `data`, which then
    /// only names them in messages, the report and the header.
    pub data_text: Option<String>,
    /// Camera and target setup with the initial guesses (method vision).
    pub setup: Option<PathBuf>,
    /// Known distances between balls' centres (method ball), SI.
    pub ball_distances: Vec<BallDistance>,
    /// Robust loss (methods position and pose).
    pub loss: LossKind,
    /// Robust loss threshold on the whitened residual norm of a pose.
    pub loss_threshold: Option<f64>,
    /// Position standard deviation (m; pixels for vision); estimated from
    /// the data where `None`.
    pub sigma_pos: Option<f64>,
    /// Orientation standard deviation (rad); estimated where `None`.
    pub sigma_rot: Option<f64>,
    /// Fraction of the poses (groups, images) kept out of the fit.
    pub holdout: f64,
    /// Seed of the held-out split and of the cross-validation folds.
    pub seed: u64,
    /// K-fold cross-validation besides the fit.
    pub folds: Option<usize>,
    /// Refit only these parameters (names or kinds as in `fixed:`) and
    /// hold the rest where the robot file has them.
    pub only: Vec<String>,
    /// Rank threshold relative to the largest singular value.
    pub rank_tolerance: f64,
    /// Model selection (methods position and pose); `None`: the default,
    /// [`Select::Prior`].
    pub select: Option<Select>,
    /// Method pose: each measured pose is the target in an instrument on
    /// the robot; invert them.
    pub invert_poses: bool,
    /// Compute the series of the before/after plots ([`super::Outcome::plots`]).
    pub plots: bool,
}

/// The measurements named `path`: its CSV `text` where given (they are not
/// in a file), else the file.
pub(super) fn measurements(path: &Path, text: Option<&str>) -> Result<Table, DataError> {
    match text {
        Some(text) => Table::parse(text, &path.display().to_string()),
        None => Table::read(path),
    }
}

impl Request {
    /// The command's defaults for `method` on the measurements in `data`.
    pub fn new(method: Method, data: impl AsRef<Path>) -> Request {
        Request {
            method,
            data: data.as_ref().to_path_buf(),
            data_text: None,
            setup: None,
            ball_distances: Vec::new(),
            loss: LossKind::None,
            loss_threshold: None,
            sigma_pos: None,
            sigma_rot: None,
            holdout: 0.0,
            seed: 1,
            folds: None,
            only: Vec::new(),
            rank_tolerance: 1e-8,
            select: None,
            invert_poses: false,
            plots: false,
        }
    }

    /// The measurements: `data_text` where given, else the file `data`.
    pub(crate) fn table(&self) -> Result<Table, DataError> {
        measurements(&self.data, self.data_text.as_deref())
    }

    /// The selection in force.
    pub fn selection(&self) -> Select {
        self.select.unwrap_or_default()
    }

    /// Options a method does not take are an error, not silently ignored;
    /// values out of range likewise.
    pub fn check(&self) -> Result<(), Error> {
        let m = self.method;
        let classical = matches!(m, Method::Position | Method::Pose);
        let grouped = m.constraint().is_some();
        let checks: [(&str, bool, bool, &str); 9] = [
            ("--invert-poses", self.invert_poses, m == Method::Pose, "pose"),
            (
                "--holdout",
                self.holdout != 0.0,
                classical || grouped || m == Method::Vision,
                "position, pose, ball, plane, self and vision",
            ),
            (
                "--folds",
                self.folds.is_some(),
                classical || grouped || m == Method::Vision,
                "position, pose, ball, plane, self and vision",
            ),
            ("--loss", self.loss != LossKind::None, classical, "position and pose"),
            ("--select", self.select.is_some(), classical, "position and pose"),
            (
                "--loss-threshold",
                self.loss_threshold.is_some(),
                classical,
                "position and pose",
            ),
            ("--setup", self.setup.is_some(), m == Method::Vision, "vision"),
            (
                "--ball-distance",
                !self.ball_distances.is_empty(),
                m == Method::Ball,
                "ball",
            ),
            (
                "--sigma-rot",
                self.sigma_rot.is_some(),
                matches!(m, Method::Pose | Method::SelfPose),
                "pose and self",
            ),
        ];
        for (option, given, taken, methods) in checks {
            if given && !taken {
                return Err(Error::Input(format!(
                    "{option} is not an option of method {m} (only of {methods})"
                )));
            }
        }
        for (name, v) in [
            ("--sigma-pos", self.sigma_pos),
            ("--sigma-rot", self.sigma_rot),
            ("--loss-threshold", self.loss_threshold),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(Error::Input(format!("{name} must be a positive number, not {v}")));
            }
        }
        if !(0.0..0.9).contains(&self.holdout) {
            return Err(Error::Input(format!("--holdout {} must be in [0, 0.9)", self.holdout)));
        }
        Ok(())
    }
}
