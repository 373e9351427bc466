//! etalon: geometric calibration of serial robots.
//!
//! A robot is described by its Khalil-Kleinfinger table in YAML. The
//! [`robot`](macro@robot) attribute compiles it into a type with unrolled forward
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

// Without `std`: the kinematic core the generated code names, for
// `#![no_std]` controller crates (see the `std` feature).
#![cfg_attr(not(feature = "std"), no_std)]

// Generated code names this crate `::etalon`, also from inside it.
extern crate self as etalon;

#[cfg(feature = "std")]
pub mod board;
#[cfg(feature = "std")]
pub mod calibrate;
#[cfg(feature = "std")]
pub mod camera;
#[cfg(feature = "std")]
pub mod chain;
#[cfg(feature = "std")]
pub mod compensate;
#[cfg(feature = "std")]
pub mod data;
#[cfg(feature = "std")]
pub mod defaults;
#[cfg(feature = "std")]
pub mod frames;
#[cfg(feature = "std")]
pub mod handeye;
#[cfg(feature = "std")]
pub mod identify;
#[cfg(feature = "std")]
pub mod ik;
#[cfg(feature = "std")]
pub mod io;
pub mod lanes;
#[cfg(feature = "std")]
pub mod methods;
#[cfg(feature = "std")]
pub mod plan;
pub mod pose;
#[cfg(feature = "std")]
pub mod report;
#[cfg(feature = "std")]
pub mod robot;
#[cfg(feature = "std")]
pub mod select;
#[cfg(feature = "std")]
pub mod solve;
#[cfg(feature = "std")]
pub mod urdf;
#[cfg(feature = "std")]
pub mod workflow;

#[cfg(feature = "std")]
pub use chain::{Chain, ChainPrepared};
#[cfg(feature = "std")]
pub use compensate::compensate;
pub use etalon_macros::robot;
#[cfg(feature = "std")]
pub use etalon_model as model;
#[cfg(feature = "std")]
pub use etalon_model::Model;
pub use pose::Pose;
#[cfg(feature = "std")]
pub use robot::Robot;

/// The linear algebra crate used by etalon and by generated code.
pub use nalgebra;

#[doc(hidden)]
pub mod __private {
    //! Paths used by generated code.
    #[cfg(feature = "std")]
    pub use std::sync::OnceLock;

    /// `(sin x, cos x)`: the standard library's where it is there (the same
    /// instructions as `f64::sin_cos`), libm's in a `#![no_std]` build.
    #[inline(always)]
    pub fn sin_cos(x: f64) -> (f64, f64) {
        #[cfg(feature = "std")]
        {
            x.sin_cos()
        }
        #[cfg(not(feature = "std"))]
        {
            (libm::sin(x), libm::cos(x))
        }
    }

    pub use crate::lanes::{F64x4, LANES};

    /// Lane-wise `(sin x, cos x)` of the batched kinematics (see
    /// [`crate::lanes`]), the scalar [`sin_cos`] beyond its range.
    #[inline(always)]
    pub fn lanes_sin_cos(x: F64x4) -> (F64x4, F64x4) {
        crate::lanes::sin_cos_with(x, sin_cos)
    }

    /// What generated code can offer only with `std` (the parsed model and
    /// the `Robot` trait): its items, or nothing without `std`.
    #[cfg(feature = "std")]
    #[macro_export]
    #[doc(hidden)]
    macro_rules! __etalon_with_std {
        ($($item:item)*) => { $($item)* };
    }

    /// What generated code can offer only with `std`: nothing here.
    #[cfg(not(feature = "std"))]
    #[macro_export]
    #[doc(hidden)]
    macro_rules! __etalon_with_std {
        ($($item:item)*) => {};
    }

    pub use crate::__etalon_with_std as with_std;
}
