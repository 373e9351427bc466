#[etalon::robot("ui/yaml/unknown_key.yaml")]
pub struct Robot(u8);

fn main() {}

// The attribute as a user names it, without the runtime crate.
use etalon_macros as etalon;
