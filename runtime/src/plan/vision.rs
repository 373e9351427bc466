//! Planning a vision experiment: the configurations to take images from.
//! A candidate is a configuration in which the camera sees the whole
//! target: every point in front of it and inside the image, the target at
//! most [`MAX_VIEW_ANGLE`] from facing it. Candidates are reached from
//! random configurations by turning the target to face the fixed camera
//! (or the camera on the robot to look at the target) and solving the
//! inverse kinematics there. A candidate's block is its image's
//! information on the robot, camera and target unknowns, from the vision
//! problem's own Jacobian (`methods::vision::VisionProblem`), compressed to
//! its rank (at most 14 for a board: its pose relative to the camera and
//! the intrinsics), so that an image of 48 corners costs the exchange what
//! 14 rows do (`docs/methods.md`, "Planning").

use nalgebra::{DMatrix, Vector3};
use rand::SeedableRng;

use super::{
    HELD, Plan, PlanError, PlanOptions, admissible, draw_restricted, exchange, held_out_information,
    identifiable_blocks, margin_limits, near, tilted, within,
};
use crate::camera::project;
use crate::methods::vision::{Mounting, Setup, VisionData, VisionProblem};
use crate::pose::{Pose, frame_z};
use crate::robot::Robot;
use crate::solve::Problem;

/// The largest angle between the target's normal and the line of sight
/// from it to the camera at which a plan counts the target as seen (60
/// degrees: a board seen flatter loses its corners' precision).
pub const MAX_VIEW_ANGLE: f64 = std::f64::consts::FRAC_PI_3;

/// Inverse kinematics of a candidate: it starts next to its goal.
const IK: crate::ik::Options = crate::ik::Options {
    max_iterations: 25,
    position_tolerance: 1e-3,
    orientation_tolerance: 0.01,
    damping: 1e-3,
    max_step: 0.3,
};

/// A plan of `n` images of `setup`'s target with pixel noise `noise_px`
/// (standard deviation): candidates as the module says, `opts.candidates`
/// of them (fewer where the robot cannot reach more within
/// `100 opts.candidates` tries), chosen by `opts.criterion` as
/// [`super::plan`] chooses configurations. The accuracy is the calibrated
/// tool point's (a camera on the robot: the camera; a fixed camera: the
/// tool frame the target hangs from) over random configurations within the
/// limits (and `opts.workspace`). The setup needs the intrinsics (a
/// guess), a board seen by a camera on the robot its pose guess, and a
/// fixed camera is where the robot file's base puts it (`camera_T_0`).
pub fn plan_vision<R: Robot>(
    robot: &R,
    n: usize,
    setup: &Setup,
    noise_px: f64,
    opts: &PlanOptions,
) -> Result<Plan, PlanError> {
    let model = robot.model();
    let k = setup.intrinsics.ok_or_else(|| {
        PlanError("a vision plan needs the camera's intrinsics: give a guess (intrinsics: in the setup)".into())
    })?;
    if !(noise_px.is_finite() && noise_px > 0.0) {
        return Err(PlanError(format!("the pixel noise must be positive, not {noise_px}")));
    }
    let board = match (setup.board_unknowns(), &setup.board) {
        (true, Some(b)) => Some(b.pose.ok_or_else(|| {
            PlanError(
                "a camera on the robot plans its views of the board where the board is: give its pose guess (board: pose: in the setup)"
                    .into(),
            )
        })?),
        _ => None,
    };
    if setup.mounting == Mounting::Fixed && model.base.values == [0.0; 6] {
        return Err(PlanError(
            "a fixed camera's plan needs where the camera is: the robot file's base is the robot's base seen from the camera (camera_T_0), and it is the identity"
                .into(),
        ));
    }
    let limits = margin_limits(model, opts.margin)?;
    // A board on the flange hangs from the tool frame: the setup's guess of
    // its pose there, where it gives one, as the calibration starts from it.
    let xi = match (&setup.board, setup.mounting) {
        (Some(crate::methods::vision::Board { pose: Some(v) }), Mounting::Fixed) => {
            let mut m = model.clone();
            crate::frames::set_pose(&mut m, crate::model::FrameRef::Tool, &crate::pose::pose_of_vector(v));
            m.xi()
        }
        _ => model.xi(),
    };
    let p = xi.len();
    let prep = robot.prepare(&xi);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let points = setup.target_points();
    let normal = setup.target_normal();
    let centre = points.iter().sum::<Vector3<f64>>() / points.len().max(1) as f64;
    let cos_max = MAX_VIEW_ANGLE.cos();
    let in_view = |pc: &Vector3<f64>| project(&k, pc).is_some_and(|pr| setup.in_image(&pr.uv));
    let sees_all = |pose: &Pose| {
        points.iter().all(|x| {
            let (pc, c) = setup.view(pose, x, &normal);
            c >= cos_max && in_view(&pc)
        })
    };
    // A candidate from a random configuration, or none where the turn
    // cannot be made or the target is not seen whole.
    let candidate = |prep: &R::Prepared, rng: &mut rand_chacha::ChaCha8Rng| -> Option<Vec<f64>> {
        let q0 = super::draw_within(&limits, rng);
        let at = robot.pose(prep, &q0);
        let roll = rand::Rng::random_range(rng, 0.0..std::f64::consts::TAU);
        let goal = match setup.mounting {
            // The target's centre where it is, turned to face the camera.
            Mounting::Fixed => {
                let c = at.transform_point(&centre);
                if !in_view(&c) {
                    return None;
                }
                let rot = frame_z(Vector3::zeros(), tilted(-c.normalize(), MAX_VIEW_ANGLE, rng), roll).rot;
                Pose::from_parts(rot, c - rot * centre)
            }
            // The camera where it is, looking at the target.
            Mounting::OnRobot => {
                let to = centre - at.pos;
                if normal.dot(&-to) < cos_max * to.norm() {
                    return None;
                }
                frame_z(at.pos, tilted(to.normalize(), 0.1, rng), roll)
            }
        };
        let q = crate::ik::solve(robot, prep, &goal, &q0, crate::ik::Target::Pose, &IK).ok()?;
        (within(&limits, &q) && admissible(robot, prep, opts, &q) && sees_all(&robot.pose(prep, &q))).then_some(q)
    };
    // On two threads, each from its own stream of the seed (the same
    // candidates on any machine), half of the candidates and of the tries each.
    let wanted = opts.candidates.max(1);
    let tries = 100 * wanted;
    let search = |stream: u64, count: usize| {
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
        r.set_stream(stream + 1);
        let prep = robot.prepare(&xi);
        let mut found = Vec::with_capacity(count);
        for _ in 0..tries / 2 {
            if found.len() == count {
                break;
            }
            found.extend(candidate(&prep, &mut r));
        }
        found
    };
    let (mut cands, other) = std::thread::scope(|sc| {
        let t = sc.spawn(|| search(1, wanted - wanted / 2));
        (search(0, wanted / 2), t.join().expect("a planning thread panicked"))
    });
    cands.extend(other);
    if cands.len() < n {
        return Err(PlanError(format!(
            "only {} configurations of {} tried see the whole target ({} points in the image, at most {} degrees from facing the camera); {n} images were asked for",
            cands.len(),
            tries,
            points.len(),
            MAX_VIEW_ANGLE.to_degrees()
        )));
    }
    // Each candidate's image: every point observed.
    let u = crate::methods::vision::unknowns(model, &xi, setup, k, board, cands.len(), Vec::new());
    let data = VisionData {
        q: cands.clone(),
        labels: (1..=cands.len()).map(|i| i.to_string()).collect(),
        obs: (0..cands.len())
            .flat_map(|i| (0..points.len()).map(move |j| (i, j, [0.0; 2], 0)))
            .collect(),
    };
    let per = points.len();
    // Each image's information, compressed to its rank.
    let factors_of = |data: &VisionData| -> Vec<DMatrix<f64>> {
        let problem = VisionProblem {
            robot,
            data,
            mounting: setup.mounting,
            active: u.candidates.clone(),
            full: u.start.clone(),
            sigma: noise_px,
            board_pose: setup.board_unknowns(),
        };
        let na = problem.n_unknowns();
        let mut rows = DMatrix::zeros(2 * per, na);
        let mut factors = Vec::with_capacity(data.q.len());
        problem.linearize(&problem.x0(), 0..data.obs.len(), &mut |b, _, j| {
            let r = 2 * (b % per);
            for c in 0..na {
                rows[(r, c)] = j[c];
                rows[(r + 1, c)] = j[na + c];
            }
            if b % per == per - 1 {
                factors.push(low_rank_factor(&rows.tr_mul(&rows)));
            }
        });
        factors
    };
    let factors = factors_of(&data);
    let na = factors.first().map_or(0, |f| f.ncols());
    let k_rows = factors.iter().map(|f| f.nrows()).max().unwrap_or(0).max(1);
    let padded = |f: &DMatrix<f64>| {
        let mut b = DMatrix::zeros(k_rows, na);
        b.rows_mut(0, f.nrows()).copy_from(f);
        b
    };
    let blocks: Vec<DMatrix<f64>> = factors.iter().map(padded).collect();
    let (kept, blocks) = identifiable_blocks(&blocks, &u.candidates_typical_errors())?;
    let pk = kept.len();
    // A: the mean of J_pos^T J_pos of the tool point over held-out
    // configurations, on the robot's unknowns (the camera's and target's
    // do not move it).
    let held = draw_restricted(robot, &prep, &limits, opts, HELD, &mut rng)?;
    let param = |c: usize| Some(u.candidates[kept[c]]).filter(|&x| x < p);
    let a = held_out_information(robot, &prep, &held, &param, pk);
    let near_candidates = |i: usize, j: usize| near(&cands[i], &cands[j]);
    // A moved image is taken where a candidate could be: within the limits
    // less the margin, the box and the sight, the whole target seen; its
    // block of no more rows than the candidates'.
    let block = |q: &[f64]| -> Option<DMatrix<f64>> {
        let allowed = within(&limits, q) && admissible(robot, &prep, opts, q) && sees_all(&robot.pose(&prep, q));
        if !allowed {
            return None;
        }
        let one = VisionData {
            q: vec![q.to_vec()],
            labels: vec!["1".to_string()],
            obs: (0..per).map(|j| (0, j, [0.0; 2], 0)).collect(),
        };
        let f = factors_of(&one).pop()?;
        (f.nrows() <= k_rows).then(|| {
            let b = padded(&f);
            DMatrix::from_fn(k_rows, kept.len(), |r, c| b[(r, kept[c])])
        })
    };
    let d = exchange::design(
        &exchange::Candidates {
            blocks,
            a,
            near: &near_candidates,
            prior: exchange::Prior::PerUnknown,
            refine: opts.refine.then_some(exchange::Refine {
                configs: &cands,
                block: &block,
                near: &near,
            }),
            bound: opts.bound,
        },
        n,
        opts.criterion,
        &mut rng,
    );
    Ok(d.into_plan(&cands, kept.iter().map(|&c| u.names[u.candidates[c]].clone()).collect()))
}

/// `L` (r x n, r the numerical rank) with `L^T L = m` for a positive
/// semi-definite `m`: Cholesky with diagonal pivoting on `m` scaled to a
/// unit diagonal (so that unknowns of any unit count alike), stopped where
/// what is left is round-off.
fn low_rank_factor(m: &DMatrix<f64>) -> DMatrix<f64> {
    let n = m.nrows();
    let scale: Vec<f64> = (0..n).map(|i| m[(i, i)].max(0.0).sqrt()).collect();
    let mut s = DMatrix::from_fn(n, n, |i, j| {
        if scale[i] > 0.0 && scale[j] > 0.0 {
            m[(i, j)] / (scale[i] * scale[j])
        } else {
            0.0
        }
    });
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut used = vec![false; n];
    while let Some((piv, d)) = (0..n)
        .filter(|&i| !used[i])
        .map(|i| (i, s[(i, i)]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|&(_, d)| d > 1e-12)
    {
        used[piv] = true;
        let root = d.sqrt();
        let row: Vec<f64> = (0..n)
            .map(|j| if used[j] && j != piv { 0.0 } else { s[(piv, j)] / root })
            .collect();
        for i in 0..n {
            for j in 0..n {
                s[(i, j)] -= row[i] * row[j];
            }
        }
        rows.push(row);
    }
    DMatrix::from_fn(rows.len(), n, |r, c| rows[r][c] * scale[c])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_low_rank_factor_reproduces_the_matrix_at_its_rank() {
        // Rank 3 in 6 unknowns of very different scales (an identity in
        // the first three columns).
        let b = DMatrix::from_fn(3, 6, |r, c| {
            let v = if c < 3 {
                f64::from(u8::from(r == c))
            } else {
                ((r + 2 * c) as f64).sin()
            };
            v * 10f64.powi(c as i32 - 2)
        });
        let m = b.tr_mul(&b);
        let l = low_rank_factor(&m);
        assert_eq!(l.nrows(), 3);
        let back = l.tr_mul(&l);
        for i in 0..6 {
            for j in 0..6 {
                let tol = 1e-9 * (m[(i, i)] * m[(j, j)]).sqrt();
                assert!(
                    (back[(i, j)] - m[(i, j)]).abs() <= tol,
                    "{i} {j}: {} {}",
                    back[(i, j)],
                    m[(i, j)]
                );
            }
        }
        // Full rank stays full rank.
        let full = DMatrix::<f64>::identity(4, 4) * 3.0;
        assert_eq!(low_rank_factor(&full).nrows(), 4);
    }
}
