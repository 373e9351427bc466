//! Writes a model back in the YAML schema, in the file's units, so that a
//! calibrated robot can be compiled by the macro like the nominal one.

use std::fmt::Write;

use crate::model::Model;
use crate::params::{FrameRef, ParamKind, ParamRef};

/// Shortest text that reads back to exactly `v`.
fn num(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v };
    format!("{v:?}")
}

impl Model {
    /// The value of a parameter in file units; an unchanged nominal value is
    /// given back exactly as the file wrote it.
    pub fn value_in_file_units(&self, at: ParamRef) -> f64 {
        let v = self.value(at);
        match self.params.iter().find(|p| p.at == at) {
            Some(p) if p.nominal == v => p.nominal_in_file,
            _ => self.units.value_from_si(at.kind().unit(), v),
        }
    }

    /// The model as YAML in the schema of the robot files. `header` lines are
    /// written as comments at the top.
    pub fn to_yaml(&self, header: &[String]) -> String {
        let mut s = String::new();
        for h in header {
            let _ = writeln!(s, "# {h}");
        }
        let _ = writeln!(s, "name: {}", yaml_str(&self.name));
        if let Some(d) = &self.description {
            let _ = writeln!(s, "description: {}", yaml_str(d));
        }
        if let Some(u) = &self.urdf {
            let _ = writeln!(
                s,
                "urdf: {{ file: {}, base: {}, tip: {} }}",
                yaml_str(&u.file),
                yaml_str(&u.base),
                yaml_str(&u.tip)
            );
        }
        let _ = writeln!(
            s,
            "units: {{ length: {}, angle: {} }}",
            self.units.length_name(),
            self.units.angle_name()
        );
        for frame in [FrameRef::Base, FrameRef::Tool] {
            let parts: Vec<String> = self
                .frame(frame)
                .form
                .kinds()
                .iter()
                .map(|&k| format!("{}: {}", k.key(), num(self.value_in_file_units(frame.param(k)))))
                .collect();
            let _ = writeln!(s, "{}: {{ {} }}", frame.key(), parts.join(", "));
        }
        let _ = writeln!(s, "joints:");
        for (j, jt) in self.joints.iter().enumerate() {
            let v = |k| num(self.value_in_file_units(ParamRef::Joint(j, k)));
            let _ = write!(
                s,
                "  - {{ sigma: {}, alpha: {}, d: {}, theta: {}, r: {}",
                jt.sigma.number(),
                v(ParamKind::Alpha),
                v(ParamKind::D),
                v(ParamKind::Theta),
                v(ParamKind::R)
            );
            match jt.beta {
                Some(_) => {
                    let _ = write!(s, ", beta: {}", v(ParamKind::Beta));
                }
                None => s.push_str(", beta: false"),
            }
            if jt.reading.is_some() {
                let _ = write!(s, ", gear: {}", v(ParamKind::Gear));
            }
            if let Some((lo, hi)) = jt.limits {
                let u = jt.sigma.reading_unit();
                let _ = write!(
                    s,
                    ", limits: [{}, {}]",
                    num(round_limit(self.units.value_from_si(u, lo))),
                    num(round_limit(self.units.value_from_si(u, hi)))
                );
            }
            if let Some(n) = &jt.name {
                let _ = write!(s, ", name: {}", yaml_str(n));
            }
            s.push_str(" }\n");
        }
        if let Some(c) = &self.coupling {
            let _ = writeln!(s, "coupling: {}", matrix_yaml(c));
        }
        let fixed: Vec<&str> = self
            .params
            .iter()
            .filter(|p| p.fixed)
            .map(|p| p.name.as_str())
            .collect();
        if !fixed.is_empty() {
            let _ = writeln!(s, "fixed: [{}]", fixed.join(", "));
        }
        if let Some(u) = &self.uncertainty {
            s.push_str(&crate::uncertainty::to_yaml(u, &self.params, &self.units, num));
        }
        s
    }
}

/// A matrix as a YAML flow sequence of rows, each number exact.
pub fn matrix_yaml(m: &[Vec<f64>]) -> String {
    let rows: Vec<String> = m
        .iter()
        .map(|r| format!("[{}]", r.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", ")))
        .collect();
    format!("[{}]", rows.join(", "))
}

/// Limits pass through a unit conversion and back; drop the last-ulp noise.
fn round_limit(v: f64) -> f64 {
    let r = (v * 1e9).round() / 1e9;
    if (r - v).abs() <= 1e-12 * v.abs().max(1.0) {
        r
    } else {
        v
    }
}

fn yaml_str(s: &str) -> String {
    if s.chars().all(|c| c.is_ascii_alphanumeric() || "_-. ".contains(c)) && !s.is_empty() && !s.starts_with(' ') {
        s.to_string()
    } else {
        format!("{s:?}")
    }
}

#[cfg(test)]
mod tests {
    use crate::Model;

    #[test]
    fn written_yaml_parses_back_to_the_same_model() {
        let src = "name: p\nunits: { length: mm, angle: deg }\nbase: { r: 420 }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-170, 170] }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0 }\n  - { sigma: 1, alpha: 0, d: 450, theta: 0, r: 5, gear: 2 }\n  - { sigma: 2, alpha: 0, d: 10, theta: 0, r: 0 }\ncoupling: [[1, 0, 0], [0, 1, 0], [0, 1, 1]]\nfixed: [j1.alpha, gear]\n";
        let m = Model::from_yaml_str(src, "p.yaml").unwrap();
        let mut xi = m.xi();
        for (i, v) in xi.iter_mut().enumerate() {
            *v += 1e-3 * (i as f64 + 1.0);
        }
        let m2 = m.with_xi(&xi);
        let text = m2.to_yaml(&["calibrated".into()]);
        let m3 = Model::from_yaml_str(&text, "out.yaml").unwrap();
        assert_eq!(m3.free_names(), m2.free_names());
        for (a, b) in m3.xi().iter().zip(m2.xi()) {
            assert!((a - b).abs() <= 1e-15 * b.abs().max(1.0), "{a} vs {b}");
        }
        assert_eq!(m3.joints[0].limits, m2.joints[0].limits);
        assert_eq!(m3.coupling, m2.coupling);
        // Unchanged values come back exactly as written.
        let nominal = Model::from_yaml_str(&m.to_yaml(&[]), "n.yaml").unwrap();
        assert_eq!(nominal.xi(), m.xi());
    }
}
