//! Prints the pose and Jacobians of a robot compiled from `robots/arm.yaml`.

use etalon::Robot;

#[etalon::robot("robots/arm.yaml")]
pub struct Arm;

fn main() {
    let q = [0.1, 0.2, -0.3];
    let (pose, jac) = Arm::fk_jacobian(&Arm::NOMINAL, &q);
    let (_, jq) = Arm::joint_jacobian(&Arm::NOMINAL, &q);
    println!("P = {} N = {}", Arm::P, Arm::N);
    println!("position {:.9} {:.9} {:.9}", pose.pos.x, pose.pos.y, pose.pos.z);
    println!("param_jacobian {} x {}", jac.nrows(), jac.ncols());
    println!("joint_jacobian {} x {}", jq.nrows(), jq.ncols());
    println!("model {} with {} free parameters", Arm.model().name, Arm.model().n_free());
}
