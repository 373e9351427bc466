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

use nalgebra::{DMatrix, Matrix3, Vector3};
use serde::Deserialize;

use crate::calibrate::driver::{Experiment, Finished, Unknowns};
use crate::calibrate::{Calibration, CalibrationError, Settings, robust_sigma};
use crate::camera::{INTRINSICS, project};
use crate::data::{DataError, Table};
use crate::methods::classical::Sigmas;
use crate::model::{Model, ModelError, Unit};
use crate::pose::Pose;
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
struct RawSetup {
    image: RawImage,
    intrinsics: RawIntrinsics,
    mounting: Mounting,
    points: Vec<[f64; 3]>,
    #[serde(default)]
    fixed: Vec<String>,
}

/// The camera and target of a vision experiment (SI inside).
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// Image width and height (pixels).
    pub image: (f64, f64),
    /// Initial intrinsics, [`INTRINSICS`] order.
    pub intrinsics: [f64; 8],
    /// Camera mounting.
    pub mounting: Mounting,
    /// Initial target points (tool frame for a fixed camera, world frame
    /// for a camera on the robot), metres.
    pub points: Vec<Vector3<f64>>,
    /// Held quantities: intrinsic names, `intrinsics` (fx fy cx cy),
    /// `distortion` (k1 k2 p1 p2), `points`, or `point[K]`.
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
        let i = &raw.intrinsics;
        let intrinsics = [i.fx, i.fy, i.cx, i.cy, i.k1, i.k2, i.p1, i.p2];
        if intrinsics.iter().any(|v| !v.is_finite()) || i.fx <= 0.0 || i.fy <= 0.0 {
            return Err(bad(
                "intrinsics",
                "focal lengths must be positive and every value finite".into(),
            ));
        }
        if !(raw.image.width > 0.0 && raw.image.height > 0.0) {
            return Err(bad("image", "width and height must be positive".into()));
        }
        if raw.points.len() < 4 || raw.points.iter().flatten().any(|v| !v.is_finite()) {
            return Err(bad(
                "points",
                format!("at least 4 finite target points are needed, found {}", raw.points.len()),
            ));
        }
        for f in &raw.fixed {
            let ok = INTRINSICS.contains(&f.as_str())
                || ["intrinsics", "distortion", "points"].contains(&f.as_str())
                || f.strip_prefix("point[")
                    .and_then(|r| r.strip_suffix(']'))
                    .and_then(|k| k.parse::<usize>().ok())
                    .is_some_and(|k| k >= 1 && k <= raw.points.len());
            if !ok {
                return Err(bad(
                    "fixed",
                    format!(
                        "`{f}` is not fx, fy, cx, cy, k1, k2, p1, p2, intrinsics, distortion, points or point[K] (1..{})",
                        raw.points.len()
                    ),
                ));
            }
        }
        let l = model.units.to_si(Unit::Length);
        Ok(Setup {
            image: (raw.image.width, raw.image.height),
            intrinsics,
            mounting: raw.mounting,
            points: raw.points.iter().map(|p| Vector3::new(p[0], p[1], p[2]) * l).collect(),
            fixed: raw.fixed,
        })
    }

    /// Reads a setup file.
    pub fn read(path: &Path, model: &Model) -> Result<Setup, ModelError> {
        let label = path.display().to_string();
        let src = std::fs::read_to_string(path)
            .map_err(|e| ModelError::new(&label, "", format!("cannot read the setup file: {e}")))?;
        Setup::from_yaml_str(&src, &label, model)
    }

    /// The setup as YAML (lengths in `model`'s unit), with `intrinsics` and
    /// `points` replaced, e.g. by calibrated values.
    pub fn to_yaml(&self, model: &Model, intrinsics: &[f64; 8], points: &[Vector3<f64>], header: &[String]) -> String {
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
        s.push_str("points:\n");
        for p in points {
            s.push_str(&format!("  - [{:?}, {:?}, {:?}]\n", p.x * l, p.y * l, p.z * l));
        }
        if !self.fixed.is_empty() {
            s.push_str(&format!("fixed: [{}]\n", self.fixed.join(", ")));
        }
        s
    }

    /// Whether unknown `k` of `[intrinsics | points]` (0-based) is held.
    fn held(&self, k: usize) -> bool {
        let has = |s: &str| self.fixed.iter().any(|f| f == s);
        if k < 8 {
            has(INTRINSICS[k]) || (k < 4 && has("intrinsics")) || (k >= 4 && has("distortion"))
        } else {
            has("points") || has(&format!("point[{}]", (k - 8) / 3 + 1))
        }
    }
}

/// Observed pixels of target points.
#[derive(Clone, Debug, Default)]
pub struct VisionData {
    /// Readings of each pose (SI).
    pub q: Vec<Vec<f64>>,
    /// Label of each pose.
    pub labels: Vec<String>,
    /// (pose, point, pixel, line) of each observation.
    pub obs: Vec<(usize, usize, [f64; 2], usize)>,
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

    /// Camera-frame point and its derivatives (3 x width, column-major by
    /// unknown) of observation `o`.
    fn point(
        &self,
        f: &[f64],
        pose: &Pose,
        cols: Option<&[[f64; 6]]>,
        k: usize,
        dp: Option<&mut [Vector3<f64>]>,
    ) -> Vector3<f64> {
        let p = self.robot.n_params();
        let base = p + 8 + 3 * k;
        let x = Vector3::new(f[base], f[base + 1], f[base + 2]);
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
        for (i, &(pose, point, uv, _)) in self.data.obs.iter().enumerate() {
            let pc = self.point(&f, &poses[pose], None, point, None);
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
            let pc = self.point(&f, &pose, Some(&cols), point, Some(&mut dp));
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

/// The rigid transform T with `project(T P) ~ (x, y)` for normalised image
/// coordinates, by the direct linear transform on all correspondences
/// (Hartley-normalised), projected onto a rotation.
pub fn dlt_pose(points: &[Vector3<f64>], xy: &[(f64, f64)]) -> Option<Pose> {
    let n = points.len();
    if n < 6 {
        return None;
    }
    let c = points.iter().sum::<Vector3<f64>>() / n as f64;
    let s = (points.iter().map(|p| (p - c).norm()).sum::<f64>() / n as f64).max(1e-12);
    let mut a = DMatrix::zeros(2 * n, 12);
    for (i, (p, &(x, y))) in points.iter().zip(xy).enumerate() {
        let q = (p - c) / s;
        let h = [q.x, q.y, q.z, 1.0];
        for k in 0..4 {
            a[(2 * i, k)] = h[k];
            a[(2 * i, 8 + k)] = -x * h[k];
            a[(2 * i + 1, 4 + k)] = h[k];
            a[(2 * i + 1, 8 + k)] = -y * h[k];
        }
    }
    let svd = a.svd(false, true);
    let vt = svd.v_t?;
    let (imin, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|x, y| x.1.total_cmp(y.1))?;
    let m = vt.row(imin);
    let mut am = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
    let mut b = Vector3::new(m[3], m[7], m[11]);
    if am.determinant() < 0.0 {
        am = -am;
        b = -b;
    }
    let sv = am.svd(true, true);
    let (u, v_t) = (sv.u?, sv.v_t?);
    let scale = sv.singular_values.mean();
    let rot = u * v_t;
    // For normalised points q = (p - c)/s the camera point is R q + t'
    // (t' = b/scale), i.e. (R p + s t' - R c)/s: the same ray as R p + t with
    // t = s t' - R c. The determinant's sign made the depth positive.
    Some(Pose::from_parts(rot, (b / scale) * s - rot * c))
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

/// The estimated target points of a vision calibration.
pub fn points(cal: &Calibration<VisionFit>) -> Vec<Vector3<f64>> {
    let base = cal.p + 8;
    (0..(cal.estimate.len() - base) / 3)
        .map(|j| {
            Vector3::new(
                cal.estimate[base + 3 * j],
                cal.estimate[base + 3 * j + 1],
                cal.estimate[base + 3 * j + 2],
            )
        })
        .collect()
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
        let pr = self.problem(Vec::new(), full.to_vec(), Sigmas { pos: 1.0, rot: 1.0 });
        let mut r = vec![0.0; pr.n_residuals()];
        pr.residuals(&[], &mut r);
        (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt()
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

/// Calibrates robot, camera and target together.
pub fn calibrate<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    settings: &Settings,
) -> Result<Calibration<VisionFit>, CalibrationError> {
    use crate::methods::constrained::{Constraint, gauge_parameters, has_length_reference};
    use crate::model::{ParamKind, ParamRef};
    let model = robot.model();
    let p = model.n_free();
    let mut xi = model.xi();
    let mut notes = Vec::new();
    // Every pose needs a visible point.
    for (i, label) in data.labels.iter().enumerate() {
        if !data.obs.iter().any(|o| o.0 == i) {
            return Err(CalibrationError::NoVisiblePoint { pose: label.clone() });
        }
    }
    // Start: the camera placement by DLT over all observations, with the
    // initial intrinsics (distortion ignored for the start), where the
    // nominal placement reprojects worse than 5 % of the image width:
    // rewriting a good nominal camera mount as a new six-tuple would put its
    // alpha near 0, where the tuple is nearly singular.
    let k0 = setup.intrinsics;
    let nominal_rms = {
        let start0: Vec<f64> = xi
            .iter()
            .copied()
            .chain(setup.intrinsics)
            .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
            .collect();
        let pr = VisionProblem {
            robot,
            data,
            mounting: setup.mounting,
            active: Vec::new(),
            full: start0,
            sigma: 1.0,
        };
        let mut r = vec![0.0; pr.n_residuals()];
        pr.residuals(&[], &mut r);
        (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt()
    };
    let place = nominal_rms > 0.05 * setup.image.0;
    let xy: Vec<(f64, f64)> = data
        .obs
        .iter()
        .map(|o| ((o.2[0] - k0[2]) / k0[0], (o.2[1] - k0[3]) / k0[1]))
        .collect();
    match setup.mounting {
        _ if !place => {}
        Mounting::Fixed => {
            let base: Option<Vec<usize>> = ParamKind::FRAME6
                .iter()
                .map(|k| model.free_params().position(|q| q.at == ParamRef::Base(*k)))
                .collect();
            if let Some(bi) = base {
                let mut x0 = xi.clone();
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
                for (i, v) in t.to_khalil().iter().enumerate() {
                    xi[bi[i]] = *v;
                }
            } else {
                notes.push("some base parameters are fixed: the camera placement is not initialised".into());
            }
        }
        Mounting::OnRobot => {
            let tool: Option<Vec<usize>> = ParamKind::FRAME6
                .iter()
                .map(|k| model.free_params().position(|q| q.at == ParamRef::Tool(*k)))
                .collect();
            if let Some(ti) = tool {
                let mut x0 = xi.clone();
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
                for (i, v) in t.inverse().to_khalil().iter().enumerate() {
                    xi[ti[i]] = *v;
                }
            } else {
                notes.push("some tool parameters are fixed: the camera mount is not initialised".into());
            }
        }
    }
    let mut names = model.free_names();
    names.extend(INTRINSICS.iter().map(|s| s.to_string()));
    for k in 1..=setup.points.len() {
        names.extend(["x", "y", "z"].iter().map(|c| format!("point[{k}].{c}")));
    }
    let start: Vec<f64> = xi
        .iter()
        .copied()
        .chain(setup.intrinsics)
        .chain(setup.points.iter().flat_map(|v| [v.x, v.y, v.z]))
        .collect();
    let mut candidates: Vec<usize> = (0..names.len()).filter(|&k| k < p || !setup.held(k - p)).collect();
    let points_fixed = (0..setup.points.len() * 3).all(|k| setup.held(8 + k));
    if setup.mounting == Mounting::OnRobot && !points_fixed {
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
    // Every observation in front of the camera at the start.
    {
        let pr = VisionProblem {
            robot,
            data,
            mounting: setup.mounting,
            active: Vec::new(),
            full: start.clone(),
            sigma: 1.0,
        };
        let mut r = vec![0.0; pr.n_residuals()];
        pr.residuals(&[], &mut r);
        if let Some(i) = (0..data.obs.len()).find(|&i| r[2 * i] == BEHIND) {
            let o = data.obs[i];
            return Err(CalibrationError::BehindCamera {
                pose: data.labels[o.0].clone(),
                point: o.1 + 1,
                line: o.3,
            });
        }
    }
    let units = model
        .free_params()
        .map(|p| p.unit())
        .chain([Unit::Ratio; 8])
        .chain(std::iter::repeat_n(Unit::Length, 3 * setup.points.len()))
        .collect();
    let unknowns = Unknowns {
        units,
        p,
        reference: start.clone(),
        start,
        names,
        candidates,
        observations: data.q.len(),
        notes,
    };
    let images = Images {
        robot,
        data,
        setup,
        unknowns,
    };
    crate::calibrate::calibrate(&images, settings)
}
