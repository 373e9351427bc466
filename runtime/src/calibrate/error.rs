//! Why a calibration cannot run: the data cannot determine the unknowns, or
//! the method's inputs contradict each other. The messages say what to do.

use std::fmt;

/// Why a calibration cannot run.
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationError {
    /// Method pose without measured orientations.
    MissingOrientation,
    /// Fewer distinct poses than the identifiable parameters need.
    TooFewPoses {
        /// Poses given.
        poses: usize,
        /// Distinct configurations among them.
        distinct: usize,
        /// Equations they give.
        equations: usize,
        /// Parameters this robot and method can identify (on a random design).
        identifiable: usize,
        /// Distinct poses needed at least.
        needed: usize,
    },
    /// Fewer residual rows than identifiable unknowns (grouped methods).
    TooFewConfigurations {
        /// Configurations given.
        configurations: usize,
        /// Equations they give.
        equations: usize,
        /// Identifiable unknowns.
        identifiable: usize,
        /// Configurations to add at least.
        more: usize,
    },
    /// Fewer pixel coordinates than identifiable unknowns (vision).
    TooFewPixels {
        /// Pixel coordinates observed.
        pixels: usize,
        /// Identifiable unknowns.
        identifiable: usize,
    },
    /// The solve left the parameters non-finite.
    Diverged,
    /// A known distance is a reference between balls, given to another method.
    DistanceNotBall,
    /// The known distance names a ball that is not in the data.
    UnknownBall {
        /// The label given.
        label: String,
        /// The labels in the data.
        balls: Vec<String>,
    },
    /// The known distance is between one ball and itself, or not positive.
    BadBallDistance,
    /// No length can serve as the scale's reference.
    NoLengthReference,
    /// A pose with no observed point (vision).
    NoVisiblePoint {
        /// The pose's label.
        pose: String,
    },
    /// Too few observations to place the camera by the direct linear transform.
    CameraPlacement,
    /// A point behind the camera with the initial model (vision).
    BehindCamera {
        /// The pose's label.
        pose: String,
        /// The point (1-based).
        point: usize,
        /// Its line in the data file.
        line: usize,
    },
    /// The board's points do not define a pose (vision).
    Board(String),
    /// The board's pose cannot be computed from one image (vision).
    BoardView {
        /// The pose's label.
        pose: String,
        /// The points observed in it.
        points: usize,
        /// The data file line of its first observation.
        line: usize,
    },
    /// The closed-form start found no hand-eye transform (vision).
    HandEye,
    /// No intrinsics given, and no closed form for them (vision).
    NoIntrinsics,
}

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibrationError::MissingOrientation => {
                f.write_str("method pose needs measured orientations (qw,qx,qy,qz)")
            }
            CalibrationError::TooFewPoses {
                poses,
                distinct,
                equations,
                identifiable,
                needed,
            } => {
                let what = if distinct < poses {
                    format!("{poses} poses with only {distinct} distinct configurations")
                } else {
                    format!("{poses} poses")
                };
                write!(
                    f,
                    "too few poses: {what} give {equations} equations for the {identifiable} parameters this robot and method can identify; at least {needed} distinct poses are needed, and three times that is advised"
                )
            }
            CalibrationError::TooFewConfigurations {
                configurations,
                equations,
                identifiable,
                more,
            } => write!(
                f,
                "too few configurations: {configurations} rows give {equations} equations for {identifiable} identifiable unknowns; add configurations (at least {more} more)"
            ),
            CalibrationError::TooFewPixels { pixels, identifiable } => write!(
                f,
                "too few observations: {pixels} pixels for {identifiable} identifiable unknowns"
            ),
            CalibrationError::Diverged => {
                f.write_str("the solve diverged (non-finite parameters); check units and the data")
            }
            CalibrationError::DistanceNotBall => {
                f.write_str("a distance between two balls is a reference for the ball method only")
            }
            CalibrationError::UnknownBall { label, balls } => write!(
                f,
                "--ball-distance: no ball `{label}` in the data (balls: {})",
                balls.join(", ")
            ),
            CalibrationError::BadBallDistance => {
                f.write_str("--ball-distance needs two different balls and a positive distance")
            }
            CalibrationError::NoLengthReference => f.write_str("no length parameter can serve as the length reference"),
            CalibrationError::NoVisiblePoint { pose } => write!(f, "pose `{pose}` has no visible point"),
            CalibrationError::CameraPlacement => f.write_str("cannot place the camera: fewer than 6 observations"),
            CalibrationError::BehindCamera { pose, point, line } => write!(
                f,
                "pose `{pose}` point {point} (line {line}) is behind the camera with the initial model: check the mounting and the point coordinates"
            ),
            CalibrationError::Board(why) => write!(f, "board: {why}"),
            CalibrationError::BoardView { pose, points, line } => write!(
                f,
                "pose `{pose}` (from line {line}): the board's pose in the camera cannot be computed from its {points} observed points (a degenerate view: too few points, all on a line, or the board seen edge-on); remove the pose or give more points"
            ),
            CalibrationError::NoIntrinsics => f.write_str(
                "the setup gives no intrinsics and they cannot be started in closed form: that needs a flat board (board: grid, or points in one plane) seen in at least 3 differently tilted views; otherwise give intrinsics: { fx, fy, cx, cy }",
            ),
            CalibrationError::HandEye => f.write_str(
                "the camera mount cannot be started in closed form: the poses turn about fewer than two distinct axes; give the mount in the robot file or vary the orientations",
            ),
        }
    }
}

impl std::error::Error for CalibrationError {}
