//! The pinhole camera with radial (k1, k2) and tangential (p1, p2)
//! distortion, and its analytic derivatives.
//!
//! For a point `P = (X, Y, Z)` in the camera frame: `x = X/Z, y = Y/Z`,
//! `r2 = x^2 + y^2`, `x_d = x (1 + k1 r2 + k2 r2^2) + 2 p1 x y + p2 (r2 +
//! 2 x^2)`, `y_d = y (1 + k1 r2 + k2 r2^2) + p1 (r2 + 2 y^2) + 2 p2 x y`,
//! `u = fx x_d + cx`, `v = fy y_d + cy`.

use nalgebra::{Matrix2, Matrix2x3, Vector3};

/// Intrinsics, in the order of the parameter vector.
pub const INTRINSICS: [&str; 8] = ["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"];

/// A projection and its derivatives.
#[derive(Clone, Copy, Debug)]
pub struct Projection {
    /// Pixel coordinates.
    pub uv: [f64; 2],
    /// d(u, v) / d(X, Y, Z).
    pub d_point: Matrix2x3<f64>,
    /// d(u, v) / d(intrinsics), columns in [`INTRINSICS`] order.
    pub d_intrinsics: [[f64; 2]; 8],
}

/// Projects `p` (camera frame); `None` when it is not in front of the camera.
pub fn project(k: &[f64; 8], p: &Vector3<f64>) -> Option<Projection> {
    if p.z <= 1e-9 {
        return None;
    }
    let [fx, fy, _cx, _cy, k1, k2, p1, p2] = *k;
    let (x, y) = (p.x / p.z, p.y / p.z);
    let r2 = x * x + y * y;
    let radial = 1.0 + k1 * r2 + k2 * r2 * r2;
    let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    let uv = [fx * xd + k[2], fy * yd + k[3]];
    // d radial / d(x, y) = (k1 + 2 k2 r2) * 2 (x, y).
    let dr = k1 + 2.0 * k2 * r2;
    let dxd_dx = radial + x * dr * 2.0 * x + 2.0 * p1 * y + p2 * 6.0 * x;
    let dxd_dy = x * dr * 2.0 * y + 2.0 * p1 * x + p2 * 2.0 * y;
    let dyd_dx = y * dr * 2.0 * x + p1 * 2.0 * x + 2.0 * p2 * y;
    let dyd_dy = radial + y * dr * 2.0 * y + p1 * 6.0 * y + 2.0 * p2 * x;
    let d_norm = Matrix2::new(fx * dxd_dx, fx * dxd_dy, fy * dyd_dx, fy * dyd_dy);
    let iz = 1.0 / p.z;
    let d_xy = Matrix2x3::new(iz, 0.0, -x * iz, 0.0, iz, -y * iz);
    let d_intrinsics = [
        [xd, 0.0],
        [0.0, yd],
        [1.0, 0.0],
        [0.0, 1.0],
        [fx * x * r2, fy * y * r2],
        [fx * x * r2 * r2, fy * y * r2 * r2],
        [fx * 2.0 * x * y, fy * (r2 + 2.0 * y * y)],
        [fx * (r2 + 2.0 * x * x), fy * 2.0 * x * y],
    ];
    Some(Projection {
        uv,
        d_point: d_norm * d_xy,
        d_intrinsics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_central_differences() {
        let k = [900.0, 880.0, 640.0, 500.0, -0.2, 0.05, 0.001, -0.002];
        let p = Vector3::new(0.12, -0.08, 0.7);
        let pr = project(&k, &p).unwrap();
        let h = 1e-7;
        for a in 0..3 {
            let mut q = p;
            q[a] += h;
            let up = project(&k, &q).unwrap().uv;
            q[a] -= 2.0 * h;
            let um = project(&k, &q).unwrap().uv;
            for r in 0..2 {
                let fd = (up[r] - um[r]) / (2.0 * h);
                assert!(
                    (fd - pr.d_point[(r, a)]).abs() < 1e-4 * (1.0 + fd.abs()),
                    "point {a} row {r}: {fd} vs {}",
                    pr.d_point[(r, a)]
                );
            }
        }
        for i in 0..8 {
            let hi = 1e-6 * k[i].abs().max(1e-3);
            let mut kk = k;
            kk[i] += hi;
            let up = project(&kk, &p).unwrap().uv;
            kk[i] -= 2.0 * hi;
            let um = project(&kk, &p).unwrap().uv;
            for r in 0..2 {
                let fd = (up[r] - um[r]) / (2.0 * hi);
                assert!(
                    (fd - pr.d_intrinsics[i][r]).abs() < 1e-5 * (1.0 + fd.abs()),
                    "{} row {r}: {fd} vs {}",
                    INTRINSICS[i],
                    pr.d_intrinsics[i][r]
                );
            }
        }
        assert!(project(&k, &Vector3::new(0.0, 0.0, -1.0)).is_none());
    }
}
