//! The readable summaries printed on the terminal.

use std::fmt::Write;

use super::human::{angle, length, significant};
use super::{in_file_units, method_name, unit_name};
use crate::calibrate::{Calibration, ErrorStats};
use crate::identify::Identifiability;
use crate::methods::classical::ClassicalFit;
use crate::methods::constrained::ConstrainedFit;
use crate::methods::vision::VisionFit;
use crate::model::{Model, Unit};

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

/// The solver's verdict, iterations (`detail` after them) and stop reason.
fn solver_line<X>(s: &mut String, cal: &Calibration<X>, detail: &str) {
    let _ = writeln!(
        s,
        "  solver: {} after {} iterations{detail}; {}",
        if cal.stop.converged() {
            "converged"
        } else {
            "NOT CONVERGED"
        },
        cal.iterations,
        cal.stop.describe()
    );
}

/// Where the weights came from.
fn weights_origin<X>(cal: &Calibration<X>) -> &'static str {
    if cal.weights_estimated {
        "estimated from the data"
    } else {
        "as given"
    }
}

/// The identifiability section, then the calibration's notes.
fn identifiability_and_notes<X>(s: &mut String, cal: &Calibration<X>) {
    s.push('\n');
    s.push_str(&identifiability_text(&cal.identifiability, "Identifiability"));
    for n in &cal.notes {
        let _ = writeln!(s, "note: {n}");
    }
}

/// The lack-of-fit test and the error to expect on new poses (classical
/// methods): what the parameters' uncertainty does not cover.
fn lack_of_fit_lines(s: &mut String, cal: &Calibration<ClassicalFit>) {
    let Some(lof) = cal.lack_of_fit() else {
        return;
    };
    let _ = match (lof.p_value, lof.unexplained_pos) {
        (None, _) => writeln!(
            s,
            "  lack of fit: not separable from noise: the weights were estimated from these residuals ({} per coordinate); give the instrument's --sigma-pos to test the model against it",
            length(lof.residual_pos)
        ),
        (Some(p), Some(u)) => writeln!(
            s,
            "  lack of fit: chi2/dof {:.3} on {} dof (p = {p:.1e}) against the stated noise: the model leaves {} per coordinate unexplained",
            lof.chi2_per_dof,
            lof.dof,
            length(u)
        ),
        (Some(p), None) => writeln!(
            s,
            "  lack of fit: none seen: chi2/dof {:.3} on {} dof (p = {p:.2}) against the stated noise",
            lof.chi2_per_dof, lof.dof
        ),
    };
    let _ = write!(
        s,
        "  expected position error of a new pose like the measured ones (same day and frames, configurations within those measured; 3D RMS): {} (residual scatter {} per coordinate, parameter uncertainty {})",
        length(lof.expected_new_pos_rms),
        length(lof.residual_pos),
        length(cal.predicted.map_or(0.0, |p| p.rms))
    );
    match &cal.extra.holdout {
        Some(h) => {
            let _ = writeln!(s, "; held-out, measured: {}", length(h.calibrated.pos_rms));
        }
        None => s.push('\n'),
    }
    let _ = writeln!(
        s,
        "  not covered: another day with the frames carried over (measure a few poses that day and compare them with etalon fk of the written file), nor configurations unlike the measured ones (etalon fk and compensate of the written file flag those)"
    );
}

/// The predicted position uncertainty as a report line; `what` says where.
fn prediction_line(s: &mut String, p: Option<crate::calibrate::Prediction>, what: &str) {
    if let Some(p) = p {
        let _ = writeln!(
            s,
            "  predicted position uncertainty of the calibrated model's tool point (1 sigma, from the covariance{what}): RMS {}, max {}",
            length(p.rms),
            length(p.max)
        );
    }
}

fn stats_row(s: &mut String, label: &str, e: &ErrorStats, orientation: bool) {
    // One unit per column: mm, four significant digits.
    let mm = |v: f64| significant(v * 1e3, 4);
    let _ = write!(
        s,
        "  {label:<22} {:>10} {:>10} {:>10} mm",
        mm(e.pos_mean),
        mm(e.pos_rms),
        mm(e.pos_max)
    );
    if orientation {
        let deg = |v: f64| significant(v.to_degrees(), 4);
        let _ = write!(
            s,
            "   {:>9} {:>9} {:>9} deg",
            deg(e.rot_mean),
            deg(e.rot_rms),
            deg(e.rot_max)
        );
    }
    s.push('\n');
}

/// The readable summary of a calibration.
pub fn classical_calibration_text(cal: &Calibration<ClassicalFit>, nominal: &Model) -> String {
    let mut s = String::new();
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
    solver_line(&mut s, cal, &format!(" ({} evaluations)", cal.evaluations));
    let _ = writeln!(
        s,
        "  weights: sigma_position {}{}, {}; a posteriori variance factor {:.3}",
        length(cal.weights.pos),
        if orientation {
            format!(", sigma_orientation {}", angle(cal.weights.rot))
        } else {
            String::new()
        },
        weights_origin(cal),
        cal.variance_factor
    );
    identifiability_and_notes(&mut s, cal);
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
    stats_row(&mut s, "nominal", &cal.extra.fit.nominal, orientation);
    stats_row(&mut s, "nominal, registered", &cal.extra.fit.initial, orientation);
    stats_row(&mut s, "calibrated", &cal.extra.fit.calibrated, orientation);
    if let Some(h) = &cal.extra.holdout {
        let _ = writeln!(s, "  held-out poses");
        stats_row(&mut s, "nominal", &h.nominal, orientation);
        stats_row(&mut s, "nominal, registered", &h.initial, orientation);
        stats_row(&mut s, "calibrated", &h.calibrated, orientation);
    }
    prediction_line(&mut s, cal.predicted, "");
    lack_of_fit_lines(&mut s, cal);
    s.push('\n');
    let _ = writeln!(
        s,
        "Parameters (file units)         nominal       estimate        change     std"
    );
    for (k, name) in cal.names.iter().enumerate() {
        let unit = cal.units[k];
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
/// mean, standard deviation and maximum, in the units of the error table.
pub fn cross_validation_text(k: usize, cv: &ErrorStats, fit: &ErrorStats, orientation: bool) -> String {
    let mut s = format!("\nCross-validation ({k} folds) against in-sample, mean / std / max:\n");
    for (label, e) in [("in-sample", fit), ("cross-validated", cv)] {
        let _ = write!(
            s,
            "  {label:<16} position {} / {} / {}",
            length(e.pos_mean),
            length(e.pos_std),
            length(e.pos_max)
        );
        if orientation {
            let _ = write!(
                s,
                "   orientation {} / {} / {}",
                angle(e.rot_mean),
                angle(e.rot_std),
                angle(e.rot_max)
            );
        }
        s.push('\n');
    }
    s
}

/// The model selection block: the cross-validated error of each nested set
/// and what was chosen, in the units of the error table.
pub fn selection_text(sel: &crate::select::Selection, orientation: bool) -> String {
    let mut s = format!(
        "\nModel selection ({} folds): joint parameters fitted, strongest first, against the cross-validated error\n",
        sel.folds
    );
    for (i, st) in sel.steps.iter().enumerate() {
        let mark = if sel.chosen == Some(i) { "  <- chosen" } else { "" };
        let _ = write!(s, "  {:<12} position {} RMS", st.label, length(st.position_rms));
        if orientation {
            let _ = write!(s, ", orientation {}", angle(st.orientation_rms));
        }
        let _ = writeln!(s, ", score {:.4} +- {:.4}{mark}", st.score, st.standard_error);
    }
    match sel.chosen {
        None => s.push_str(
            "  the folds are too small to fit every identifiable parameter: no smaller set can be shown to predict better; all are fitted\n",
        ),
        Some(_) if sel.held().is_empty() => {
            s.push_str("  every identifiable parameter is fitted: no other set predicts better by more than its standard error\n")
        }
        Some(_) => {
            let _ = writeln!(
                s,
                "  held at their nominal values (the chosen set predicts better than all by more than its standard error): {}",
                sel.held().join(", ")
            );
        }
    }
    s
}

/// The gear ratios' prior: its width, the evidence, what it did.
pub fn gear_prior_text(g: &crate::select::GearPrior) -> String {
    let mut s = String::from("\nGear ratios (empirical Bayes prior, `--select prior`):\n");
    let est: Vec<String> = g
        .gears
        .iter()
        .zip(&g.estimate)
        .filter_map(|(n, e)| e.map(|e| format!("{n} {:+.3e}", e)))
        .collect();
    let _ = writeln!(s, "  fitted freely, relative to nominal: {}", est.join(", "));
    let _ = writeln!(
        s,
        "  their spread beyond their own uncertainty: tau {:.3e} (2 ln likelihood ratio {:.2}, p = {:.3})",
        g.tau_ml, g.evidence, g.p_value
    );
    if g.tau > 0.0 && !g.changes_fit() {
        let _ = writeln!(
            s,
            "  the prior N(nominal, ({:.3e} x nominal)^2) would move no estimate by more than {:.1e} of its deviation: the fit without it stands",
            g.tau, g.pull
        );
    } else if g.tau > 0.0 {
        let _ = writeln!(
            s,
            "  each gear ratio fitted with the prior N(nominal, ({:.3e} x nominal)^2): the estimates and deviations above are a posteriori",
            g.tau
        );
    } else {
        let _ = writeln!(
            s,
            "  the data show no gear error (p not below {}): held at their nominal values: {}",
            crate::calibrate::driver::SIGNIFICANCE,
            g.held().join(", ")
        );
    }
    s
}

/// The readable summary of a constrained or self-calibration.
pub fn constrained_calibration_text(cal: &Calibration<ConstrainedFit>, nominal: &Model, rows: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "etalon calibrate: robot {}, method {}, {} configurations",
        nominal.name,
        cal.extra.constraint.method_name(),
        rows
    );
    solver_line(&mut s, cal, "");
    let _ = writeln!(
        s,
        "  weights: sigma {}{}, {}; residual RMS {:.4e} -> {:.4e} (SI)",
        length(cal.weights.pos),
        if matches!(
            cal.extra.constraint,
            crate::methods::constrained::Constraint::Same { orientation: true }
        ) {
            format!(", {}", angle(cal.weights.rot))
        } else {
            String::new()
        },
        weights_origin(cal),
        cal.extra.residual_rms.0,
        cal.extra.residual_rms.1
    );
    prediction_line(&mut s, cal.predicted, ", up to the placement the method cannot see");
    identifiability_and_notes(&mut s, cal);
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

/// The readable summary of a vision calibration.
pub fn vision_calibration_text(cal: &Calibration<VisionFit>, nominal: &Model, poses: usize, pixels: usize) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "etalon calibrate: robot {}, method vision, {poses} poses, {pixels} observed points",
        nominal.name
    );
    solver_line(&mut s, cal, "");
    let _ = writeln!(
        s,
        "  pixel sigma {:.3} px ({}); reprojection RMS {:.3} -> {:.3} px",
        cal.weights.pos,
        weights_origin(cal),
        cal.extra.reprojection_rms.0,
        cal.extra.reprojection_rms.1
    );
    prediction_line(&mut s, cal.predicted, ", in the frame of the fixed camera or target");
    identifiability_and_notes(&mut s, cal);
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
    let rows = |s: &mut String, indices: &mut dyn Iterator<Item = usize>| {
        for i in indices {
            let unit = cal.units[i];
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
    };
    let mut board = (0..cal.names.len())
        .filter(|&i| cal.names[i].starts_with("board."))
        .peekable();
    if board.peek().is_some() {
        let _ = writeln!(s, "\nBoard in the world (file units, rotation vector)");
        rows(&mut s, &mut board);
    }
    let _ = writeln!(s, "\nRobot parameters (file units)      start       estimate     std");
    rows(&mut s, &mut (0..cal.p));
    if let Some(w) = &cal.warning {
        let _ = writeln!(s, "WARNING: {w}");
    }
    s
}
