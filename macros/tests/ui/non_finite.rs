#[etalon::robot("ui/yaml/non_finite.yaml")]
pub struct Robot;

fn main() {}
