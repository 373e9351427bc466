//! Reports: a readable summary for the terminal ([`text`]) and typed,
//! serialisable reports for tools ([`json`]). The JSON and the parameter
//! tables keep the robot file's units at full precision; the figures a
//! person reads (errors, weights, uncertainties) are in mm (um below 0.01
//! mm) and degrees (mrad below 0.1 degree), to four significant digits
//! ([`human`]).

pub mod human;
pub mod json;
pub mod text;

pub use json::{
    classical_calibration_json, constrained_calibration_json, gear_prior_json, identifiability_json, selection_json,
    stats_json, vision_calibration_json,
};
pub use text::{
    classical_calibration_text, constrained_calibration_text, cross_validation_text, gear_prior_text,
    identifiability_text, method_notes, selection_text, vision_calibration_text,
};

use crate::calibrate::Calibration;
use crate::methods::classical::ClassicalFit;
use crate::model::{Model, Unit};

/// Metres (SI) to the file's length unit.
fn length_scale(model: &Model) -> f64 {
    1.0 / model.units.to_si(Unit::Length)
}

/// A parameter value or deviation in file units.
fn in_file_units(model: &Model, unit: Unit, v: f64) -> f64 {
    model.units.value_from_si(unit, v)
}

/// The file's name of a parameter's unit (empty for a ratio).
fn unit_name(model: &Model, unit: Unit) -> &'static str {
    match unit {
        Unit::Length => model.units.length_name(),
        Unit::Angle => model.units.angle_name(),
        Unit::Ratio => "",
    }
}

/// The name of a classical calibration's method.
fn method_name(cal: &Calibration<ClassicalFit>) -> &'static str {
    if cal.extra.options.orientation {
        "pose"
    } else {
        "position"
    }
}
