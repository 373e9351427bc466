#[etalon::robot("ui/yaml/no_such_file.yaml")]
pub struct Robot;

fn main() {}
