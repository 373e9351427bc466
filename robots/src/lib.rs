//! The robots etalon ships, each compiled by `#[etalon::robot]` from its YAML
//! file in this folder (the file cites its source).
//!
//! ```
//! use etalon_robots::Puma560;
//! let pose = Puma560::fk(&Puma560::NOMINAL, &[0.0; 6]);
//! assert!((pose.pos.x - 0.4521).abs() < 1e-12);
//! ```

/// Unimation PUMA 560 (Craig's table).
#[etalon::robot("puma560.yaml")]
pub struct Puma560;

/// Staubli RX-90 (Khalil and Dombre's example).
#[etalon::robot("rx90.yaml")]
pub struct Rx90;

/// Franka Emika Panda (Franka's published table).
#[etalon::robot("panda.yaml")]
pub struct Panda;

/// KUKA LBR iiwa 7 R800.
#[etalon::robot("iiwa7.yaml")]
pub struct Iiwa7;

/// ABB IRB 120.
#[etalon::robot("irb120.yaml")]
pub struct Irb120;

/// Mecademic Meca500 (file in millimetres).
#[etalon::robot("meca500.yaml")]
pub struct Meca500;

/// Universal Robots UR5e in modified DH form.
#[etalon::robot("ur5e.yaml")]
pub struct Ur5e;

/// A SCARA arm with its prismatic joint (file in millimetres).
#[etalon::robot("scara.yaml")]
pub struct Scara;

/// The Stanford arm, with its prismatic joint.
#[etalon::robot("stanford.yaml")]
pub struct Stanford;

/// The two-axis positioner of the bundled real data set.
#[etalon::robot("positioner_2axis.yaml")]
pub struct Positioner2Axis;
