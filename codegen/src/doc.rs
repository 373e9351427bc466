//! The doc comment of a generated type: its table, in the file's units.

use std::fmt::Write;

use etalon_model::{FrameRef, Model, ParamKind, ParamRef};

pub(crate) fn table(model: &Model, file: &str) -> String {
    let u = &model.units;
    let mut s = format!(
        " Robot `{}`, compiled from `{file}` (lengths in {}, angles in {}).\n\n",
        model.name,
        u.length_name(),
        u.angle_name()
    );
    if let Some(d) = &model.description {
        let _ = writeln!(s, " {d}\n");
    }
    s.push_str(" | j | sigma | beta | alpha | d | theta | r | gear |\n |---|---|---|---|---|---|---|---|\n");
    for (j, jt) in model.joints.iter().enumerate() {
        let v = |k| model.value_in_file_units(ParamRef::Joint(j, k));
        let beta = jt.beta.map_or("-".to_string(), |_| v(ParamKind::Beta).to_string());
        let gear = jt.reading.map_or("-".to_string(), |_| jt.gear.to_string());
        let _ = writeln!(
            s,
            " | {} | {} | {} | {} | {} | {} | {} | {} |",
            j + 1,
            jt.sigma.number(),
            beta,
            v(ParamKind::Alpha),
            v(ParamKind::D),
            v(ParamKind::Theta),
            v(ParamKind::R),
            gear
        );
    }
    for frame in [FrameRef::Base, FrameRef::Tool] {
        let parts: Vec<String> = model
            .frame(frame)
            .form
            .kinds()
            .iter()
            .map(|&k| format!("{} {}", k.key(), model.value_in_file_units(frame.param(k))))
            .collect();
        let _ = writeln!(s, "\n {}: {}", frame.key(), parts.join(", "));
    }
    let fixed: Vec<&str> = model
        .params
        .iter()
        .filter(|p| p.fixed)
        .map(|p| p.name.as_str())
        .collect();
    let _ = writeln!(
        s,
        "\n {} free parameters; fixed: {}.",
        model.n_free(),
        if fixed.is_empty() {
            "none".to_string()
        } else {
            fixed.join(", ")
        }
    );
    s
}
