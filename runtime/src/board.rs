//! A calibration board: rigid points of known geometry in the board's own
//! frame, and the board's pose in the camera from one image: a homography
//! for a flat board (checkerboard, ChArUco, circle grid), the direct linear
//! transform for a solid one. These poses start the vision bundle
//! (`docs/methods.md`, vision with a board); the bundle on pixels is what
//! estimates.

use nalgebra::{DMatrix, Matrix3, Vector3};

use crate::pose::Pose;

/// The points of a `cols` x `rows` grid with `spacing` between neighbours,
/// OpenCV's order: point 1 at the origin, x along a row, y across rows,
/// the board in its z = 0 plane.
pub fn grid(cols: usize, rows: usize, spacing: f64) -> Vec<Vector3<f64>> {
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| Vector3::new(c as f64 * spacing, r as f64 * spacing, 0.0)))
        .collect()
}

/// The board's shape, as far as a pose from one image is concerned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// Every point in one plane: `plane_T_board` maps the board's points
    /// into a frame where that plane is z = 0.
    Flat(Pose),
    /// Points spread in three dimensions.
    Solid,
}

/// Relative flatness below which a board counts as flat (smallest over
/// largest spread of its points).
const FLAT: f64 = 1e-6;

/// The shape of a board, or why its points cannot define a pose: fewer
/// than 4 points, or all of them on one line.
pub fn shape(points: &[Vector3<f64>]) -> Result<Shape, String> {
    if points.len() < 4 {
        return Err(format!(
            "a board needs at least 4 points to define its pose, found {}",
            points.len()
        ));
    }
    let c = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
    let spread = points
        .iter()
        .fold(Matrix3::zeros(), |m, p| m + (p - c) * (p - c).transpose());
    let eig = spread.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let s: Vec<f64> = order.iter().map(|&k| eig.eigenvalues[k].max(0.0).sqrt()).collect();
    if s[0] <= 0.0 || s[1] < 1e-6 * s[0] {
        return Err("the board's points are all on one line: they do not define a pose".into());
    }
    if s[2] > FLAT * s[0] {
        return Ok(Shape::Solid);
    }
    let (e0, e1) = (
        eig.eigenvectors.column(order[0]).into_owned(),
        eig.eigenvectors.column(order[1]).into_owned(),
    );
    let rot = Matrix3::from_columns(&[e0, e1, e0.cross(&e1)]);
    // plane_T_board: p_plane = rot^T (p - c).
    Ok(Shape::Flat(Pose::from_parts(rot.transpose(), -(rot.transpose() * c))))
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

/// The unit vector `x` minimising `|A x|` (the right singular vector of the
/// smallest singular value), where it is unique: `None` when the second
/// smallest singular value does not stand clear of it (a null space of
/// more than one dimension: the equations do not determine `x`).
fn null_vector(a: DMatrix<f64>) -> Option<Vec<f64>> {
    let svd = a.svd(false, true);
    let vt = svd.v_t?;
    let mut sv: Vec<(usize, f64)> = svd.singular_values.iter().copied().enumerate().collect();
    sv.sort_by(|x, y| x.1.total_cmp(&y.1));
    let largest = sv.last()?.1;
    if sv.len() < 2 || sv[1].1 < 1e-9 * largest {
        return None;
    }
    Some(vt.row(sv[0].0).iter().copied().collect())
}

/// The homography `H` (up to scale) with `H (x, y, 1) ~ (u, v, 1)` by the
/// Hartley-normalised direct linear transform; `None` when the points do
/// not determine one (fewer than 4, or 3 of them on a line).
pub fn homography(from: &[(f64, f64)], to: &[(f64, f64)]) -> Option<Matrix3<f64>> {
    let n = from.len();
    if n < 4 || to.len() != n {
        return None;
    }
    let normaliser = |pts: &[(f64, f64)]| {
        let (mx, my) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (mx, my) = (mx / n as f64, my / n as f64);
        let d = pts.iter().map(|p| (p.0 - mx).hypot(p.1 - my)).sum::<f64>() / n as f64;
        let s = if d > 0.0 { std::f64::consts::SQRT_2 / d } else { 1.0 };
        Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
    };
    let (ta, tb) = (normaliser(from), normaliser(to));
    // At least 9 rows so that the thin SVD keeps the null vector.
    let mut a = DMatrix::zeros((2 * n).max(9), 9);
    for (i, (p, q)) in from.iter().zip(to).enumerate() {
        let p = ta * Vector3::new(p.0, p.1, 1.0);
        let q = tb * Vector3::new(q.0, q.1, 1.0);
        let (x, y, u, v) = (p.x / p.z, p.y / p.z, q.x / q.z, q.y / q.z);
        let r = [
            [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u],
            [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v],
        ];
        for (k, row) in r.iter().enumerate() {
            for (j, val) in row.iter().enumerate() {
                a[(2 * i + k, j)] = *val;
            }
        }
    }
    let h = null_vector(a)?;
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let h = tb.try_inverse()? * hn * ta;
    // A view along the board's plane maps it onto a line: a singular H.
    let scale = h.norm();
    (h.iter().all(|v| v.is_finite()) && h.determinant().abs() > 1e-12 * scale * scale * scale).then_some(h)
}

/// The nearest rotation to `m` (polar decomposition through the SVD).
pub fn nearest_rotation(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let svd = m.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let d = (u * vt).determinant().signum();
    Some(u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt)
}

/// `camera_T_board` from normalised image coordinates (`(u - cx) / fx`,
/// `(v - cy) / fy`) of the board's `points`; `None` for a degenerate view
/// (too few points, points on a line, a homography without a pose, the
/// board behind the camera).
pub fn pose_in_camera(shape: Shape, points: &[Vector3<f64>], xy: &[(f64, f64)]) -> Option<Pose> {
    match shape {
        Shape::Solid => dlt_pose(points, xy),
        Shape::Flat(plane) => {
            let ab: Vec<(f64, f64)> = points
                .iter()
                .map(|p| {
                    let q = plane.transform_point(p);
                    (q.x, q.y)
                })
                .collect();
            let h = homography(&ab, xy)?;
            // H ~ [r1 r2 t]: the scale makes r1 and r2 unit vectors on
            // average, its sign puts the board in front of the camera.
            let (h1, h2, h3) = (h.column(0), h.column(1), h.column(2));
            let mut l = 2.0 / (h1.norm() + h2.norm());
            if !l.is_finite() {
                return None;
            }
            if h3.z * l < 0.0 {
                l = -l;
            }
            let (r1, r2) = (h1 * l, h2 * l);
            // Noise bends r1 and r2 a little; far from orthonormal is no pose.
            if r1.dot(&r2).abs() > 0.3 || !(0.5..2.0).contains(&(r1.norm() / r2.norm())) {
                return None;
            }
            let rot = nearest_rotation(&Matrix3::from_columns(&[r1, r2, r1.cross(&r2)]))?;
            let t = h3 * l;
            if t.z <= 0.0 {
                return None;
            }
            Some(Pose::from_parts(rot, t).compose(&plane))
        }
    }
}

/// Focal lengths and principal point `[fx, fy, cx, cy]` from the
/// homographies (board plane to pixels) of three or more views of a flat
/// board, by Zhang's closed form with zero skew: each view gives two linear
/// equations on `B = K^-T K^-1`. Pixels are centred on the image and scaled
/// by its size first, so that the equations are balanced. `None` when the
/// views do not determine the camera (fewer than three, or all parallel).
pub fn zhang(homographies: &[Matrix3<f64>], image: (f64, f64)) -> Option<[f64; 4]> {
    if homographies.len() < 3 {
        return None;
    }
    let s = 2.0 / (image.0 + image.1);
    let n = Matrix3::new(s, 0.0, -s * image.0 / 2.0, 0.0, s, -s * image.1 / 2.0, 0.0, 0.0, 1.0);
    let v = |h: &Matrix3<f64>, i: usize, j: usize| {
        [
            h[(0, i)] * h[(0, j)],
            h[(0, i)] * h[(1, j)] + h[(1, i)] * h[(0, j)],
            h[(1, i)] * h[(1, j)],
            h[(2, i)] * h[(0, j)] + h[(0, i)] * h[(2, j)],
            h[(2, i)] * h[(1, j)] + h[(1, i)] * h[(2, j)],
            h[(2, i)] * h[(2, j)],
        ]
    };
    let mut a = DMatrix::zeros(2 * homographies.len() + 1, 6);
    for (k, h) in homographies.iter().enumerate() {
        let h = n * h;
        let h = h / h.norm();
        let (v12, v11, v22) = (v(&h, 0, 1), v(&h, 0, 0), v(&h, 1, 1));
        for c in 0..6 {
            a[(2 * k, c)] = v12[c];
            a[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    // Zero skew: b12 = 0, as one more equation.
    a[(2 * homographies.len(), 1)] = 1.0;
    let b = null_vector(a)?;
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha = (lambda / b11).sqrt();
    let beta = (lambda * b11 / den).sqrt();
    let gamma = -b12 * alpha * alpha * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha * alpha / lambda;
    // Back to pixels: K = N^-1 K'.
    let k = [alpha / s, beta / s, u0 / s + image.0 / 2.0, v0 / s + image.1 / 2.0];
    k.iter().all(|x| x.is_finite() && *x > 0.0).then_some(k)
}

/// The camera alone against the board: intrinsics `[fx fy cx cy k1 k2 p1
/// p2]` and each view's `camera_T_board` as `[t | w]` (translation,
/// rotation vector), refined on the pixels, without the robot. Residuals
/// `uv - project(R(w) x + t)`, pixel units.
struct Views<'a> {
    points: &'a [Vector3<f64>],
    /// (view, point, pixel) of each observation.
    obs: &'a [(usize, usize, [f64; 2])],
    views: usize,
    /// Held intrinsics (then only the poses are unknown).
    held: Option<[f64; 8]>,
}

impl Views<'_> {
    /// Where the poses start in the unknowns.
    fn offset(&self) -> usize {
        if self.held.is_some() { 0 } else { 8 }
    }

    fn project(&self, x: &[f64], o: &(usize, usize, [f64; 2])) -> Option<(Vector3<f64>, crate::camera::Projection)> {
        let k: [f64; 8] = self.held.unwrap_or_else(|| std::array::from_fn(|i| x[i]));
        let at = self.offset() + 6 * o.0;
        let v = &x[at..at + 6];
        let w = Vector3::new(v[3], v[4], v[5]);
        let pc = crate::pose::exp_so3(&w) * self.points[o.1] + Vector3::new(v[0], v[1], v[2]);
        crate::camera::project(&k, &pc).map(|p| (w, p))
    }
}

impl crate::solve::Problem for Views<'_> {
    fn n_blocks(&self) -> usize {
        self.obs.len()
    }
    fn block_rows(&self) -> usize {
        2
    }
    fn n_unknowns(&self) -> usize {
        self.offset() + 6 * self.views
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        for (i, o) in self.obs.iter().enumerate() {
            let (a, b) = match self.project(x, o) {
                Some((_, p)) => (o.2[0] - p.uv[0], o.2[1] - p.uv[1]),
                None => (1e6, 1e6),
            };
            r[2 * i] = a;
            r[2 * i + 1] = b;
        }
    }
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut crate::solve::BlockVisitor<'_>) {
        let n = self.n_unknowns();
        let mut j = vec![0.0; 2 * n];
        for b in blocks {
            let o = &self.obs[b];
            j.iter_mut().for_each(|v| *v = 0.0);
            let Some((w, p)) = self.project(x, o) else {
                visit(b, &[1e6, 1e6], &j);
                continue;
            };
            if self.held.is_none() {
                for (c, d) in p.d_intrinsics.iter().enumerate() {
                    j[c] = -d[0];
                    j[n + c] = -d[1];
                }
            }
            // d pc / dt = I, d pc / dw = -R [x]x J_r(w).
            let r = crate::pose::exp_so3(&w);
            let dw = -(r * crate::pose::skew(&self.points[o.1]) * crate::pose::right_jacobian(&w));
            let base = self.offset() + 6 * o.0;
            for a in 0..3 {
                for row in 0..2 {
                    j[row * n + base + a] = -p.d_point[(row, a)];
                    j[row * n + base + 3 + a] = -(p.d_point.row(row) * dw.column(a))[0];
                }
            }
            visit(b, &[o.2[0] - p.uv[0], o.2[1] - p.uv[1]], &j);
        }
    }
}

/// Intrinsics (with distortion) and each view's `camera_T_board` refined
/// on the pixels from a closed-form start, the camera alone (the standard
/// camera calibration): closed forms ignore distortion, and a barrel of
/// k1 = -0.1 biases Zhang's focal length by several percent and each
/// view's depth with it. `obs` are (view, point, pixel); with
/// `intrinsics_held` only the poses move. `None` when the refinement does
/// not lower the reprojection error (the start is kept).
pub fn refine_views(
    points: &[Vector3<f64>],
    obs: &[(usize, usize, [f64; 2])],
    k0: [f64; 8],
    poses: &[Pose],
    intrinsics_held: bool,
) -> Option<([f64; 8], Vec<Pose>)> {
    use crate::solve::Problem;
    let problem = Views {
        points,
        obs,
        views: poses.len(),
        held: intrinsics_held.then_some(k0),
    };
    let x0: Vec<f64> = k0
        .into_iter()
        .filter(|_| !intrinsics_held)
        .chain(poses.iter().flat_map(crate::pose::vector_of_pose))
        .collect();
    let sol = crate::solve::levenberg_marquardt(&problem, &x0, crate::solve::Loss::Squared, &Default::default());
    let mut r = vec![0.0; problem.n_residuals()];
    problem.residuals(&sol.x, &mut r);
    if !(sol.x.iter().all(|v| v.is_finite()) && sol.cost < sol.initial_cost) || r.iter().any(|v| v.abs() >= 1e6) {
        return None;
    }
    let k = problem.held.unwrap_or_else(|| std::array::from_fn(|i| sol.x[i]));
    let at = problem.offset();
    let poses = (0..poses.len())
        .map(|v| crate::pose::pose_of_vector(&std::array::from_fn(|i| sol.x[at + 6 * v + i])))
        .collect();
    Some((k, poses))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_is_in_opencv_order() {
        let g = grid(3, 2, 0.5);
        assert_eq!(g.len(), 6);
        assert_eq!(g[1], Vector3::new(0.5, 0.0, 0.0));
        assert_eq!(g[3], Vector3::new(0.0, 0.5, 0.0));
    }

    #[test]
    fn a_flat_board_seen_without_noise_gives_its_pose_back() {
        // A tilted 9 x 6 board whose own frame is not its plane's (offset
        // and turned), seen from 0.6 m.
        let tilt = Pose::from_parts(
            crate::pose::exp_so3(&Vector3::new(0.2, -0.3, 0.1)),
            Vector3::new(0.01, 0.02, 0.03),
        );
        let pts: Vec<Vector3<f64>> = grid(9, 6, 0.025).iter().map(|p| tilt.transform_point(p)).collect();
        let truth = Pose::from_parts(
            crate::pose::exp_so3(&Vector3::new(2.9, 0.3, -0.2)),
            Vector3::new(-0.1, 0.05, 0.6),
        );
        let xy: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| {
                let c = truth.transform_point(p);
                (c.x / c.z, c.y / c.z)
            })
            .collect();
        let Shape::Flat(plane) = shape(&pts).unwrap() else {
            panic!("a flat board")
        };
        let got = pose_in_camera(Shape::Flat(plane), &pts, &xy).expect("a pose");
        assert!((got.pos - truth.pos).norm() < 1e-9, "{} against {}", got.pos, truth.pos);
        assert!((got.rot - truth.rot).norm() < 1e-9);
    }

    #[test]
    fn zhang_recovers_the_camera_from_exact_views() {
        let k = [1100.0, 1050.0, 650.0, 500.0];
        let board = grid(9, 6, 0.025);
        let hs: Vec<Matrix3<f64>> = [[0.3, 0.1, 0.0], [-0.2, 0.3, 0.5], [0.1, -0.35, -0.3], [0.25, 0.25, 1.0]]
            .iter()
            .map(|w| {
                let cam = Pose::from_parts(crate::pose::exp_so3(&Vector3::from(*w)), Vector3::new(-0.1, -0.07, 0.5));
                let from: Vec<(f64, f64)> = board.iter().map(|p| (p.x, p.y)).collect();
                let to: Vec<(f64, f64)> = board
                    .iter()
                    .map(|p| {
                        let c = cam.transform_point(p);
                        (k[0] * c.x / c.z + k[2], k[1] * c.y / c.z + k[3])
                    })
                    .collect();
                homography(&from, &to).expect("a view")
            })
            .collect();
        let got = zhang(&hs, (1280.0, 1024.0)).expect("determined");
        for (g, t) in got.iter().zip(k) {
            assert!((g - t).abs() < 1e-6 * t, "{got:?} against {k:?}");
        }
        assert!(zhang(&hs[..2], (1280.0, 1024.0)).is_none());
    }

    #[test]
    fn degenerate_boards_are_named() {
        let line: Vec<Vector3<f64>> = (0..5).map(|k| Vector3::new(k as f64, 2.0 * k as f64, 0.0)).collect();
        assert!(shape(&line).unwrap_err().contains("one line"));
        assert!(shape(&line[..3]).unwrap_err().contains("at least 4"));
        let solid = vec![
            Vector3::zeros(),
            Vector3::x(),
            Vector3::y(),
            Vector3::z(),
            Vector3::new(1.0, 1.0, 1.0),
            Vector3::new(0.5, 0.2, 0.9),
        ];
        assert_eq!(shape(&solid).unwrap(), Shape::Solid);
    }

    #[test]
    fn a_view_along_the_board_has_no_homography() {
        // All image points on one line: the board seen edge-on.
        let from: Vec<(f64, f64)> = grid(3, 3, 1.0).iter().map(|p| (p.x, p.y)).collect();
        let to: Vec<(f64, f64)> = from.iter().map(|p| (p.0 + p.1, 0.0)).collect();
        assert!(homography(&from, &to).is_none());
    }
}
