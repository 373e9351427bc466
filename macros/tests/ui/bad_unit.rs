#[etalon::robot("ui/yaml/bad_unit.yaml")]
pub struct Robot;

fn main() {}
