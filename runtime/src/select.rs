//! Model selection for the classical methods: which of the identifiable
//! parameters the data support, by K-fold cross-validated error over nested
//! sets.
//!
//! The numerical rank says what the data can separate, not what they can
//! estimate better than the nominal: with few poses, free gears fit the
//! noise (37 position-only postures: 4.69 mm held-out with every
//! identifiable parameter, 3.39 mm with the gears fixed). The joint
//! parameters the full fit identifies are ordered by a QR pivoted on the
//! column norm of the whitened, column-scaled regressor at its estimate
//! (strongest first); the base and tool parameters, which register the
//! instrument and the marker, always stay free. For each number of free joint
//! parameters along that order, and with the gears held, every pose is
//! predicted by a model fitted without it (K folds, the full fit's weights
//! held); a set replaces "all identifiable" where its whitened prediction
//! error is lower by more than the standard error of the paired difference
//! (`docs/methods.md`, "Model selection").

use crate::calibrate::{CalibrationError, Settings, Sigmas};
use crate::data::Observations;
use crate::methods::classical::{self, Classical};
use crate::model::{Model, ParamKind, ParamRef};
use crate::robot::Robot;
use crate::{Chain, identify};

/// The cross-validated error of one candidate set.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// What the set is: `"12 of 28"` (the first 12 joint parameters of
    /// [`Selection::order`]) or `"gears held"`.
    pub label: String,
    /// Free joint parameters.
    pub joints: usize,
    /// The identifiable joint parameters it holds at their nominal values.
    pub held: Vec<String>,
    /// Mean squared whitened prediction error per pose (position, and
    /// orientation for pose data, each divided by its weight).
    pub score: f64,
    /// Its standard error over the poses.
    pub standard_error: f64,
    /// RMS position error of the predictions (m, 3D).
    pub position_rms: f64,
    /// RMS orientation error of the predictions (rad; 0 for positions only).
    pub orientation_rms: f64,
}

/// The outcome of [`select`].
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Base and tool parameters the full fit identifies: always free.
    pub always: Vec<String>,
    /// The identifiable joint parameters, strongest first.
    pub order: Vec<String>,
    /// The sets evaluated: nested, fewest joint parameters first, then
    /// the structural ones (every identifiable parameter but the gears).
    pub steps: Vec<Step>,
    /// The chosen step (index into `steps`); `None` where the folds are too
    /// small to fit every identifiable parameter, so that no smaller set
    /// can be shown to predict better: then every one is fitted.
    pub chosen: Option<usize>,
    /// Number of folds.
    pub folds: usize,
    /// The weights of the full fit, held in every fold.
    pub weights: Sigmas,
}

impl Selection {
    /// Number of joint parameters the chosen set fits.
    pub fn joints(&self) -> usize {
        self.chosen.map_or(self.order.len(), |c| self.steps[c].joints)
    }

    /// The identifiable joint parameters the chosen set holds at their
    /// nominal values.
    pub fn held(&self) -> &[String] {
        self.chosen.map_or(&[], |c| &self.steps[c].held)
    }

    /// `model` with the joint parameters the chosen set does not fit held at
    /// their nominal values (the others stay as the robot file has them: the
    /// analysis of the fit decides as before).
    pub fn restrict(&self, model: &Model) -> Model {
        hold(model, self.held())
    }
}

/// At most this many nested sets are evaluated (evenly spaced, the full set
/// always among them).
const MAX_STEPS: usize = 24;

/// `model` with the free parameters `held` fixed.
fn hold(model: &Model, held: &[String]) -> Model {
    let mut m = model.clone();
    let names = model.free_names();
    for (p, name) in m.params.iter_mut().filter(|p| !p.fixed).zip(&names) {
        if held.contains(name) {
            p.fixed = true;
        }
    }
    m
}

/// Selects the free parameters of a classical calibration of `robot` on
/// `obs` by `folds`-fold cross-validation over nested sets.
pub fn select<R: Robot>(
    robot: &R,
    obs: &Observations,
    options: &Classical,
    settings: &Settings,
    folds: usize,
) -> Result<Selection, CalibrationError> {
    let model = robot.model();
    let full = classical::calibrate(robot, obs, options, settings)?;
    let weights = full.weights;
    let names = model.free_names();
    let params: Vec<_> = model.free_params().collect();
    let (mut always, mut joint_cols) = (Vec::new(), Vec::new());
    for &k in &full.identified {
        match params[k].at {
            ParamRef::Joint(..) => joint_cols.push(k),
            _ => always.push(names[k].clone()),
        }
    }
    // The joint columns in pivot order at the estimate, after the base and
    // tool columns (taken first: they are free in every set).
    let w = classical::regressor(robot, obs, full.xi(), options.orientation, weights);
    let cols: Vec<usize> = full
        .identified
        .iter()
        .filter(|k| !joint_cols.contains(k))
        .chain(&joint_cols)
        .copied()
        .collect();
    let scaled = nalgebra::DMatrix::from_fn(w.nrows(), cols.len(), |r, c| {
        let n = w.column(cols[c]).norm();
        if n > 0.0 { w[(r, cols[c])] / n } else { 0.0 }
    });
    let head = always.len();
    let order_all = identify::pivoted_columns(&scaled, cols.len(), &(0..head).collect::<Vec<_>>());
    let order: Vec<String> = order_all[head..].iter().map(|&c| names[cols[c]].clone()).collect();
    let n_joint = order.len();
    let stride = n_joint.div_ceil(MAX_STEPS).max(1);
    let mut counts: Vec<usize> = (0..=n_joint).step_by(stride).collect();
    if counts.last() != Some(&n_joint) {
        counts.push(n_joint);
    }
    let mut candidates: Vec<(String, Vec<String>)> = counts
        .iter()
        .map(|&j| (format!("{j} of {n_joint}"), order[j..].to_vec()))
        .collect();
    // A structural set the nesting does not contain: the ratios of the
    // transmissions held at 1 (a peer's choice; on few poses they fit noise).
    let gears: Vec<String> = order
        .iter()
        .filter(|n| {
            let k = names.iter().position(|x| x == *n).expect("a free name");
            matches!(params[k].at, ParamRef::Joint(_, ParamKind::Gear))
        })
        .cloned()
        .collect();
    if !gears.is_empty() && !candidates.iter().any(|(_, h)| *h == gears) {
        candidates.push(("gears held".to_string(), gears));
    }
    let held_weights = Settings {
        sigma_pos: Some(weights.pos),
        sigma_rot: options.orientation.then_some(weights.rot),
        ..settings.clone()
    };
    let split = classical::folds(obs.len(), folds.max(2), options.seed);
    let mut steps = Vec::with_capacity(candidates.len());
    // Each step's whitened squared error per pose, poses in fold order.
    let mut per_pose: Vec<Vec<f64>> = Vec::with_capacity(candidates.len());
    for (label, held) in candidates {
        let chain = Chain::new(hold(model, &held));
        let (mut e2, mut p2, mut a2) = (Vec::new(), 0.0, 0.0);
        for test in &split {
            let train: Vec<usize> = (0..obs.len()).filter(|i| test.binary_search(i).is_err()).collect();
            let cal = match classical::calibrate_split(&chain, obs, &train, test, options, &held_weights) {
                Ok(c) => c,
                // Too few poses left in a fold for this set: not a candidate.
                Err(CalibrationError::TooFewPoses { .. }) => {
                    e2.clear();
                    break;
                }
                Err(e) => return Err(e),
            };
            let (dp, da) = crate::calibrate::pose_errors(&chain, cal.xi(), &obs.subset(test));
            for (i, d) in dp.iter().enumerate() {
                let a = da.get(i).copied().unwrap_or(0.0);
                e2.push((d / weights.pos).powi(2) + (a / weights.rot).powi(2));
                p2 += d * d;
                a2 += a * a;
            }
        }
        if e2.is_empty() {
            continue;
        }
        let n = e2.len() as f64;
        let score = e2.iter().sum::<f64>() / n;
        let var = e2.iter().map(|e| (e - score).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
        per_pose.push(e2.clone());
        steps.push(Step {
            label,
            joints: n_joint - held.len(),
            held,
            score,
            standard_error: (var / n).sqrt(),
            position_rms: (p2 / n).sqrt(),
            orientation_rms: (a2 / n).sqrt(),
        });
    }
    // Every identifiable parameter unless another set predicts better, pose
    // by pose, by more than the standard error of the paired difference:
    // the argmin of a noisy curve alone drops real effects (on 25 poses
    // with 0.1 % gear errors it held gears the data see), two standard
    // errors kept noise-fitting gears too often (20 poses, 0.5 mm noise,
    // true gears 1: 1.102 mm held-out against 0.940 with one).
    let all = steps.iter().position(|s| s.held.is_empty());
    let chosen = all.map(|l| {
        let full = &per_pose[l];
        let mut best = l;
        for (i, e) in per_pose.iter().enumerate() {
            let d: Vec<f64> = full.iter().zip(e).map(|(f, x)| f - x).collect();
            let n = d.len() as f64;
            let mean = d.iter().sum::<f64>() / n;
            let se = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0) / n).sqrt();
            if mean > se && steps[i].score < steps[best].score {
                best = i;
            }
        }
        best
    });
    Ok(Selection {
        always,
        order,
        steps,
        chosen,
        folds: split.len(),
        weights,
    })
}
