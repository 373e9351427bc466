//! The interpreted reference chain: the same model as the generated code,
//! walked at run time from the parsed table. It serves robots known only at
//! run time (the command-line tool) and is the oracle of the tests.
//!
//! [`Chain::new`] compiles the table into a tape of elementary motions;
//! [`Robot::prepare`] evaluates everything that does not depend on the
//! readings (sines and cosines of constant angles); a pose then walks the
//! tape with one `sin_cos` per revolute joint and no allocation on the pose
//! path.

use std::collections::{HashMap, HashSet};

use nalgebra::{Matrix3, Vector3};

use crate::model::{Model, ParamKind, ParamRef};
use crate::pose::Pose;
use crate::robot::Robot;
use etalon_model::trig::sin_cos_exact;

/// One elementary motion of the chain.
#[derive(Clone, Copy, Debug)]
struct Op {
    kind: ParamKind,
    /// Index of the parameter in xi, if free.
    free: Option<usize>,
    /// Nominal value, used when the parameter is fixed.
    value: f64,
    /// Fixed and constant: fold quarter turns exactly.
    exact: bool,
    /// The reading whose effective value adds to this motion.
    reading: Option<usize>,
}

/// A robot interpreted from its [`Model`].
#[derive(Clone, Debug)]
pub struct Chain {
    model: Model,
    ops: Vec<Op>,
    n_free: usize,
    /// Coupling over the readings (the identity where absent).
    coupling: Option<Vec<Vec<f64>>>,
    /// xi index of each reading's gear, or its fixed value.
    gears: Vec<(Option<usize>, f64)>,
    /// For each free parameter: the op it drives, or the reading of a gear.
    columns: Vec<Column>,
}

#[derive(Clone, Copy, Debug)]
enum Column {
    Op(usize),
    Gear(usize),
}

/// The tape with a parameter vector applied.
#[derive(Clone, Debug)]
pub struct ChainPrepared {
    /// Value of each op's parameter.
    values: Vec<f64>,
    /// (sin, cos) of each constant rotation op.
    sc: Vec<(f64, f64)>,
    gears: Vec<f64>,
}

impl Chain {
    /// Compiles the chain of a model.
    pub fn new(model: Model) -> Chain {
        // One pass over the parameters, then lookups: linear in the chain.
        let free: HashMap<ParamRef, usize> = model.free_params().enumerate().map(|(i, p)| (p.at, i)).collect();
        let free_index = |at: ParamRef| free.get(&at).copied();
        let fixed: HashSet<ParamRef> = model.params.iter().filter(|p| p.fixed).map(|p| p.at).collect();
        let ops: Vec<Op> = model
            .motions()
            .into_iter()
            .map(|m| Op {
                kind: m.at.kind(),
                free: free_index(m.at),
                value: model.value(m.at),
                exact: m.reading.is_none() && fixed.contains(&m.at),
                reading: m.reading,
            })
            .collect();
        let mut op_of_free = vec![None; free.len()];
        for (i, o) in ops.iter().enumerate() {
            if let Some(f) = o.free {
                op_of_free[f].get_or_insert(i);
            }
        }
        let moving = model.moving_joints();
        let gears = moving
            .iter()
            .map(|&j| (free_index(ParamRef::Joint(j, ParamKind::Gear)), model.joints[j].gear))
            .collect();
        let columns = model
            .free_params()
            .map(|p| match p.at {
                ParamRef::Joint(j, ParamKind::Gear) => {
                    Column::Gear(model.joints[j].reading.expect("a gear has a reading"))
                }
                at => Column::Op(free_index(at).and_then(|f| op_of_free[f]).expect("walked")),
            })
            .collect();
        // The identity is not stored: n^2 values for a long chain.
        let coupling = model.coupling.clone();
        Chain {
            n_free: model.n_free(),
            model,
            ops,
            coupling,
            gears,
            columns,
        }
    }

    /// Coupling entry `C_ik`.
    fn coupling(&self, i: usize, k: usize) -> f64 {
        match &self.coupling {
            Some(c) => c[i][k],
            None => f64::from(u8::from(i == k)),
        }
    }

    /// Effective readings u = C diag(K) q into `u`.
    fn effective(&self, prep: &ChainPrepared, q: &[f64], u: &mut [f64]) {
        match &self.coupling {
            None => {
                for i in 0..q.len() {
                    u[i] = prep.gears[i] * q[i];
                }
            }
            Some(c) => {
                for (i, row) in c.iter().enumerate() {
                    u[i] = row.iter().zip(q).zip(&prep.gears).map(|((c, q), k)| c * k * q).sum();
                }
            }
        }
    }

    /// Walks the tape; `visit(op, axis, origin)` sees each motion's axis
    /// and origin before it is applied.
    fn walk(
        &self,
        prep: &ChainPrepared,
        q: &[f64],
        mut visit: impl FnMut(usize, &Vector3<f64>, &Vector3<f64>),
    ) -> Pose {
        assert_eq!(q.len(), self.gears.len(), "wrong number of readings");
        let mut u_buf = [0.0; 16];
        let mut u_vec = Vec::new();
        let u: &mut [f64] = if q.len() <= 16 {
            &mut u_buf[..q.len()]
        } else {
            u_vec.resize(q.len(), 0.0);
            &mut u_vec
        };
        self.effective(prep, q, u);
        let mut rot = Matrix3::identity();
        let mut pos = Vector3::zeros();
        for (i, op) in self.ops.iter().enumerate() {
            let axis: Vector3<f64> = rot.column(op.kind.axis()).into();
            visit(i, &axis, &pos);
            let v = prep.values[i] + op.reading.map_or(0.0, |r| u[r]);
            if op.kind.is_rotation() {
                let (s, c) = if op.reading.is_some() { v.sin_cos() } else { prep.sc[i] };
                // Right-multiply by the rotation about the local axis.
                let (iu, iv) = match op.kind.axis() {
                    0 => (1, 2),
                    1 => (2, 0),
                    _ => (0, 1),
                };
                let cu: Vector3<f64> = rot.column(iu).into();
                let cv: Vector3<f64> = rot.column(iv).into();
                rot.set_column(iu, &(c * cu + s * cv));
                rot.set_column(iv, &(c * cv - s * cu));
            } else {
                pos += v * axis;
            }
        }
        Pose::from_parts(rot, pos)
    }

    fn twist(kind: ParamKind, axis: &Vector3<f64>, origin: &Vector3<f64>, p_e: &Vector3<f64>) -> [f64; 6] {
        if kind.is_rotation() {
            let v = axis.cross(&(p_e - origin));
            [v.x, v.y, v.z, axis.x, axis.y, axis.z]
        } else {
            [axis.x, axis.y, axis.z, 0.0, 0.0, 0.0]
        }
    }

    /// The twists of the reading variables, combined: `sum_i f(i) var_i`.
    fn reading_twists(&self, prep: &ChainPrepared, q: &[f64]) -> (Pose, Vec<[f64; 6]>) {
        let n = self.gears.len();
        let mut motions = vec![(ParamKind::Theta, Vector3::zeros(), Vector3::zeros()); n];
        let pose = self.walk(prep, q, |i, axis, origin| {
            if let Some(r) = self.ops[i].reading {
                motions[r] = (self.ops[i].kind, *axis, *origin);
            }
        });
        let twists = motions
            .iter()
            .map(|(k, a, o)| Chain::twist(*k, a, o, &pose.pos))
            .collect();
        (pose, twists)
    }
}

impl Robot for Chain {
    type Prepared = ChainPrepared;

    fn model(&self) -> &Model {
        &self.model
    }

    fn prepare(&self, xi: &[f64]) -> ChainPrepared {
        assert_eq!(xi.len(), self.n_free, "xi must have one value per free parameter");
        let values: Vec<f64> = self.ops.iter().map(|o| o.free.map_or(o.value, |f| xi[f])).collect();
        let sc = self
            .ops
            .iter()
            .zip(&values)
            .map(|(o, &v)| {
                if !o.kind.is_rotation() || o.reading.is_some() {
                    (0.0, 1.0)
                } else if o.exact {
                    sin_cos_exact(v)
                } else {
                    v.sin_cos()
                }
            })
            .collect();
        let gears = self.gears.iter().map(|&(f, v)| f.map_or(v, |f| xi[f])).collect();
        ChainPrepared { values, sc, gears }
    }

    fn pose(&self, prep: &ChainPrepared, q: &[f64]) -> Pose {
        self.walk(prep, q, |_, _, _| {})
    }

    fn pose_param_jacobian(&self, prep: &ChainPrepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
        assert_eq!(jac.len(), self.n_free, "jacobian has the wrong number of columns");
        // First pass stores axis and origin in the column of each free op.
        let mut has_gear = false;
        let mut var: Vec<(ParamKind, Vector3<f64>, Vector3<f64>)> = Vec::new();
        for c in &self.columns {
            has_gear |= matches!(c, Column::Gear(_));
        }
        if has_gear {
            var.resize(self.gears.len(), (ParamKind::Theta, Vector3::zeros(), Vector3::zeros()));
        }
        let pose = self.walk(prep, q, |i, axis, origin| {
            let op = &self.ops[i];
            if let Some(f) = op.free {
                jac[f] = [axis.x, axis.y, axis.z, origin.x, origin.y, origin.z];
            }
            if has_gear && let Some(r) = op.reading {
                var[r] = (op.kind, *axis, *origin);
            }
        });
        let p_e = pose.pos;
        for (f, c) in self.columns.iter().enumerate() {
            jac[f] = match *c {
                Column::Op(i) => {
                    let [ax, ay, az, ox, oy, oz] = jac[f];
                    Chain::twist(
                        self.ops[i].kind,
                        &Vector3::new(ax, ay, az),
                        &Vector3::new(ox, oy, oz),
                        &p_e,
                    )
                }
                Column::Gear(k) => {
                    // d var_i / d K_k = C_ik q_k.
                    let mut col = [0.0; 6];
                    for (i, (kind, a, o)) in var.iter().enumerate() {
                        let f = self.coupling(i, k) * q[k];
                        if f != 0.0 {
                            let t = Chain::twist(*kind, a, o, &p_e);
                            for r in 0..6 {
                                col[r] += f * t[r];
                            }
                        }
                    }
                    col
                }
            };
        }
        pose
    }

    fn pose_joint_jacobian(&self, prep: &ChainPrepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
        assert_eq!(jac.len(), self.gears.len(), "jacobian has the wrong number of columns");
        let (pose, var) = self.reading_twists(prep, q);
        for (k, col) in jac.iter_mut().enumerate() {
            let mut c = [0.0; 6];
            for (i, t) in var.iter().enumerate() {
                let f = self.coupling(i, k) * prep.gears[k];
                for r in 0..6 {
                    c[r] += f * t[r];
                }
            }
            *col = c;
        }
        pose
    }
}
