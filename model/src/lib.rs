//! The robot model of etalon: one parsed, validated Khalil-Kleinfinger table
//! shared by the code generator (at compile time) and the runtime (the
//! interpreted reference chain, the solver, the YAML writer).
//!
//! Everything inside a [`Model`] is in SI units (metres, radians); the units
//! of the YAML file are kept only to write results back in them.
//!
//! ```
//! let src = "
//! name: planar
//! joints:
//!   - { sigma: 0, alpha: 0, d: 0,   theta: 0, r: 0 }
//!   - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0 }
//! tool: { d: 0.3 }
//! ";
//! let model = etalon_model::Model::from_yaml_str(src, "planar.yaml").unwrap();
//! assert_eq!(model.n_readings(), 2);
//! // j2 is parallel to j1, so it gets Hayati's beta by default.
//! assert!(model.params.iter().any(|p| p.name == "j2.beta"));
//! ```

pub mod error;
pub mod limits;
pub mod model;
pub mod params;
mod schema;
mod spans;
pub mod trig;
pub mod uncertainty;
pub mod units;
mod validate;
pub mod write;

pub use error::ModelError;
pub use model::{AngleUnit, Frame6, FrameForm, Joint, LengthUnit, Model, Motion, Sigma, Units, UrdfChain};
pub use params::{FrameRef, Param, ParamKind, ParamRef, Unit};
pub use uncertainty::Uncertainty;
