//! The classical driver's weights and first factor: what its shortcuts rely
//! on, held against the full computations they replace (PUMA 560, simulated
//! full-pose measurements).

use etalon::Robot;
use etalon::calibrate::{RegressorParts, Settings, position_std, settle_weights, weight_change};
use etalon::data::Observations;
use etalon::identify;
use etalon::methods::classical::{self, Classical, ClassicalProblem, FitSpec, Sigmas, calibrate, refit};
use etalon::nalgebra::DMatrix;
use etalon::solve::{self, Loss};
use rand::SeedableRng;

/// The PUMA's nominal model and chain, a perturbed truth and 40 poses
/// measured on it with `noise`.
fn measured_puma(seed: u64, noise: Sigmas) -> (etalon::Model, etalon::Chain, etalon::Model, Observations) {
    let model = etalon_robots::model("puma560").unwrap();
    let robot = etalon::Chain::new(model.clone());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let truth = etalon_sim::perturb(&model, &etalon_sim::ErrorLevels::default(), &mut rng);
    let configs = etalon::plan::random_configurations(&model, 40, &mut rng);
    let obs = etalon_sim::measure(
        &etalon::Chain::new(truth.clone()),
        &truth.xi(),
        &configs,
        true,
        noise,
        &mut rng,
    );
    (model, robot, truth, obs)
}

/// The first factor taken from the regressor's parts is the factor the
/// solver would build at that point: same normal matrix, gradient and
/// cost, for a subset of the columns and unequal weights.
#[test]
fn the_first_factor_from_the_parts_is_the_solvers() {
    let (model, robot, _, obs) = measured_puma(4, Sigmas { pos: 1e-4, rot: 1e-4 });
    let xi = model.xi();
    let parts = RegressorParts::new(&robot, &obs, &xi, true);
    let active: Vec<usize> = (0..xi.len()).filter(|k| k % 3 != 1).collect();
    let sigmas = Sigmas { pos: 2e-4, rot: 7e-4 };
    let (t, cost) = parts.first_factor(&active, sigmas);
    let problem = ClassicalProblem {
        robot: &robot,
        obs: &obs,
        orientation: true,
        active: active.clone(),
        xi: xi.clone(),
        sigmas,
        prior: Vec::new(),
    };
    let (u, ucost, _, _) = solve::factor(&problem, &problem.x0(), Loss::Squared);
    let (r, ur) = (t.r(), u.r());
    let scale = (ur.transpose() * &ur).abs().max();
    assert!((r.transpose() * &r - ur.transpose() * &ur).abs().max() < 1e-10 * scale);
    let (g, ug) = (r.transpose() * t.qtb(), ur.transpose() * u.qtb());
    assert!((g - &ug).abs().max() < 1e-10 * ug.abs().max());
    assert!((cost - ucost).abs() < 1e-10 * ucost, "{cost} against {ucost}");
}

/// What `weight_change` relies on: a common factor of the weights does
/// not move the plain least-squares estimate nor its deviations, their
/// ratio does.
#[test]
fn only_the_ratio_of_the_weights_moves_the_estimate() {
    let noise = Sigmas { pos: 1e-4, rot: 1e-3 };
    let (model, robot, truth, obs) = measured_puma(6, noise);
    let xi = truth.xi();
    let parts = RegressorParts::new(&robot, &obs, &xi, true);
    let names = model.free_names();
    let active = identify::analyse(
        &parts.weighted(noise),
        &names,
        &identify::robot_typical_errors(&model),
        obs.len(),
        1e-8,
    )
    .kept;
    let fit = |sigmas: Sigmas| {
        let spec = FitSpec {
            orientation: true,
            sigmas,
            loss: Loss::Squared,
            options: solve::Options::default(),
        };
        let (x, sol) = refit(&robot, &obs, &xi, &active, &spec);
        let vf = 2.0 * sol.cost / (6 * obs.len() - active.len()) as f64;
        let std = solve::standard_deviations(sol.factor.covariance(vf, &active).as_ref(), xi.len());
        (x, std)
    };
    let (a, sa) = fit(Sigmas { pos: 1e-4, rot: 1e-3 });
    let (b, sb) = fit(Sigmas { pos: 3e-4, rot: 3e-3 });
    let (c, _) = fit(Sigmas { pos: 1e-4, rot: 3e-3 });
    let moved = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(p, q)| (p - q).abs()).fold(0.0, f64::max);
    assert!(
        moved(&a, &b) < 1e-9,
        "a common factor moved the estimate by {}",
        moved(&a, &b)
    );
    for (p, q) in sa.iter().zip(&sb) {
        if let (Some(p), Some(q)) = (p, q) {
            assert!((p - q).abs() < 1e-6 * p, "{p} against {q}");
        }
    }
    assert!(moved(&a, &c) > 1e-7, "the ratio did not move the estimate");
    let used = Sigmas { pos: 1e-4, rot: 1e-3 };
    assert_eq!(weight_change(used, Sigmas { pos: 2e-4, rot: 2e-3 }, true, true), 0.0);
    assert!((weight_change(used, Sigmas { pos: 2e-4, rot: 1e-3 }, true, true) - 2f64.ln()).abs() < 1e-12);
    assert_eq!(weight_change(used, Sigmas { pos: 5e-4, rot: 1e-3 }, false, true), 0.0);
    assert!((weight_change(used, Sigmas { pos: 2e-4, rot: 2e-3 }, true, false) - 2f64.ln()).abs() < 1e-12);
}

/// The weights settled on the first linearisation are, to within the
/// sampling spread of a robust scale, those the full fit converges to,
/// and far from the default they start at (which weights orientation
/// ~6 times too little here); the fit that uses them needs one pass.
#[test]
fn weights_settle_on_the_first_linearisation() {
    let noise = Sigmas {
        pos: 5e-5,
        rot: 0.01f64.to_radians(),
    };
    let (model, robot, _, obs) = measured_puma(11, noise);
    let (xi0, _) = classical::initial_xi(&robot, &obs, &model.xi());
    let parts = RegressorParts::new(&robot, &obs, &xi0, true);
    let start = Sigmas { pos: 1e-3, rot: 1e-3 };
    let kept = identify::analyse(
        &parts.weighted(start),
        &model.free_names(),
        &identify::robot_typical_errors(&model),
        obs.len(),
        1e-8,
    )
    .kept;
    let settings = Settings::default();
    let options = Classical::pose();
    let estimate = |xi: &[f64]| classical::estimate_sigmas(&robot, &obs, xi, true);
    let settled = settle_weights(&parts, &kept, start, &settings, true, estimate);
    let cal = calibrate(&robot, &obs, &options, &settings).unwrap();
    let ratio = |s: Sigmas| s.pos / s.rot;
    let off = (ratio(settled) / ratio(cal.weights)).ln().abs();
    assert!(off < 0.15, "settled {settled:?} against {:?}", cal.weights);
    assert!((ratio(start) / ratio(cal.weights)).ln().abs() > 1.0);
    // The estimate with estimated weights is the estimate with those
    // weights given.
    let given = Settings {
        sigma_pos: Some(cal.weights.pos),
        sigma_rot: Some(cal.weights.rot),
        ..settings.clone()
    };
    let fixed = calibrate(&robot, &obs, &options, &given).unwrap();
    let worst = (0..cal.xi().len())
        .filter_map(|k| cal.std[k].map(|sd| ((cal.xi()[k] - fixed.xi()[k]).abs() / sd, k)))
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
    println!(
        "estimated against given weights: worst difference {:.2e} std ({})",
        worst.0, cal.names[worst.1]
    );
    // The reported weights are the ones the last fit used.
    for k in 0..cal.xi().len() {
        if let Some(sd) = cal.std[k] {
            assert!(
                (cal.xi()[k] - fixed.xi()[k]).abs() < 1e-3 * sd,
                "{}: {} against {} (std {sd})",
                cal.names[k],
                cal.xi()[k],
                fixed.xi()[k]
            );
        }
    }
}

/// The predicted position deviation is sqrt(trace(J C J^T)) over the
/// position rows of the parameter Jacobian and the covariance's
/// parameters, computed here with plain matrix products.
#[test]
fn position_std_is_the_trace_of_the_propagated_covariance() {
    let (model, robot, _, obs) = measured_puma(3, Sigmas { pos: 1e-4, rot: 1e-4 });
    let xi = model.xi();
    let index: Vec<usize> = (0..xi.len()).filter(|k| k % 4 != 2).collect();
    let k = index.len();
    let a = DMatrix::from_fn(k, k, |r, c| ((r * 13 + c * 7) as f64 * 0.31).sin());
    let cov = solve::Covariance {
        index: index.clone(),
        matrix: &a * a.transpose() * 1e-8,
    };
    let got = position_std(&robot, &xi, &cov, &obs.q[..5]);
    let prep = robot.prepare(&xi);
    let mut cols = vec![[0.0; 6]; xi.len()];
    for (q, g) in obs.q[..5].iter().zip(&got) {
        robot.pose_param_jacobian(&prep, q, &mut cols);
        let j = DMatrix::from_fn(3, k, |r, c| cols[index[c]][r]);
        let want = (&j * &cov.matrix * j.transpose()).trace().sqrt();
        assert!((g - want).abs() < 1e-12 * want, "{g} against {want}");
    }
}
