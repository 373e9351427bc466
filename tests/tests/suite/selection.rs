//! Model selection (`etalon::select`): on few position-only poses of a
//! 7-axis arm with gears free, the gear ratios' prior estimated from the
//! data (the default) predicts new poses at least as well as the better of
//! "every identifiable parameter" and "gears fixed"; the cross-validated
//! choice stays near it.

use etalon::calibrate::{Settings, Sigmas};
use etalon::data::Observations;
use etalon::methods::Method;
use etalon::methods::classical::{self, Classical};
use etalon::methods::classical::{ClassicalProblem, Prior};
use etalon::model::{ParamKind, ParamRef};
use etalon::plan::random_configurations;
use etalon::select::GearPrior;
use etalon::solve::Problem;
use etalon::workflow::{self, Fit, Request, Select};
use etalon::{Chain, Model, Robot};
use etalon_robots::Shipped;
use etalon_sim::{ErrorLevels, in_instrument_frame, instrument_frame, measure, perturb};
use etalon_tests::rng;

const NOISE: Sigmas = Sigmas {
    pos: 0.05e-3,
    rot: 0.01f64 * std::f64::consts::PI / 180.0,
};

/// Held-out RMS position error (m) of `fitted` against `truth` on new
/// configurations, both in the instrument's frame.
fn held_out(fitted: &Model, truth: &Chain, test: &[Vec<f64>]) -> f64 {
    let f = Chain::new(fitted.clone());
    let (pf, pt) = (f.prepare(&fitted.xi()), truth.prepare(&truth.model().xi()));
    (test
        .iter()
        .map(|q| (f.pose(&pf, q).pos - truth.pose(&pt, q).pos).norm_squared())
        .sum::<f64>()
        / test.len() as f64)
        .sqrt()
}

/// One simulated case: `poses` random position-only poses of `robot`, ~1 mm
/// / ~0.1 degree errors, gear errors of relative size `gear`, noise `noise`
/// (m); the truth's chain, the measurements and 300 new configurations.
fn case(robot: &str, poses: usize, noise: f64, gear: f64, seed: u64) -> (Model, Chain, Observations, Vec<Vec<f64>>) {
    let nominal = etalon_robots::model(robot).unwrap();
    let mut r = rng(seed);
    let instrument = instrument_frame(2.0, &mut r);
    let levels = ErrorLevels {
        gear,
        ..ErrorLevels::default()
    };
    let truth = in_instrument_frame(&perturb(&nominal, &levels, &mut r), &instrument);
    let tc = Chain::new(truth.clone());
    let configs = random_configurations(&nominal, poses, &mut r);
    let obs = measure(
        &tc,
        &truth.xi(),
        &configs,
        false,
        Sigmas { pos: noise, ..NOISE },
        &mut r,
    );
    let test = random_configurations(&nominal, 300, &mut r);
    (nominal, tc, obs, test)
}

/// The nominal model with its gear ratios held.
fn gears_held(nominal: &Model) -> Model {
    let mut geared = nominal.clone();
    for p in geared.params.iter_mut() {
        if matches!(p.at, ParamRef::Joint(_, ParamKind::Gear)) {
            p.fixed = true;
        }
    }
    geared
}

/// (all identifiable, gears fixed, selected) held-out errors for one seed
/// of [`case`].
fn errors(robot: &str, poses: usize, noise: f64, gear: f64, seed: u64) -> (f64, f64, f64, etalon::select::Selection) {
    let (nominal, tc, obs, test) = case(robot, poses, noise, gear, seed);
    let settings = Settings::default();
    let options = Classical::position();
    let fit = |m: &Model| {
        let cal = classical::calibrate(&Chain::new(m.clone()), &obs, &options, &settings).expect("calibrates");
        held_out(&cal.model, &tc, &test)
    };
    let all = fit(&nominal);
    let gears_fixed = fit(&gears_held(&nominal));
    let sel = etalon::select::select(&Chain::new(nominal.clone()), &obs, &options, &settings, 5).expect("selects");
    let selected = fit(&sel.restrict(&nominal));
    (all, gears_fixed, selected, sel)
}

/// 20 position-only poses of a Panda with 0.5 mm noise (motion capture),
/// gears free: when the true gears are 1, fitting them only fits noise
/// (all identifiable is the worse end); with 0.1 % gear errors, holding them
/// costs (gears fixed is the worse end). Over 6 seeds each, the selection
/// stays within 10 % of the better end and clear of the worse one (20
/// seeds, in the note: 0.940 mm against 0.868 / 1.087 with true gears 1,
/// 1.216 against 1.182 / 1.709 with 0.1 % errors).
#[test]
fn selection_stays_near_the_better_end_on_few_position_poses() {
    for gear in [0.0, 1e-3] {
        let (mut a, mut g, mut s) = (0.0, 0.0, 0.0);
        let seeds = 6;
        for seed in 1..=seeds {
            let (all, gears, sel, selection) = errors("panda", 20, 0.5e-3, gear, seed);
            println!(
                "gear errors {gear}, seed {seed}: all {:.4} mm, gears fixed {:.4} mm, selected {:.4} mm (held: {:?})",
                all * 1e3,
                gears * 1e3,
                sel * 1e3,
                selection.held()
            );
            a += all * all;
            g += gears * gears;
            s += sel * sel;
        }
        let n = seeds as f64;
        let (a, g, s) = ((a / n).sqrt(), (g / n).sqrt(), (s / n).sqrt());
        println!(
            "gear errors {gear}, RMS over {seeds} seeds: all {:.4} mm, gears fixed {:.4} mm, selected {:.4} mm",
            a * 1e3,
            g * 1e3,
            s * 1e3
        );
        assert!(
            s <= 1.1 * a.min(g),
            "gear errors {gear}: selected {s}, all {a}, gears fixed {g}"
        );
        assert!(
            s < 0.95 * a.max(g),
            "gear errors {gear}: selected {s}, all {a}, gears fixed {g}"
        );
    }
}

/// Where every identifiable parameter predicts best (0.05 mm noise, 25
/// poses, 0.1 % gear errors), the selection holds nothing it should not:
/// within 5 % of it.
#[test]
fn selection_keeps_what_the_data_support() {
    let (mut a, mut s) = (0.0, 0.0);
    for seed in 1..=4 {
        let (all, _, sel, _) = errors("panda", 25, NOISE.pos, 1e-3, seed);
        a += all * all;
        s += sel * sel;
    }
    assert!(
        s.sqrt() <= 1.05 * a.sqrt(),
        "selected {} m, all {} m",
        (s / 4.0).sqrt(),
        (a / 4.0).sqrt()
    );
}

/// (all identifiable, gears fixed, with the gear ratios' prior) held-out
/// errors for one seed of [`case`], each as `etalon calibrate` makes it:
/// the library's workflow on the measurement file, `--select all` on the
/// robot file and on it with its gears held, and the default.
fn prior_errors(poses: usize, noise: f64, gear: f64, seed: u64) -> (f64, f64, f64, GearPrior) {
    let (nominal, tc, obs, test) = case("panda", poses, noise, gear, seed);
    let dir = std::env::temp_dir().join(format!("etalon-selection-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let data = dir.join(format!("positions-{poses}-{noise}-{gear}-{seed}.csv"));
    std::fs::write(&data, obs.to_csv(&nominal)).unwrap();
    let run = |model: &Model, select: Select| {
        let request = Request {
            select: Some(select),
            ..Request::new(Method::Position, &data)
        };
        workflow::calibrate(&Shipped, model.clone(), &request).expect("calibrates")
    };
    let (full, fixed, default) = (
        run(&nominal, Select::All),
        run(&gears_held(&nominal), Select::All),
        run(&nominal, Select::Prior),
    );
    let g = match &default.fit {
        Fit::Classical { gear_prior, .. } => gear_prior.clone().expect("gears identified"),
        _ => unreachable!("a position fit is classical"),
    };
    let _ = std::fs::remove_file(&data);
    (
        held_out(full.calibrated(), &tc, &test),
        held_out(fixed.calibrated(), &tc, &test),
        held_out(default.calibrated(), &tc, &test),
        g,
    )
}

/// RMS over 20 seeds of (all, gears fixed, prior), and how often the prior
/// was used.
fn prior_case(poses: usize, noise: f64, gear: f64) -> (f64, f64, f64, usize) {
    let (mut a, mut f, mut p, mut used) = (0.0, 0.0, 0.0, 0);
    let seeds = 20;
    for seed in 1..=seeds {
        let (all, fixed, prior, g) = prior_errors(poses, noise, gear, seed);
        a += all * all;
        f += fixed * fixed;
        p += prior * prior;
        used += usize::from(g.tau > 0.0);
    }
    let n = seeds as f64;
    ((a / n).sqrt(), (f / n).sqrt(), (p / n).sqrt(), used)
}

/// Issue 11's target: on 20-40 position-only poses of a 7-axis arm with
/// gears free, over 20 seeds, the default (the gear ratios' prior) predicts
/// new poses at least as well as the better of "all identifiable" and "gears
/// fixed", whichever the truth favours (20 and 40 poses at 0.5 mm, 30 at 0.2
/// mm; true gears 1 or 0.1 % errors). Where the gears are well determined
/// (25 poses, 0.05 mm) the prior costs at most 3 % against all (1.9 %
/// measured); where true gears are 1 it is exactly "gears fixed" (the
/// evidence is never significant there).
#[test]
fn the_gear_prior_is_at_least_the_better_end() {
    for (poses, noise) in [(20, 0.5e-3), (40, 0.5e-3), (30, 0.2e-3)] {
        for gear in [0.0, 1e-3] {
            let (all, fixed, prior, used) = prior_case(poses, noise, gear);
            println!(
                "{poses} poses, {noise} m noise, gear errors {gear}: all {:.4} mm, gears fixed {:.4} mm, prior {:.4} mm (used {used} / 20)",
                all * 1e3,
                fixed * 1e3,
                prior * 1e3
            );
            assert!(
                prior <= all.min(fixed) * (1.0 + 1e-6),
                "{poses} poses, gear errors {gear}: prior {prior}, all {all}, fixed {fixed}"
            );
            if gear == 0.0 {
                assert_eq!(used, 0, "true gears 1: the evidence should not be significant");
            }
        }
    }
    let (all, fixed, prior, used) = prior_case(25, 0.05e-3, 1e-3);
    println!(
        "25 poses, 0.05 mm: all {:.4} mm, gears fixed {:.4} mm, prior {:.4} mm (used {used} / 20)",
        all * 1e3,
        fixed * 1e3,
        prior * 1e3
    );
    assert!(
        prior <= 1.03 * all.min(fixed),
        "prior {prior}, all {all}, fixed {fixed}"
    );
}

/// A prior's rows: `(x - mean) / sigma` after the observations' blocks, as
/// many rows per block, zero-padded; a prior on a held parameter adds none;
/// their Jacobian rows match central differences.
#[test]
fn a_prior_adds_its_rows_after_the_observations() {
    let (nominal, _, obs, _) = case("panda", 10, 0.5e-3, 1e-3, 3);
    let chain = Chain::new(nominal.clone());
    let xi = nominal.xi();
    let names = nominal.free_names();
    let at = |n: &str| names.iter().position(|x| x == n).unwrap();
    let (g1, g2, d3) = (at("j1.gear"), at("j2.gear"), at("j3.d"));
    let active: Vec<usize> = (0..xi.len()).filter(|&k| k != d3).collect();
    let prior = vec![
        Prior {
            param: g1,
            mean: 1.001,
            sigma: 1e-3,
        },
        Prior {
            param: g2,
            mean: 0.999,
            sigma: 2e-3,
        },
        Prior {
            param: d3,
            mean: 0.0,
            sigma: 1e-3,
        },
        Prior {
            param: at("j4.gear"),
            mean: 1.0,
            sigma: 5e-4,
        },
        Prior {
            param: at("j5.gear"),
            mean: 1.0,
            sigma: 5e-4,
        },
    ];
    let problem = ClassicalProblem {
        robot: &chain,
        obs: &obs,
        orientation: false,
        active: active.clone(),
        xi: xi.clone(),
        sigmas: Sigmas { pos: 1e-3, rot: 1e-3 },
        prior,
    };
    // Four active priors in blocks of three rows: two blocks.
    assert_eq!(problem.n_blocks(), obs.len() + 2);
    let mut x = problem.x0();
    let c1 = active.iter().position(|&k| k == g1).unwrap();
    x[c1] = 1.0015;
    let mut r = vec![0.0; problem.n_residuals()];
    problem.residuals(&x, &mut r);
    let tail = &r[3 * obs.len()..];
    assert!((tail[0] - 0.5).abs() < 1e-9, "{tail:?}");
    assert!((tail[1] - 0.5).abs() < 1e-9, "{tail:?}");
    assert_eq!(tail[5], 0.0);
    let n = active.len();
    let mut rows = Vec::new();
    problem.linearize(&x, obs.len()..obs.len() + 2, &mut |_, r, j| {
        rows.push((r.to_vec(), j.to_vec()))
    });
    for (b, (rb, jb)) in rows.iter().enumerate() {
        assert_eq!(rb.as_slice(), &tail[3 * b..3 * b + 3]);
        for c in 0..n {
            let h = 1e-6;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[c] += h;
            xm[c] -= h;
            let (mut rp, mut rm) = (vec![0.0; r.len()], vec![0.0; r.len()]);
            problem.residuals(&xp, &mut rp);
            problem.residuals(&xm, &mut rm);
            for row in 0..3 {
                let k = 3 * obs.len() + 3 * b + row;
                let fd = (rp[k] - rm[k]) / (2.0 * h);
                assert!(
                    (jb[row * n + c] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "block {b} row {row} col {c}"
                );
            }
        }
    }
}

/// The fit with a prior is the maximum a posteriori estimate: with a prior
/// far tighter than the data the gears stay at its mean (the fit with them
/// held), with one far wider the fit is the plain least-squares one.
#[test]
fn a_prior_s_width_moves_the_fit_between_held_and_free() {
    let (nominal, _, obs, _) = case("panda", 30, 0.2e-3, 1e-3, 5);
    let settings = Settings {
        sigma_pos: Some(0.2e-3),
        ..Settings::default()
    };
    let chain = Chain::new(nominal.clone());
    let gears: Vec<usize> = nominal
        .free_params()
        .enumerate()
        .filter(|(_, p)| matches!(p.at, ParamRef::Joint(_, ParamKind::Gear)))
        .map(|(k, _)| k)
        .collect();
    let with = |sigma: f64| {
        let options = Classical {
            prior: gears
                .iter()
                .map(|&param| Prior {
                    param,
                    mean: 1.0,
                    sigma,
                })
                .collect(),
            ..Classical::position()
        };
        classical::calibrate(&chain, &obs, &options, &settings).expect("calibrates")
    };
    let free = classical::calibrate(&chain, &obs, &Classical::position(), &settings).unwrap();
    let held = classical::calibrate(
        &Chain::new(gears_held(&nominal)),
        &obs,
        &Classical::position(),
        &settings,
    )
    .unwrap();
    let wide = with(1e3);
    let tight = with(1e-9);
    let fk = |m: &Model, q: &[f64]| {
        let c = Chain::new(m.clone());
        c.pose(&c.prepare(&m.xi()), q).pos
    };
    // At the measured configurations (new ones see the weakest directions,
    // where the solver's stop leaves each fit a little apart).
    let gap = |a: &Model, b: &Model| obs.q.iter().map(|q| (fk(a, q) - fk(b, q)).norm()).fold(0.0, f64::max);
    println!(
        "wide {:.3e}, tight {:.3e} m",
        gap(&wide.model, &free.model),
        gap(&tight.model, &held.model)
    );
    assert!(
        gap(&wide.model, &free.model) < 1e-8,
        "{}",
        gap(&wide.model, &free.model)
    );
    assert!(
        gap(&tight.model, &held.model) < 1e-8,
        "{}",
        gap(&tight.model, &held.model)
    );
    // And in between, neither.
    let mid = with(3e-4);
    assert!(gap(&mid.model, &free.model) > 1e-6 && gap(&mid.model, &held.model) > 1e-6);
    for &k in &gears {
        assert!((tight.model.xi()[k] - 1.0).abs() < 1e-8);
    }
}

/// A position fit estimates its one weight from the data: the report gives
/// the a posteriori sigma at the optimum (variance factor 1), not the
/// starting weight (it said 1e-3 m, "estimated", variance factor 0.171, on
/// 0.5 mm noise).
#[test]
fn a_position_fit_reports_the_data_s_weight() {
    let (mut sum, mut worst, seeds) = (0.0, 0.0f64, 8);
    for seed in 1..=seeds {
        let (nominal, _, obs, _) = case("panda", 40, 0.2e-3, 1e-3, seed);
        let cal = classical::calibrate(&Chain::new(nominal), &obs, &Classical::position(), &Settings::default())
            .expect("calibrates");
        assert!(cal.weights_estimated && (cal.variance_factor - 1.0).abs() < 1e-12);
        let ratio = cal.weights.pos / 0.2e-3;
        sum += ratio * ratio;
        worst = worst.max((ratio - 1.0).abs());
    }
    let rms = (sum / seeds as f64).sqrt();
    println!("estimated sigma / noise: RMS {rms:.3}, worst off by {worst:.3}");
    assert!((rms - 1.0).abs() < 0.15 && worst < 0.4, "{rms} {worst}");
}

/// A robust loss down-weights measurements, not a prior: a prior's block
/// far from its mean keeps weight 1 and its squared cost, where a data
/// block as far is down-weighted.
#[test]
fn a_robust_loss_leaves_the_prior_s_blocks_alone() {
    let (nominal, _, obs, _) = case("panda", 10, 0.5e-3, 1e-3, 4);
    let chain = Chain::new(nominal.clone());
    let xi = nominal.xi();
    let g1 = nominal.free_index("j1.gear").unwrap();
    let problem = ClassicalProblem {
        robot: &chain,
        obs: &obs,
        orientation: false,
        active: (0..xi.len()).collect(),
        xi: xi.clone(),
        // Data far off too: every block's norm is far above the threshold.
        sigmas: Sigmas { pos: 1e-6, rot: 1e-3 },
        prior: vec![Prior {
            param: g1,
            mean: 1.1,
            sigma: 1e-3,
        }],
    };
    let x = problem.x0();
    let huber = etalon::solve::Loss::Huber(3.368);
    let (_, cost, weights, _) = etalon::solve::factor(&problem, &x, huber);
    let (_, squared, _, _) = etalon::solve::factor(&problem, &x, etalon::solve::Loss::Squared);
    assert_eq!(weights.len(), obs.len() + 1);
    assert_eq!(weights[obs.len()], 1.0);
    assert!(weights[..obs.len()].iter().all(|&w| w < 0.5), "{weights:?}");
    // The prior's block: (0.1 / 1e-3)^2 / 2 of squared cost in both.
    let mut r = vec![0.0; problem.n_residuals()];
    problem.residuals(&x, &mut r);
    let prior_cost = 0.5 * r[3 * obs.len()..].iter().map(|v| v * v).sum::<f64>();
    assert!((prior_cost - 5000.0).abs() < 1e-6, "{prior_cost}");
    assert!(cost < squared && cost > prior_cost, "{cost} {squared} {prior_cost}");
}
