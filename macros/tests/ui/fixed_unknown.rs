#[etalon::robot("ui/yaml/fixed_unknown.yaml")]
pub struct Robot;

fn main() {}
