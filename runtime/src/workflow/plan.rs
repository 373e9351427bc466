//! What `etalon plan` runs: which configurations to measure, and how many,
//! for the position, pose, vision, ball and plane methods; the plan as the
//! CSV the command writes (ready for `simulate --q-file`), the predicted
//! accuracy against the number of poses (planned and random) as text and
//! as the curves it plots.

use std::fmt::Write;
use std::path::PathBuf;

use crate::calibrate::Sigmas;
use crate::data::Groups;
use crate::methods::Method;
use crate::methods::vision::Setup;
use crate::model::Model;
use crate::plan::{Criterion, Plan, PlanOptions, Sight, Site};
use crate::report::human;
use crate::robot::Robot;

use super::{Error, Load};

/// A plan's inputs beside the robot, as `etalon plan` takes them (SI).
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// The method the configurations are for.
    pub method: Method,
    /// How many configurations to plan.
    pub poses: usize,
    /// Candidates to choose from (`None`: 2000; vision 1000, each an
    /// image of the whole target).
    pub candidates: Option<usize>,
    /// Distance kept from the joint limits (rad; m for a prismatic joint).
    pub margin: f64,
    /// The instrument's noise (m, rad per component).
    pub noise: Sigmas,
    /// Pixel noise (method vision), standard deviation.
    pub noise_px: f64,
    /// What the plan optimises.
    pub criterion: Criterion,
    /// Seed of the candidates and of the random comparison.
    pub seed: u64,
    /// Whether the chosen configurations are then moved off the candidates
    /// where that improves the criterion (position, pose, vision).
    pub refine: bool,
    /// Whether to say how close the plan comes to the best any `poses` of
    /// the candidates could predict (seconds).
    pub bound: bool,
    /// Where the tool point must be (`[xmin, xmax, ymin, ymax, zmin,
    /// zmax]`, world frame, m).
    pub workspace: Option<[f64; 6]>,
    /// Where the instrument stands and what it sees (not for vision: its
    /// instrument is the camera of `setup`).
    pub sight: Option<Sight>,
    /// The ball centres or plane patches (methods ball and plane), labelled.
    pub sites: Vec<(String, Site)>,
    /// Camera and target (method vision).
    pub setup: Option<PathBuf>,
}

impl PlanRequest {
    /// A plan of `poses` configurations for `method` with the command's
    /// defaults: 5 degrees from the limits, 0.05 mm and 0.01 degree of
    /// noise (0.2 px), the accuracy criterion, seed 1, refined, no bound,
    /// box or line of sight.
    pub fn new(method: Method, poses: usize) -> PlanRequest {
        let d = PlanOptions::default();
        PlanRequest {
            method,
            poses,
            candidates: None,
            margin: d.margin,
            noise: d.noise,
            noise_px: crate::defaults::PIXEL_NOISE,
            criterion: d.criterion,
            seed: d.seed,
            refine: d.refine,
            bound: d.bound,
            workspace: None,
            sight: None,
            sites: Vec::new(),
            setup: None,
        }
    }

    /// The options and values that cannot make a plan, in the order the
    /// command reports them.
    fn check(&self) -> Result<(), Error> {
        let m = self.method;
        if !matches!(
            m,
            Method::Position | Method::Pose | Method::Vision | Method::Ball | Method::Plane
        ) {
            return Err(Error::Input(format!(
                "plan covers the position, pose, vision, ball and plane methods; for {m} it is not done yet"
            )));
        }
        if m == Method::Vision && self.sight.is_some() {
            return Err(Error::Input(
                "--instrument places a tracker; a vision plan's instrument is the camera of --setup".into(),
            ));
        }
        if let Some(s) = &self.sight
            && (s.range.is_nan() || s.range <= 0.0 || s.cone.is_some_and(|c| !c.is_finite() || c <= 0.0))
        {
            return Err(Error::Input(
                "--instrument-range and --sight-cone must be positive".into(),
            ));
        }
        if let Some(v) = &self.workspace
            && (0..3).any(|i| v[2 * i].partial_cmp(&v[2 * i + 1]) != Some(std::cmp::Ordering::Less))
        {
            return Err(Error::Input(format!(
                "--box: each minimum must be below its maximum (x {}..{}, y {}..{}, z {}..{})",
                v[0], v[1], v[2], v[3], v[4], v[5]
            )));
        }
        let candidates = self.candidate_count();
        if candidates < self.poses {
            return Err(Error::Input(format!(
                "--candidates {candidates} is fewer than --poses {}",
                self.poses
            )));
        }
        if m.constraint().is_some() && self.sites.is_empty() {
            return Err(Error::Input(format!(
                "method {m} plans contacts where they can be made: give each {} (--{} ...)",
                m.group_column(),
                m.group_column()
            )));
        }
        if m == Method::Vision && self.setup.is_none() {
            return Err(Error::Input(
                "method vision needs --setup setup.yaml (image, intrinsics, mounting, a board or target points)".into(),
            ));
        }
        Ok(())
    }

    fn candidate_count(&self) -> usize {
        self.candidates
            .unwrap_or(if self.method == Method::Vision { 1000 } else { 2000 })
    }
}

/// The predicted accuracy against the number of poses, as plotted: points
/// (number of poses, predicted RMS position uncertainty in mm).
#[derive(Clone, Debug, PartialEq)]
pub struct Curves {
    /// The plot's title.
    pub title: String,
    /// The planned configurations, in order.
    pub planned: Vec<(f64, f64)>,
    /// Random configurations.
    pub random: Vec<(f64, f64)>,
}

/// A plan and what it predicts.
#[derive(Clone, Debug)]
pub struct Planned {
    /// The robot planned for (each wholly free frame in its well
    /// conditioned form).
    pub model: Model,
    /// The method.
    pub method: Method,
    /// The criterion it optimised.
    pub criterion: Criterion,
    /// The planned configurations and the predicted accuracy.
    pub plan: Plan,
    /// The fewest configurations that determine the unknowns (the table
    /// and the curves start there).
    pub min: usize,
    /// The sites the contacts are made at (methods ball and plane).
    pub sites: Vec<(String, Site)>,
    /// A sentence per frame rewritten in its other form (the command
    /// prints them on standard error).
    pub frame_notes: Vec<String>,
}

/// Plans the experiment `request` asks for on `model` (the robot file),
/// the kinematics loaded by `load`.
///
/// ```
/// use etalon::methods::Method;
/// use etalon::workflow::{self, Interpreted, PlanRequest};
/// let model = etalon::Model::from_yaml_str("
/// name: two_link
/// joints:
///   - { sigma: 0, alpha: 0, d: 0,   theta: 0, r: 0, limits: [-3, 3] }
///   - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0, limits: [-3, 3] }
/// tool: { d: 0.3 }
/// ", "two_link.yaml").unwrap();
/// let request = PlanRequest { candidates: Some(200), ..PlanRequest::new(Method::Position, 8) };
/// let planned = workflow::plan(&Interpreted, model, &request).unwrap();
/// assert_eq!(planned.plan.configs.len(), 8);
/// // Ready for `etalon simulate --q-file`: a header and a row per configuration.
/// assert_eq!(planned.csv().lines().count(), 9);
/// assert!(planned.text().contains("predicted position uncertainty"));
/// ```
pub fn plan<L: Load>(load: &L, model: Model, request: &PlanRequest) -> Result<Planned, Error> {
    request.check()?;
    let (model, frame_notes) = crate::frames::condition(&model, None);
    let robot = load.load(model);
    let model = robot.model().clone();
    let m = request.method;
    let orientation = m == Method::Pose;
    let opts = PlanOptions {
        candidates: request.candidate_count(),
        margin: request.margin,
        orientation,
        noise: request.noise,
        criterion: request.criterion,
        seed: request.seed,
        refine: request.refine,
        bound: request.bound,
        sight: request.sight,
        workspace: request.workspace,
    };
    let grouped = m.constraint().is_some();
    let failed = |e: crate::plan::PlanError| Error::Input(e.to_string());
    let (plan, rows, site_unknowns) = if let Some(path) = request.setup.as_ref().filter(|_| m == Method::Vision) {
        let setup = Setup::read(path, &model)?;
        let p = crate::plan::plan_vision(&robot, request.poses, &setup, request.noise_px, &opts).map_err(failed)?;
        (p, 0, 0)
    } else if grouped {
        let p = crate::plan::plan_contacts(&robot, request.poses, &request.sites, &opts).map_err(failed)?;
        (p, if m == Method::Ball { 3 } else { 1 }, 3 * request.sites.len())
    } else {
        let p = crate::plan::plan(&robot, request.poses, &opts).map_err(failed)?;
        (p, if orientation { 6 } else { 3 }, 0)
    };
    let min = if m == Method::Vision {
        plan.determined.ok_or_else(|| {
            Error::Input(format!(
                "--poses {}: {} images do not determine the {} identifiable unknowns (robot, camera, target); plan more",
                request.poses,
                request.poses,
                plan.identifiable.len()
            ))
        })?
    } else {
        (plan.identifiable.len() + site_unknowns).div_ceil(rows)
    };
    if request.poses < min {
        let sites_too = if grouped {
            let n = request.sites.len();
            format!(
                " and the {site_unknowns} unknowns of {n} {}",
                if n == 1 { "site" } else { "sites" }
            )
        } else {
            String::new()
        };
        return Err(Error::Input(format!(
            "--poses {}: the {} identifiable parameters{sites_too} need at least {min} {m} measurements ({rows} rows each)",
            request.poses,
            plan.identifiable.len(),
        )));
    }
    Ok(Planned {
        model,
        method: m,
        criterion: request.criterion,
        plan,
        min,
        sites: request.sites.clone(),
        frame_notes,
    })
}

impl Planned {
    /// The plan as the command writes it, readings in the robot file's
    /// units: `id,q1..qn` (position, pose, vision), or each contact's site
    /// label first (ball, plane).
    pub fn csv(&self) -> String {
        let p = &self.plan;
        if self.method.constraint().is_some() {
            let labels: Vec<String> = self.sites.iter().map(|(l, _)| l.clone()).collect();
            let groups = Groups {
                group: p
                    .labels
                    .iter()
                    .map(|l| labels.iter().position(|s| s == l).expect("a planned site"))
                    .collect(),
                labels,
                q: p.configs.clone(),
                lines: vec![0; p.configs.len()],
            };
            return groups.to_csv(&self.model, self.method.group_column());
        }
        let mut csv = String::from("id");
        for k in 1..=self.model.n_readings() {
            let _ = write!(csv, ",q{k}");
        }
        csv.push('\n');
        for (i, q) in p.configs.iter().enumerate() {
            let _ = write!(csv, "{}", i + 1);
            for v in self.model.readings_from_si(q) {
                let _ = write!(csv, ",{v:?}");
            }
            csv.push('\n');
        }
        csv
    }

    /// The report a person reads: what was planned, the predicted accuracy
    /// against the number of poses (mm, four significant digits), when
    /// random poses catch up, and with a bound how close the plan came.
    pub fn text(&self) -> String {
        let p = &self.plan;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "etalon plan: robot {}, method {}, {} configurations from {} candidates (criterion {}), {} identifiable {}",
            self.model.name,
            self.method,
            p.configs.len(),
            p.candidates,
            self.criterion.name(),
            p.identifiable.len(),
            if self.method == Method::Vision {
                "unknowns (robot, camera, target)"
            } else {
                "parameters"
            }
        );
        let mm = |v: f64| human::significant(v * 1e3, 4);
        s.push_str("predicted position uncertainty of the calibrated tool point (1 sigma, RMS over new poses, mm):\n");
        s.push_str("     n      planned       random\n");
        let mut ns: Vec<usize> = [1, 2, 5, 10, 15, 20, 30, 40, 60, 80, 100, 150, 200]
            .into_iter()
            .filter(|&k| k >= self.min && k < p.planned.len())
            .collect();
        ns.push(p.planned.len());
        for k in ns {
            let r = p.random.get(k - 1).map_or("-".to_string(), |&v| mm(v));
            let _ = writeln!(s, "  {k:>4}  {:>11}  {r:>11}", mm(p.planned[k - 1]));
        }
        if let Some(last) = p.planned.last() {
            let _ = match p.random.iter().position(|v| v <= last) {
                Some(i) => writeln!(
                    s,
                    "random configurations reach the {} planned ones' accuracy at {} poses",
                    p.planned.len(),
                    i + 1
                ),
                None => writeln!(
                    s,
                    "random configurations do not reach the {} planned ones' accuracy within {} poses",
                    p.planned.len(),
                    p.random.len()
                ),
            };
        }
        if let (Some(b), Some(&last)) = (p.bound, p.planned.last()) {
            let by = (last / b - 1.0) * 100.0;
            let _ = writeln!(
                s,
                "no {} of the candidates predict below {}: the plan's {} is {}",
                p.planned.len(),
                human::length(b),
                human::length(last),
                if by >= 0.0 {
                    format!("{by:.1} % above")
                } else {
                    format!("{:.1} % below, moved off the candidates", -by)
                }
            );
        }
        s
    }

    /// The plot's title and its two curves, from the fewest poses that
    /// determine the unknowns.
    pub fn curves(&self) -> Curves {
        let mm = |v: &[f64]| -> Vec<(f64, f64)> {
            v.iter()
                .enumerate()
                .skip(self.min.saturating_sub(1))
                .map(|(k, x)| ((k + 1) as f64, x * 1e3))
                .collect()
        };
        Curves {
            title: format!(
                "Predicted accuracy of the calibrated {} against the number of poses",
                self.model.name
            ),
            planned: mm(&self.plan.planned),
            random: mm(&self.plan.random),
        }
    }
}
