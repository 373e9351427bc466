#[etalon::robot("ui/yaml/limits_reversed.yaml")]
pub struct Robot;

fn main() {}
