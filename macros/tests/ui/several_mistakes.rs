#[etalon::robot("ui/yaml/several_mistakes.yaml")]
pub struct Robot;

fn main() {}
