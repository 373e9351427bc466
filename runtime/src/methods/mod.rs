//! Calibration methods: each brings its residual, its analytic Jacobian
//! (chain rule on the robot's twist columns) and its starting point.

pub mod classical;
pub mod constrained;

use std::fmt;
use std::str::FromStr;

/// What the measurements are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Measured end-effector position (3 rows per pose).
    Position,
    /// Measured end-effector position and orientation (6 rows per pose).
    Pose,
}

impl Method {
    /// Residual rows per observation.
    pub fn rows(self) -> usize {
        match self {
            Method::Position => 3,
            Method::Pose => 6,
        }
    }

    /// Name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Position => "position",
            Method::Pose => "pose",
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
            "vision" | "ball" | "plane" | "self" => Err(format!(
                "method `{s}` is not available yet in this version; use position or pose"
            )),
            _ => Err(format!("unknown method `{s}`; use position or pose")),
        }
    }
}
