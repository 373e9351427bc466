//! Units of a robot file: the model is SI inside, files keep their own
//! units for lengths (m, mm) and angles (rad, deg).

use serde::Deserialize;

use crate::params::Unit;

/// Length unit of a robot file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum LengthUnit {
    /// Metres (default).
    #[default]
    #[serde(rename = "m")]
    M,
    /// Millimetres.
    #[serde(rename = "mm")]
    Mm,
}

/// Angle unit of a robot file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum AngleUnit {
    /// Radians (default).
    #[default]
    #[serde(rename = "rad")]
    Rad,
    /// Degrees.
    #[serde(rename = "deg")]
    Deg,
}

/// The units a file is written in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Units {
    /// Unit of d, r, b, prismatic readings and limits.
    pub length: LengthUnit,
    /// Unit of alpha, theta, gamma, beta, revolute readings and limits.
    pub angle: AngleUnit,
}

impl Units {
    /// Factor from file units to SI for a quantity of `unit`.
    pub fn to_si(&self, unit: Unit) -> f64 {
        match unit {
            Unit::Angle => match self.angle {
                AngleUnit::Rad => 1.0,
                AngleUnit::Deg => std::f64::consts::PI / 180.0,
            },
            Unit::Length => match self.length {
                LengthUnit::M => 1.0,
                LengthUnit::Mm => 1e-3,
            },
            Unit::Ratio => 1.0,
        }
    }

    /// Converts a value in file units to SI (the same product as
    /// `f64::to_radians` for degrees).
    pub fn value_to_si(&self, unit: Unit, v: f64) -> f64 {
        v * self.to_si(unit)
    }

    /// Converts an SI value to file units.
    pub fn value_from_si(&self, unit: Unit, v: f64) -> f64 {
        match (unit, self.angle, self.length) {
            (Unit::Angle, AngleUnit::Deg, _) => v.to_degrees(),
            (Unit::Length, _, LengthUnit::Mm) => v * 1e3,
            _ => v,
        }
    }

    /// Name of the length unit.
    pub fn length_name(&self) -> &'static str {
        match self.length {
            LengthUnit::M => "m",
            LengthUnit::Mm => "mm",
        }
    }

    /// Name of the angle unit.
    pub fn angle_name(&self) -> &'static str {
        match self.angle {
            AngleUnit::Rad => "rad",
            AngleUnit::Deg => "deg",
        }
    }
}
