//! A calibrated robot's own uncertainty, carried in its file (`uncertainty:`)
//! so that what uses the robot later (`fk`, `compensate`) can say how well
//! each new configuration is predicted and flag those the calibration did
//! not measure near (docs/methods.md, "Where a calibration extrapolates").
//!
//! In the file, in its units: the identified parameters' names, their
//! standard deviations, the lower triangle of their correlation matrix
//! (rows of 1, 2, ... entries, the diagonal 1) and `measured`, the largest
//! predicted position standard deviation at the configurations the
//! calibration measured. The model holds the covariance in SI.

use serde::Deserialize;

use crate::error::ModelError;
use crate::model::Units;
use crate::params::Param;
use crate::schema::Finite;
use crate::spans;

/// The covariance of a calibration's identified parameters (SI) and the
/// largest predicted position deviation where it measured (m).
#[derive(Clone, Debug, PartialEq)]
pub struct Uncertainty {
    /// Names of the parameters, each free in the model.
    pub parameters: Vec<String>,
    /// Their covariance, SI, symmetric positive semidefinite.
    pub covariance: Vec<Vec<f64>>,
    /// The largest predicted position standard deviation at the measured
    /// configurations (m).
    pub measured: f64,
}

/// Above this many parameters the matrix is not written (its file would
/// pass the robot file's size limit).
pub const MAX_PARAMETERS: usize = 150;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawUncertainty {
    pub parameters: Vec<String>,
    pub std: Vec<Finite>,
    pub correlation: Vec<Vec<Finite>>,
    pub measured: Finite,
}

/// Checks `raw` against the model's free parameters and converts it to SI;
/// each mistake located at its key.
pub(crate) fn validate(
    raw: &RawUncertainty,
    params: &[Param],
    units: &Units,
    src: &str,
    file: &str,
) -> Result<Uncertainty, Vec<ModelError>> {
    let at = |sub: &str| spans::locate(src, "uncertainty", None, Some(sub));
    let mistake = |sub: &str, m: String| ModelError::new(file, format!("uncertainty.{sub}"), m).at(at(sub));
    let mut mistakes = Vec::new();
    let n = raw.parameters.len();
    let mut scale = Vec::with_capacity(n);
    for (i, name) in raw.parameters.iter().enumerate() {
        match params.iter().find(|p| &p.name == name) {
            Some(p) if !p.fixed => scale.push(units.to_si(p.unit())),
            Some(_) => mistakes.push(mistake(
                "parameters",
                format!("`{name}` (entry {i}) is fixed in this file: the uncertainty covers free parameters only"),
            )),
            None => mistakes.push(mistake(
                "parameters",
                format!("`{name}` (entry {i}) names no parameter of this robot"),
            )),
        }
        if raw.parameters[..i].contains(name) {
            mistakes.push(mistake("parameters", format!("`{name}` is named twice")));
        }
    }
    if raw.std.len() != n {
        mistakes.push(mistake("std", format!("{} values for {n} parameters", raw.std.len())));
    } else if let Some(i) = raw.std.iter().position(|s| s.0 <= 0.0) {
        mistakes.push(mistake(
            "std",
            format!("entry {i} is {}: a deviation is positive", raw.std[i].0),
        ));
    }
    let shape_ok = raw.correlation.len() == n && raw.correlation.iter().enumerate().all(|(i, r)| r.len() == i + 1);
    if !shape_ok {
        mistakes.push(mistake(
            "correlation",
            format!("the lower triangle of a {n} x {n} correlation matrix is {n} rows of 1, 2, ... {n} values"),
        ));
    } else {
        for (i, row) in raw.correlation.iter().enumerate() {
            if row[i].0 != 1.0 {
                mistakes.push(mistake(
                    "correlation",
                    format!("row {i}: the diagonal is 1, not {}", row[i].0),
                ));
            }
            if let Some(c) = row[..i].iter().position(|v| v.0.abs() > 1.0) {
                mistakes.push(mistake(
                    "correlation",
                    format!("row {i}, column {c}: {} is not a correlation (-1..1)", row[c].0),
                ));
            }
        }
    }
    if raw.measured.0 <= 0.0 {
        mistakes.push(mistake(
            "measured",
            format!("{} is not a positive length", raw.measured.0),
        ));
    }
    if !mistakes.is_empty() {
        return Err(mistakes);
    }
    let sd: Vec<f64> = raw.std.iter().zip(&scale).map(|(s, k)| s.0 * k).collect();
    let rho = |i: usize, j: usize| {
        if j <= i {
            raw.correlation[i][j].0
        } else {
            raw.correlation[j][i].0
        }
    };
    let covariance: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| sd[i] * sd[j] * rho(i, j)).collect())
        .collect();
    if !positive_semidefinite(&(0..n).map(|i| (0..n).map(|j| rho(i, j)).collect()).collect::<Vec<_>>()) {
        return Err(vec![mistake(
            "correlation",
            "the matrix is not a correlation matrix (not positive semidefinite)".into(),
        )]);
    }
    Ok(Uncertainty {
        parameters: raw.parameters.clone(),
        covariance,
        measured: raw.measured.0 * units.to_si(crate::params::Unit::Length),
    })
}

/// Whether a symmetric matrix is positive semidefinite, by a Cholesky
/// factorisation that lets a pivot down to -1e-9 (rounding of the written
/// correlations) pass as zero.
fn positive_semidefinite(a: &[Vec<f64>]) -> bool {
    let n = a.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s < -1e-9 {
                    return false;
                }
                l[i][i] = s.max(0.0).sqrt();
            } else {
                l[i][j] = if l[j][j] > 1e-12 { s / l[j][j] } else { 0.0 };
            }
        }
    }
    true
}

/// The `uncertainty:` block in file units, as written after the joints.
/// Only the parameters still free and with a positive variance are
/// written: the marginal covariance of a subset is its block, so a
/// parameter held since (`hold_all_but`) leaves the rest valid.
pub(crate) fn to_yaml(u: &Uncertainty, params: &[Param], units: &Units, num: impl Fn(f64) -> String) -> String {
    let kept: Vec<(usize, f64)> = u
        .parameters
        .iter()
        .enumerate()
        .filter_map(|(i, name)| {
            let p = params.iter().find(|p| &p.name == name && !p.fixed)?;
            (u.covariance[i][i] > 0.0).then(|| (i, units.to_si(p.unit())))
        })
        .collect();
    if kept.is_empty() {
        return String::new();
    }
    let u = Uncertainty {
        parameters: kept.iter().map(|&(i, _)| u.parameters[i].clone()).collect(),
        covariance: kept
            .iter()
            .map(|&(i, _)| kept.iter().map(|&(j, _)| u.covariance[i][j]).collect())
            .collect(),
        measured: u.measured,
    };
    let scale: Vec<f64> = kept.iter().map(|&(_, k)| k).collect();
    let n = u.parameters.len();
    let sd: Vec<f64> = (0..n).map(|i| u.covariance[i][i].sqrt()).collect();
    let rows: Vec<String> = (0..n)
        .map(|i| {
            let row: Vec<String> = (0..=i)
                .map(|j| {
                    if i == j {
                        "1".to_string()
                    } else if sd[i] > 0.0 && sd[j] > 0.0 {
                        num((u.covariance[i][j] / (sd[i] * sd[j])).clamp(-1.0, 1.0))
                    } else {
                        "0".to_string()
                    }
                })
                .collect();
            format!("    - [{}]\n", row.join(", "))
        })
        .collect();
    let std: Vec<String> = sd.iter().zip(&scale).map(|(s, k)| num(s / k)).collect();
    format!(
        "# The calibration's uncertainty: standard deviations (file units) and correlations of the\n\
         # parameters it identified, and the largest predicted position deviation where it measured\n\
         # (length unit); `etalon fk` and `compensate` use it to flag what lies beyond the data.\n\
         uncertainty:\n  parameters: [{}]\n  std: [{}]\n  measured: {}\n  correlation:\n{}",
        u.parameters.join(", "),
        std.join(", "),
        num(u.measured / units.to_si(crate::params::Unit::Length)),
        rows.concat()
    )
}

#[cfg(test)]
mod tests {
    use crate::Model;

    const ARM: &str = "name: arm\nunits: { length: mm, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 90, d: 300, theta: 0, r: 0 }\n";

    fn with(block: &str) -> Result<Model, crate::ModelError> {
        Model::from_yaml_str(&format!("{ARM}{block}"), "arm.yaml")
    }

    #[test]
    fn written_in_file_units_and_read_back_in_si() {
        let m = with(
            "uncertainty:\n  parameters: [j2.d, j2.theta, j2.gear]\n  std: [0.5, 0.1, 0.001]\n  measured: 0.2\n  correlation:\n    - [1]\n    - [0.5, 1]\n    - [-0.25, 0, 1]\n",
        )
        .unwrap();
        let u = m.uncertainty.as_ref().unwrap();
        let deg = 0.1f64.to_radians();
        assert!((u.covariance[0][0] - 0.25e-6).abs() < 1e-21);
        assert!((u.covariance[1][0] - 0.5 * 0.5e-3 * deg).abs() < 1e-18);
        assert!((u.covariance[2][0] + 0.25 * 0.5e-3 * 0.001).abs() < 1e-18);
        assert_eq!(u.covariance[0][2], u.covariance[2][0]);
        assert!((u.measured - 0.2e-3).abs() < 1e-18);
        // Written back, it reads to the same covariance.
        let again = Model::from_yaml_str(&m.to_yaml(&[]), "again.yaml").unwrap();
        let v = again.uncertainty.unwrap();
        assert_eq!(v.parameters, u.parameters);
        for (a, b) in v.covariance.iter().flatten().zip(u.covariance.iter().flatten()) {
            assert!((a - b).abs() <= 1e-15 * b.abs().max(1e-12), "{a} vs {b}");
        }
        // A parameter held since is dropped, the rest kept as they were.
        let mut held = m.clone();
        held.hold_all_but(&["j2.theta", "j2.gear"]).unwrap();
        let text = held.to_yaml(&[]);
        assert!(text.contains("parameters: [j2.theta, j2.gear]"), "{text}");
        let h = Model::from_yaml_str(&text, "held.yaml").unwrap().uncertainty.unwrap();
        assert!((h.covariance[1][0] - u.covariance[2][1]).abs() < 1e-21);
    }

    #[test]
    fn mistakes_are_located_at_their_key() {
        let cases = [
            (
                "parameters: [j9.d]\n  std: [1]\n  measured: 1\n  correlation: [[1]]",
                "uncertainty.parameters",
                "names no parameter",
                7,
            ),
            (
                "parameters: [j2.d]\n  std: [0]\n  measured: 1\n  correlation: [[1]]",
                "uncertainty.std",
                "positive",
                8,
            ),
            (
                "parameters: [j2.d]\n  std: [1, 2]\n  measured: 1\n  correlation: [[1]]",
                "uncertainty.std",
                "2 values for 1",
                8,
            ),
            (
                "parameters: [j2.d, j2.r]\n  std: [1, 1]\n  measured: 1\n  correlation: [[1], [2, 1]]",
                "uncertainty.correlation",
                "not a correlation",
                10,
            ),
            (
                "parameters: [j2.d, j2.r]\n  std: [1, 1]\n  measured: 1\n  correlation: [[1, 0], [0, 1]]",
                "uncertainty.correlation",
                "lower triangle",
                10,
            ),
            (
                "parameters: [j2.d, j2.r]\n  std: [1, 1]\n  measured: 1\n  correlation: [[0.5], [0, 1]]",
                "uncertainty.correlation",
                "diagonal is 1",
                10,
            ),
            (
                "parameters: [j2.d, j2.r, j2.alpha]\n  std: [1, 1, 1]\n  measured: 1\n  correlation: [[1], [0.9, 1], [0.9, -0.9, 1]]",
                "uncertainty.correlation",
                "not positive semidefinite",
                10,
            ),
            (
                "parameters: [j2.d]\n  std: [1]\n  measured: -1\n  correlation: [[1]]",
                "uncertainty.measured",
                "positive length",
                9,
            ),
        ];
        for (block, key, words, line) in cases {
            let e = with(&format!("uncertainty:\n  {block}\n")).unwrap_err();
            let m = e.all().find(|m| m.key == key).unwrap_or_else(|| panic!("{key}: {e}"));
            assert!(m.to_string().contains(words), "{m}");
            assert_eq!(m.line, Some(line), "{m}");
        }
        let e = with(
            "fixed: [j2.d]\nuncertainty:\n  parameters: [j2.d]\n  std: [1]\n  measured: 1\n  correlation: [[1]]\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("is fixed in this file"), "{e}");
        let e =
            with("uncertainty:\n  parameters: [j2.d]\n  std: [1]\n  measured: 1\n  correlation: [[1]]\n  extra: 1\n")
                .unwrap_err();
        assert!(e.to_string().contains("extra"), "{e}");
    }
}
