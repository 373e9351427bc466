//! Compensated targets: the true robot driven by targets compensated with
//! the truth lands on the original targets; branches and the null space are
//! kept; every status is reached where it should be, and only there.

use etalon::compensate::{Options, Status, Target, compensate};
use etalon::model::Unit;
use etalon::nalgebra::Vector3;
use etalon::{Chain, Model, Robot};
use etalon_robots::{Panda, Puma560, Ur5e};
use etalon_tests::{random_readings, rng};
use rand::Rng;

/// A real robot: every parameter off by a calibration's size (1 mm, 1 mrad,
/// gears by 1e-3).
fn real(model: &Model, seed: u64) -> Chain {
    let mut r = rng(seed);
    let xi: Vec<f64> = model
        .free_params()
        .map(|p| {
            let s = match p.unit() {
                Unit::Length => 1e-3,
                Unit::Angle => 1e-3,
                Unit::Ratio => 1e-3,
            };
            model.value(p.at) + r.random_range(-s..=s)
        })
        .collect();
    Chain::new(model.with_xi(&xi))
}

/// A program taught on the nominal model: random readings inside the limits,
/// away from them by 10 %.
fn program(model: &Model, seed: u64, n: usize) -> Vec<Vec<f64>> {
    let mut r = rng(seed);
    let limits = model.reading_limits();
    (0..n)
        .map(|_| {
            let q = random_readings(model, &mut r);
            q.iter()
                .zip(&limits)
                .map(|(v, (lo, hi))| {
                    let m = 0.1 * (hi - lo);
                    v.clamp(lo + m, hi - m)
                })
                .collect()
        })
        .collect()
}

fn check_truth<R: Robot>(nominal: &R, seed: u64)
where
    R::Prepared: Sync,
{
    let m = nominal.model();
    let truth = real(m, seed);
    let np = nominal.prepare(&m.xi());
    let tp = truth.prepare(&truth.model().xi());
    let qs = program(m, seed + 1, 300);
    let targets: Vec<Target> = qs
        .iter()
        .map(|q| Target::pose(nominal.pose(&np, q), Some(q.clone())))
        .collect();
    let out = compensate(&truth, nominal, &targets, &Options::default());
    let mut worst: f64 = 0.0;
    let mut iters = 0;
    let mut checked = 0;
    let mut oks = 0;
    for ((c, t), q) in out.iter().zip(&targets).zip(&qs) {
        if c.status != Status::Ok {
            // Only close to a singularity (where a target may lie just out
            // of the real robot's reach, the arm nearly stretched), and it
            // says so.
            assert!(
                c.condition > 100.0 && matches!(c.status, Status::NearSingular | Status::Unreachable),
                "{}: {:e} m {:e} rad, cond {:e}, {} iterations",
                m.name,
                c.position_error,
                c.orientation_error,
                c.condition,
                c.iterations
            );
            continue;
        }
        let landed = truth.pose(&tp, &c.q);
        worst = worst
            .max((landed.pos - t.pose.pos).norm())
            .max(etalon::pose::rotation_angle(&(landed.rot.transpose() * t.pose.rot)));
        // The filtered target is what the nominal controller reaches with q.
        assert!((c.filtered.pos - nominal.pose(&np, &c.q).pos).norm() < 1e-15);
        // Same branch: no reading moves by more than a small angle (another
        // shoulder, elbow or wrist solution is a large fraction of a turn
        // away; near the wrist singularity millimetres take degrees).
        // Away from singularities: the nominal controller, aiming at the
        // filtered target from where it would have been, chooses q (the same
        // branch), and the readings move by little (another shoulder, elbow
        // or wrist solution is a large part of a turn away).
        // (A redundant arm's controller has its own rule for the self-motion:
        // the null-space test below holds the Panda to the nearest solution.)
        if c.condition < 100.0 && c.q.len() == 6 {
            let ik = etalon::ik::Options {
                max_iterations: 500,
                ..Default::default()
            };
            let chosen =
                etalon::ik::solve(nominal, &np, &c.filtered, q, etalon::ik::Target::Pose, &ik).expect("nominal IK");
            let gap = chosen.iter().zip(&c.q).fold(0.0f64, |g, (a, b)| g.max((a - b).abs()));
            assert!(
                gap < 1e-6,
                "{}: the controller would choose another solution ({gap:e} rad away)",
                m.name
            );
            checked += 1;
        }
        if c.condition < 100.0 {
            for (a, b) in c.q.iter().zip(q) {
                assert!((a - b).abs() < 0.2, "{} jumped from {b} to {a}", m.name);
            }
        }
        iters += c.iterations;
        oks += 1;
    }
    assert!(worst < 1e-9, "{}: the true robot misses by {worst:e}", m.name);
    assert!(
        out.iter().filter(|c| c.status == Status::Ok).count() > 280,
        "{}",
        m.name
    );
    let mean = iters as f64 / oks as f64;
    eprintln!(
        "{}: {oks} ok of 300, {checked} well conditioned, {mean:.2} iterations per target",
        m.name
    );
    // Newton from the nominal solution: a few steps; a redundant arm adds
    // the self-motion back to the nominal solution.
    let bound = if m.n_readings() > 6 { 12.0 } else { 4.0 };
    assert!(mean <= bound, "{}: {mean} iterations per target", m.name);
    assert!(
        m.n_readings() > 6 || checked > 150,
        "{}: {checked} rows well conditioned",
        m.name
    );
}

#[test]
fn the_truth_puts_the_real_robot_on_the_targets() {
    check_truth(&Puma560, 1);
    check_truth(&Ur5e, 2);
    check_truth(&Panda, 3);
}

#[test]
fn a_redundant_arm_keeps_its_null_space_position() {
    let m = Panda.model();
    let truth = real(m, 5);
    let np = Panda.prepare(&m.xi());
    for q in program(m, 6, 20) {
        let t = Target::pose(Panda.pose(&np, &q), Some(q.clone()));
        let c = &compensate(&truth, &Panda, &[t], &Options::default())[0];
        assert_eq!(
            c.status,
            Status::Ok,
            "{:e} m {:e} rad, cond {:e}, {} iterations",
            c.position_error,
            c.orientation_error,
            c.condition,
            c.iterations
        );
        // Nearest to the hint: q* - q is orthogonal to the null space of J.
        let tp = truth.prepare(&truth.model().xi());
        let mut jac = vec![[0.0; 6]; 7];
        truth.pose_joint_jacobian(&tp, &c.q, &mut jac);
        let j = etalon::nalgebra::DMatrix::from_fn(6, 7, |r, k| jac[k][r]);
        let e = (j.transpose() * &j).symmetric_eigen();
        let imin = e.eigenvalues.imin();
        let null = e.eigenvectors.column(imin).into_owned();
        let d = etalon::nalgebra::DVector::from_iterator(7, c.q.iter().zip(&q).map(|(a, b)| a - b));
        assert!(
            null.dot(&d).abs() < 1e-9 * d.norm().max(1e-6),
            "drifted along the null space by {}",
            null.dot(&d)
        );
    }
}

#[test]
fn every_status_where_it_belongs() {
    let m = Puma560.model();
    let truth = real(m, 9);
    let np = Puma560.prepare(&m.xi());
    let q = vec![0.3, -0.6, 0.4, 0.2, 0.8, -0.3];
    let good = Target::pose(Puma560.pose(&np, &q), Some(q.clone()));
    // 10 m away: unreachable, and the best try is reported.
    let mut far = good.clone();
    far.pose.pos += Vector3::new(10.0, 0.0, 0.0);
    // The wrist nearly straight (q5 = 1e-4 rad): reachable but ill conditioned.
    let mut qs = q.clone();
    qs[4] = 1e-4;
    let singular = Target::pose(Puma560.pose(&np, &qs), Some(qs.clone()));
    let out = compensate(&truth, &Puma560, &[good.clone(), far, singular], &Options::default());
    assert_eq!(out[0].status, Status::Ok, "{:?}", out[0]);
    assert_eq!(out[1].status, Status::Unreachable);
    assert!(out[1].position_error > 1.0);
    assert_eq!(out[2].status, Status::NearSingular, "{:?}", out[2]);
    // A limit right at the nominal solution: the calibrated one lies past it.
    let sol = out[0].q.clone();
    let k = (0..6)
        .max_by(|&a, &b| (sol[a] - q[a]).abs().total_cmp(&(sol[b] - q[b]).abs()))
        .unwrap();
    let mut tight = truth.model().clone();
    let j = tight.moving_joints()[k];
    tight.joints[j].limits = Some(if sol[k] > q[k] {
        (q[k] - 1.0, q[k])
    } else {
        (q[k], q[k] + 1.0)
    });
    let out = compensate(&Chain::new(tight), &Puma560, &[good], &Options::default());
    assert_eq!(out[0].status, Status::Limit, "{:?}", out[0]);
}

#[test]
fn without_joint_values_each_target_starts_from_the_previous_solution() {
    // A smooth path: each target near the last, the first near the middle.
    let m = Puma560.model();
    let truth = real(m, 11);
    let np = Puma560.prepare(&m.xi());
    let targets: Vec<Target> = (0..50)
        .map(|i| {
            let s = i as f64 / 50.0;
            let q = [0.2 * s, -0.5 + 0.3 * s, 0.3, 0.1, 0.6 + 0.2 * s, 0.0];
            Target::pose(Puma560.pose(&np, &q), None)
        })
        .collect();
    let out = compensate(&truth, &Puma560, &targets, &Options::default());
    let tp = truth.prepare(&truth.model().xi());
    for (c, t) in out.iter().zip(&targets) {
        assert_eq!(c.status, Status::Ok, "{c:?}");
        assert!((truth.pose(&tp, &c.q).pos - t.pose.pos).norm() < 1e-9);
    }
}

#[test]
fn a_calibrated_model_compensates_to_its_held_out_error() {
    use etalon::methods::Method;
    use etalon_sim::demo::{self, Scenario};
    let o = demo::run(&Scenario::standard("puma560", Method::Pose), 21).expect("calibration runs");
    let cal = Chain::new(o.calibration.model.with_xi(o.calibration.xi()));
    let truth = Chain::new(o.truth.clone());
    let tp = truth.prepare(&o.truth.xi());
    // Targets in the tracker's frame where the nominal model puts them
    // (registered, as a program taught on the nominal model would be), at
    // the held-out configurations.
    let nominal = Chain::new(o.calibration.model.with_xi(o.calibration.xi_start()));
    let nprep = nominal.prepare(&nominal.model().xi());
    let (qs, _) = &o.test;
    let targets: Vec<Target> = qs
        .iter()
        .map(|q| Target::pose(nominal.pose(&nprep, q), Some(q.clone())))
        .collect();
    let out = compensate(&cal, &nominal, &targets, &Options::default());
    let (mut before, mut after, mut n) = (0.0, 0.0, 0.0);
    for ((c, t), q) in out.iter().zip(&targets).zip(qs) {
        if c.status != Status::Ok {
            continue;
        }
        before += (truth.pose(&tp, q).pos - t.pose.pos).norm_squared();
        after += (truth.pose(&tp, &c.q).pos - t.pose.pos).norm_squared();
        n += 1.0;
    }
    let (before, after) = ((before / n).sqrt(), (after / n).sqrt());
    let held_out = o.holdout_truth.1;
    println!(
        "uncompensated {:.3} mm, compensated {:.4} mm, calibration held-out {:.4} mm",
        before * 1e3,
        after * 1e3,
        held_out * 1e3
    );
    assert!(n as usize > out.len() * 9 / 10);
    assert!(
        before > 1e-3,
        "the registered nominal should be millimetres off: {before}"
    );
    // The compensated program is as good as the calibrated model: its error
    // on new poses, not more (orientation adds a little lever at the target).
    assert!(
        after < 1.5 * held_out + 1e-6,
        "compensated {after} m against held-out {held_out} m"
    );
}
