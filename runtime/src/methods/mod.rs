//! Calibration methods: each brings its residual, its analytic Jacobian
//! (chain rule on the robot's twist columns) and its starting point.

pub mod classical;
pub mod constrained;
pub mod vision;

use std::fmt;
use std::str::FromStr;

/// `full` with the unknowns `x` put in at the indices `active`: the whole
/// vector a problem over some of its entries evaluates.
pub fn with_unknowns(full: &[f64], active: &[usize], x: &[f64]) -> Vec<f64> {
    let mut f = full.to_vec();
    for (&k, &v) in active.iter().zip(x) {
        f[k] = v;
    }
    f
}

/// The entries `active` of `full`: a problem's unknowns.
pub fn unknowns_of(full: &[f64], active: &[usize]) -> Vec<f64> {
    active.iter().map(|&k| full[k]).collect()
}

/// What a method that estimates unknowns besides the robot's (centres,
/// planes, camera, target points) reports, in the order `[xi | extras]`.
#[derive(Clone, Debug)]
pub struct Estimated {
    /// The calibrated robot.
    pub model: crate::model::Model,
    /// Names of `[xi | extras]`.
    pub names: Vec<String>,
    /// Starting `[xi | extras]`.
    pub start: Vec<f64>,
    /// Estimated `[xi | extras]`.
    pub estimate: Vec<f64>,
    /// Number of robot parameters at the front of `names`.
    pub p: usize,
    /// Identifiability over the unknowns analysed.
    pub identifiability: crate::identify::Identifiability,
    /// Standard deviations (`None` where not identified).
    pub std: Vec<Option<f64>>,
    /// Covariance of the identified unknowns (`None` where singular).
    pub covariance: Option<crate::solve::Covariance>,
    /// The calibrated robot's own position uncertainty (1 sigma, from the
    /// robot part of the covariance) over the measured configurations,
    /// with what the method cannot see held as it is.
    pub predicted: Option<crate::calibrate::Prediction>,
    /// A posteriori variance factor.
    pub variance_factor: f64,
    /// Why the solver stopped.
    pub stop: crate::solve::Stop,
    /// Iterations over all passes.
    pub iterations: usize,
    /// What the method cannot see, the length reference, advice, in words.
    pub notes: Vec<String>,
    /// Set when the result cannot be trusted.
    pub warning: Option<String>,
}

impl Estimated {
    /// Whether the solve converged to a plausible result.
    pub fn converged(&self) -> bool {
        self.stop.converged() && self.warning.is_none()
    }

    /// The identified unknowns as indices into `names` (the
    /// identifiability analysis names only the unknowns it was given).
    pub fn identified(&self) -> Vec<usize> {
        let id = &self.identifiability;
        id.kept
            .iter()
            .filter_map(|&k| self.names.iter().position(|n| *n == id.names[k]))
            .collect()
    }
}

/// What the measurements are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Measured end-effector position (3 rows per pose).
    Position,
    /// Measured end-effector position and orientation (6 rows per pose).
    Pose,
    /// End effector held in ball joints (`ball` column).
    Ball,
    /// Tool tip touching planes (`plane` column).
    Plane,
    /// Groups of configurations reaching one pose (`pair` column).
    SelfPose,
    /// Groups of configurations reaching one position (`pair` column).
    SelfPosition,
    /// Pixels of target points (`pose,point,u,v` columns, `--setup` file).
    Vision,
}

impl Method {
    /// Residual rows per observation.
    pub fn rows(self) -> usize {
        match self {
            Method::Position => 3,
            Method::Pose => 6,
            Method::Vision => 2,
            other => other.constraint().map_or(3, |c| c.rows()),
        }
    }

    /// Name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Position => "position",
            Method::Pose => "pose",
            Method::Ball => "ball",
            Method::Plane => "plane",
            Method::SelfPose => "self",
            Method::SelfPosition => "self-position",
            Method::Vision => "vision",
        }
    }

    /// The constraint of a method without external measurement.
    pub fn constraint(self) -> Option<constrained::Constraint> {
        use constrained::Constraint;
        match self {
            Method::Ball => Some(Constraint::Ball),
            Method::Plane => Some(Constraint::Plane),
            Method::SelfPose => Some(Constraint::Same { orientation: true }),
            Method::SelfPosition => Some(Constraint::Same { orientation: false }),
            Method::Position | Method::Pose | Method::Vision => None,
        }
    }

    /// The CSV column naming each configuration's group.
    pub fn group_column(self) -> &'static str {
        match self {
            Method::Ball => "ball",
            Method::Plane => "plane",
            _ => "pair",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "position" => Ok(Method::Position),
            "pose" => Ok(Method::Pose),
            "ball" => Ok(Method::Ball),
            "plane" => Ok(Method::Plane),
            "self" => Ok(Method::SelfPose),
            "self-position" => Ok(Method::SelfPosition),
            "vision" => Ok(Method::Vision),
            _ => Err(format!(
                "unknown method `{s}`; use position, pose, vision, ball, plane, self or self-position"
            )),
        }
    }
}
