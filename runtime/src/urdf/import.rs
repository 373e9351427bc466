//! From a URDF chain to an exact Khalil-Kleinfinger table (docs/urdf.md).
//!
//! The moving joints of the path give lines in space (each axis at zero
//! readings, with the sense of a positive reading). Frame j has z along axis
//! j and x along the common normal to axis j+1, with its origin at the foot
//! of that normal; parallel axes take the normal through the previous origin
//! (r = 0) and nearly parallel ones Hayati's beta; frame 0 lies on axis 1
//! and the base six-tuple places it, the tool six-tuple places the tip link.
//! Every number is computed, nothing is rounded beyond what the FK can see.

use std::collections::{HashMap, HashSet};
use std::f64::consts::FRAC_PI_2;
use std::fmt::Write;

use nalgebra::{Matrix3, Vector3};

use super::UrdfError;
use super::xml::{JointType, Urdf};
use crate::model::Model;
use crate::pose::{Pose, perpendiculars};

/// Consecutive axes closer to parallel than this (sine of their angle) take
/// Hayati's beta: their common normal would lie far away (a calibrated
/// URDF's parallel axes are a milliradian apart), and d, r would be huge.
const PARALLEL: f64 = 1e-2;
/// Angles (rad) and lengths (m) within this of a round value are written as
/// that value; the FK moves by less than the tests' 1e-12.
const SNAP: f64 = 1e-14;

/// A chain taken out of a URDF, as a robot model and its YAML.
#[derive(Clone, Debug)]
pub struct Imported {
    /// The table, parsed and validated.
    pub model: Model,
    /// The robot file's text.
    pub yaml: String,
    /// First link of the chain.
    pub base: String,
    /// Last link of the chain.
    pub tip: String,
    /// The path's joints (indices into the URDF's joints), base to tip.
    pub(crate) path: Vec<usize>,
    /// For each moving joint, its child link's frame in the table's frame j
    /// (constant: both turn about the same axis).
    pub(crate) link_in_frame: Vec<Pose>,
}

/// A line in space: a point and a unit direction.
#[derive(Clone, Copy)]
struct Line {
    p: Vector3<f64>,
    u: Vector3<f64>,
}

impl Line {
    fn nearest(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.p + (x - self.p).dot(&self.u) * self.u
    }
}

/// The path of joints from `base` to `tip` (defaults: the root, the only leaf).
fn path(urdf: &Urdf, base: Option<&str>, tip: Option<&str>) -> Result<(String, String, Vec<usize>), UrdfError> {
    // Every step below is linear in the URDF: a lookup per joint and link,
    // one walk up from each link that stops where an earlier walk passed.
    let known: HashSet<&str> = urdf.links.iter().map(|(n, _)| n.as_str()).collect();
    let mut parent_of: HashMap<&str, usize> = HashMap::new();
    let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
    for (i, j) in urdf.joints.iter().enumerate() {
        for l in [&j.parent, &j.child] {
            if !known.contains(l.as_str()) {
                return Err(urdf.error(
                    Some(j.line),
                    format!("joint `{}` names link `{l}`, which is not defined", j.name),
                ));
            }
        }
        if let Some(&first) = parent_of.get(j.child.as_str()) {
            return Err(urdf.error(
                Some(j.line),
                format!(
                    "link `{}` is the child of joint `{}` and of joint `{}` (line {}): a URDF is a tree",
                    j.child, j.name, urdf.joints[first].name, urdf.joints[first].line
                ),
            ));
        }
        parent_of.insert(&j.child, i);
        children.entry(&j.parent).or_default().push(i);
    }
    let roots: Vec<&str> = urdf
        .links
        .iter()
        .map(|(n, _)| n.as_str())
        .filter(|n| !parent_of.contains_key(n))
        .collect();
    // No cycle: each walk up ends at a root or at a link an earlier walk
    // reached (its way up is known to end); one that meets itself is a cycle.
    let mut ends: HashSet<&str> = HashSet::new();
    for (n, _) in &urdf.links {
        let mut trail: HashSet<&str> = HashSet::new();
        let mut at = n.as_str();
        while !ends.contains(at) && trail.insert(at) {
            match parent_of.get(at) {
                Some(&i) => at = urdf.joints[i].parent.as_str(),
                None => break,
            }
        }
        if trail.contains(at) && !ends.contains(at) && parent_of.contains_key(at) {
            let i = parent_of[at];
            return Err(urdf.error(
                Some(urdf.joints[i].line),
                format!("the joints form a cycle through link `{at}`"),
            ));
        }
        ends.extend(trail);
    }
    let link_named = |what: &str, name: &str| -> Result<(), UrdfError> {
        if urdf.has_link(name) {
            Ok(())
        } else {
            let names: Vec<&str> = urdf.links.iter().map(|(n, _)| n.as_str()).collect();
            Err(urdf.error(
                None,
                format!("--{what} `{name}`: no such link (links: {})", names.join(", ")),
            ))
        }
    };
    let base = match base {
        Some(b) => {
            link_named("base", b)?;
            b.to_string()
        }
        None => match roots.as_slice() {
            [r] => r.to_string(),
            _ => {
                return Err(urdf.error(
                    None,
                    format!(
                        "the URDF has several roots ({}): choose one with --base",
                        roots.join(", ")
                    ),
                ));
            }
        },
    };
    // The links below the base: the base and its descendants, found once.
    let mut under: HashSet<&str> = HashSet::from([base.as_str()]);
    let mut stack = vec![base.as_str()];
    while let Some(l) = stack.pop() {
        for &i in children.get(l).map_or(&[][..], Vec::as_slice) {
            let child = urdf.joints[i].child.as_str();
            if under.insert(child) {
                stack.push(child);
            }
        }
    }
    let below = |l: &str| under.contains(l);
    let tip = match tip {
        Some(t) => {
            link_named("tip", t)?;
            t.to_string()
        }
        None => {
            let leaves: Vec<&str> = urdf
                .links
                .iter()
                .map(|(n, _)| n.as_str())
                .filter(|n| !children.contains_key(n) && below(n))
                .collect();
            match leaves.as_slice() {
                [l] => l.to_string(),
                _ => {
                    return Err(urdf.error(
                        None,
                        format!(
                            "below link `{base}` the URDF has {} leaves ({}): choose the chain's end with --tip",
                            leaves.len(),
                            leaves.join(", ")
                        ),
                    ));
                }
            }
        }
    };
    if !below(&tip) {
        return Err(urdf.error(None, format!("link `{tip}` is not below link `{base}`")));
    }
    // The joints from the tip up to the base: the tip is below the base and
    // the links form no cycle, so every link on the way has its parent.
    let mut p = Vec::new();
    let mut at = tip.as_str();
    while at != base {
        let i = parent_of[at];
        p.push(i);
        at = urdf.joints[i].parent.as_str();
    }
    p.reverse();
    Ok((base, tip, p))
}

/// A frame with origin `o`, x axis `x` and z axis `z` (unit, orthogonal).
fn frame(o: Vector3<f64>, x: Vector3<f64>, z: Vector3<f64>) -> Pose {
    let x = (x - x.dot(&z) * z).normalize();
    Pose::from_parts(Matrix3::from_columns(&[x, z.cross(&x), z]), o)
}

/// The unit vector of `v` perpendicular to `u`, or of `fallback`, or any.
fn across(u: &Vector3<f64>, v: Vector3<f64>, fallback: Vector3<f64>) -> Vector3<f64> {
    let w = v - v.dot(u) * u;
    if w.norm() > 1e-12 {
        return w.normalize();
    }
    let f = fallback - fallback.dot(u) * u;
    if f.norm() > 1e-9 {
        f.normalize()
    } else {
        perpendiculars(u).0
    }
}

/// Feet of the common normal of two non-parallel lines.
fn common_normal(a: &Line, b: &Line) -> (Vector3<f64>, Vector3<f64>) {
    let w = a.p - b.p;
    let c = a.u.dot(&b.u);
    let (d, e) = (a.u.dot(&w), b.u.dot(&w));
    let den = 1.0 - c * c;
    (a.p + ((c * e - d) / den) * a.u, b.p + ((e - c * d) / den) * b.u)
}

/// Hayati's (beta, alpha) that turn z onto the local direction `z`:
/// Ry(beta) Rx(alpha) e_z = z, beta small for nearly parallel axes.
fn hayati(z: &Vector3<f64>) -> (f64, f64) {
    let h = z.x.hypot(z.z);
    if z.z >= 0.0 {
        (z.x.atan2(z.z), (-z.y).atan2(h))
    } else {
        ((-z.x).atan2(-z.z), (-z.y).atan2(-h))
    }
}

fn rot_y_x(beta: f64, alpha: f64) -> Matrix3<f64> {
    Pose::rot_y(beta).compose(&Pose::rot_x(alpha)).rot
}

/// (beta, alpha, d, theta, r) of frame `b` in frame `a`; beta only where the
/// axes are parallel (elsewhere x_a is the common normal and beta is 0).
fn table_row(a: &Pose, b: &Pose, with_beta: bool) -> [f64; 5] {
    let rl = a.rot.transpose() * b.rot;
    let z: Vector3<f64> = rl.column(2).into();
    let (beta, alpha) = if with_beta {
        hayati(&z)
    } else {
        (0.0, (-z.y).atan2(z.z))
    };
    let m = rot_y_x(beta, alpha);
    let xr: Vector3<f64> = m.column(0).into();
    let zr: Vector3<f64> = m.column(2).into();
    let t = a.rot.transpose() * (b.pos - a.pos);
    let xb: Vector3<f64> = rl.column(0).into();
    let theta = xr.cross(&xb).dot(&zr).atan2(xr.dot(&xb));
    [beta, alpha, t.dot(&xr), theta, t.dot(&zr)]
}

/// Turns frame `f` about its z so that axis `next` (nearly parallel to z)
/// passes through the plane of Hayati's x and the axis: then d and r reach it.
fn hayati_turn(f: Pose, next: &Line) -> Pose {
    let miss = |phi: f64| {
        let g = f.compose(&Pose::rot_z(phi));
        let (beta, alpha) = hayati(&(g.rot.transpose() * next.u));
        let n = g.rot * rot_y_x(beta, alpha).column(1);
        (n.dot(&(next.p - g.pos)), g)
    };
    let mut phi = 0.0;
    for _ in 0..6 {
        let (m0, _) = miss(phi);
        if m0.abs() < 1e-16 {
            break;
        }
        let slope = (miss(phi + 1e-7).0 - m0) / 1e-7;
        if slope.abs() < 1e-9 {
            break;
        }
        phi -= m0 / slope;
    }
    miss(phi).1
}

/// `v` (m) as the file writes it: 0 for rounding noise, a round decimal where
/// the difference is below what double precision resolves.
fn length(v: f64) -> String {
    if v.abs() < SNAP {
        return "0".into();
    }
    let r = (v * 1e12).round() / 1e12;
    number(if (r - v).abs() <= SNAP * v.abs().max(1.0) { r } else { v })
}

/// `v` (rad) in degrees: exact multiples of 90 where the axes are.
fn angle(v: f64) -> String {
    let k = (v / FRAC_PI_2).round();
    if (v - k * FRAC_PI_2).abs() < SNAP {
        return number(if k == -2.0 { 180.0 } else { k * 90.0 });
    }
    let deg = v.to_degrees();
    let r = (deg * 1e9).round() / 1e9;
    number(if (r - deg).abs() <= SNAP.to_degrees() { r } else { deg })
}

/// A joint limit (rad) in degrees, without the conversion's last-digit noise.
fn limit_angle(v: f64) -> String {
    let deg = v.to_degrees();
    let r = (deg * 1e9).round() / 1e9;
    number(if (r - deg).abs() <= 1e-12 * deg.abs().max(1.0) {
        r
    } else {
        deg
    })
}

fn number(v: f64) -> String {
    let v = if v == 0.0 { 0.0 } else { v };
    if v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else {
        format!("{v:?}")
    }
}

fn yaml_name(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c)) {
        s.to_string()
    } else {
        format!("{s:?}")
    }
}

/// A base or tool frame, nonzero entries only: in the `x .. yaw` form
/// (URDF's own), or Khalil's where that one is singular (the frame's x
/// along its parent's z), see `etalon::frames::best_form`.
fn frame_text(key: &str, p: &Pose) -> Option<String> {
    let form = crate::frames::best_form(crate::model::FrameForm::XyzRpy, p);
    let parts: Vec<String> = form
        .kinds()
        .iter()
        .zip(p.to_form(form))
        .map(|(k, v)| {
            let t = if k.is_rotation() { angle(v) } else { length(v) };
            (k.key(), t)
        })
        .filter(|(_, t)| t != "0")
        .map(|(n, t)| format!("{n}: {t}"))
        .collect();
    // Khalil's form is chosen only away from the identity, so it always
    // writes one of its keys (which is what marks the form).
    (!parts.is_empty()).then(|| format!("{key}: {{ {} }}\n", parts.join(", ")))
}

/// The frames of a model at zero readings (base through each joint frame)
/// and the end effector: what the export moves the link frames with.
pub(crate) fn frames_at_zero(m: &Model) -> (Vec<Pose>, Pose) {
    let mut cur = Pose::of_frame6(&m.base);
    let mut out = Vec::with_capacity(m.joints.len());
    for j in &m.joints {
        cur = cur
            .compose(&Pose::rot_y(j.beta.unwrap_or(0.0)))
            .compose(&Pose::rot_x(j.alpha))
            .compose(&Pose::translation(j.d, 0.0, 0.0))
            .compose(&Pose::rot_z(j.theta))
            .compose(&Pose::translation(0.0, 0.0, j.r));
        out.push(cur);
    }
    let tip = cur.compose(&Pose::of_frame6(&m.tool));
    (out, tip)
}

/// Imports the chain from `base` to `tip` of a URDF.
pub fn import(urdf: &Urdf, base: Option<&str>, tip: Option<&str>) -> Result<Imported, UrdfError> {
    let (base, tip, path) = path(urdf, base, tip)?;
    let most = crate::model::limits::MAX_JOINTS;
    if path.len() > most {
        return Err(urdf.error(
            Some(urdf.joints[path[most]].line),
            format!(
                "the chain from link `{base}` to link `{tip}` has {} joints; etalon takes chains of up to {most} (this is joint {})",
                path.len(),
                most + 1
            ),
        ));
    }
    // World poses at zero readings: the joint frames (= child link frames).
    let mut cur = Pose::identity();
    let mut axes: Vec<(usize, Line, Pose)> = Vec::new();
    for &i in &path {
        let j = &urdf.joints[i];
        cur = cur.compose(&j.origin);
        match j.kind {
            JointType::Floating | JointType::Planar => {
                return Err(urdf.error(
                    Some(j.line),
                    format!(
                        "joint `{}` is {}: a serial chain has one reading per joint (choose --base/--tip around it)",
                        j.name,
                        if j.kind == JointType::Floating {
                            "floating"
                        } else {
                            "planar"
                        }
                    ),
                ));
            }
            JointType::Fixed => {}
            _ => {
                if let Some(m) = &j.mimic {
                    return Err(urdf.error(
                        Some(j.line),
                        format!(
                            "joint `{}` mimics `{}`: etalon gives every moving joint of the chain its own reading, so a mimic joint cannot be on it (end the chain before it with --tip)",
                            j.name, m.joint
                        ),
                    ));
                }
                axes.push((
                    i,
                    Line {
                        p: cur.pos,
                        u: (cur.rot * j.axis).normalize(),
                    },
                    cur,
                ));
            }
        }
    }
    let tip_pose = cur;
    if axes.is_empty() {
        return Err(urdf.error(None, format!("no moving joint between link `{base}` and link `{tip}`")));
    }
    // Frame 0 on axis 1: x along the normal from the world z axis.
    let a1 = axes[0].1;
    let zw = Line {
        p: Vector3::zeros(),
        u: Vector3::z(),
    };
    let f0 = if zw.u.cross(&a1.u).norm() > PARALLEL {
        let (fw, f1) = common_normal(&zw, &a1);
        frame(f1, across(&a1.u, f1 - fw, zw.u.cross(&a1.u)), a1.u)
    } else {
        let o = a1.nearest(&Vector3::zeros());
        frame(o, across(&a1.u, o, Vector3::x()), a1.u)
    };
    // Frames 1..n: each placed by the next axis, the last by the tip.
    let n = axes.len();
    let mut frames: Vec<Pose> = Vec::with_capacity(n);
    let mut parallel = vec![false; n];
    for k in 0..n {
        let a = axes[k].1;
        let prev = if k == 0 { f0 } else { frames[k - 1] };
        let x_prev: Vector3<f64> = prev.rot.column(0).into();
        let next = if k + 1 < n {
            axes[k + 1].1
        } else {
            Line {
                p: tip_pose.pos,
                u: tip_pose.rot.column(2).into(),
            }
        };
        let f = if a.u.cross(&next.u).norm() > PARALLEL {
            let (fa, fb) = common_normal(&a, &next);
            frame(fa, across(&a.u, fb - fa, a.u.cross(&next.u)), a.u)
        } else {
            let o = a.nearest(&prev.pos);
            // The tip's tilt (if any) about x, so that the tool's alpha carries it.
            let fallback = if k + 1 < n {
                x_prev
            } else {
                let tilt = a.u.cross(&next.u);
                if tilt.norm() > 0.0 {
                    tilt
                } else {
                    tip_pose.rot.column(0).into()
                }
            };
            let f = frame(o, across(&a.u, next.p - o, fallback), a.u);
            if k + 1 < n {
                parallel[k + 1] = true;
                hayati_turn(f, &next)
            } else {
                f
            }
        };
        frames.push(f);
    }
    // The table.
    let mut y = String::new();
    let _ = writeln!(
        y,
        "# Imported from {} by `etalon import`: the chain from link `{base}` to link `{tip}`.",
        urdf.file
    );
    let _ = writeln!(
        y,
        "# Readings are the URDF joint positions; frames as in etalon's docs/urdf.md."
    );
    let _ = writeln!(y, "name: {}", yaml_name(&urdf.name));
    // The chain, so that `etalon export` finds it again without --base/--tip.
    let file = std::path::Path::new(&urdf.file)
        .file_name()
        .map_or(urdf.file.clone(), |f| f.to_string_lossy().into_owned());
    let _ = writeln!(
        y,
        "urdf: {{ file: {}, base: {}, tip: {} }}",
        yaml_name(&file),
        yaml_name(&base),
        yaml_name(&tip)
    );
    let _ = writeln!(y, "units: {{ length: m, angle: deg }}");
    if let Some(t) = frame_text("base", &f0) {
        y.push_str(&t);
    }
    if let Some(t) = frame_text("tool", &frames[n - 1].inverse().compose(&tip_pose)) {
        y.push_str(&t);
    }
    let _ = writeln!(y, "joints:");
    for k in 0..n {
        let j = &urdf.joints[axes[k].0];
        let prev = if k == 0 { f0 } else { frames[k - 1] };
        let [beta, alpha, d, theta, r] = table_row(&prev, &frames[k], parallel[k]);
        let sigma = if j.kind == JointType::Prismatic { 1 } else { 0 };
        let _ = write!(
            y,
            "  - {{ sigma: {sigma}, alpha: {}, d: {}, theta: {}, r: {}",
            angle(alpha),
            length(d),
            angle(theta),
            length(r)
        );
        if angle(beta) != "0" {
            let _ = write!(y, ", beta: {}", angle(beta));
        }
        if let Some((lo, hi)) = j.limits {
            let f = |v: f64| if sigma == 1 { length(v) } else { limit_angle(v) };
            let _ = write!(y, ", limits: [{}, {}]", f(lo), f(hi));
        }
        let _ = writeln!(y, ", name: {} }}", yaml_name(&j.name));
    }
    let model = Model::from_yaml_str(&y, &format!("{} (imported)", urdf.file)).map_err(|e| {
        urdf.error(
            None,
            format!("the imported table does not validate (a bug in etalon): {e}"),
        )
    })?;
    // Each child link in its table frame, from the model as parsed (so that
    // a nominal export gives the original origins back).
    let (mframes, _) = frames_at_zero(&model);
    let moving = model.moving_joints();
    let link_in_frame = axes
        .iter()
        .zip(&moving)
        .map(|((_, _, link), &mj)| mframes[mj].inverse().compose(link))
        .collect();
    Ok(Imported {
        model,
        yaml: y,
        base,
        tip,
        path,
        link_in_frame,
    })
}
