//! URDF in and out: a chain of a URDF imported as an exact
//! Khalil-Kleinfinger table, and a calibrated table written back into the
//! URDF it came from with only the chain's joint origins changed
//! (docs/urdf.md).
//!
//! ```
//! use etalon::urdf::{Urdf, import};
//! let urdf = Urdf::parse(r#"<robot name="arm">
//!   <link name="base"/><link name="upper"/><link name="tip"/>
//!   <joint name="shoulder" type="revolute">
//!     <parent link="base"/><child link="upper"/>
//!     <origin xyz="0 0 0.4"/><axis xyz="0 0 1"/>
//!     <limit lower="-3" upper="3" effort="1" velocity="1"/>
//!   </joint>
//!   <joint name="flange" type="fixed">
//!     <parent link="upper"/><child link="tip"/><origin xyz="0.5 0 0"/>
//!   </joint>
//! </robot>"#, "arm.urdf").unwrap();
//! let arm = import(&urdf, None, None).unwrap();
//! assert_eq!(arm.model.joints[0].name.as_deref(), Some("shoulder"));
//! // The table's FK is the URDF's: a quarter turn puts the tip on y.
//! use etalon::{Chain, Robot};
//! let chain = Chain::new(arm.model.clone());
//! let tip = chain.pose(&chain.prepare(&arm.model.xi()), &[std::f64::consts::FRAC_PI_2]);
//! assert!((tip.pos - etalon::nalgebra::Vector3::new(0.0, 0.5, 0.4)).norm() < 1e-12);
//! ```

mod export;
mod import;
mod xml;

pub use export::{ExportOptions, Exported, export};
pub use import::{Imported, import};
pub use xml::{JointType, Mimic, Urdf, UrdfJoint, rpy_near, rpy_of, rpy_pose};

use std::fmt;

/// A mistake in a URDF, or a chain etalon cannot take, with where it is.
#[derive(Clone, Debug, PartialEq)]
pub struct UrdfError {
    /// The file.
    pub file: String,
    /// The line (1-based), where one is to blame.
    pub line: Option<u32>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for UrdfError {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{l}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for UrdfError {}
