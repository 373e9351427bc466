//! From the parsed schema to a [`Model`]: the checks across fields (a
//! fixed frame has no reading, the coupling's shape and rank, the names in
//! `fixed`), the conversion to SI and the parameter layout; every mistake
//! located in the file.

use crate::error::ModelError;
use crate::model::{Frame6, FrameForm, Joint, Model, Sigma, Units};
use crate::params::{Param, ParamKind, ParamRef, Unit};
use crate::schema::{BetaSpec, RawFrame6, RawRobot};
use crate::spans;

/// Turns a YAML or schema error into a located [`ModelError`].
pub(crate) fn yaml_error(file: &str, src: &str, path: &str, e: &serde_yaml::Error) -> ModelError {
    let text = strip_location(&e.to_string());
    // The parser's message reads "[<path>: ]<what>[ at line L column C]";
    // the precise key path comes from `path`.
    let body = text.as_str();
    let message = match body.split_once(": ") {
        Some((k, m)) if !k.contains(' ') && !k.is_empty() => m.to_string(),
        _ => body.to_string(),
    };
    let path = path.trim_end_matches(".?");
    let key = if path == "." || path == "?" {
        String::new()
    } else {
        path.to_string()
    };
    // The parser marks the enclosing mapping; the key path finds the value.
    let pos = spans::locate_path(src, &key).or(e.location().map(|l| (l.line(), l.column())));
    ModelError::new(file, key, message).at(pos)
}

/// Removes "at line L column C" from a parser message (it is reported as
/// line:column in front).
fn strip_location(text: &str) -> String {
    let Some(i) = text.find(" at line ") else {
        return text.to_string();
    };
    let rest = &text[i + " at line ".len()..];
    let digits = |s: &str| s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len());
    let after_line = &rest[digits(rest)..];
    let Some(after_col) = after_line.strip_prefix(" column ") else {
        return text.to_string();
    };
    format!("{}{}", &text[..i], &after_col[digits(after_col)..])
}

/// A frame's six values in the order of `form`'s kinds, in file units (0
/// where left out).
fn frame_values(raw: &RawFrame6, form: FrameForm) -> [f64; 6] {
    let entries = raw.entries();
    form.kinds().map(|k| {
        entries
            .iter()
            .find(|(key, _)| *key == k.key())
            .and_then(|(_, v)| *v)
            .map_or(0.0, |f| f.0)
    })
}

/// The keys a frame writes of each form: Khalil's, then `x .. yaw`.
fn frame_keys(raw: &RawFrame6) -> (Vec<&'static str>, Vec<&'static str>) {
    let written: Vec<&'static str> = raw
        .entries()
        .iter()
        .filter(|(_, v)| v.is_some())
        .map(|(k, _)| *k)
        .collect();
    let of = |form: FrameForm| {
        let keys = form.kinds().map(|k| k.key());
        written.iter().copied().filter(|k| keys.contains(k)).collect()
    };
    (of(FrameForm::Khalil), of(FrameForm::XyzRpy))
}

/// The frame under `key` (`base` or `tool`) in SI and in file units; a
/// frame that mixes the two forms' keys is a mistake.
fn frame6(raw: &RawFrame6, units: &Units, src: &str, file: &str, key: &str) -> Result<(Frame6, [f64; 6]), ModelError> {
    let (khalil, rpy) = frame_keys(raw);
    if !khalil.is_empty() && !rpy.is_empty() {
        return Err(ModelError::new(
            file,
            format!("{key}.{}", rpy[0]),
            format!(
                "`{key}` mixes Khalil's keys ({}) with the x, y, z, roll, pitch, yaw form ({}): write the frame in one form",
                khalil.join(", "),
                rpy.join(", ")
            ),
        )
        .at(spans::locate(src, key, None, Some(rpy[0]))));
    }
    // A frame written with none of Khalil's keys (or not at all) is in the
    // x .. yaw form: the identity is Khalil's singular point.
    let form = if khalil.is_empty() {
        FrameForm::XyzRpy
    } else {
        FrameForm::Khalil
    };
    let in_file = frame_values(raw, form);
    let mut values = [0.0; 6];
    for ((v, k), f) in values.iter_mut().zip(form.kinds()).zip(in_file) {
        *v = units.value_to_si(k.unit(), f);
    }
    Ok((Frame6 { form, values }, in_file))
}

pub(crate) fn build(raw: RawRobot, src: &str, file: &str) -> Result<Model, ModelError> {
    let units = Units {
        length: raw.units.length,
        angle: raw.units.angle,
    };
    if raw.joints.is_empty() {
        return Err(ModelError::new(
            file,
            "joints",
            "the joint list is empty: a robot needs at least one frame",
        )
        .at(spans::locate(src, "joints", None, None)));
    }
    if raw.joints.len() > crate::limits::MAX_JOINTS {
        return Err(ModelError::new(
            file,
            format!("joints[{}]", crate::limits::MAX_JOINTS),
            format!(
                "{} joints; etalon takes chains of up to {} joints",
                raw.joints.len(),
                crate::limits::MAX_JOINTS
            ),
        )
        .at(spans::locate(src, "joints", Some(crate::limits::MAX_JOINTS), None)));
    }
    // Every mistake of this pass is collected (serde_derive's Ctxt), so the
    // user fixes them all in one edit, not one per compile.
    let mut mistakes = Vec::new();
    let mut joints = Vec::with_capacity(raw.joints.len());
    let mut readings = 0;
    for (j, rj) in raw.joints.iter().enumerate() {
        let sigma = match rj.sigma.0 {
            0 => Sigma::Revolute,
            1 => Sigma::Prismatic,
            _ => Sigma::Fixed,
        };
        let here = |sub: &str| spans::locate(src, "joints", Some(j), Some(sub));
        let key = |sub: &str| format!("joints[{j}].{sub}");
        if sigma == Sigma::Fixed {
            for (present, sub) in [(rj.gear.is_some(), "gear"), (rj.limits.is_some(), "limits")] {
                if present {
                    mistakes.push(
                        ModelError::new(
                            file,
                            key(sub),
                            format!("a fixed frame (sigma 2) has no reading, so no {sub}"),
                        )
                        .at(here(sub)),
                    );
                }
            }
        }
        let nominally_parallel = j > 0 && units.value_to_si(Unit::Angle, rj.alpha.0).sin().abs() < 1e-9;
        let beta = match rj.beta {
            Some(BetaSpec::Off) => None,
            Some(BetaSpec::On(v)) => Some(units.value_to_si(Unit::Angle, v)),
            None if nominally_parallel => Some(0.0),
            None => None,
        };
        let reading = (sigma != Sigma::Fixed).then(|| {
            readings += 1;
            readings - 1
        });
        let lim_unit = sigma.reading_unit();
        joints.push(Joint {
            sigma,
            beta,
            alpha: units.value_to_si(Unit::Angle, rj.alpha.0),
            d: units.value_to_si(Unit::Length, rj.d.0),
            theta: units.value_to_si(Unit::Angle, rj.theta.0),
            r: units.value_to_si(Unit::Length, rj.r.0),
            gear: rj.gear.map_or(1.0, |g| g.0),
            limits: rj
                .limits
                .map(|l| (units.value_to_si(lim_unit, l.0), units.value_to_si(lim_unit, l.1))),
            reading,
            name: rj.name.clone(),
        });
    }

    let coupling = match &raw.coupling {
        None => None,
        Some(rows) => {
            let at = spans::locate(src, "coupling", None, None);
            let n = readings;
            if rows.len() != n || rows.iter().any(|r| r.len() != n) {
                let shape = rows.iter().map(|r| r.len().to_string()).collect::<Vec<_>>().join(", ");
                mistakes.push(
                    ModelError::new(
                        file,
                        "coupling",
                        format!(
                            "the coupling matrix must be {n} x {n} (one row and column per reading), found {} rows of lengths [{shape}]",
                            rows.len()
                        ),
                    )
                    .at(at),
                );
                None
            } else {
                let m: Vec<Vec<f64>> = rows.iter().map(|r| r.iter().map(|v| v.0).collect()).collect();
                if is_singular(&m) {
                    mistakes.push(
                        ModelError::new(
                            file,
                            "coupling",
                            "the coupling matrix is singular: some joint variables could not be told apart",
                        )
                        .at(at),
                    );
                }
                Some(m)
            }
        }
    };

    let mut params = Vec::new();
    let mut push = |at: ParamRef, nominal: f64, in_file: f64| {
        params.push(Param {
            name: at.name(),
            at,
            nominal,
            nominal_in_file: in_file,
            fixed: false,
        })
    };
    let mut frame = |key: &str, raw: &RawFrame6| match frame6(raw, &units, src, file, key) {
        Ok(f) => Some(f),
        Err(e) => {
            mistakes.push(e);
            None
        }
    };
    let (base_si, base_file) = frame("base", &raw.base).unwrap_or_default();
    let (tool_si, tool_file) = frame("tool", &raw.tool).unwrap_or_default();
    for (i, k) in base_si.form.kinds().into_iter().enumerate() {
        push(ParamRef::Base(k), base_si.values[i], base_file[i]);
    }
    for (j, (jt, rj)) in joints.iter().zip(&raw.joints).enumerate() {
        if let Some(b) = jt.beta {
            let in_file = match rj.beta {
                Some(BetaSpec::On(v)) => v,
                _ => 0.0,
            };
            push(ParamRef::Joint(j, ParamKind::Beta), b, in_file);
        }
        for (k, v) in [
            (ParamKind::Alpha, rj.alpha.0),
            (ParamKind::D, rj.d.0),
            (ParamKind::Theta, rj.theta.0),
            (ParamKind::R, rj.r.0),
        ] {
            push(ParamRef::Joint(j, k), jt.get(k), v);
        }
        if jt.reading.is_some() {
            push(ParamRef::Joint(j, ParamKind::Gear), jt.gear, jt.gear);
        }
    }
    for (i, k) in tool_si.form.kinds().into_iter().enumerate() {
        push(ParamRef::Tool(k), tool_si.values[i], tool_file[i]);
    }

    for (i, entry) in raw.fixed.iter().enumerate() {
        let matches = |p: &Param| crate::params::selects(entry, p);
        // A kind that this robot has none of (`beta` on a robot without
        // nearly parallel axes) holds nothing and is fine; a name that
        // names nothing is a mistake.
        if !params.iter().any(matches) && !is_kind(entry) {
            let at = spans::locate(src, "fixed", Some(i), None)
                .filter(|_| !fixed_is_flow(src))
                .or_else(|| locate_word(src, "fixed", entry));
            mistakes.push(
                ModelError::new(
                    file,
                    format!("fixed[{i}]"),
                    format!(
                        "`{entry}` names no parameter of this robot; use a name such as `j2.alpha`, `base.z`, `tool.yaw` or a kind: gear, beta, base, tool, alpha, d, theta, r, jK (all of frame K)"
                    ),
                )
                .at(at),
            );
        }
        for p in params.iter_mut().filter(|p| crate::params::selects(entry, p)) {
            p.fixed = true;
        }
    }

    let uncertainty = match &raw.uncertainty {
        Some(u) => match crate::uncertainty::validate(u, &params, &units, src, file) {
            Ok(u) => Some(u),
            Err(m) => {
                mistakes.extend(m);
                None
            }
        },
        None => None,
    };

    if let Some(e) = ModelError::collected(mistakes) {
        return Err(e);
    }
    Ok(Model {
        name: raw.name,
        description: raw.description,
        units,
        base: base_si,
        tool: tool_si,
        joints,
        coupling,
        params,
        urdf: raw.urdf.map(|u| crate::model::UrdfChain {
            file: u.file,
            base: u.base,
            tip: u.tip,
        }),
        uncertainty,
    })
}

/// Whether a `fixed` entry names a kind of parameter rather than one.
fn is_kind(entry: &str) -> bool {
    matches!(
        entry.trim(),
        "gear" | "beta" | "alpha" | "d" | "theta" | "r" | "base" | "tool"
    )
}

fn fixed_is_flow(src: &str) -> bool {
    src.lines()
        .find_map(|l| l.strip_prefix("fixed"))
        .is_some_and(|rest| rest.trim_start().trim_start_matches(':').trim_start().starts_with('['))
}

fn locate_word(src: &str, key: &str, word: &str) -> Option<(usize, usize)> {
    let (line, _) = spans::locate(src, key, None, None)?;
    let text = src.lines().nth(line - 1)?;
    Some(match text.find(word) {
        Some(c) => (line, c + 1),
        None => (line, 1),
    })
}

/// Partial-pivot elimination: singular when a pivot vanishes relative to the
/// matrix's largest entry.
fn is_singular(m: &[Vec<f64>]) -> bool {
    let n = m.len();
    let mut a: Vec<Vec<f64>> = m.to_vec();
    let scale = a.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    if scale == 0.0 {
        return true;
    }
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &k| a[i][c].abs().total_cmp(&a[k][c].abs()))
            .unwrap_or(c);
        if a[p][c].abs() <= 1e-12 * scale {
            return true;
        }
        a.swap(c, p);
        let (top, below) = a.split_at_mut(c + 1);
        let pivot = &top[c];
        for row in below.iter_mut() {
            let f = row[c] / pivot[c];
            for (x, y) in row[c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * y;
            }
        }
    }
    false
}

/// Reading a robot file: the schema, then every rule across its fields.
impl Model {
    /// Parses and validates a robot file's text; `file` names it in errors.
    pub fn from_yaml_str(src: &str, file: &str) -> Result<Model, ModelError> {
        crate::limits::check_yaml(src, file)?;
        let de = serde_yaml::Deserializer::from_str(src);
        let raw: RawRobot = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            yaml_error(file, src, &path, e.inner())
        })?;
        build(raw, src, file)
    }

    /// Reads and parses a robot file.
    pub fn from_file(path: &std::path::Path) -> Result<Model, ModelError> {
        let label = path.display().to_string();
        let src = crate::limits::read_text(path)
            .map_err(|e| ModelError::new(&label, "", format!("cannot read the robot file: {e}")))?;
        Model::from_yaml_str(&src, &label)
    }
}
