#[etalon::robot("ui/yaml/coupling_shape.yaml")]
pub struct Robot;

fn main() {}
