//! Lengths and angles on the command line, with or without a unit:
//! `--sigma-pos 0.05mm`, `--distance 2m`, `--noise-rot 0.2mrad`. A bare
//! number is in the robot file's length unit, or in degrees, as before.

use std::fmt;
use std::str::FromStr;

/// A length as given: a number and, where written, its unit's size in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Length {
    value: f64,
    metres_per_unit: Option<f64>,
}

impl Length {
    /// In metres, a bare number read in the file's unit of `file_unit` metres.
    pub(crate) fn si(self, file_unit: f64) -> f64 {
        self.value * self.metres_per_unit.unwrap_or(file_unit)
    }

    /// Whether a unit was written (a pixel sigma takes none).
    pub(crate) fn has_unit(self) -> bool {
        self.metres_per_unit.is_some()
    }

    /// The number as written.
    pub(crate) fn value(self) -> f64 {
        self.value
    }
}

/// An angle as given: a number and, where written, its unit's size in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Angle {
    value: f64,
    radians_per_unit: Option<f64>,
}

impl Angle {
    /// In radians; a bare number is in degrees.
    pub(crate) fn si(self) -> f64 {
        match self.radians_per_unit {
            Some(k) => self.value * k,
            None => self.value.to_radians(),
        }
    }

    /// In degrees, the number itself where it was given in degrees.
    pub(crate) fn degrees(self) -> f64 {
        match self.radians_per_unit {
            None => self.value,
            Some(k) if k == DEG => self.value,
            Some(_) => self.si().to_degrees(),
        }
    }

    /// An angle of `value` degrees.
    pub(crate) const fn deg(value: f64) -> Angle {
        Angle {
            value,
            radians_per_unit: None,
        }
    }
}

const DEG: f64 = std::f64::consts::PI / 180.0;
const LENGTHS: [(&str, f64); 5] = [("mm", 1e-3), ("um", 1e-6), ("cm", 1e-2), ("in", 0.0254), ("m", 1.0)];
const ANGLES: [(&str, f64); 4] = [("mrad", 1e-3), ("urad", 1e-6), ("rad", 1.0), ("deg", DEG)];

/// The number and the unit's factor of `text`, one of `units` or none.
fn split(text: &str, units: &[(&str, f64)], what: &str) -> Result<(f64, Option<f64>), String> {
    let t = text.trim();
    let (number, factor) = match units.iter().find(|(u, _)| t.ends_with(u)) {
        Some((u, k)) => (&t[..t.len() - u.len()], Some(*k)),
        None => (t, None),
    };
    let names: Vec<&str> = units.iter().map(|(u, _)| *u).collect();
    let value: f64 = number.trim().parse().map_err(|_| {
        format!(
            "`{text}` is not a {what}: a number, optionally with a unit ({})",
            names.join(", ")
        )
    })?;
    if !value.is_finite() {
        return Err(format!("`{text}` is not a finite {what}"));
    }
    Ok((value, factor))
}

impl FromStr for Length {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (value, metres_per_unit) = split(s, &LENGTHS, "length")?;
        Ok(Length { value, metres_per_unit })
    }
}

impl FromStr for Angle {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (value, radians_per_unit) = split(s, &ANGLES, "angle")?;
        Ok(Angle {
            value,
            radians_per_unit,
        })
    }
}

impl fmt::Display for Angle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.degrees())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_with_and_without_units() {
        let mm = 1e-3;
        let l = |s: &str| s.parse::<Length>().unwrap();
        assert_eq!(l("50mm").si(1.0), 0.05);
        assert_eq!(l("0.05 m").si(mm), 0.05);
        assert_eq!(l("0.05").si(mm), 0.05 * mm);
        assert_eq!(l("2cm").si(mm), 0.02);
        assert!(!l("3").has_unit() && l("3um").has_unit());
        assert!(
            "5 furlongs"
                .parse::<Length>()
                .unwrap_err()
                .contains("mm, um, cm, in, m")
        );
        assert!("nanm".parse::<Length>().is_err());
    }

    #[test]
    fn angles_with_and_without_units() {
        let a = |s: &str| s.parse::<Angle>().unwrap();
        assert_eq!(a("2").si(), 2f64.to_radians());
        assert_eq!(a("2deg").degrees(), 2.0);
        assert_eq!(a("0.2mrad").si(), 0.2e-3);
        assert_eq!(a("1rad").si(), 1.0);
        assert!((a("1rad").degrees() - 57.29577951308232).abs() < 1e-12);
        assert_eq!(a("0.01").degrees(), 0.01);
        assert!("fast".parse::<Angle>().is_err());
    }
}
