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
        seed: 3,
        ..PlanOptions::default()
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
            refine: false,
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
    assert!(planned <= dopt, "planned {planned} m, D-optimal {dopt} m");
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
        ..PlanOptions::default()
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
        seed: 2,
        workspace: Some(b),
        ..PlanOptions::default()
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

/// `o1` plans for Borm and Menq's O1 index (the geometric mean of the
/// singular values of the column-scaled regressor over sqrt(N)): its plan
/// scores higher on it than the D-optimal and the accuracy plans and than
/// random configurations (PUMA, position, 20 poses from 1000 candidates).
#[test]
fn the_o1_plan_has_the_highest_o1() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let o1 = |configs: &[Vec<f64>]| {
        let obs = etalon::data::Observations::exact(&robot, &nominal.xi(), configs, false);
        let w = classical::regressor(&robot, &obs, &nominal.xi(), false, NOISE);
        let id = etalon::identify::analyse(&w, &nominal.free_names(), &[], configs.len(), 1e-8);
        (id.rank(), id.observability()[0])
    };
    let opts = PlanOptions {
        candidates: 1000,
        criterion: Criterion::O1,
        seed: 5,
        ..PlanOptions::default()
    };
    let by = |criterion: Criterion| {
        o1(&plan(&robot, 20, &PlanOptions { criterion, ..opts })
            .expect("plans")
            .configs)
    };
    let (planned, d, accuracy) = (by(Criterion::O1), by(Criterion::D), by(Criterion::Accuracy));
    let random = o1(&random_configurations(&nominal, 20, &mut rng(5)));
    println!("O1: o1 plan {planned:?}, D {d:?}, accuracy {accuracy:?}, random {random:?}");
    assert!(planned.0 == d.0 && planned.0 == accuracy.0 && planned.0 == random.0);
    assert!(planned.1 > d.1 && planned.1 > accuracy.1 && planned.1 > random.1);
}

/// A tracker 2 m in front of a PUMA measures within 2.5 m, its reflector
/// facing it within 40 degrees: every planned configuration is seen, the
/// accuracy is predicted over seen ones, and one out of range is an error
/// that names the instrument.
#[test]
fn the_instruments_line_of_sight_holds_the_plan() {
    use etalon::plan::Sight;
    let nominal = etalon_robots::model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let sight = Sight {
        position: etalon::nalgebra::Vector3::new(2.0, 0.0, 0.5),
        range: 2.5,
        cone: Some(40f64.to_radians()),
    };
    let opts = PlanOptions {
        candidates: 500,
        seed: 4,
        sight: Some(sight),
        ..PlanOptions::default()
    };
    let p = plan(&robot, 20, &opts).expect("plans");
    assert_eq!(p.configs.len(), 20);
    let prep = robot.prepare(&nominal.xi());
    for q in &p.configs {
        let pose = robot.pose(&prep, q);
        let to = sight.position - pose.pos;
        let angle = (pose.rot.column(2).dot(&to) / to.norm()).acos().to_degrees();
        assert!(to.norm() <= 2.5 && angle <= 40.0, "{} m, {angle} degrees", to.norm());
    }
    // Without the cone the reflector faces anywhere: some configurations the
    // plan had to avoid are taken.
    let free = plan(&robot, 20, &PlanOptions { sight: None, ..opts }).expect("plans");
    assert!(free.configs.iter().any(|q| !sight.sees(&robot.pose(&prep, q))));
    let far = PlanOptions {
        sight: Some(Sight {
            position: etalon::nalgebra::Vector3::new(20.0, 0.0, 0.5),
            ..sight
        }),
        ..opts
    };
    let e = plan(&robot, 10, &far).unwrap_err();
    assert!(e.0.contains("within 2.5 of the instrument at (20, 0, 0.5)"), "{e}");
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

/// A random plan: `per` contacts at each site, each reached by inverse
/// kinematics on the nominal from a random start within the limits (a ball's
/// centre, a random point of a plane's patch) and kept within the limits
/// less 5 degrees, as the planner's candidates are drawn.
fn random_contacts(
    robot: &Chain,
    sites: &[(String, etalon::plan::Site)],
    per: usize,
    rng: &mut impl rand::Rng,
) -> etalon::data::Groups {
    let model = robot.model();
    let prep = robot.prepare(&model.xi());
    let mut plan = etalon::data::Groups::default();
    for (label, site) in sites {
        let mut found = Vec::new();
        while found.len() < per {
            let goal = site.goal(rng);
            let goal = etalon::Pose::from_parts(etalon::nalgebra::Matrix3::identity(), goal);
            let q0 = random_configurations(model, 1, rng).remove(0);
            let ik = etalon::ik::Options::default();
            let margin = 5f64.to_radians();
            if let Ok(q) = etalon::ik::solve(robot, &prep, &goal, &q0, etalon::ik::Target::Position, &ik)
                && q.iter()
                    .zip(model.reading_limits())
                    .all(|(v, (lo, hi))| lo + margin <= *v && *v <= hi - margin)
            {
                found.push(q);
            }
        }
        plan.push_group(label.clone(), found);
    }
    plan
}

/// Mean squares over `seeds` simulated robots (~1 mm / 0.1 degree / 0.1 %
/// errors, 0.01 mm play) of the registered error on 300 new configurations
/// after calibrating on `n` planned contacts at `sites`, on `n` and on 1.5
/// `n` random ones (equal shares), and of the plan's prediction.
fn contact_planning(sites: &[(String, etalon::plan::Site)], n: usize, seeds: u64, tolerance: f64) -> [f64; 4] {
    use etalon::methods::constrained::{self, Constraint};
    use etalon::plan::{Site, plan_contacts};
    let nominal = etalon_sim::scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let constraint = match sites[0].1 {
        Site::Ball(_) => Constraint::Ball,
        Site::Plane { .. } => Constraint::Plane,
    };
    let play = 0.01e-3;
    let settings = Settings::default();
    let mut sums = [0.0; 4];
    for seed in 1..=seeds {
        let opts = PlanOptions {
            candidates: 600,
            noise: Sigmas { pos: play, rot: 1.0 },
            seed,
            ..PlanOptions::default()
        };
        let p = plan_contacts(&robot, n, sites, &opts).expect("plans");
        assert_eq!((p.configs.len(), p.labels.len()), (n, n));
        let planned = etalon::data::Groups {
            group: p
                .labels
                .iter()
                .map(|l| sites.iter().position(|(s, _)| s == l).unwrap())
                .collect(),
            labels: sites.iter().map(|(l, _)| l.clone()).collect(),
            q: p.configs.clone(),
            lines: vec![0; n],
        };
        let mut r = rng(100 + seed);
        let truth = perturb(&nominal, &ErrorLevels::default(), &mut r);
        let tc = Chain::new(truth.clone());
        let per = n / sites.len();
        let plans = [
            planned,
            random_contacts(&robot, sites, per, &mut r),
            random_contacts(&robot, sites, per * 3 / 2, &mut r),
        ];
        let test = random_configurations(&nominal, 300, &mut r);
        let mut errors = [0.0; 3];
        for (e, plan) in errors.iter_mut().zip(&plans) {
            let made = etalon_sim::contacts_from_plan(&tc, &truth.xi(), plan, sites, play, &mut r).expect("reached");
            let cal = constrained::calibrate(&robot, &made, constraint, &[], &settings)
                .unwrap_or_else(|e| panic!("seed {seed}: {e}; {}", made.to_csv(&nominal, "site")));
            *e = registered_error(&cal.model, &truth, &test);
        }
        println!(
            "{constraint:?} seed {seed}: planned {:.4} mm (predicted {:.4}), random {:.4} mm, 1.5x random {:.4} mm",
            errors[0] * 1e3,
            p.planned[n - 1] * 1e3,
            errors[1] * 1e3,
            errors[2] * 1e3
        );
        for (s, v) in sums.iter_mut().zip([errors[0], errors[1], errors[2], p.planned[n - 1]]) {
            *s += v * v / seeds as f64;
        }
    }
    let mm = sums.map(|v| v.sqrt() * 1e3);
    println!(
        "{constraint:?}, RMS over {seeds} seeds: planned {:.4} mm, random {:.4} mm, 1.5x random {:.4} mm, predicted {:.4} mm",
        mm[0], mm[1], mm[2], mm[3]
    );
    // Planned contacts beat as many random ones and 1.5 times as many, and
    // the prediction is what is achieved, in mean square within `tolerance`.
    assert!(sums[0] < sums[1] && sums[0] < sums[2], "{constraint:?}: {mm:?} mm");
    assert!((sums[0] / sums[3] - 1.0).abs() < tolerance, "{constraint:?}: {mm:?} mm");
    sums
}

/// The tool points of the nominal PUMA with a stylus (`scenes::stylus_model`)
/// at three configurations (degrees).
fn reachable_points() -> Vec<etalon::nalgebra::Vector3<f64>> {
    let nominal = etalon_sim::scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let prep = robot.prepare(&nominal.xi());
    [
        [20.0, -40.0, 30.0, 0.0, 40.0, 0.0],
        [-35.0, -60.0, 60.0, 0.0, 20.0, 0.0],
        [60.0, -20.0, 10.0, 0.0, 60.0, 0.0],
    ]
    .iter()
    .map(|q| robot.pose(&prep, &q.map(f64::to_radians)).pos)
    .collect()
}

/// Contacts planned at three ball sockets within reach of a PUMA 560 with a
/// stylus off the wrist and a known link length, 24 of them, against random
/// contacts at the same sockets, over 12 seeds (numbers in
/// docs/methods.md, "Planning contacts").
#[test]
fn planned_ball_contacts_calibrate_better_than_random_ones() {
    let sites: Vec<(String, etalon::plan::Site)> = reachable_points()
        .into_iter()
        .enumerate()
        .map(|(i, c)| ((i + 1).to_string(), etalon::plan::Site::Ball(c)))
        .collect();
    contact_planning(&sites, 24, 12, 0.2);
}

/// The same on three plane patches (100 mm half side) through the same
/// points, tilted differently, 60 contacts (one equation each).
#[test]
fn planned_plane_contacts_calibrate_better_than_random_ones() {
    let normals = [[0.0, 0.0, 1.0], [0.3, -0.7, 0.5], [0.0, 1.0, 0.2]];
    let sites: Vec<(String, etalon::plan::Site)> = reachable_points()
        .into_iter()
        .zip(normals)
        .enumerate()
        .map(|(i, (point, n))| {
            let normal = etalon::nalgebra::Vector3::from(n).normalize();
            let site = etalon::plan::Site::Plane {
                point,
                normal,
                half_size: 0.1,
            };
            ((i + 1).to_string(), site)
        })
        .collect();
    contact_planning(&sites, 60, 12, 0.5);
}

/// Contacts planned without a margin, some against a joint limit: inverse
/// kinematics on the true robot from the planned configuration can stall
/// at the limit (seed 11: 4.3e-5 m off the socket, an error before), and is
/// retried from starts near it, as a robot is jogged into a socket.
#[test]
fn a_contact_planned_against_a_joint_limit_is_still_made() {
    let nominal = etalon_sim::scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    let sites: Vec<(String, etalon::plan::Site)> = reachable_points()
        .into_iter()
        .enumerate()
        .map(|(i, c)| ((i + 1).to_string(), etalon::plan::Site::Ball(c)))
        .collect();
    let prep = robot.prepare(&nominal.xi());
    let mut made = 0;
    for seed in 1..=12u64 {
        let mut r = rng(100 + seed);
        let truth = perturb(&nominal, &ErrorLevels::default(), &mut r);
        // Contacts by IK from random starts, kept even at a joint limit.
        let mut plan = etalon::data::Groups::default();
        for (label, site) in &sites {
            let mut found = Vec::new();
            while found.len() < 8 {
                let goal = etalon::Pose::from_parts(etalon::nalgebra::Matrix3::identity(), site.goal(&mut r));
                let q0 = random_configurations(&nominal, 1, &mut r).remove(0);
                let ik = etalon::ik::Options::default();
                if let Ok(q) = etalon::ik::solve(&robot, &prep, &goal, &q0, etalon::ik::Target::Position, &ik) {
                    found.push(q);
                }
            }
            plan.push_group(label.clone(), found);
        }
        let tc = Chain::new(truth.clone());
        match etalon_sim::contacts_from_plan(&tc, &truth.xi(), &plan, &sites, 0.01e-3, &mut r) {
            Ok(g) => {
                assert_eq!(g.len(), plan.len());
                made += 1;
            }
            Err(e) => panic!("seed {seed}: {e}"),
        }
    }
    assert_eq!(made, 12);
}

/// The accuracy plan predicts at least the accuracy of the D-optimal
/// selection from the same candidates: its greedy start alone ended above it on 10
/// Stanford positions (0.1413 mm predicted against 0.1190), so a second
/// start from the D-optimal design is exchanged on accuracy and the better
/// kept.
#[test]
fn the_accuracy_plan_predicts_at_least_the_d_optimal_accuracy() {
    for (robot, n) in [("stanford", 10), ("puma560", 10), ("panda", 20)] {
        let nominal = etalon_robots::model(robot).unwrap();
        let chain = Chain::new(nominal.clone());
        let opts = PlanOptions {
            candidates: 2000,
            seed: 3,
            orientation: robot == "puma560",
            ..PlanOptions::default()
        };
        let a = plan(&chain, n, &opts).expect("plans");
        let d = plan(
            &chain,
            n,
            &PlanOptions {
                criterion: Criterion::D,
                refine: false,
                ..opts
            },
        )
        .expect("plans");
        let (pa, pd) = (a.planned[n - 1], d.planned[n - 1]);
        println!(
            "{robot}, {n}: accuracy plan predicts {:.4} mm, D-optimal {:.4}",
            pa * 1e3,
            pd * 1e3
        );
        assert!(pa <= pd, "{robot}, {n}: {pa} against {pd}");
    }
}

/// A camera on the robot and a board (PUMA, the board scene's guesses):
/// every planned image sees the whole board at the nominal robot, and 20
/// planned images calibrate better than 20 and 30 random ones as the
/// simulator draws them, and at least as well as a D-optimal choice from
/// the same candidates, as predicted.
#[test]
fn planned_images_calibrate_better_than_random_ones_as_predicted() {
    use etalon::methods::vision::Mounting;
    let scene = etalon_tests::vision_plan_scene("puma560", Mounting::OnRobot);
    let robot = Chain::new(scene.nominal.clone());
    let setup = &scene.setup_guess;
    let n = 20;
    let opts = PlanOptions {
        candidates: 1000,
        seed: 3,
        ..PlanOptions::default()
    };
    let p = etalon::plan::plan_vision(&robot, n, setup, 0.2, &opts).expect("plans");
    assert_eq!(p.configs.len(), n);
    assert_eq!(p.identifiable.len(), 44, "{:?}", p.identifiable);
    assert!(p.identifiable.iter().any(|u| u == "fx") && p.identifiable.iter().any(|u| u == "board.rz"));
    // In the limits less the margin, the whole board in the image, facing
    // the camera within 60 degrees.
    let prep = robot.prepare(&scene.nominal.xi());
    let k = setup.intrinsics.unwrap();
    let normal = setup.target_normal();
    for q in &p.configs {
        for (v, (lo, hi)) in q.iter().zip(scene.nominal.reading_limits()) {
            assert!(*v >= lo + 5f64.to_radians() - 1e-12 && *v <= hi - 5f64.to_radians() + 1e-12);
        }
        let pose = robot.pose(&prep, q);
        for x in setup.target_points() {
            let (pc, cos) = setup.view(&pose, &x, &normal);
            let uv = etalon::camera::project(&k, &pc).expect("in front").uv;
            assert!(setup.in_image(&uv) && cos >= 60f64.to_radians().cos() - 1e-12, "{q:?}");
        }
    }
    let d = etalon::plan::plan_vision(
        &robot,
        n,
        setup,
        0.2,
        &PlanOptions {
            criterion: Criterion::D,
            refine: false,
            ..opts
        },
    )
    .expect("plans");
    // 40 seeds: a vision fit's squared error varies more from seed to seed
    // than a tracker's (a few weak directions dominate it).
    let seeds = 100..140u64;
    let ms = |configs: Option<&[Vec<f64>]>, random: usize| {
        let total: f64 = seeds
            .clone()
            .map(|s| {
                etalon_tests::vision_held_out_error(&scene, configs, random, s)
                    .expect("calibrates")
                    .powi(2)
            })
            .sum();
        (total / seeds.clone().count() as f64).sqrt()
    };
    let planned = ms(Some(&p.configs), 0);
    let dopt = ms(Some(&d.configs), 0);
    let (random, more) = (ms(None, n), ms(None, 3 * n / 2));
    let predicted = p.planned[n - 1];
    println!(
        "PUMA camera on the robot, {n} images, held-out RMS vs truth over 40 seeds: planned {:.4} mm (predicted {:.4}), D-optimal {:.4} (predicted {:.4}), random {:.4}, 30 random {:.4}",
        planned * 1e3,
        predicted * 1e3,
        dopt * 1e3,
        d.planned[n - 1] * 1e3,
        random * 1e3,
        more * 1e3
    );
    assert!(planned < more, "planned {planned} m, 30 random {more} m");
    assert!(planned <= dopt, "planned {planned} m, D-optimal {dopt} m");
    // The prediction is optimistic (linearised at the guesses, 4 % / 3 mm /
    // 0.5 degree off, and the images moved to where the guesses see most:
    // 1.28 in mean square over 200 seeds, 1.36 over these 40; from the true
    // setup 0.99), and 40 seeds measure a mean square to ~15 %: within 40 %
    // (a prior weighing the intrinsics by the metres' scale predicted 4x
    // too well).
    assert!(
        ((planned / predicted).powi(2) - 1.0).abs() < 0.4,
        "achieved {planned} m, predicted {predicted} m"
    );
    assert!(p.determined.is_some_and(|m| m <= 8), "{:?}", p.determined);
}

/// What a vision plan needs is asked for, not assumed.
#[test]
fn a_vision_plan_without_its_guesses_is_refused() {
    use etalon::methods::vision::Mounting;
    let scene = etalon_tests::vision_plan_scene("puma560", Mounting::OnRobot);
    let robot = Chain::new(scene.nominal.clone());
    let opts = PlanOptions {
        candidates: 100,
        ..PlanOptions::default()
    };
    let plan = |setup: &etalon::methods::vision::Setup, noise: f64| {
        etalon::plan::plan_vision(&robot, 10, setup, noise, &opts)
            .unwrap_err()
            .0
    };
    let mut blind = scene.setup_guess.clone();
    blind.intrinsics = None;
    assert!(plan(&blind, 0.2).contains("needs the camera's intrinsics"));
    let mut unplaced = scene.setup_guess.clone();
    unplaced.board = Some(etalon::methods::vision::Board { pose: None });
    assert!(plan(&unplaced, 0.2).contains("give its pose guess"));
    assert!(plan(&scene.setup_guess, 0.0).contains("pixel noise must be positive"));
    // A fixed camera where the robot file's base says: not the identity.
    let fixed = etalon_tests::vision_plan_scene("puma560", Mounting::Fixed);
    let mut at_base = fixed.nominal.clone();
    etalon::frames::set_pose(&mut at_base, etalon::model::FrameRef::Base, &etalon::Pose::identity());
    let e = etalon::plan::plan_vision(&Chain::new(at_base), 10, &fixed.setup_guess, 0.2, &opts).unwrap_err();
    assert!(e.0.contains("robot file's base"), "{e}");
    // A board too far to be seen whole: said, with how many tries.
    let mut far = scene.setup_guess.clone();
    if let Some(b) = far.board.as_mut() {
        b.pose = Some([5.0, 0.0, -0.4, 0.0, 0.0, 0.3]);
    }
    let e = plan(&far, 0.2);
    assert!(e.contains("see the whole target"), "{e}");
}

/// Moving the chosen configurations off the candidates lowers what each
/// criterion measures, and keeps them within the limits less the margin
/// and inside the workspace box.
#[test]
fn refined_configurations_improve_the_criterion_within_the_limits() {
    let nominal = etalon_robots::model("panda").unwrap();
    let robot = Chain::new(nominal.clone());
    let b = [0.2, 0.7, -0.4, 0.4, 0.1, 0.8];
    for criterion in [Criterion::Accuracy, Criterion::D] {
        let opts = PlanOptions {
            candidates: 800,
            seed: 5,
            criterion,
            workspace: Some(b),
            ..PlanOptions::default()
        };
        let refined = plan(&robot, 30, &opts).expect("plans");
        let kept = plan(&robot, 30, &PlanOptions { refine: false, ..opts }).expect("plans");
        let last = |p: &etalon::plan::Plan| p.planned[29];
        if criterion == Criterion::Accuracy {
            assert!(
                last(&refined) < 0.99 * last(&kept),
                "{} {}",
                last(&refined),
                last(&kept)
            );
        }
        let moved = refined.configs.iter().filter(|q| !kept.configs.contains(q)).count();
        assert!(moved > 0, "{criterion:?}: nothing moved");
        let prep = robot.prepare(&nominal.xi());
        for q in &refined.configs {
            for (v, (lo, hi)) in q.iter().zip(nominal.reading_limits()) {
                assert!(*v >= lo + 5f64.to_radians() - 1e-12 && *v <= hi - 5f64.to_radians() + 1e-12);
            }
            let t = robot.pose(&prep, q).pos;
            assert!((0..3).all(|i| b[2 * i] <= t[i] && t[i] <= b[2 * i + 1]), "{t:?}");
        }
    }
}

/// The approximate design bound: no n candidates predict below it (the
/// plan kept on the candidates, and random ones, stay above), and the
/// accuracy plan comes within a few per cent of it.
#[test]
fn no_plan_from_the_candidates_predicts_below_the_bound() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let robot = Chain::new(nominal);
    for n in [12usize, 30] {
        let opts = PlanOptions {
            candidates: 400,
            seed: 2,
            orientation: true,
            refine: false,
            bound: true,
            ..PlanOptions::default()
        };
        let p = plan(&robot, n, &opts).expect("plans");
        let bound = p.bound.expect("asked for");
        let planned = p.planned[n - 1];
        println!(
            "PUMA pose {n} of 400: bound {:.4} mm, planned {:.4}",
            bound * 1e3,
            planned * 1e3
        );
        assert!(bound <= planned * (1.0 + 1e-6), "{bound} above {planned}");
        assert!(bound <= p.random[n - 1] * (1.0 + 1e-6));
        assert!(bound > 0.8 * planned, "{bound} far below {planned}");
        assert!(
            plan(&robot, n, &PlanOptions { bound: false, ..opts })
                .unwrap()
                .bound
                .is_none()
        );
    }
}
