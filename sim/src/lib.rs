//! The simulator of etalon: a "true" robot from the nominal one plus seeded
//! random errors, measurements of it by an instrument somewhere in the room,
//! by contacts (balls, planes), by dockings (same pose) and by a camera;
//! the robots and scenes the experiments are made in ([`scenes`]), how an
//! estimate is judged against the truth ([`oracle`]), and the experiments
//! `etalon demo` and the test suite run ([`demo`]); [`workflow::simulate`]
//! is what `etalon simulate` runs.
//!
//! It depends on the calibration library, never the other way round: the
//! library plans configurations (`etalon::plan`), the simulator measures
//! them.
//!
//! ```
//! use rand::SeedableRng;
//! let nominal = etalon_robots::model("puma560").unwrap();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let truth = etalon_sim::perturb(&nominal, &etalon_sim::ErrorLevels::default(), &mut rng);
//! assert_eq!(truth.free_names(), nominal.free_names());
//! ```

pub mod demo;
mod measure;
pub mod oracle;
pub mod scenes;
pub mod vision;
pub mod workflow;

pub use etalon::plan::draw::{Seat, ball_groups, ball_groups_at, grouped, plane_groups, same_pose_groups};
pub use etalon::plan::random_configurations;
pub use measure::*;
