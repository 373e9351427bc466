//! Compensated targets for a controller that knows only the nominal model
//! ("program filtering", docs/compensation.md).
//!
//! For each target the calibrated model is inverted from the joint values
//! the nominal controller would use (or the previous target's solution): the
//! readings `q` that put the real robot on the target. Commanding the
//! filtered target `FK_nominal(q)` makes the nominal controller choose the
//! same `q`, so the real robot lands on the original target. Every row has
//! a status; none is silently wrong.
//!
//! ```
//! use etalon::compensate::{Target, Options, Status, compensate};
//! use etalon::{Chain, Model, Robot};
//! let src = "name: arm\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0.3 }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 0, d: 0.4, theta: 0, r: 0 }\ntool: { d: 0.3 }\nunits: { length: m, angle: deg }\n";
//! let nominal = Chain::new(Model::from_yaml_str(src, "arm.yaml").unwrap());
//! // The real robot: its second link is 2 mm longer.
//! let real = Chain::new(Model::from_yaml_str(&src.replace("d: 0.4", "d: 0.402"), "real.yaml").unwrap());
//! let q = [0.3, 0.5, -0.9];
//! let goal = nominal.pose(&nominal.prepare(&nominal.model().xi()), &q);
//! let out = compensate(&real, &nominal, &[Target::position(goal.pos, Some(q.to_vec()))], &Options::default());
//! assert_eq!(out[0].status, Status::Ok);
//! // The real robot, driven by the compensated readings, is on the target.
//! let reached = real.pose(&real.prepare(&real.model().xi()), &out[0].q);
//! assert!((reached.pos - goal.pos).norm() < 1e-9);
//! ```

use nalgebra::{Matrix6, Vector3, Vector6};

use crate::pose::{Pose, log_so3};
use crate::robot::Robot;

/// One target: a pose (or a position) in the world frame of the models, and
/// optionally the joint values the nominal controller would use for it.
#[derive(Clone, Debug)]
pub struct Target {
    /// The pose to reach (its rotation is ignored for a position target).
    pub pose: Pose,
    /// Whether the orientation is part of the target.
    pub orientation: bool,
    /// The nominal controller's readings (SI): the IK branch, and for a
    /// redundant arm the null-space position to keep.
    pub hint: Option<Vec<f64>>,
}

impl Target {
    /// A pose target.
    pub fn pose(pose: Pose, hint: Option<Vec<f64>>) -> Target {
        Target {
            pose,
            orientation: true,
            hint,
        }
    }

    /// A position target (a position-only tool).
    pub fn position(p: Vector3<f64>, hint: Option<Vec<f64>>) -> Target {
        Target {
            pose: Pose::from_parts(nalgebra::Matrix3::identity(), p),
            orientation: false,
            hint,
        }
    }
}

/// What became of a target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Reached within the tolerance, within the limits, well conditioned.
    Ok,
    /// Not reached within the tolerance.
    Unreachable,
    /// Reached, but the joint Jacobian's condition number exceeds the limit.
    NearSingular,
    /// Reached only outside a joint limit.
    Limit,
}

impl Status {
    /// The word written in the output.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Unreachable => "unreachable",
            Status::NearSingular => "near singular",
            Status::Limit => "limit",
        }
    }
}

/// Solver settings.
#[derive(Clone, Copy, Debug)]
pub struct Options {
    /// Largest position residual accepted (m).
    pub position_tolerance: f64,
    /// Largest orientation residual accepted (rad).
    pub orientation_tolerance: f64,
    /// Largest condition number of the joint Jacobian (orientation rows per
    /// metre) before a row is `near singular`.
    pub max_condition: f64,
    /// Most Newton iterations per target.
    pub max_iterations: usize,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            position_tolerance: 1e-9,
            orientation_tolerance: 1e-9,
            max_condition: 1e3,
            max_iterations: 30,
        }
    }
}

/// A compensated target.
#[derive(Clone, Debug)]
pub struct Compensated {
    /// Readings (SI) that put the calibrated robot on the target.
    pub q: Vec<f64>,
    /// The filtered target `FK_nominal(q)`, for a nominal controller.
    pub filtered: Pose,
    /// What became of the target.
    pub status: Status,
    /// |FK_calibrated(q) - target| (m).
    pub position_error: f64,
    /// Angle of the remaining rotation (rad); 0 for a position target.
    pub orientation_error: f64,
    /// Condition number of the joint Jacobian at `q`.
    pub condition: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Per-joint limits where the file gives them (continuous joints have none).
fn limits_of(model: &crate::Model) -> Vec<Option<(f64, f64)>> {
    model.moving_joints().iter().map(|&j| model.joints[j].limits).collect()
}

/// The rows of the task Jacobian (3 or 6) and `J J^T` padded to 6 x 6.
fn gram(jac: &[[f64; 6]], rows: usize) -> Matrix6<f64> {
    let mut a = Matrix6::identity();
    for r in 0..rows {
        for c in 0..rows {
            a[(r, c)] = jac.iter().map(|col| col[r] * col[c]).sum();
        }
    }
    a
}

/// The miss `[dp; dw]` of `q` (world frame), the joint Jacobian into `jac`.
fn miss<C: Robot>(robot: &C, prep: &C::Prepared, t: &Target, q: &[f64], jac: &mut [[f64; 6]]) -> Vector6<f64> {
    let pose = robot.pose_joint_jacobian(prep, q, jac);
    let dp = t.pose.pos - pose.pos;
    let dw = if t.orientation {
        log_so3(&(t.pose.rot * pose.rot.transpose()))
    } else {
        Vector3::zeros()
    };
    Vector6::new(dp.x, dp.y, dp.z, dw.x, dw.y, dw.z)
}

/// Position and orientation parts of a miss.
fn size(e: &Vector6<f64>) -> (f64, f64) {
    (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
}

/// Largest step of one iteration (rad or m): a compensation moves the
/// readings by the calibration's size, and a longer step could leave the
/// nominal solution's branch.
const MAX_STEP: f64 = 0.1;

/// Damped Newton (Levenberg-Marquardt) on the task from `q`, least-norm
/// steps; a step that makes the miss larger is retried with more damping,
/// so that a start near a singularity does not throw the arm onto another
/// branch. Returns the iterations used; `q`, `e` and `jac` are updated.
#[allow(clippy::too_many_arguments)]
fn reach<C: Robot>(
    robot: &C,
    prep: &C::Prepared,
    t: &Target,
    rows: usize,
    q: &mut Vec<f64>,
    e: &mut Vector6<f64>,
    jac: &mut Vec<[f64; 6]>,
    max_iterations: usize,
) -> usize {
    let n = q.len();
    let mut lambda: f64 = 0.0;
    let mut cand_jac = vec![[0.0; 6]; n];
    for it in 0..max_iterations {
        let (ep, ew) = size(e);
        if ep <= 1e-13 && ew <= 1e-13 {
            return it;
        }
        let mut accepted = false;
        for _ in 0..12 {
            let mut a = gram(jac, rows);
            for r in 0..rows {
                a[(r, r)] += lambda * lambda;
            }
            let Some(ch) = a.cholesky() else {
                lambda = lambda.max(1e-9) * 10.0;
                continue;
            };
            let y = ch.solve(e);
            let dq: Vec<f64> = (0..n).map(|k| (0..rows).map(|r| jac[k][r] * y[r]).sum()).collect();
            let big = dq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = if big > MAX_STEP { MAX_STEP / big } else { 1.0 };
            let cand: Vec<f64> = (0..n).map(|k| q[k] + scale * dq[k]).collect();
            let ce = miss(robot, prep, t, &cand, &mut cand_jac);
            let (cp, cw) = size(&ce);
            // Squared, as Gauss-Newton minimises (1 m weighs as 1 rad).
            if cp * cp + cw * cw < ep * ep + ew * ew {
                *q = cand;
                *e = ce;
                std::mem::swap(jac, &mut cand_jac);
                lambda = if lambda < 1e-8 { 0.0 } else { lambda * 0.1 };
                accepted = true;
                break;
            }
            lambda = lambda.max(1e-9) * 10.0;
        }
        if !accepted {
            return it + 1;
        }
    }
    max_iterations
}

/// The target reached from `q0`; for a redundant arm, then moved along the
/// self-motion back towards `q0` (the projection of `q0 - q` on the null
/// space of J, undamped) and reached again, until the solution is the one
/// nearest `q0`.
fn solve_one<C: Robot>(
    robot: &C,
    prep: &C::Prepared,
    t: &Target,
    q0: &[f64],
    opts: &Options,
) -> (Vec<f64>, f64, f64, f64, usize) {
    let n = q0.len();
    let rows = if t.orientation { 6 } else { 3 };
    let mut jac = vec![[0.0; 6]; n];
    let mut q = q0.to_vec();
    let mut e = miss(robot, prep, t, &q, &mut jac);
    let mut iterations = reach(robot, prep, t, rows, &mut q, &mut e, &mut jac, opts.max_iterations);
    if n > rows {
        for _ in 0..30 {
            let Some(ch) = gram(&jac, rows).cholesky() else { break };
            let w: Vec<f64> = (0..n).map(|k| q0[k] - q[k]).collect();
            let mut jw = Vector6::zeros();
            for r in 0..rows {
                jw[r] = (0..n).map(|k| jac[k][r] * w[k]).sum();
            }
            let z = ch.solve(&jw);
            let pull: Vec<f64> = (0..n)
                .map(|k| w[k] - (0..rows).map(|r| jac[k][r] * z[r]).sum::<f64>())
                .collect();
            let big = pull.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if big < 1e-12 {
                break;
            }
            let scale = if big > MAX_STEP { MAX_STEP / big } else { 1.0 };
            let mut moved: Vec<f64> = (0..n).map(|k| q[k] + scale * pull[k]).collect();
            let mut me = miss(robot, prep, t, &moved, &mut jac);
            iterations += 1 + reach(robot, prep, t, rows, &mut moved, &mut me, &mut jac, opts.max_iterations);
            let (mp, mw) = size(&me);
            if mp > 1e-13 || mw > 1e-13 {
                // The self-motion cost accuracy: keep the solution before it.
                miss(robot, prep, t, &q, &mut jac);
                break;
            }
            q = moved;
            e = me;
        }
    }
    let (ep, ew) = size(&e);
    // sigma_max / sigma_min of J, from the eigenvalues of J J^T.
    let a = gram(&jac, rows);
    let cond = if rows == 6 {
        let ev = a.symmetric_eigenvalues();
        (ev.max() / ev.min().max(f64::MIN_POSITIVE)).sqrt()
    } else {
        let ev = a.fixed_view::<3, 3>(0, 0).into_owned().symmetric_eigenvalues();
        (ev.max() / ev.min().max(f64::MIN_POSITIVE)).sqrt()
    };
    (q, ep, ew, cond, iterations)
}

/// Compensates each target: the readings for the calibrated robot, the
/// filtered target for the nominal controller, and a status. Targets with
/// joint values start from them (and are solved on two threads); the others
/// start from the previous target's solution (the first from the middle of
/// the joint limits).
pub fn compensate<C: Robot, N: Robot>(
    calibrated: &C,
    nominal: &N,
    targets: &[Target],
    opts: &Options,
) -> Vec<Compensated>
where
    C::Prepared: Sync,
    N::Prepared: Sync,
{
    let cxi = calibrated.model().xi();
    compensate_xi(calibrated, &cxi, nominal, &nominal.model().xi(), targets, opts)
}

/// [`compensate`] with explicit parameter vectors: a compiled robot type
/// with the calibrated `xi` runs the calibrated model on generated code.
pub fn compensate_xi<C: Robot, N: Robot>(
    calibrated: &C,
    calibrated_xi: &[f64],
    nominal: &N,
    nominal_xi: &[f64],
    targets: &[Target],
    opts: &Options,
) -> Vec<Compensated>
where
    C::Prepared: Sync,
    N::Prepared: Sync,
{
    let cprep = calibrated.prepare(calibrated_xi);
    let nprep = nominal.prepare(nominal_xi);
    let limits = limits_of(calibrated.model());
    let one = |t: &Target, q0: &[f64]| -> Compensated {
        let (q, ep, ew, cond, iterations) = solve_one(calibrated, &cprep, t, q0, opts);
        let outside = q
            .iter()
            .zip(&limits)
            .any(|(v, l)| l.is_some_and(|(lo, hi)| *v < lo - 1e-12 || *v > hi + 1e-12));
        let status = if ep > opts.position_tolerance || ew > opts.orientation_tolerance {
            Status::Unreachable
        } else if outside {
            Status::Limit
        } else if cond > opts.max_condition {
            Status::NearSingular
        } else {
            Status::Ok
        };
        Compensated {
            filtered: nominal.pose(&nprep, &q),
            q,
            status,
            position_error: ep,
            orientation_error: ew,
            condition: cond,
            iterations,
        }
    };
    let middle: Vec<f64> = limits
        .iter()
        .map(|l| l.map_or(0.0, |(lo, hi)| 0.5 * (lo + hi)))
        .collect();
    if targets.iter().all(|t| t.hint.is_some()) {
        let half = targets.len().div_ceil(2).max(1);
        let mut out: Vec<Compensated> = Vec::with_capacity(targets.len());
        std::thread::scope(|s| {
            let parts: Vec<_> = targets
                .chunks(half)
                .map(|chunk| {
                    s.spawn(|| {
                        chunk
                            .iter()
                            .map(|t| one(t, t.hint.as_deref().expect("hint")))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            for p in parts {
                out.extend(p.join().expect("a compensation thread panicked"));
            }
        });
        return out;
    }
    // Without joint values: what the nominal controller would choose, its
    // own IK from where the previous target left the arm.
    let mut prev = middle;
    let ik_opts = crate::ik::Options::default();
    let ik_target = |t: &Target| {
        if t.orientation {
            crate::ik::Target::Pose
        } else {
            crate::ik::Target::Position
        }
    };
    targets
        .iter()
        .map(|t| {
            let seed = match &t.hint {
                Some(h) => h.clone(),
                None => crate::ik::solve(nominal, &nprep, &t.pose, &prev, ik_target(t), &ik_opts)
                    .unwrap_or_else(|_| prev.clone()),
            };
            let c = one(t, &seed);
            prev = c.q.clone();
            c
        })
        .collect()
}
