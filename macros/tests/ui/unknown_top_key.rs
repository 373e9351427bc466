#[etalon::robot("ui/yaml/unknown_top_key.yaml")]
pub struct Robot;

fn main() {}
