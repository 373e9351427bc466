//! The YAML schema as written by users, before validation across fields.
//!
//! Field-level checks (finite numbers, sigma range, gear not zero, limit
//! order) run inside deserialisation, so the YAML parser attaches the
//! line:column of the offending value to the error.

use serde::Deserialize;
use serde::de::{self, Deserializer, Visitor};
use std::fmt;

use crate::model::{AngleUnit, LengthUnit};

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
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawUnits {
    #[serde(default)]
    pub length: LengthUnit,
    #[serde(default)]
    pub angle: AngleUnit,
}

#[derive(Deserialize, Default, Clone, Copy)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawFrame6 {
    #[serde(default)]
    pub gamma: Finite,
    #[serde(default)]
    pub b: Finite,
    #[serde(default)]
    pub alpha: Finite,
    #[serde(default)]
    pub d: Finite,
    #[serde(default)]
    pub theta: Finite,
    #[serde(default)]
    pub r: Finite,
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

/// Best-effort position of a key in the source, for errors found after
/// parsing: the top-level `key`, optionally its `index`-th sequence item and
/// a `sub` key inside that item. Returns 1-based (line, column).
pub(crate) fn locate(src: &str, key: &str, index: Option<usize>, sub: Option<&str>) -> Option<(usize, usize)> {
    let lines: Vec<&str> = src.lines().collect();
    let is_top = |l: &str| !l.starts_with([' ', '\t', '#', '-']) && !l.trim().is_empty();
    let start = lines.iter().position(|l| {
        l.strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with(':'))
    })?;
    let end = (start + 1..lines.len())
        .find(|&i| is_top(lines[i]))
        .unwrap_or(lines.len());
    let Some(index) = index else {
        return match sub {
            Some(sub) => find_key(&lines, start, end, sub).or(Some((start + 1, 1))),
            None => Some((start + 1, 1)),
        };
    };
    // Items of a block sequence start with `-`; a flow sequence on the key's
    // line is not split (the key's own line is the best we know).
    let items: Vec<usize> = (start + 1..end)
        .filter(|&i| lines[i].trim_start().starts_with('-'))
        .collect();
    let Some(&first) = items.get(index) else {
        return Some((start + 1, 1));
    };
    let last = items.get(index + 1).copied().unwrap_or(end);
    if let Some(found) = sub.and_then(|sub| find_key(&lines, first, last, sub)) {
        return Some(found);
    }
    let col = lines[first].find('-').unwrap_or(0);
    Some((first + 1, col + 1))
}

/// `key:` within lines `from..to`, as 1-based (line, column).
fn find_key(lines: &[&str], from: usize, to: usize, key: &str) -> Option<(usize, usize)> {
    for (i, line) in lines.iter().enumerate().take(to).skip(from) {
        let mut at = 0;
        while let Some(off) = line[at..].find(key) {
            let col = at + off;
            let before = line[..col].chars().last();
            let after = line[col + key.len()..].trim_start();
            if matches!(before, None | Some(' ' | '{' | ',' | '-')) && after.starts_with(':') {
                return Some((i + 1, col + 1));
            }
            at = col + key.len();
        }
    }
    None
}

/// The position of a serde key path such as `joints[2].sigma` or
/// `units.length`, where the text makes it plain.
pub(crate) fn locate_path(src: &str, path: &str) -> Option<(usize, usize)> {
    let mut parts = path.split('.');
    let head = parts.next()?;
    let sub = parts.next().filter(|s| *s != "?" && !s.is_empty());
    let (top, index) = match head.split_once('[') {
        Some((t, rest)) => (t, rest.trim_end_matches(']').parse().ok()),
        None => (head, None),
    };
    sub?;
    locate(src, top, index, sub)
}

#[cfg(test)]
mod tests {
    use super::{locate, locate_path};

    #[test]
    fn locates_keys_items_and_subkeys() {
        let src = "name: x\njoints:\n  - { sigma: 0, alpha: 0 }\n  - sigma: 1\n    gear: 2\nfixed: [a]\n";
        assert_eq!(locate(src, "joints", None, None), Some((2, 1)));
        assert_eq!(locate(src, "joints", Some(0), Some("alpha")), Some((3, 17)));
        assert_eq!(locate(src, "joints", Some(1), Some("gear")), Some((5, 5)));
        assert_eq!(locate(src, "joints", Some(1), None), Some((4, 3)));
        assert_eq!(locate(src, "fixed", None, None), Some((6, 1)));
        assert_eq!(locate(src, "coupling", None, None), None);
        assert_eq!(locate_path(src, "joints[1].gear"), Some((5, 5)));
        assert_eq!(locate_path(src, "joints[1]"), None);
    }
}
