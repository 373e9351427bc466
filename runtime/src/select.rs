//! Model selection for the classical methods: how much of the model the
//! data support. Two rules (`docs/methods.md`, "Model selection"):
//!
//! - [`gear_prior_of`] (the command's default): the gear ratios get a
//!   prior `N(g0, (tau g0)^2)` whose width is estimated from the fit of
//!   every identifiable parameter (empirical Bayes, maximum marginal
//!   likelihood); where the data show no gear error the gears are held, and
//!   where the prior would not move the fit it stands.
//! - [`select`]: K-fold cross-validated error over nested sets.
//!
//! The numerical rank says what the data can separate, not what they can
//! estimate better than the nominal: with few poses, free gears fit the
//! noise (37 position-only postures: 4.69 mm held-out with every
//! identifiable parameter, 3.39 mm with the gears fixed). For [`select`],
//! the joint parameters the full fit identifies are ordered by a QR pivoted
//! on the column norm of the whitened, column-scaled regressor at its
//! estimate (strongest first); the base and tool parameters, which register
//! the instrument and the marker, always stay free. For each number of free
//! joint parameters along that order, and with the gears held, every pose
//! is predicted by a model fitted without it (K folds, the full fit's
//! weights held); a set replaces "all identifiable" where its whitened
//! prediction error is lower by more than the standard error of the paired
//! difference.

use crate::calibrate::driver::SIGNIFICANCE;
use crate::calibrate::{CalibrationError, Settings, Sigmas, chi_square_tail};
use crate::data::Observations;
use crate::methods::classical::{self, Classical, Prior};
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

/// The gear ratios' prior estimated from the data (empirical Bayes): each
/// identified gear ratio `g_k = g0_k (1 + e_k)` with `e_k ~ N(0, tau^2)`,
/// `tau` the maximum of the marginal likelihood of the full fit's gear
/// estimates (`docs/methods.md`, "Model selection").
#[derive(Clone, Debug, PartialEq)]
pub struct GearPrior {
    /// The free gear ratios.
    pub gears: Vec<String>,
    /// Their free-parameter indices (into xi).
    pub index: Vec<usize>,
    /// Their nominal values.
    pub nominal: Vec<f64>,
    /// The full fit's relative estimates `g_k / g0_k - 1` (`None` where it
    /// does not identify the gear).
    pub estimate: Vec<Option<f64>>,
    /// Relative prior standard deviation of a gear ratio, the maximum of
    /// the marginal likelihood; 0 where the data do not show it differs
    /// from 0 (`p_value` not below [`SIGNIFICANCE`]): the gears are then
    /// held at their nominal values.
    pub tau: f64,
    /// The maximum of the marginal likelihood, significant or not.
    pub tau_ml: f64,
    /// `2 ln` of the marginal likelihood at `tau_ml` over that at 0: the
    /// data's evidence for gear errors.
    pub evidence: f64,
    /// Its p-value against `tau = 0`: half the chi-square tail with one
    /// degree (the null sits on the boundary of `tau >= 0`).
    pub p_value: f64,
    /// The weights the fit with the prior holds (the prior's weight is
    /// relative to theirs): the full fit's a posteriori ones where its
    /// weights were estimated, else the given ones.
    pub weights: Sigmas,
    /// Whether the full fit estimated its weights (the fit with the prior
    /// holds them as given, but they are the data's, and a report of it
    /// should say so).
    pub weights_estimated: bool,
    /// The largest change the prior makes to an identified parameter's
    /// estimate, in its standard deviations, at first order (the full fit's
    /// covariance): below [`NEGLIGIBLE_PULL`] the full fit stands.
    pub pull: f64,
    /// The full fit's estimate (xi).
    pub start: Vec<f64>,
}

/// A prior that moves no estimate by this many of its standard deviations
/// leaves the full fit as it is: a tenth of a deviation adds a hundredth of
/// its variance to an estimate's expected squared error, less than one
/// refit's worth (PUMA, 0.05 mm / 0.01 degree: 50 poses 0.025, 1,000 poses
/// 0.006; the positioner's real data 0.14, refitted).
pub const NEGLIGIBLE_PULL: f64 = 0.1;

impl GearPrior {
    /// Whether the fit with the prior differs from the full fit: the gears
    /// are held, or the prior moves an estimate by [`NEGLIGIBLE_PULL`] or
    /// more.
    pub fn changes_fit(&self) -> bool {
        self.tau == 0.0 || self.pull >= NEGLIGIBLE_PULL
    }

    /// The gear ratios held at their nominal values (all where `tau` is 0).
    pub fn held(&self) -> &[String] {
        if self.tau > 0.0 { &[] } else { &self.gears }
    }

    /// The fit the prior calls for, from the robot file's `model` and the
    /// full fit's `options` and `settings`: where `tau` is 0, `model` with
    /// the gears held; otherwise one pseudo-observation per gear and the
    /// data weighted by the full fit's a posteriori weights. The solver
    /// starts from the full fit's estimate (the gears at their nominal
    /// values where held), a few iterations from the end; what is
    /// identifiable is judged where the full fit judged it, at the
    /// registered nominal (judged at the full fit's estimate, a wrist's
    /// parameters seen through the fitted tool offset became identifiable
    /// and the held-out error grew, 0.869 -> 0.915 mm on 20 poses with true
    /// gears 1).
    pub fn apply(&self, model: &Model, options: &Classical, settings: &Settings) -> (Model, Classical, Settings) {
        let mut o = options.clone();
        if self.tau == 0.0 {
            o.start = Some(
                self.start
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| !self.index.contains(k))
                    .map(|(_, &v)| v)
                    .collect(),
            );
            return (hold(model, self.held()), o, settings.clone());
        }
        o.start = Some(self.start.clone());
        o.prior
            .extend(self.index.iter().zip(&self.nominal).map(|(&param, &g0)| Prior {
                param,
                mean: g0,
                sigma: self.tau * g0.abs(),
            }));
        let s = Settings {
            sigma_pos: settings.sigma_pos.or(Some(self.weights.pos)),
            sigma_rot: settings.sigma_rot.or(options.orientation.then_some(self.weights.rot)),
            ..settings.clone()
        };
        (model.clone(), o, s)
    }
}

/// The gear ratios' prior from `full`, a classical calibration of `model`
/// with every identifiable parameter free; `None` where it identifies no
/// gear ratio or gives no covariance. Then [`GearPrior::changes_fit`] says
/// whether to calibrate again with [`GearPrior::apply`].
pub fn gear_prior_of(
    model: &Model,
    full: &crate::calibrate::Calibration<classical::ClassicalFit>,
) -> Option<GearPrior> {
    let cov = full.covariance.as_ref()?;
    let names = model.free_names();
    let params: Vec<_> = model.free_params().collect();
    // The free gear ratios.
    let index: Vec<usize> = (0..params.len())
        .filter(|&k| matches!(params[k].at, ParamRef::Joint(_, ParamKind::Gear)) && params[k].nominal != 0.0)
        .collect();
    let nominal: Vec<f64> = index.iter().map(|&k| params[k].nominal).collect();
    // The identified ones: their rows in the covariance.
    let (mut rows, mut g0, mut e) = (Vec::new(), Vec::new(), Vec::new());
    let mut estimate = vec![None; index.len()];
    for (i, &k) in index.iter().enumerate() {
        if let Some(a) = cov.index.iter().position(|&c| c == k) {
            let v = full.xi()[k] / nominal[i] - 1.0;
            estimate[i] = Some(v);
            rows.push(a);
            g0.push(nominal[i]);
            e.push(v);
        }
    }
    if rows.is_empty() {
        return None;
    }
    // The noise the prior is weighed against: the a posteriori one where the
    // weights were estimated (the covariance is scaled with it), the stated
    // one where they were given.
    let vf = if full.variance_factor.is_finite() && full.variance_factor > 0.0 {
        full.variance_factor
    } else {
        1.0
    };
    let (cm, weights) = if full.weights_estimated {
        let s = vf.sqrt();
        let w = Sigmas {
            pos: full.weights.pos * s,
            rot: full.weights.rot * s,
        };
        (cov.matrix.clone(), w)
    } else {
        (&cov.matrix / vf, full.weights)
    };
    let n = rows.len();
    let c = nalgebra::DMatrix::from_fn(n, n, |i, j| cm[(rows[i], rows[j])] / (g0[i] * g0[j]));
    let (tau_ml, evidence) = marginal_scale(&c, &e);
    let p_value = if evidence > 0.0 {
        0.5 * chi_square_tail(evidence, 1.0)
    } else {
        1.0
    };
    let tau = if p_value < SIGNIFICANCE { tau_ml } else { 0.0 };
    // The prior's first-order pull on every identified estimate: `-C_kg
    // (C_gg + tau^2 I)^-1 e` (gear coordinates relative to nominal).
    let pull = if tau > 0.0 {
        let mut a = c.clone();
        for i in 0..n {
            a[(i, i)] += tau * tau;
        }
        let w = a
            .cholesky()
            .map(|ch| ch.solve(&nalgebra::DVector::from_column_slice(&e)));
        match w {
            Some(w) => (0..cov.index.len())
                .map(|k| {
                    let d: f64 = (0..n).map(|g| cm[(k, rows[g])] / g0[g] * w[g]).sum();
                    d.abs() / cm[(k, k)].sqrt()
                })
                .fold(0.0, f64::max),
            None => f64::INFINITY,
        }
    } else {
        f64::INFINITY
    };
    Some(GearPrior {
        gears: index.iter().map(|&k| names[k].clone()).collect(),
        index,
        nominal,
        estimate,
        tau,
        tau_ml,
        evidence,
        p_value,
        weights,
        weights_estimated: full.weights_estimated,
        pull,
        start: full.xi().to_vec(),
    })
}

/// The scale `tau >= 0` maximising the marginal likelihood of estimates `e`
/// with covariance `c` of true values drawn `N(0, tau^2 I)`: `e ~ N(0, c +
/// tau^2 I)`. Returns `tau` and `2 ln` of the likelihood ratio against
/// `tau = 0`. In the eigenbasis of `c` (eigenvalues `l_i`, `z = V^T e`) the
/// log likelihood is `-1/2 sum ln(l_i + t) + z_i^2 / (l_i + t)` in `t =
/// tau^2`: searched on a logarithmic grid, then refined by golden section.
fn marginal_scale(c: &nalgebra::DMatrix<f64>, e: &[f64]) -> (f64, f64) {
    let eig = c.clone().symmetric_eigen();
    let z = eig.eigenvectors.transpose() * nalgebra::DVector::from_column_slice(e);
    let l: Vec<f64> = eig.eigenvalues.iter().map(|v| v.max(0.0)).collect();
    let ll = |t: f64| -> f64 {
        l.iter()
            .zip(z.iter())
            .map(|(li, zi)| {
                let v = (li + t).max(f64::MIN_POSITIVE);
                -0.5 * (v.ln() + zi * zi / v)
            })
            .sum()
    };
    let lmax = l.iter().cloned().fold(0.0, f64::max);
    let zmax = z.iter().map(|v| v * v).fold(0.0, f64::max);
    let (lo, hi) = ((lmax * 1e-8).max(f64::MIN_POSITIVE), 10.0 * (lmax + zmax));
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return (0.0, 0.0);
    }
    const GRID: usize = 200;
    let at = |i: usize| lo * (hi / lo).powf(i as f64 / (GRID - 1) as f64);
    let (mut best, mut best_ll) = (None, ll(0.0));
    for i in 0..GRID {
        let v = ll(at(i));
        if v > best_ll {
            (best, best_ll) = (Some(i), v);
        }
    }
    let Some(i) = best else { return (0.0, 0.0) };
    // Golden section between the grid's neighbours of the best point.
    let (mut a, mut b) = (if i == 0 { 0.0 } else { at(i - 1) }, at((i + 1).min(GRID - 1)));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..60 {
        let (x1, x2) = (b - g * (b - a), a + g * (b - a));
        if ll(x1) > ll(x2) {
            b = x2;
        } else {
            a = x1;
        }
    }
    let t = 0.5 * (a + b);
    let gain = 2.0 * (ll(t) - ll(0.0));
    if gain > 0.0 { (t.sqrt(), gain) } else { (0.0, 0.0) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With `c = l I` the maximum is in closed form: `t = |e|^2 / n - l`
    /// where positive, else 0.
    #[test]
    fn marginal_scale_matches_the_isotropic_closed_form() {
        let c = nalgebra::DMatrix::identity(4, 4) * 1e-8;
        let e = [3e-4, -2e-4, 1e-4, 2.5e-4];
        let (tau, gain) = marginal_scale(&c, &e);
        let t = e.iter().map(|v| v * v).sum::<f64>() / 4.0 - 1e-8;
        assert!((tau * tau / t - 1.0).abs() < 1e-6, "{tau} against {}", t.sqrt());
        // 2 ln LR = sum e^2 / l - n ln(1 + t / l) - sum e^2 / (l + t).
        let s2: f64 = e.iter().map(|v| v * v).sum();
        let expected = s2 / 1e-8 - 4.0 * (1.0 + t / 1e-8).ln() - s2 / (1e-8 + t);
        assert!((gain / expected - 1.0).abs() < 1e-6, "{gain} against {expected}");
        // Estimates within their own scatter: no spread beyond it.
        let (tau, gain) = marginal_scale(&c, &[5e-5, -8e-5, 2e-5, 1e-5]);
        assert_eq!((tau, gain), (0.0, 0.0));
    }

    /// Correlated estimates: the maximum found is the likelihood's maximum
    /// over a fine scan.
    #[test]
    fn marginal_scale_is_the_maximum_for_correlated_estimates() {
        let c = nalgebra::DMatrix::from_row_slice(3, 3, &[4e-8, 3e-8, 0.0, 3e-8, 4e-8, 1e-8, 0.0, 1e-8, 2e-8]);
        let e = [4e-4, -1e-4, 2e-4];
        let ll = |t: f64| {
            let a = &c + nalgebra::DMatrix::identity(3, 3) * t;
            let v = nalgebra::DVector::from_column_slice(&e);
            -0.5 * (a.determinant().ln() + (v.transpose() * a.try_inverse().unwrap() * &v)[(0, 0)])
        };
        let (tau, _) = marginal_scale(&c, &e);
        let best = (1..20000)
            .map(|i| i as f64 * 1e-11)
            .fold(0.0, |b: f64, t| if ll(t) > ll(b) { t } else { b });
        assert!(ll(tau * tau) >= ll(best) - 1e-9, "{} against {}", tau * tau, best);
        assert!((tau * tau / best - 1.0).abs() < 1e-3);
    }
}
