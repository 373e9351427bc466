//! Classical calibration end to end: starting point, identifiability,
//! Levenberg-Marquardt on the identifiable parameters, noise levels,
//! uncertainties, residual statistics and held-out validation.

use std::fmt;

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand::seq::SliceRandom;

use crate::data::Observations;
use crate::identify::{self, Identifiability};
use crate::methods::Method;
use crate::methods::classical::{self, PoseProblem, Sigmas, Start};
use crate::model::{Model, ParamRef};
use crate::robot::Robot;
use crate::solve::{self, Loss, Options, Problem, Stop};

/// Which robust loss, by name; the threshold defaults to the 99 % quantile
/// of the whitened block norm (chi with 3 or 6 degrees of freedom).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LossKind {
    /// Plain least squares.
    #[default]
    None,
    /// Huber.
    Huber,
    /// Cauchy.
    Cauchy,
}

impl std::str::FromStr for LossKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" | "squared" => Ok(LossKind::None),
            "huber" => Ok(LossKind::Huber),
            "cauchy" => Ok(LossKind::Cauchy),
            _ => Err(format!("unknown loss `{s}`; use none, huber or cauchy")),
        }
    }
}

/// Calibration settings.
#[derive(Clone, Debug)]
pub struct Settings {
    /// What was measured.
    pub method: Method,
    /// Robust loss.
    pub loss: LossKind,
    /// Threshold of the robust loss on the whitened block norm.
    pub loss_threshold: Option<f64>,
    /// Position standard deviation (m); estimated from the data when `None`.
    pub sigma_pos: Option<f64>,
    /// Orientation standard deviation (rad); estimated when `None`.
    pub sigma_rot: Option<f64>,
    /// Fraction of the poses kept out of the fit for validation.
    pub holdout: f64,
    /// Seed of the held-out split.
    pub seed: u64,
    /// Rank threshold relative to the largest singular value.
    pub rank_tolerance: f64,
    /// Correlations above this are flagged.
    pub correlation_threshold: f64,
    /// Solver options.
    pub solver: Options,
    /// A known distance (m) between the centres of two balls, by their
    /// labels: the length reference of ball calibration.
    pub ball_distance: Option<(String, String, f64)>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            method: Method::Pose,
            loss: LossKind::None,
            loss_threshold: None,
            sigma_pos: None,
            sigma_rot: None,
            holdout: 0.0,
            seed: 1,
            rank_tolerance: 1e-8,
            correlation_threshold: 0.9,
            solver: Options::default(),
            ball_distance: None,
        }
    }
}

impl Settings {
    /// The weights for the next fit from robust estimates `est`: the weights
    /// these settings give stay as given, estimates are kept off zero, and
    /// without orientation rows the orientation weight stays `current`'s.
    pub fn weights_from(&self, est: Sigmas, orientation: bool, current: Sigmas) -> Sigmas {
        Sigmas {
            pos: self.sigma_pos.unwrap_or(est.pos.max(1e-12)),
            rot: if orientation {
                self.sigma_rot.unwrap_or(est.rot.max(1e-12))
            } else {
                current.rot
            },
        }
    }
}

/// Why a calibration cannot run.
#[derive(Clone, Debug, PartialEq)]
pub struct CalibrationError(pub String);

impl fmt::Display for CalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CalibrationError {}

/// Position and orientation error statistics over a set of poses (SI).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ErrorStats {
    /// Number of poses.
    pub n: usize,
    /// Mean of |dp| (m).
    pub pos_mean: f64,
    /// Sample standard deviation of |dp| (m).
    pub pos_std: f64,
    /// RMS of |dp| (m).
    pub pos_rms: f64,
    /// Largest |dp| (m).
    pub pos_max: f64,
    /// Mean angle between model and measured orientation (rad).
    pub rot_mean: f64,
    /// Its sample standard deviation (rad).
    pub rot_std: f64,
    /// Its RMS (rad).
    pub rot_rms: f64,
    /// Its maximum (rad).
    pub rot_max: f64,
}

fn summarise(v: &[f64]) -> (f64, f64, f64, f64) {
    let n = v.len().max(1) as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    let rms = (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let max = v.iter().cloned().fold(0.0, f64::max);
    (mean, var.sqrt(), rms, max)
}

/// Per-pose position error |dp| (m) and orientation angle (rad; empty for
/// position-only data) of the model at `xi`.
pub fn pose_errors<R: Robot>(robot: &R, xi: &[f64], obs: &Observations) -> (Vec<f64>, Vec<f64>) {
    let prep = robot.prepare(xi);
    let mut dp = Vec::with_capacity(obs.len());
    let mut da = Vec::with_capacity(obs.len());
    for i in 0..obs.len() {
        let t = robot.pose(&prep, &obs.q[i]);
        dp.push((obs.pos[i] - t.pos).norm());
        if obs.has_orientation() {
            da.push(crate::pose::rotation_angle(&(t.rot.transpose() * obs.rot[i])));
        }
    }
    (dp, da)
}

fn stats_of(dp: &[f64], da: &[f64]) -> ErrorStats {
    let (pos_mean, pos_std, pos_rms, pos_max) = summarise(dp);
    let (rot_mean, rot_std, rot_rms, rot_max) = if da.is_empty() {
        (0.0, 0.0, 0.0, 0.0)
    } else {
        summarise(da)
    };
    ErrorStats {
        n: dp.len(),
        pos_mean,
        pos_std,
        pos_rms,
        pos_max,
        rot_mean,
        rot_std,
        rot_rms,
        rot_max,
    }
}

/// Errors of the model at `xi` against the observations.
pub fn error_stats<R: Robot>(robot: &R, xi: &[f64], obs: &Observations) -> ErrorStats {
    let (dp, da) = pose_errors(robot, xi, obs);
    stats_of(&dp, &da)
}

/// Statistics of one set of poses for the three models.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Comparison {
    /// The nominal model as given.
    pub nominal: ErrorStats,
    /// After the starting-point registration (base and tool frames).
    pub initial: ErrorStats,
    /// The calibrated model.
    pub calibrated: ErrorStats,
}

/// An observation the robust loss down-weighted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outlier {
    /// Index among the fitted observations.
    pub index: usize,
    /// Line in the data file (0 when simulated).
    pub line: usize,
    /// Whitened residual norm.
    pub norm: f64,
    /// Final IRLS weight.
    pub weight: f64,
}

/// The result of a calibration.
#[derive(Clone, Debug)]
pub struct Calibration {
    /// The calibrated model (same structure as the nominal one).
    pub model: Model,
    /// Nominal parameter vector.
    pub xi_nominal: Vec<f64>,
    /// Starting point after registration.
    pub xi_initial: Vec<f64>,
    /// Estimate.
    pub xi: Vec<f64>,
    /// Names of the free parameters.
    pub names: Vec<String>,
    /// What the starting-point step did.
    pub start: Start,
    /// Identifiability on the fitted data.
    pub identifiability: Identifiability,
    /// Standard deviation of each free parameter (`None` if not identified).
    pub std: Vec<Option<f64>>,
    /// Covariance of the identified parameters (`None` where singular).
    pub covariance: Option<solve::Covariance>,
    /// Correlations above the threshold: (i, j, r).
    pub correlations: Vec<(usize, usize, f64)>,
    /// Measurement standard deviations used (SI).
    pub sigmas: Sigmas,
    /// Whether they were estimated from the data.
    pub sigmas_estimated: bool,
    /// A posteriori variance factor RSS / (m - r).
    pub variance_factor: f64,
    /// Why the solver stopped.
    pub stop: Stop,
    /// LM iterations over all passes.
    pub iterations: usize,
    /// Residual evaluations over all passes.
    pub evaluations: usize,
    /// Fitted poses.
    pub fit: Comparison,
    /// Held-out poses, if any were kept out.
    pub holdout: Option<Comparison>,
    /// The calibrated model's own position uncertainty (1 sigma, from the
    /// covariance) over the fitted configurations: what to expect of it.
    pub predicted: Option<Prediction>,
    /// Down-weighted observations.
    pub outliers: Vec<Outlier>,
    /// Settings used.
    pub settings: Settings,
    /// Set when the result cannot be trusted although the solver stopped.
    pub warning: Option<String>,
}

impl Calibration {
    /// Whether the solver converged to a plausible fit.
    pub fn converged(&self) -> bool {
        self.stop.converged() && self.warning.is_none()
    }
}

/// Joint parameters that moved beyond what a real robot differs from its
/// table: lengths by more than 10 % of the robot's size plus 10 mm, angles
/// by more than 15 degrees, gear ratios by more than 10 %. Base and tool are
/// not checked: the base is the instrument's frame, the tool often a guess.
pub fn implausible_parameters(model: &Model, nominal: &[f64], xi: &[f64]) -> Vec<String> {
    let size: f64 =
        model.joints.iter().map(|j| j.d.abs() + j.r.abs()).sum::<f64>() + model.tool.d.abs() + model.tool.r.abs();
    let mut out = Vec::new();
    for (k, p) in model.free_params().enumerate() {
        if !matches!(p.at, ParamRef::Joint(..)) {
            continue;
        }
        let d = (xi[k] - nominal[k]).abs();
        let bad = match p.unit() {
            crate::model::Unit::Length => d > 0.1 * size + 0.01,
            crate::model::Unit::Angle => d > 15f64.to_radians(),
            crate::model::Unit::Ratio => d > 0.1 * nominal[k].abs(),
        };
        if bad {
            out.push(format!("{} from {:.6} to {:.6} (SI)", p.name, nominal[k], xi[k]));
        }
    }
    out
}

/// A calibrated robot still off by more than this fraction of the spread of
/// the measured positions has not reached the data.
pub const IMPLAUSIBLE_FRACTION: f64 = 0.05;

/// The whitened regressor of all free parameters at `xi`, as its
/// triangular factor R (same column geometry as the full regressor: R^T R
/// = W^T W), built block by block.
pub fn regressor<R: Robot>(
    robot: &R,
    obs: &Observations,
    xi: &[f64],
    orientation: bool,
    sigmas: Sigmas,
) -> DMatrix<f64> {
    RegressorParts::new(robot, obs, xi, orientation).weighted(sigmas)
}

/// The regressor's position rows and orientation rows, each reduced to its
/// triangular factor once, so that any weighting of the two is a cheap QR of
/// two stacked triangles.
pub struct RegressorParts {
    pos: DMatrix<f64>,
    rot: Option<DMatrix<f64>>,
    /// `Q^T r` and the rest of `|r|^2` of the position and orientation rows
    /// (unit weights), for the first factor of the fit at the same point.
    rhs: [(Vec<f64>, f64); 2],
    xi: Vec<f64>,
}

impl RegressorParts {
    /// Linearises once at `xi` (unit weights), over two threads for large
    /// data sets (as the solver does).
    pub fn new<R: Robot>(robot: &R, obs: &Observations, xi: &[f64], orientation: bool) -> RegressorParts {
        let p = xi.len();
        let unit = Sigmas { pos: 1.0, rot: 1.0 };
        let problem = PoseProblem {
            robot,
            obs,
            orientation,
            active: (0..p).collect(),
            xi: xi.to_vec(),
            sigmas: unit,
        };
        let x0 = problem.x0();
        let part = |range: std::ops::Range<usize>| {
            let mut tp = solve::Triangular::new(p);
            let mut to = solve::Triangular::new(p);
            problem.linearize(&x0, range, &mut |_, r, j| {
                tp.add(&j[..3 * p], &r[..3], 1.0);
                if orientation {
                    to.add(&j[3 * p..], &r[3..], 1.0);
                }
            });
            (tp, to)
        };
        let n = obs.len();
        let (mut tp, mut to) = if n < solve::PARALLEL_BLOCKS {
            part(0..n)
        } else {
            let ((mut ap, mut ao), (bp, bo)) = std::thread::scope(|s| {
                let h = s.spawn(|| part(n / 2..n));
                let a = part(0..n / 2);
                (a, h.join().expect("the linearisation thread does not panic"))
            });
            ap.merge(&bp);
            ao.merge(&bo);
            (ap, ao)
        };
        tp.finish();
        to.finish();
        RegressorParts {
            pos: tp.r(),
            rot: orientation.then(|| to.r()),
            rhs: [
                (tp.qtb().as_slice().to_vec(), tp.rest()),
                (to.qtb().as_slice().to_vec(), to.rest()),
            ],
            xi: xi.to_vec(),
        }
    }

    /// The factor and cost of the fit over the parameters `active` at the
    /// point the parts were linearised at, whitened by `sigmas`: the first
    /// factor of that fit without linearising again (the column subset of a
    /// factor of `[J | r]` is a factor of `[J_active | r]`).
    pub fn first_factor(&self, active: &[usize], sigmas: Sigmas) -> (solve::Triangular, f64) {
        let p = self.pos.ncols();
        let mut t = solve::Triangular::new(active.len());
        let mut rest = 0.0;
        let parts = [(Some(&self.pos), sigmas.pos), (self.rot.as_ref(), sigmas.rot)];
        for ((m, sigma), (qtb, r)) in parts.into_iter().zip(&self.rhs) {
            let Some(m) = m else { continue };
            let rows: Vec<f64> = (0..p)
                .flat_map(|row| active.iter().map(move |&c| (row, c)))
                .map(|(row, c)| m[(row, c)])
                .collect();
            t.add(&rows, qtb, 1.0 / sigma);
            rest += r / (sigma * sigma);
        }
        t.finish();
        let cost = 0.5 * (t.qtb().norm_squared() + t.rest() + rest);
        (t, cost)
    }

    /// The position uncertainty a classical calibration on these
    /// configurations (`configs`, those the parts were built from) would
    /// leave for measurement noise `noise` (SI), before any measuring: the
    /// covariance of the identifiable parameters `kept` of the regressor
    /// whitened by that noise, propagated to the tool position. For planning
    /// an experiment (how many poses, which instrument); `None` where the
    /// kept columns are singular.
    pub fn expected_accuracy<R: Robot>(
        &self,
        robot: &R,
        configs: &[Vec<f64>],
        kept: &[usize],
        noise: Sigmas,
    ) -> Option<Prediction> {
        let w = self.weighted(noise);
        let wk = DMatrix::from_fn(w.nrows(), kept.len(), |r, c| w[(r, kept[c])]);
        let cov = solve::Covariance::from_factor(&wk.qr().r(), 1.0, kept)?;
        Some(predict(robot, &self.xi, &cov, configs))
    }

    /// The factor of the regressor whitened by `sigmas`.
    pub fn weighted(&self, sigmas: Sigmas) -> DMatrix<f64> {
        let p = self.pos.ncols();
        let mut t = solve::Triangular::new(p);
        let rows = |m: &DMatrix<f64>| -> Vec<f64> {
            (0..p)
                .flat_map(|r| (0..p).map(move |c| (r, c)))
                .map(|(r, c)| m[(r, c)])
                .collect()
        };
        t.add(&rows(&self.pos), &vec![0.0; p], 1.0 / sigmas.pos);
        if let Some(rot) = &self.rot {
            t.add(&rows(rot), &vec![0.0; p], 1.0 / sigmas.rot);
        }
        t.finish();
        t.r()
    }
}

/// Identifiability before any data exist: `n` random configurations within
/// the joint limits at the nominal parameters (seeded).
pub fn design_identifiability<R: Robot>(robot: &R, method: Method, n: usize, seed: u64) -> Identifiability {
    let model = robot.model();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let configs = crate::plan::random_configurations(model, n, &mut rng);
    let xi = model.xi();
    let obs = Observations::exact(robot, &xi, &configs, method == Method::Pose);
    let w = regressor(
        robot,
        &obs,
        &xi,
        method == Method::Pose,
        Sigmas { pos: 1e-3, rot: 1e-3 },
    );
    identify::analyse(&w, &model.free_names(), n, 1e-8)
}

/// How to weigh and solve a fit.
#[derive(Clone, Copy, Debug)]
pub struct FitSpec {
    /// What was measured.
    pub method: Method,
    /// Row weights.
    pub sigmas: Sigmas,
    /// Robust loss.
    pub loss: Loss,
    /// Solver options.
    pub options: Options,
}

/// Fits the parameters `active` from the full vector `xi` (the others held)
/// with fixed weights: the building block of [`calibrate`], also used to
/// compare two data sets on the same identifiable parameters.
pub fn refit<R: Robot>(
    robot: &R,
    obs: &Observations,
    xi: &[f64],
    active: &[usize],
    spec: &FitSpec,
) -> (Vec<f64>, solve::Solution) {
    refit_from(robot, obs, xi, active, spec, None)
}

/// [`refit`] with the first factor given (see [`RegressorParts::first_factor`]).
fn refit_from<R: Robot>(
    robot: &R,
    obs: &Observations,
    xi: &[f64],
    active: &[usize],
    spec: &FitSpec,
    first: Option<(solve::Triangular, f64)>,
) -> (Vec<f64>, solve::Solution) {
    let problem = PoseProblem {
        robot,
        obs,
        orientation: spec.method == Method::Pose,
        active: active.to_vec(),
        xi: xi.to_vec(),
        sigmas: spec.sigmas,
    };
    let sol = solve::levenberg_marquardt_from(&problem, &problem.x0(), spec.loss, &spec.options, first);
    (problem.full(&sol.x), sol)
}

/// The standard deviation of a calibrated model's predicted tool position
/// (m): the square root of the trace of its 3 x 3 covariance `J C J^T`, at
/// each configuration, from the covariance `cov` of the parameters.
pub fn position_std<R: Robot>(robot: &R, xi: &[f64], cov: &solve::Covariance, configs: &[Vec<f64>]) -> Vec<f64> {
    let prep = robot.prepare(xi);
    let mut cols = vec![[0.0; 6]; xi.len()];
    let k = cov.index.len();
    let mut j = [vec![0.0; k], vec![0.0; k], vec![0.0; k]];
    let c = cov.matrix.as_slice();
    configs
        .iter()
        .map(|q| {
            robot.pose_param_jacobian(&prep, q, &mut cols);
            for (a, ja) in j.iter_mut().enumerate() {
                for (jc, &i) in ja.iter_mut().zip(&cov.index) {
                    *jc = cols[i][a];
                }
            }
            // sum over x, y, z of j^T C j: each column of C is read once
            // for the three rows, in contiguous memory.
            let mut var = 0.0;
            for (r, col) in c.chunks_exact(k).enumerate() {
                let (mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0);
                for (((m, x), y), z) in col.iter().zip(&j[0]).zip(&j[1]).zip(&j[2]) {
                    sx += m * x;
                    sy += m * y;
                    sz += m * z;
                }
                var += j[0][r] * sx + j[1][r] * sy + j[2][r] * sz;
            }
            var.max(0.0).sqrt()
        })
        .collect()
}

/// The predicted position uncertainty over (at most 200, evenly spread of)
/// `configs`: the summary needs no more, and it stays a small part of the
/// run. `cov` covers robot parameters only.
pub fn predict<R: Robot>(robot: &R, xi: &[f64], cov: &solve::Covariance, configs: &[Vec<f64>]) -> Prediction {
    let step = configs.len().div_ceil(200).max(1);
    let sample: Vec<Vec<f64>> = configs.iter().step_by(step).cloned().collect();
    Prediction::of(&position_std(robot, xi, cov, &sample))
}

/// RMS and largest predicted position standard deviation (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// RMS over the configurations.
    pub rms: f64,
    /// Largest.
    pub max: f64,
}

impl Prediction {
    /// Of per-configuration standard deviations.
    pub fn of(std: &[f64]) -> Prediction {
        Prediction {
            rms: (std.iter().map(|v| v * v).sum::<f64>() / std.len().max(1) as f64).sqrt(),
            max: std.iter().cloned().fold(0.0, f64::max),
        }
    }
}

/// How much re-estimated weights differ from those a fit used, as far as
/// the fit is concerned: with the plain loss only the ratio of position to
/// orientation weights moves the estimate (a common factor scales the cost,
/// not its minimum, nor the reported deviations), so one weight never calls
/// for a refit; a robust loss's threshold is in whitened units, so there
/// each weight counts.
pub fn weight_change(used: Sigmas, new: Sigmas, two_weights: bool, plain_loss: bool) -> f64 {
    match (plain_loss, two_weights) {
        (true, false) => 0.0,
        (true, true) => ((new.pos / new.rot) / (used.pos / used.rot)).ln().abs(),
        (false, _) => (new.pos / used.pos).ln().abs().max((new.rot / used.rot).ln().abs()),
    }
}

/// Robust standard deviation: 1.4826 times the median absolute value.
pub fn robust_sigma(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    for x in v.iter_mut() {
        *x = x.abs();
    }
    // The median by selection (linear time), not by sorting.
    let (n, mid) = (v.len(), v.len() / 2);
    let (below, &mut upper, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let med = if n.is_multiple_of(2) {
        let lower = below.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    } else {
        upper
    };
    1.4826 * med
}

/// Per-block noise levels of the residuals at `xi` (SI).
fn estimate_sigmas<R: Robot>(robot: &R, obs: &Observations, xi: &[f64], orientation: bool) -> Sigmas {
    let prep = robot.prepare(xi);
    let mut p = Vec::new();
    let mut o = Vec::new();
    for i in 0..obs.len() {
        let t = robot.pose(&prep, &obs.q[i]);
        let rot = orientation.then(|| &obs.rot[i]);
        let (dt, e, _) = classical::pose_error(&t, &obs.pos[i], rot);
        p.extend(dt);
        o.extend(e);
    }
    Sigmas {
        pos: robust_sigma(&mut p),
        rot: robust_sigma(&mut o),
    }
}

/// The weights estimated at the solution of the linear model at the
/// regressor's point (`parts`) over the parameters `kept`, iterated until
/// they reproduce themselves: solution and residuals for given weights cost
/// one small triangular solve and one pose per observation, where a refit
/// costs linearisations. Given weights (`settings`) stay as given. The fit
/// that follows re-estimates the weights at its end (the linear model is
/// not the robot), so a poor linear model costs a pass, not accuracy.
pub fn settle_weights<R: Robot>(
    robot: &R,
    obs: &Observations,
    parts: &RegressorParts,
    kept: &[usize],
    start: Sigmas,
    settings: &Settings,
    orientation: bool,
) -> Sigmas {
    let mut sigmas = start;
    for _ in 0..10 {
        let (t, _) = parts.first_factor(kept, sigmas);
        let Some(dx) = t.r().solve_upper_triangular(&-t.qtb()) else {
            break;
        };
        let mut xi = parts.xi.clone();
        for (k, &c) in kept.iter().enumerate() {
            xi[c] += dx[k];
        }
        if xi.iter().any(|v| !v.is_finite()) {
            break;
        }
        let new = settings.weights_from(estimate_sigmas(robot, obs, &xi, orientation), orientation, sigmas);
        let change = weight_change(sigmas, new, orientation, true);
        sigmas = new;
        if change < 0.01 {
            break;
        }
    }
    sigmas
}

/// Moves the offset of each dropped parameter from its nominal value onto
/// the kept parameters that absorb it (exact where they act as a sum, first
/// order otherwise; the solve polishes), so that the calibrated robot keeps
/// its unidentifiable parameters at their nominal values.
fn dropped_to_nominal(id: &Identifiability, xi: &mut [f64], nominal: &[f64]) {
    for d in &id.dropped {
        let delta = xi[d.index] - nominal[d.index];
        if let identify::Absorbed::By(list) = &d.absorbed {
            for &(k, c) in list {
                xi[k] += c * delta;
            }
        }
        xi[d.index] = nominal[d.index];
    }
}

/// The shuffled indices of `n` observations cut into `folds` parts.
pub fn folds(n: usize, folds: usize, seed: u64) -> Vec<Vec<usize>> {
    let mut idx: Vec<usize> = (0..n).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    idx.shuffle(&mut rng);
    let k = folds.clamp(1, n.max(1));
    let mut out: Vec<Vec<usize>> = (0..k)
        .map(|f| idx.iter().skip(f).step_by(k).copied().collect())
        .collect();
    for f in &mut out {
        f.sort_unstable();
    }
    out
}

/// Calibrates `robot` on `obs`, keeping the fraction `settings.holdout` of
/// the poses (drawn with `settings.seed`) out of the fit for validation.
pub fn calibrate<R: Robot>(
    robot: &R,
    obs: &Observations,
    settings: &Settings,
) -> Result<Calibration, CalibrationError> {
    let n_test = ((obs.len() as f64) * settings.holdout.clamp(0.0, 0.9)).round() as usize;
    if n_test == 0 {
        return calibrate_split(robot, obs, &(0..obs.len()).collect::<Vec<_>>(), &[], settings);
    }
    let mut idx: Vec<usize> = (0..obs.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed);
    idx.shuffle(&mut rng);
    let (mut test, mut train) = (idx[..n_test].to_vec(), idx[n_test..].to_vec());
    test.sort_unstable();
    train.sort_unstable();
    calibrate_split(robot, obs, &train, &test, settings)
}

/// K-fold cross-validation: each pose is predicted by a model calibrated
/// without it. Returns the errors over all poses.
pub fn cross_validate<R: Robot>(
    robot: &R,
    obs: &Observations,
    settings: &Settings,
    k: usize,
) -> Result<ErrorStats, CalibrationError> {
    let mut dp = Vec::with_capacity(obs.len());
    let mut da = Vec::with_capacity(obs.len());
    for test in folds(obs.len(), k, settings.seed) {
        let train: Vec<usize> = (0..obs.len()).filter(|i| test.binary_search(i).is_err()).collect();
        let cal = calibrate_split(robot, obs, &train, &test, settings)?;
        let (p, a) = pose_errors(robot, &cal.xi, &obs.subset(&test));
        dp.extend(p);
        da.extend(a);
    }
    Ok(stats_of(&dp, &da))
}

/// Calibrates on the observations `train_idx`, validating on `test_idx`.
pub fn calibrate_split<R: Robot>(
    robot: &R,
    obs: &Observations,
    train_idx: &[usize],
    test_idx: &[usize],
    settings: &Settings,
) -> Result<Calibration, CalibrationError> {
    let model = robot.model();
    let orientation = settings.method == Method::Pose;
    if orientation && !obs.has_orientation() {
        return Err(CalibrationError(
            "method pose needs measured orientations (qw,qx,qy,qz)".into(),
        ));
    }
    let names = model.free_names();
    let rows = settings.method.rows();
    let train = obs.subset(train_idx);
    // Too few or identical poses: only where the data could be short of
    // equations is the design rank (random poses) worth computing.
    let mut distinct: Vec<&Vec<f64>> = train.q.iter().collect();
    distinct.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    distinct.dedup();
    let p = names.len();
    let design = (distinct.len() * rows < 3 * p).then(|| design_identifiability(robot, settings.method, 200, 7));
    let design_rank = design.as_ref().map_or(0, |d| d.rank());
    let needed = design_rank / rows + 1;
    if distinct.len() < needed {
        let what = if distinct.len() < train.len() {
            format!(
                "{} poses with only {} distinct configurations",
                train.len(),
                distinct.len()
            )
        } else {
            format!("{} poses", train.len())
        };
        return Err(CalibrationError(format!(
            "too few poses: {what} give {} equations for the {} parameters this robot and method can identify; at least {needed} distinct poses are needed, and three times that is advised",
            distinct.len() * rows,
            design_rank
        )));
    }
    let xi_nominal = model.xi();
    let (xi_initial, start) = classical::initial_xi(robot, &train, &xi_nominal);
    let mut sigmas = Sigmas {
        pos: settings.sigma_pos.unwrap_or(1e-3),
        rot: settings.sigma_rot.unwrap_or(1e-3),
    };
    let estimate = settings.sigma_pos.is_none() || (orientation && settings.sigma_rot.is_none());
    let loss = match settings.loss {
        LossKind::None => Loss::Squared,
        kind => {
            let k = settings
                .loss_threshold
                .unwrap_or(if orientation { 4.100 } else { 3.368 });
            if kind == LossKind::Huber {
                Loss::Huber(k)
            } else {
                Loss::Cauchy(k)
            }
        }
    };
    // Where the weights are estimated, they and the identifiable set with
    // them are settled before the first fit (on the linear model with the
    // plain loss; after a loose first pass with a robust one), the dropped
    // parameters go back to their starting values, and the fit is repeated
    // until the weights estimated at its end agree with those it used.
    let parts = RegressorParts::new(robot, &train, &xi_initial, orientation);
    let analyse = |parts: &RegressorParts, sigmas: Sigmas| {
        identify::analyse(&parts.weighted(sigmas), &names, train.len(), settings.rank_tolerance)
    };
    // Where unidentifiable parameters are held: their nominal values, but
    // for the base its registration (the nominal base is not even in the
    // instrument's frame).
    let reference: Vec<f64> = model
        .free_params()
        .enumerate()
        .map(|(k, p)| {
            if matches!(p.at, ParamRef::Base(_)) {
                xi_initial[k]
            } else {
                xi_nominal[k]
            }
        })
        .collect();
    let mut xi = xi_initial.clone();
    // With the plain loss the weights settle on the linearisation already
    // made (no refit per estimate), and the identifiable set with them; a
    // robust loss reweights the blocks, so there the passes refit. One
    // weight alone (position data) does not move the estimate: nothing to
    // settle.
    let settled = estimate && loss == Loss::Squared;
    let mut identifiability = if settled && orientation {
        // The identifiable set under the starting weights only serves to
        // settle them.
        let first = identify::identifiable_columns(&parts.weighted(sigmas), settings.rank_tolerance);
        sigmas = settle_weights(robot, &train, &parts, &first, sigmas, settings, orientation);
        let id = analyse(&parts, sigmas);
        if id.kept != first {
            // The weights settled over the parameters now kept.
            sigmas = settle_weights(robot, &train, &parts, &id.kept, sigmas, settings, orientation);
        }
        id
    } else {
        analyse(&parts, sigmas)
    };
    dropped_to_nominal(&identifiability, &mut xi, &reference);
    let mut iterations = 0;
    let mut evaluations = 0;
    let mut passes = 0;
    let solution = loop {
        passes += 1;
        // Before the weights are known, a loose fit is enough to estimate them.
        let mut options = settings.solver;
        if estimate && !settled && passes == 1 {
            options.cost_tolerance = options.cost_tolerance.max(1e-2);
        }
        let spec = FitSpec {
            method: settings.method,
            sigmas,
            loss,
            options,
        };
        // The first fit starts where the regressor was linearised.
        let first = (passes == 1 && loss == Loss::Squared && xi == parts.xi)
            .then(|| parts.first_factor(&identifiability.kept, sigmas));
        let (x, sol) = refit_from(robot, &train, &xi, &identifiability.kept, &spec, first);
        iterations += sol.iterations;
        evaluations += sol.evaluations;
        xi = x;
        if !estimate || passes >= 5 || !sol.stop.converged() {
            break sol;
        }
        let new = settings.weights_from(estimate_sigmas(robot, &train, &xi, orientation), orientation, sigmas);
        let change = weight_change(sigmas, new, orientation, loss == Loss::Squared);
        sigmas = new;
        if passes == 1 && !settled {
            let again = analyse(&parts, sigmas);
            if again.kept != identifiability.kept {
                dropped_to_nominal(&again, &mut xi, &reference);
            }
            identifiability = again;
        } else if change < 0.05 {
            // The weights have settled: this fit used them.
            break sol;
        }
    };
    let active = identifiability.kept.clone();
    if xi.iter().any(|v| !v.is_finite()) {
        return Err(CalibrationError(
            "the solve diverged (non-finite parameters); check units and the data".into(),
        ));
    }
    // Uncertainties: s^2 (R^T R)^-1 over the identified parameters.
    let m = train.len() * rows;
    let r = active.len();
    let variance_factor = if m > r {
        2.0 * solution.cost / (m - r) as f64
    } else {
        f64::NAN
    };
    let covariance = solve::Covariance::from_factor(&solution.r, variance_factor, &active);
    let mut correlations = Vec::new();
    if let Some(cov) = &covariance {
        for a in 0..r {
            for b in a + 1..r {
                let c = cov.correlation(a, b);
                if c.abs() > settings.correlation_threshold {
                    correlations.push((active[a], active[b], c));
                }
            }
        }
    }
    let std = solve::standard_deviations(covariance.as_ref(), names.len());
    // Outliers: blocks the robust loss down-weighted.
    let mut outliers = Vec::new();
    if let Some(k) = loss.threshold() {
        let problem = PoseProblem {
            robot,
            obs: &train,
            orientation,
            active: Vec::new(),
            xi: xi.clone(),
            sigmas,
        };
        let mut res = vec![0.0; problem.n_residuals()];
        problem.residuals(&[], &mut res);
        for (i, blk) in res.chunks(rows).enumerate() {
            let norm = blk.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm > k {
                outliers.push(Outlier {
                    index: train_idx[i],
                    line: train.lines[i],
                    norm,
                    weight: solution.weights[i],
                });
            }
        }
    }
    let compare = |o: &Observations| Comparison {
        nominal: error_stats(robot, &xi_nominal, o),
        initial: error_stats(robot, &xi_initial, o),
        calibrated: error_stats(robot, &xi, o),
    };
    let fit = compare(&train);
    let centre = train.pos.iter().sum::<nalgebra::Vector3<f64>>() / train.len() as f64;
    let spread = (train.pos.iter().map(|p| (p - centre).norm_squared()).sum::<f64>() / train.len() as f64).sqrt();
    let implausible = implausible_parameters(model, &xi_nominal, &xi);
    let warning = if !implausible.is_empty() {
        Some(format!(
            "parameters moved far from their nominal values ({}): a robot does not differ that much from its table; check the units of the data against the robot file (mm against m?), the joint order and the readings' units",
            implausible.join("; ")
        ))
    } else {
        None
    };
    let warning = warning.or_else(|| (fit.calibrated.pos_rms > IMPLAUSIBLE_FRACTION * spread).then(|| {
        format!(
            "the calibrated robot is still {:.3e} m RMS from the measurements, {:.0} % of their spread ({:.3e} m): the fit did not reach the data; check the units of the data against the robot file (mm against m?), the joint order and the readings' units",
            fit.calibrated.pos_rms,
            100.0 * fit.calibrated.pos_rms / spread,
            spread
        )
    }));
    let holdout = (!test_idx.is_empty()).then(|| compare(&obs.subset(test_idx)));
    let predicted = covariance.as_ref().map(|c| predict(robot, &xi, c, &train.q));
    Ok(Calibration {
        model: model.with_xi(&xi),
        xi_nominal,
        xi_initial,
        xi,
        names,
        start,
        identifiability,
        std,
        covariance,
        correlations,
        sigmas,
        sigmas_estimated: estimate,
        variance_factor,
        stop: solution.stop,
        iterations,
        evaluations,
        fit,
        holdout,
        predicted,
        outliers,
        settings: settings.clone(),
        warning,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The robust scale is 1.4826 times the median absolute value, for odd
    /// and even counts (the mean of the two middle values), whatever the
    /// order of the input.
    #[test]
    fn robust_sigma_is_the_scaled_median_absolute_value() {
        let mut odd = vec![3.0, -1.0, 7.0, -2.0, 5.0];
        assert_eq!(robust_sigma(&mut odd), 1.4826 * 3.0);
        let mut even = vec![-4.0, 1.0, 10.0, -2.0, 3.0, -8.0];
        assert_eq!(robust_sigma(&mut even), 1.4826 * 3.5);
        let mut many: Vec<f64> = (0..1001).map(|i| ((i * 7919) % 1001) as f64 - 500.0).collect();
        assert_eq!(robust_sigma(&mut many), 1.4826 * 250.0);
        assert_eq!(robust_sigma(&mut []), 0.0);
    }
}
