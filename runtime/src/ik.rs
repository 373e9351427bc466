//! Inverse kinematics by damped least squares on the joint Jacobian, with
//! the joint limits respected (steps are clamped into the limits). Used by
//! the simulator of the constrained and self-calibration methods, and a
//! public API of its own.
//!
//! ```
//! use etalon::{Chain, Model, Robot, ik};
//! let m = Model::from_yaml_str("
//! name: arm
//! joints:
//!   - { sigma: 0, alpha: 0,    d: 0,   theta: 0, r: 0 }
//!   - { sigma: 0, alpha: -1.5707963267948966, d: 0, theta: 0, r: 0 }
//!   - { sigma: 0, alpha: 0,    d: 0.4, theta: 0, r: 0 }
//! tool: { d: 0.3 }
//! ", "arm.yaml").unwrap();
//! let robot = Chain::new(m);
//! let prep = robot.prepare(&robot.model().xi());
//! let goal = robot.pose(&prep, &[0.3, -0.5, 0.8]);
//! let q = ik::solve(&robot, &prep, &goal, &[0.0; 3], ik::Target::Position, &ik::Options::default()).unwrap();
//! let reached = robot.pose(&prep, &q);
//! assert!((reached.pos - goal.pos).norm() < 1e-9);
//! ```

use nalgebra::{DMatrix, DVector, Vector3};

use crate::pose::{Pose, log_so3};
use crate::robot::Robot;

/// What must be reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// The end-effector position only (3 equations).
    Position,
    /// Position and orientation (6 equations).
    Pose,
}

/// Solver settings.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Most iterations.
    pub max_iterations: usize,
    /// Position tolerance (m).
    pub position_tolerance: f64,
    /// Orientation tolerance (rad).
    pub orientation_tolerance: f64,
    /// Damping (m, rad): lambda in (J^T J + lambda^2 I) dq = J^T e.
    pub damping: f64,
    /// Largest joint step per iteration (rad or m).
    pub max_step: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            max_iterations: 200,
            position_tolerance: 1e-10,
            orientation_tolerance: 1e-10,
            damping: 1e-3,
            max_step: 0.3,
        }
    }
}

/// Why inverse kinematics failed.
#[derive(Clone, Debug, PartialEq)]
pub struct IkError {
    /// Remaining position error (m).
    pub position_error: f64,
    /// Remaining orientation error (rad).
    pub orientation_error: f64,
}

impl std::fmt::Display for IkError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "inverse kinematics did not reach the target within the joint limits (left {:.3e} m, {:.3e} rad)",
            self.position_error, self.orientation_error
        )
    }
}

impl std::error::Error for IkError {}

/// Readings reaching `goal` from `q0`, within the model's joint limits.
pub fn solve<R: Robot>(
    robot: &R,
    prep: &R::Prepared,
    goal: &Pose,
    q0: &[f64],
    target: Target,
    opts: &Options,
) -> Result<Vec<f64>, IkError> {
    let n = robot.n_readings();
    let limits = robot.model().reading_limits();
    let mut q: Vec<f64> = q0.iter().zip(&limits).map(|(v, (lo, hi))| v.clamp(*lo, *hi)).collect();
    let mut jac = vec![[0.0; 6]; n];
    let rows = if target == Target::Pose { 6 } else { 3 };
    let mut last = IkError {
        position_error: f64::INFINITY,
        orientation_error: f64::INFINITY,
    };
    for _ in 0..opts.max_iterations {
        let pose = robot.pose_joint_jacobian(prep, &q, &mut jac);
        let dp: Vector3<f64> = goal.pos - pose.pos;
        // The log map, not the antisymmetric part: that one vanishes at a
        // half turn, where a flipped tool would pass for the goal.
        let dw = log_so3(&(goal.rot * pose.rot.transpose()));
        last = IkError {
            position_error: dp.norm(),
            orientation_error: if rows == 6 { dw.norm() } else { 0.0 },
        };
        if last.position_error <= opts.position_tolerance && last.orientation_error <= opts.orientation_tolerance {
            return Ok(q);
        }
        let j = DMatrix::from_fn(rows, n, |r, c| jac[c][r]);
        let e = DVector::from_fn(rows, |r, _| if r < 3 { dp[r] } else { dw[r - 3] });
        // (J^T J + l^2 I) dq = J^T e, on the small n x n system.
        let a = j.transpose() * &j + DMatrix::identity(n, n) * opts.damping * opts.damping;
        let Some(dq) = a.cholesky().map(|c| c.solve(&(j.transpose() * e))) else {
            break;
        };
        let scale = (opts.max_step / dq.amax().max(f64::MIN_POSITIVE)).min(1.0);
        for k in 0..n {
            q[k] = (q[k] + scale * dq[k]).clamp(limits[k].0, limits[k].1);
        }
    }
    Err(last)
}
