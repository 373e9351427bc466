#[etalon::robot("ui/yaml/empty_joints.yaml")]
pub struct Robot;

fn main() {}
