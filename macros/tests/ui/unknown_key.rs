#[etalon::robot("ui/yaml/unknown_key.yaml")]
pub struct Robot;

fn main() {}
