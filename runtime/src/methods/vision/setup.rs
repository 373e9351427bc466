//! The setup file: the image, the camera's mounting and intrinsics, the target
//! (points or a board) and the guesses.

use crate::camera::INTRINSICS;
use crate::model::{Model, ModelError, Unit};
use crate::pose::Pose;
use crate::pose::pose_of_vector;
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::Path;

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
pub(super) struct RawImage {
    width: f64,
    height: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawIntrinsics {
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
pub(super) struct RawGrid {
    cols: usize,
    rows: usize,
    spacing: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBoard {
    points: Option<Vec<[f64; 3]>>,
    grid: Option<RawGrid>,
    pose: Option<[f64; 6]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSetup {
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
        crate::model::limits::check_yaml(src, file)?;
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
        let src = crate::model::limits::read_text(path)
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
    pub(super) fn held(&self, k: usize) -> bool {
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
