//! Inverse kinematics (`etalon::ik`) on a shipped arm.

use etalon::ik::{Options, Target, solve};
use etalon::nalgebra::Vector3;
use etalon::pose::rotation_angle;
use etalon::{Pose, Robot};

/// A start whose tool is turned half a turn from the goal, at the goal's
/// position: the antisymmetric part of the error vanishes there, so an
/// error measure built on it would call the start a solution.
#[test]
fn a_half_turn_is_not_a_solution() {
    let robot = etalon_robots::Puma560;
    let prep = robot.prepare(&robot.model().xi());
    let q0 = [0.3, -0.5, 0.8, 0.1, 0.6, -0.2];
    let start = robot.pose(&prep, &q0);
    let flip = etalon::pose::exp_so3(&(Vector3::new(0.2, -0.4, 1.0).normalize() * std::f64::consts::PI));
    let goal = Pose::from_parts(start.rot * flip, start.pos);
    let q = solve(&robot, &prep, &goal, &q0, Target::Pose, &Options::default()).expect("reachable");
    let reached = robot.pose(&prep, &q);
    assert!(rotation_angle(&(reached.rot.transpose() * goal.rot)) < 1e-9);
    assert!((reached.pos - goal.pos).norm() < 1e-9);
}
