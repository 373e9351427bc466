//! Measurement files: CSV with a header row; readings `q1..qn` in the robot
//! file's units, positions `x,y,z` in its length unit, orientations
//! `qw,qx,qy,qz` (unit quaternion) or `rx,ry,rz` (rotation vector in rad,
//! OpenCV's rvec). Other columns are ignored. Every mistake
//! names the file, the line and the column.

use std::fmt;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use crate::model::{Model, Unit};
use crate::pose::Pose;

/// A mistake in a data file.
#[derive(Clone, Debug, PartialEq)]
pub struct DataError {
    /// The file as named by the user.
    pub file: String,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// Column name, where known.
    pub column: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(c) = &self.column {
            write!(f, ": column `{c}`")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for DataError {}

/// A CSV table with its header and the line number of each row.
#[derive(Clone, Debug)]
pub struct Table {
    /// File label for messages.
    pub file: String,
    /// Column names.
    pub headers: Vec<String>,
    /// Every field, trimmed, one after the other.
    text: String,
    /// Where each field lies in `text`.
    cells: Vec<(usize, usize)>,
    /// (1-based line, first cell, number of cells) of each row.
    rows: Vec<(usize, usize, usize)>,
}

impl Table {
    /// Reads a CSV file.
    pub fn read(path: &Path) -> Result<Table, DataError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| DataError {
            file: file.clone(),
            line: None,
            column: None,
            message: format!("cannot read the data file: {e}"),
        })?;
        Table::parse(&text, &file)
    }

    /// Parses CSV text.
    pub fn parse(text: &str, file: &str) -> Result<Table, DataError> {
        let err = |line: Option<usize>, message: String| DataError {
            file: file.into(),
            line,
            column: None,
            message,
        };
        let mut rdr = csv::ReaderBuilder::new()
            .comment(Some(b'#'))
            .from_reader(text.as_bytes());
        let headers: Vec<String> = rdr
            .headers()
            .map_err(|e| err(Some(1), format!("cannot read the header row: {e}")))?
            .iter()
            .map(|h| h.trim().to_string())
            .collect();
        if headers.iter().all(|h| h.is_empty()) {
            return Err(err(Some(1), "the file is empty: a header row is needed".into()));
        }
        // One reused byte record and one buffer for all fields: no
        // allocation per row (a record per row cost half the read time).
        let mut table = Table {
            file: file.into(),
            headers,
            text: String::with_capacity(text.len()),
            cells: Vec::new(),
            rows: Vec::new(),
        };
        let mut rec = csv::ByteRecord::new();
        // Lines from byte offsets: a record's position is where the reader
        // began to look for it, before the comment and blank lines it
        // skipped (and its line count leaves comments out).
        let (mut counted, mut line) = (0, 1);
        let mut line_at = |byte: usize| {
            let mut byte = byte.min(text.len());
            while byte < text.len() {
                let rest = &text[byte..];
                let end = rest.find('\n').map_or(rest.len(), |e| e + 1);
                let l = rest[..end].trim_end_matches(['\n', '\r']);
                if !(l.is_empty() || l.starts_with('#')) {
                    break;
                }
                byte += end;
            }
            if byte >= counted {
                line += text.as_bytes()[counted..byte].iter().filter(|&&b| b == b'\n').count();
                counted = byte;
            }
            line
        };
        loop {
            match rdr.read_byte_record(&mut rec) {
                Ok(true) => {}
                Ok(false) => break,
                Err(e) => {
                    let line = e.position().map(|p| line_at(p.byte() as usize));
                    return Err(err(line, format!("malformed row: {e}")));
                }
            }
            let line = rec.position().map_or(0, |p| line_at(p.byte() as usize));
            table.rows.push((line, table.cells.len(), rec.len()));
            // The input is text and the separators are ASCII: the record's
            // fields, one after the other, are text too.
            let all =
                std::str::from_utf8(rec.as_slice()).map_err(|_| err(Some(line), "the row is not UTF-8 text".into()))?;
            let base = table.text.len();
            table.text.push_str(all);
            for i in 0..rec.len() {
                let range = rec.range(i).unwrap_or(0..0);
                let f = &all[range.clone()];
                let lead = f.len() - f.trim_ascii_start().len();
                let start = base + range.start + lead;
                table.cells.push((start, start + f.trim_ascii().len()));
            }
        }
        Ok(table)
    }

    /// Number of data rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no data rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    fn field(&self, row: usize, col: usize) -> Option<&str> {
        let (_, first, count) = self.rows[row];
        (col < count).then(|| {
            let (a, b) = self.cells[first + col];
            &self.text[a..b]
        })
    }

    /// Index of a column.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.headers.iter().position(|h| h == name)
    }

    /// Index of a column that must be there, once.
    pub fn require(&self, name: &str, why: &str) -> Result<usize, DataError> {
        let e = |message: String| DataError {
            file: self.file.clone(),
            line: Some(1),
            column: Some(name.into()),
            message,
        };
        let i = self.column(name).ok_or_else(|| {
            // A generated header can be huge: the message names what it
            // needs and the first columns, not a megabyte of them.
            const SHOWN: usize = 20;
            let mut has = self.headers.iter().take(SHOWN).cloned().collect::<Vec<_>>().join(",");
            if self.headers.len() > SHOWN {
                has.push_str(&format!(",... ({} columns)", self.headers.len()));
            }
            e(format!("missing column ({why}); the header has: {has}"))
        })?;
        if let Some(again) = self.headers[i + 1..].iter().position(|h| h == name) {
            return Err(e(format!(
                "the header names this column twice (columns {} and {}): which one is meant?",
                i + 1,
                i + again + 2
            )));
        }
        Ok(i)
    }

    /// A finite number in row `row`, column `col`.
    pub fn number(&self, row: usize, col: usize) -> Result<f64, DataError> {
        let line = self.rows[row].0;
        let e = |m: String| DataError {
            file: self.file.clone(),
            line: Some(line),
            column: Some(self.headers[col].clone()),
            message: m,
        };
        let text = self
            .field(row, col)
            .ok_or_else(|| e("the row has no value here".into()))?;
        if text.is_empty() {
            return Err(e("the field is empty: a number is needed".into()));
        }
        let v: f64 = text.parse().map_err(|_| e(format!("`{text}` is not a number")))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(e(format!("`{text}` is not a finite number")))
        }
    }

    /// A text field.
    pub fn text(&self, row: usize, col: usize) -> &str {
        self.field(row, col).unwrap_or("")
    }

    /// The line of row `row`.
    pub fn line(&self, row: usize) -> usize {
        self.rows[row].0
    }

    /// The rotation of the unit quaternion in columns `qc` (w, x, y, z) of
    /// row `row`; a norm off 1 by more than 1e-6 is an error.
    pub fn unit_quaternion(&self, row: usize, qc: [usize; 4]) -> Result<Matrix3<f64>, DataError> {
        let v = [
            self.number(row, qc[0])?,
            self.number(row, qc[1])?,
            self.number(row, qc[2])?,
            self.number(row, qc[3])?,
        ];
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(DataError {
                file: self.file.clone(),
                line: Some(self.line(row)),
                column: Some("qw,qx,qy,qz".into()),
                message: format!("the quaternion has norm {norm:.9}, not 1 (within 1e-6)"),
            });
        }
        Ok(Pose::from_quaternion(v[0], v[1], v[2], v[3], Vector3::zeros()).rot)
    }

    /// What a fit should say of the file's rows before it uses them (real
    /// logs carry both): readings outside the limits the robot file states
    /// (a reading a full turn off, or limits that are wrong), and rows
    /// repeated field for field (a copied row counts twice). The fit still
    /// uses every row; each note names the first lines.
    pub fn reading_notes(&self, model: &Model) -> Vec<String> {
        let mut notes = Vec::new();
        let Ok(qs) = self.readings(model) else {
            return notes;
        };
        let moving = model.moving_joints();
        let mut outside: Vec<(usize, usize, f64)> = Vec::new();
        for (r, q) in qs.iter().enumerate() {
            for (k, &j) in moving.iter().enumerate() {
                let Some((lo, hi)) = model.joints[j].limits else {
                    continue;
                };
                let tol = 1e-9 * (hi - lo).abs().max(1.0);
                if q[k] < lo - tol || q[k] > hi + tol {
                    outside.push((r, k, q[k]));
                }
            }
        }
        if let Some(&(r, k, v)) = outside.first() {
            let j = &model.joints[moving[k]];
            let (lo, hi) = j.limits.unwrap_or_default();
            let unit = j.sigma.reading_unit();
            let file = |v: f64| model.units.value_from_si(unit, v);
            let mut lines: Vec<usize> = outside.iter().map(|&(r, _, _)| self.line(r)).collect();
            lines.dedup();
            let first = format!(
                "line {}: q{} = {} against {}..{}",
                self.line(r),
                k + 1,
                crate::report::human::significant(file(v), 4),
                file(lo),
                file(hi)
            );
            let what = if outside.len() == 1 {
                format!("a reading lies outside the robot file's limits ({first})")
            } else {
                format!(
                    "{} readings lie outside the robot file's limits (lines {}; the first, {first})",
                    outside.len(),
                    shown(&lines)
                )
            };
            notes.push(format!(
                "{what}: a reading a full turn off, or limits that are wrong; the fit uses them as they are"
            ));
        }
        let mut seen: std::collections::HashMap<Vec<&str>, usize> =
            std::collections::HashMap::with_capacity(self.len());
        let mut repeats: Vec<(usize, usize)> = Vec::new();
        for r in 0..self.len() {
            let (_, first, count) = self.rows[r];
            let fields: Vec<&str> = self.cells[first..first + count]
                .iter()
                .map(|&(a, b)| &self.text[a..b])
                .collect();
            match seen.entry(fields) {
                std::collections::hash_map::Entry::Occupied(e) => repeats.push((self.line(*e.get()), self.line(r))),
                std::collections::hash_map::Entry::Vacant(e) => {
                    e.insert(r);
                }
            }
        }
        if !repeats.is_empty() {
            let pairs: Vec<String> = repeats
                .iter()
                .take(5)
                .map(|(a, b)| format!("{b} repeats {a}"))
                .collect();
            notes.push(format!(
                "{} {} the same as an earlier one field for field (line {}{}): a copied row counts twice in the fit",
                repeats.len(),
                if repeats.len() == 1 { "row is" } else { "rows are" },
                pairs.join(", line "),
                if repeats.len() > 5 { ", ..." } else { "" }
            ));
        }
        notes
    }

    /// The readings of every row, converted to SI: columns `q1..qn`, or,
    /// where the header has no `q1` and names every joint that has a
    /// reading by its `name:` in the robot file, those columns (a robot's
    /// own log, `torso_lift_joint,arm_1_joint,...`, read as it is).
    pub fn readings(&self, model: &Model) -> Result<Vec<Vec<f64>>, DataError> {
        let n = model.n_readings();
        let mut named: Vec<(usize, &str)> = model
            .joints
            .iter()
            .filter_map(|j| Some((j.reading?, j.name.as_deref()?)))
            .collect();
        named.sort_unstable();
        let by_name = self.column("q1").is_none()
            && named.len() == n
            && n > 0
            && named.iter().all(|(_, name)| self.column(name).is_some());
        let cols: Vec<usize> = if by_name {
            let why = "the joint's name in the robot file";
            named
                .iter()
                .map(|(_, name)| self.require(name, why))
                .collect::<Result<_, _>>()?
        } else {
            let also = if named.len() == n && n > 0 {
                format!(
                    " or the joints' names {}",
                    named.iter().map(|(_, s)| *s).collect::<Vec<_>>().join(",")
                )
            } else {
                String::new()
            };
            (1..=n)
                .map(|k| {
                    self.require(
                        &format!("q{k}"),
                        &format!("the robot has {n} joint readings, q1..q{n}{also}"),
                    )
                })
                .collect::<Result<_, _>>()?
        };
        if let Some(extra) = self.column(&format!("q{}", n + 1)) {
            return Err(DataError {
                file: self.file.clone(),
                line: Some(1),
                column: Some(self.headers[extra].clone()),
                message: format!(
                    "the robot `{}` has {n} joint readings, but the file has more joint columns",
                    model.name
                ),
            });
        }
        (0..self.len())
            .map(|r| {
                let q: Vec<f64> = cols.iter().map(|&c| self.number(r, c)).collect::<Result<_, _>>()?;
                Ok(model.readings_to_si(&q))
            })
            .collect()
    }
}

/// At most the first five of `lines`, comma-separated, with "..." after.
fn shown(lines: &[usize]) -> String {
    let mut s: Vec<String> = lines.iter().take(5).map(|l| l.to_string()).collect();
    if lines.len() > 5 {
        s.push("...".into());
    }
    s.join(", ")
}

/// Measured end-effector poses (or positions) with their readings, SI.
#[derive(Clone, Debug, Default)]
pub struct Observations {
    /// Readings of each observation.
    pub q: Vec<Vec<f64>>,
    /// Measured position.
    pub pos: Vec<Vector3<f64>>,
    /// Measured orientation (empty for position-only data).
    pub rot: Vec<Matrix3<f64>>,
    /// Line of each observation in its file (0 when simulated).
    pub lines: Vec<usize>,
}

impl Observations {
    /// Number of observations.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Whether orientations were measured.
    pub fn has_orientation(&self) -> bool {
        !self.rot.is_empty()
    }

    /// What a noise-free instrument would measure of `robot` at parameters
    /// `xi` in `configs`: the positions, and the orientations where
    /// `orientation` (the design of an experiment before any data exist).
    pub fn exact<R: crate::robot::Robot>(
        robot: &R,
        xi: &[f64],
        configs: &[Vec<f64>],
        orientation: bool,
    ) -> Observations {
        let prep = robot.prepare(xi);
        let mut obs = Observations::default();
        for q in configs {
            let t = robot.pose(&prep, q);
            obs.pos.push(t.pos);
            if orientation {
                obs.rot.push(t.rot);
            }
            obs.q.push(q.clone());
            obs.lines.push(0);
        }
        obs
    }

    /// The observations at `idx`.
    pub fn subset(&self, idx: &[usize]) -> Observations {
        Observations {
            q: idx.iter().map(|&i| self.q[i].clone()).collect(),
            pos: idx.iter().map(|&i| self.pos[i]).collect(),
            rot: if self.rot.is_empty() {
                Vec::new()
            } else {
                idx.iter().map(|&i| self.rot[i]).collect()
            },
            lines: idx.iter().map(|&i| self.lines[i]).collect(),
        }
    }

    /// Reads a measurement file for `model`; `orientation` requires the
    /// quaternion columns.
    pub fn read(path: &Path, model: &Model, orientation: bool) -> Result<Observations, DataError> {
        Observations::from_table(&Table::read(path)?, model, orientation)
    }

    /// Extracts observations from a parsed table.
    pub fn from_table(t: &Table, model: &Model, orientation: bool) -> Result<Observations, DataError> {
        let q = t.readings(model)?;
        let why = "measured position, in the robot file's length unit";
        let xyz = [t.require("x", why)?, t.require("y", why)?, t.require("z", why)?];
        let why =
            "measured orientation as a unit quaternion qw,qx,qy,qz or a rotation vector rx,ry,rz in rad (method pose)";
        // A rotation vector (OpenCV's rvec) where the file has no quaternion.
        let rvec = orientation && t.column("qw").is_none() && t.column("rx").is_some();
        let rv = if rvec {
            Some([t.require("rx", why)?, t.require("ry", why)?, t.require("rz", why)?])
        } else {
            None
        };
        let quat = if orientation && !rvec {
            Some([
                t.require("qw", why)?,
                t.require("qx", why)?,
                t.require("qy", why)?,
                t.require("qz", why)?,
            ])
        } else {
            None
        };
        let ls = model.units.to_si(Unit::Length);
        let mut obs = Observations {
            q,
            ..Default::default()
        };
        for r in 0..t.len() {
            let p = [t.number(r, xyz[0])?, t.number(r, xyz[1])?, t.number(r, xyz[2])?];
            obs.pos.push(Vector3::new(p[0], p[1], p[2]) * ls);
            if let Some(qc) = quat {
                obs.rot.push(t.unit_quaternion(r, qc)?);
            }
            if let Some(rc) = rv {
                let w = Vector3::new(t.number(r, rc[0])?, t.number(r, rc[1])?, t.number(r, rc[2])?);
                obs.rot.push(crate::pose::exp_so3(&w));
            }
            obs.lines.push(t.line(r));
        }
        if obs.is_empty() {
            return Err(DataError {
                file: t.file.clone(),
                line: None,
                column: None,
                message: "the file has a header but no measurements".into(),
            });
        }
        Ok(obs)
    }

    /// Each measured pose inverted: where the instrument rides on the robot
    /// and measures a fixed target (a camera on the flange and a board's pose
    /// in it), the inverse is the end effector's pose in the target's frame,
    /// which then is the world. Needs orientations.
    pub fn inverted(&self) -> Observations {
        let mut out = self.clone();
        for (p, r) in out.pos.iter_mut().zip(out.rot.iter_mut()) {
            let inv = Pose::from_parts(*r, *p).inverse();
            *p = inv.pos;
            *r = inv.rot;
        }
        out
    }

    /// The observations as CSV in the robot file's units.
    pub fn to_csv(&self, model: &Model) -> String {
        let n = model.n_readings();
        let mut s = String::from("id");
        for k in 1..=n {
            s.push_str(&format!(",q{k}"));
        }
        s.push_str(",x,y,z");
        if self.has_orientation() {
            s.push_str(",qw,qx,qy,qz");
        }
        s.push('\n');
        let ls = model.units.to_si(Unit::Length);
        for i in 0..self.len() {
            s.push_str(&(i + 1).to_string());
            for v in model.readings_from_si(&self.q[i]) {
                s.push_str(&format!(",{v:?}"));
            }
            for v in self.pos[i].iter() {
                s.push_str(&format!(",{:?}", v / ls));
            }
            if self.has_orientation() {
                let qv = Pose::from_parts(self.rot[i], Vector3::zeros()).quaternion();
                for v in qv {
                    s.push_str(&format!(",{v:?}"));
                }
            }
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        Model::from_yaml_str(
            "name: two\nunits: { length: mm, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 0, d: 300, theta: 0, r: 0 }\n",
            "two.yaml",
        )
        .unwrap()
    }

    fn read(text: &str, orientation: bool) -> Result<Observations, DataError> {
        Observations::from_table(&Table::parse(text, "d.csv")?, &model(), orientation)
    }

    #[test]
    fn a_rotation_vector_reads_as_the_same_rotation_and_poses_invert() {
        let q = "q1,q2,x,y,z,qw,qx,qy,qz\n10,20,0.1,0.2,0.3,0.8775825618903728,0.479425538604203,0,0\n";
        // 1 rad about x: qw = cos 0.5, qx = sin 0.5.
        let r = "q1,q2,x,y,z,rx,ry,rz\n10,20,0.1,0.2,0.3,1,0,0\n";
        let (a, b) = (read(q, true).unwrap(), read(r, true).unwrap());
        assert!((a.rot[0] - b.rot[0]).norm() < 1e-15);
        let inv = b.inverted();
        let back = Pose::from_parts(inv.rot[0], inv.pos[0]).compose(&Pose::from_parts(b.rot[0], b.pos[0]));
        assert!((back.rot - Matrix3::identity()).norm() < 1e-15 && back.pos.norm() < 1e-15);
        let e = read("q1,q2,x,y,z\n10,20,0.1,0.2,0.3\n", true).unwrap_err();
        assert!(e.to_string().contains("rotation vector rx,ry,rz"), "{e}");
    }

    #[test]
    fn readings_are_read_by_the_joints_names_where_the_header_uses_them() {
        let named = Model::from_yaml_str(
            "name: two\nunits: { length: mm, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, name: shoulder }\n  - { sigma: 0, alpha: 0, d: 300, theta: 0, r: 0, name: elbow }\n",
            "two.yaml",
        )
        .unwrap();
        let read = |text: &str| Observations::from_table(&Table::parse(text, "d.csv")?, &named, false);
        // Any column order: each joint's column by its name.
        let o = read("x,elbow,y,shoulder,z\n0,20,300,90,0\n").unwrap();
        assert!((o.q[0][0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((o.q[0][1] - 20f64.to_radians()).abs() < 1e-15);
        // q1..qn win where both are there; a name short of the set falls
        // back to q1..qn, and the message offers both.
        let o = read("q1,q2,shoulder,elbow,x,y,z\n1,2,90,20,0,300,0\n").unwrap();
        assert!((o.q[0][0] - 1f64.to_radians()).abs() < 1e-15);
        let e = read("shoulder,x,y,z\n90,0,300,0\n").unwrap_err();
        assert_eq!(e.column.as_deref(), Some("q1"));
        assert!(e.message.contains("or the joints' names shoulder,elbow"), "{e}");
        let e = read("shoulder,elbow,x,y,z\n90,oops,0,300,0\n").unwrap_err();
        assert_eq!(e.column.as_deref(), Some("elbow"));
    }

    #[test]
    fn readings_past_the_limits_and_repeated_rows_are_noted() {
        let limited = Model::from_yaml_str(
            "name: two\nunits: { length: mm, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-170, 170] }\n  - { sigma: 0, alpha: 0, d: 300, theta: 0, r: 0 }\n",
            "two.yaml",
        )
        .unwrap();
        let notes = |text: &str| Table::parse(text, "d.csv").unwrap().reading_notes(&limited);
        assert!(notes("q1,q2,x,y,z\n10,20,1,2,3\n170,-400,1,2,3\n").is_empty());
        // A reading a full turn off; the second joint states no limits.
        let n = notes("q1,q2,x,y,z\n10,20,1,2,3\n# c\n370,20,1,2,3\n-171,800,1,2,3\n");
        assert_eq!(n.len(), 1, "{n:?}");
        assert!(
            n[0].starts_with("2 readings lie outside the robot file's limits (lines 4, 5; the first, line 4: q1 = 370.0 against -170..170)"),
            "{}",
            n[0]
        );
        let n = notes("q1,q2,x,y,z\n-171.25,20,1,2,3\n");
        assert!(n[0].starts_with("a reading lies outside the robot file's limits (line 2: q1 = -171.2 against -170..170): a reading a full turn off"), "{}", n[0]);
        // A copied row (field for field; the same fields split otherwise are not).
        let n = notes("q1,q2,x,y,z\n10,20,1,2,3\n10,20,1,23,\n10, 20,1,2,3\n1,02,1,2,3\n");
        assert_eq!(
            n,
            [
                "1 row is the same as an earlier one field for field (line 4 repeats 2): a copied row counts twice in the fit"
            ]
        );
    }

    #[test]
    fn reads_units_and_ignores_other_columns() {
        let o = read("id,time,q1,q2,x,y,z\n7,0.1,90,0,0,300,0\n", false).unwrap();
        assert!((o.q[0][0] - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert!((o.pos[0].y - 0.3).abs() < 1e-15);
        assert_eq!(o.lines, vec![2]);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = read("q1,q2,x,y,z\n0,0,1,2,3\n0,abc,1,2,3\n", false).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("q2")));
        assert!(
            e.to_string().starts_with("d.csv:3: column `q2`: `abc` is not a number"),
            "{e}"
        );
        let e = read("q1,q2,x,y,z\nNaN,0,1,2,3\n", false).unwrap_err();
        assert!(e.message.contains("not a finite number"), "{e}");
        let e = read("q1,x,y,z\n0,1,2,3\n", false).unwrap_err();
        assert_eq!(e.column.as_deref(), Some("q2"));
        let e = read("q1,q2,q3,x,y,z\n0,0,0,1,2,3\n", false).unwrap_err();
        assert_eq!(e.column.as_deref(), Some("q3"));
        let e = read("q1,q2,x,y,z\n0,0,1,2,3\n", true).unwrap_err();
        assert_eq!(e.column.as_deref(), Some("qw"));
        let e = read("q1,q2,x,y,z,qw,qx,qy,qz\n0,0,1,2,3,0.9,0,0,0\n", true).unwrap_err();
        assert!(e.message.contains("norm 0.9"), "{e}");
        let e = read("q1,q2,x,y,z\n0,0,1,2\n", false).unwrap_err();
        assert_eq!(e.line, Some(2));
        let e = read("q1,q2,x,y,z\n", false).unwrap_err();
        assert!(e.message.contains("no measurements"));
        // A column named twice is ambiguous; unused ones may repeat.
        let e = read("q1,q2,x,q2,y,z\n0,0,1,2,3,4\n", false).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(1), Some("q2")));
        assert!(e.message.contains("twice (columns 2 and 4)"), "{e}");
        assert!(read("note,q1,q2,x,y,z,note\na,0,0,1,2,3,b\n", false).is_ok());
        // A huge header is not quoted whole.
        let wide = format!("{}q1\n", "a,".repeat(100_000));
        let e = read(&wide, false).unwrap_err();
        assert!(
            e.message.len() < 200 && e.message.ends_with("a,... (100001 columns)"),
            "{}",
            e.message
        );
    }

    #[test]
    fn fields_are_trimmed_quoted_and_placed_on_their_lines() {
        let t = Table::parse(" a , b ,c\n# a comment\n 1 ,\" x, y \", 2\n\n3,4,\n", "t.csv").unwrap();
        assert_eq!(t.headers, ["a", "b", "c"]);
        assert_eq!(t.len(), 2);
        assert_eq!((t.line(0), t.line(1)), (3, 5));
        assert_eq!(t.text(0, 1), "x, y");
        assert_eq!(t.number(0, 0).unwrap(), 1.0);
        assert_eq!(t.number(0, 2).unwrap(), 2.0);
        // An empty field names its line and column.
        let e = t.number(1, 2).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(5), Some("c")));
        assert!(e.message.contains("the field is empty"), "{e}");
        // A short row too.
        let e = Table::parse("a,b\n1,2\n\n3\n", "t.csv").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
    }

    #[test]
    fn csv_round_trips() {
        let o = read("q1,q2,x,y,z,qw,qx,qy,qz\n10,20,1,2,3,0.5,0.5,0.5,0.5\n", true).unwrap();
        let back = read(&o.to_csv(&model()), true).unwrap();
        assert_eq!(back.q, o.q);
        assert!((back.pos[0] - o.pos[0]).norm() < 1e-15);
        assert!((back.rot[0] - o.rot[0]).norm() < 1e-14);
    }
}

/// Configurations in groups that share a constraint: the same ball, the
/// same plane, or the same end-effector pose (`ball`, `plane` or `pair`
/// column); readings in SI.
#[derive(Clone, Debug, Default)]
pub struct Groups {
    /// Group index (0-based, in order of first appearance) of each row.
    pub group: Vec<usize>,
    /// The label of each group as written in the file.
    pub labels: Vec<String>,
    /// Readings of each row.
    pub q: Vec<Vec<f64>>,
    /// Line of each row in its file (0 when simulated).
    pub lines: Vec<usize>,
}

impl Groups {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }

    /// Number of groups.
    pub fn n_groups(&self) -> usize {
        self.labels.len()
    }

    /// Appends a group of configurations (SI readings, no file line).
    pub fn push_group(&mut self, label: String, configs: Vec<Vec<f64>>) {
        let g = self.labels.len();
        self.labels.push(label);
        for q in configs {
            self.group.push(g);
            self.q.push(q);
            self.lines.push(0);
        }
    }

    /// The groups `keep` (indices, in that order) alone, renumbered.
    pub fn subset(&self, keep: &[usize]) -> Groups {
        let mut out = Groups::default();
        for (new, &g) in keep.iter().enumerate() {
            out.labels.push(self.labels[g].clone());
            for i in self.members(g) {
                out.group.push(new);
                out.q.push(self.q[i].clone());
                out.lines.push(self.lines[i]);
            }
        }
        out
    }

    /// Rows of group `g`.
    pub fn members(&self, g: usize) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.group[i] == g).collect()
    }

    /// Reads a grouped file whose group column is `column`.
    pub fn read(path: &Path, model: &Model, column: &str) -> Result<Groups, DataError> {
        Groups::from_table(&Table::read(path)?, model, column)
    }

    /// Extracts the groups of a parsed table; every group needs two rows.
    pub fn from_table(t: &Table, model: &Model, column: &str) -> Result<Groups, DataError> {
        let q = t.readings(model)?;
        let c = t.require(column, "the group each configuration belongs to")?;
        let mut g = Groups {
            q,
            ..Default::default()
        };
        for r in 0..t.len() {
            let label = t.text(r, c).to_string();
            if label.is_empty() {
                return Err(DataError {
                    file: t.file.clone(),
                    line: Some(t.line(r)),
                    column: Some(column.into()),
                    message: "empty group label".into(),
                });
            }
            let idx = match g.labels.iter().position(|l| *l == label) {
                Some(i) => i,
                None => {
                    g.labels.push(label);
                    g.labels.len() - 1
                }
            };
            g.group.push(idx);
            g.lines.push(t.line(r));
        }
        if g.is_empty() {
            return Err(DataError {
                file: t.file.clone(),
                line: None,
                column: None,
                message: "the file has a header but no rows".into(),
            });
        }
        for (k, label) in g.labels.iter().enumerate() {
            let members = g.members(k);
            if members.len() < 2 {
                return Err(DataError {
                    file: t.file.clone(),
                    line: Some(g.lines[members[0]]),
                    column: Some(column.into()),
                    message: format!(
                        "{column} `{label}` has a single row: a constraint needs at least two configurations"
                    ),
                });
            }
        }
        Ok(g)
    }

    /// The groups as CSV in the robot file's units.
    pub fn to_csv(&self, model: &Model, column: &str) -> String {
        let n = model.n_readings();
        let mut s = column.to_string();
        for k in 1..=n {
            s.push_str(&format!(",q{k}"));
        }
        s.push('\n');
        for i in 0..self.len() {
            s.push_str(&self.labels[self.group[i]]);
            for v in model.readings_from_si(&self.q[i]) {
                s.push_str(&format!(",{v:?}"));
            }
            s.push('\n');
        }
        s
    }
}
