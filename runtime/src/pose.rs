//! Rigid transforms: rotation matrix and translation, SI units.

#[cfg(feature = "std")]
use nalgebra::UnitQuaternion;
use nalgebra::{Matrix3, Matrix4, Vector3};

/// A rigid transform `[R p; 0 1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Rotation (orthonormal).
    pub rot: Matrix3<f64>,
    /// Translation.
    pub pos: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Pose::identity()
    }
}

impl Pose {
    /// The identity transform.
    pub fn identity() -> Pose {
        Pose {
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
        }
    }

    /// From rotation and translation.
    pub fn from_parts(rot: Matrix3<f64>, pos: Vector3<f64>) -> Pose {
        Pose { rot, pos }
    }

    #[cfg(feature = "std")]
    /// From a unit quaternion (w, x, y, z) and a translation.
    pub fn from_quaternion(w: f64, x: f64, y: f64, z: f64, pos: Vector3<f64>) -> Pose {
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        Pose {
            rot: *q.to_rotation_matrix().matrix(),
            pos,
        }
    }

    #[cfg(feature = "std")]
    /// The rotation as a unit quaternion (w, x, y, z) with w >= 0.
    pub fn quaternion(&self) -> [f64; 4] {
        let q = UnitQuaternion::from_matrix(&self.rot);
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        [s * q.w, s * q.i, s * q.j, s * q.k]
    }

    /// `self * other`.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rot: self.rot * other.rot,
            pos: self.pos + self.rot * other.pos,
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose {
        let rt = self.rot.transpose();
        Pose {
            rot: rt,
            pos: -(rt * self.pos),
        }
    }

    /// Maps a point.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rot * p + self.pos
    }

    /// The 4 x 4 homogeneous matrix.
    pub fn to_matrix4(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.pos);
        m
    }

    #[cfg(feature = "std")]
    /// Rotation about x.
    pub fn rot_x(a: f64) -> Pose {
        let (s, c) = a.sin_cos();
        Pose::from_parts(Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c), Vector3::zeros())
    }

    #[cfg(feature = "std")]
    /// Rotation about y.
    pub fn rot_y(a: f64) -> Pose {
        let (s, c) = a.sin_cos();
        Pose::from_parts(Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c), Vector3::zeros())
    }

    #[cfg(feature = "std")]
    /// Rotation about z.
    pub fn rot_z(a: f64) -> Pose {
        let (s, c) = a.sin_cos();
        Pose::from_parts(Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0), Vector3::zeros())
    }

    /// Translation.
    pub fn translation(x: f64, y: f64, z: f64) -> Pose {
        Pose::from_parts(Matrix3::identity(), Vector3::new(x, y, z))
    }

    #[cfg(feature = "std")]
    /// Khalil's six-parameter frame Rz(gamma) Tz(b) Rx(alpha) Tx(d) Rz(theta) Tz(r).
    pub fn khalil(gamma: f64, b: f64, alpha: f64, d: f64, theta: f64, r: f64) -> Pose {
        Pose::rot_z(gamma)
            .compose(&Pose::translation(0.0, 0.0, b))
            .compose(&Pose::rot_x(alpha))
            .compose(&Pose::translation(d, 0.0, 0.0))
            .compose(&Pose::rot_z(theta))
            .compose(&Pose::translation(0.0, 0.0, r))
    }

    /// Trans(x, y, z) Rz(yaw) Ry(pitch) Rx(roll): an origin as URDF writes it.
    #[cfg(feature = "std")]
    pub fn xyz_rpy(x: f64, y: f64, z: f64, roll: f64, pitch: f64, yaw: f64) -> Pose {
        Pose::translation(x, y, z)
            .compose(&Pose::rot_z(yaw))
            .compose(&Pose::rot_y(pitch))
            .compose(&Pose::rot_x(roll))
    }

    /// The pose of six frame values `v` in `form` (SI, the form's order).
    #[cfg(feature = "std")]
    pub fn of_form(form: crate::model::FrameForm, v: &[f64; 6]) -> Pose {
        match form {
            crate::model::FrameForm::Khalil => Pose::khalil(v[0], v[1], v[2], v[3], v[4], v[5]),
            crate::model::FrameForm::XyzRpy => Pose::xyz_rpy(v[0], v[1], v[2], v[3], v[4], v[5]),
        }
    }

    /// The pose of a model's base or tool six-tuple.
    #[cfg(feature = "std")]
    pub fn of_frame6(f: &crate::model::Frame6) -> Pose {
        Pose::of_form(f.form, &f.values)
    }

    /// The six values in `form` that reproduce `self` (the exact inverse of
    /// [`Pose::of_form`]).
    #[cfg(feature = "std")]
    pub fn to_form(&self, form: crate::model::FrameForm) -> [f64; 6] {
        match form {
            crate::model::FrameForm::Khalil => self.to_khalil(),
            crate::model::FrameForm::XyzRpy => self.to_xyz_rpy(),
        }
    }

    /// The exact inverse of [`Pose::xyz_rpy`]: `(x, y, z, roll, pitch,
    /// yaw)`, pitch in [-pi/2, pi/2]. At pitch = +-pi/2 (the frame's x along
    /// the reference's z) yaw and roll are one motion: yaw is taken as 0.
    #[cfg(feature = "std")]
    pub fn to_xyz_rpy(&self) -> [f64; 6] {
        let r = &self.rot;
        let p = self.pos;
        // R = Rz(y) Ry(p) Rx(r): first column (cy cp, sy cp, -sp), last row
        // (-sp, cp sr, cp cr).
        let cp = r[(0, 0)].hypot(r[(1, 0)]);
        let pitch = (-r[(2, 0)]).atan2(cp);
        let (roll, yaw) = if cp <= 1e-12 {
            ((-r[(1, 2)]).atan2(r[(1, 1)]), 0.0)
        } else {
            (r[(2, 1)].atan2(r[(2, 2)]), r[(1, 0)].atan2(r[(0, 0)]))
        };
        [p.x, p.y, p.z, roll, pitch, yaw]
    }

    /// The exact inverse of [`Pose::khalil`]: a Khalil six-tuple
    /// (gamma, b, alpha, d, theta, r) that reproduces `self`. The
    /// tuple is singular when z of the frame is parallel to z of the
    /// reference (alpha = 0 or pi); then the common normal is the horizontal
    /// offset (gamma its direction, d its length, b the height, r = 0) and
    /// theta takes the rest of the rotation about z.
    #[cfg(feature = "std")]
    pub fn to_khalil(&self) -> [f64; 6] {
        let r = &self.rot;
        let z = r.column(2);
        // Rz(g) Rx(a) Rz(t): z = (sin g sin a, -cos g sin a, cos a).
        // atan2, not acos: a small tilt keeps its digits.
        let alpha = z[0].hypot(z[1]).atan2(z[2]);
        let sa = alpha.sin();
        let p = self.pos;
        if sa.abs() <= 1e-12 {
            // p = b e_z + d Rz(gamma) e_x (+ r e_z, taken as 0); the rotation
            // is Rz(gamma + theta) for alpha = 0, Rz(gamma - theta) Rx(pi) for pi.
            let gamma = if p.x == 0.0 && p.y == 0.0 { 0.0 } else { p.y.atan2(p.x) };
            let d = p.x.hypot(p.y);
            let total = r[(1, 0)].atan2(r[(0, 0)]);
            let theta = if alpha.cos() > 0.0 {
                total - gamma
            } else {
                gamma - total
            };
            let theta = theta.sin().atan2(theta.cos());
            return [gamma, p.z, alpha, d, theta, 0.0];
        }
        let (gamma, theta) = (z[0].atan2(-z[1]), r[(2, 0)].atan2(r[(2, 1)]));
        // p = b z_w + d x' + r z_frame, where x' = Rz(gamma) x is orthogonal
        // to both z's: d is the component along x', b and r split the rest.
        let xg = Vector3::new(gamma.cos(), gamma.sin(), 0.0);
        let d = p.dot(&xg);
        let rest = p - d * xg;
        // rest = b e_z + r z_f: from the z row and the horizontal part.
        let r = (rest.x * z[0] + rest.y * z[1]) / (z[0] * z[0] + z[1] * z[1]);
        let b = rest.z - r * z[2];
        [gamma, b, alpha, d, theta, r]
    }
}

#[cfg(feature = "std")]
/// Two unit vectors that make a right-handed orthonormal basis `(n, u, v)`
/// with the unit vector `n`: `u` along `n x x` (or `n x y` where `n` is near
/// x), `v = n x u`.
pub fn perpendiculars(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let u = n.cross(&helper).normalize();
    (u, n.cross(&u))
}

#[cfg(feature = "std")]
/// A frame at `origin` whose z axis is the unit vector `z`, turned by `roll`
/// about it (roll 0: x along [`perpendiculars`]' first vector).
pub fn frame_z(origin: Vector3<f64>, z: Vector3<f64>, roll: f64) -> Pose {
    let (x0, y0) = perpendiculars(&z);
    let (s, c) = roll.sin_cos();
    let x = c * x0 + s * y0;
    let y = z.cross(&x);
    Pose::from_parts(Matrix3::from_columns(&[x, y, z]), origin)
}

#[cfg(feature = "std")]
/// Angle of a rotation matrix, robust near 0 and pi.
pub fn rotation_angle(r: &Matrix3<f64>) -> f64 {
    let s = 0.5 * Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]).norm();
    let c = 0.5 * (r.trace() - 1.0);
    s.atan2(c)
}

/// The skew-symmetric matrix of `v` (`skew(v) * u = v x u`).
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The vector of a skew-symmetric matrix's antisymmetric part.
pub fn vee(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
}

#[cfg(feature = "std")]
/// Rotation vector (axis times angle in [0, pi]) of a rotation matrix: the
/// inverse of [`exp_so3`]. Through the quaternion, so that it holds up to a
/// half turn, where the antisymmetric part [`vee`] vanishes.
pub fn log_so3(r: &Matrix3<f64>) -> Vector3<f64> {
    UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(*r)).scaled_axis()
}

#[cfg(feature = "std")]
/// Rotation matrix of a rotation vector (Rodrigues).
pub fn exp_so3(w: &Vector3<f64>) -> Matrix3<f64> {
    *nalgebra::Rotation3::new(*w).matrix()
}

#[cfg(feature = "std")]
/// The pose of a `[x, y, z, rx, ry, rz]` six-vector (rotation vector).
pub fn pose_of_vector(v: &[f64; 6]) -> Pose {
    Pose::from_parts(exp_so3(&Vector3::new(v[3], v[4], v[5])), Vector3::new(v[0], v[1], v[2]))
}

#[cfg(feature = "std")]
/// The `[x, y, z, rx, ry, rz]` six-vector of a pose (rotation vector).
pub fn vector_of_pose(p: &Pose) -> [f64; 6] {
    let w = log_so3(&p.rot);
    [p.pos.x, p.pos.y, p.pos.z, w.x, w.y, w.z]
}

#[cfg(feature = "std")]
/// The right Jacobian of SO(3)'s exponential: `exp(w + d) ~ exp(w)
/// exp(J_r(w) d)`, with its series near `w = 0`.
pub fn right_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let t = t2.sqrt();
    let (a, b) = if t < 1e-4 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    let k = skew(w);
    Matrix3::identity() - a * k + b * k * k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_exp_up_to_a_half_turn() {
        for w in [
            Vector3::new(1e-9, -2e-9, 0.5e-9),
            Vector3::new(0.3, -0.2, 0.1),
            Vector3::new(0.0, 0.0, 3.0),
            Vector3::new(1.0, 2.0, -2.0).normalize() * (std::f64::consts::PI - 1e-7),
        ] {
            let back = log_so3(&exp_so3(&w));
            assert!((back - w).norm() < 1e-9, "{w} -> {back}");
            // vee loses a half turn: what the log is for.
            assert!(w.norm() < 3.1 || vee(&exp_so3(&w)).norm() < 1e-3);
        }
    }

    #[test]
    fn khalil_round_trip() {
        for t in [
            [0.3, 0.2, 1.1, 0.0, -0.7, 0.4],
            [-2.0, -0.1, 2.9, 0.0, 3.0, 1.5],
            [0.0, 0.5, 0.0, 0.0, 0.8, 0.0],
            // z parallel, offset off x: the horizontal offset is the normal.
            [0.4, 0.5, 0.0, 0.3, 0.8, 0.0],
            [-1.2, 0.5, std::f64::consts::PI, 0.3, 0.8, 0.2],
        ] {
            let p = Pose::khalil(t[0], t[1], t[2], t[3], t[4], t[5]);
            let k = p.to_khalil();
            let back = Pose::khalil(k[0], k[1], k[2], k[3], k[4], k[5]);
            assert!((back.rot - p.rot).norm() < 1e-12, "{t:?} -> {k:?}");
            assert!((back.pos - p.pos).norm() < 1e-12, "{t:?} -> {k:?}");
        }
    }
}
