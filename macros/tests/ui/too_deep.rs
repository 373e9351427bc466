#[etalon::robot("ui/yaml/too_deep.yaml")]
pub struct Robot;

fn main() {}

// The attribute as a user names it, without the runtime crate.
use etalon_macros as etalon;
