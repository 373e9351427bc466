//! For every shipped robot: the generated code against the interpreted
//! reference chain (same parsed table) and against central differences.

use etalon::robot::{dpose_dparam, dpose_from_twist};
use etalon::{Chain, Robot};
use etalon_robots::*;
use etalon_tests::*;

const PAIRS: usize = 200;
/// Central differences with h = 1e-6 (SI) err by h^2/6 |f'''| ~ 1e-12 from
/// truncation (link lengths and derivatives are O(1)) and by about
/// eps |f| / h ~ 2e-10 from rounding; 1e-8 leaves a margin of 50 over both
/// while a wrong axis or point is off by 1e-3 or more.
const FD_STEP: f64 = 1e-6;
const FD_TOL: f64 = 1e-8;
/// Generated and interpreted code sum the same terms in different orders.
const REF_TOL: f64 = 1e-12;

fn check<R: Robot>(robot: &R, seed: u64) {
    let model = robot.model().clone();
    let name = model.name.clone();
    let chain = Chain::new(model.clone());
    let p = robot.n_params();
    let n = robot.n_readings();
    assert_eq!(p, chain.n_params());
    let mut rng = rng(seed);
    let mut jg = vec![[0.0; 6]; p];
    let mut jr = vec![[0.0; 6]; p];
    let mut qg = vec![[0.0; 6]; n];
    let mut qr = vec![[0.0; 6]; n];
    for pair in 0..PAIRS {
        let xi = perturbed_xi(&model, &mut rng);
        let q = random_readings(&model, &mut rng);
        let (pg, pr) = (robot.prepare(&xi), chain.prepare(&xi));
        let fk = robot.pose(&pg, &q);
        let fk_ref = chain.pose(&pr, &q);
        assert!(
            pose_diff(&fk, &fk_ref) <= REF_TOL,
            "{name} pair {pair}: FK differs from the reference by {}",
            pose_diff(&fk, &fk_ref)
        );

        let pj = robot.pose_param_jacobian(&pg, &q, &mut jg);
        chain.pose_param_jacobian(&pr, &q, &mut jr);
        assert!(
            pose_diff(&pj, &fk) == 0.0,
            "{name}: the Jacobian pass gives another pose"
        );
        for k in 0..p {
            let pname = &model.free_names()[k];
            let d = max_diff(&jg[k], &jr[k]);
            assert!(
                d <= REF_TOL,
                "{name} pair {pair} {pname}: generated vs reference column differ by {d}"
            );
            {
                let fd = fd_param_column(robot, &xi, &q, k, FD_STEP);
                let d = max_diff(&jg[k], &fd);
                assert!(
                    d <= FD_TOL,
                    "{name} pair {pair} {pname}: column vs central differences differ by {d}\n{:?}\n{:?}",
                    jg[k],
                    fd
                );
                // dT/dxi_k from the twist equals the finite difference of T.
                let dt = dpose_dparam(robot, &pg, &q, k);
                let mut x = xi.clone();
                x[k] += FD_STEP;
                let plus = robot.pose(&robot.prepare(&x), &q).to_matrix4();
                x[k] -= 2.0 * FD_STEP;
                let minus = robot.pose(&robot.prepare(&x), &q).to_matrix4();
                let fd4 = (plus - minus) / (2.0 * FD_STEP);
                let d = (dt - fd4).abs().max();
                assert!(
                    d <= FD_TOL,
                    "{name} {pname}: dT/dxi differs from central differences by {d}"
                );
                assert_eq!(dt, dpose_from_twist(&fk, &jg[k]));
            }
        }

        robot.pose_joint_jacobian(&pg, &q, &mut qg);
        chain.pose_joint_jacobian(&pr, &q, &mut qr);
        for k in 0..n {
            let d = max_diff(&qg[k], &qr[k]);
            assert!(
                d <= REF_TOL,
                "{name} pair {pair} q{}: joint column vs reference differ by {d}",
                k + 1
            );
            let fd = fd_joint_column(robot, &xi, &q, k, FD_STEP);
            let d = max_diff(&qg[k], &fd);
            assert!(
                d <= FD_TOL,
                "{name} pair {pair} q{}: joint column vs central differences differ by {d}",
                k + 1
            );
        }
    }
}

#[test]
fn puma560() {
    check(&Puma560, 1);
}
#[test]
fn rx90() {
    check(&Rx90, 2);
}
#[test]
fn panda() {
    check(&Panda, 3);
}
#[test]
fn iiwa7() {
    check(&Iiwa7, 4);
}
#[test]
fn irb120() {
    check(&Irb120, 5);
}
#[test]
fn meca500() {
    check(&Meca500, 6);
}
#[test]
fn ur5e() {
    check(&Ur5e, 7);
}
#[test]
fn scara() {
    check(&Scara, 8);
}
#[test]
fn stanford() {
    check(&Stanford, 9);
}
#[test]
fn positioner() {
    check(&Positioner2Axis, 10);
}

/// An odd robot that exercises what the shipped ones do not: a fixed frame,
/// coupling, gear ratios other than one, fixed parameters folded as
/// constants, an explicit beta, millimetres and radians.
#[etalon::robot("fixtures/odd.yaml")]
struct Odd;

#[test]
fn odd_robot() {
    check(&Odd, 11);
    let names = Odd::PARAM_NAMES;
    assert!(!names.contains(&"j2.alpha"), "fixed parameters are left out of xi");
    assert!(names.contains(&"j3.beta"));
}

#[test]
fn generated_sizes_are_constants() {
    const _: () = assert!(Puma560::N == 6 && Panda::N == 7 && Scara::N == 4);
    assert_eq!(Puma560::P, Puma560.model().n_free());
    assert_eq!(Puma560::PARAM_NAMES.len(), Puma560::P);
    assert_eq!(Puma560::NOMINAL.to_vec(), Puma560.model().xi());
}
