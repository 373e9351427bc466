#[etalon::robot("ui/yaml/sigma_out_of_range.yaml")]
pub struct Robot;

fn main() {}
