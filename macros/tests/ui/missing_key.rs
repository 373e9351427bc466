#[etalon::robot("ui/yaml/missing_key.yaml")]
pub struct Robot;

fn main() {}
