#[etalon::robot("ui/yaml/coupling_singular.yaml")]
pub struct Robot;

fn main() {}
