//! Constrained (ball, plane) and self-calibration: analytic Jacobians of the
//! residuals against central differences, and calibration on simulated data
//! with fixed seeds.

use etalon::calibrate::Settings;
use etalon::data::Groups;
use etalon::methods::classical::{Sigmas, register};
use etalon::methods::constrained::{self, Constraint, GroupProblem};
use etalon::simulate::{self, ErrorLevels};
use etalon::solve::Problem;
use etalon::{Chain, Model, Robot};
use rand::SeedableRng;

/// A bundled robot with a stylus 50 mm sideways and 100 mm out of the
/// flange (what makes the wrist visible to contacts), its length out of the
/// flange known (fixed).
fn with_stylus(name: &str) -> Model {
    with_stylus_fixing(name, "tool.r")
}

/// The same, fixing `reference` (a known length) instead of the stylus.
fn with_stylus_fixing(name: &str, reference: &str) -> Model {
    let mut yaml = etalon::bundled::yaml(name).unwrap().to_string();
    let tool_line = yaml.lines().find(|l| l.starts_with("tool:")).map(str::to_string);
    let (d, r) = match name {
        "panda" => (0.05, 0.107 + 0.1),
        _ => (0.05, 0.1),
    };
    let new = format!("tool: {{ d: {d}, r: {r} }}");
    yaml = match tool_line {
        Some(l) => yaml.replace(&l, &new),
        None => format!("{yaml}{new}\n"),
    };
    yaml.push_str(&format!("fixed: [{reference}]\n"));
    Model::from_yaml_str(&yaml, name).unwrap()
}

fn groups(truth: &Chain, constraint: Constraint, seed: u64) -> Groups {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let xi = truth.model().xi();
    match constraint {
        Constraint::Ball => simulate::ball_groups(truth, &xi, 4, 15, 0.01e-3, &mut rng),
        Constraint::Plane => simulate::plane_groups(truth, &xi, 4, 25, 0.01e-3, &mut rng),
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
    let nominal = with_stylus("puma560");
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
        let pr = GroupProblem::new(
            &robot,
            &data,
            constraint,
            active,
            full.clone(),
            frames,
            Sigmas { pos: 1e-3, rot: 1e-3 },
        );
        let (m, n) = (pr.n_residuals(), pr.n_unknowns());
        let mut jac = vec![0.0; m * n];
        let b = pr.block_rows();
        pr.linearize(&pr.x0(), 0..pr.n_blocks(), &mut |k, _, j| {
            for row in 0..b {
                jac[(k * b + row) * n..(k * b + row + 1) * n].copy_from_slice(&j[row * n..(row + 1) * n]);
            }
        });
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for c in 0..n {
            let mut x = pr.x0();
            x[c] += h;
            let mut rp = vec![0.0; m];
            pr.residuals(&x, &mut rp);
            x[c] -= 2.0 * h;
            let mut rm = vec![0.0; m];
            pr.residuals(&x, &mut rm);
            for row in 0..m {
                let fd = (rp[row] - rm[row]) / (2.0 * h);
                // Residuals are whitened by 1 mm: entries are O(1e3); the
                // central difference errs by ~1e-6 relative here.
                worst = worst.max((fd - jac[row * n + c]).abs() / (1.0 + fd.abs()));
            }
        }
        assert!(
            worst < 1e-5,
            "{constraint:?}: Jacobian differs from central differences by {worst:e}"
        );
    }
}

/// Held-out position error of `xi` against the truth, after the rigid
/// alignment these methods cannot see (the base frame).
fn aligned_holdout(robot: &Chain, xi: &[f64], truth: &Chain, seed: u64) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let configs = simulate::configurations(robot.model(), 200, &mut rng);
    let (pm, pt) = (robot.prepare(xi), truth.prepare(&truth.model().xi()));
    let a: Vec<_> = configs.iter().map(|q| robot.pose(&pm, q).pos).collect();
    let b: Vec<_> = configs.iter().map(|q| truth.pose(&pt, q).pos).collect();
    let t = register(&a, &b).expect("spread");
    (a.iter()
        .zip(&b)
        .map(|(p, q)| (t.transform_point(p) - q).norm_squared())
        .sum::<f64>()
        / a.len() as f64)
        .sqrt()
}

fn check(robot_name: &str, constraint: Constraint, seed: u64, bound: f64) {
    // The length reference: a known link length (the stylus is a weak one).
    let nominal = with_stylus_fixing(robot_name, if robot_name == "panda" { "j5.r" } else { "j3.d" });
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let truth = Chain::new(simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng));
    let data = groups(&truth, constraint, seed + 100);
    let robot = Chain::new(nominal.clone());
    let cal = constrained::calibrate(&robot, &data, constraint, &Settings::default()).expect("calibrates");
    // Compared on what the method can see: the gauge parameters (base frame,
    // and for the same pose the tool) take the truth's values, the rest of
    // the rigid placement is aligned.
    let gauge = constrained::gauge_parameters(&nominal, constraint);
    let mut seen = cal.estimate[..cal.p].to_vec();
    let mut nominal_seen = nominal.xi();
    for &k in &gauge {
        seen[k] = truth.model().xi()[k];
        nominal_seen[k] = truth.model().xi()[k];
    }
    let before = aligned_holdout(&robot, &nominal_seen, &truth, 9);
    let after = aligned_holdout(&robot, &seen, &truth, 9);
    println!(
        "{robot_name} {constraint:?}: {} rows, {} of {} identifiable, held-out {:.4} mm -> {:.4} mm, residual {:.2e} -> {:.2e}",
        data.len(),
        cal.identifiability.rank(),
        cal.names.len(),
        before * 1e3,
        after * 1e3,
        cal.residual_rms.0,
        cal.residual_rms.1
    );
    for n in &cal.notes {
        println!("  note: {n}");
    }
    println!(
        "  condition {:.3e}, smallest kept singular values {:?}",
        cal.identifiability.condition(),
        &cal.identifiability.kept_singular_values[cal.identifiability.kept_singular_values.len().saturating_sub(4)..]
    );
    println!(
        "  {}",
        cal.identifiability
            .dropped
            .iter()
            .map(|d| cal.identifiability.names[d.index].clone())
            .collect::<Vec<_>>()
            .join(" ")
    );
    assert!(cal.converged(), "{:?} {:?}", cal.stop, cal.warning);
    assert!(before > 1e-3, "the nominal robot should be millimetres off");
    assert!(
        after < bound,
        "{robot_name} {constraint:?}: held-out {after} m above {bound}"
    );
    // The base frame is invisible to all of these methods.
    assert!(
        cal.notes.iter().any(|n| n.contains("no external frame is measured")),
        "{:?}",
        cal.notes
    );
}

// Bounds: the seat play / docking repeatability is 0.01 mm; with 45 to 100
// equations for ~30 unknowns the estimate's noise maps to a few hundredths
// of a millimetre of held-out error, so 0.1 mm is a bound a correct
// implementation meets with margin and a wrong Jacobian or an unhandled
// scale (millimetres of error) does not.
#[test]
fn ball_puma560() {
    check("puma560", Constraint::Ball, 1, 0.1e-3);
}
#[test]
fn ball_panda() {
    check("panda", Constraint::Ball, 2, 0.1e-3);
}
#[test]
fn plane_puma560() {
    check("puma560", Constraint::Plane, 3, 0.1e-3);
}
#[test]
fn self_calibration_puma560() {
    check("puma560", Constraint::Same { orientation: true }, 4, 0.1e-3);
}
#[test]
fn self_calibration_panda() {
    check("panda", Constraint::Same { orientation: true }, 5, 0.1e-3);
}

#[test]
fn without_a_length_reference_one_is_chosen_and_said() {
    let nominal = Model::from_yaml_str(etalon::bundled::yaml("puma560").unwrap(), "puma560").unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(8);
    let truth = Chain::new(simulate::perturb(&nominal, &ErrorLevels::default(), &mut rng));
    let data = groups(&truth, Constraint::Ball, 8);
    let cal = constrained::calibrate(&Chain::new(nominal), &data, Constraint::Ball, &Settings::default()).unwrap();
    assert!(
        cal.notes
            .iter()
            .any(|n| n.contains("cannot see the robot's scale") && n.contains("j3.d")),
        "{:?}",
        cal.notes
    );
}
