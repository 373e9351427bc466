//! Planned experiments: on simulated robots, N planned configurations
//! calibrate better than N random ones, and the plan's predicted accuracy is
//! what the calibration achieves on new poses.

use etalon::calibrate::{Settings, Sigmas};
use etalon::methods::classical::{self, Classical};
use etalon::plan::{Criterion, PlanOptions, plan, random_configurations};
use etalon::{Chain, Robot};
use etalon_sim::{ErrorLevels, in_instrument_frame, instrument_frame, measure, perturb};
use etalon_tests::rng;

const NOISE: Sigmas = Sigmas {
    pos: 0.05e-3,
    rot: 0.01f64 * std::f64::consts::PI / 180.0,
};

/// Held-out RMS position error against the truth after calibrating on `configs`.
fn achieved(nominal: &etalon::Model, configs: &[Vec<f64>], seed: u64) -> f64 {
    etalon_tests::held_out_error(nominal, configs, false, NOISE, seed).expect("calibrates")
}

#[test]
fn planned_poses_calibrate_better_than_random_ones_as_predicted() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let n = 20;
    let opts = PlanOptions {
        candidates: 1000,
        margin: 5f64.to_radians(),
        orientation: false,
        noise: NOISE,
        criterion: Criterion::Accuracy,
        seed: 3,
        workspace: None,
    };
    let p = plan(&robot, n, &opts).expect("plans");
    assert_eq!(p.configs.len(), n);
    // The limits and the margin hold.
    for q in &p.configs {
        for (v, (lo, hi)) in q.iter().zip(nominal.reading_limits()) {
            assert!(*v >= lo + 5f64.to_radians() - 1e-12 && *v <= hi - 5f64.to_radians() + 1e-12);
        }
    }
    let d = plan(
        &robot,
        n,
        &PlanOptions {
            criterion: Criterion::D,
            ..opts
        },
    )
    .expect("plans");
    let random = random_configurations(&nominal, n, &mut rng(99));
    // 40 seeds: with 6 the mean square of a 20-pose fit still varies by
    // +-10 % between seed sets, as much as the difference judged.
    let seeds = 100..140u64;
    let ms = |configs: &[Vec<f64>]| {
        seeds
            .clone()
            .map(|s| achieved(&nominal, configs, s).powi(2))
            .sum::<f64>()
            / seeds.clone().count() as f64
    };
    let (planned, dopt, rand) = (ms(&p.configs).sqrt(), ms(&d.configs).sqrt(), ms(&random).sqrt());
    let predicted = p.planned[n - 1];
    println!(
        "PUMA position, {n} poses, held-out RMS vs truth over 40 seeds: planned {:.4} mm (predicted {:.4}), D-optimal {:.4}, random {:.4}; random needs {:?} poses for the planned prediction",
        planned * 1e3,
        predicted * 1e3,
        dopt * 1e3,
        rand * 1e3,
        p.random.iter().position(|v| *v <= predicted).map(|i| i + 1)
    );
    assert!(planned < rand, "planned {planned} m, random {rand} m");
    assert!(planned <= dopt * 1.1, "planned {planned} m, D-optimal {dopt} m");
    // The prediction is the accuracy achieved: mean squares within 20 %
    // over the 40 seeds (issue 15's target).
    assert!(
        ((planned / predicted).powi(2) - 1.0).abs() < 0.2,
        "achieved {planned} m, predicted {predicted} m"
    );
    // The plan's own comparison says the same.
    assert!(p.planned[n - 1] < p.random[n - 1]);
}

#[test]
fn a_plan_too_small_or_impossible_is_refused() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let opts = PlanOptions {
        candidates: 200,
        margin: 200f64.to_radians(),
        orientation: false,
        noise: NOISE,
        criterion: Criterion::Accuracy,
        seed: 1,
        workspace: None,
    };
    let e = plan(&robot, 10, &opts).unwrap_err();
    assert!(e.0.contains("less range than twice the margin"), "{e}");
}

/// PUMA position-only with the tool point at the wrist centre (the
/// nominal): the wrist joints have no effect at the start; at the estimate
/// the fitted ~1 mm tool offset gives them one, far below the noise. They
/// stay held (with them the held-out error of the test above was 0.0751 mm
/// instead of 0.0561 mm), and the report says why.
#[test]
fn effects_only_the_estimate_creates_are_kept_only_when_significant() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let configs = random_configurations(&nominal, 20, &mut rng(99));
    let mut r = rng(100);
    let instrument = instrument_frame(2.0, &mut r);
    let truth = in_instrument_frame(&perturb(&nominal, &ErrorLevels::default(), &mut r), &instrument);
    let tc = Chain::new(truth.clone());
    let obs = measure(&tc, &truth.xi(), &configs, false, NOISE, &mut r);
    let settings = Settings {
        sigma_pos: Some(NOISE.pos),
        ..Settings::default()
    };
    let cal = classical::calibrate(&Chain::new(nominal.clone()), &obs, &Classical::position(), &settings)
        .expect("calibrates");
    assert!(cal.accepted(), "{:?} {:?}", cal.stop, cal.warning);
    let wrist = cal.names.iter().position(|n| n == "j5.alpha").unwrap();
    assert!(!cal.identified.contains(&wrist), "{:?}", cal.notes);
    assert!(
        cal.notes
            .iter()
            .any(|n| n.contains("j5.alpha") && n.contains("do not show their effect")),
        "{:?}",
        cal.notes
    );
}

/// A workspace box: every planned configuration puts the tool point inside
/// it; a box no configuration reaches is an error that names it.
#[test]
fn a_workspace_box_holds_the_plan_and_an_unreachable_one_is_an_error() {
    let nominal = etalon_robots::model("panda").unwrap();
    let robot = Chain::new(nominal.clone());
    let b = [0.3, 0.6, -0.2, 0.2, 0.2, 0.6];
    let opts = PlanOptions {
        candidates: 500,
        margin: 5f64.to_radians(),
        orientation: false,
        noise: NOISE,
        criterion: Criterion::Accuracy,
        seed: 2,
        workspace: Some(b),
    };
    let p = plan(&robot, 30, &opts).expect("plans");
    assert_eq!(p.configs.len(), 30);
    let prep = robot.prepare(&nominal.xi());
    for q in &p.configs {
        let t = robot.pose(&prep, q).pos;
        assert!(
            (0..3).all(|i| b[2 * i] <= t[i] && t[i] <= b[2 * i + 1]),
            "{t:?} outside the box"
        );
    }
    let far = PlanOptions {
        workspace: Some([5.0, 6.0, 5.0, 6.0, 5.0, 6.0]),
        ..opts
    };
    let e = plan(&robot, 10, &far).unwrap_err();
    assert!(e.0.contains("inside the box x 5..6"), "{e}");
}

/// Registered RMS position error (m) of `fitted` against `truth` on `test`:
/// ball and plane calibration cannot see where the robot stands (the base
/// is held), so the calibrated robot is compared up to a rigid motion.
fn registered_error(fitted: &etalon::Model, truth: &etalon::Model, test: &[Vec<f64>]) -> f64 {
    let (f, t) = (Chain::new(fitted.clone()), Chain::new(truth.clone()));
    let (pf, pt) = (f.prepare(&fitted.xi()), t.prepare(&truth.xi()));
    let a: Vec<_> = test.iter().map(|q| f.pose(&pf, q).pos).collect();
    let b: Vec<_> = test.iter().map(|q| t.pose(&pt, q).pos).collect();
    let reg = classical::register(&a, &b).expect("spread positions");
    let ms = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (reg.transform_point(x) - y).norm_squared())
        .sum::<f64>()
        / a.len() as f64;
    ms.sqrt()
}

/// Contacts planned at three ball sockets (a PUMA 560 with a stylus off the
/// wrist and a known link length, `demo::grouped_model`; 0.01 mm play)
/// calibrate better than as many contacts made at random at the same
/// sockets (`ball_groups_at`, equal shares) and than 1.5 times as many, over
/// 12 seeds, and achieve the accuracy the plan predicts: the RMS registered
/// error on new configurations (24 contacts: planned 0.0747 mm, predicted
/// 0.0780, random 0.1146, 36 random 0.1182).
#[test]
fn planned_ball_contacts_calibrate_better_than_random_ones() {
    use etalon::methods::constrained::{self, Constraint};
    use etalon::plan::{Site, plan_contacts};
    let nominal = etalon_sim::demo::grouped_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let prep = robot.prepare(&nominal.xi());
    let deg = |v: [f64; 6]| v.map(f64::to_radians).to_vec();
    let sites: Vec<(String, Site)> = [
        deg([20.0, -40.0, 30.0, 0.0, 40.0, 0.0]),
        deg([-35.0, -60.0, 60.0, 0.0, 20.0, 0.0]),
        deg([60.0, -20.0, 10.0, 0.0, 60.0, 0.0]),
    ]
    .iter()
    .enumerate()
    .map(|(i, q)| ((i + 1).to_string(), Site::Ball(robot.pose(&prep, q).pos)))
    .collect();
    let centres: Vec<_> = sites
        .iter()
        .map(|(_, s)| match s {
            Site::Ball(c) => *c,
            _ => unreachable!("balls"),
        })
        .collect();
    let (n, play) = (24, 0.01e-3);
    let settings = Settings::default();
    let (mut planned, mut random, mut random_more, mut predicted) = (0.0, 0.0, 0.0, 0.0);
    let seeds = 12;
    for seed in 1..=seeds {
        let opts = PlanOptions {
            candidates: 600,
            margin: 5f64.to_radians(),
            orientation: false,
            noise: Sigmas { pos: play, rot: 1.0 },
            criterion: Criterion::Accuracy,
            seed,
            workspace: None,
        };
        let p = plan_contacts(&robot, n, &sites, &opts).expect("plans");
        assert_eq!((p.configs.len(), p.labels.len()), (n, n));
        let mut r = rng(100 + seed);
        let truth = perturb(&nominal, &ErrorLevels::default(), &mut r);
        let tc = Chain::new(truth.clone());
        let plan_groups = etalon::data::Groups {
            group: p.labels.iter().map(|l| l.parse::<usize>().unwrap() - 1).collect(),
            labels: sites.iter().map(|(l, _)| l.clone()).collect(),
            q: p.configs.clone(),
            lines: vec![0; n],
        };
        let made =
            etalon_sim::contacts_from_plan(&tc, &truth.xi(), &plan_groups, &sites, play, &mut r).expect("reached");
        let drawn = etalon_sim::ball_groups_at(&tc, &truth.xi(), &centres, n / 3, play, &mut r).expect("reached");
        let more = etalon_sim::ball_groups_at(&tc, &truth.xi(), &centres, n / 2, play, &mut r).expect("reached");
        let test = random_configurations(&nominal, 300, &mut r);
        let error = |data: &etalon::data::Groups| {
            let cal = constrained::calibrate(&robot, data, Constraint::Ball, &[], &settings)
                .unwrap_or_else(|e| panic!("seed {seed}: {e}; {}", data.to_csv(&nominal, "ball")));
            registered_error(&cal.model, &truth, &test)
        };
        let (e_plan, e_random, e_more) = (error(&made), error(&drawn), error(&more));
        println!(
            "seed {seed}: planned {:.4} mm (predicted {:.4}), random {:.4} mm, 1.5x random {:.4} mm",
            e_plan * 1e3,
            p.planned[n - 1] * 1e3,
            e_random * 1e3,
            e_more * 1e3
        );
        planned += e_plan * e_plan;
        random += e_random * e_random;
        random_more += e_more * e_more;
        predicted += p.planned[n - 1].powi(2);
    }
    let rms = |v: f64| (v / seeds as f64).sqrt() * 1e3;
    println!(
        "RMS over {seeds} seeds: planned {:.4} mm, random {:.4} mm, 1.5x random {:.4} mm, predicted {:.4} mm",
        rms(planned),
        rms(random),
        rms(random_more),
        rms(predicted)
    );
    assert!(
        planned < random && planned < random_more,
        "planned {} mm, random {} mm, 1.5x random {} mm",
        rms(planned),
        rms(random),
        rms(random_more)
    );
    // The predicted accuracy is what is achieved, in mean square within 20 %.
    assert!(
        (planned / predicted - 1.0).abs() < 0.2,
        "achieved {} mm, predicted {} mm",
        rms(planned),
        rms(predicted)
    );
}
