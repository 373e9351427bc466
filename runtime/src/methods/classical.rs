//! Classical calibration (`docs/methods.md`, classical): measured position, or position
//! and orientation, of the end effector in the instrument's frame.
//!
//! Residual of pose i, whitened by the measurement standard deviations:
//! `[ (t_meas - t) / sigma_p ; e / sigma_o ]` with the world-frame
//! orientation error `e = vee(1/2 (E - E^T))`, `E = R_meas R^T`, i.e.
//! `n sin(theta)` of the rotation from the model to the measurement. With
//! `dR = [w]x R` for a twist column, `de = -1/2 (tr(E) I - E^T) w`.

use crate::model::FrameRef;
use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::SeedableRng;
use rand::seq::SliceRandom;

use crate::calibrate::driver::{Experiment, Finished, Unknowns};
use crate::calibrate::result::stats_of;
use crate::calibrate::{
    Calibration, CalibrationError, Comparison, ErrorStats, IMPLAUSIBLE_FRACTION, LossKind, Outlier, RegressorParts,
    Settings, error_stats, pose_errors, robust_sigma,
};
use crate::data::Observations;
use crate::identify::{self, Identifiability};
use crate::model::ParamRef;
use crate::pose::{Pose, vee};
use crate::robot::Robot;
use crate::solve::{self, BlockVisitor, Loss, Options, Problem};

pub use crate::calibrate::Sigmas;

/// Unwhitened residual `[dt; e]` of a model pose against a measurement.
pub fn pose_error(model: &Pose, pos: &Vector3<f64>, rot: Option<&Matrix3<f64>>) -> ([f64; 3], [f64; 3], Matrix3<f64>) {
    let dt = pos - model.pos;
    match rot {
        Some(rm) => {
            let e = rm * model.rot.transpose();
            let ev = vee(&e);
            let de_dw = -0.5 * (Matrix3::identity() * e.trace() - e.transpose());
            ([dt.x, dt.y, dt.z], [ev.x, ev.y, ev.z], de_dw)
        }
        None => ([dt.x, dt.y, dt.z], [0.0; 3], Matrix3::zeros()),
    }
}

/// A Gaussian prior on one free parameter, `N(mean, sigma^2)`: a
/// pseudo-observation `(x - mean) / sigma` beside the measured rows, so that
/// the fit is the maximum a posteriori estimate (`docs/methods.md`, "Model
/// selection").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prior {
    /// Index of the parameter in xi (free parameters).
    pub param: usize,
    /// Prior mean (SI).
    pub mean: f64,
    /// Prior standard deviation (SI).
    pub sigma: f64,
}

/// The least-squares problem of classical calibration over the parameters
/// `active` (indices into xi); the others keep their values in `xi`. Priors
/// on active parameters add blocks after the observations' (as many rows
/// each, zero-padded).
pub struct ClassicalProblem<'a, R: Robot> {
    /// The robot.
    pub robot: &'a R,
    /// The measurements.
    pub obs: &'a Observations,
    /// Whether orientation rows are used.
    pub orientation: bool,
    /// Indices of the unknowns in xi.
    pub active: Vec<usize>,
    /// The full parameter vector the unknowns are inserted into.
    pub xi: Vec<f64>,
    /// Row weights.
    pub sigmas: Sigmas,
    /// Priors (those on parameters not in `active` are constant and left out).
    pub prior: Vec<Prior>,
}

impl<R: Robot> ClassicalProblem<'_, R> {
    /// The priors on active parameters: (position in `active`, prior).
    fn active_priors(&self) -> impl Iterator<Item = (usize, &Prior)> {
        self.prior
            .iter()
            .filter_map(|p| self.active.iter().position(|&k| k == p.param).map(|c| (c, p)))
    }

    /// Blocks the priors take after the observations'.
    fn prior_blocks(&self) -> usize {
        self.active_priors().count().div_ceil(self.rows())
    }

    /// Residual rows `r` and Jacobian rows `j` of prior block `b` at `x`.
    fn prior_block(&self, b: usize, x: &[f64], r: &mut [f64], j: &mut [f64]) {
        let (rows, n) = (self.rows(), self.active.len());
        r.fill(0.0);
        j.fill(0.0);
        for (row, (c, p)) in self.active_priors().skip(b * rows).take(rows).enumerate() {
            r[row] = (x[c] - p.mean) / p.sigma;
            if !j.is_empty() {
                j[row * n + c] = 1.0 / p.sigma;
            }
        }
    }

    /// The full parameter vector for unknowns `x`.
    pub fn full(&self, x: &[f64]) -> Vec<f64> {
        crate::calibrate::with_unknowns(&self.xi, &self.active, x)
    }

    /// The unknowns' current values.
    pub fn x0(&self) -> Vec<f64> {
        crate::calibrate::unknowns_of(&self.xi, &self.active)
    }

    fn rows(&self) -> usize {
        if self.orientation { 6 } else { 3 }
    }

    /// Residual block `r` (whitened) of observation `i` for `pose`, and
    /// its Jacobian rows (row-major over the active parameters) from the
    /// twist columns `cols`.
    fn block(&self, i: usize, pose: &Pose, cols: Option<&[[f64; 6]]>, r: &mut [f64], j: &mut [f64]) {
        let rot = self.orientation.then(|| &self.obs.rot[i]);
        let (dt, e, de_dw) = pose_error(pose, &self.obs.pos[i], rot);
        let n = self.active.len();
        for k in 0..3 {
            r[k] = dt[k] / self.sigmas.pos;
        }
        if self.orientation {
            for k in 0..3 {
                r[3 + k] = e[k] / self.sigmas.rot;
            }
        }
        let Some(cols) = cols else { return };
        let (sp, so) = (1.0 / self.sigmas.pos, 1.0 / self.sigmas.rot);
        for (c, &k) in self.active.iter().enumerate() {
            let col = &cols[k];
            for a in 0..3 {
                j[a * n + c] = -col[a] * sp;
            }
            if self.orientation {
                let w = Vector3::new(col[3], col[4], col[5]);
                let d = de_dw * w;
                for a in 0..3 {
                    j[(3 + a) * n + c] = d[a] * so;
                }
            }
        }
    }
}

impl<R: Robot> Problem for ClassicalProblem<'_, R> {
    fn n_blocks(&self) -> usize {
        self.obs.len() + self.prior_blocks()
    }
    fn n_unknowns(&self) -> usize {
        self.active.len()
    }
    fn block_rows(&self) -> usize {
        self.rows()
    }
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        let full = self.full(x);
        let b = self.rows();
        let n = self.obs.len();
        let part = |blocks: std::ops::Range<usize>, r: &mut [f64]| {
            let prep = self.robot.prepare(&full);
            for (k, i) in blocks.enumerate() {
                let pose = self.robot.pose(&prep, &self.obs.q[i]);
                self.block(i, &pose, None, &mut r[k * b..(k + 1) * b], &mut []);
            }
        };
        // Large data sets over two threads, as the linearisation; each
        // block is computed alone, so the result does not depend on it.
        if n < crate::solve::PARALLEL_BLOCKS {
            part(0..n, r);
        } else {
            let (a, z) = r[..n * b].split_at_mut(n / 2 * b);
            std::thread::scope(|s| {
                s.spawn(|| part(n / 2..n, z));
                part(0..n / 2, a);
            });
        }
        for (k, rows) in r[n * b..].chunks_mut(b).enumerate() {
            self.prior_block(k, x, rows, &mut []);
        }
    }
    fn robust_block(&self, i: usize) -> bool {
        i < self.obs.len()
    }
    fn linearize(&self, x: &[f64], blocks: std::ops::Range<usize>, visit: &mut BlockVisitor<'_>) {
        let prep = self.robot.prepare(&self.full(x));
        let b = self.rows();
        let mut cols = vec![[0.0; 6]; self.robot.n_params()];
        let mut r = vec![0.0; b];
        let mut j = vec![0.0; b * self.active.len()];
        let n = self.obs.len();
        for i in blocks {
            if i >= n {
                self.prior_block(i - n, x, &mut r, &mut j);
            } else {
                let pose = self.robot.pose_param_jacobian(&prep, &self.obs.q[i], &mut cols);
                self.block(i, &pose, Some(&cols), &mut r, &mut j);
            }
            visit(i, &r, &j);
        }
    }
}

/// The rigid transform T minimising sum |b_i - T a_i|^2 (Kabsch / Umeyama,
/// without scale). `None` when the points do not span a plane.
pub fn register(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> Option<Pose> {
    let n = a.len().min(b.len());
    if n < 3 {
        return None;
    }
    let ca = a.iter().sum::<Vector3<f64>>() / n as f64;
    let cb = b.iter().sum::<Vector3<f64>>() / n as f64;
    let mut h = Matrix3::zeros();
    for i in 0..n {
        h += (a[i] - ca) * (b[i] - cb).transpose();
    }
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let s = svd.singular_values;
    let smax = s.max();
    // Rank below 2: points on a line (or one point), rotation undefined.
    let mut sorted = [s[0], s[1], s[2]];
    sorted.sort_by(|x, y| y.total_cmp(x));
    if smax <= 0.0 || sorted[1] <= 1e-10 * smax {
        return None;
    }
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let rot = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    Some(Pose::from_parts(rot, cb - rot * ca))
}

/// The rotation closest to the mean of `rs` (chordal L2 mean).
pub fn mean_rotation(rs: &[Matrix3<f64>]) -> Matrix3<f64> {
    let sum: Matrix3<f64> = rs.iter().sum();
    let svd = sum.svd(true, true);
    match (svd.u, svd.v_t) {
        (Some(u), Some(vt)) => {
            let d = (u * vt).determinant().signum();
            u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt
        }
        _ => Matrix3::identity(),
    }
}

/// The tool frame is re-registered only when it is off by more than this
/// angle (rad) ...
pub const TOOL_REGISTRATION_ANGLE: f64 = 0.035;
/// ... or this distance (m).
pub const TOOL_REGISTRATION_DISTANCE: f64 = 0.02;

/// What the starting-point step did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Start {
    /// The base frame was registered on the measured positions.
    pub base_registered: bool,
    /// The tool frame was set from the mean orientation offset.
    pub tool_registered: bool,
    /// Notes for the report.
    pub notes: Vec<String>,
}

/// A starting point for `xi` from the measurements: the base frame by rigid
/// registration of the model's positions onto the measured ones, and with
/// orientations also the tool frame from the mean pose offset (where it is
/// off by more than 2 degrees or 20 mm); twice, since each moves the other
/// (four times where a tool is registered).
/// Frames with fixed parameters are left alone.
pub fn initial_xi<R: Robot>(robot: &R, obs: &Observations, xi: &[f64]) -> (Vec<f64>, Start) {
    let mut xi = xi.to_vec();
    let mut start = Start::default();
    let model = robot.model();
    let base = crate::frames::free_indices(model, FrameRef::Base);
    let tool = crate::frames::free_indices(model, FrameRef::Tool).filter(|_| obs.has_orientation());
    let tool_point = crate::frames::free_indices(model, FrameRef::Tool);
    if base.is_none() {
        start
            .notes
            .push("some base parameters are fixed: the base frame is not registered".into());
    }
    let get = |xi: &[f64], which: FrameRef, idx: &[usize; 6]| crate::frames::pose_in(model, which, idx, xi);
    let set = |xi: &mut Vec<f64>, which: FrameRef, idx: &[usize; 6], p: &Pose| {
        crate::frames::write_in(model, which, idx, p, xi)
    };
    // Twice (each registration moves the other); with a tool to find, four
    // times: the alternation converges linearly (a tool 0.15 m / 50 degrees
    // off left 14.8 mm RMS after two rounds with orientations, 6.6 mm after
    // two refining ones, 4.82 mm after three, 4.815 mm after four and
    // after twenty).
    let rounds = if tool_point.is_some() && !obs.has_orientation() {
        4
    } else {
        2
    };
    for round in 0..4 {
        if round >= rounds && !(tool.is_some() && start.tool_registered) {
            break;
        }
        if let Some(bi) = base {
            let prep = robot.prepare(&xi);
            let model: Vec<Vector3<f64>> = obs.q.iter().map(|q| robot.pose(&prep, q).pos).collect();
            match register(&model, &obs.pos) {
                Some(t) => {
                    let b = t.compose(&get(&xi, FrameRef::Base, &bi));
                    set(&mut xi, FrameRef::Base, &bi, &b);
                    start.base_registered = true;
                }
                None => {
                    start
                        .notes
                        .push("the measured positions do not span a plane: no base registration".into());
                    break;
                }
            }
        }
        if let (Some(ti), false) = (tool_point, obs.has_orientation()) {
            // Positions only: the tool point's offset in the flange frame
            // that best explains what the registered base leaves,
            // mean(R_i^T (p_meas - p_i)) (least squares: the R_i are
            // orthogonal). A marker placed at an unknown offset (written as
            // zero in the robot file) would otherwise leave the start, and
            // the "nominal, registered" line, that far off.
            let prep = robot.prepare(&xi);
            let mut delta = Vector3::zeros();
            for i in 0..obs.len() {
                let m = robot.pose(&prep, &obs.q[i]);
                delta += m.rot.transpose() * (obs.pos[i] - m.pos);
            }
            let delta = delta / obs.len() as f64;
            // Once moved, refined in every round (the base moves with it).
            if delta.norm() > TOOL_REGISTRATION_DISTANCE || start.tool_registered {
                let t = get(&xi, FrameRef::Tool, &ti).compose(&Pose::from_parts(Matrix3::identity(), delta));
                set(&mut xi, FrameRef::Tool, &ti, &t);
                start.tool_registered = true;
            }
        }
        if let Some(ti) = tool {
            let prep = robot.prepare(&xi);
            let mut rots = Vec::with_capacity(obs.len());
            let mut trans = Vector3::zeros();
            for i in 0..obs.len() {
                let m = robot.pose(&prep, &obs.q[i]);
                let meas = Pose::from_parts(obs.rot[i], obs.pos[i]);
                let d = m.inverse().compose(&meas);
                rots.push(d.rot);
                trans += d.pos;
            }
            let delta = Pose::from_parts(mean_rotation(&rots), trans / obs.len() as f64);
            // A small offset is left to the solver: rewriting a nearly
            // identical tool as a new six-tuple would split its rotation
            // arbitrarily between gamma and theta where alpha is near zero.
            // Once moved, refined in every round (the base moves with it).
            if crate::pose::rotation_angle(&delta.rot) > TOOL_REGISTRATION_ANGLE
                || delta.pos.norm() > TOOL_REGISTRATION_DISTANCE
                || start.tool_registered
            {
                let t = get(&xi, FrameRef::Tool, &ti).compose(&delta);
                set(&mut xi, FrameRef::Tool, &ti, &t);
                start.tool_registered = true;
            }
        }
        if base.is_none() && tool_point.is_none() {
            break;
        }
    }
    (xi, start)
}

impl RegressorParts {
    /// The classical regressor of `obs` at `xi`, linearised once (unit
    /// weights).
    pub fn new<R: Robot>(robot: &R, obs: &Observations, xi: &[f64], orientation: bool) -> RegressorParts {
        let problem = ClassicalProblem {
            robot,
            obs,
            orientation,
            active: (0..xi.len()).collect(),
            xi: xi.to_vec(),
            sigmas: Sigmas { pos: 1.0, rot: 1.0 },
            prior: Vec::new(),
        };
        RegressorParts::of(&problem, xi, orientation)
    }
}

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

/// A design before any data exist: the nominal robot's exact measurements
/// at `n` random configurations within the joint limits (seeded).
pub fn design<R: Robot>(robot: &R, orientation: bool, n: usize, seed: u64) -> Observations {
    let model = robot.model();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let configs = crate::plan::random_configurations(model, n, &mut rng);
    Observations::exact(robot, &model.xi(), &configs, orientation)
}

/// Identifiability before any data exist: `n` random configurations within
/// the joint limits at the nominal parameters (seeded).
pub fn design_identifiability<R: Robot>(robot: &R, orientation: bool, n: usize, seed: u64) -> Identifiability {
    let model = robot.model();
    let xi = model.xi();
    let obs = design(robot, orientation, n, seed);
    let w = regressor(robot, &obs, &xi, orientation, crate::defaults::ANALYSIS_WEIGHTS);
    let typical = identify::robot_typical_errors(model);
    identify::analyse(&w, &model.free_names(), &typical, n, 1e-8)
}

/// How to weigh and solve a fit.
#[derive(Clone, Copy, Debug)]
pub struct FitSpec {
    /// Whether orientations were measured.
    pub orientation: bool,
    /// Row weights.
    pub sigmas: Sigmas,
    /// Robust loss.
    pub loss: Loss,
    /// Solver options.
    pub options: Options,
}

/// Fits the parameters `active` from the full vector `xi` (the others held)
/// with fixed weights: one pass of [`calibrate`], also used to compare two
/// data sets on the same identifiable parameters.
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
    let problem = ClassicalProblem {
        robot,
        obs,
        orientation: spec.orientation,
        active: active.to_vec(),
        xi: xi.to_vec(),
        sigmas: spec.sigmas,
        prior: Vec::new(),
    };
    let sol = solve::levenberg_marquardt_from(&problem, &problem.x0(), spec.loss, &spec.options, first);
    (problem.full(&sol.x), sol)
}

/// Per-block noise levels of the residuals at `xi` (SI).
pub fn estimate_sigmas<R: Robot>(robot: &R, obs: &Observations, xi: &[f64], orientation: bool) -> Sigmas {
    let prep = robot.prepare(xi);
    let mut p = Vec::new();
    let mut o = Vec::new();
    for i in 0..obs.len() {
        let t = robot.pose(&prep, &obs.q[i]);
        let rot = orientation.then(|| &obs.rot[i]);
        let (dt, e, _) = pose_error(&t, &obs.pos[i], rot);
        p.extend(dt);
        o.extend(e);
    }
    Sigmas {
        pos: robust_sigma(&mut p),
        rot: robust_sigma(&mut o),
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

/// The options of the classical methods.
#[derive(Clone, Debug, PartialEq)]
pub struct Classical {
    /// Whether orientations were measured (method pose) or positions only.
    pub orientation: bool,
    /// Robust loss.
    pub loss: LossKind,
    /// Threshold of the robust loss on the whitened block norm; default the
    /// 99 % quantile of its norm (chi with 3 or 6 degrees of freedom).
    pub loss_threshold: Option<f64>,
    /// Fraction of the poses kept out of the fit for validation.
    pub holdout: f64,
    /// Seed of the held-out split and of the cross-validation folds.
    pub seed: u64,
    /// Gaussian priors on free parameters (maximum a posteriori fit); empty
    /// for plain least squares.
    pub prior: Vec<Prior>,
    /// The solver's first iterate (xi), where not the registered nominal:
    /// an earlier fit of the same data. The identifiability analysis, the
    /// weights and the report still start from the registered nominal. A
    /// vector of the wrong length is ignored.
    pub start: Option<Vec<f64>>,
}

impl Classical {
    /// Position and orientation measured (method pose), plain least squares.
    pub fn pose() -> Classical {
        Classical {
            orientation: true,
            loss: LossKind::None,
            loss_threshold: None,
            holdout: 0.0,
            seed: 1,
            prior: Vec::new(),
            start: None,
        }
    }

    /// Positions measured only (method position).
    pub fn position() -> Classical {
        Classical {
            orientation: false,
            ..Classical::pose()
        }
    }

    /// Rows per pose.
    pub fn rows(&self) -> usize {
        if self.orientation { 6 } else { 3 }
    }

    /// The solver's loss.
    pub fn solver_loss(&self) -> Loss {
        let k = self
            .loss_threshold
            .unwrap_or(if self.orientation { 4.100 } else { 3.368 });
        match self.loss {
            LossKind::None => Loss::Squared,
            LossKind::Huber => Loss::Huber(k),
            LossKind::Cauchy => Loss::Cauchy(k),
        }
    }
}

/// What a classical calibration reports besides the common result.
#[derive(Clone, Debug)]
pub struct ClassicalFit {
    /// The options used.
    pub options: Classical,
    /// What the starting-point registration did.
    pub registration: Start,
    /// Errors on the fitted poses (nominal, registered, calibrated).
    pub fit: Comparison,
    /// Errors on the held-out poses, if any were kept out.
    pub holdout: Option<Comparison>,
    /// Down-weighted observations.
    pub outliers: Vec<Outlier>,
}

impl crate::calibrate::Calibration<ClassicalFit> {
    /// The lack-of-fit test against the stated noise and the error to expect
    /// on new poses; `None` without redundancy.
    pub fn lack_of_fit(&self) -> Option<crate::calibrate::LackOfFit> {
        let rows = if self.extra.options.orientation { 6 } else { 3 };
        let m = self.extra.fit.calibrated.n * rows;
        crate::calibrate::LackOfFit::new(
            self.variance_factor,
            m.saturating_sub(self.identified.len()),
            self.weights.pos,
            self.weights_estimated,
            self.predicted,
        )
    }
}

/// A classical calibration as the driver sees it: the fitted poses, their
/// registered start, and the poses held out.
struct ClassicalExperiment<'a, R: Robot> {
    robot: &'a R,
    options: &'a Classical,
    train: Observations,
    train_idx: &'a [usize],
    test: Option<Observations>,
    start: Vec<f64>,
    registration: Start,
}

impl<R: Robot> Experiment for ClassicalExperiment<'_, R> {
    type Robot = R;
    type Problem<'b>
        = ClassicalProblem<'b, R>
    where
        Self: 'b;
    type Extra = ClassicalFit;

    fn robot(&self) -> &R {
        self.robot
    }

    fn unknowns(&self, _settings: &Settings) -> Result<Unknowns, CalibrationError> {
        let model = self.robot.model();
        // Where unidentifiable parameters are held: their nominal values, but
        // for the base its registration (the nominal base is not even in the
        // instrument's frame).
        let reference = model
            .free_params()
            .enumerate()
            .map(|(k, p)| {
                if matches!(p.at, ParamRef::Base(_)) {
                    self.start[k]
                } else {
                    p.nominal
                }
            })
            .collect();
        Ok(Unknowns {
            names: model.free_names(),
            units: model.free_params().map(|p| p.unit()).collect(),
            p: self.start.len(),
            start: self.start.clone(),
            reference,
            candidates: (0..self.start.len()).collect(),
            observations: self.train.len(),
            notes: Vec::new(),
        })
    }

    fn problem(&self, active: Vec<usize>, full: Vec<f64>, weights: Sigmas) -> ClassicalProblem<'_, R> {
        ClassicalProblem {
            robot: self.robot,
            obs: &self.train,
            orientation: self.options.orientation,
            active,
            xi: full,
            sigmas: weights,
            prior: self.options.prior.clone(),
        }
    }

    fn has_orientation(&self) -> bool {
        self.options.orientation
    }

    fn loss(&self) -> Loss {
        self.options.solver_loss()
    }

    fn solver_start(&self) -> Option<&[f64]> {
        self.options.start.as_deref().filter(|x| x.len() == self.start.len())
    }

    fn linear_model_is_the_problem(&self) -> bool {
        // The regressor is the observations' alone: what they identify, not
        // what a prior makes determined (a gear the data do not see would
        // be fitted to next to nothing); the fit's own first factor has the
        // prior's rows.
        self.options.prior.is_empty()
    }

    fn linear_model(&self, u: &Unknowns) -> Option<RegressorParts> {
        Some(RegressorParts::new(
            self.robot,
            &self.train,
            &u.start,
            self.options.orientation,
        ))
    }

    fn estimate_weights(&self, full: &[f64]) -> Sigmas {
        estimate_sigmas(self.robot, &self.train, full, self.options.orientation)
    }

    fn check_equations(&self, _equations: usize, _identifiable: usize) -> Result<(), CalibrationError> {
        // Checked against the design before the registration.
        Ok(())
    }

    fn implausible_advice(&self) -> &'static str {
        ": a robot does not differ that much from its table; check the joint order and the data, or hold what the data cannot fix (`fixed: [gear]`)"
    }

    fn prediction_configs(&self) -> Option<&[Vec<f64>]> {
        Some(&self.train.q)
    }

    fn finish(&self, f: &Finished<'_>) -> (ClassicalFit, Option<String>, Vec<String>) {
        let robot = self.robot;
        let xi = f.estimate;
        let nominal = robot.model().xi();
        // Outliers: blocks the robust loss down-weighted.
        let mut outliers = Vec::new();
        if let Some(k) = self.options.solver_loss().threshold() {
            let problem = self.problem(Vec::new(), xi.to_vec(), f.weights);
            let mut res = vec![0.0; problem.n_residuals()];
            problem.residuals(&[], &mut res);
            for (i, blk) in res.chunks(self.options.rows()).take(self.train.len()).enumerate() {
                let norm = blk.iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm > k {
                    outliers.push(Outlier {
                        index: self.train_idx[i],
                        line: self.train.lines[i],
                        norm,
                        weight: f.solution.weights[i],
                    });
                }
            }
        }
        let compare = |o: &Observations| Comparison {
            nominal: error_stats(robot, &nominal, o),
            initial: error_stats(robot, &self.start, o),
            calibrated: error_stats(robot, xi, o),
        };
        let fit = compare(&self.train);
        let train = &self.train;
        let centre = train.pos.iter().sum::<nalgebra::Vector3<f64>>() / train.len() as f64;
        let spread = (train.pos.iter().map(|p| (p - centre).norm_squared()).sum::<f64>() / train.len() as f64).sqrt();
        // The measured positions against the nominal robot's at the same
        // configurations: a spread a thousand times larger is a unit
        // mistake, whatever the fit made of it.
        let reach = {
            let prep = robot.prepare(&nominal);
            let at: Vec<_> = train.q.iter().map(|q| robot.pose(&prep, q).pos).collect();
            let c = at.iter().sum::<nalgebra::Vector3<f64>>() / at.len() as f64;
            (at.iter().map(|p| (p - c).norm_squared()).sum::<f64>() / at.len() as f64).sqrt()
        };
        // Only a factor near 1000 counts (a nominal tool point on the axes
        // sees no spread at all, a wrong tool length a factor near 1).
        let ratio = spread / reach;
        let units = (reach > 1e-3 && (100.0..1e4).contains(&ratio.max(1.0 / ratio))).then(|| {
            format!(
                "the measured positions spread {:.3e} m, {:.3} times as far as the nominal robot's at the same configurations ({:.3e} m): check the units of the data against the robot file (a factor near 1000 is mm against m)",
                spread, ratio, reach
            )
        });
        let missed = (fit.calibrated.pos_rms > IMPLAUSIBLE_FRACTION * spread).then(|| {
            format!(
                "the calibrated robot is still {:.3e} m RMS from the measurements, {:.0} % of their spread ({:.3e} m): the fit did not reach the data; check the joint order and the readings' units",
                fit.calibrated.pos_rms,
                100.0 * fit.calibrated.pos_rms / spread,
                spread
            )
        });
        let warning = match (units, missed) {
            (Some(u), Some(m)) => Some(format!("{u}; {m}")),
            (u, m) => u.or(m),
        };
        let holdout = self.test.as_ref().map(compare);
        (
            ClassicalFit {
                options: self.options.clone(),
                registration: self.registration.clone(),
                fit,
                holdout,
                outliers,
            },
            warning,
            Vec::new(),
        )
    }
}

/// Calibrates `robot` on `obs`, keeping the fraction `options.holdout` of
/// the poses (drawn with `options.seed`) out of the fit for validation.
pub fn calibrate<R: Robot>(
    robot: &R,
    obs: &Observations,
    options: &Classical,
    settings: &Settings,
) -> Result<Calibration<ClassicalFit>, CalibrationError> {
    let n_test = ((obs.len() as f64) * options.holdout.clamp(0.0, 0.9)).round() as usize;
    if n_test == 0 {
        return calibrate_split(robot, obs, &(0..obs.len()).collect::<Vec<_>>(), &[], options, settings);
    }
    let mut idx: Vec<usize> = (0..obs.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(options.seed);
    idx.shuffle(&mut rng);
    let (mut test, mut train) = (idx[..n_test].to_vec(), idx[n_test..].to_vec());
    test.sort_unstable();
    train.sort_unstable();
    calibrate_split(robot, obs, &train, &test, options, settings)
}

/// K-fold cross-validation: each pose is predicted by a model calibrated
/// without it. Returns the errors over all poses.
pub fn cross_validate<R: Robot>(
    robot: &R,
    obs: &Observations,
    options: &Classical,
    settings: &Settings,
    k: usize,
) -> Result<ErrorStats, CalibrationError> {
    let mut dp = Vec::with_capacity(obs.len());
    let mut da = Vec::with_capacity(obs.len());
    for test in folds(obs.len(), k, options.seed) {
        let train: Vec<usize> = (0..obs.len()).filter(|i| test.binary_search(i).is_err()).collect();
        let cal = calibrate_split(robot, obs, &train, &test, options, settings)?;
        let (p, a) = pose_errors(robot, cal.xi(), &obs.subset(&test));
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
    options: &Classical,
    settings: &Settings,
) -> Result<Calibration<ClassicalFit>, CalibrationError> {
    let model = robot.model();
    let orientation = options.orientation;
    if orientation && !obs.has_orientation() {
        return Err(CalibrationError::MissingOrientation);
    }
    let rows = options.rows();
    let train = obs.subset(train_idx);
    // Too few or identical poses: only where the data could be short of
    // equations is the design rank (random poses) worth computing.
    let mut distinct: Vec<&Vec<f64>> = train.q.iter().collect();
    distinct.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    distinct.dedup();
    let p = model.n_free();
    let design = (distinct.len() * rows < 3 * p).then(|| design_identifiability(robot, orientation, 200, 7));
    let design_rank = design.as_ref().map_or(0, |d| d.rank());
    let needed = design_rank / rows + 1;
    if distinct.len() < needed {
        return Err(CalibrationError::TooFewPoses {
            poses: train.len(),
            distinct: distinct.len(),
            equations: distinct.len() * rows,
            identifiable: design_rank,
            needed,
        });
    }
    let (start, registration) = initial_xi(robot, &train, &model.xi());
    let test = (!test_idx.is_empty()).then(|| obs.subset(test_idx));
    let poses = ClassicalExperiment {
        robot,
        options,
        train,
        train_idx,
        test,
        start,
        registration,
    };
    crate::calibrate::calibrate(&poses, settings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registration_recovers_a_rigid_transform() {
        let t = Pose::khalil(0.3, 1.0, -0.7, 2.0, 0.4, -0.5);
        let a: Vec<Vector3<f64>> = (0..10)
            .map(|i| Vector3::new((i as f64).sin(), (i as f64 * 0.7).cos(), i as f64 * 0.1))
            .collect();
        let b: Vec<Vector3<f64>> = a.iter().map(|p| t.transform_point(p)).collect();
        let r = register(&a, &b).unwrap();
        assert!((r.rot - t.rot).norm() < 1e-12 && (r.pos - t.pos).norm() < 1e-12);
        let line: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(register(&line, &line).is_none());
    }

    #[test]
    fn orientation_error_derivative() {
        // e(R) for R = exp(h w) R0 against central differences.
        let rm = Pose::khalil(0.1, 0.0, 0.4, 0.0, -0.3, 0.0).rot;
        let r0 = Pose::khalil(0.5, 0.0, -0.2, 0.0, 0.9, 0.0).rot;
        let p = Vector3::zeros();
        let (_, _, m) = pose_error(&Pose::from_parts(r0, p), &p, Some(&rm));
        for axis in 0..3 {
            let mut w = Vector3::zeros();
            w[axis] = 1.0;
            let h = 1e-6;
            let plus = Pose::from_parts(crate::pose::exp_so3(&(w * h)) * r0, p);
            let minus = Pose::from_parts(crate::pose::exp_so3(&(-w * h)) * r0, p);
            let (_, ep, _) = pose_error(&plus, &p, Some(&rm));
            let (_, em, _) = pose_error(&minus, &p, Some(&rm));
            let fd = Vector3::new(ep[0] - em[0], ep[1] - em[1], ep[2] - em[2]) / (2.0 * h);
            assert!((fd - m * w).norm() < 1e-8, "axis {axis}: {fd} vs {}", m * w);
        }
    }
}
