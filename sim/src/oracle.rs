//! How a simulated calibration is judged against its truth: the truth in
//! the form the data can see (the same fit on noise-free data of the same
//! configurations: what the estimate aims at), z-scores and the chi-square
//! of the reported covariance, position errors on held-out configurations.

use etalon::calibrate::Calibration;
use etalon::methods::classical::{self, ClassicalFit};
use etalon::methods::constrained::ConstrainedFit;
use etalon::methods::vision::{self, VisionFit};
use etalon::model::Model;
use etalon::{Chain, Robot};

use crate as simulate;

/// Position RMS and max of `robot` at `xi` in `configs` against the true
/// positions there.
pub fn position_errors(
    robot: &Chain,
    xi: &[f64],
    configs: &[Vec<f64>],
    truth: &[etalon::nalgebra::Vector3<f64>],
) -> (f64, f64) {
    let prep = robot.prepare(xi);
    let e: Vec<f64> = configs
        .iter()
        .zip(truth)
        .map(|(q, t)| (robot.pose(&prep, q).pos - t).norm())
        .collect();
    let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
    (rms, e.iter().cloned().fold(0.0, f64::max))
}

/// `(name, (estimate - truth) / std)` of the unknowns `ks` that have a std.
pub fn z_scores(
    names: &[String],
    estimate: &[f64],
    truth: &[f64],
    std: &[Option<f64>],
    ks: impl IntoIterator<Item = usize>,
) -> Vec<(String, f64)> {
    ks.into_iter()
        .filter_map(|k| std[k].map(|sd| (names[k].clone(), (estimate[k] - truth[k]) / sd)))
        .collect()
}

/// `(d^2, unknowns)`: the squared Mahalanobis distance of `estimate` from
/// `truth` over the entries `cov` covers, chi-square with `unknowns`
/// degrees of freedom when the covariance is right.
pub fn chi_square(cov: &etalon::solve::Covariance, estimate: &[f64], truth: &[f64]) -> Option<(f64, usize)> {
    let delta: Vec<f64> = estimate.iter().zip(truth).map(|(a, b)| a - b).collect();
    Some((cov.mahalanobis_sq(&delta)?, cov.index.len()))
}

/// The truth in the unknowns a grouped calibration identifies: the same
/// fit (same unknowns, dropped parameters held where the estimate holds
/// them, same weights) on noise-free data of the same configurations, moved
/// by inverse kinematics on the true robot onto the true seats (ball
/// centres, planes; for the same pose the first member's pose). Exact
/// also where a dropped parameter is absorbed other than as a sum (a tool
/// tilt becomes a joint offset through the stylus' lever), which a
/// first-order mapping gets wrong by more than the noise-limited spread.
pub fn constrained_truth(
    robot: &Chain,
    truth: &Chain,
    data: &etalon::data::Groups,
    seats: &[simulate::Seat],
    cal: &Calibration<ConstrainedFit>,
    distance: Vec<(usize, usize, f64, Option<f64>)>,
) -> Result<Vec<f64>, String> {
    use etalon::methods::constrained::{ConstrainedProblem, Constraint};
    let prep = truth.prepare(&truth.model().xi());
    let target = match cal.extra.constraint {
        Constraint::Same { orientation: true } => etalon::ik::Target::Pose,
        _ => etalon::ik::Target::Position,
    };
    // The copies are micrometres from their start: little damping, and
    // enough iterations for a start near a singular wrist.
    let ik = etalon::ik::Options {
        position_tolerance: 1e-12,
        orientation_tolerance: 1e-12,
        damping: 1e-6,
        max_iterations: 1000,
        ..Default::default()
    };
    let mut exact = data.clone();
    for g in 0..data.n_groups() {
        let members = data.members(g);
        let tips: Vec<etalon::pose::Pose> = members.iter().map(|&i| truth.pose(&prep, &data.q[i])).collect();
        for (&i, tip) in members.iter().zip(&tips) {
            let goal = match seats.get(g) {
                Some(simulate::Seat::Ball(c)) => etalon::pose::Pose::from_parts(tip.rot, *c),
                Some(simulate::Seat::Plane { point, normal }) => {
                    etalon::pose::Pose::from_parts(tip.rot, tip.pos - normal * normal.dot(&(tip.pos - point)))
                }
                None => tips[0],
            };
            exact.q[i] = etalon::ik::solve(truth, &prep, &goal, &data.q[i], target, &ik)
                .map_err(|e| format!("noise-free copy of configuration {}: {e}", i + 1))?;
        }
    }
    let mut pr = ConstrainedProblem::new(
        robot,
        &exact,
        cal.extra.constraint,
        cal.identified.clone(),
        cal.estimate.clone(),
        cal.extra.plane_frames.clone(),
        cal.weights,
    );
    pr.distance = distance;
    let sol = etalon::solve::levenberg_marquardt(&pr, &pr.x0(), etalon::solve::Loss::Squared, &Default::default());
    Ok(pr.combined(&sol.x))
}

/// The largest |z| of a list of `(name, z)` and its name.
pub fn worst(zs: &[(String, f64)]) -> (f64, String) {
    zs.iter()
        .map(|(n, z)| (z.abs(), n.clone()))
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a })
}

/// The truth in the unknowns a classical calibration identifies: the same
/// fit (same unknowns, weights and solver) on the true robot's exact
/// measurements at the fitted configurations.
pub fn classical_truth<R: Robot>(
    robot: &R,
    truth: &Chain,
    configs: &[Vec<f64>],
    orientation: bool,
    cal: &Calibration<ClassicalFit>,
) -> Vec<f64> {
    let exact = etalon::data::Observations::exact(truth, &truth.model().xi(), configs, orientation);
    let spec = classical::FitSpec {
        orientation,
        sigmas: cal.weights,
        loss: etalon::solve::Loss::Squared,
        options: cal.settings.solver,
    };
    classical::refit(robot, &exact, cal.xi(), &cal.identified, &spec).0
}

/// The truth `[xi | intrinsics | points | board]` in the unknowns a vision
/// calibration identifies: the same fit (same unknowns and weight, the
/// held ones where the estimate holds them) on the true pixels of the same
/// observations, from the true robot `truth` and camera and target `setup`.
pub fn vision_truth(
    robot: &Chain,
    truth: &Model,
    setup: &vision::Setup,
    data: &vision::VisionData,
    cal: &Calibration<VisionFit>,
) -> Result<Vec<f64>, String> {
    let intrinsics = setup.intrinsics.ok_or("the true setup gives its intrinsics")?;
    let board = setup.board_unknowns();
    let truth_full: Vec<f64> = truth
        .xi()
        .into_iter()
        .chain(intrinsics)
        .chain(setup.points.iter().flat_map(|x| [x.x, x.y, x.z]))
        .chain(
            setup
                .board
                .iter()
                .filter(|_| board)
                .flat_map(|b| b.pose.unwrap_or_default()),
        )
        .collect();
    // Each residual of the truth is (observed - true) / sigma.
    let mut exact = data.clone();
    let unit = vision::VisionProblem {
        robot,
        data,
        mounting: setup.mounting,
        active: Vec::new(),
        full: truth_full,
        sigma: 1.0,
        board_pose: board,
    };
    let mut r = vec![0.0; etalon::solve::Problem::n_residuals(&unit)];
    etalon::solve::Problem::residuals(&unit, &[], &mut r);
    for (o, d) in exact.obs.iter_mut().zip(r.chunks(2)) {
        o.2 = [o.2[0] - d[0], o.2[1] - d[1]];
    }
    let refit = vision::VisionProblem {
        robot,
        data: &exact,
        mounting: setup.mounting,
        active: cal.identified.clone(),
        full: cal.estimate.clone(),
        sigma: cal.weights.pos,
        board_pose: board,
    };
    let sol =
        etalon::solve::levenberg_marquardt(&refit, &refit.x0(), etalon::solve::Loss::Squared, &Default::default());
    Ok(refit.combined(&sol.x))
}
