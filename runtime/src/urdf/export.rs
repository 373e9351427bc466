//! A calibrated table back into the URDF it was imported from: each link
//! frame of the chain moves with its table frame, so only the `<origin>` of
//! the chain's joints changes, and only by what the calibration changed; the
//! rest of the text (meshes, inertias, other joints, comments) is kept byte
//! for byte. What URDF cannot say (gear ratios, coupling) goes to a side file.

use std::fmt::Write;

use super::UrdfError;
use super::import::{Imported, frames_at_zero, import};
use super::xml::{Urdf, rpy_near};
use crate::model::Model;
use crate::pose::Pose;

/// Where the calibrated base and tool go.
#[derive(Clone, Debug, Default)]
pub struct ExportOptions {
    /// Add this link as the measurement (world) frame, with a fixed joint to
    /// the chain's base link carrying the calibrated base.
    pub world_link: Option<String>,
    /// The link that carries the calibrated tool: the chain's tip (default,
    /// when a fixed joint leads to it) or a new link added on the tip.
    pub tool_link: Option<String>,
}

/// An exported URDF and what could not go into it.
#[derive(Clone, Debug)]
pub struct Exported {
    /// The URDF's new text.
    pub urdf: String,
    /// The side file (readings' scale per joint, coupling), where the
    /// calibration has gears other than 1 or a coupling.
    pub side_file: Option<String>,
    /// What the user must know (each a sentence).
    pub notes: Vec<String>,
    /// Joints whose origin changed.
    pub changed: Vec<String>,
}

fn num(v: f64) -> String {
    let v = if v.abs() < 1e-15 { 0.0 } else { v };
    let s = format!("{v:?}");
    s.strip_suffix(".0").map_or(s.clone(), str::to_string)
}

fn origin_element(p: &Pose, near: [f64; 3]) -> String {
    let rpy = rpy_near(p, near);
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        num(p.pos.x),
        num(p.pos.y),
        num(p.pos.z),
        num(rpy[0]),
        num(rpy[1]),
        num(rpy[2])
    )
}

/// Equal up to the rounding of an import and an export (a calibration moves
/// a frame by micrometres at least): the original text is then kept.
fn same(a: &Pose, b: &Pose) -> bool {
    (a.rot - b.rot).abs().max() < 1e-11 && (a.pos - b.pos).abs().max() < 1e-11
}

/// Writes `calibrated` (a table imported from `urdf` with the same `base`
/// and `tip`, then calibrated) back into the URDF.
pub fn export(
    urdf: &Urdf,
    calibrated: &Model,
    base: Option<&str>,
    tip: Option<&str>,
    options: &ExportOptions,
) -> Result<Exported, UrdfError> {
    // The chain the robot file records where none is named.
    let recorded = calibrated.urdf.as_ref();
    let base = base.or(recorded.map(|u| u.base.as_str()));
    let tip = tip.or(recorded.map(|u| u.tip.as_str()));
    let nominal: Imported = import(urdf, base, tip)?;
    let names = |m: &Model| -> Vec<String> {
        m.moving_joints()
            .iter()
            .map(|&j| m.joints[j].name.clone().unwrap_or_else(|| format!("j{}", j + 1)))
            .collect()
    };
    let (want, have) = (names(&nominal.model), names(calibrated));
    if want != have || calibrated.joints.len() != nominal.model.joints.len() {
        return Err(urdf.error(
            None,
            format!(
                "the robot file's joints ({}) are not the URDF's chain from `{}` to `{}` ({}); import and export with the same --base and --tip",
                have.join(", "),
                nominal.base,
                nominal.tip,
                want.join(", ")
            ),
        ));
    }
    let (cf, c_tip) = frames_at_zero(calibrated);
    // The base link moves with frame 0: W' = B' B^-1 in the measurement frame.
    let world = Pose::of_frame6(&calibrated.base).compose(&Pose::of_frame6(&nominal.model.base).inverse());
    let rel = world.inverse();
    let moving = calibrated.moving_joints();
    let mut replace: Vec<(usize, String)> = Vec::new(); // (joint index, new origin element)
    let mut changed = Vec::new();
    let mut notes = Vec::new();
    let mut cur = Pose::identity(); // calibrated pose of the current link, base link frame
    let mut k = 0;
    let last_moving = nominal
        .path
        .iter()
        .rposition(|&i| urdf.joints[i].kind.moves())
        .expect("a chain has a moving joint");
    let tip_in_base = rel.compose(&c_tip);
    let mut tool_joint = None;
    for (pos, &i) in nominal.path.iter().enumerate() {
        let j = &urdf.joints[i];
        if j.kind.moves() {
            let link = rel.compose(&cf[moving[k]]).compose(&nominal.link_in_frame[k]);
            let origin = cur.inverse().compose(&link);
            if !same(&origin, &j.origin) {
                replace.push((i, origin_element(&origin, j.rpy)));
                changed.push(j.name.clone());
            }
            cur = link;
            k += 1;
        } else if pos > last_moving
            && pos == nominal.path.len() - 1
            && options.tool_link.as_deref().is_none_or(|t| t == j.child)
        {
            // The fixed joint into the tip link carries the calibrated tool.
            let origin = cur.inverse().compose(&tip_in_base);
            if !same(&origin, &j.origin) {
                replace.push((i, origin_element(&origin, j.rpy)));
                changed.push(j.name.clone());
            }
            cur = tip_in_base;
            tool_joint = Some(i);
        } else {
            cur = cur.compose(&j.origin);
        }
    }
    let mut added = String::new();
    if tool_joint.is_none() {
        // The tip is not reached by a fixed joint of its own (or another tool
        // link was asked for): the tool goes on a new link.
        let rest = cur.inverse().compose(&tip_in_base);
        let name = options
            .tool_link
            .clone()
            .unwrap_or_else(|| format!("{}_tool", nominal.tip));
        if urdf.has_link(&name) {
            return Err(urdf.error(
                None,
                format!(
                    "--tool-link `{name}` exists and is not the chain's tip reached by a fixed joint; name a new link"
                ),
            ));
        }
        if options.tool_link.is_some() || !same(&rest, &Pose::identity()) {
            let _ = write!(
                added,
                "  <link name=\"{name}\"/>\n  <joint name=\"{name}_joint\" type=\"fixed\">\n    <parent link=\"{}\"/>\n    <child link=\"{name}\"/>\n    {}\n  </joint>\n",
                nominal.tip,
                origin_element(&rest, [0.0; 3])
            );
            notes.push(format!(
                "the calibrated tool is link `{name}`, added on `{}` (the chain's tip has no fixed joint of its own to carry it)",
                nominal.tip
            ));
        }
    }
    match &options.world_link {
        Some(w) => {
            if urdf.has_link(w) {
                return Err(urdf.error(None, format!("--world-link `{w}` exists already; name a new link")));
            }
            if let Some(j) = urdf.joints.iter().find(|j| j.child == nominal.base) {
                return Err(urdf.error(
                    Some(j.line),
                    format!(
                        "link `{}` has a parent (joint `{}`): --world-link needs the chain to start at the URDF's root",
                        nominal.base, j.name
                    ),
                ));
            }
            let _ = write!(
                added,
                "  <link name=\"{w}\"/>\n  <joint name=\"{w}_to_{b}\" type=\"fixed\">\n    <parent link=\"{w}\"/>\n    <child link=\"{b}\"/>\n    {}\n  </joint>\n",
                origin_element(&world, [0.0; 3]),
                b = nominal.base
            );
        }
        None if !same(&world, &Pose::identity()) => notes.push(format!(
            "the calibrated base (measurement frame to link `{}`) is not in the URDF: give --world-link to add it as a fixed joint",
            nominal.base
        )),
        None => {}
    }
    // Splice: replace origins (or insert them after the joint's start tag).
    let text = &urdf.text;
    let mut edits: Vec<(usize, usize, String)> = replace
        .into_iter()
        .map(|(i, el)| {
            let j = &urdf.joints[i];
            match &j.origin_range {
                Some(r) => (r.start, r.end, el),
                None => {
                    let at = j.range.start + text[j.range.start..].find('>').expect("a start tag") + 1;
                    (at, at, format!("\n    {el}"))
                }
            }
        })
        .collect();
    if !added.is_empty() {
        edits.push((urdf.robot_end, urdf.robot_end, added));
    }
    edits.sort_by_key(|e| e.0);
    let mut out = String::with_capacity(text.len() + 512);
    let mut at = 0;
    for (s, e, t) in edits {
        out.push_str(&text[at..s]);
        out.push_str(&t);
        at = e;
    }
    out.push_str(&text[at..]);
    // Gears and coupling: a side file for the driver.
    let gears: Vec<(String, f64)> = moving
        .iter()
        .map(|&j| {
            let jt = &calibrated.joints[j];
            (jt.name.clone().unwrap_or_else(|| format!("j{}", j + 1)), jt.gear)
        })
        .collect();
    let side_file = if gears.iter().any(|(_, g)| *g != 1.0) || calibrated.coupling.is_some() {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# etalon: what the URDF cannot say about the calibrated robot `{}`.",
            calibrated.name
        );
        let _ = writeln!(
            s,
            "# The URDF's joint positions are u = C diag(scale) q for the controller's readings q;"
        );
        let _ = writeln!(s, "# the joint offsets are in the URDF's origins already.");
        let _ = writeln!(s, "joints:");
        for (n, g) in &gears {
            let _ = writeln!(s, "  - {{ name: {n}, scale: {} }}", num(*g));
        }
        if let Some(c) = &calibrated.coupling {
            let _ = writeln!(s, "coupling: {}", crate::model::write::matrix_yaml(c));
        }
        notes.push(
            "gear ratios other than 1 (or a coupling) cannot be written in URDF: the side file gives the readings' scale per joint; without it the URDF is exact only for the joint positions u, not the readings".into(),
        );
        Some(s)
    } else {
        None
    };
    Ok(Exported {
        urdf: out,
        side_file,
        notes,
        changed,
    })
}
