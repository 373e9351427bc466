#[etalon::robot("ui/yaml/sigma_out_of_range.yaml")]
pub struct Robot;

fn main() {}

// The attribute as a user names it, without the runtime crate.
use etalon_macros as etalon;
