//! Calibration methods: each brings its residual, its analytic Jacobian
//! (chain rule on the robot's twist columns) and its starting point.

pub mod classical;
pub mod constrained;
pub mod vision;

use std::fmt;
use std::str::FromStr;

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
