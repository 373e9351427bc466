//! Vision-based calibration (`docs/methods.md`, vision): pixels of target points,
//! with the camera and the target calibrated together with the robot.
//!
//! - Camera fixed in the world, target on the robot: the camera frame is the
//!   measurement frame (the base parameters place the robot in it), the
//!   target points are given in the tool frame: `P_c = mT_E(q) X`.
//! - Camera on the robot, target fixed: the tool frame is the camera frame,
//!   the points are given in the world frame: `P_c = mT_E(q)^-1 X`; the world
//!   frame itself is not measured (the base is a gauge, held at nominal).
//!
//! Unknowns `[xi | fx fy cx cy k1 k2 p1 p2 | X_1 .. X_J]`; residual of each
//! observed point `(uv_measured - uv) / sigma` (2 rows), Jacobian by the
//! chain rule: `d uv / dP_c` (camera) times `dP_c/dxi` from the twist
//! columns, `dP_c/dX` a rotation, `d uv / d intrinsics` directly.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

pub use crate::board::dlt_pose;
use crate::calibrate::driver::{Experiment, Finished, Unknowns};
use crate::calibrate::{Calibration, CalibrationError, Settings, robust_sigma};
use crate::camera::{INTRINSICS, project};
use crate::data::{DataError, Table};
use crate::methods::classical::Sigmas;
use crate::model::{Model, ModelError, Unit};
use crate::pose::Pose;
pub use crate::pose::{pose_of_vector, vector_of_pose};
use crate::robot::Robot;
use crate::solve::{BlockVisitor, Problem};

/// Where the camera is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum Mounting {
    /// Fixed in the world, looking at a target carried by the robot.
    #[serde(rename = "fixed")]
    Fixed,
    /// Carried by the robot (the tool frame), looking at a fixed target.
    #[serde(rename = "on-robot")]
    OnRobot,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImage {
    width: f64,
    height: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntrinsics {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    #[serde(default)]
    k1: f64,
    #[serde(default)]
    k2: f64,
    #[serde(default)]
    p1: f64,
    #[serde(default)]
    p2: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    cols: usize,
    rows: usize,
    spacing: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBoard {
    points: Option<Vec<[f64; 3]>>,
    grid: Option<RawGrid>,
    pose: Option<[f64; 6]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSetup {
    image: RawImage,
    intrinsics: Option<RawIntrinsics>,
    mounting: Mounting,
    points: Option<Vec<[f64; 3]>>,
    board: Option<RawBoard>,
    #[serde(default)]
    fixed: Vec<String>,
}

/// A rigid calibration board: its points (in [`Setup::points`]) are known
/// in its own frame, its pose is estimated. For a camera on the robot that
/// pose is the board's in the world (6 unknowns `board.x .. board.rz`);
/// for a fixed camera the board is on the flange and its pose is the tool
/// frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Board {
    /// A guess of the board's pose, `[x, y, z, rx, ry, rz]` (metres, and a
    /// rotation vector in rad): `world_T_board` for a camera on the robot,
    /// `flange_T_board` (the tool frame) for a fixed camera. A closed form
    /// (per-image board poses and the hand-eye equation) starts the fit
    /// when it is `None`.
    pub pose: Option<[f64; 6]>,
}

/// The camera and target of a vision experiment (SI inside).
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Image width and height (pixels).
    pub image: (f64, f64),
    /// Initial intrinsics, [`INTRINSICS`] order; `None`: a closed form
    /// from the board's views (Zhang's method), distortion starting at zero.
    pub intrinsics: Option<[f64; 8]>,
    /// Camera mounting.
    pub mounting: Mounting,
    /// Initial target points (tool frame for a fixed camera, world frame
    /// for a camera on the robot), metres; with a [`Board`], the board's
    /// points in its own frame (known, never estimated).
    pub points: Vec<Vector3<f64>>,
    /// A rigid board of known geometry and unknown pose, or `None` for free
    /// target points.
    pub board: Option<Board>,
    /// Held quantities: intrinsic names, `intrinsics` (fx fy cx cy),
    /// `distortion` (k1 k2 p1 p2), `points`, `point[K]`, or `board` (its pose).
    pub fixed: Vec<String>,
}

impl Setup {
    /// Parses a setup file; lengths in the robot file's unit.
    pub fn from_yaml_str(src: &str, file: &str, model: &Model) -> Result<Setup, ModelError> {
        let de = serde_yaml::Deserializer::from_str(src);
        let raw: RawSetup = serde_path_to_error::deserialize(de).map_err(|e| {
            let inner = e.inner();
            let loc = inner.location();
            let text = inner.to_string();
            let msg = text.split(" at line ").next().unwrap_or(&text).to_string();
            ModelError::new(file, e.path().to_string(), msg).at(loc.map(|l| (l.line(), l.column())))
        })?;
        let bad = |key: &str, message: String| ModelError::new(file, key, message);
        let intrinsics = match &raw.intrinsics {
            Some(i) => {
                let k = [i.fx, i.fy, i.cx, i.cy, i.k1, i.k2, i.p1, i.p2];
                if k.iter().any(|v| !v.is_finite()) || i.fx <= 0.0 || i.fy <= 0.0 {
                    return Err(bad(
                        "intrinsics",
                        "focal lengths must be positive and every value finite".into(),
                    ));
                }
                Some(k)
            }
            None => None,
        };
        if !(raw.image.width > 0.0 && raw.image.height > 0.0) {
            return Err(bad("image", "width and height must be positive".into()));
        }
        let l = model.units.to_si(Unit::Length);
        let (points, board) = match (raw.points, raw.board) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "points",
                    "give either free target `points` or a rigid `board`, not both".into(),
                ));
            }
            (None, None) => {
                return Err(bad(
                    "board",
                    "the target is missing: give a rigid `board` (points or grid) or free target `points`".into(),
                ));
            }
            (Some(points), None) => {
                if points.len() < 4 || points.iter().flatten().any(|v| !v.is_finite()) {
                    return Err(bad(
                        "points",
                        format!("at least 4 finite target points are needed, found {}", points.len()),
                    ));
                }
                (
                    points.iter().map(|p| Vector3::new(p[0], p[1], p[2]) * l).collect(),
                    None,
                )
            }
            (None, Some(b)) => {
                let points: Vec<Vector3<f64>> = match (b.points, b.grid) {
                    (Some(p), None) => {
                        if p.iter().flatten().any(|v| !v.is_finite()) {
                            return Err(bad("board.points", "every coordinate must be finite".into()));
                        }
                        p.iter().map(|p| Vector3::new(p[0], p[1], p[2]) * l).collect()
                    }
                    (None, Some(g)) => {
                        if !(g.spacing.is_finite() && g.spacing > 0.0) {
                            return Err(bad("board.grid.spacing", "the spacing must be positive".into()));
                        }
                        crate::board::grid(g.cols, g.rows, g.spacing * l)
                    }
                    _ => {
                        return Err(bad(
                            "board",
                            "give the board's `points` (in its own frame) or its `grid` (cols, rows, spacing), one of the two".into(),
                        ));
                    }
                };
                crate::board::shape(&points).map_err(|m| bad("board", m))?;
                let pose = match b.pose {
                    Some(v) if v.iter().any(|x| !x.is_finite()) => {
                        return Err(bad("board.pose", "every value must be finite".into()));
                    }
                    Some(v) => Some([v[0] * l, v[1] * l, v[2] * l, v[3], v[4], v[5]]),
                    None => None,
                };
                (points, Some(Board { pose }))
            }
        };
        for f in &raw.fixed {
            let ok = INTRINSICS.contains(&f.as_str())
                || ["intrinsics", "distortion", "points"].contains(&f.as_str())
                || (f == "board" && board.is_some() && raw.mounting == Mounting::OnRobot)
                || f.strip_prefix("point[")
                    .and_then(|r| r.strip_suffix(']'))
                    .and_then(|k| k.parse::<usize>().ok())
                    .is_some_and(|k| k >= 1 && k <= points.len());
            if !ok {
                return Err(bad(
                    "fixed",
                    format!(
                        "`{f}` is not fx, fy, cx, cy, k1, k2, p1, p2, intrinsics, distortion, points, point[K] (1..{}){}",
                        points.len(),
                        match (&board, raw.mounting) {
                            (Some(_), Mounting::OnRobot) => " or board",
                            (Some(_), Mounting::Fixed) =>
                                " (a board on the flange is the tool frame: hold it in the robot file)",
                            _ => "",
                        }
                    ),
                ));
            }
        }
        if raw.fixed.iter().any(|f| f == "board") && board.as_ref().is_some_and(|b| b.pose.is_none()) {
            return Err(bad("fixed", "`board` is held: give its pose (board.pose)".into()));
        }
        Ok(Setup {
            image: (raw.image.width, raw.image.height),
            intrinsics,
            mounting: raw.mounting,
            points,
            board,
            fixed: raw.fixed,
        })
    }

    /// Whether the board's pose is estimated as 6 unknowns of its own (a
    /// board in the world seen by a camera on the robot).
    pub fn board_unknowns(&self) -> bool {
        self.board.is_some() && self.mounting == Mounting::OnRobot
    }

    /// The target points where the problem places them: the tool frame
    /// for a fixed camera, the world for a camera on the robot (a board's
    /// points through its pose guess, or its own frame without one).
    pub fn target_points(&self) -> Vec<Vector3<f64>> {
        match (&self.board, self.mounting) {
            (Some(Board { pose: Some(v) }), Mounting::OnRobot) => {
                let b = pose_of_vector(v);
                self.points.iter().map(|p| b.transform_point(p)).collect()
            }
            _ => self.points.clone(),
        }
    }

    /// The target's normal where [`Setup::target_points`] puts its points
    /// (the tool frame for a fixed camera, the world for a camera on the
    /// robot): the z axis of its frame, a board's through its pose guess.
    pub fn target_normal(&self) -> Vector3<f64> {
        match (&self.board, self.mounting) {
            (Some(Board { pose: Some(v) }), Mounting::OnRobot) => pose_of_vector(v).rot.column(2).into(),
            _ => Vector3::z(),
        }
    }

    /// Target point `x` (placed as [`Setup::target_points`] places it) in
    /// the camera frame at measurement pose `pose` (`camera_T_tool` for a
    /// fixed camera, `world_T_camera` for one on the robot), and the cosine
    /// of the angle between the target's `normal` and the line from the
    /// point to the camera (not positive: the point is seen from behind).
    pub fn view(&self, pose: &Pose, x: &Vector3<f64>, normal: &Vector3<f64>) -> (Vector3<f64>, f64) {
        let (pc, normal, to_camera) = match self.mounting {
            Mounting::Fixed => {
                let pc = pose.transform_point(x);
                (pc, pose.rot * normal, -pc)
            }
            Mounting::OnRobot => (pose.inverse().transform_point(x), *normal, pose.pos - x),
        };
        let d = to_camera.norm();
        (pc, if d > 0.0 { normal.dot(&to_camera) / d } else { 0.0 })
    }

    /// Whether pixel `uv` is inside the image.
    pub fn in_image(&self, uv: &[f64; 2]) -> bool {
        uv[0] >= 0.0 && uv[1] >= 0.0 && uv[0] < self.image.0 && uv[1] < self.image.1
    }

    /// Reads a setup file.
    pub fn read(path: &Path, model: &Model) -> Result<Setup, ModelError> {
        let label = path.display().to_string();
        let src = std::fs::read_to_string(path)
            .map_err(|e| ModelError::new(&label, "", format!("cannot read the setup file: {e}")))?;
        Setup::from_yaml_str(&src, &label, model)
    }

    /// The setup as YAML (lengths in `model`'s unit), with `intrinsics`,
    /// `points` and the board's pose replaced, e.g. by calibrated values.
    pub fn to_yaml(
        &self,
        model: &Model,
        intrinsics: &[f64; 8],
        points: &[Vector3<f64>],
        board_pose: Option<[f64; 6]>,
        header: &[String],
    ) -> String {
        let l = 1.0 / model.units.to_si(Unit::Length);
        let mut s: String = header.iter().map(|h| format!("# {h}\n")).collect();
        s.push_str(&format!(
            "image: {{ width: {:?}, height: {:?} }}\n",
            self.image.0, self.image.1
        ));
        let k: Vec<String> = INTRINSICS
            .iter()
            .zip(intrinsics)
            .map(|(n, v)| format!("{n}: {v:?}"))
            .collect();
        s.push_str(&format!("intrinsics: {{ {} }}\n", k.join(", ")));
        s.push_str(&format!(
            "mounting: {}\n",
            match self.mounting {
                Mounting::Fixed => "fixed",
                Mounting::OnRobot => "on-robot",
            }
        ));
        let indent = if self.board.is_some() {
            s.push_str("board:\n  points:\n");
            "    "
        } else {
            s.push_str("points:\n");
            "  "
        };
        for p in points {
            s.push_str(&format!("{indent}- [{:?}, {:?}, {:?}]\n", p.x * l, p.y * l, p.z * l));
        }
        if let Some(v) = board_pose.or(self.board.as_ref().and_then(|b| b.pose)) {
            s.push_str(&format!(
                "  pose: [{:?}, {:?}, {:?}, {:?}, {:?}, {:?}]\n",
                v[0] * l,
                v[1] * l,
                v[2] * l,
                v[3],
                v[4],
                v[5]
            ));
        }
        if !self.fixed.is_empty() {
            s.push_str(&format!("fixed: [{}]\n", self.fixed.join(", ")));
        }
        s
    }

    /// Whether unknown `k` of `[intrinsics | points | board pose]` (0-based)
    /// is held; a board's points always are (its geometry is known).
    fn held(&self, k: usize) -> bool {
        let has = |s: &str| self.fixed.iter().any(|f| f == s);
        let j = 8 + 3 * self.points.len();
        if k < 8 {
            has(INTRINSICS[k]) || (k < 4 && has("intrinsics")) || (k >= 4 && has("distortion"))
        } else if k < j {
            self.board.is_some() || has("points") || has(&format!("point[{}]", (k - 8) / 3 + 1))
        } else {
            has("board")
        }
    }
}

/// One observed point: (pose, point, pixel, data file line), 0-based indices.
pub type Observation = (usize, usize, [f64; 2], usize);

/// Observed pixels of target points.
#[derive(Clone, Debug, Default)]
pub struct VisionData {
    /// Readings of each pose (SI).
    pub q: Vec<Vec<f64>>,
    /// Label of each pose.
    pub labels: Vec<String>,
    /// (pose, point, pixel, line) of each observation.
    pub obs: Vec<Observation>,
}

impl VisionData {
    /// Reads `pose,point,u,v,q1..qn` rows; the rows of a pose share its
    /// readings; points are numbered 1..J as in the setup.
    pub fn read(path: &Path, model: &Model, setup: &Setup) -> Result<VisionData, DataError> {
        let t = Table::read(path)?;
        let q = t.readings(model)?;
        let (cp, ck, cu, cv) = (
            t.require("pose", "the pose each row belongs to")?,
            t.require("point", "the target point, 1..J")?,
            t.require("u", "pixel column")?,
            t.require("v", "pixel row")?,
        );
        let mut d = VisionData::default();
        #[allow(clippy::needless_range_loop)] // r indexes the table's rows and the readings alike
        for r in 0..t.len() {
            let err = |col: usize, m: String| DataError {
                file: t.file.clone(),
                line: Some(t.line(r)),
                column: Some(t.headers[col].clone()),
                message: m,
            };
            let label = t.text(r, cp).to_string();
            let pose = match d.labels.iter().position(|l| *l == label) {
                Some(i) => {
                    if d.q[i] != q[r] {
                        return Err(err(
                            cp,
                            format!("the rows of pose `{label}` must share one set of readings"),
                        ));
                    }
                    i
                }
                None => {
                    d.labels.push(label);
                    d.q.push(q[r].clone());
                    d.labels.len() - 1
                }
            };
            let k: usize = t
                .text(r, ck)
                .parse()
                .map_err(|_| err(ck, format!("`{}` is not a point number", t.text(r, ck))))?;
            if k == 0 || k > setup.points.len() {
                return Err(err(
                    ck,
                    format!("point {k} is not in the setup (1..{})", setup.points.len()),
                ));
            }
            let (u, v) = (t.number(r, cu)?, t.number(r, cv)?);
            d.obs.push((pose, k - 1, [u, v], t.line(r)));
        }
        if d.obs.is_empty() {
            return Err(DataError {
                file: t.file.clone(),
                line: None,
                column: None,
                message: "no observations".into(),
            });
        }
        Ok(d)
    }

    /// The images `keep` (indices into the poses, in that order), with
    /// their observations.
    pub fn subset(&self, keep: &[usize]) -> VisionData {
        let mut new = vec![usize::MAX; self.q.len()];
        for (k, &i) in keep.iter().enumerate() {
            new[i] = k;
        }
        VisionData {
            q: keep.iter().map(|&i| self.q[i].clone()).collect(),
            labels: keep.iter().map(|&i| self.labels[i].clone()).collect(),
            obs: self
                .obs
                .iter()
                .filter(|o| new[o.0] != usize::MAX)
                .map(|o| (new[o.0], o.1, o.2, o.3))
                .collect(),
        }
    }

    /// The observations as CSV in the robot file's units.
    pub fn to_csv(&self, model: &Model) -> String {
        let mut s = String::from("pose,point,u,v");
        for k in 1..=model.n_readings() {
            s.push_str(&format!(",q{k}"));
        }
        s.push('\n');
        for &(p, k, uv, _) in &self.obs {
            s.push_str(&format!("{},{},{:?},{:?}", self.labels[p], k + 1, uv[0], uv[1]));
            for v in model.readings_from_si(&self.q[p]) {
                s.push_str(&format!(",{v:?}"));
            }
            s.push('\n');
        }
        s
    }
}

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
const BEHIND: f64 = 1e6;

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

/// What a vision calibration reports besides the common result.
#[derive(Clone, Debug)]
pub struct VisionFit {
    /// Reprojection RMS (pixels) at the start (after initialisation) and at the end.
    pub reprojection_rms: (f64, f64),
}

/// The estimated intrinsics of a vision calibration ([`INTRINSICS`] order).
pub fn intrinsics(cal: &Calibration<VisionFit>) -> [f64; 8] {
    std::array::from_fn(|i| cal.estimate[cal.p + i])
}

/// The estimated target points of a vision calibration (a board's, in its
/// own frame, as given).
pub fn points(cal: &Calibration<VisionFit>) -> Vec<Vector3<f64>> {
    let base = cal.p + 8;
    let n = cal.names.iter().filter(|n| n.starts_with("point[")).count();
    (0..n / 3)
        .map(|j| {
            Vector3::new(
                cal.estimate[base + 3 * j],
                cal.estimate[base + 3 * j + 1],
                cal.estimate[base + 3 * j + 2],
            )
        })
        .collect()
}

/// The estimated pose of the board in the world, `[x, y, z, rx, ry, rz]`
/// (SI, rotation vector), for a board seen by a camera on the robot.
pub fn board_pose(cal: &Calibration<VisionFit>) -> Option<[f64; 6]> {
    let k = cal.names.iter().position(|n| n == "board.x")?;
    Some(std::array::from_fn(|i| cal.estimate[k + i]))
}

/// A vision calibration as the driver sees it.
struct Images<'a, R: Robot> {
    robot: &'a R,
    data: &'a VisionData,
    setup: &'a Setup,
    unknowns: Unknowns,
}

impl<R: Robot> Images<'_, R> {
    /// Reprojection RMS (pixels) at `full`.
    fn rms_px(&self, full: &[f64]) -> f64 {
        rms_at(self.robot, self.data, self.setup, full.to_vec())
    }
}

impl<R: Robot> Experiment for Images<'_, R> {
    type Robot = R;
    type Problem<'b>
        = VisionProblem<'b, R>
    where
        Self: 'b;
    type Extra = VisionFit;

    fn robot(&self) -> &R {
        self.robot
    }

    fn unknowns(&self, _settings: &Settings) -> Result<Unknowns, CalibrationError> {
        Ok(self.unknowns.clone())
    }

    fn problem(&self, active: Vec<usize>, full: Vec<f64>, weights: Sigmas) -> VisionProblem<'_, R> {
        VisionProblem {
            robot: self.robot,
            data: self.data,
            mounting: self.setup.mounting,
            active,
            full,
            sigma: weights.pos,
            board_pose: self.setup.board_unknowns(),
        }
    }

    fn has_orientation(&self) -> bool {
        false
    }

    fn default_weights(&self) -> Sigmas {
        Sigmas { pos: 1.0, rot: 1.0 }
    }

    fn estimate_weights(&self, full: &[f64]) -> Sigmas {
        let unit = self.problem(Vec::new(), full.to_vec(), Sigmas { pos: 1.0, rot: 1.0 });
        let mut r = vec![0.0; unit.n_residuals()];
        unit.residuals(&[], &mut r);
        Sigmas {
            pos: robust_sigma(&mut r),
            rot: 1.0,
        }
    }

    fn check_equations(&self, equations: usize, identifiable: usize) -> Result<(), CalibrationError> {
        if equations <= identifiable {
            return Err(CalibrationError::TooFewPixels {
                pixels: equations,
                identifiable,
            });
        }
        Ok(())
    }

    fn implausible_advice(&self) -> &'static str {
        ""
    }

    fn prediction_configs(&self) -> Option<&[Vec<f64>]> {
        // The tool point of a camera on the robot is the camera, which the
        // fit places; a fixed camera sees the target points instead, and the
        // tool frame they hang from is held (the points absorb it).
        (self.setup.mounting == Mounting::OnRobot).then_some(self.data.q.as_slice())
    }

    fn finish(&self, f: &Finished<'_>) -> (VisionFit, Option<String>, Vec<String>) {
        let fit = VisionFit {
            reprojection_rms: (self.rms_px(&self.unknowns.start), self.rms_px(f.estimate)),
        };
        (fit, None, Vec::new())
    }
}

/// Start of a free-points calibration: the camera placement by DLT over
/// all observations, with the initial intrinsics (distortion ignored for
/// the start), where the nominal placement reprojects worse than 5 % of the
/// image width: rewriting a good nominal camera mount as a new six-tuple
/// would put its alpha near 0, where the tuple is nearly singular.
fn place_camera<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    k0: [f64; 8],
    xi: &mut [f64],
    notes: &mut Vec<String>,
) -> Result<(), CalibrationError> {
    use crate::model::ParamRef;
    let model = robot.model();
    let start0: Vec<f64> = xi
        .iter()
        .copied()
        .chain(k0)
        .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
        .collect();
    let nominal_rms = rms_at(robot, data, setup, start0);
    let place = nominal_rms > 0.05 * setup.image.0;
    let xy: Vec<(f64, f64)> = data
        .obs
        .iter()
        .map(|o| ((o.2[0] - k0[2]) / k0[0], (o.2[1] - k0[3]) / k0[1]))
        .collect();
    match setup.mounting {
        _ if !place => {}
        Mounting::Fixed => {
            let base = crate::frames::free_indices(model, ParamRef::Base);
            if let Some(bi) = base {
                let mut x0 = xi.to_vec();
                for &k in &bi {
                    x0[k] = 0.0;
                }
                let prep = robot.prepare(&x0);
                let pts: Vec<Vector3<f64>> = data
                    .obs
                    .iter()
                    .map(|o| robot.pose(&prep, &data.q[o.0]).transform_point(&setup.points[o.1]))
                    .collect();
                let t = dlt_pose(&pts, &xy).ok_or(CalibrationError::CameraPlacement)?;
                crate::frames::write_in(model, ParamRef::Base, &bi, &t, xi);
            } else {
                notes.push("some base parameters are fixed: the camera placement is not initialised".into());
            }
        }
        Mounting::OnRobot => {
            let tool = crate::frames::free_indices(model, ParamRef::Tool);
            if let Some(ti) = tool {
                let mut x0 = xi.to_vec();
                for &k in &ti {
                    x0[k] = 0.0;
                }
                let prep = robot.prepare(&x0);
                // Points in the flange frame of each pose; camera = flange * tool.
                let pts: Vec<Vector3<f64>> = data
                    .obs
                    .iter()
                    .map(|o| {
                        robot
                            .pose(&prep, &data.q[o.0])
                            .inverse()
                            .transform_point(&setup.points[o.1])
                    })
                    .collect();
                let t = dlt_pose(&pts, &xy).ok_or(CalibrationError::CameraPlacement)?;
                crate::frames::write_in(model, ParamRef::Tool, &ti, &t.inverse(), xi);
            } else {
                notes.push("some tool parameters are fixed: the camera mount is not initialised".into());
            }
        }
    }
    Ok(())
}

/// The observations of each pose.
fn by_pose(data: &VisionData) -> Vec<Vec<&Observation>> {
    let mut seen = vec![Vec::new(); data.q.len()];
    for o in &data.obs {
        seen[o.0].push(o);
    }
    seen
}

/// The intrinsics the fit starts from: the setup's, or Zhang's closed
/// form from the homographies of a flat board's views (distortion zero).
fn start_intrinsics(data: &VisionData, setup: &Setup, notes: &mut Vec<String>) -> Result<[f64; 8], CalibrationError> {
    if let Some(k) = setup.intrinsics {
        return Ok(k);
    }
    let plane = match setup.board.as_ref().map(|_| crate::board::shape(&setup.points)) {
        Some(Ok(crate::board::Shape::Flat(plane))) => plane,
        Some(Err(why)) => return Err(CalibrationError::Board(why)),
        _ => return Err(CalibrationError::NoIntrinsics),
    };
    let hs: Vec<Matrix3<f64>> = by_pose(data)
        .iter()
        .enumerate()
        .map(|(i, obs)| {
            type Pairs = Vec<(f64, f64)>;
            let (ab, uv): (Pairs, Pairs) = obs
                .iter()
                .map(|o| {
                    let q = plane.transform_point(&setup.points[o.1]);
                    ((q.x, q.y), (o.2[0], o.2[1]))
                })
                .unzip();
            crate::board::homography(&ab, &uv).ok_or_else(|| CalibrationError::BoardView {
                pose: data.labels[i].clone(),
                points: obs.len(),
                line: obs.first().map_or(0, |o| o.3),
            })
        })
        .collect::<Result<_, _>>()?;
    let k = crate::board::zhang(&hs, setup.image).ok_or(CalibrationError::NoIntrinsics)?;
    notes.push(format!(
        "the intrinsics were started in closed form from {} views of the board (Zhang): fx {:.1}, fy {:.1}, cx {:.1}, cy {:.1} px",
        hs.len(),
        k[0],
        k[1],
        k[2],
        k[3]
    ));
    Ok([k[0], k[1], k[2], k[3], 0.0, 0.0, 0.0, 0.0])
}

/// At most this many views refine the intrinsics of the start.
const START_VIEWS: usize = 40;

/// The closed-form start refined on the pixels, camera alone (see
/// [`crate::board::refine_views`]): the intrinsics (unless the setup holds
/// one) on at most [`START_VIEWS`] views spread over the data, then each
/// view's board pose on its own with those intrinsics. A refinement that
/// does not lower the reprojection keeps the closed form.
fn refine_start(setup: &Setup, seen: &[Vec<&Observation>], k0: &mut [f64; 8], cams: &mut [Pose]) {
    let flat = |views: &[usize]| -> Vec<(usize, usize, [f64; 2])> {
        views
            .iter()
            .enumerate()
            .flat_map(|(v, &i)| seen[i].iter().map(move |o| (v, o.1, o.2)))
            .collect()
    };
    if (0..8).all(|k| !setup.held(k)) {
        let step = cams.len().div_ceil(START_VIEWS);
        let views: Vec<usize> = (0..cams.len()).step_by(step.max(1)).collect();
        let poses: Vec<Pose> = views.iter().map(|&i| cams[i]).collect();
        if let Some((k, _)) = crate::board::refine_views(&setup.points, &flat(&views), *k0, &poses, false) {
            *k0 = k;
        }
    }
    for (i, cam) in cams.iter_mut().enumerate() {
        if let Some((_, p)) = crate::board::refine_views(&setup.points, &flat(&[i]), *k0, &[*cam], true) {
            *cam = p[0];
        }
    }
}

/// Reprojection RMS (pixels) of the images `data` predicted by a vision
/// calibration's `full` vector (`[xi | intrinsics | points | board]`, e.g.
/// [`Calibration::estimate`] or `start`): the error on images it was not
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
fn pixel_residuals<R: Robot>(robot: &R, data: &VisionData, setup: &Setup, full: Vec<f64>) -> Vec<f64> {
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
fn rms_at<R: Robot>(robot: &R, data: &VisionData, setup: &Setup, full: Vec<f64>) -> f64 {
    let r = pixel_residuals(robot, data, setup, full);
    (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt()
}

/// Start of a board calibration, in closed form (`docs/methods.md`, vision
/// with a board): the board's pose in the camera of each image (a
/// homography, or the DLT for a solid board), then the hand-eye equation
/// `A X = X B` over every pair of images for the mount the fit estimates
/// (the camera on the flange, or the board on the flange), then the
/// remaining frame (the board in the world, or the camera placement) as the
/// mean over the images. The robot file's frames and the setup's board pose
/// compete with the closed form; the start that reprojects best wins.
/// Writes the mount and placement into `xi`; returns the board's pose in
/// the world for a camera on the robot.
fn board_start<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    k0: &mut [f64; 8],
    xi: &mut [f64],
    notes: &mut Vec<String>,
) -> Result<Option<[f64; 6]>, CalibrationError> {
    use crate::model::ParamRef;
    let model = robot.model();
    let shape = crate::board::shape(&setup.points).map_err(CalibrationError::Board)?;
    let seen = by_pose(data);
    let mut cams: Vec<Pose> = seen
        .iter()
        .enumerate()
        .map(|(i, obs)| {
            let pts: Vec<Vector3<f64>> = obs.iter().map(|o| setup.points[o.1]).collect();
            let xy: Vec<(f64, f64)> = obs
                .iter()
                .map(|o| ((o.2[0] - k0[2]) / k0[0], (o.2[1] - k0[3]) / k0[1]))
                .collect();
            crate::board::pose_in_camera(shape, &pts, &xy).ok_or_else(|| CalibrationError::BoardView {
                pose: data.labels[i].clone(),
                points: obs.len(),
                line: obs.first().map_or(0, |o| o.3),
            })
        })
        .collect::<Result<_, _>>()?;
    refine_start(setup, &seen, k0, &mut cams);
    let frame = |at: crate::frames::Which| crate::frames::free_indices(model, at);
    let of = |x: &[f64], i: &[usize; 6]| crate::frames::pose_in(model, ParamRef::Tool, i, x);
    let fixed = setup.mounting == Mounting::Fixed;
    // The mount the hand-eye equation gives (the tool frame either way) and,
    // for a fixed camera, its placement (the base frame): zeroed in the
    // flange poses when they are free, part of them when they are not.
    let tool = frame(ParamRef::Tool);
    let base = if fixed { frame(ParamRef::Base) } else { None };
    let mut x0 = xi.to_vec();
    for &k in tool.iter().chain(base.iter()).flatten() {
        x0[k] = 0.0;
    }
    let prep = robot.prepare(&x0);
    let flange: Vec<Pose> = data.q.iter().map(|q| robot.pose(&prep, q)).collect();
    let mut tools = Vec::new();
    let guess = setup.board.as_ref().and_then(|b| b.pose).map(|v| pose_of_vector(&v));
    match (&tool, fixed, guess) {
        (Some(_), true, Some(g)) => tools.push(g),
        (None, true, Some(_)) => notes
            .push("some tool parameters are fixed: the board's pose on the flange from the setup is not used".into()),
        _ => {}
    }
    tools.push(tool.as_ref().map_or(Pose::identity(), |t| of(xi, t)));
    let mut hand_eye = None;
    if tool.is_some() {
        let motions: Vec<(Pose, Pose)> = crate::handeye::pairs(data.q.len(), 2000)
            .into_iter()
            .map(|(i, j)| {
                let a = flange[j].inverse().compose(&flange[i]);
                let b = if fixed {
                    cams[j].inverse().compose(&cams[i])
                } else {
                    cams[j].compose(&cams[i].inverse())
                };
                (a, b)
            })
            .collect();
        hand_eye = crate::handeye::solve_ax_xb(&motions);
        match hand_eye {
            Some(x) => tools.push(x),
            None => notes.push(
                "the poses turn about fewer than two distinct axes: the mount cannot be started in closed form, the robot file's starts the fit".into(),
            ),
        }
    }
    // A candidate written into `x`: the mount as the tool, a fixed camera's
    // placement as the base; a board's world pose is returned.
    let place = |x: &mut [f64], t: &Pose, other: Option<Pose>| -> Option<[f64; 6]> {
        for (which, ix, frame) in [
            (ParamRef::Tool as crate::frames::Which, &tool, Some(*t)),
            (ParamRef::Base, &base, other.filter(|_| fixed)),
        ] {
            if let (Some(ix), Some(f)) = (ix, frame) {
                crate::frames::write_in(model, which, ix, &f, x);
            }
        }
        other.filter(|_| !fixed).map(|b| vector_of_pose(&b))
    };
    // Candidates: (tool, base or board pose) and their reprojection.
    let mut best: Option<(f64, usize, Pose, Option<Pose>)> = None;
    for (ti, t) in tools.iter().enumerate() {
        // The other frame: the camera placement (camera_T_world = C_i T^-1
        // F_i^-1 over the images) for a fixed camera, the board in the world
        // (F_i T C_i) for a camera on the robot; `None` where it is not free.
        let placed: Vec<Pose> = cams
            .iter()
            .zip(&flange)
            .map(|(c, f)| {
                if fixed {
                    c.compose(&t.inverse()).compose(&f.inverse())
                } else {
                    f.compose(t).compose(c)
                }
            })
            .collect();
        let others: Vec<Option<Pose>> = match (fixed, &base) {
            (true, None) => vec![None],
            (true, Some(b)) => [Some(of(xi, b)), crate::handeye::mean(&placed)]
                .into_iter()
                .filter(Option::is_some)
                .collect(),
            // A held board stays where the setup puts it.
            (false, _) if setup.held(8 + 3 * setup.points.len()) => vec![guess],
            (false, _) => [crate::handeye::mean(&placed), guess]
                .into_iter()
                .filter(Option::is_some)
                .collect(),
        };
        for other in others {
            let mut x = xi.to_vec();
            let board = place(&mut x, t, other);
            let full: Vec<f64> = x
                .iter()
                .copied()
                .chain(*k0)
                .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
                .chain(board.into_iter().flatten())
                .collect();
            let rms = rms_at(robot, data, setup, full);
            if best.as_ref().is_none_or(|b| rms < b.0) {
                best = Some((rms, ti, *t, other));
            }
        }
    }
    let Some((rms, ti, t, other)) = best else {
        return Err(CalibrationError::HandEye);
    };
    if hand_eye.is_some() && ti == tools.len() - 1 {
        notes.push(format!(
            "the {} was started in closed form (board poses per image, hand-eye AX = XB): {rms:.1} px at the start",
            if fixed {
                "board's pose on the flange"
            } else {
                "camera mount"
            }
        ));
    }
    let board = place(xi, &t, other);
    if !fixed && board.is_none() {
        return Err(CalibrationError::HandEye);
    }
    Ok(board)
}

/// Calibrates robot, camera and target together.
/// The robot where [`calibrate`]'s start places it: the model with the
/// camera mount and placement (and, for a fixed camera, the board on the
/// flange) from the closed forms, before the bundle. What the command line
/// chooses the frames' form at (`crate::frames::condition`).
pub fn started_model<R: Robot>(robot: &R, data: &VisionData, setup: &Setup) -> Result<Model, CalibrationError> {
    let mut xi = robot.model().xi();
    start(robot, data, setup, &mut xi, &mut Vec::new())?;
    Ok(robot.model().with_xi(&xi))
}

/// The closed-form start: the intrinsics, and the camera's frames written
/// into `xi`; with a board, the board's world pose (camera on the robot).
fn start<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    xi: &mut [f64],
    notes: &mut Vec<String>,
) -> Result<([f64; 8], Option<[f64; 6]>), CalibrationError> {
    let mut k0 = start_intrinsics(data, setup, notes)?;
    let board = if setup.board.is_some() {
        board_start(robot, data, setup, &mut k0, xi, notes)?
    } else {
        place_camera(robot, data, setup, k0, xi, notes)?;
        None
    };
    Ok((k0, board))
}

/// The unknowns of a vision calibration from the closed-form start
/// (intrinsics `k0`, the camera's frames in the model's parameters, the
/// board's world pose where it has one): `[xi | intrinsics | points |
/// board]`, the held ones and the gauge left out of the candidates (a
/// world frame no camera measures; the robot's scale where only free
/// points are seen), with a note for each.
pub(crate) fn unknowns(
    model: &Model,
    xi: &[f64],
    setup: &Setup,
    k0: [f64; 8],
    board: Option<[f64; 6]>,
    observations: usize,
    mut notes: Vec<String>,
) -> Unknowns {
    use crate::methods::constrained::{Constraint, gauge_parameters, has_length_reference};
    let p = model.n_free();
    let mut names = model.free_names();
    names.extend(INTRINSICS.iter().map(|s| s.to_string()));
    for k in 1..=setup.points.len() {
        names.extend(["x", "y", "z"].iter().map(|c| format!("point[{k}].{c}")));
    }
    if board.is_some() {
        names.extend(["x", "y", "z", "rx", "ry", "rz"].iter().map(|c| format!("board.{c}")));
    }
    let start: Vec<f64> = xi
        .iter()
        .copied()
        .chain(k0)
        .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
        .chain(board.into_iter().flatten())
        .collect();
    let mut candidates: Vec<usize> = (0..names.len()).filter(|&k| k < p || !setup.held(k - p)).collect();
    let points_fixed = (0..setup.points.len() * 3).all(|k| setup.held(8 + k));
    // A board placed by unknowns of its own moves the world with it, like
    // free points do.
    let board_free = board.is_some() && !setup.held(8 + 3 * setup.points.len());
    if setup.mounting == Mounting::OnRobot && (!points_fixed || board_free) {
        let gauge = gauge_parameters(model, Constraint::Ball);
        candidates.retain(|k| !gauge.contains(k));
        notes.push(format!(
            "the world frame is not measured: {} only move the robot with the target and are held at their nominal values",
            gauge.iter().map(|&k| names[k].as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    if !points_fixed
        && !has_length_reference(model, Constraint::Ball)
        && let Some(k) = crate::methods::constrained::longest_joint_length(model)
    {
        candidates.retain(|&c| c != k);
        notes.push(format!(
                "a camera sees directions, not lengths: with free target points the robot's scale is invisible; {} is held at its nominal value as the length reference (fix the target points or a known length)",
                names[k]
            ));
    }
    let units = model
        .free_params()
        .map(|p| p.unit())
        .chain([Unit::Ratio; 8])
        .chain(std::iter::repeat_n(Unit::Length, 3 * setup.points.len()))
        .chain(
            board
                .map(|_| {
                    [
                        Unit::Length,
                        Unit::Length,
                        Unit::Length,
                        Unit::Angle,
                        Unit::Angle,
                        Unit::Angle,
                    ]
                })
                .into_iter()
                .flatten(),
        )
        .collect();
    Unknowns {
        units,
        p,
        reference: start.clone(),
        start,
        names,
        candidates,
        observations,
        notes,
    }
}

/// Calibrates the robot, the camera and the target from the pixels of
/// `data`, started by the closed forms (`docs/methods.md`, vision).
pub fn calibrate<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    settings: &Settings,
) -> Result<Calibration<VisionFit>, CalibrationError> {
    let model = robot.model();
    let mut xi = model.xi();
    let mut notes = Vec::new();
    // Every pose needs a visible point.
    for (i, label) in data.labels.iter().enumerate() {
        if !data.obs.iter().any(|o| o.0 == i) {
            return Err(CalibrationError::NoVisiblePoint { pose: label.clone() });
        }
    }
    let (k0, board) = start(robot, data, setup, &mut xi, &mut notes)?;
    let unknowns = unknowns(model, &xi, setup, k0, board, data.q.len(), notes);
    // Every observation in front of the camera at the start.
    {
        let r = pixel_residuals(robot, data, setup, unknowns.start.clone());
        if let Some(i) = (0..data.obs.len()).find(|&i| r[2 * i] == BEHIND) {
            let o = data.obs[i];
            return Err(CalibrationError::BehindCamera {
                pose: data.labels[o.0].clone(),
                point: o.1 + 1,
                line: o.3,
            });
        }
    }
    let images = Images {
        robot,
        data,
        setup,
        unknowns,
    };
    crate::calibrate::calibrate(&images, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        Model::from_yaml_str(
            "name: arm\nunits: { length: mm, angle: rad }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n",
            "arm.yaml",
        )
        .unwrap()
    }

    fn setup(target: &str) -> Result<Setup, ModelError> {
        let src = format!("image: {{ width: 640, height: 480 }}\nmounting: on-robot\n{target}");
        Setup::from_yaml_str(&src, "setup.yaml", &model())
    }

    #[test]
    fn a_board_grid_is_read_in_the_files_unit() {
        let s = setup("board:\n  grid: { cols: 9, rows: 6, spacing: 25 }\n  pose: [100, 0, 0, 0, 0, 0.5]\n").unwrap();
        assert_eq!(s.points.len(), 54);
        assert!((s.points[1].x - 0.025).abs() < 1e-15);
        assert_eq!(
            s.board,
            Some(Board {
                pose: Some([0.1, 0.0, 0.0, 0.0, 0.0, 0.5])
            })
        );
        assert!(s.intrinsics.is_none());
        assert!(s.board_unknowns());
        // The target points go through the pose.
        assert!((s.target_points()[0].x - 0.1).abs() < 1e-15);
        // Written back, read again: the same setup.
        let again = Setup::from_yaml_str(
            &s.to_yaml(
                &model(),
                &[1000.0, 1000.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0],
                &s.points,
                None,
                &[],
            ),
            "again.yaml",
            &model(),
        )
        .unwrap();
        // Lengths go through millimetres and back: equal to rounding.
        assert!(again.points.iter().zip(&s.points).all(|(a, b)| (a - b).norm() < 1e-15));
        let (a, b) = (again.board.unwrap().pose.unwrap(), s.board.unwrap().pose.unwrap());
        assert!(a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-15), "{a:?} {b:?}");
    }

    #[test]
    fn bad_boards_are_named() {
        let cases = [
            (
                "board:\n  points: [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\n",
                "board",
                "at least 4 points",
            ),
            (
                "board:\n  points: [[0, 0, 0], [1, 1, 0], [2, 2, 0], [3, 3, 0]]\n",
                "board",
                "one line",
            ),
            (
                "board:\n  grid: { cols: 3, rows: 3, spacing: -1 }\n",
                "board.grid.spacing",
                "positive",
            ),
            ("board:\n  pose: [0, 0, 0, 0, 0, 0]\n", "board", "`points`"),
            (
                "points: [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]\nboard:\n  grid: { cols: 3, rows: 3, spacing: 1 }\n",
                "points",
                "not both",
            ),
            ("", "board", "target is missing"),
            (
                "board:\n  grid: { cols: 3, rows: 3, spacing: 1 }\nfixed: [board]\n",
                "fixed",
                "give its pose",
            ),
        ];
        for (target, key, message) in cases {
            let e = setup(target).expect_err(target);
            assert_eq!(e.key, key, "{target}: {e}");
            assert!(e.to_string().contains(message), "{target}: {e}");
        }
        // A board on the flange is the tool frame: holding it is the robot file's job.
        let src = "image: { width: 640, height: 480 }\nmounting: fixed\nboard:\n  grid: { cols: 3, rows: 3, spacing: 1 }\nfixed: [board]\n";
        let e = Setup::from_yaml_str(src, "setup.yaml", &model()).unwrap_err();
        assert!(e.to_string().contains("hold it in the robot file"), "{e}");
    }
}
