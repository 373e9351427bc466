//! The least-squares problem: residuals and analytic Jacobian of each observed
//! point, and the reprojection of images from their readings alone.

use crate::camera::project;
use crate::pose::Pose;
use crate::robot::Robot;
use crate::solve::{BlockVisitor, Problem};
use nalgebra::{Matrix3, Vector3};

use super::*;

/// The vision least-squares problem.
pub struct VisionProblem<'a, R: Robot> {
    /// The robot.
    pub robot: &'a R,
    /// The pixels.
    pub data: &'a VisionData,
    /// Mounting.
    pub mounting: Mounting,
    /// Indices of the unknowns in `[xi | intrinsics | points]`.
    pub active: Vec<usize>,
    /// The full vector.
    pub full: Vec<f64>,
    /// Pixel standard deviation.
    pub sigma: f64,
    /// Whether the points are a board's, in its own frame, placed in the
    /// world by the last 6 unknowns `[x y z rx ry rz]` (a camera on the
    /// robot; [`Setup::board_unknowns`]).
    pub board_pose: bool,
}

impl<R: Robot> VisionProblem<'_, R> {
    /// The full vector for unknowns `x`.
    pub fn combined(&self, x: &[f64]) -> Vec<f64> {
        crate::calibrate::with_unknowns(&self.full, &self.active, x)
    }

    /// The unknowns' current values.
    pub fn x0(&self) -> Vec<f64> {
        crate::calibrate::unknowns_of(&self.full, &self.active)
    }

    /// The board's rotation `R(w)` and the right Jacobian `J_r(w)` at `f`
    /// (once per evaluation, not per observation), where the board has a
    /// pose of its own.
    fn board_rotation(&self, f: &[f64]) -> Option<(Matrix3<f64>, Matrix3<f64>)> {
        self.board_pose.then(|| {
            let nb = f.len() - 6;
            let w = Vector3::new(f[nb + 3], f[nb + 4], f[nb + 5]);
            (crate::pose::exp_so3(&w), crate::pose::right_jacobian(&w))
        })
    }

    /// Camera-frame point and its derivatives (3 x width, column-major by
    /// unknown) of observation `o`; `board` from [`Self::board_rotation`].
    fn point(
        &self,
        f: &[f64],
        board: Option<&(Matrix3<f64>, Matrix3<f64>)>,
        pose: &Pose,
        cols: Option<&[[f64; 6]]>,
        k: usize,
        dp: Option<&mut [Vector3<f64>]>,
    ) -> Vector3<f64> {
        let p = self.robot.n_params();
        let base = p + 8 + 3 * k;
        let x = Vector3::new(f[base], f[base + 1], f[base + 2]);
        if let Some(rotation) = board {
            return self.board_point(f, rotation, pose, cols, base, &x, dp);
        }
        match self.mounting {
            Mounting::Fixed => {
                let pc = pose.transform_point(&x);
                if let (Some(cols), Some(dp)) = (cols, dp) {
                    for (i, c) in cols.iter().enumerate() {
                        let w = Vector3::new(c[3], c[4], c[5]);
                        dp[i] = Vector3::new(c[0], c[1], c[2]) + w.cross(&(pc - pose.pos));
                    }
                    for a in 0..3 {
                        dp[base + a] = pose.rot.column(a).into();
                    }
                }
                pc
            }
            Mounting::OnRobot => {
                let rt = pose.rot.transpose();
                let pc = rt * (x - pose.pos);
                if let (Some(cols), Some(dp)) = (cols, dp) {
                    for (i, c) in cols.iter().enumerate() {
                        let w = Vector3::new(c[3], c[4], c[5]);
                        dp[i] = -(rt * (Vector3::new(c[0], c[1], c[2]) + w.cross(&(x - pose.pos))));
                    }
                    for a in 0..3 {
                        dp[base + a] = rt.column(a).into();
                    }
                }
                pc
            }
        }
    }

    /// The camera-frame point of board point `x` (board frame, at `base`
    /// in `f`) for a camera on the robot, `P_c = mT_E^-1 B x` with `B` the
    /// board's pose (the last 6 entries of `f`), and its derivatives: the
    /// robot's through the twist columns, the board's translation through
    /// `mT_E^-1`'s rotation, its rotation vector `w` through the right
    /// Jacobian, `d(R(w) x)/dw = -R [x]x J_r(w)` (`docs/methods.md`).
    #[allow(clippy::too_many_arguments)] // the point's inputs, and where its derivatives go
    fn board_point(
        &self,
        f: &[f64],
        (r, jr): &(Matrix3<f64>, Matrix3<f64>),
        pose: &Pose,
        cols: Option<&[[f64; 6]]>,
        base: usize,
        x: &Vector3<f64>,
        dp: Option<&mut [Vector3<f64>]>,
    ) -> Vector3<f64> {
        let nb = f.len() - 6;
        let xw = r * x + Vector3::new(f[nb], f[nb + 1], f[nb + 2]);
        let rt = pose.rot.transpose();
        let pc = rt * (xw - pose.pos);
        if let (Some(cols), Some(dp)) = (cols, dp) {
            for (i, c) in cols.iter().enumerate() {
                let wc = Vector3::new(c[3], c[4], c[5]);
                dp[i] = -(rt * (Vector3::new(c[0], c[1], c[2]) + wc.cross(&(xw - pose.pos))));
            }
            let rr = rt * r;
            let dw = -(rr * crate::pose::skew(x) * jr);
            for a in 0..3 {
                dp[base + a] = rr.column(a).into();
                dp[nb + a] = rt.column(a).into();
                dp[nb + 3 + a] = dw.column(a).into();
            }
        }
        pc
    }

    fn intrinsics(&self, f: &[f64]) -> [f64; 8] {
        let p = self.robot.n_params();
        std::array::from_fn(|i| f[p + i])
    }
}

/// A residual large enough to reject a step that puts a point behind the camera.
pub(super) const BEHIND: f64 = 1e6;

impl<R: Robot> Problem for VisionProblem<'_, R> {
    fn n_blocks(&self) -> usize {
        self.data.obs.len()
    }
    fn block_rows(&self) -> usize {
        2
    }
    fn n_unknowns(&self) -> usize {
        self.active.len()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        let f = self.combined(x);
        let prep = self.robot.prepare(&f[..self.robot.n_params()]);
        let k = self.intrinsics(&f);
        let poses: Vec<Pose> = self.data.q.iter().map(|q| self.robot.pose(&prep, q)).collect();
        let board = self.board_rotation(&f);
        for (i, &(pose, point, uv, _)) in self.data.obs.iter().enumerate() {
            let pc = self.point(&f, board.as_ref(), &poses[pose], None, point, None);
            match project(&k, &pc) {
                Some(pr) => {
                    r[2 * i] = (uv[0] - pr.uv[0]) / self.sigma;
                    r[2 * i + 1] = (uv[1] - pr.uv[1]) / self.sigma;
                }
                None => {
                    r[2 * i] = BEHIND;
                    r[2 * i + 1] = BEHIND;
                }
            }
        }
    }
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
        let f = self.combined(x);
        let p = self.robot.n_params();
        let prep = self.robot.prepare(&f[..p]);
        let k = self.intrinsics(&f);
        let mut cols = vec![[0.0; 6]; p];
        let mut dp = vec![Vector3::zeros(); f.len()];
        let n = self.active.len();
        let mut j = vec![0.0; 2 * n];
        let mut last: Option<(usize, Pose)> = None;
        let board = self.board_rotation(&f);
        for b in blocks {
            let (pose_i, point, uv, _) = self.data.obs[b];
            let pose = match &last {
                Some((i, pose)) if *i == pose_i => *pose,
                _ => {
                    let pose = self.robot.pose_param_jacobian(&prep, &self.data.q[pose_i], &mut cols);
                    last = Some((pose_i, pose));
                    pose
                }
            };
            dp.iter_mut().for_each(|v| *v = Vector3::zeros());
            let pc = self.point(&f, board.as_ref(), &pose, Some(&cols), point, Some(&mut dp));
            let Some(pr) = project(&k, &pc) else {
                visit(b, &[BEHIND, BEHIND], &j);
                continue;
            };
            let r = [(uv[0] - pr.uv[0]) / self.sigma, (uv[1] - pr.uv[1]) / self.sigma];
            for (c, &a) in self.active.iter().enumerate() {
                let d = if (p..p + 8).contains(&a) {
                    pr.d_intrinsics[a - p]
                } else {
                    let g = pr.d_point * dp[a];
                    [g[0], g[1]]
                };
                j[c] = -d[0] / self.sigma;
                j[n + c] = -d[1] / self.sigma;
            }
            visit(b, &r, &j);
        }
    }
}

/// Reprojection RMS (pixels) of the images `data` predicted by a vision
/// calibration's `full` vector (`[xi | intrinsics | points | board]`, e.g.
/// [`Calibration::estimate`](crate::calibrate::Calibration::estimate) or `start`): the error on images it was not
/// fitted to, from the readings alone. A point the model puts behind the
/// camera counts as a miss of 1e6 px.
pub fn reprojection_rms<R: Robot>(robot: &R, data: &VisionData, setup: &Setup, full: &[f64]) -> f64 {
    rms_at(robot, data, setup, full.to_vec())
}

/// The reprojection error (pixels, the distance between the observed and
/// the predicted pixel) of every observation of `data` at `full` (see
/// [`reprojection_rms`]); 1e6 px where the model puts the point behind
/// the camera.
pub fn pixel_errors<R: Robot>(robot: &R, data: &VisionData, setup: &Setup, full: &[f64]) -> Vec<f64> {
    pixel_residuals(robot, data, setup, full.to_vec())
        .chunks(2)
        .map(|d| d[0].hypot(d[1]).min(BEHIND))
        .collect()
}

/// The residuals (pixels, `u` and `v` of each observation) of `full` with
/// every unknown held; [`BEHIND`] for a point behind the camera.
pub(super) fn pixel_residuals<R: Robot>(robot: &R, data: &VisionData, setup: &Setup, full: Vec<f64>) -> Vec<f64> {
    let pr = VisionProblem {
        robot,
        data,
        mounting: setup.mounting,
        active: Vec::new(),
        full,
        sigma: 1.0,
        board_pose: setup.board_unknowns(),
    };
    let mut r = vec![0.0; pr.n_residuals()];
    pr.residuals(&[], &mut r);
    r
}

/// Reprojection RMS (pixels) of `full` with every unknown held.
pub(super) fn rms_at<R: Robot>(robot: &R, data: &VisionData, setup: &Setup, full: Vec<f64>) -> f64 {
    let r = pixel_residuals(robot, data, setup, full);
    (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt()
}
