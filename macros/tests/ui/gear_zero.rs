#[etalon::robot("ui/yaml/gear_zero.yaml")]
pub struct Robot;

fn main() {}
