//! The calibration workflow: every step `etalon calibrate` takes, as one
//! library call, for every method.
//!
//! [`calibrate`] takes the robot file's model, a [`Request`] (what the
//! command's options say) and a [`Load`] (how a model becomes kinematics:
//! a type compiled by `#[etalon::robot]`, falling back to the interpreted
//! chain where the estimated model differs from it). It reads the
//! measurements, chooses the base and tool frames' form at the start,
//! selects the model (the gear prior by default, `all` or `cv`), holds out
//! and cross-validates whole poses, groups or images, and returns an
//! [`Outcome`]: the calibrated robot, its report as text and as JSON from
//! the same values, and the files as the command writes them (the robot
//! file with its header and warnings, the calibrated camera setup).
//! [`compensate`] is what `etalon compensate` runs: targets read, brought
//! into the calibrated robot's world ([`registration`]), compensated, and
//! the CSV it writes. [`identify`] is `etalon identify`: what a method
//! can identify, from its data or from a design drawn before any exist;
//! [`plan`] is `etalon plan`: which configurations to measure.
//!
//! ```
//! use etalon::methods::Method;
//! use etalon::workflow::{self, Interpreted, Request};
//! # let dir = std::env::temp_dir().join(format!("etalon-workflow-doc-{}", std::process::id()));
//! # std::fs::create_dir_all(&dir).unwrap();
//! let model = etalon::Model::from_yaml_str("
//! name: two_link
//! joints:
//!   - { sigma: 0, alpha: 0, d: 0,   theta: 0, r: 0 }
//!   - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0 }
//! tool: { d: 0.3 }
//! ", "two_link.yaml").unwrap();
//! // Positions of the tool of a robot whose second link is 2 mm long.
//! let mut csv = String::from("q1,q2,x,y,z\n");
//! for i in 0..12 {
//!     let (a, b) = (0.3 * i as f64, 1.1 - 0.2 * i as f64);
//!     let (x, y) = (0.502 * a.cos() + 0.3 * (a + b).cos(), 0.502 * a.sin() + 0.3 * (a + b).sin());
//!     csv.push_str(&format!("{a},{b},{x},{y},0\n"));
//! }
//! let data = dir.join("positions.csv");
//! std::fs::write(&data, csv).unwrap();
//! let outcome = workflow::calibrate(&Interpreted, model, &Request::new(Method::Position, &data)).unwrap();
//! assert!(outcome.accepted());
//! let d = outcome.calibrated().joints[1].d;
//! assert!((d - 0.502).abs() < 1e-9, "{d}");
//! // What `etalon calibrate --out` writes, header and all.
//! assert!(outcome.robot_yaml().starts_with("# Calibrated by etalon from"));
//! ```

mod classical;
mod compensate;
mod constrained;
mod identify;
mod load;
mod outcome;
mod plan;
mod request;
mod split;
mod vision;

pub use compensate::{Compensation, TOOL_APART, TargetFrame, Targets, compensate, registration};
pub use identify::{Identification, IdentifyRequest, identify};
pub use load::{Compiled, CompiledPrepared, Interpreted, Load};
pub use outcome::{Fit, GroupHoldout, ImageHoldout, Outcome, Plot, PlotKind};
pub use plan::{Curves, PlanRequest, Planned, plan};
pub use request::{Request, Select};

use std::fmt;

use crate::calibrate::CalibrationError;
use crate::data::DataError;
use crate::methods::Method;
use crate::model::{Model, ModelError};

/// Why a calibration could not run: a bad option, a bad file, or data that
/// cannot determine the unknowns. The message says what and where.
#[derive(Debug)]
pub enum Error {
    /// An option's value, or a combination of options, is not valid.
    Input(String),
    /// A robot or setup file is not valid (file, line, key).
    Model(ModelError),
    /// A measurement file is not valid (file, line, column).
    Data(DataError),
    /// The data cannot determine the unknowns, or the method's inputs
    /// contradict each other.
    Calibration(CalibrationError),
    /// An output file could not be written (the old one, if any, is whole).
    Write {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input(m) => f.write_str(m),
            Error::Model(e) => e.fmt(f),
            Error::Data(e) => e.fmt(f),
            Error::Calibration(e) => e.fmt(f),
            Error::Write { path, source } => write!(f, "cannot write `{}`: {source}", path.display()),
        }
    }
}

impl std::error::Error for Error {}

impl From<ModelError> for Error {
    fn from(e: ModelError) -> Self {
        Error::Model(e)
    }
}

impl From<DataError> for Error {
    fn from(e: DataError) -> Self {
        Error::Data(e)
    }
}

impl From<CalibrationError> for Error {
    fn from(e: CalibrationError) -> Self {
        Error::Calibration(e)
    }
}

/// Calibrates `model` (the robot file) as `request` says, the kinematics
/// loaded by `load`. See the [module docs](self).
pub fn calibrate<L: Load>(load: &L, model: Model, request: &Request) -> Result<Outcome, Error> {
    calibrate_with_progress(load, model, request, &|_| {})
}

/// [`calibrate`], telling `progress` what it does as it goes (the command
/// prints it on a terminal).
pub fn calibrate_with_progress<L: Load>(
    load: &L,
    mut model: Model,
    request: &Request,
    progress: &dyn Fn(&str),
) -> Result<Outcome, Error> {
    request.check()?;
    // With `only`, the parameters it holds are held for this run alone: the
    // written file keeps the robot file's `fixed:`.
    let file_fixed: Vec<bool> = model.params.iter().map(|p| p.fixed).collect();
    if !request.only.is_empty() {
        let only: Vec<&str> = request.only.iter().map(String::as_str).collect();
        model.hold_all_but(&only).map_err(Error::Input)?;
    }
    progress(&format!("reading {}", request.data.display()));
    let mut outcome = match request.method {
        Method::Vision => vision::calibrate(load, model, request, progress)?,
        Method::Position | Method::Pose => classical::calibrate(load, model, request, progress)?,
        m => {
            let constraint = m.constraint().expect("a grouped method has a constraint");
            constrained::calibrate(load, model, request, constraint, progress)?
        }
    };
    for (p, &fixed) in outcome.written.params.iter_mut().zip(&file_fixed) {
        p.fixed = fixed;
    }
    Ok(outcome)
}
