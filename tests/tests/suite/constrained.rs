//! Constrained (ball, plane) and self-calibration: analytic Jacobians of the
//! residuals against central differences, and calibration on simulated data
//! with fixed seeds (`etalon_sim::demo::run_constrained`: ~1 mm / ~0.1 degree
//! errors, 0.01 mm play, a stylus off the wrist and a known link length).

use etalon::Chain;
use etalon::calibrate::Settings;
use etalon::data::Groups;
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::methods::constrained::{self, ConstrainedProblem, Constraint};
use etalon_sim::{self as simulate, ErrorLevels};
use etalon_sim::{demo, scenes};
use rand::SeedableRng;

fn groups(truth: &Chain, constraint: Constraint, seed: u64) -> Groups {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let xi = etalon::Robot::model(truth).xi();
    match constraint {
        Constraint::Ball => simulate::ball_groups(truth, &xi, 4, 15, 0.01e-3, &mut rng).map(|(g, _)| g),
        Constraint::Plane => simulate::plane_groups(truth, &xi, 4, 25, 0.01e-3, &mut rng).map(|(g, _)| g),
        Constraint::Same { orientation } => simulate::same_pose_groups(
            truth,
            &xi,
            25,
            3,
            orientation,
            Sigmas {
                pos: 0.01e-3,
                rot: 0.002f64.to_radians(),
            },
            &mut rng,
        ),
    }
    .expect("simulated")
}

#[test]
fn residual_jacobians_match_central_differences() {
    let nominal = scenes::stylus_model("puma560").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let truth = Chain::new(simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng));
    let robot = Chain::new(nominal.clone());
    for constraint in [
        Constraint::Ball,
        Constraint::Plane,
        Constraint::Same { orientation: true },
        Constraint::Same { orientation: false },
    ] {
        let data = groups(&truth, constraint, 5);
        let (extras, frames) = constrained::initial_extras(&robot, &data, constraint, &nominal.xi());
        let mut full: Vec<f64> = nominal.xi().into_iter().chain(extras).collect();
        // Move the extras off their fitted start so that no term vanishes.
        for v in full[nominal.n_free()..].iter_mut() {
            *v += 0.003;
        }
        let active: Vec<usize> = (0..full.len()).collect();
        let pr = ConstrainedProblem::new(
            &robot,
            &data,
            constraint,
            active,
            full.clone(),
            frames,
            Sigmas { pos: 1e-3, rot: 1e-3 },
        );
        // Residuals are whitened by 1 mm: entries are O(1e3); the central
        // difference errs by ~1e-6 relative here, a wrong axis or sign by O(1).
        let worst = etalon_tests::worst_jacobian_error(&pr, &pr.x0(), |_, _| 1e-6);
        assert!(
            worst < 1e-5,
            "{constraint:?}: Jacobian differs from central differences by {worst:e}"
        );
    }
}

fn check(robot: &'static str, method: Method, seed: u64) {
    let o = demo::run_constrained(robot, method, seed).expect("runs");
    let cal = &o.calibration;
    println!(
        "{robot} {method}: {} configurations, {} of {} identifiable, held-out {:.4} mm -> {:.4} mm",
        o.rows,
        cal.identifiability.rank(),
        cal.names.len(),
        o.holdout.0 * 1e3,
        o.holdout.1 * 1e3
    );
    assert!(cal.accepted(), "{:?} {:?}", cal.stop, cal.warning);
    assert!(o.holdout.0 > 1e-3, "the nominal robot should be millimetres off");
    // The play is 0.01 mm; with 60 to 150 equations for 25 to 45 unknowns
    // the estimate's noise maps to about 0.01 to 0.04 mm of held-out error
    // (measured), so 0.1 mm is met with margin, while a wrong Jacobian, a
    // free gauge or an unhandled scale gives millimetres or more.
    assert!(o.holdout.1 < 0.1e-3, "{robot} {method}: held-out {} m", o.holdout.1);
    assert!(
        cal.notes.iter().any(|n| n.contains("no external frame is measured")),
        "{:?}",
        cal.notes
    );
    // The true identifiable robot parameters against the reported standard
    // deviations, the truth in identifiable form (the same fit on a
    // noise-free copy of the data). With 23 to 31 correlated parameters a
    // correct implementation has one beyond 3 sigma for about one seed in
    // ten (measured over seeds 100..130: 0 to 3 of 30 per case, none beyond
    // 4.0), so the fixed seeds here are held to 4;
    // `grouped_standard_deviations_are_calibrated` checks the deviations
    // over many seeds.
    let zs = o.z_scores();
    let (worst, name) = zs
        .iter()
        .map(|(n, z)| (z.abs(), n.clone()))
        .fold((0.0, String::new()), |a, b| if b.0 > a.0 { b } else { a });
    let mean_sq = zs.iter().map(|(_, z)| z * z).sum::<f64>() / zs.len() as f64;
    let (d2, dof) = o.chi_square().expect("a covariance");
    println!(
        "  worst |z| {worst:.2} ({name}), mean z^2 {mean_sq:.2} over {}, d^2/k {:.3} (k = {dof})",
        zs.len(),
        d2 / dof as f64
    );
    assert!(
        worst < 4.0,
        "{robot} {method}: {name} is {worst:.2} standard deviations from the truth"
    );
    assert!((0.3..3.0).contains(&mean_sq), "{robot} {method}: mean z^2 {mean_sq}");
    // The whole estimate (robot and centres or planes) through the reported
    // covariance: d^2 is chi-square with k degrees of freedom when it is
    // right (mean d^2/k 0.95 to 1.12 over seeds 100..120 per case; 2.5 is
    // beyond the 0.9999 quantile for k = 23). Truth centres taken from the
    // data instead of the seats gave 4 to 5.5.
    assert!(d2 / (dof as f64) < 2.5, "{robot} {method}: d^2/k = {}", d2 / dof as f64);
}

#[test]
fn ball_puma560() {
    check("puma560", Method::Ball, 1);
}
#[test]
fn ball_panda() {
    check("panda", Method::Ball, 2);
}
#[test]
fn plane_puma560() {
    check("puma560", Method::Plane, 3);
}
#[test]
fn plane_panda() {
    check("panda", Method::Plane, 6);
}
#[test]
fn self_calibration_puma560() {
    check("puma560", Method::SelfPose, 4);
}
#[test]
fn self_calibration_panda() {
    check("panda", Method::SelfPose, 5);
}

/// Over 10 seeds each of the Panda with ball and plane contacts (the cases
/// with the longest stylus lever on the last joint) the z-scores have mean
/// square near 1 and no tail: measured 0.98 and 1.20 (seeds 300..310), 4 of
/// 620 beyond 3 sigma, none beyond 4.0. A covariance off by 2 in variance
/// gives 0.5 or 2; a truth mapped to first order only through the tool
/// tilt's absorption (the first version) gave 1.26 with |z| up to 7.4.
#[test]
fn grouped_standard_deviations_are_calibrated() {
    let mut zs = Vec::new();
    let mut chi = Vec::new();
    let (mut actual, mut predicted) = (0.0, 0.0);
    for method in [Method::Ball, Method::Plane] {
        for seed in 300..310 {
            let o = demo::run_constrained("panda", method, seed).expect("runs");
            zs.extend(
                o.z_scores()
                    .into_iter()
                    .map(|(n, z)| (format!("{method} seed {seed} {n}"), z)),
            );
            let (d2, dof) = o.chi_square().expect("a covariance");
            chi.push(d2 / dof as f64);
            // The predicted position uncertainty against the true error of
            // the calibrated robot, both with the unseen placement held.
            let cal = &o.calibration;
            let robot = Chain::new(cal.model.clone());
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let configs = simulate::random_configurations(&cal.model, 50, &mut rng);
            let cov = cal
                .covariance
                .as_ref()
                .and_then(|c| c.restricted(|k| k < cal.p))
                .expect("a covariance");
            let pt = etalon::Robot::prepare(&robot, &o.truth_identifiable[..cal.p]);
            let (a, p) =
                etalon_tests::position_error_and_prediction(&robot, &cal.estimate[..cal.p], &cov, &configs, |_, q| {
                    etalon::Robot::pose(&robot, &pt, q).pos
                });
            actual += a;
            predicted += p;
        }
    }
    let position_ratio = actual / predicted;
    let mean_chi = chi.iter().sum::<f64>() / chi.len() as f64;
    let mean_sq = zs.iter().map(|(_, z)| z * z).sum::<f64>() / zs.len() as f64;
    let beyond3 = zs.iter().filter(|(_, z)| z.abs() > 3.0).count();
    let (worst, name) = zs
        .iter()
        .map(|(n, z)| (z.abs(), n.as_str()))
        .fold((0.0, ""), |a, b| if b.0 > a.0 { b } else { a });
    println!(
        "mean z^2 {mean_sq:.3} over {}, {beyond3} beyond 3, worst {worst:.2} ({name}); mean d^2/k {mean_chi:.3}",
        zs.len()
    );
    // 20 draws of d^2/k with k = 43: the mean has a standard deviation of 0.05.
    assert!((0.8..1.25).contains(&mean_chi), "mean d^2/k {mean_chi:.3}");
    println!("true / predicted mean square position error {position_ratio:.3}");
    assert!(
        (0.6..1.6).contains(&position_ratio),
        "true / predicted position variance {position_ratio:.3}"
    );
    assert!((0.7..1.4).contains(&mean_sq), "mean z^2 {mean_sq:.3}");
    // Expected under a correct covariance: 0.27 % beyond 3, 0.2 % of
    // seeds-sets with any beyond 4.5.
    assert!(
        beyond3 * 100 <= 2 * zs.len(),
        "{beyond3} of {} beyond 3 sigma",
        zs.len()
    );
    assert!(worst < 4.5, "{name}: {worst:.2} standard deviations from the truth");
}

#[test]
fn without_a_length_reference_one_is_chosen_and_said() {
    let nominal = etalon_robots::model("puma560").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let truth = Chain::new(simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng));
    let data = groups(&truth, Constraint::Ball, 8);
    let cal = constrained::calibrate(&Chain::new(nominal), &data, Constraint::Ball, &[], &Settings::default()).unwrap();
    assert!(
        cal.notes
            .iter()
            .any(|n| n.contains("cannot see the robot's scale") && n.contains("j3.d")),
        "{:?}",
        cal.notes
    );
}

#[test]
fn a_group_of_one_row_is_an_error_naming_its_line() {
    let model = etalon_robots::model("puma560").unwrap();
    let t = etalon::data::Table::parse(
        "ball,q1,q2,q3,q4,q5,q6\na,0,0,0,0,0,0\na,1,0,0,0,0,0\nb,0,1,0,0,0,0\n",
        "b.csv",
    )
    .unwrap();
    let e = Groups::from_table(&t, &model, "ball").unwrap_err();
    assert_eq!(e.line, Some(4));
    assert!(e.to_string().contains("ball `b` has a single row"), "{e}");
}

/// The length reference as a known distance between two ball centres: no
/// length is fixed in the robot file, and the scale comes out right.
#[test]
fn a_known_ball_distance_sets_the_scale() {
    let o = demo::run_ball_distance("puma560", 1).expect("runs");
    let cal = &o.calibration;
    println!(
        "ball distance: held-out {:.4} mm -> {:.4} mm",
        o.holdout.0 * 1e3,
        o.holdout.1 * 1e3
    );
    assert!(cal.accepted(), "{:?} {:?}", cal.stop, cal.warning);
    assert!(
        !cal.notes.iter().any(|n| n.contains("cannot see the robot's scale")),
        "{:?}",
        cal.notes
    );
    assert!(
        cal.notes.iter().any(|n| n.contains("length reference: the distance")),
        "{:?}",
        cal.notes
    );
    // The same bound as with a known link length.
    assert!(o.holdout.1 < 0.1e-3, "held-out {} m", o.holdout.1);
    // The reference is exact: the fitted centres are the given distance
    // apart, not a compromise with the ball residuals (weighted like one
    // coordinate it came out 0.1 % short on real data).
    let centre = |label: &str| {
        let at = |c: &str| {
            cal.names
                .iter()
                .position(|n| *n == format!("ball[{label}].{c}"))
                .unwrap()
        };
        etalon::nalgebra::Vector3::new(cal.estimate[at("x")], cal.estimate[at("y")], cal.estimate[at("z")])
    };
    let data_labels: Vec<String> = cal
        .names
        .iter()
        .filter_map(|n| {
            n.strip_prefix("ball[")
                .and_then(|r| r.split(']').next())
                .map(str::to_string)
        })
        .collect();
    // The first two balls (three names each in the vector).
    let (a, b) = (&data_labels[0], &data_labels[3]);
    let fitted = (centre(a) - centre(b)).norm();
    let given = o.reference_distance.expect("a distance was given");
    assert!((fitted - given).abs() < 1e-9, "fitted {fitted} m, given {given} m");
}

/// A ball-tipped tool 7 mm off the last axis whose nominal puts it on the
/// axis, in two sockets 50 mm apart (the length reference), 30 contacts
/// each, gears free (the schema's default): what one placement of a socket
/// plate gives. At the nominal the last gear has no effect; at the
/// estimate it has, and is fitted.
fn ball_plate(
    seed: u64,
    levels: &ErrorLevels,
    play: f64,
) -> (
    etalon::calibrate::Calibration<constrained::ConstrainedFit>,
    Vec<f64>,
    f64,
) {
    use etalon::Robot;
    use etalon::methods::constrained::BallDistance;
    let yaml = etalon_robots::yaml("panda").unwrap();
    let text: String = yaml
        .lines()
        .filter(|l| !l.starts_with("tool:"))
        .map(|l| format!("{l}\n"))
        .collect::<String>()
        + "tool: { r: 0.2 }\n";
    let nominal = etalon::Model::from_yaml_str(&text, "panda").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut truth_model = simulate::perturb(&nominal, levels, &mut rng);
    let at = etalon::model::ParamRef::Tool(etalon::model::ParamKind::D);
    truth_model.set_value(at, truth_model.value(at) + 0.007);
    let truth = Chain::new(truth_model.clone());
    let xi_true = truth_model.xi();
    let prep = truth.prepare(&xi_true);
    let q = simulate::random_configurations(&nominal, 1, &mut rng).remove(0);
    let c1 = truth.pose(&prep, &q).pos;
    let c2 = c1 + etalon::nalgebra::Vector3::new(0.05, 0.0, 0.0);
    let data = simulate::ball_groups_at(&truth, &xi_true, &[c1, c2], 30, play, &mut rng).expect("reachable");
    let robot = Chain::new(nominal.clone());
    let distance = BallDistance {
        a: "1".into(),
        b: "2".into(),
        distance: 0.05,
        sigma: None,
    };
    let cal = constrained::calibrate(&robot, &data, Constraint::Ball, &[distance], &Settings::default()).unwrap();
    // Held out: new contacts in the same sockets, their distance from the
    // fitted centres (the spread the calibrated model leaves).
    let new = simulate::ball_groups_at(&truth, &xi_true, &[c1, c2], 20, play, &mut rng).expect("reachable");
    let fitted = Chain::new(cal.model.clone());
    let pf = fitted.prepare(&cal.model.xi());
    let centre = |g: usize| {
        let at = |c: &str| {
            cal.names
                .iter()
                .position(|n| *n == format!("ball[{}].{c}", g + 1))
                .unwrap()
        };
        etalon::nalgebra::Vector3::new(cal.estimate[at("x")], cal.estimate[at("y")], cal.estimate[at("z")])
    };
    let mut ss = 0.0;
    for g in 0..new.n_groups() {
        for i in new.members(g) {
            ss += (fitted.pose(&pf, &new.q[i]).pos - centre(g)).norm_squared();
        }
    }
    let held_out = (ss / new.len() as f64).sqrt();
    (cal, xi_true, held_out)
}

/// Issue 11, items 2 and 3: the last axis's gear hidden at the start is
/// identified at the estimate where the data show it, and the fit reaches
/// the noise either way.
#[test]
fn a_ball_tool_off_the_last_axis_identifies_its_gear() {
    let play = 0.02e-3;
    let mut identified = 0;
    for seed in 1..=5u64 {
        let (cal, truth, held_out) = ball_plate(seed, &ErrorLevels::default(), play);
        let at = |n: &str| cal.names.iter().position(|x| x == n).unwrap();
        let g7 = at("j7.gear");
        let sd = cal.std[g7].unwrap_or(f64::NAN);
        println!(
            "seed {seed}: residual {:.4} mm, held-out {:.4} mm, j7.gear {:.5} +- {:.5} (true {:.5})",
            cal.extra.residual_rms.1 * 1e3,
            held_out * 1e3,
            cal.estimate[g7],
            sd,
            truth[g7]
        );
        assert!(cal.accepted(), "seed {seed}: {:?} {:?}", cal.stop, cal.warning);
        // Judged at the nominal alone, the gear stayed at 1 (residual
        // 0.018-0.029 mm: its 0.1 % times a 7 mm lever is left in them).
        // Judged again, it is fitted where the score test sees it (seeds
        // 2, 3 and 5; seeds 1 and 4, true errors 0.09 % and 0.05 %: p =
        // 0.10 and 0.35 with the sixth joint's offset and the last alpha).
        let judged = cal
            .notes
            .iter()
            .find(|n| n.contains("judged again at the estimate") && n.contains("j7.gear"));
        assert!(judged.is_some(), "seed {seed}: {:?}", cal.notes);
        if cal.identified.contains(&g7) {
            identified += 1;
            assert!((cal.estimate[g7] - truth[g7]).abs() < 4.0 * sd, "seed {seed}");
        } else {
            assert!(
                judged.is_some_and(|n| n.contains("score test")),
                "seed {seed}: {judged:?}"
            );
        }
        assert!(
            cal.extra.residual_rms.1 < 1.1 * play,
            "seed {seed}: {}",
            cal.extra.residual_rms.1
        );
        assert!(held_out < 0.05e-3, "seed {seed}: held-out {held_out} m");
    }
    assert!(identified >= 3, "the gear was fitted in {identified} of 5 seeds");
}

/// The analysis at the estimate keeps what was fitted: with 3 mm / 0.3
/// degree errors (seed 17) it once traded `tool.d` for the equivalent
/// `j7.theta`, moved the 7 mm offset onto angles at first order and ended
/// at 0.59 mm with j6.theta turned by pi and j7.gear -0.96.
#[test]
fn judging_again_at_the_estimate_keeps_what_was_fitted() {
    let levels = ErrorLevels {
        length: 3e-3,
        angle: 0.3f64.to_radians(),
        gear: 3e-3,
    };
    let play = 0.05e-3;
    let (cal, _, held_out) = ball_plate(17, &levels, play);
    println!(
        "residual {:.4} mm, held-out {:.4} mm",
        cal.extra.residual_rms.1 * 1e3,
        held_out * 1e3
    );
    assert!(cal.accepted(), "{:?} {:?}", cal.stop, cal.warning);
    let tool_d = cal.names.iter().position(|x| x == "tool.d").unwrap();
    assert!(cal.identified.contains(&tool_d), "{:?}", cal.notes);
    assert!(cal.extra.residual_rms.1 < 1.1 * play, "{}", cal.extra.residual_rms.1);
    assert!(held_out < 0.1e-3, "held-out {held_out} m");
}

/// The per-configuration errors the plots draw are the consistency the
/// holdout reports, configuration by configuration: their RMS is its RMS
/// (ball and same pose: distances from the centre; plane: from the best
/// plane), and they see the play: a wrong plane normal or centre would not.
#[test]
fn configuration_errors_are_the_consistency_per_configuration() {
    let truth = Chain::new(scenes::stylus_model("puma560").unwrap());
    for (constraint, seed) in [
        (Constraint::Ball, 1),
        (Constraint::Plane, 2),
        (Constraint::Same { orientation: false }, 3),
    ] {
        let g = groups(&truth, constraint, seed);
        let xi = etalon::Robot::model(&truth).xi();
        let e = constrained::configuration_errors(&truth, &xi, &g, constraint);
        let c = constrained::consistency(&truth, &xi, &g, constraint);
        let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt();
        assert_eq!(e.len(), g.len());
        assert!(
            (rms - c.pos_rms).abs() < 1e-12 * c.pos_rms.max(1e-9),
            "{constraint:?}: {rms} against {}",
            c.pos_rms
        );
        assert!(c.pos_rms > 0.0, "{constraint:?}: the play is seen");
    }
}

/// The problem with its structure hidden: solved on the dense factor.
struct Dense<'a, P: etalon::solve::Problem>(&'a P);

impl<P: etalon::solve::Problem> etalon::solve::Problem for Dense<'_, P> {
    fn n_blocks(&self) -> usize {
        self.0.n_blocks()
    }
    fn block_rows(&self) -> usize {
        self.0.block_rows()
    }
    fn n_unknowns(&self) -> usize {
        self.0.n_unknowns()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        self.0.residuals(x, r)
    }
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut etalon::solve::BlockVisitor<'_>) {
        self.0.linearize(x, blocks, visit)
    }
}

/// The solver eliminates each ball's centre and each plane's unknowns group
/// by group (the Schur complement, `etalon::solve::Arrow`), so that time
/// grows linearly with the groups. The same problems with the structure
/// hidden, on the dense factor: the same identifiable set, estimate and
/// covariance (to rounding). Balls with and without a known distance (which
/// ties two centres to the shared unknowns), planes; 300 and more blocks,
/// past the two-thread split.
#[test]
fn eliminating_the_groups_unknowns_matches_the_dense_solve() {
    use etalon::identify;
    use etalon::solve::{Arrow, Loss, Options, Problem, Triangular, levenberg_marquardt};
    let nominal = scenes::stylus_model("puma560").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let truth_model = simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng);
    let truth = Chain::new(truth_model.clone());
    let robot = Chain::new(nominal.clone());
    let xi = nominal.xi();
    for (constraint, tie) in [
        (Constraint::Ball, false),
        (Constraint::Ball, true),
        (Constraint::Plane, false),
    ] {
        let (data, centres) = match constraint {
            Constraint::Ball => simulate::ball_groups(&truth, &truth_model.xi(), 20, 15, 0.01e-3, &mut rng),
            _ => simulate::plane_groups(&truth, &truth_model.xi(), 12, 25, 0.01e-3, &mut rng),
        }
        .expect("simulated");
        let (extras, frames) = constrained::initial_extras(&robot, &data, constraint, &xi);
        let full: Vec<f64> = xi.iter().chain(&extras).copied().collect();
        let gauge = constrained::gauge_parameters(&nominal, constraint);
        let reference = constrained::longest_joint_length(&nominal).unwrap();
        let candidates: Vec<usize> = (0..full.len())
            .filter(|c| !gauge.contains(c) && *c != reference)
            .collect();
        let problem = |active: Vec<usize>| {
            let sigmas = Sigmas {
                pos: 0.01e-3,
                rot: 1e-3,
            };
            let mut pr =
                ConstrainedProblem::new(&robot, &data, constraint, active, full.clone(), frames.clone(), sigmas);
            if tie {
                let at = |k: usize| match centres[k] {
                    simulate::Seat::Ball(c) => c,
                    _ => unreachable!("balls"),
                };
                pr.distance = vec![(0, 1, (at(0) - at(1)).norm(), None)];
            }
            pr
        };
        let label = format!("{constraint:?}, distance {tie}");
        // What is identifiable, with the groups eliminated and without.
        let pr = problem(candidates.clone());
        let x0 = pr.x0();
        let st = pr.structure().expect("grouped unknowns");
        assert_eq!(st.groups.len(), data.n_groups() - if tie { 2 } else { 0 }, "{label}");
        let (arrow, ..) = Arrow::factor(&pr, &std::sync::Arc::new(st), &x0, Loss::Squared);
        let names: Vec<String> = candidates.iter().map(|c| format!("u{c}")).collect();
        // Alike and with typical errors that differ between unknowns.
        let typical: Vec<f64> = candidates.iter().map(|c| 1e-3 * (1 + c % 3) as f64).collect();
        let mut t = Triangular::new(candidates.len());
        pr.linearize(&x0, 0..pr.n_blocks(), &mut |_, r, j| t.add(j, r, 1.0));
        t.finish();
        for typical in [&[][..], &typical] {
            let by_groups =
                identify::analyse_arrow(&arrow, &names, typical, data.len(), 1e-8, &[]).expect("well-posed groups");
            let whole = identify::analyse(&t.r(), &names, typical, data.len(), 1e-8);
            assert_eq!(by_groups.kept, whole.kept, "{label}");
        }
        let by_groups = identify::analyse_arrow(&arrow, &names, &[], data.len(), 1e-8, &[]).expect("well-posed groups");
        let whole = identify::analyse(&t.r(), &names, &[], data.len(), 1e-8);
        let dropped = |id: &identify::Identifiability| id.dropped.iter().map(|d| d.index).collect::<Vec<_>>();
        assert!(
            !whole.dropped.is_empty() && dropped(&by_groups) == dropped(&whole),
            "{label}"
        );
        // The fit of what is identifiable.
        let active: Vec<usize> = whole.kept.iter().map(|&k| candidates[k]).collect();
        let pr = problem(active.clone());
        let sa = levenberg_marquardt(&pr, &pr.x0(), Loss::Squared, &Options::default());
        let sd = levenberg_marquardt(&Dense(&pr), &pr.x0(), Loss::Squared, &Options::default());
        assert!(
            sa.stop.converged() && sd.stop.converged(),
            "{label}: {:?} {:?}",
            sa.stop,
            sd.stop
        );
        assert!(matches!(sa.factor, etalon::solve::Factor::Arrow(_)), "{label}");
        let index: Vec<usize> = (0..active.len()).collect();
        let ca = sa.factor.covariance(1.0, &index).expect("regular");
        let cd = sd.factor.covariance(1.0, &index).expect("regular");
        for c in 0..active.len() {
            let std = cd.matrix[(c, c)].sqrt();
            assert!(
                (sa.x[c] - sd.x[c]).abs() < 1e-6 * std,
                "{label}: unknown {c} differs by {:e} std",
                (sa.x[c] - sd.x[c]).abs() / std
            );
            for d in 0..active.len() {
                let scale = (cd.matrix[(c, c)] * cd.matrix[(d, d)]).sqrt();
                assert!(
                    (ca.matrix[(c, d)] - cd.matrix[(c, d)]).abs() < 1e-8 * scale,
                    "{label}: covariance {c} {d}"
                );
            }
        }
    }
}

/// One estimated weight (ball, plane) does not move the estimate, so the
/// weight reported is the a posteriori one at the optimum: near the
/// simulated play (0.01 mm), with a variance factor of 1. It was the
/// estimate of a loose first pass: on planes that take a few dozen
/// iterations, 1.9e-4 m against residuals of 1.1e-5 m.
#[test]
fn a_single_estimated_weight_is_the_data_s_at_the_optimum() {
    let nominal = scenes::stylus_model("puma560").unwrap();
    let robot = Chain::new(nominal.clone());
    for constraint in [Constraint::Ball, Constraint::Plane] {
        let (mut sum, mut worst, seeds) = (0.0, 0.0f64, 8);
        for seed in 1..=seeds {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(40 + seed);
            let truth = Chain::new(simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng));
            let data = groups(&truth, constraint, 60 + seed);
            let cal = constrained::calibrate(&robot, &data, constraint, &[], &Settings::default()).expect("calibrates");
            assert!(
                cal.weights_estimated && (cal.variance_factor - 1.0).abs() < 1e-12,
                "{constraint:?}"
            );
            let ratio = cal.weights.pos / 0.01e-3;
            sum += ratio * ratio;
            worst = worst.max((ratio - 1.0).abs());
        }
        let rms = (sum / seeds as f64).sqrt();
        println!("{constraint:?}: estimated sigma / play, RMS {rms:.3}, worst off by {worst:.3}");
        assert!((rms - 1.0).abs() < 0.15 && worst < 0.4, "{constraint:?}: {rms} {worst}");
    }
}
