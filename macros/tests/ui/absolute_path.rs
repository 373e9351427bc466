#[etalon::robot("/etc/robot.yaml")]
pub struct Robot;

fn main() {}
