//! Closed-form hand-eye calibration: the rigid transform `X` with
//! `A_k X = X B_k` for pairs of relative motions (`docs/methods.md`,
//! vision with a board). It starts the vision bundle when the camera's
//! mount (or the board's place on the flange) is unknown; the bundle on
//! pixels is what estimates.
//!
//! Park and Martin's least squares: the rotation aligns the rotation
//! vectors of the motions (`alpha_k = R_X beta_k`, solved as an orthogonal
//! Procrustes problem), then the translation solves `(R_A - I) t_X = R_X
//! t_B - t_A` stacked over all pairs. Every pair of poses is used, so the
//! result does not depend on the order of the samples.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::board::nearest_rotation;
use crate::pose::{Pose, log_so3};

/// Motions turning less than this (rad) carry no rotation axis.
const MIN_TURN: f64 = 1e-3;

/// `X` with `A_k X = X B_k`, from the motion pairs `(A_k, B_k)`; `None`
/// when the motions do not determine it (fewer than two rotation axes
/// that are not parallel).
pub fn solve_ax_xb(pairs: &[(Pose, Pose)]) -> Option<Pose> {
    let mut s = Matrix3::zeros();
    let mut axes = Vec::new();
    for (a, b) in pairs {
        let (alpha, beta) = (log_so3(&a.rot), log_so3(&b.rot));
        if alpha.norm() < MIN_TURN || beta.norm() < MIN_TURN {
            continue;
        }
        s += alpha * beta.transpose();
        axes.push(alpha.normalize());
    }
    // Two non-parallel axes fix the rotation.
    let spread = axes.iter().fold(Matrix3::zeros(), |m, v| m + v * v.transpose());
    let mut ev: Vec<f64> = spread.symmetric_eigen().eigenvalues.iter().copied().collect();
    ev.sort_by(f64::total_cmp);
    if axes.len() < 2 || ev[1] < 1e-6 * ev[2] {
        return None;
    }
    // max sum alpha . R beta = tr(R S^T): R is the rotation nearest S.
    let r = nearest_rotation(&s)?;
    let n = pairs.len();
    let mut m = DMatrix::zeros(3 * n, 3);
    let mut rhs = DVector::zeros(3 * n);
    for (k, (a, b)) in pairs.iter().enumerate() {
        let lhs = a.rot - Matrix3::identity();
        let v = r * b.pos - a.pos;
        for i in 0..3 {
            for j in 0..3 {
                m[(3 * k + i, j)] = lhs[(i, j)];
            }
            rhs[3 * k + i] = v[i];
        }
    }
    let t = m.svd(true, true).solve(&rhs, 1e-12).ok()?;
    let pos = Vector3::new(t[0], t[1], t[2]);
    pos.iter().all(|v| v.is_finite()).then(|| Pose::from_parts(r, pos))
}

/// The mean of rigid transforms: the rotation nearest the mean rotation
/// matrix (chordal mean) and the mean translation.
pub fn mean(poses: &[Pose]) -> Option<Pose> {
    if poses.is_empty() {
        return None;
    }
    let n = poses.len() as f64;
    let r = poses.iter().fold(Matrix3::zeros(), |m, p| m + p.rot) / n;
    let t = poses.iter().map(|p| p.pos).sum::<Vector3<f64>>() / n;
    Some(Pose::from_parts(nearest_rotation(&r)?, t))
}

/// Every pair `(i, j)`, `i < j`, of `n` samples, at most `max` of them
/// (spread evenly over the list when there are more).
pub fn pairs(n: usize, max: usize) -> Vec<(usize, usize)> {
    let all: Vec<(usize, usize)> = (0..n).flat_map(|i| (i + 1..n).map(move |j| (i, j))).collect();
    if all.len() <= max {
        return all;
    }
    let step = all.len() as f64 / max as f64;
    (0..max).map(|k| all[(k as f64 * step) as usize]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pose::exp_so3;

    fn pose(w: [f64; 3], t: [f64; 3]) -> Pose {
        Pose::from_parts(exp_so3(&Vector3::from(w)), Vector3::from(t))
    }

    #[test]
    fn recovers_the_transform_from_exact_motions() {
        let x = pose([0.3, -1.2, 2.0], [0.05, -0.02, 0.11]);
        let motions = [
            pose([0.5, 0.1, 0.0], [0.1, 0.2, 0.3]),
            pose([0.0, -0.4, 0.3], [-0.2, 0.0, 0.1]),
            pose([0.2, 0.2, -0.6], [0.0, 0.3, -0.1]),
        ];
        let pairs: Vec<(Pose, Pose)> = motions
            .iter()
            .map(|a| (*a, x.inverse().compose(a).compose(&x)))
            .collect();
        let got = solve_ax_xb(&pairs).expect("determined");
        assert!((got.rot - x.rot).norm() < 1e-12);
        assert!((got.pos - x.pos).norm() < 1e-12);
    }

    #[test]
    fn motions_about_one_axis_do_not_determine_it() {
        let x = pose([0.3, -1.2, 2.0], [0.05, -0.02, 0.11]);
        let pairs: Vec<(Pose, Pose)> = [0.3, 0.7, -0.5]
            .iter()
            .map(|&a| {
                let m = pose([0.0, 0.0, a], [0.0, 0.0, 0.1]);
                (m, x.inverse().compose(&m).compose(&x))
            })
            .collect();
        assert!(solve_ax_xb(&pairs).is_none());
    }

    #[test]
    fn pairs_are_capped_evenly() {
        assert_eq!(pairs(4, 100).len(), 6);
        let p = pairs(100, 50);
        assert_eq!(p.len(), 50);
        assert!(p.windows(2).all(|w| w[0] < w[1]));
    }
}
