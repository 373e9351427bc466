//! Classical calibration (`docs/methods.md`, classical): measured position, or position
//! and orientation, of the end effector in the instrument's frame.
//!
//! Residual of pose i, whitened by the measurement standard deviations:
//! `[ (t_meas - t) / sigma_p ; e / sigma_o ]` with the world-frame
//! orientation error `e = vee(1/2 (E - E^T))`, `E = R_meas R^T`, i.e.
//! `n sin(theta)` of the rotation from the model to the measurement. With
//! `dR = [w]x R` for a twist column, `de = -1/2 (tr(E) I - E^T) w`.

use nalgebra::{Matrix3, Vector3};

use crate::data::Observations;
use crate::model::{ParamKind, ParamRef};
use crate::pose::{Pose, vee};
use crate::robot::Robot;
use crate::solve::{BlockVisitor, Problem};

/// Measurement standard deviations (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sigmas {
    /// Of each position coordinate, metres.
    pub pos: f64,
    /// Of each orientation component, radians.
    pub rot: f64,
}

/// Unwhitened residual `[dt; e]` of a model pose against a measurement.
pub fn pose_error(model: &Pose, pos: &Vector3<f64>, rot: Option<&Matrix3<f64>>) -> ([f64; 3], [f64; 3], Matrix3<f64>) {
    let dt = pos - model.pos;
    match rot {
        Some(rm) => {
            let e = rm * model.rot.transpose();
            let ev = vee(&e);
            let de_dw = -0.5 * (Matrix3::identity() * e.trace() - e.transpose());
            ([dt.x, dt.y, dt.z], [ev.x, ev.y, ev.z], de_dw)
        }
        None => ([dt.x, dt.y, dt.z], [0.0; 3], Matrix3::zeros()),
    }
}

/// The least-squares problem of classical calibration over the parameters
/// `active` (indices into xi); the others keep their values in `xi`.
pub struct PoseProblem<'a, R: Robot> {
    /// The robot.
    pub robot: &'a R,
    /// The measurements.
    pub obs: &'a Observations,
    /// Whether orientation rows are used.
    pub orientation: bool,
    /// Indices of the unknowns in xi.
    pub active: Vec<usize>,
    /// The full parameter vector the unknowns are inserted into.
    pub xi: Vec<f64>,
    /// Row weights.
    pub sigmas: Sigmas,
}

impl<R: Robot> PoseProblem<'_, R> {
    /// The full parameter vector for unknowns `x`.
    pub fn full(&self, x: &[f64]) -> Vec<f64> {
        super::with_unknowns(&self.xi, &self.active, x)
    }

    /// The unknowns' current values.
    pub fn x0(&self) -> Vec<f64> {
        super::unknowns_of(&self.xi, &self.active)
    }

    fn rows(&self) -> usize {
        if self.orientation { 6 } else { 3 }
    }

    /// Residual block `r` (whitened) of observation `i` for `pose`, and
    /// its Jacobian rows (row-major over the active parameters) from the
    /// twist columns `cols`.
    fn block(&self, i: usize, pose: &Pose, cols: Option<&[[f64; 6]]>, r: &mut [f64], j: &mut [f64]) {
        let rot = self.orientation.then(|| &self.obs.rot[i]);
        let (dt, e, de_dw) = pose_error(pose, &self.obs.pos[i], rot);
        let n = self.active.len();
        for k in 0..3 {
            r[k] = dt[k] / self.sigmas.pos;
        }
        if self.orientation {
            for k in 0..3 {
                r[3 + k] = e[k] / self.sigmas.rot;
            }
        }
        let Some(cols) = cols else { return };
        let (sp, so) = (1.0 / self.sigmas.pos, 1.0 / self.sigmas.rot);
        for (c, &k) in self.active.iter().enumerate() {
            let col = &cols[k];
            for a in 0..3 {
                j[a * n + c] = -col[a] * sp;
            }
            if self.orientation {
                let w = Vector3::new(col[3], col[4], col[5]);
                let d = de_dw * w;
                for a in 0..3 {
                    j[(3 + a) * n + c] = d[a] * so;
                }
            }
        }
    }
}

impl<R: Robot> Problem for PoseProblem<'_, R> {
    fn n_blocks(&self) -> usize {
        self.obs.len()
    }
    fn n_unknowns(&self) -> usize {
        self.active.len()
    }
    fn block_rows(&self) -> usize {
        self.rows()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        let full = self.full(x);
        let b = self.rows();
        let n = self.obs.len();
        let part = |blocks: std::ops::Range<usize>, r: &mut [f64]| {
            let prep = self.robot.prepare(&full);
            for (k, i) in blocks.enumerate() {
                let pose = self.robot.pose(&prep, &self.obs.q[i]);
                self.block(i, &pose, None, &mut r[k * b..(k + 1) * b], &mut []);
            }
        };
        // Large data sets over two threads, as the linearisation; each
        // block is computed alone, so the result does not depend on it.
        if n < crate::solve::PARALLEL_BLOCKS {
            part(0..n, r);
        } else {
            let (a, z) = r[..n * b].split_at_mut(n / 2 * b);
            std::thread::scope(|s| {
                s.spawn(|| part(n / 2..n, z));
                part(0..n / 2, a);
            });
        }
    }
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
        let prep = self.robot.prepare(&self.full(x));
        let b = self.rows();
        let mut cols = vec![[0.0; 6]; self.robot.n_params()];
        let mut r = vec![0.0; b];
        let mut j = vec![0.0; b * self.active.len()];
        for i in blocks {
            let pose = self.robot.pose_param_jacobian(&prep, &self.obs.q[i], &mut cols);
            self.block(i, &pose, Some(&cols), &mut r, &mut j);
            visit(i, &r, &j);
        }
    }
}

/// The rigid transform T minimising sum |b_i - T a_i|^2 (Kabsch / Umeyama,
/// without scale). `None` when the points do not span a plane.
pub fn register(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Option<Pose> {
    let n = a.len().min(b.len());
    if n < 3 {
        return None;
    }
    let ca = a.iter().sum::<Vector3<f64>>() / n as f64;
    let cb = b.iter().sum::<Vector3<f64>>() / n as f64;
    let mut h = Matrix3::zeros();
    for i in 0..n {
        h += (a[i] - ca) * (b[i] - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let smax = s.max();
    // Rank below 2: points on a line (or one point), rotation undefined.
    let mut sorted = [s[0], s[1], s[2]];
    sorted.sort_by(|x, y| y.total_cmp(x));
    if smax <= 0.0 || sorted[1] <= 1e-10 * smax {
        return None;
    }
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let rot = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    Some(Pose::from_parts(rot, cb - rot * ca))
}

/// The rotation closest to the mean of `rs` (chordal L2 mean).
pub fn mean_rotation(rs: &[Matrix3<f64>]) -> Matrix3<f64> {
    let sum: Matrix3<f64> = rs.iter().sum();
    let svd = sum.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => {
            let d = (u * vt).determinant().signum();
            u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt
        }
        _ => Matrix3::identity(),
    }
}

fn frame_indices<R: Robot>(robot: &R, mk: fn(ParamKind) -> ParamRef) -> Option<[usize; 6]> {
    let m = robot.model();
    let mut out = [0; 6];
    for (i, k) in ParamKind::FRAME6.iter().enumerate() {
        out[i] = m.free_params().position(|p| p.at == mk(*k))?;
    }
    Some(out)
}

/// The tool frame is re-registered only when it is off by more than this
/// angle (rad) ...
pub const TOOL_REGISTRATION_ANGLE: f64 = 0.035;
/// ... or this distance (m).
pub const TOOL_REGISTRATION_DISTANCE: f64 = 0.02;

/// What the starting-point step did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Start {
    /// The base frame was registered on the measured positions.
    pub base_registered: bool,
    /// The tool frame was set from the mean orientation offset.
    pub tool_registered: bool,
    /// Notes for the report.
    pub notes: Vec<String>,
}

/// A starting point for `xi` from the measurements: the base frame by rigid
/// registration of the model's positions onto the measured ones, and with
/// orientations also the tool frame from the mean pose offset (where it is
/// off by more than 2 degrees or 20 mm); twice, since each moves the other.
/// Frames with fixed parameters are left alone.
pub fn initial_xi<R: Robot>(robot: &R, obs: &Observations, xi: &[f64]) -> (Vec<f64>, Start) {
    let mut xi = xi.to_vec();
    let mut start = Start::default();
    let base = frame_indices(robot, ParamRef::Base);
    let tool = frame_indices(robot, ParamRef::Tool).filter(|_| obs.has_orientation());
    if base.is_none() {
        start
            .notes
            .push("some base parameters are fixed: the base frame is not registered".into());
    }
    let get = |xi: &[f64], idx: &[usize; 6]| {
        Pose::khalil(xi[idx[0]], xi[idx[1]], xi[idx[2]], xi[idx[3]], xi[idx[4]], xi[idx[5]])
    };
    let set = |xi: &mut Vec<f64>, idx: &[usize; 6], p: &Pose| {
        for (i, v) in p.to_khalil().iter().enumerate() {
            xi[idx[i]] = *v;
        }
    };
    for _round in 0..2 {
        if let Some(bi) = base {
            let prep = robot.prepare(&xi);
            let model: Vec<Vector3<f64>> = obs.q.iter().map(|q| robot.pose(&prep, q).pos).collect();
            match register(&model, &obs.pos) {
                Some(t) => {
                    let b = t.compose(&get(&xi, &bi));
                    set(&mut xi, &bi, &b);
                    start.base_registered = true;
                }
                None => {
                    start
                        .notes
                        .push("the measured positions do not span a plane: no base registration".into());
                    break;
                }
            }
        }
        if let Some(ti) = tool {
            let prep = robot.prepare(&xi);
            let mut rots = Vec::with_capacity(obs.len());
            let mut trans = Vector3::zeros();
            for i in 0..obs.len() {
                let m = robot.pose(&prep, &obs.q[i]);
                let meas = Pose::from_parts(obs.rot[i], obs.pos[i]);
                let d = m.inverse().compose(&meas);
                rots.push(d.rot);
                trans += d.pos;
            }
            let delta = Pose::from_parts(mean_rotation(&rots), trans / obs.len() as f64);
            // A small offset is left to the solver: rewriting a nearly
            // identical tool as a new six-tuple would split its rotation
            // arbitrarily between gamma and theta where alpha is near zero.
            if crate::pose::rotation_angle(&delta.rot) > TOOL_REGISTRATION_ANGLE
                || delta.pos.norm() > TOOL_REGISTRATION_DISTANCE
            {
                let t = get(&xi, &ti).compose(&delta);
                set(&mut xi, &ti, &t);
                start.tool_registered = true;
            }
        }
        if base.is_none() && tool.is_none() {
            break;
        }
    }
    (xi, start)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registration_recovers_a_rigid_transform() {
        let t = Pose::khalil(0.3, 1.0, -0.7, 2.0, 0.4, -0.5);
        let a: Vec<Vector3<f64>> = (0..10)
            .map(|i| Vector3::new((i as f64).sin(), (i as f64 * 0.7).cos(), i as f64 * 0.1))
            .collect();
        let b: Vec<Vector3<f64>> = a.iter().map(|p| t.transform_point(p)).collect();
        let r = register(&a, &b).unwrap();
        assert!((r.rot - t.rot).norm() < 1e-12 && (r.pos - t.pos).norm() < 1e-12);
        let line: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(register(&line, &line).is_none());
    }

    #[test]
    fn orientation_error_derivative() {
        // e(R) for R = exp(h w) R0 against central differences.
        let rm = Pose::khalil(0.1, 0.0, 0.4, 0.0, -0.3, 0.0).rot;
        let r0 = Pose::khalil(0.5, 0.0, -0.2, 0.0, 0.9, 0.0).rot;
        let p = Vector3::zeros();
        let (_, _, m) = pose_error(&Pose::from_parts(r0, p), &p, Some(&rm));
        for axis in 0..3 {
            let mut w = Vector3::zeros();
            w[axis] = 1.0;
            let h = 1e-6;
            let plus = Pose::from_parts(crate::pose::exp_so3(&(w * h)) * r0, p);
            let minus = Pose::from_parts(crate::pose::exp_so3(&(-w * h)) * r0, p);
            let (_, ep, _) = pose_error(&plus, &p, Some(&rm));
            let (_, em, _) = pose_error(&minus, &p, Some(&rm));
            let fd = Vector3::new(ep[0] - em[0], ep[1] - em[1], ep[2] - em[2]) / (2.0 * h);
            assert!((fd - m * w).norm() < 1e-8, "axis {axis}: {fd} vs {}", m * w);
        }
    }
}
