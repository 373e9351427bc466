#[etalon::robot("ui/yaml/unknown_key.yaml")]
pub struct Robot(u8);

fn main() {}
