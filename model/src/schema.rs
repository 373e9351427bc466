//! The YAML schema as written by users, before validation across fields.
//!
//! Field-level checks (finite numbers, sigma range, gear not zero, limit
//! order) run inside deserialisation, so the YAML parser attaches the
//! line:column of the offending value to the error.

use serde::Deserialize;
use serde::de::{self, Deserializer, Visitor};
use std::fmt;

use crate::units::{AngleUnit, LengthUnit};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawRobot {
    pub name: String,
    #[serde(default)]
    pub description: Option<String>,
    #[serde(default)]
    pub units: RawUnits,
    #[serde(default)]
    pub base: RawFrame6,
    #[serde(default)]
    pub tool: RawFrame6,
    pub joints: Vec<RawJoint>,
    #[serde(default)]
    pub coupling: Option<Vec<Vec<Finite>>>,
    #[serde(default)]
    pub fixed: Vec<String>,
    #[serde(default)]
    pub urdf: Option<RawUrdf>,
    #[serde(default)]
    pub uncertainty: Option<crate::uncertainty::RawUncertainty>,
}

/// `urdf: { file, base, tip }`: the chain an imported table came from.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawUrdf {
    pub file: String,
    pub base: String,
    pub tip: String,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawUnits {
    #[serde(default)]
    pub length: LengthUnit,
    #[serde(default)]
    pub angle: AngleUnit,
}

/// A base or tool frame: Khalil's keys or the `x .. yaw` keys, each
/// optional (0 where left out); which form it is follows from the keys.
#[derive(Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFrame6 {
    #[serde(default)]
    pub gamma: Option<Finite>,
    #[serde(default)]
    pub b: Option<Finite>,
    #[serde(default)]
    pub alpha: Option<Finite>,
    #[serde(default)]
    pub d: Option<Finite>,
    #[serde(default)]
    pub theta: Option<Finite>,
    #[serde(default)]
    pub r: Option<Finite>,
    #[serde(default)]
    pub x: Option<Finite>,
    #[serde(default)]
    pub y: Option<Finite>,
    #[serde(default)]
    pub z: Option<Finite>,
    #[serde(default)]
    pub roll: Option<Finite>,
    #[serde(default)]
    pub pitch: Option<Finite>,
    #[serde(default)]
    pub yaw: Option<Finite>,
}

impl RawFrame6 {
    /// Each key with its value, where written.
    pub(crate) fn entries(&self) -> [(&'static str, Option<Finite>); 12] {
        [
            ("gamma", self.gamma),
            ("b", self.b),
            ("alpha", self.alpha),
            ("d", self.d),
            ("theta", self.theta),
            ("r", self.r),
            ("x", self.x),
            ("y", self.y),
            ("z", self.z),
            ("roll", self.roll),
            ("pitch", self.pitch),
            ("yaw", self.yaw),
        ]
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawJoint {
    pub sigma: Sigma,
    pub alpha: Finite,
    pub d: Finite,
    pub theta: Finite,
    pub r: Finite,
    #[serde(default)]
    pub gear: Option<Gear>,
    #[serde(default)]
    pub limits: Option<Limits>,
    #[serde(default)]
    pub beta: Option<BetaSpec>,
    #[serde(default)]
    pub name: Option<String>,
}

/// A finite number (NaN and infinities are rejected where they are written).
#[derive(Clone, Copy, Default, Debug)]
pub(crate) struct Finite(pub f64);

impl<'de> Deserialize<'de> for Finite {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = f64::deserialize(d)?;
        if v.is_finite() {
            Ok(Finite(v))
        } else {
            Err(de::Error::custom(format!("expected a finite number, found {v}")))
        }
    }
}

#[derive(Clone, Copy)]
pub(crate) struct Sigma(pub u8);

impl<'de> Deserialize<'de> for Sigma {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = i64::deserialize(d)?;
        match v {
            0..=2 => Ok(Sigma(v as u8)),
            _ => Err(de::Error::custom(format!(
                "sigma must be 0 (revolute), 1 (prismatic) or 2 (fixed frame), found {v}"
            ))),
        }
    }
}

#[derive(Clone, Copy)]
pub(crate) struct Gear(pub f64);

impl<'de> Deserialize<'de> for Gear {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let Finite(v) = Finite::deserialize(d)?;
        if v == 0.0 {
            Err(de::Error::custom(
                "a gear ratio of zero would disconnect the joint from its reading",
            ))
        } else {
            Ok(Gear(v))
        }
    }
}

#[derive(Clone, Copy)]
pub(crate) struct Limits(pub f64, pub f64);

impl<'de> Deserialize<'de> for Limits {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v: Vec<Finite> = Vec::deserialize(d)?;
        match v.as_slice() {
            [lo, hi] if lo.0 <= hi.0 => Ok(Limits(lo.0, hi.0)),
            [lo, hi] => Err(de::Error::custom(format!(
                "limits [min, max] with min {} > max {}",
                lo.0, hi.0
            ))),
            _ => Err(de::Error::custom(format!(
                "limits must be [min, max], found {} values",
                v.len()
            ))),
        }
    }
}

/// `beta: false` (no Hayati parameter), `beta: true` (present, nominal 0) or
/// `beta: <angle>` (present with that nominal value).
#[derive(Clone, Copy)]
pub(crate) enum BetaSpec {
    Off,
    On(f64),
}

impl<'de> Deserialize<'de> for BetaSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = BetaSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("true, false or a finite angle")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<BetaSpec, E> {
                Ok(if v { BetaSpec::On(0.0) } else { BetaSpec::Off })
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<BetaSpec, E> {
                if v.is_finite() {
                    Ok(BetaSpec::On(v))
                } else {
                    Err(E::custom(format!("expected a finite angle, found {v}")))
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<BetaSpec, E> {
                Ok(BetaSpec::On(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<BetaSpec, E> {
                Ok(BetaSpec::On(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}
