#[etalon::robot("ui/yaml/too_many_joints.yaml")]
pub struct Robot;

fn main() {}

// The attribute as a user names it, without the runtime crate.
use etalon_macros as etalon;
