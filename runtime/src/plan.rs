//! Planning an experiment: configurations to measure before any data
//! exist, drawn within the joint limits. The identifiability of a method
//! on such a design (`calibrate::design_identifiability`) and the accuracy
//! to expect from it (`calibrate::RegressorParts::expected_accuracy`) are
//! computed on them; the simulator (`etalon-sim`) measures them. The
//! grouped methods' random designs (balls, planes, one pose reached
//! several ways) are drawn in [`draw`].

use rand::Rng;

use crate::model::Model;

mod contacts;
pub mod draw;
mod exchange;
mod vision;
pub use contacts::{Site, plan_contacts};
pub use vision::{MAX_VIEW_ANGLE, plan_vision};

/// `n` readings drawn uniformly within the joint limits (SI).
pub fn random_configurations(model: &Model, n: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    let limits = model.reading_limits();
    (0..n).map(|_| draw_within(&limits, rng)).collect()
}

/// `n` readings drawn uniformly within the joint limits less `margin` (rad;
/// none for a prismatic joint), the configurations a plan with that margin
/// is drawn from: what it is fairly compared with.
///
/// ```
/// use rand::SeedableRng;
/// let yaml = "name: arm\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-1, 1] }\n  - { sigma: 1, alpha: 0, d: 0, theta: 0, r: 0, limits: [0, 0.2] }\n";
/// let model = etalon::Model::from_yaml_str(yaml, "arm.yaml").unwrap();
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let q = etalon::plan::random_within_margin(&model, 0.1, 100, &mut rng).unwrap();
/// // The revolute joint keeps 0.1 rad from its limits, the prismatic one its travel.
/// assert!(q.iter().all(|c| (-0.9..=0.9).contains(&c[0]) && (0.0..=0.2).contains(&c[1])));
/// assert!(q.iter().any(|c| c[1] < 0.02) && q.iter().any(|c| c[1] > 0.18));
/// assert!(etalon::plan::random_within_margin(&model, 1.5, 1, &mut rng).is_err());
/// ```
pub fn random_within_margin(
    model: &Model,
    margin: f64,
    n: usize,
    rng: &mut impl Rng,
) -> Result<Vec<Vec<f64>>, PlanError> {
    let limits = margin_limits(model, margin)?;
    Ok((0..n).map(|_| draw_within(&limits, rng)).collect())
}

/// What a plan optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Criterion {
    /// The mean predicted position variance of the calibrated tool point
    /// over held-out configurations (the accuracy the user cares about).
    Accuracy,
    /// D-optimality: log det of the information on the identifiable parameters.
    D,
    /// Borm and Menq's O1, the geometric mean of the singular values of the
    /// column-scaled regressor: `log det M - sum_c log M_cc`, how
    /// independent the parameters' effects are, whatever their size.
    O1,
}

impl Criterion {
    /// Name on the command line (`--criterion accuracy`).
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Accuracy => "accuracy",
            Criterion::D => "d",
            Criterion::O1 => "o1",
        }
    }
}

/// The gain in O1's objective of adding a block whose columns have squared
/// norms `b2` to information with diagonal `diag`, given `log det(I + B
/// M^-1 B^T)`.
fn o1_gain(log_det: f64, b2: impl Iterator<Item = f64>, diag: impl Iterator<Item = f64>) -> f64 {
    log_det - b2.zip(diag).map(|(b, m)| (b / m).ln_1p()).sum::<f64>()
}

/// O1's objective (to minimise) at information `m`.
fn o1_objective(m: &nalgebra::DMatrix<f64>) -> f64 {
    let log_det = m.clone().cholesky().map_or(f64::NEG_INFINITY, |c| c.ln_determinant());
    -(log_det - m.diagonal().iter().map(|v| v.ln()).sum::<f64>())
}

/// Settings of [`plan`].
#[derive(Clone, Copy, Debug)]
pub struct PlanOptions {
    /// Random candidate configurations to choose from.
    pub candidates: usize,
    /// Distance kept from every joint limit (rad for revolute joints, m for
    /// prismatic ones).
    pub margin: f64,
    /// Whether the instrument measures orientation too (method pose).
    pub orientation: bool,
    /// Measurement noise (m, rad per component).
    pub noise: crate::calibrate::Sigmas,
    /// The criterion.
    pub criterion: Criterion,
    /// Seed of the candidates, the held-out configurations and the random
    /// comparison.
    pub seed: u64,
    /// Where the tool point must be, in the robot's world frame (m):
    /// `[xmin, xmax, ymin, ymax, zmin, zmax]`; the candidates and the
    /// configurations the accuracy is predicted over are drawn inside it.
    pub workspace: Option<[f64; 6]>,
    /// Where the instrument sees the tool point from (a laser tracker's
    /// line of sight to its reflector); the candidates and the
    /// configurations the accuracy is predicted over are drawn within it.
    pub sight: Option<Sight>,
    /// Whether the chosen configurations are then moved off the
    /// candidates, a joint at a time, where that improves the criterion
    /// (position, pose and vision plans).
    pub refine: bool,
    /// Whether to compute [`Plan::bound`] (an approximate design problem
    /// over all candidates: seconds).
    pub bound: bool,
}

impl Default for PlanOptions {
    /// What `etalon plan` uses unless told otherwise: 2000 candidates, 5
    /// degrees from the limits, positions only with 0.05 mm noise (0.01
    /// degree), the accuracy criterion, seed 1, no box, no line of sight.
    fn default() -> Self {
        PlanOptions {
            candidates: 2000,
            margin: crate::defaults::PLAN_MARGIN_DEG.to_radians(),
            orientation: false,
            noise: crate::defaults::tracker_noise(),
            criterion: Criterion::Accuracy,
            seed: 1,
            workspace: None,
            sight: None,
            refine: true,
            bound: false,
        }
    }
}

/// The instrument's line of sight: the tool point within `range` of
/// `position`, and the tool's z axis (a reflector's axis) within `cone` of
/// the direction to the instrument.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sight {
    /// The instrument, in the robot's world frame (m).
    pub position: nalgebra::Vector3<f64>,
    /// The farthest it measures (m).
    pub range: f64,
    /// The largest angle (rad) between the tool's z axis and the line to
    /// the instrument; `None`: any orientation.
    pub cone: Option<f64>,
}

impl Sight {
    /// Whether the instrument sees the tool at `pose`.
    pub fn sees(&self, pose: &crate::Pose) -> bool {
        let to = self.position - pose.pos;
        let d = to.norm();
        d <= self.range
            && self
                .cone
                .is_none_or(|c| d > 0.0 && (pose.rot.column(2).dot(&to) / d).clamp(-1.0, 1.0).acos() <= c)
    }
}

/// A planned experiment.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The configurations to measure, in order (SI readings).
    pub configs: Vec<Vec<f64>>,
    /// Names of the parameters the candidates can identify.
    pub identifiable: Vec<String>,
    /// Predicted RMS position uncertainty of the calibrated tool point
    /// (1 sigma, m) after the first 1, 2, ... planned configurations.
    pub planned: Vec<f64>,
    /// The same for random configurations (the candidates in random order),
    /// up to three times as many, for comparison.
    pub random: Vec<f64>,
    /// The site (ball or plane label) of each planned configuration; empty
    /// for the classical methods.
    pub labels: Vec<String>,
    /// The fewest of the planned configurations, in order, whose
    /// information determines every identifiable unknown (`None`: not even
    /// all of them; contact plans do not say).
    pub determined: Option<usize>,
    /// With `PlanOptions::bound`: no n of the candidates predict less than
    /// this RMS uncertainty (m), the optimum of the approximate design
    /// problem, a measure of how close the plan came (the refined plan may
    /// pass it, off the candidates).
    pub bound: Option<f64>,
    /// How many candidates it chose from (fewer than asked where a box, a
    /// line of sight or the target's visibility left fewer within the
    /// tries).
    pub candidates: usize,
}

/// Why a plan cannot be made.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanError(pub String);

impl std::fmt::Display for PlanError {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for PlanError {}

/// The readings' limits less `margin` (rad; none for a prismatic joint).
fn margin_limits(model: &Model, margin: f64) -> Result<Vec<(f64, f64)>, PlanError> {
    let limits: Vec<(f64, f64)> = model
        .moving_joints()
        .iter()
        .zip(model.reading_limits())
        .map(|(&j, (lo, hi))| {
            let m = if model.joints[j].sigma == crate::model::Sigma::Prismatic {
                0.0
            } else {
                margin
            };
            (lo + m, hi - m)
        })
        .collect();
    if let Some(k) = limits.iter().position(|(lo, hi)| hi < lo) {
        return Err(PlanError(format!(
            "joint {} has less range than twice the margin",
            model.moving_joints()[k] + 1
        )));
    }
    Ok(limits)
}

/// Readings drawn uniformly within `limits`.
fn draw_within(limits: &[(f64, f64)], rng: &mut impl Rng) -> Vec<f64> {
    limits
        .iter()
        .map(|&(lo, hi)| if hi > lo { rng.random_range(lo..=hi) } else { lo })
        .collect()
}

/// `A`, the mean of `J_pos^T J_pos` of the tool point over the held-out
/// configurations `held`, so that `tr(M^-1 A)` is their mean predicted
/// position variance; unknown `c` (of `width`) is the robot's parameter
/// `param(c)`, or moves no tool point (`None`: a camera's, a target's).
fn held_out_information<R: crate::robot::Robot>(
    robot: &R,
    prep: &R::Prepared,
    held: &[Vec<f64>],
    param: &dyn Fn(usize) -> Option<usize>,
    width: usize,
) -> nalgebra::DMatrix<f64> {
    let mut cols = vec![[0.0; 6]; robot.n_params()];
    let mut a = nalgebra::DMatrix::zeros(width, width);
    for q in held {
        robot.pose_param_jacobian(prep, q, &mut cols);
        let j = nalgebra::DMatrix::from_fn(3, width, |r, c| param(c).map_or(0.0, |x| cols[x][r]));
        a += j.transpose() * &j;
    }
    a /= held.len() as f64;
    a
}

/// The unknowns the candidates' blocks (all of one row count) identify
/// together (of a dependent group those a calibration keeps, of typical
/// errors `typical`), and the blocks restricted to them.
fn identifiable_blocks(
    blocks: &[nalgebra::DMatrix<f64>],
    typical: &[f64],
) -> Result<(Vec<usize>, Vec<nalgebra::DMatrix<f64>>), PlanError> {
    let (k, width) = blocks.first().map_or((0, 0), |b| b.shape());
    let mut stacked = nalgebra::DMatrix::zeros(blocks.len() * k, width);
    for (i, b) in blocks.iter().enumerate() {
        stacked.view_mut((i * k, 0), (k, width)).copy_from(b);
    }
    let kept = crate::identify::identifiable_columns(&stacked, typical, 1e-8);
    if kept.is_empty() {
        return Err(PlanError("the candidates identify no parameter".into()));
    }
    let restricted = blocks
        .iter()
        .map(|b| nalgebra::DMatrix::from_fn(b.nrows(), kept.len(), |r, c| b[(r, kept[c])]))
        .collect();
    Ok((kept, restricted))
}

/// Whether readings `q` are within `limits`.
fn within(limits: &[(f64, f64)], q: &[f64]) -> bool {
    q.iter().zip(limits).all(|(v, (lo, hi))| lo <= v && v <= hi)
}

/// Whether the tool point at `q` is inside the workspace box and the
/// instrument's sight, where `opts` give them.
fn admissible<R: crate::robot::Robot>(robot: &R, prep: &R::Prepared, opts: &PlanOptions, q: &[f64]) -> bool {
    let pose = || robot.pose(prep, q);
    opts.workspace.is_none_or(|b| {
        let t = pose().pos;
        (0..3).all(|i| b[2 * i] <= t[i] && t[i] <= b[2 * i + 1])
    }) && opts.sight.is_none_or(|s| s.sees(&pose()))
}

/// `count` readings drawn within `limits`, inside the workspace box and
/// the instrument's sight where `opts` give them (drawn until enough are,
/// within a budget of tries: an error where none is).
fn draw_restricted<R: crate::robot::Robot>(
    robot: &R,
    prep: &R::Prepared,
    limits: &[(f64, f64)],
    opts: &PlanOptions,
    count: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Result<Vec<Vec<f64>>, PlanError> {
    let inside = |q: &[f64]| admissible(robot, prep, opts, q);
    let restricted = opts.workspace.is_some() || opts.sight.is_some();
    let budget = if restricted { 200 * count } else { count };
    let mut out = Vec::with_capacity(count);
    for _ in 0..budget {
        let q = draw_within(limits, rng);
        if inside(&q) {
            out.push(q);
            if out.len() == count {
                break;
            }
        }
    }
    if !out.is_empty() || !restricted {
        return Ok(out);
    }
    let mut within = Vec::new();
    if let Some(b) = opts.workspace {
        within.push(format!(
            "inside the box x {}..{}, y {}..{}, z {}..{}",
            b[0], b[1], b[2], b[3], b[4], b[5]
        ));
    }
    if let Some(s) = opts.sight {
        let p = s.position;
        within.push(format!(
            "within {} of the instrument at ({}, {}, {}){}",
            s.range,
            p.x,
            p.y,
            p.z,
            s.cone.map_or(String::new(), |c| format!(
                ", its z axis within {} degrees of the line of sight",
                c.to_degrees()
            ))
        ));
    }
    Err(PlanError(format!(
        "no configuration of {budget} tried puts the tool point {} (m, the robot's world frame)",
        within.join(" and ")
    )))
}

/// A unit vector within `max` radians of the unit vector `d`, turned about
/// it uniformly (the tilt uniform in angle).
pub fn tilted(d: nalgebra::Vector3<f64>, max: f64, rng: &mut impl Rng) -> nalgebra::Vector3<f64> {
    let f = crate::pose::frame_z(
        nalgebra::Vector3::zeros(),
        d,
        rng.random_range(0.0..std::f64::consts::TAU),
    );
    let t = rng.random_range(0.0..max);
    (f.rot * nalgebra::Vector3::new(t.sin(), 0.0, t.cos())).normalize()
}

/// Held-out configurations the accuracy is predicted over. The exchange
/// and the refinement fit the design to this sample: with 200 the refined
/// plans predicted up to 10 % better than they achieved (lifted Panda, 40
/// positions).
const HELD: usize = 1000;

/// Configurations closer than this (rad or m, every joint) add nothing new.
const DUPLICATE: f64 = 0.05;

fn near(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < DUPLICATE)
}

/// Greedy sequential design, then one exchange pass: from random
/// candidates within the limits, each step adds the configuration that most
/// improves the criterion (rank one to six updates of the information
/// matrix, a weak prior keeping it invertible before the parameters are
/// determined), skipping near-duplicates; then each chosen one is replaced
/// by the candidate that best completes the others where that lowers the
/// criterion; with `opts.refine`, each is then moved off its candidate a
/// joint at a time where that lowers it further (docs/methods.md,
/// "Planning").
pub fn plan<R: crate::robot::Robot>(robot: &R, n: usize, opts: &PlanOptions) -> Result<Plan, PlanError> {
    use nalgebra::DMatrix;
    use rand::SeedableRng;
    let model = robot.model();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let limits = margin_limits(model, opts.margin)?;
    let xi = model.xi();
    let p = xi.len();
    let prep = robot.prepare(&xi);
    let cands = draw_restricted(robot, &prep, &limits, opts, opts.candidates.max(1), &mut rng)?;
    let held = draw_restricted(robot, &prep, &limits, opts, HELD, &mut rng)?;
    let k = if opts.orientation { 6 } else { 3 };
    let mut cols = vec![[0.0; 6]; p];
    // Weighted regressor rows of each candidate (k x p).
    let rows_of = |q: &[f64], cols: &mut Vec<[f64; 6]>, weighted: bool| -> DMatrix<f64> {
        robot.pose_param_jacobian(&prep, q, cols);
        let rows = if weighted { k } else { 3 };
        DMatrix::from_fn(rows, p, |r, c| {
            let w = if !weighted {
                1.0
            } else if r < 3 {
                1.0 / opts.noise.pos
            } else {
                1.0 / opts.noise.rot
            };
            cols[c][r] * w
        })
    };
    let blocks: Vec<DMatrix<f64>> = cands.iter().map(|q| rows_of(q, &mut cols, true)).collect();
    let (kept, blocks) = identifiable_blocks(&blocks, &crate::identify::robot_typical_errors(model))?;
    let pk = kept.len();
    let restrict = |b: &DMatrix<f64>| DMatrix::from_fn(b.nrows(), pk, |r, c| b[(r, kept[c])]);
    let a = held_out_information(robot, &prep, &held, &|c| Some(kept[c]), pk);
    let near_candidates = |i: usize, j: usize| near(&cands[i], &cands[j]);
    // A moved configuration is measured where a candidate could be.
    let block = |q: &[f64]| -> Option<DMatrix<f64>> {
        let allowed = within(&limits, q) && admissible(robot, &prep, opts, q);
        allowed.then(|| {
            let mut cols = vec![[0.0; 6]; p];
            restrict(&rows_of(q, &mut cols, true))
        })
    };
    let d = exchange::design(
        &exchange::Candidates {
            blocks,
            a,
            near: &near_candidates,
            prior: exchange::Prior::Mean,
            refine: opts.refine.then_some(exchange::Refine {
                configs: &cands,
                block: &block,
                near: &near,
            }),
            bound: opts.bound,
        },
        n,
        opts.criterion,
        &mut rng,
    );
    let names = model.free_names();
    Ok(d.into_plan(&cands, kept.iter().map(|&c| names[c].clone()).collect()))
}
