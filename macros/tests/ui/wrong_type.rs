#[etalon::robot("ui/yaml/wrong_type.yaml")]
pub struct Robot;

fn main() {}
