//! Reports: a readable summary for the terminal and JSON for tools, in the
//! robot file's units (positions in its length unit, angles in degrees).

use std::fmt::Write;

use serde_json::{Value, json};

use crate::calibrate::{Calibration, Comparison, ErrorStats};
use crate::identify::Identifiability;
use crate::methods::classical::ClassicalFit;
use crate::methods::constrained::GroupFit;
use crate::methods::vision::{self, VisionFit};
use crate::model::{Model, Unit};

fn length_scale(model: &Model) -> f64 {
    1.0 / model.units.to_si(Unit::Length)
}

/// A parameter value or deviation in file units.
fn in_file_units(model: &Model, unit: Unit, v: f64) -> f64 {
    model.units.value_from_si(unit, v)
}

fn unit_name(model: &Model, unit: Unit) -> &'static str {
    match unit {
        Unit::Length => model.units.length_name(),
        Unit::Angle => model.units.angle_name(),
        Unit::Ratio => "",
    }
}

/// JSON of error statistics, in file length units and degrees.
pub fn stats_json(model: &Model, s: &ErrorStats) -> Value {
    let l = length_scale(model);
    json!({
        "poses": s.n,
        "position": { "mean": s.pos_mean * l, "std": s.pos_std * l, "rms": s.pos_rms * l, "max": s.pos_max * l, "unit": model.units.length_name() },
        "orientation": { "mean": s.rot_mean.to_degrees(), "std": s.rot_std.to_degrees(), "rms": s.rot_rms.to_degrees(), "max": s.rot_max.to_degrees(), "unit": "deg" },
    })
}

fn comparison_json(model: &Model, c: &Comparison) -> Value {
    json!({
        "nominal": stats_json(model, &c.nominal),
        "initial": stats_json(model, &c.initial),
        "calibrated": stats_json(model, &c.calibrated),
    })
}

/// JSON of an identifiability report.
pub fn identifiability_json(id: &Identifiability) -> Value {
    let o = id.observability();
    json!({
        "parameters": id.names.len(),
        "identifiable": id.kept.iter().map(|&k| id.names[k].clone()).collect::<Vec<_>>(),
        "unidentifiable": id.dropped.iter().map(|d| json!({
            "name": id.names[d.index],
            "why": id.describe(d),
            "absorbed_by": match &d.absorbed {
                crate::identify::Absorbed::NoEffect => Value::Array(vec![]),
                crate::identify::Absorbed::By(l) => l.iter().map(|(k, c)| json!({"name": id.names[*k], "coefficient": c})).collect(),
            },
        })).collect::<Vec<_>>(),
        "rank": id.rank(),
        "observations": id.observations,
        "condition_number": finite_or_null(id.condition()),
        "observability": { "O1": o[0], "O2": o[1], "O3": o[2], "O4": o[3], "O5": o[4] },
        "singular_values": id.singular_values,
        "rank_tolerance": id.tolerance,
    })
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The readable identifiability report.
pub fn identifiability_text(id: &Identifiability, title: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{title}");
    let _ = writeln!(
        s,
        "  {} of {} parameters identifiable from {} poses (rank tolerance {:e})",
        id.rank(),
        id.names.len(),
        id.observations,
        id.tolerance
    );
    let o = id.observability();
    let _ = writeln!(
        s,
        "  condition number {:.4e}; observability O1 {:.4e}, O2 {:.4e}, O3 {:.4e}, O4 {:.4e}, O5 {:.4e}",
        id.condition(),
        o[0],
        o[1],
        o[2],
        o[3],
        o[4]
    );
    if !id.dropped.is_empty() {
        let _ = writeln!(
            s,
            "  not identifiable (held at their nominal values, base parameters at the registered base; their effect is taken by the parameters named):"
        );
        for d in &id.dropped {
            let _ = writeln!(s, "    - {}", id.describe(d));
        }
    }
    s
}

/// What the user should know about a method's blind spots.
pub fn method_notes(id: &Identifiability) -> Vec<String> {
    let mut notes = Vec::new();
    let dropped = |prefix: &str| {
        id.dropped
            .iter()
            .filter(|d| id.names[d.index].starts_with(prefix))
            .count()
    };
    let tool_rot = dropped("tool.");
    if tool_rot > 0 {
        notes.push(format!("{tool_rot} tool parameters are not seen by these measurements (e.g. the tool's orientation with position-only data)"));
    }
    notes
}

/// The name of a classical calibration's method.
fn method_name(cal: &Calibration<ClassicalFit>) -> &'static str {
    if cal.extra.options.orientation {
        "pose"
    } else {
        "position"
    }
}

/// JSON of a calibration.
pub fn calibration_json(cal: &Calibration<ClassicalFit>, nominal: &Model) -> Value {
    let params: Vec<Value> = cal
        .names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let p = nominal.free_params().nth(k).expect("names follow the free parameters");
            let unit = p.unit();
            let status = if cal.identifiability.kept.contains(&k) {
                "identified"
            } else {
                "not identifiable"
            };
            json!({
                "name": name,
                "unit": unit_name(nominal, unit),
                "nominal": in_file_units(nominal, unit, cal.nominal[k]),
                "initial": in_file_units(nominal, unit, cal.start[k]),
                "estimate": in_file_units(nominal, unit, cal.estimate[k]),
                "std": cal.std[k].map(|s| in_file_units(nominal, unit, s)),
                "status": status,
            })
        })
        .collect();
    let fixed: Vec<&str> = nominal
        .params
        .iter()
        .filter(|p| p.fixed)
        .map(|p| p.name.as_str())
        .collect();
    json!({
        "robot": nominal.name,
        "method": method_name(cal),
        "converged": cal.converged(),
        "warning": cal.warning,
        "stop_reason": cal.stop.describe(),
        "iterations": cal.iterations,
        "evaluations": cal.evaluations,
        "loss": format!("{:?}", cal.extra.options.loss).to_lowercase(),
        "weights": {
            "sigma_position": cal.weights.pos * length_scale(nominal),
            "sigma_position_unit": nominal.units.length_name(),
            "sigma_orientation_deg": cal.weights.rot.to_degrees(),
            "estimated_from_data": cal.weights_estimated,
        },
        "variance_factor": finite_or_null(cal.variance_factor),
        "start": { "base_registered": cal.extra.registration.base_registered, "tool_registered": cal.extra.registration.tool_registered, "notes": cal.extra.registration.notes },
        "fixed_in_robot_file": fixed,
        "identifiability": identifiability_json(&cal.identifiability),
        "parameters": params,
        "correlations": cal.correlations.iter().map(|(a, b, r)| json!({"a": cal.names[*a], "b": cal.names[*b], "r": r})).collect::<Vec<_>>(),
        "fit": comparison_json(nominal, &cal.extra.fit),
        "holdout": cal.extra.holdout.as_ref().map(|h| comparison_json(nominal, h)),
        "predicted_position_std": prediction_json(cal.predicted, nominal),
        "outliers": cal.extra.outliers.iter().map(|o| json!({"index": o.index, "line": o.line, "whitened_norm": o.norm, "weight": o.weight})).collect::<Vec<_>>(),
    })
}

/// The predicted position uncertainty as JSON (file length unit).
fn prediction_json(p: Option<crate::calibrate::Prediction>, nominal: &Model) -> Value {
    let l = length_scale(nominal);
    json!(p.map(|p| json!({"rms": p.rms * l, "max": p.max * l, "unit": nominal.units.length_name()})))
}

/// The predicted position uncertainty as a report line; `what` says where.
fn prediction_line(s: &mut String, p: Option<crate::calibrate::Prediction>, nominal: &Model, what: &str) {
    if let Some(p) = p {
        let l = length_scale(nominal);
        let _ = writeln!(
            s,
            "  predicted position uncertainty of the calibrated model's tool point (1 sigma, from the covariance{what}): RMS {:.6}, max {:.6} {}",
            p.rms * l,
            p.max * l,
            nominal.units.length_name()
        );
    }
}

fn stats_row(s: &mut String, label: &str, e: &ErrorStats, l: f64, unit: &str, orientation: bool) {
    let _ = write!(
        s,
        "  {label:<22} {:>10.6} {:>10.6} {:>10.6} {unit}",
        e.pos_mean * l,
        e.pos_rms * l,
        e.pos_max * l
    );
    if orientation {
        let _ = write!(
            s,
            "   {:>9.5} {:>9.5} {:>9.5} deg",
            e.rot_mean.to_degrees(),
            e.rot_rms.to_degrees(),
            e.rot_max.to_degrees()
        );
    }
    s.push('\n');
}

/// The readable summary of a calibration.
pub fn calibration_text(cal: &Calibration<ClassicalFit>, nominal: &Model) -> String {
    let mut s = String::new();
    let l = length_scale(nominal);
    let lu = nominal.units.length_name();
    let orientation = cal.extra.options.orientation;
    let _ = writeln!(
        s,
        "etalon calibrate: robot {}, method {}, {} poses fitted{}",
        nominal.name,
        method_name(cal),
        cal.extra.fit.calibrated.n,
        cal.extra
            .holdout
            .as_ref()
            .map_or(String::new(), |h| format!(", {} held out", h.calibrated.n))
    );
    let _ = writeln!(
        s,
        "  solver: {} after {} iterations ({} evaluations); {}",
        if cal.converged() { "converged" } else { "NOT CONVERGED" },
        cal.iterations,
        cal.evaluations,
        cal.stop.describe()
    );
    let _ = writeln!(
        s,
        "  weights: sigma_position {:.4e} {lu}{}, {}; a posteriori variance factor {:.3}",
        cal.weights.pos * l,
        if orientation {
            format!(", sigma_orientation {:.4e} deg", cal.weights.rot.to_degrees())
        } else {
            String::new()
        },
        if cal.weights_estimated {
            "estimated from the data"
        } else {
            "as given"
        },
        cal.variance_factor
    );
    s.push('\n');
    s.push_str(&identifiability_text(&cal.identifiability, "Identifiability"));
    s.push('\n');
    let head = if orientation {
        "   orientation: mean rms max"
    } else {
        ""
    };
    let _ = writeln!(
        s,
        "Errors                      position: mean       rms        max{head}"
    );
    let _ = writeln!(s, "  fitted poses");
    stats_row(&mut s, "nominal", &cal.extra.fit.nominal, l, lu, orientation);
    stats_row(
        &mut s,
        "nominal, registered",
        &cal.extra.fit.initial,
        l,
        lu,
        orientation,
    );
    stats_row(&mut s, "calibrated", &cal.extra.fit.calibrated, l, lu, orientation);
    if let Some(h) = &cal.extra.holdout {
        let _ = writeln!(s, "  held-out poses");
        stats_row(&mut s, "nominal", &h.nominal, l, lu, orientation);
        stats_row(&mut s, "nominal, registered", &h.initial, l, lu, orientation);
        stats_row(&mut s, "calibrated", &h.calibrated, l, lu, orientation);
    }
    prediction_line(&mut s, cal.predicted, nominal, "");
    s.push('\n');
    let _ = writeln!(
        s,
        "Parameters (file units)         nominal       estimate        change     std"
    );
    for (k, name) in cal.names.iter().enumerate() {
        let p = nominal.free_params().nth(k).expect("names follow the free parameters");
        let unit = p.unit();
        let v = |x: f64| in_file_units(nominal, unit, x);
        let delta = match unit {
            Unit::Ratio => cal.estimate[k] - cal.nominal[k],
            _ => v(cal.estimate[k]) - v(cal.nominal[k]),
        };
        let std = match cal.std[k] {
            Some(sd) => format!("{:.3e}", v(sd)),
            None => "not identifiable".into(),
        };
        let _ = writeln!(
            s,
            "  {name:<14} {:>14.6} {:>14.6} {:>+13.6} {std} {}",
            v(cal.nominal[k]),
            v(cal.estimate[k]),
            delta,
            unit_name(nominal, unit)
        );
    }
    if !cal.correlations.is_empty() {
        let _ = writeln!(s, "\nCorrelations above {}:", cal.settings.correlation_threshold);
        for (a, b, r) in &cal.correlations {
            let _ = writeln!(s, "  {} ~ {}: {:+.3}", cal.names[*a], cal.names[*b], r);
        }
    }
    if !cal.extra.outliers.is_empty() {
        let _ = writeln!(s, "\nOutliers (down-weighted by the robust loss):");
        for o in &cal.extra.outliers {
            let _ = writeln!(
                s,
                "  pose {} (line {}): whitened norm {:.2}, weight {:.3}",
                o.index + 1,
                o.line,
                o.norm,
                o.weight
            );
        }
    }
    for n in &cal.extra.registration.notes {
        let _ = writeln!(s, "note: {n}");
    }
    if let Some(w) = &cal.warning {
        let _ = writeln!(s, "WARNING: {w}");
    }
    s
}

/// The cross-validation lines: in-sample against K-fold errors, with the
/// mean, standard deviation and maximum (orientation also in mrad).
pub fn cross_validation_text(model: &Model, k: usize, cv: &ErrorStats, fit: &ErrorStats, orientation: bool) -> String {
    let l = length_scale(model);
    let lu = model.units.length_name();
    let mut s = format!("\nCross-validation ({k} folds) against in-sample, mean / std / max:\n");
    for (label, e) in [("in-sample", fit), ("cross-validated", cv)] {
        let _ = write!(
            s,
            "  {label:<16} position {:.6} / {:.6} / {:.6} {lu}",
            e.pos_mean * l,
            e.pos_std * l,
            e.pos_max * l
        );
        if orientation {
            let _ = write!(
                s,
                "   orientation {:.4} / {:.4} / {:.4} mrad",
                e.rot_mean * 1e3,
                e.rot_std * 1e3,
                e.rot_max * 1e3
            );
        }
        s.push('\n');
    }
    s
}

/// JSON of a constrained or self-calibration.
pub fn group_calibration_json(cal: &Calibration<GroupFit>, nominal: &Model) -> Value {
    let params: Vec<Value> = cal
        .names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let unit = cal.units[k];
            let conv = |v: f64| in_file_units(nominal, unit, v);
            json!({
                "name": name,
                "unit": unit_name(nominal, unit),
                "start": conv(cal.start[k]),
                "estimate": conv(cal.estimate[k]),
                "std": cal.std[k].map(conv),
                "status": if cal.std[k].is_some() { "identified" } else { "held" },
            })
        })
        .collect();
    json!({
        "robot": nominal.name,
        "constraint": cal.extra.constraint.method_name(),
        "converged": cal.converged(),
        "warning": cal.warning,
        "stop_reason": cal.stop.describe(),
        "iterations": cal.iterations,
        "weights": { "sigma": cal.weights.pos * length_scale(nominal), "sigma_orientation_deg": cal.weights.rot.to_degrees(), "estimated_from_data": cal.weights_estimated },
        "variance_factor": finite_or_null(cal.variance_factor),
        "predicted_position_std": prediction_json(cal.predicted, nominal),
        "residual_rms": { "start": cal.extra.residual_rms.0, "calibrated": cal.extra.residual_rms.1, "unit": "SI" },
        "notes": cal.notes,
        "identifiability": identifiability_json(&cal.identifiability),
        "parameters": params,
    })
}

/// The readable summary of a constrained or self-calibration.
pub fn group_calibration_text(cal: &Calibration<GroupFit>, nominal: &Model, rows: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "etalon calibrate: robot {}, method {}, {} configurations",
        nominal.name,
        cal.extra.constraint.method_name(),
        rows
    );
    let _ = writeln!(
        s,
        "  solver: {} after {} iterations; {}",
        if cal.converged() { "converged" } else { "NOT CONVERGED" },
        cal.iterations,
        cal.stop.describe()
    );
    let _ = writeln!(
        s,
        "  weights: sigma {:.4e} m{}, {}; residual RMS {:.4e} -> {:.4e} (SI)",
        cal.weights.pos,
        if matches!(
            cal.extra.constraint,
            crate::methods::constrained::Constraint::Same { orientation: true }
        ) {
            format!(", {:.4e} rad", cal.weights.rot)
        } else {
            String::new()
        },
        if cal.weights_estimated {
            "estimated from the data"
        } else {
            "as given"
        },
        cal.extra.residual_rms.0,
        cal.extra.residual_rms.1
    );
    prediction_line(
        &mut s,
        cal.predicted,
        nominal,
        ", up to the placement the method cannot see",
    );
    s.push('\n');
    s.push_str(&identifiability_text(&cal.identifiability, "Identifiability"));
    for n in &cal.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let _ = writeln!(
        s,
        "\nParameters (file units)                         start       estimate       std"
    );
    for (k, name) in cal.names.iter().enumerate() {
        let unit = cal.units[k];
        let f = |x: f64| in_file_units(nominal, unit, x);
        let (v, e, sd) = (f(cal.start[k]), f(cal.estimate[k]), cal.std[k].map(f));
        let sd = sd.map_or("held".to_string(), |x| format!("{x:.3e}"));
        let _ = writeln!(s, "  {name:<18} {v:>14.6} {e:>14.6} {sd}");
    }
    if let Some(w) = &cal.warning {
        let _ = writeln!(s, "WARNING: {w}");
    }
    s
}

/// JSON of a vision calibration.
pub fn vision_calibration_json(cal: &Calibration<VisionFit>, nominal: &Model) -> Value {
    let k = vision::intrinsics(cal);
    let std_k: Vec<Value> = (0..8).map(|i| json!(cal.std[cal.p + i])).collect();
    let l = length_scale(nominal);
    json!({
        "robot": nominal.name,
        "method": "vision",
        "converged": cal.converged(),
        "warning": cal.warning,
        "stop_reason": cal.stop.describe(),
        "iterations": cal.iterations,
        "sigma_px": cal.weights.pos,
        "sigma_estimated_from_data": cal.weights_estimated,
        "variance_factor": finite_or_null(cal.variance_factor),
        "predicted_position_std": prediction_json(cal.predicted, nominal),
        "reprojection_rms_px": { "start": cal.extra.reprojection_rms.0, "calibrated": cal.extra.reprojection_rms.1 },
        "intrinsics": crate::camera::INTRINSICS.iter().zip(k).zip(std_k).map(|((n, v), s)| json!({"name": n, "estimate": v, "std": s})).collect::<Vec<_>>(),
        "points": vision::points(cal).iter().map(|p| [p.x * l, p.y * l, p.z * l]).collect::<Vec<_>>(),
        "notes": cal.notes,
        "identifiability": identifiability_json(&cal.identifiability),
        "parameters": cal.names[..cal.p].iter().enumerate().map(|(i, n)| {
            let unit = nominal.free_params().nth(i).expect("free").unit();
            json!({"name": n, "start": in_file_units(nominal, unit, cal.start[i]), "estimate": in_file_units(nominal, unit, cal.estimate[i]), "std": cal.std[i].map(|v| in_file_units(nominal, unit, v))})
        }).collect::<Vec<_>>(),
    })
}

/// The readable summary of a vision calibration.
pub fn vision_calibration_text(cal: &Calibration<VisionFit>, nominal: &Model, poses: usize, pixels: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "etalon calibrate: robot {}, method vision, {poses} poses, {pixels} observed points",
        nominal.name
    );
    let _ = writeln!(
        s,
        "  solver: {} after {} iterations; {}",
        if cal.converged() { "converged" } else { "NOT CONVERGED" },
        cal.iterations,
        cal.stop.describe()
    );
    let _ = writeln!(
        s,
        "  pixel sigma {:.3} px ({}); reprojection RMS {:.3} -> {:.3} px",
        cal.weights.pos,
        if cal.weights_estimated {
            "estimated from the data"
        } else {
            "as given"
        },
        cal.extra.reprojection_rms.0,
        cal.extra.reprojection_rms.1
    );
    prediction_line(
        &mut s,
        cal.predicted,
        nominal,
        ", in the frame of the fixed camera or target",
    );
    s.push('\n');
    s.push_str(&identifiability_text(&cal.identifiability, "Identifiability"));
    for n in &cal.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let _ = writeln!(s, "\nCamera");
    for (i, n) in crate::camera::INTRINSICS.iter().enumerate() {
        let sd = cal.std[cal.p + i].map_or("held".to_string(), |v| format!("{v:.3e}"));
        let _ = writeln!(
            s,
            "  {n:<4} {:>14.6} -> {:>14.6}  std {sd}",
            cal.start[cal.p + i],
            cal.estimate[cal.p + i]
        );
    }
    let _ = writeln!(s, "\nRobot parameters (file units)      start       estimate     std");
    for i in 0..cal.p {
        let unit = nominal.free_params().nth(i).expect("free").unit();
        let f = |v: f64| in_file_units(nominal, unit, v);
        let sd = cal.std[i].map_or("held".to_string(), |v| format!("{:.3e}", f(v)));
        let _ = writeln!(
            s,
            "  {:<14} {:>14.6} {:>14.6} {sd}",
            cal.names[i],
            f(cal.start[i]),
            f(cal.estimate[i])
        );
    }
    if let Some(w) = &cal.warning {
        let _ = writeln!(s, "WARNING: {w}");
    }
    s
}
