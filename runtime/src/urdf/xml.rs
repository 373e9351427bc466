//! Reads a URDF file into links and joints, each with the line it was
//! written on, through `roxmltree` (which keeps byte ranges, so that an
//! export can rewrite single elements and leave the rest of the text as is).

use std::collections::HashMap;
use std::ops::Range;

use nalgebra::Vector3;

use super::UrdfError;
use crate::pose::Pose;

/// What a URDF joint does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// Rotation within limits.
    Revolute,
    /// Rotation without limits.
    Continuous,
    /// Translation along the axis.
    Prismatic,
    /// No motion.
    Fixed,
    /// Six degrees of freedom (not a serial joint).
    Floating,
    /// Motion in a plane (not a serial joint).
    Planar,
}

impl JointType {
    fn parse(s: &str) -> Option<JointType> {
        Some(match s {
            "revolute" => JointType::Revolute,
            "continuous" => JointType::Continuous,
            "prismatic" => JointType::Prismatic,
            "fixed" => JointType::Fixed,
            "floating" => JointType::Floating,
            "planar" => JointType::Planar,
            _ => return None,
        })
    }

    /// Whether the joint has one reading.
    pub fn moves(self) -> bool {
        matches!(self, JointType::Revolute | JointType::Continuous | JointType::Prismatic)
    }
}

/// `<mimic joint=".." multiplier=".." offset=".."/>`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// The joint followed.
    pub joint: String,
    /// Its value times this ...
    pub multiplier: f64,
    /// ... plus this.
    pub offset: f64,
}

/// One `<joint>`.
#[derive(Clone, Debug)]
pub struct UrdfJoint {
    /// `name` attribute.
    pub name: String,
    /// `type` attribute.
    pub kind: JointType,
    /// Parent link name.
    pub parent: String,
    /// Child link name.
    pub child: String,
    /// The origin: parent link frame to joint frame, `xyz` then `rpy`.
    pub origin: Pose,
    /// The origin's `rpy` as written.
    pub rpy: [f64; 3],
    /// Unit axis in the joint frame (default x).
    pub axis: Vector3<f64>,
    /// `<limit lower upper>` for revolute and prismatic joints.
    pub limits: Option<(f64, f64)>,
    /// `<mimic>`, where present.
    pub mimic: Option<Mimic>,
    /// Line of the `<joint>` element (1-based).
    pub line: u32,
    /// Byte range of the whole element.
    pub(crate) range: Range<usize>,
    /// Byte range of its `<origin>` element, where present.
    pub(crate) origin_range: Option<Range<usize>>,
}

/// A parsed URDF: links and joints, and the text they came from.
#[derive(Clone, Debug)]
pub struct Urdf {
    /// `<robot name>`.
    pub name: String,
    /// Link names with their lines.
    pub links: Vec<(String, u32)>,
    /// Joints in file order.
    pub joints: Vec<UrdfJoint>,
    /// The file name used in errors.
    pub file: String,
    /// The text.
    pub(crate) text: String,
    /// Byte offset of `</robot>`.
    pub(crate) robot_end: usize,
}

/// `rpy` as URDF defines it: R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn rpy_pose(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose::translation(xyz[0], xyz[1], xyz[2])
        .compose(&Pose::rot_z(rpy[2]))
        .compose(&Pose::rot_y(rpy[1]))
        .compose(&Pose::rot_x(rpy[0]))
}

/// Roll, pitch and yaw of a rotation nearest to `near` (an origin's
/// original angles): at a quarter-turn pitch only roll - yaw is defined, and
/// the closed form would swap a small change for two large ones.
pub fn rpy_near(p: &Pose, near: [f64; 3]) -> [f64; 3] {
    use nalgebra::{Matrix3, Vector3};
    let at = |a: [f64; 3]| rpy_pose([0.0; 3], a).rot;
    let miss = |a: [f64; 3]| crate::pose::log_so3(&(at(a).transpose() * p.rot));
    let closed = rpy_of(p);
    let mut a = near;
    for _ in 0..20 {
        let e: Vector3<f64> = miss(a);
        if e.norm() < 1e-15 {
            break;
        }
        let mut j = Matrix3::zeros();
        for k in 0..3 {
            let mut b = a;
            b[k] += 1e-7;
            j.set_column(k, &((e - miss(b)) / 1e-7));
        }
        // Least-norm step: where roll and yaw act alike, move both a little.
        let Ok(step) = j.svd(true, true).solve(&e, 1e-9) else {
            break;
        };
        for k in 0..3 {
            a[k] += step[k];
        }
    }
    let wrap = |v: f64| v.sin().atan2(v.cos());
    if miss(a).norm() < 1e-14 { a.map(wrap) } else { closed }
}

/// Roll, pitch and yaw of a rotation (the inverse of [`rpy_pose`]).
pub fn rpy_of(p: &Pose) -> [f64; 3] {
    let r = &p.rot;
    let cp = r[(0, 0)].hypot(r[(1, 0)]);
    let pitch = (-r[(2, 0)]).atan2(cp);
    if cp > 1e-12 {
        [r[(2, 1)].atan2(r[(2, 2)]), pitch, r[(1, 0)].atan2(r[(0, 0)])]
    } else {
        // Pitch at a quarter turn: only roll - yaw (or roll + yaw) is seen.
        [0.0, pitch, (-r[(0, 1)]).atan2(r[(1, 1)])]
    }
}

/// Where each line of a text starts: the line of a byte offset by binary
/// search (roxmltree's `text_pos_at` scans from the start each time, which
/// made reading a URDF quadratic in its length).
struct LineIndex(Vec<usize>);

impl LineIndex {
    fn new(text: &str) -> LineIndex {
        LineIndex(
            std::iter::once(0)
                .chain(text.match_indices('\n').map(|(i, _)| i + 1))
                .collect(),
        )
    }

    /// The 1-based line of byte `at`.
    fn line(&self, at: usize) -> u32 {
        self.0.partition_point(|&start| start <= at) as u32
    }
}

/// The byte offset of the first `<xacro:` outside an XML comment.
fn xacro_tag(text: &str) -> Option<usize> {
    let mut from = 0;
    loop {
        let rest = &text[from..];
        let tag = rest.find("<xacro:")?;
        match rest.find("<!--") {
            Some(c) if c < tag => match rest[c..].find("-->") {
                Some(end) => from += c + end + 3,
                // An unclosed comment: the XML parser says so.
                None => return None,
            },
            _ => return Some(from + tag),
        }
    }
}

impl Urdf {
    /// Parses a URDF's text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Urdf, UrdfError> {
        let err = |line: u32, message: String| UrdfError {
            file: file.to_string(),
            line: Some(line),
            message,
        };
        // A `<xacro:` tag, not one inside a comment (a URDF expanded by
        // xacro may keep the source's comments).
        if let Some(at) = xacro_tag(text) {
            let line = text[..at].matches('\n').count() as u32 + 1;
            return Err(err(
                line,
                "this is xacro, not URDF: expand it first (`xacro robot.urdf.xacro > robot.urdf`)".into(),
            ));
        }
        let doc = roxmltree::Document::parse(text).map_err(|e| err(e.pos().row, format!("malformed XML: {e}")))?;
        let lines = LineIndex::new(text);
        let line_of = |n: roxmltree::Node| lines.line(n.range().start);
        let root = doc.root_element();
        if root.tag_name().name() != "robot" {
            return Err(err(
                line_of(root),
                format!("the root element is <{}>, expected <robot>", root.tag_name().name()),
            ));
        }
        let mut links = Vec::new();
        let mut joints = Vec::new();
        for n in root.children().filter(|n| n.is_element()) {
            match n.tag_name().name() {
                "link" => {
                    let name = required(&n, "name", file, line_of(n))?;
                    links.push((name, line_of(n)));
                }
                "joint" => joints.push(read_joint(&lines, n, file)?),
                _ => {}
            }
        }
        let mut seen: HashMap<&str, u32> = HashMap::new();
        for (name, line) in &links {
            if let Some(first) = seen.insert(name, *line) {
                return Err(err(
                    *line,
                    format!("link `{name}` is defined twice (first on line {first})"),
                ));
            }
        }
        let mut seen: HashMap<&str, u32> = HashMap::new();
        for j in &joints {
            if let Some(first) = seen.insert(&j.name, j.line) {
                return Err(err(
                    j.line,
                    format!("joint `{}` is defined twice (first on line {first})", j.name),
                ));
            }
        }
        Ok(Urdf {
            name: root.attribute("name").unwrap_or("robot").to_string(),
            links,
            joints,
            file: file.to_string(),
            text: text.to_string(),
            robot_end: root.range().end - "</robot>".len(),
        })
    }

    /// Reads and parses a URDF file.
    pub fn from_file(path: &std::path::Path) -> Result<Urdf, UrdfError> {
        let file = path.display().to_string();
        let most = crate::model::limits::MAX_URDF_BYTES;
        let text = crate::model::limits::read_at_most(path, most).map_err(|e| UrdfError {
            file: file.clone(),
            line: None,
            message: format!("cannot read the URDF: {e}"),
        })?;
        if text.len() > most {
            return Err(UrdfError {
                file,
                line: None,
                message: format!("the URDF is larger than {most} bytes, the most etalon reads"),
            });
        }
        Urdf::parse(&text, &file)
    }

    /// The error type's constructor for this file.
    pub(crate) fn error(&self, line: Option<u32>, message: String) -> UrdfError {
        UrdfError {
            file: self.file.clone(),
            line,
            message,
        }
    }

    /// Whether a link of that name exists.
    pub fn has_link(&self, name: &str) -> bool {
        self.links.iter().any(|(n, _)| n == name)
    }
}

fn required(n: &roxmltree::Node, attr: &str, file: &str, line: u32) -> Result<String, UrdfError> {
    n.attribute(attr).map(str::to_string).ok_or_else(|| UrdfError {
        file: file.to_string(),
        line: Some(line),
        message: format!("<{}> has no `{attr}` attribute", n.tag_name().name()),
    })
}

/// `count` numbers separated by white space.
fn numbers<const N: usize>(s: &str, what: &str, file: &str, line: u32) -> Result<[f64; N], UrdfError> {
    let vals: Vec<f64> = s
        .split_whitespace()
        .map(|t| t.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect::<Option<_>>()
        .unwrap_or_default();
    vals.try_into().map_err(|_| UrdfError {
        file: file.to_string(),
        line: Some(line),
        message: format!("{what} must be {N} finite numbers, found `{s}`"),
    })
}

fn read_joint(lines: &LineIndex, n: roxmltree::Node, file: &str) -> Result<UrdfJoint, UrdfError> {
    let line = lines.line(n.range().start);
    let name = required(&n, "name", file, line)?;
    let err = |l: u32, message: String| UrdfError {
        file: file.to_string(),
        line: Some(l),
        message: format!("joint `{name}`: {message}"),
    };
    let type_text = required(&n, "type", file, line)?;
    let kind = JointType::parse(&type_text).ok_or_else(|| {
        err(
            line,
            format!("unknown type `{type_text}` (revolute, continuous, prismatic, fixed, floating, planar)"),
        )
    })?;
    let child_el = |tag: &str| n.children().find(|c| c.is_element() && c.tag_name().name() == tag);
    let link_of = |tag: &str| -> Result<String, UrdfError> {
        let el = child_el(tag).ok_or_else(|| err(line, format!("no <{tag} link=\"..\"/>")))?;
        el.attribute("link")
            .map(str::to_string)
            .ok_or_else(|| err(lines.line(el.range().start), format!("<{tag}> has no `link`")))
    };
    let parent = link_of("parent")?;
    let child = link_of("child")?;
    let (origin, rpy, origin_range) = match child_el("origin") {
        Some(o) => {
            let l = lines.line(o.range().start);
            let xyz = o
                .attribute("xyz")
                .map_or(Ok([0.0; 3]), |s| numbers::<3>(s, "origin xyz", file, l))?;
            let rpy = o
                .attribute("rpy")
                .map_or(Ok([0.0; 3]), |s| numbers::<3>(s, "origin rpy", file, l))?;
            (rpy_pose(xyz, rpy), rpy, Some(o.range()))
        }
        None => (Pose::identity(), [0.0; 3], None),
    };
    let axis = match child_el("axis") {
        Some(a) => {
            let l = lines.line(a.range().start);
            let v = a
                .attribute("xyz")
                .map_or(Ok([1.0, 0.0, 0.0]), |s| numbers::<3>(s, "axis xyz", file, l))?;
            let v = Vector3::new(v[0], v[1], v[2]);
            if v.norm() < 1e-12 && kind.moves() {
                return Err(err(l, "the axis is the zero vector".into()));
            }
            if kind.moves() { v.normalize() } else { v }
        }
        None => Vector3::x(),
    };
    let limits = match (kind, child_el("limit")) {
        (JointType::Revolute | JointType::Prismatic, Some(l)) => {
            let at = lines.line(l.range().start);
            let get = |k: &str| -> Result<f64, UrdfError> {
                l.attribute(k).map_or(Ok(0.0), |s| {
                    s.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| err(at, format!("limit {k} `{s}` is not a finite number")))
                })
            };
            let (lo, hi) = (get("lower")?, get("upper")?);
            if lo > hi {
                return Err(err(at, format!("limit lower {lo} > upper {hi}")));
            }
            // Both absent (URDF's default 0, 0): no limits rather than a locked joint.
            (lo != 0.0 || hi != 0.0).then_some((lo, hi))
        }
        _ => None,
    };
    let mimic = match child_el("mimic") {
        Some(m) => {
            let at = lines.line(m.range().start);
            let num = |k: &str, default: f64| -> Result<f64, UrdfError> {
                m.attribute(k).map_or(Ok(default), |s| {
                    s.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| err(at, format!("mimic {k} `{s}` is not a finite number")))
                })
            };
            Some(Mimic {
                joint: m
                    .attribute("joint")
                    .ok_or_else(|| err(at, "<mimic> has no `joint`".into()))?
                    .to_string(),
                multiplier: num("multiplier", 1.0)?,
                offset: num("offset", 0.0)?,
            })
        }
        None => None,
    };
    Ok(UrdfJoint {
        name: name.clone(),
        kind,
        parent,
        child,
        origin,
        rpy,
        axis,
        limits,
        mimic,
        line,
        range: n.range(),
        origin_range,
    })
}
