//! Prints the pose and Jacobians of a robot compiled from `robots/arm.yaml`.

use etalon::Robot;

#[etalon::robot("robots/arm.yaml")]
pub struct Arm;

fn main() {
    let q = [0.1, 0.2, -0.3];
    // Once per parameter vector, then per configuration, with no allocation.
    let prep = Arm::prepare(&Arm::NOMINAL);
    let mut jac = [[0.0; 6]; Arm::P];
    let mut jq = [[0.0; 6]; Arm::N];
    let pose = prep.pose_param_jacobian(&q, &mut jac);
    prep.pose_joint_jacobian(&q, &mut jq);
    assert_eq!(prep.pose(&q), pose);
    println!("P = {} N = {}", Arm::P, Arm::N);
    println!("position {:.9} {:.9} {:.9}", pose.pos.x, pose.pos.y, pose.pos.z);
    println!("param_jacobian 6 x {}", jac.len());
    println!("joint_jacobian 6 x {}", jq.len());
    println!("model {} with {} free parameters", Arm.model().name, Arm.model().n_free());
}
