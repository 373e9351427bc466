//! Whether a calibrated robot is plausible, judged in the form the data can
//! see (docs/methods.md, "Verdicts").
//!
//! A joint parameter that moved far from the table is a sign of a mistake
//! (units, joint order, a wrong minimum) only if the data demand it. Two
//! changes do not count: a whole number of turns of an angle, which changes
//! nothing, and a change the data cannot tell from one of an unidentifiable
//! parameter (a marker's unknown yaw taken by the last joint offset instead
//! of the tool, the line of a prismatic first axis taken instead of the
//! base). The second is removed by moving the smallest possible change onto
//! the dropped parameters along their absorption relations.

use std::f64::consts::{PI, TAU};

use nalgebra::{DMatrix, DVector};

use crate::identify::{Absorbed, Identifiability};
use crate::model::{Model, ParamKind, ParamRef, Unit};

/// Puts every angle of the robot parameters (the first `nominal.len()` of
/// `xi`) within half a turn of its nominal value: whole turns change no
/// transform, and a written file should not carry them.
pub fn wrap_angles(model: &Model, nominal: &[f64], xi: &mut [f64]) {
    for (k, p) in model.free_params().enumerate() {
        if p.unit() == Unit::Angle {
            let d = xi[k] - nominal[k];
            let wrapped = d - TAU * ((d + PI) / TAU).floor();
            if wrapped != d {
                xi[k] = nominal[k] + wrapped;
            }
        }
    }
}

/// A joint parameter that moved beyond what a real robot differs from its
/// table.
#[derive(Clone, Debug, PartialEq)]
pub struct Implausible {
    /// The parameter (`j3.r`).
    pub name: String,
    /// Its unit.
    pub unit: Unit,
    /// Its nominal value (SI).
    pub nominal: f64,
    /// Its estimate (SI).
    pub estimate: f64,
    /// The change the data demand (SI), after what the unidentifiable
    /// parameters can take.
    pub change: f64,
}

impl Implausible {
    /// `j3.r from 0.1 to 0.5 (SI)`, with the part the data demand where it
    /// differs from the raw change.
    pub fn describe(&self) -> String {
        let raw = self.estimate - self.nominal;
        let mut s = format!("{} from {:.6} to {:.6} (SI)", self.name, self.nominal, self.estimate);
        if (raw - self.change).abs() > 1e-9 * raw.abs().max(1.0) {
            s.push_str(&format!(", {:+.6} of it demanded by the data", self.change));
        }
        s
    }

    /// Whether the change looks like a unit mistake: a length scaled by a
    /// factor near 1000 (mm against m), an angle or a gear ratio by one near
    /// 57.3 (degrees against radians, in the file or in the readings).
    pub fn looks_like_units(&self) -> bool {
        if self.nominal == 0.0 || self.estimate == 0.0 {
            return false;
        }
        let ratio = (self.estimate / self.nominal).abs();
        // Within a factor of two of f or of 1/f.
        let near = |f: f64| (ratio / f).ln().abs() < 2f64.ln() || (ratio * f).ln().abs() < 2f64.ln();
        match self.unit {
            Unit::Length => near(1000.0),
            Unit::Angle | Unit::Ratio => near(180.0 / PI),
        }
    }
}

/// How far each kind of joint parameter may move from the table: lengths by
/// 10 % of the robot's size plus 10 mm, angles by 15 degrees, gear ratios by
/// 10 %. Base and tool are not judged: the base is the instrument's frame,
/// the tool often a guess.
fn allowance(size: f64, unit: Unit, nominal: f64) -> f64 {
    match unit {
        Unit::Length => 0.1 * size + 0.01,
        Unit::Angle => 15f64.to_radians(),
        Unit::Ratio => 0.1 * nominal.abs(),
    }
}

/// The joint parameters of the estimate `xi` (robot parameters first) that
/// moved implausibly far from `nominal`. With the identifiability analysis
/// over the unknowns `candidates` (indices into `xi`), the change is judged
/// in identifiable form: what the dropped unknowns can take along their
/// absorption relations (first order) is moved onto them first, as little
/// of it onto dropped joint parameters as the allowances weigh.
/// The tool frame's lengths as the size of the robot counts them: d and r
/// (the offsets of the tool point) in Khalil's form, x, y, z in the other.
fn tool_reach(tool: &crate::model::Frame6) -> f64 {
    let kinds = tool.form.kinds();
    kinds
        .iter()
        .zip(tool.values)
        .filter(|(k, _)| {
            matches!(
                k,
                ParamKind::D | ParamKind::R | ParamKind::X | ParamKind::Y | ParamKind::Z
            )
        })
        .map(|(_, v)| v.abs())
        .sum()
}

pub fn implausible_parameters(
    model: &Model,
    nominal: &[f64],
    xi: &[f64],
    analysis: Option<(&Identifiability, &[usize])>,
) -> Vec<Implausible> {
    let size: f64 = model.joints.iter().map(|j| j.d.abs() + j.r.abs()).sum::<f64>() + tool_reach(&model.tool);
    let params: Vec<_> = model.free_params().collect();
    let p = nominal.len();
    let judged = |k: usize| k < p && matches!(params[k].at, ParamRef::Joint(..));
    let scale: Vec<f64> = (0..p)
        .map(|k| allowance(size, params[k].unit(), nominal[k]).max(f64::MIN_POSITIVE))
        .collect();
    let mut change: Vec<f64> = (0..p).map(|k| xi[k] - nominal[k]).collect();
    if let Some((id, candidates)) = analysis {
        // Minimise the judged changes, scaled by their allowances, over a
        // shift t_d of each dropped unknown: shifting d by t moves kept k by
        // c t (d(kept) = c d(dropped)), and a dropped joint parameter's own
        // shift counts as its change.
        let dropped: Vec<(usize, &[(usize, f64)])> = id
            .dropped
            .iter()
            .filter_map(|d| match &d.absorbed {
                Absorbed::By(list) if !list.is_empty() => Some((candidates[d.index], list.as_slice())),
                _ => None,
            })
            .collect();
        let rows: Vec<usize> = (0..p).filter(|&k| judged(k)).collect();
        if !dropped.is_empty() && !rows.is_empty() {
            let row_of = |k: usize| rows.iter().position(|&r| r == k);
            let mut a = DMatrix::zeros(rows.len(), dropped.len());
            for (j, &(d, list)) in dropped.iter().enumerate() {
                for &(kept, c) in list {
                    if let Some(i) = row_of(candidates[kept]) {
                        a[(i, j)] -= c / scale[candidates[kept]];
                    }
                }
                if let Some(i) = row_of(d) {
                    a[(i, j)] += 1.0 / scale[d];
                }
            }
            let b = DVector::from_iterator(rows.len(), rows.iter().map(|&k| change[k] / scale[k]));
            // Least squares -min |b + A t|; the SVD copes with dependent shifts.
            if let Ok(t) = a.clone().svd(true, true).solve(&(-&b), 1e-12) {
                let visible = &b + &a * &t;
                for (i, &k) in rows.iter().enumerate() {
                    change[k] = visible[i] * scale[k];
                }
            }
        }
    }
    (0..p)
        .filter(|&k| judged(k) && change[k].abs() > scale[k])
        .map(|k| Implausible {
            name: params[k].name.clone(),
            unit: params[k].unit(),
            nominal: nominal[k],
            estimate: xi[k],
            change: change[k],
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::Dropped;

    const ARM: &str = "name: arm\nunits: { length: m, angle: deg }\nbase: { r: 0 }\njoints:\n  - { sigma: 1, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 90, d: 0.3, theta: 0, r: 0.1 }\n  - { sigma: 0, alpha: 0, d: 0.4, theta: 0, r: 0 }\ntool: { r: 0.1 }\n";

    fn index(m: &Model, name: &str) -> usize {
        m.free_params().position(|p| p.name == name).expect(name)
    }

    #[test]
    fn whole_turns_are_wrapped_away() {
        let m = Model::from_yaml_str(ARM, "arm.yaml").unwrap();
        let nominal = m.xi();
        let mut xi = nominal.clone();
        let k = index(&m, "j3.theta");
        xi[k] = -82.89;
        wrap_angles(&m, &nominal, &mut xi);
        let expect = -82.89 + 13.0 * TAU;
        assert!((xi[k] - expect).abs() < 1e-12, "{}", xi[k]);
        assert!(xi[k].abs() <= PI);
        // Thirteen turns and a little are a little.
        xi[k] = nominal[k] - 13.0 * TAU + 0.01;
        assert_eq!(implausible_parameters(&m, &nominal, &xi, None).len(), 1);
        wrap_angles(&m, &nominal, &mut xi);
        assert!((xi[k] - nominal[k] - 0.01).abs() < 1e-12);
        assert!(implausible_parameters(&m, &nominal, &xi, None).is_empty());
        // A length is never wrapped.
        let r = index(&m, "j2.r");
        xi[r] = 7.0;
        wrap_angles(&m, &nominal, &mut xi);
        assert_eq!(xi[r], 7.0);
    }

    #[test]
    fn a_change_a_dropped_tool_or_base_can_take_is_not_judged() {
        let m = Model::from_yaml_str(ARM, "arm.yaml").unwrap();
        let nominal = m.xi();
        let names: Vec<String> = m.free_params().map(|p| p.name.clone()).collect();
        let candidates: Vec<usize> = (0..names.len()).collect();
        let (theta, gamma) = (index(&m, "j3.theta"), index(&m, "tool.gamma"));
        let (d1, base_d) = (index(&m, "j1.d"), index(&m, "base.d"));
        let mut xi = nominal.clone();
        xi[theta] += 1.3; // a marker's yaw, 75 degrees
        xi[d1] -= 0.164; // the line of the prismatic first axis
        let raw = implausible_parameters(&m, &nominal, &xi, None);
        assert_eq!(raw.len(), 2, "{raw:?}");
        assert!(!raw[0].looks_like_units() && !raw[1].looks_like_units());
        let id = Identifiability {
            names,
            kept: candidates
                .iter()
                .copied()
                .filter(|&k| k != gamma && k != base_d)
                .collect(),
            dropped: vec![
                Dropped {
                    index: gamma,
                    absorbed: Absorbed::By(vec![(theta, 1.0)]),
                },
                Dropped {
                    index: base_d,
                    absorbed: Absorbed::By(vec![(d1, 1.0)]),
                },
            ],
            singular_values: Vec::new(),
            kept_singular_values: Vec::new(),
            tolerance: 1e-8,
            observations: 30,
        };
        let judged = implausible_parameters(&m, &nominal, &xi, Some((&id, &candidates)));
        assert!(judged.is_empty(), "{judged:?}");
        // A change nothing unidentifiable can take is still judged.
        let r = index(&m, "j2.r");
        xi[r] += 0.3;
        let judged = implausible_parameters(&m, &nominal, &xi, Some((&id, &candidates)));
        assert_eq!(judged.len(), 1, "{judged:?}");
        assert_eq!(judged[0].name, "j2.r");
        assert!((judged[0].change - 0.3).abs() < 1e-12);
    }

    #[test]
    fn a_factor_of_a_thousand_looks_like_units() {
        let i = |unit, nominal: f64, estimate: f64| Implausible {
            name: "x".into(),
            unit,
            nominal,
            estimate,
            change: estimate - nominal,
        };
        assert!(i(Unit::Length, 0.4318, 431.8).looks_like_units());
        assert!(i(Unit::Length, 0.4318, 0.0004318 * 1.3).looks_like_units());
        assert!(!i(Unit::Length, 0.4318, 0.9).looks_like_units());
        assert!(i(Unit::Angle, 0.5, 0.5 * 57.3).looks_like_units());
        assert!(!i(Unit::Angle, std::f64::consts::FRAC_PI_2, 0.207333).looks_like_units());
    }
}
