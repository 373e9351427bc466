//! etalon: geometric calibration of serial robots.
//!
//! A robot is described by its Khalil-Kleinfinger table in YAML. The
//! [`robot`] attribute compiles it into a type with unrolled forward
//! kinematics and analytic derivatives; [`Chain`] interprets the same table
//! at run time. Both implement [`Robot`], which the solver and the
//! calibration methods use.
//!
//! ```
//! use etalon::{Chain, Model, Robot};
//! let model = Model::from_yaml_str("
//! name: two_link
//! joints:
//!   - { sigma: 0, alpha: 0, d: 0,   theta: 0, r: 0 }
//!   - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0 }
//! tool: { d: 0.3 }
//! ", "two_link.yaml").unwrap();
//! let chain = Chain::new(model);
//! let prep = chain.prepare(&chain.model().xi());
//! let pose = chain.pose(&prep, &[std::f64::consts::FRAC_PI_2, 0.0]);
//! assert!((pose.pos.y - 0.8).abs() < 1e-12);
//! ```

// Generated code names this crate `::etalon`, also from inside it.
extern crate self as etalon;

pub mod calibrate;
pub mod camera;
pub mod chain;
pub mod compensate;
pub mod data;
pub mod identify;
pub mod ik;
pub mod io;
pub mod methods;
pub mod plan;
pub mod pose;
pub mod report;
pub mod robot;
pub mod solve;
pub mod urdf;

pub use chain::{Chain, ChainPrepared};
pub use compensate::compensate;
pub use etalon_macros::robot;
pub use etalon_model as model;
pub use etalon_model::Model;
pub use pose::Pose;
pub use robot::Robot;

/// The linear algebra crate used by etalon and by generated code.
pub use nalgebra;

#[doc(hidden)]
pub mod __private {
    //! Paths used by generated code.
    pub use std::sync::OnceLock;
}
