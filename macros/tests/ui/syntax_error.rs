#[etalon::robot("ui/yaml/syntax_error.yaml")]
pub struct Robot;

fn main() {}
