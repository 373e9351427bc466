//! Constrained calibration (`docs/methods.md`) and self-calibration
//! (same pose): no external measurement, only configurations that share a
//! constraint.
//!
//! - Ball joint: the end effector sits at one unknown centre `c_g` per ball;
//!   residual `(p_E - c_g) / sigma` (3 rows).
//! - Plane contact: the tool tip touches an unknown plane `n . p + d = 0` per
//!   plane, `n = R0 (cos a cos b, sin a cos b, sin b)` kept unit length by
//!   construction (R0 from the starting fit, so a = b = 0 is far from the
//!   poles); residual `(n . p_E + d) / sigma` (1 row).
//! - Same pose: every configuration of a group reaches the pose of the
//!   group's first one; residual `[(p - p_ref)/sigma_p; e/sigma_o]`, `e =
//!   vee((E - E^T)/2)`, `E = R_ref R^T` (6 rows; 3 for the same position).
//!
//! These constraints hold unchanged when every length of the robot (and the
//! unknown centres or planes) is scaled together, so one length must be
//! given: a fixed length in the robot file (a known stylus length, say);
//! without it the longest joint length is held at its nominal value and the
//! report says so.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::calibrate::driver::{Experiment, Finished, Unknowns};
use crate::calibrate::{Calibration, CalibrationError, Settings, robust_sigma};
use crate::data::Groups;
use crate::methods::classical::Sigmas;
use crate::model::Unit;
use crate::pose::{Pose, vee};
use crate::robot::Robot;
use crate::solve::{self, BlockVisitor, Problem};

/// Which constraint ties a group together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Constraint {
    /// One ball centre per group.
    Ball,
    /// One plane per group.
    Plane,
    /// One end-effector pose per group (`orientation`) or one position.
    Same {
        /// Whether orientations must agree too.
        orientation: bool,
    },
}

impl Constraint {
    /// Residual rows per configuration.
    pub fn rows(self) -> usize {
        match self {
            Constraint::Ball => 3,
            Constraint::Plane => 1,
            Constraint::Same { orientation: true } => 6,
            Constraint::Same { orientation: false } => 3,
        }
    }

    /// Unknowns per group.
    pub fn extras(self) -> usize {
        match self {
            Constraint::Ball | Constraint::Plane => 3,
            Constraint::Same { .. } => 0,
        }
    }

    /// Names of a group's unknowns.
    pub fn extra_names(self, label: &str) -> Vec<String> {
        match self {
            Constraint::Ball => ["x", "y", "z"].iter().map(|c| format!("ball[{label}].{c}")).collect(),
            Constraint::Plane => ["a", "b", "d"].iter().map(|c| format!("plane[{label}].{c}")).collect(),
            Constraint::Same { .. } => Vec::new(),
        }
    }

    /// Units of a group's unknowns (a ball's centre, a plane's two angles
    /// and offset).
    pub fn extra_units(self) -> Vec<Unit> {
        match self {
            Constraint::Ball => vec![Unit::Length; 3],
            Constraint::Plane => vec![Unit::Angle, Unit::Angle, Unit::Length],
            Constraint::Same { .. } => Vec::new(),
        }
    }

    /// The name of the method on the command line.
    pub fn method_name(self) -> &'static str {
        match self {
            Constraint::Ball => "ball",
            Constraint::Plane => "plane",
            Constraint::Same { orientation: true } => "self",
            Constraint::Same { orientation: false } => "self-position",
        }
    }
}

/// Twist columns of a configuration and of its group's reference.
struct Scratch {
    cols: Vec<[f64; 6]>,
    cref: Vec<[f64; 6]>,
}

/// The grouped least-squares problem over `[xi | extras]`; `active` indexes
/// that combined vector.
pub struct ConstrainedProblem<'a, R: Robot> {
    /// The robot.
    pub robot: &'a R,
    /// The configurations.
    pub data: &'a Groups,
    /// The constraint.
    pub constraint: Constraint,
    /// Indices of the unknowns in `[xi | extras]`.
    pub active: Vec<usize>,
    /// The full vector the unknowns are inserted into.
    pub full: Vec<f64>,
    /// Rotation taking x to each plane's starting normal.
    pub plane_frames: Vec<Matrix3<f64>>,
    /// Row weights (pos for lengths, rot for orientation rows).
    pub sigmas: Sigmas,
    /// Configuration of each residual block, and its group's reference.
    blocks: Vec<(usize, usize)>,
    /// Known distances between ball centres (groups a, b, metres, and the
    /// distance's sigma where stated): one more block each,
    /// `(|c_a - c_b| - D) / sigma_D` in its first row.
    pub distance: Vec<(usize, usize, f64, Option<f64>)>,
}

impl<'a, R: Robot> ConstrainedProblem<'a, R> {
    /// The problem; `full` is `[xi | extras]`.
    pub fn new(
        robot: &'a R,
        data: &'a Groups,
        constraint: Constraint,
        active: Vec<usize>,
        full: Vec<f64>,
        plane_frames: Vec<Matrix3<f64>>,
        sigmas: Sigmas,
    ) -> Self {
        let blocks = match constraint {
            Constraint::Same { .. } => {
                let refs: Vec<usize> = (0..data.n_groups()).map(|g| data.members(g)[0]).collect();
                (0..data.len())
                    .filter(|i| !refs.contains(i))
                    .map(|i| (i, refs[data.group[i]]))
                    .collect()
            }
            _ => (0..data.len()).map(|i| (i, i)).collect(),
        };
        ConstrainedProblem {
            robot,
            data,
            constraint,
            active,
            full,
            plane_frames,
            sigmas,
            blocks,
            distance: Vec::new(),
        }
    }

    /// Number of robot parameters.
    pub fn p(&self) -> usize {
        self.robot.n_params()
    }

    /// The combined vector for unknowns `x`.
    pub fn combined(&self, x: &[f64]) -> Vec<f64> {
        crate::calibrate::with_unknowns(&self.full, &self.active, x)
    }

    /// The unknowns' current values.
    pub fn x0(&self) -> Vec<f64> {
        crate::calibrate::unknowns_of(&self.full, &self.active)
    }

    /// Unit normal of plane `g` and its derivatives by a and b.
    pub fn plane_normal(&self, f: &[f64], g: usize) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let base = self.p() + 3 * g;
        let (a, b) = (f[base], f[base + 1]);
        let r0 = &self.plane_frames[g];
        let n = r0 * Vector3::new(a.cos() * b.cos(), a.sin() * b.cos(), b.sin());
        let da = r0 * Vector3::new(-a.sin() * b.cos(), a.cos() * b.cos(), 0.0);
        let db = r0 * Vector3::new(-a.cos() * b.sin(), -a.sin() * b.sin(), b.cos());
        (n, da, db)
    }

    /// Residual and Jacobian row block (over all of `[xi | extras]`,
    /// row-major) of block `k`.
    fn block(
        &self,
        f: &[f64],
        prep: &R::Prepared,
        k: usize,
        scratch: &mut Scratch,
        r: &mut [f64],
        j: Option<&mut [f64]>,
    ) {
        if k >= self.blocks.len() {
            return self.distance_block(k - self.blocks.len(), f, r, j);
        }
        let (i, i0) = self.blocks[k];
        let g = self.data.group[i];
        let p = self.p();
        let width = f.len();
        let want = j.is_some();
        let Scratch { cols, cref } = scratch;
        let pose = if want {
            self.robot.pose_param_jacobian(prep, &self.data.q[i], cols)
        } else {
            self.robot.pose(prep, &self.data.q[i])
        };
        let sp = 1.0 / self.sigmas.pos;
        match self.constraint {
            Constraint::Ball => {
                let c = Vector3::new(f[p + 3 * g], f[p + 3 * g + 1], f[p + 3 * g + 2]);
                let d = (pose.pos - c) * sp;
                r.copy_from_slice(d.as_slice());
                if let Some(j) = j {
                    j.fill(0.0);
                    for a in 0..3 {
                        for (kk, col) in cols.iter().enumerate() {
                            j[a * width + kk] = col[a] * sp;
                        }
                        j[a * width + p + 3 * g + a] = -sp;
                    }
                }
            }
            Constraint::Plane => {
                let (n, da, db) = self.plane_normal(f, g);
                let d = f[p + 3 * g + 2];
                r[0] = (n.dot(&pose.pos) + d) * sp;
                if let Some(j) = j {
                    j.fill(0.0);
                    for (kk, col) in cols.iter().enumerate() {
                        j[kk] = n.dot(&Vector3::new(col[0], col[1], col[2])) * sp;
                    }
                    j[p + 3 * g] = da.dot(&pose.pos) * sp;
                    j[p + 3 * g + 1] = db.dot(&pose.pos) * sp;
                    j[p + 3 * g + 2] = sp;
                }
            }
            Constraint::Same { orientation } => {
                let reference: Pose = if want {
                    self.robot.pose_param_jacobian(prep, &self.data.q[i0], cref)
                } else {
                    self.robot.pose(prep, &self.data.q[i0])
                };
                let so = 1.0 / self.sigmas.rot;
                let dp = (pose.pos - reference.pos) * sp;
                r[..3].copy_from_slice(dp.as_slice());
                let e = reference.rot * pose.rot.transpose();
                if orientation {
                    let ev = vee(&e) * so;
                    r[3..6].copy_from_slice(ev.as_slice());
                }
                if let Some(j) = j {
                    j.fill(0.0);
                    // de/dw = -1/2 (tr E I - E^T) for this pose, +1/2 (tr E I - E) for the reference.
                    let m_own = -0.5 * (Matrix3::identity() * e.trace() - e.transpose());
                    let m_ref = 0.5 * (Matrix3::identity() * e.trace() - e);
                    for kk in 0..p {
                        let (a, b) = (&cols[kk], &cref[kk]);
                        for row in 0..3 {
                            j[row * width + kk] = (a[row] - b[row]) * sp;
                        }
                        if orientation {
                            let w = m_own * Vector3::new(a[3], a[4], a[5]) + m_ref * Vector3::new(b[3], b[4], b[5]);
                            for row in 0..3 {
                                j[(3 + row) * width + kk] = w[row] * so;
                            }
                        }
                    }
                }
            }
        }
    }
}

impl<R: Robot> ConstrainedProblem<'_, R> {
    /// Known-distance block `k` (rows after the first are zero).
    fn distance_block(&self, k: usize, f: &[f64], r: &mut [f64], j: Option<&mut [f64]>) {
        r.fill(0.0);
        let (a, b, dist, sigma) = self.distance[k];
        let p = self.p();
        let centre = |g: usize| Vector3::new(f[p + 3 * g], f[p + 3 * g + 1], f[p + 3 * g + 2]);
        let d = centre(a) - centre(b);
        let n = d.norm().max(f64::MIN_POSITIVE);
        let sp = 1.0 / sigma.unwrap_or(1e-3 * self.sigmas.pos);
        r[0] = (n - dist) * sp;
        if let Some(j) = j {
            j.fill(0.0);
            let u = d / n;
            for c in 0..3 {
                j[p + 3 * a + c] = u[c] * sp;
                j[p + 3 * b + c] = -u[c] * sp;
            }
        }
    }
}

impl<R: Robot> Problem for ConstrainedProblem<'_, R> {
    fn n_blocks(&self) -> usize {
        self.blocks.len() + self.distance.len()
    }
    fn block_rows(&self) -> usize {
        self.constraint.rows()
    }
    fn n_unknowns(&self) -> usize {
        self.active.len()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        let f = self.combined(x);
        let prep = self.robot.prepare(&f[..self.p()]);
        let b = self.block_rows();
        for k in 0..self.n_blocks() {
            self.block(
                &f,
                &prep,
                k,
                &mut Scratch {
                    cols: Vec::new(),
                    cref: Vec::new(),
                },
                &mut r[k * b..(k + 1) * b],
                None,
            );
        }
    }
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
        let f = self.combined(x);
        let p = self.p();
        let prep = self.robot.prepare(&f[..p]);
        let b = self.block_rows();
        let width = f.len();
        let mut scratch = Scratch {
            cols: vec![[0.0; 6]; p],
            cref: vec![[0.0; 6]; p],
        };
        let mut r = vec![0.0; b];
        let mut jfull = vec![0.0; b * width];
        let mut j = vec![0.0; b * self.active.len()];
        for k in blocks {
            self.block(&f, &prep, k, &mut scratch, &mut r, Some(&mut jfull));
            for row in 0..b {
                for (c, &a) in self.active.iter().enumerate() {
                    j[row * self.active.len() + c] = jfull[row * width + a];
                }
            }
            visit(k, &r, &j);
        }
    }
    /// A group's centre or plane is seen by its own configurations alone,
    /// except the balls a known distance ties (shared, with the robot).
    fn structure(&self) -> Option<solve::Structure> {
        let (p, e) = (self.p(), self.constraint.extras());
        let tied: Vec<usize> = self.distance.iter().flat_map(|&(a, b, ..)| [a, b]).collect();
        let mut shared = Vec::new();
        let mut own = vec![Vec::new(); self.data.n_groups()];
        for (at, &k) in self.active.iter().enumerate() {
            match (k >= p && e > 0).then(|| (k - p) / e) {
                Some(g) if !tied.contains(&g) => own[g].push(at),
                _ => shared.push(at),
            }
        }
        // Groups with unknowns, renumbered.
        let mut number = vec![None; own.len()];
        let mut groups = Vec::new();
        for (g, list) in own.into_iter().enumerate() {
            if !list.is_empty() {
                number[g] = Some(groups.len());
                groups.push(list);
            }
        }
        if groups.is_empty() {
            return None;
        }
        let block_group = (0..self.n_blocks())
            .map(|k| self.blocks.get(k).and_then(|&(i, _)| number[self.data.group[i]]))
            .collect();
        Some(solve::Structure {
            shared,
            groups,
            block_group,
        })
    }
}

/// Starting values of the groups' unknowns from the model at `xi`: ball
/// centres at the mean position, planes fitted to the positions (their
/// frames R0 returned too).
pub fn initial_extras<R: Robot>(
    robot: &R,
    data: &Groups,
    constraint: Constraint,
    xi: &[f64],
) -> (Vec<f64>, Vec<Matrix3<f64>>) {
    let prep = robot.prepare(xi);
    let mut extras = Vec::new();
    let mut frames = Vec::new();
    for g in 0..data.n_groups() {
        let pts: Vec<Vector3<f64>> = data
            .members(g)
            .iter()
            .map(|&i| robot.pose(&prep, &data.q[i]).pos)
            .collect();
        let mean = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        match constraint {
            Constraint::Ball => extras.extend_from_slice(mean.as_slice()),
            Constraint::Plane => {
                let mut cov = Matrix3::zeros();
                for p in &pts {
                    cov += (p - mean) * (p - mean).transpose();
                }
                let eig = cov.symmetric_eigen();
                let k = eig.eigenvalues.imin();
                let n: Vector3<f64> = eig.eigenvectors.column(k).into();
                let (u, v) = crate::pose::perpendiculars(&n);
                frames.push(Matrix3::from_columns(&[n, u, v]));
                extras.extend_from_slice(&[0.0, 0.0, -n.dot(&mean)]);
            }
            Constraint::Same { .. } => {}
        }
    }
    (extras, frames)
}

/// What a constrained or self-calibration reports besides the common
/// result.
#[derive(Clone, Debug)]
pub struct ConstrainedFit {
    /// The constraint.
    pub constraint: Constraint,
    /// RMS of the unweighted residual rows before and after (m, or m and rad mixed for the same pose).
    pub residual_rms: (f64, f64),
    /// Plane frames (for planes).
    pub plane_frames: Vec<Matrix3<f64>>,
}

/// A known distance between two ball centres, by their labels (m): the
/// length reference of ball calibration.
#[derive(Clone, Debug, PartialEq)]
pub struct BallDistance {
    /// Label of the first ball.
    pub a: String,
    /// Label of the second ball.
    pub b: String,
    /// The distance between their centres (m).
    pub distance: f64,
    /// Its standard uncertainty (m); `None` for an exact reference (a
    /// thousandth of the position noise: the fit then keeps the distance to
    /// a millionth of what one coordinate's weight would allow).
    pub sigma: Option<f64>,
}

/// Whether the robot file fixes a length that sets the scale for this
/// constraint: a fixed, non-zero length parameter or the gear of a
/// prismatic joint. For the same pose the tool's lengths do not count: the
/// tool turns with the same orientation in every member of a group, so its
/// offset cancels.
pub fn has_length_reference(model: &crate::model::Model, constraint: Constraint) -> bool {
    use crate::model::{ParamKind, ParamRef, Sigma, Unit};
    model.params.iter().any(|p| {
        let counts =
            !(matches!(constraint, Constraint::Same { orientation: true }) && matches!(p.at, ParamRef::Tool(_)));
        p.fixed
            && counts
            && ((p.unit() == Unit::Length && p.nominal != 0.0 && !matches!(p.at, ParamRef::Base(_)))
                || matches!(p.at, ParamRef::Joint(j, ParamKind::Gear) if model.joints[j].sigma == Sigma::Prismatic))
    })
}

/// The parameters that only move the whole robot rigidly: the base frame,
/// fixed frames before the first joint, and alpha, d, theta, r (and beta)
/// of the first moving joint (its offset turns or shifts everything after
/// it by a constant). No external frame is measured, so the centres, planes
/// or poses follow such a motion: a gauge freedom, held at nominal.
///
/// For the same pose (with orientation) the mirror holds at the tool side:
/// `T_a X = T_b X` for any constant X after the last joint variable, so the
/// tool frame, fixed frames after the last joint and the last joint's theta
/// and r are a gauge too.
pub fn gauge_parameters(model: &crate::model::Model, constraint: Constraint) -> Vec<usize> {
    use crate::model::{ParamKind, ParamRef};
    let first_moving = model.joints.iter().position(|j| j.reading.is_some()).unwrap_or(0);
    let last_moving = model.joints.iter().rposition(|j| j.reading.is_some()).unwrap_or(0);
    let tool_side = matches!(constraint, Constraint::Same { orientation: true });
    model
        .free_params()
        .enumerate()
        .filter(|(_, p)| match p.at {
            ParamRef::Base(_) => true,
            ParamRef::Joint(j, k) => {
                (j <= first_moving && k != ParamKind::Gear)
                    || (tool_side
                        && (j > last_moving || (j == last_moving && matches!(k, ParamKind::Theta | ParamKind::R))))
            }
            ParamRef::Tool(_) => tool_side,
        })
        .map(|(i, _)| i)
        .collect()
}

/// The identifiability report of grouped data at the nominal parameters
/// (gauge and length reference excluded), with the notes on what the
/// method cannot see.
pub fn identifiability<R: Robot>(
    robot: &R,
    data: &Groups,
    constraint: Constraint,
    rank_tolerance: f64,
) -> (crate::identify::Identifiability, Vec<String>) {
    let settings = crate::calibrate::Settings {
        rank_tolerance,
        solver: crate::solve::Options {
            max_iterations: 0,
            ..Default::default()
        },
        sigma_pos: Some(1e-3),
        sigma_rot: Some(1e-3),
        ..Default::default()
    };
    match calibrate(robot, data, constraint, &[], &settings) {
        Ok(c) => (c.identifiability, c.notes),
        Err(e) => (
            crate::identify::Identifiability {
                names: Vec::new(),
                kept: Vec::new(),
                dropped: Vec::new(),
                singular_values: Vec::new(),
                kept_singular_values: Vec::new(),
                tolerance: rank_tolerance,
                observations: data.len(),
            },
            vec![e.to_string()],
        ),
    }
}

/// Index in xi of the longest free joint length (d or r), the earliest
/// among equals: the length reference held where the file gives none.
pub fn longest_joint_length(model: &crate::model::Model) -> Option<usize> {
    use crate::model::{ParamKind, ParamRef};
    model
        .free_params()
        .enumerate()
        .filter(|(_, q)| matches!(q.at, ParamRef::Joint(_, ParamKind::D | ParamKind::R)))
        .fold(None::<(usize, f64)>, |best, (k, q)| match best {
            Some((_, v)) if q.nominal.abs() <= v => best,
            _ => Some((k, q.nominal.abs())),
        })
        .map(|(k, _)| k)
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}

/// A grouped calibration as the driver sees it.
struct ConstrainedExperiment<'a, R: Robot> {
    robot: &'a R,
    data: &'a Groups,
    constraint: Constraint,
    distance: Vec<(usize, usize, f64, Option<f64>)>,
    names: Vec<String>,
    units: Vec<Unit>,
    start: Vec<f64>,
    frames: Vec<Matrix3<f64>>,
    candidates: Vec<usize>,
    notes: Vec<String>,
}

impl<'a, R: Robot> ConstrainedExperiment<'a, R> {
    /// The unknowns, the gauge and the length reference of `constraint` on
    /// `data`, starting at the nominal robot.
    fn new(
        robot: &'a R,
        data: &'a Groups,
        constraint: Constraint,
        ball_distances: &[BallDistance],
    ) -> Result<Self, CalibrationError> {
        let model = robot.model();
        let xi0 = model.xi();
        let (extras, frames) = initial_extras(robot, data, constraint, &xi0);
        let mut names = model.free_names();
        let mut units: Vec<Unit> = model.free_params().map(|p| p.unit()).collect();
        for label in &data.labels {
            names.extend(constraint.extra_names(label));
            units.extend(constraint.extra_units());
        }
        let mut start: Vec<f64> = xi0.iter().chain(&extras).copied().collect();
        let mut notes = Vec::new();
        // The gauge (the unmeasured world frame), then the length reference.
        let gauge = gauge_parameters(model, constraint);
        let mut candidates: Vec<usize> = (0..names.len()).filter(|c| !gauge.contains(c)).collect();
        if !gauge.is_empty() {
            notes.push(format!(
                "no external frame is measured: {} only move the whole robot (or, for the same pose, the common tool), and the {} follow; they are held at their nominal values",
                gauge.iter().map(|&k| names[k].as_str()).collect::<Vec<_>>().join(", "),
                match constraint {
                    Constraint::Ball => "ball centres",
                    Constraint::Plane => "planes",
                    Constraint::Same { .. } => "common poses",
                }
            ));
        }
        let mut distance = Vec::new();
        for BallDistance {
            a,
            b,
            distance: d,
            sigma,
        } in ball_distances
        {
            if constraint != Constraint::Ball {
                return Err(CalibrationError::DistanceNotBall);
            }
            let find = |l: &str| {
                data.labels
                    .iter()
                    .position(|x| x == l)
                    .ok_or_else(|| CalibrationError::UnknownBall {
                        label: l.to_string(),
                        balls: data.labels.clone(),
                    })
            };
            let (ga, gb) = (find(a)?, find(b)?);
            if ga == gb || !(d.is_finite() && *d > 0.0) || sigma.is_some_and(|s| !(s.is_finite() && s > 0.0)) {
                return Err(CalibrationError::BadBallDistance);
            }
            notes.push(match sigma {
                None => format!(
                    "length reference: the distance {d} m between the centres of balls {a} and {b}, held exactly"
                ),
                Some(s) => {
                    format!("length reference: the distance {d} m (+- {s} m) between the centres of balls {a} and {b}")
                }
            });
            distance.push((ga, gb, *d, *sigma));
        }
        // The centres start at the given distances (each pair moved apart
        // or together about its midpoint): a nominal robot whose lengths are
        // off would otherwise start the held-exact distance far from its
        // value, and its heavy row would make the first steps crawl.
        let p = xi0.len();
        for &(ga, gb, d, _) in &distance {
            let centre = |g: usize| Vector3::new(start[p + 3 * g], start[p + 3 * g + 1], start[p + 3 * g + 2]);
            let (ca, cb) = (centre(ga), centre(gb));
            let Some(dir) = (cb - ca).try_normalize(1e-12) else {
                continue;
            };
            let mid = (ca + cb) / 2.0;
            for (g, c) in [(ga, mid - dir * (d / 2.0)), (gb, mid + dir * (d / 2.0))] {
                start[p + 3 * g..p + 3 * g + 3].copy_from_slice(c.as_slice());
            }
        }
        if distance.is_empty() && !has_length_reference(model, constraint) {
            let k = longest_joint_length(model).ok_or(CalibrationError::NoLengthReference)?;
            candidates.retain(|&c| c != k);
            notes.push(format!(
                "these measurements cannot see the robot's scale (the constraint holds when every length scales together): {} is held at its nominal value as the length reference; give one in the robot file (a known stylus length or link length in `fixed`)",
                names[k]
            ));
        }
        Ok(ConstrainedExperiment {
            robot,
            data,
            constraint,
            distance,
            names,
            units,
            start,
            frames,
            candidates,
            notes,
        })
    }

    /// RMS of the unweighted residual rows at `full`.
    fn raw_rms(&self, full: &[f64]) -> f64 {
        let pr = self.problem(Vec::new(), full.to_vec(), Sigmas { pos: 1.0, rot: 1.0 });
        let mut res = vec![0.0; pr.n_residuals()];
        pr.residuals(&[], &mut res);
        rms(&res)
    }
}

impl<R: Robot> Experiment for ConstrainedExperiment<'_, R> {
    type Robot = R;
    type Problem<'b>
        = ConstrainedProblem<'b, R>
    where
        Self: 'b;
    type Extra = ConstrainedFit;

    fn robot(&self) -> &R {
        self.robot
    }

    fn unknowns(&self, _settings: &Settings) -> Result<Unknowns, CalibrationError> {
        Ok(Unknowns {
            names: self.names.clone(),
            units: self.units.clone(),
            p: self.robot.n_params(),
            start: self.start.clone(),
            reference: self.start.clone(),
            candidates: self.candidates.clone(),
            observations: self.data.len(),
            notes: self.notes.clone(),
        })
    }

    fn problem(&self, active: Vec<usize>, full: Vec<f64>, weights: Sigmas) -> ConstrainedProblem<'_, R> {
        let mut pr = ConstrainedProblem::new(
            self.robot,
            self.data,
            self.constraint,
            active,
            full,
            self.frames.clone(),
            weights,
        );
        pr.distance = self.distance.clone();
        pr
    }

    fn has_orientation(&self) -> bool {
        matches!(self.constraint, Constraint::Same { orientation: true })
    }

    fn estimate_weights(&self, full: &[f64]) -> Sigmas {
        // Robust noise levels of the position-like and orientation rows.
        let unit = self.problem(Vec::new(), full.to_vec(), Sigmas { pos: 1.0, rot: 1.0 });
        let mut res = vec![0.0; unit.n_residuals()];
        unit.residuals(&[], &mut res);
        let (mut pos, mut rot): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        for blk in res.chunks(self.constraint.rows()) {
            pos.extend(blk.iter().take(3).map(|v| v.abs()));
            rot.extend(blk.iter().skip(3).map(|v| v.abs()));
        }
        Sigmas {
            pos: robust_sigma(&mut pos),
            rot: robust_sigma(&mut rot),
        }
    }

    fn check_equations(&self, equations: usize, identifiable: usize) -> Result<(), CalibrationError> {
        if equations <= identifiable {
            return Err(CalibrationError::TooFewConfigurations {
                configurations: self.data.len(),
                equations,
                identifiable,
                more: (identifiable + 1 - equations).div_ceil(self.constraint.rows()),
            });
        }
        Ok(())
    }

    fn implausible_advice(&self) -> &'static str {
        ": check the data and the length reference, or hold what the data cannot fix (`fixed: [gear]`)"
    }

    fn prediction_configs(&self) -> Option<&[Vec<f64>]> {
        Some(&self.data.q)
    }

    fn finish(&self, f: &Finished<'_>) -> (ConstrainedFit, Option<String>, Vec<String>) {
        let id = f.identifiability;
        // What the method cannot see.
        let dropped_tool = id
            .dropped
            .iter()
            .filter(|d| id.names[d.index].starts_with("tool."))
            .count();
        let notes = (dropped_tool > 0)
            .then(|| format!("{dropped_tool} tool parameters are invisible or only seen in combination; a stylus that sticks out of the wrist makes them visible"))
            .into_iter()
            .collect();
        (
            ConstrainedFit {
                constraint: self.constraint,
                residual_rms: (self.raw_rms(&self.start), self.raw_rms(f.estimate)),
                plane_frames: self.frames.clone(),
            },
            None,
            notes,
        )
    }
}

/// How well a model agrees with groups it was not fitted to, in the form
/// each constraint shows without its unknowns (each group's own centre,
/// plane or pose is fitted to the model's points): ball, the RMS distance of
/// the tool points from their centre; plane, from their best plane; same
/// pose, the RMS distance of the positions from their mean (and of the
/// orientations from their mean, in rad). The base frame does not enter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Consistency {
    /// Groups evaluated.
    pub groups: usize,
    /// Configurations evaluated.
    pub configurations: usize,
    /// RMS position disagreement (m).
    pub pos_rms: f64,
    /// RMS orientation disagreement (rad), for a same-pose constraint with orientation.
    pub rot_rms: Option<f64>,
}

impl Constraint {
    /// What the held-out figure of this constraint measures.
    pub fn consistency_name(self) -> &'static str {
        match self {
            Constraint::Ball => "spread about each ball's centre",
            Constraint::Plane => "distance from each plane",
            Constraint::Same { .. } => "disagreement within each pose group",
        }
    }
}

/// The [`Consistency`] of `robot` at `xi` with `groups`.
pub fn consistency<R: Robot>(robot: &R, xi: &[f64], groups: &Groups, constraint: Constraint) -> Consistency {
    let prep = robot.prepare(xi);
    let (mut sp, mut sr, mut n) = (0.0, 0.0, 0usize);
    for g in 0..groups.n_groups() {
        let poses: Vec<Pose> = groups
            .members(g)
            .iter()
            .map(|&i| robot.pose(&prep, &groups.q[i]))
            .collect();
        let k = poses.len() as f64;
        let centre = poses.iter().map(|p| p.pos).sum::<Vector3<f64>>() / k;
        match constraint {
            Constraint::Plane => {
                // The best plane through the centroid: the smallest singular
                // direction of the centred points.
                let m = DMatrix::from_fn(poses.len(), 3, |r, c| poses[r].pos[c] - centre[c]);
                let sv = m.svd(false, false).singular_values;
                sp += sv.min().powi(2);
            }
            _ => {
                sp += poses.iter().map(|p| (p.pos - centre).norm_squared()).sum::<f64>();
            }
        }
        if constraint == (Constraint::Same { orientation: true }) {
            // Mean rotation about the first: the mean of the logs.
            let r0 = poses[0].rot;
            let mean = poses
                .iter()
                .map(|p| crate::pose::log_so3(&(r0.transpose() * p.rot)))
                .sum::<Vector3<f64>>()
                / k;
            let rm = r0 * crate::pose::exp_so3(&mean);
            sr += poses
                .iter()
                .map(|p| crate::pose::rotation_angle(&(rm.transpose() * p.rot)).powi(2))
                .sum::<f64>();
        }
        n += poses.len();
    }
    let nf = n.max(1) as f64;
    Consistency {
        groups: groups.n_groups(),
        configurations: n,
        pos_rms: (sp / nf).sqrt(),
        rot_rms: (constraint == Constraint::Same { orientation: true }).then(|| (sr / nf).sqrt()),
    }
}

/// How far each configuration's tool point is from what its group shares,
/// the per-configuration form of [`consistency`] (metres): the distance
/// from its group's centre (ball, same pose), or from its group's best
/// plane (plane). In configuration order.
pub fn configuration_errors<R: Robot>(robot: &R, xi: &[f64], groups: &Groups, constraint: Constraint) -> Vec<f64> {
    let prep = robot.prepare(xi);
    let mut out = vec![0.0; groups.q.len()];
    for g in 0..groups.n_groups() {
        let members = groups.members(g);
        let pts: Vec<Vector3<f64>> = members.iter().map(|&i| robot.pose(&prep, &groups.q[i]).pos).collect();
        let centre = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
        let normal = (constraint == Constraint::Plane)
            .then(|| {
                let m = DMatrix::from_fn(pts.len(), 3, |r, c| pts[r][c] - centre[c]);
                let svd = m.svd(false, true);
                let (k, _) = svd
                    .singular_values
                    .iter()
                    .enumerate()
                    .min_by(|a, b| a.1.total_cmp(b.1))?;
                svd.v_t.map(|vt| Vector3::new(vt[(k, 0)], vt[(k, 1)], vt[(k, 2)]))
            })
            .flatten();
        for (&i, p) in members.iter().zip(&pts) {
            out[i] = match normal {
                Some(n) => n.dot(&(p - centre)).abs(),
                None => (p - centre).norm(),
            };
        }
    }
    out
}

/// Calibrates `robot` from grouped configurations; `ball_distance` is the
/// length reference of ball calibration where given.
pub fn calibrate<R: Robot>(
    robot: &R,
    data: &Groups,
    constraint: Constraint,
    ball_distances: &[BallDistance],
    settings: &Settings,
) -> Result<Calibration<ConstrainedFit>, CalibrationError> {
    crate::calibrate::calibrate(
        &ConstrainedExperiment::new(robot, data, constraint, ball_distances)?,
        settings,
    )
}
