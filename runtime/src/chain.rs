//! The interpreted reference chain: the same model as the generated code,
//! walked at run time from the parsed table. It serves robots known only at
//! run time (the command-line tool) and is the oracle of the tests.

use std::collections::HashSet;

use nalgebra::{Matrix3, Vector3};

use crate::model::{Model, ParamKind, ParamRef};
use crate::pose::Pose;
use crate::robot::Robot;
use etalon_model::trig::sin_cos_exact;

/// A robot interpreted from its [`Model`].
#[derive(Clone, Debug)]
pub struct Chain {
    model: Model,
    fixed: HashSet<ParamRef>,
    free: Vec<ParamRef>,
    coupling: Vec<Vec<f64>>,
    moving: Vec<usize>,
}

/// The model with a parameter vector applied.
#[derive(Clone, Debug)]
pub struct ChainPrepared {
    values: Model,
}

#[derive(Clone, Copy, Debug)]
enum Motion {
    Rot { axis: Vector3<f64>, point: Vector3<f64> },
    Trans { axis: Vector3<f64> },
}

impl Motion {
    fn twist(&self, p_e: &Vector3<f64>) -> [f64; 6] {
        match self {
            Motion::Rot { axis, point } => {
                let v = axis.cross(&(p_e - point));
                [v.x, v.y, v.z, axis.x, axis.y, axis.z]
            }
            Motion::Trans { axis } => [axis.x, axis.y, axis.z, 0.0, 0.0, 0.0],
        }
    }
}

struct Walk {
    t: Pose,
    motions: Vec<(ParamRef, Motion)>,
    var_motion: Vec<Option<Motion>>,
}

impl Chain {
    /// Builds the chain of a model.
    pub fn new(model: Model) -> Chain {
        let fixed = model.params.iter().filter(|p| p.fixed).map(|p| p.at).collect();
        let free = model.free_params().map(|p| p.at).collect();
        let coupling = model.coupling_matrix();
        let moving = model.moving_joints();
        Chain {
            model,
            fixed,
            free,
            coupling,
            moving,
        }
    }

    fn effective_readings(&self, m: &Model, q: &[f64]) -> Vec<f64> {
        let geared: Vec<f64> = self.moving.iter().zip(q).map(|(&j, &v)| m.joints[j].gear * v).collect();
        self.coupling
            .iter()
            .map(|row| row.iter().zip(&geared).map(|(c, g)| c * g).sum())
            .collect()
    }

    /// The twist of the elementary motion `kind` at the current frame.
    fn motion(t: &Pose, kind: ParamKind) -> Motion {
        let local_axis = match kind {
            ParamKind::Alpha | ParamKind::D => 0,
            ParamKind::Beta => 1,
            _ => 2,
        };
        let axis: Vector3<f64> = t.rot.column(local_axis).into();
        match kind {
            ParamKind::B | ParamKind::D | ParamKind::R => Motion::Trans { axis },
            _ => Motion::Rot { axis, point: t.pos },
        }
    }

    /// Applies one elementary motion on the right. `exact` folds quarter
    /// turns exactly, as the code generator does for fixed parameters.
    fn step(w: &mut Walk, at: ParamRef, value: f64, exact: bool, record: bool) {
        let kind = at.kind();
        if record {
            w.motions.push((at, Chain::motion(&w.t, kind)));
        }
        let (s, c) = if exact { sin_cos_exact(value) } else { value.sin_cos() };
        match kind {
            ParamKind::B => w.t.pos += value * Vector3::from(w.t.rot.column(2)),
            ParamKind::R => w.t.pos += value * Vector3::from(w.t.rot.column(2)),
            ParamKind::D => w.t.pos += value * Vector3::from(w.t.rot.column(0)),
            ParamKind::Alpha => w.t.rot *= Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
            ParamKind::Beta => w.t.rot *= Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
            ParamKind::Gamma | ParamKind::Theta => w.t.rot *= Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            ParamKind::Gear => {}
        }
    }

    fn walk(&self, m: &Model, q: &[f64], record: bool) -> Walk {
        assert_eq!(q.len(), self.moving.len(), "wrong number of readings");
        let u = self.effective_readings(m, q);
        let mut w = Walk {
            t: Pose::identity(),
            motions: Vec::new(),
            var_motion: vec![None; if record { self.moving.len() } else { 0 }],
        };
        for k in ParamKind::FRAME6 {
            let at = ParamRef::Base(k);
            Chain::step(&mut w, at, m.base.get(k), self.fixed.contains(&at), record);
        }
        for (j, jt) in m.joints.iter().enumerate() {
            let kinds: &[ParamKind] = if jt.beta.is_some() {
                &[
                    ParamKind::Beta,
                    ParamKind::Alpha,
                    ParamKind::D,
                    ParamKind::Theta,
                    ParamKind::R,
                ]
            } else {
                &[ParamKind::Alpha, ParamKind::D, ParamKind::Theta, ParamKind::R]
            };
            for &k in kinds {
                let at = ParamRef::Joint(j, k);
                let reading = jt.reading.filter(|_| jt.sigma.variable() == Some(k));
                let v = jt.get(k) + reading.map_or(0.0, |i| u[i]);
                if let (true, Some(i)) = (record, reading) {
                    w.var_motion[i] = Some(Chain::motion(&w.t, k));
                }
                // A joint variable moves with the reading: never folded.
                let exact = reading.is_none() && self.fixed.contains(&at);
                Chain::step(&mut w, at, v, exact, record);
            }
        }
        for k in ParamKind::FRAME6 {
            let at = ParamRef::Tool(k);
            Chain::step(&mut w, at, m.tool.get(k), self.fixed.contains(&at), record);
        }
        w
    }

    fn var_twists(&self, w: &Walk) -> Vec<[f64; 6]> {
        w.var_motion
            .iter()
            .map(|m| m.expect("every reading drives a joint variable").twist(&w.t.pos))
            .collect()
    }
}

impl Robot for Chain {
    type Prepared = ChainPrepared;

    fn model(&self) -> &Model {
        &self.model
    }

    fn prepare(&self, xi: &[f64]) -> ChainPrepared {
        ChainPrepared {
            values: self.model.with_xi(xi),
        }
    }

    fn pose(&self, prep: &ChainPrepared, q: &[f64]) -> Pose {
        self.walk(&prep.values, q, false).t
    }

    fn pose_param_jacobian(&self, prep: &ChainPrepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
        assert_eq!(jac.len(), self.free.len(), "jacobian has the wrong number of columns");
        let m = &prep.values;
        let w = self.walk(m, q, true);
        let p_e = w.t.pos;
        let var = self.var_twists(&w);
        for (col, at) in jac.iter_mut().zip(&self.free) {
            *col = match at {
                ParamRef::Joint(j, ParamKind::Gear) => {
                    // d var_i / d K_k = C_ik q_k for reading k of joint j.
                    let k = m.joints[*j].reading.expect("a gear belongs to a moving joint");
                    let mut c = [0.0; 6];
                    for (i, t) in var.iter().enumerate() {
                        let f = self.coupling[i][k] * q[k];
                        for r in 0..6 {
                            c[r] += f * t[r];
                        }
                    }
                    c
                }
                _ => w
                    .motions
                    .iter()
                    .find(|(a, _)| a == at)
                    .map(|(_, mo)| mo.twist(&p_e))
                    .expect("every free parameter is visited by the walk"),
            };
        }
        w.t
    }

    fn pose_joint_jacobian(&self, prep: &ChainPrepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
        assert_eq!(jac.len(), self.moving.len(), "jacobian has the wrong number of columns");
        let m = &prep.values;
        let w = self.walk(m, q, true);
        let var = self.var_twists(&w);
        for (k, col) in jac.iter_mut().enumerate() {
            let gear = m.joints[self.moving[k]].gear;
            let mut c = [0.0; 6];
            for (i, t) in var.iter().enumerate() {
                let f = self.coupling[i][k] * gear;
                for r in 0..6 {
                    c[r] += f * t[r];
                }
            }
            *col = c;
        }
        w.t
    }
}
