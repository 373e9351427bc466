//! The pixels: each observed point of each image, with the readings of its
//! pose.

use crate::data::{DataError, Table};
use crate::model::Model;
use std::path::Path;

use super::*;

/// One observed point: (pose, point, pixel, data file line), 0-based indices.
pub type Observation = (usize, usize, [f64; 2], usize);

/// Observed pixels of target points.
#[derive(Clone, Debug, Default)]
pub struct VisionData {
    /// Readings of each pose (SI).
    pub q: Vec<Vec<f64>>,
    /// Label of each pose.
    pub labels: Vec<String>,
    /// (pose, point, pixel, line) of each observation.
    pub obs: Vec<Observation>,
}

impl VisionData {
    /// Reads `pose,point,u,v,q1..qn` rows; the rows of a pose share its
    /// readings; points are numbered 1..J as in the setup.
    pub fn read(path: &Path, model: &Model, setup: &Setup) -> Result<VisionData, DataError> {
        VisionData::from_table(&Table::read(path)?, model, setup)
    }

    /// Extracts the observations of a parsed table.
    pub fn from_table(t: &Table, model: &Model, setup: &Setup) -> Result<VisionData, DataError> {
        let q = t.readings(model)?;
        let (cp, ck, cu, cv) = (
            t.require("pose", "the pose each row belongs to")?,
            t.require("point", "the target point, 1..J")?,
            t.require("u", "pixel column")?,
            t.require("v", "pixel row")?,
        );
        let mut d = VisionData::default();
        #[allow(clippy::needless_range_loop)] // r indexes the table's rows and the readings alike
        for r in 0..t.len() {
            let err = |col: usize, m: String| DataError {
                file: t.file.clone(),
                line: Some(t.line(r)),
                column: Some(t.headers[col].clone()),
                message: m,
            };
            let label = t.text(r, cp).to_string();
            let pose = match d.labels.iter().position(|l| *l == label) {
                Some(i) => {
                    if d.q[i] != q[r] {
                        return Err(err(
                            cp,
                            format!("the rows of pose `{label}` must share one set of readings"),
                        ));
                    }
                    i
                }
                None => {
                    d.labels.push(label);
                    d.q.push(q[r].clone());
                    d.labels.len() - 1
                }
            };
            let k: usize = t
                .text(r, ck)
                .parse()
                .map_err(|_| err(ck, format!("`{}` is not a point number", t.text(r, ck))))?;
            if k == 0 || k > setup.points.len() {
                return Err(err(
                    ck,
                    format!("point {k} is not in the setup (1..{})", setup.points.len()),
                ));
            }
            let (u, v) = (t.number(r, cu)?, t.number(r, cv)?);
            d.obs.push((pose, k - 1, [u, v], t.line(r)));
        }
        if d.obs.is_empty() {
            return Err(DataError {
                file: t.file.clone(),
                line: None,
                column: None,
                message: "no observations".into(),
            });
        }
        Ok(d)
    }

    /// The images `keep` (indices into the poses, in that order), with
    /// their observations.
    pub fn subset(&self, keep: &[usize]) -> VisionData {
        let mut new = vec![usize::MAX; self.q.len()];
        for (k, &i) in keep.iter().enumerate() {
            new[i] = k;
        }
        VisionData {
            q: keep.iter().map(|&i| self.q[i].clone()).collect(),
            labels: keep.iter().map(|&i| self.labels[i].clone()).collect(),
            obs: self
                .obs
                .iter()
                .filter(|o| new[o.0] != usize::MAX)
                .map(|o| (new[o.0], o.1, o.2, o.3))
                .collect(),
        }
    }

    /// The observations as CSV in the robot file's units.
    pub fn to_csv(&self, model: &Model) -> String {
        let mut s = String::from("pose,point,u,v");
        for k in 1..=model.n_readings() {
            s.push_str(&format!(",q{k}"));
        }
        s.push('\n');
        for &(p, k, uv, _) in &self.obs {
            s.push_str(&format!("{},{},{:?},{:?}", self.labels[p], k + 1, uv[0], uv[1]));
            for v in model.readings_from_si(&self.q[p]) {
                s.push_str(&format!(",{v:?}"));
            }
            s.push('\n');
        }
        s
    }
}
