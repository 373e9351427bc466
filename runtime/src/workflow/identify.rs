//! What `etalon identify` runs: which parameters a method can identify,
//! from its measurements or, before any exist, from a noise-free design
//! drawn within the joint limits (seeded, so the same robot gives the same
//! report); for the classical methods, the position accuracy to expect
//! from calibrating on those poses with a given instrument noise.

use std::path::PathBuf;

use rand::SeedableRng;
use serde_json::{Value, json};

use crate::calibrate::{Prediction, RegressorParts, Settings};
use crate::data::{Groups, Observations, Table};
use crate::identify::Identifiability;
use crate::methods::Method;
use crate::methods::classical::Sigmas;
use crate::methods::constrained::Constraint;
use crate::methods::vision::{Setup, VisionData};
use crate::model::{Model, Unit};
use crate::plan::draw;
use crate::report::{self, human};
use crate::robot::Robot;

use super::{Error, Load};

/// An analysis's inputs beside the robot, as `etalon identify` takes them
/// (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyRequest {
    /// The method analysed.
    pub method: Method,
    /// Its measurements; `None`: a design of `poses` random configurations.
    pub data: Option<PathBuf>,
    /// The measurements' CSV text when they are not in a file: read
    /// instead of `data`, which then only names them.
    pub data_text: Option<String>,
    /// Configurations of the design without data (default 100; the
    /// grouped methods spread them over groups of 10, or 3 for the self
    /// methods).
    pub poses: usize,
    /// Camera and target setup (method vision, which needs data).
    pub setup: Option<PathBuf>,
    /// Rank threshold relative to the largest singular value.
    pub rank_tolerance: f64,
    /// The instrument noise of the expected accuracy (position, pose):
    /// per coordinate (m) and per orientation component (rad).
    pub noise: Sigmas,
}

impl IdentifyRequest {
    /// The measurements named `path`: `data_text` where given, else the file.
    fn table(&self, path: &std::path::Path) -> Result<Table, crate::data::DataError> {
        super::request::measurements(path, self.data_text.as_deref())
    }

    /// The analysis of `method` with the command's defaults: no data (100
    /// random configurations), tolerance 1e-8, noise 0.05 mm and 0.01 deg.
    pub fn new(method: Method) -> IdentifyRequest {
        IdentifyRequest {
            method,
            data: None,
            data_text: None,
            poses: 100,
            setup: None,
            rank_tolerance: 1e-8,
            noise: crate::defaults::tracker_noise(),
        }
    }
}

/// What an analysis found, and the report it makes.
#[derive(Clone, Debug)]
pub struct Identification {
    /// The robot as analysed (each wholly free frame in its well
    /// conditioned form).
    pub model: Model,
    /// The method analysed.
    pub method: Method,
    /// Where the configurations came from: the data file, or the design.
    pub source: String,
    /// The identifiable parameters, and why the others are not.
    pub identifiability: Identifiability,
    /// The method's notes (parameters dropped and what absorbs them).
    pub notes: Vec<String>,
    /// A sentence per frame rewritten in its other form (the command
    /// prints them on standard error).
    pub frame_notes: Vec<String>,
    /// The expected position accuracy after calibrating on these
    /// configurations (position, pose; `None` where singular or for the
    /// other methods).
    pub expected: Option<Prediction>,
    /// The noise that accuracy assumes (position, pose).
    pub noise: Option<Sigmas>,
}

/// Analyses `model` (the robot file) as `request` says, the kinematics
/// loaded by `load`.
///
/// ```
/// use etalon::methods::Method;
/// use etalon::workflow::{self, IdentifyRequest, Interpreted};
/// let model = etalon::Model::from_yaml_str("
/// name: two_link
/// joints:
///   - { sigma: 0, alpha: 0, d: 0,   theta: 0, r: 0, limits: [-3, 3] }
///   - { sigma: 0, alpha: 0, d: 0.5, theta: 0, r: 0, limits: [-3, 3] }
/// tool: { d: 0.3 }
/// ", "two_link.yaml").unwrap();
/// let found = workflow::identify(&Interpreted, model, &IdentifyRequest::new(Method::Position)).unwrap();
/// // A planar arm measured in position: its out-of-plane parameters are not seen.
/// assert!(found.identifiability.rank() < found.model.free_names().len());
/// assert!(found.expected.is_some());
/// assert!(found.text().starts_with("etalon identify: robot two_link, method position"));
/// ```
pub fn identify<L: Load>(load: &L, model: Model, request: &IdentifyRequest) -> Result<Identification, Error> {
    let (model, frame_notes) = crate::frames::condition(&model, None);
    let robot = load.load(model);
    let model = robot.model();
    let found = |source: String, identifiability: Identifiability, notes: Vec<String>| Identification {
        model: model.clone(),
        method: request.method,
        source,
        identifiability,
        notes,
        frame_notes: frame_notes.clone(),
        expected: None,
        noise: None,
    };
    if request.method == Method::Vision {
        let setup = request
            .setup
            .as_ref()
            .ok_or_else(|| Error::Input("method vision needs --setup setup.yaml".into()))?;
        let data = request
            .data
            .as_ref()
            .ok_or_else(|| Error::Input("method vision needs --data (pose,point,u,v,q1..qn)".into()))?;
        let setup_read = Setup::read(setup, model)?;
        let images = VisionData::from_table(&request.table(data)?, model, &setup_read)?;
        // A calibration that stops at its start: the analysis it reports
        // is that of the closed-form start, camera and target included.
        let settings = Settings {
            rank_tolerance: request.rank_tolerance,
            sigma_pos: Some(1.0),
            solver: crate::solve::Options {
                max_iterations: 0,
                ..Default::default()
            },
            ..Settings::default()
        };
        let cal = crate::methods::vision::calibrate(&robot, &images, &setup_read, &settings)?;
        return Ok(found(data.display().to_string(), cal.identifiability, cal.notes));
    }
    if let Some(constraint) = request.method.constraint() {
        let (data, source) = match &request.data {
            Some(path) => (
                Groups::from_table(&request.table(path)?, model, request.method.group_column())?,
                path.display().to_string(),
            ),
            None => (
                design_groups(&robot, constraint, request.poses).map_err(Error::Input)?,
                format!("{} simulated configurations of the nominal robot", request.poses),
            ),
        };
        let (id, notes) =
            crate::methods::constrained::identifiability(&robot, &data, constraint, request.rank_tolerance);
        return Ok(found(source, id, notes));
    }
    let Sigmas { pos, rot } = request.noise;
    if !(pos.is_finite() && pos > 0.0 && rot.is_finite() && rot > 0.0) {
        return Err(Error::Input("--noise and --noise-rot must be positive numbers".into()));
    }
    let orientation = request.method == Method::Pose;
    let (obs, xi, source) = match &request.data {
        Some(path) => {
            let obs = Observations::from_table(&request.table(path)?, model, orientation)?;
            let (xi, _) = crate::methods::classical::initial_xi(&robot, &obs, &model.xi());
            (obs, xi, path.display().to_string())
        }
        None => {
            let n = request.poses.max(1);
            let obs = crate::methods::classical::design(&robot, orientation, n, crate::defaults::DESIGN_SEED);
            (
                obs,
                model.xi(),
                format!("{n} random configurations within the joint limits"),
            )
        }
    };
    // One linearisation serves the analysis and the expected accuracy.
    let parts = RegressorParts::new(&robot, &obs, &xi, orientation);
    let w = parts.weighted(crate::defaults::ANALYSIS_WEIGHTS);
    let typical = crate::identify::robot_typical_errors(model);
    let id = crate::identify::analyse(&w, &model.free_names(), &typical, obs.len(), request.rank_tolerance);
    let expected = parts.expected_accuracy(&robot, &obs.q, &id.kept, request.noise);
    let notes = report::method_notes(&id);
    Ok(Identification {
        expected,
        noise: Some(request.noise),
        ..found(source, id, notes)
    })
}

/// The noise-free groups of a grouped method's design: `poses`
/// configurations in balls or planes of 10, or in threes reaching one pose
/// (seeded).
fn design_groups<R: Robot>(robot: &R, constraint: Constraint, poses: usize) -> Result<Groups, String> {
    let rng = &mut rand_chacha::ChaCha8Rng::seed_from_u64(crate::defaults::DESIGN_SEED);
    let xi = robot.model().xi();
    let groups = (poses / 10).max(2);
    match constraint {
        Constraint::Ball => draw::ball_groups(robot, &xi, groups, 10, 0.0, rng).map(|(g, _)| g),
        Constraint::Plane => draw::plane_groups(robot, &xi, groups, 10, 0.0, rng).map(|(g, _)| g),
        Constraint::Same { orientation } => draw::same_pose_groups(
            robot,
            &xi,
            poses / 3,
            3,
            orientation,
            Sigmas { pos: 0.0, rot: 0.0 },
            rng,
        ),
    }
}

impl Identification {
    /// The report a person reads: the analysis, its notes, and for the
    /// classical methods the weights and the expected accuracy.
    pub fn text(&self) -> String {
        let title = format!(
            "etalon identify: robot {}, method {}, from {}",
            self.model.name, self.method, self.source
        );
        let mut s = report::identifiability_text(&self.identifiability, &title);
        for n in &self.notes {
            s.push_str(&format!("note: {n}\n"));
        }
        if let Some(noise) = self.noise {
            s.push_str("weights for this analysis: 1 mm per position coordinate, 1 mrad per orientation component\n");
            let noise_words = if self.method == Method::Pose {
                format!("{} and {}", human::length(noise.pos), human::angle(noise.rot))
            } else {
                human::length(noise.pos)
            };
            if let Some(e) = self.expected {
                s.push_str(&format!(
                    "expected position uncertainty after calibrating on these poses with noise {noise_words} (1 sigma): RMS {}, max {}\n",
                    human::length(e.rms),
                    human::length(e.max)
                ));
            }
        }
        s
    }

    /// The report as JSON: the analysis, robot, method, source and notes;
    /// for the classical methods the expected accuracy and the noise it
    /// assumes, in the robot file's length unit.
    pub fn json(&self) -> Value {
        let mut v = report::identifiability_json(&self.identifiability);
        v["robot"] = json!(self.model.name);
        v["method"] = json!(self.method.name());
        v["source"] = json!(self.source);
        v["notes"] = json!(self.notes);
        if let Some(noise) = self.noise {
            let l = self.model.units.to_si(Unit::Length);
            v["expected_position_std"] = json!(self.expected.map(|e| json!({
                "rms": e.rms / l,
                "max": e.max / l,
                "unit": self.model.units.length_name(),
            })));
            v["planned_noise"] = json!({ "position": noise.pos / l, "orientation_deg": noise.rot.to_degrees() });
        }
        v
    }

    /// [`json`](Self::json) as the command prints it.
    pub fn json_text(&self) -> String {
        serde_json::to_string_pretty(&self.json()).expect("a JSON value prints")
    }
}
