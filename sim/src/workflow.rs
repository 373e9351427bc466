//! What `etalon simulate` runs: a true robot drawn from the nominal one with
//! seeded errors, measured by the method's instrument (a tracker somewhere
//! in the room, contacts with balls or planes, dockings, a camera) at random
//! configurations or at a plan's, and the measurement file it writes.
//!
//! The same request and seed give the same file as the command, draw for
//! draw: the random numbers are taken in the command's order (instrument,
//! errors, camera, configurations, noise).
//!
//! ```
//! use etalon::methods::Method;
//! use etalon_sim::workflow::{SimulateRequest, simulate};
//! let puma = etalon_robots::model("puma560").unwrap();
//! let sim = simulate(&puma, &SimulateRequest::new(Method::Position, 12)).unwrap();
//! assert_eq!(sim.measured, 12);
//! assert_eq!(sim.csv.lines().count(), 13); // a header and a row per pose
//! ```

use std::path::PathBuf;

use etalon::Chain;
use etalon::data::{Groups, Table};
use etalon::methods::Method;
use etalon::methods::classical::Sigmas;
use etalon::methods::constrained::Constraint;
use etalon::methods::vision::{Mounting, Setup};
use etalon::model::{FrameRef, Model};
use etalon::plan::Site;
use etalon::workflow::Error;
use rand::SeedableRng;

use crate::ErrorLevels;

/// A simulation's inputs beside the nominal robot, as `etalon simulate`
/// takes them (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct SimulateRequest {
    /// What the measurements are.
    pub method: Method,
    /// How many poses (configurations) to measure, shared among the groups.
    pub poses: usize,
    /// A plan's configurations to measure instead of random ones (q1..qn,
    /// file units; ball and plane plans with their label column).
    pub q_file: Option<PathBuf>,
    /// The balls or planes touched (methods ball and plane), labelled.
    pub sites: Vec<(String, Site)>,
    /// Position noise per coordinate (m); `None`: 0.05 mm, and for the
    /// contact and docking methods their play, 0.01 mm.
    pub noise: Option<f64>,
    /// Orientation noise per component (rad); `None`: 0.01 degree, 0.002
    /// degree for a docking.
    pub noise_rot: Option<f64>,
    /// The true robot's errors (standard deviations).
    pub levels: ErrorLevels,
    /// The instrument's distance from the robot (m; 0 keeps the world frame).
    pub distance: f64,
    /// Camera and target, taken as the true ones (method vision).
    pub setup: Option<PathBuf>,
    /// Pixel noise (method vision), standard deviation.
    pub noise_px: f64,
    /// Balls, planes or common poses (ball, plane, self).
    pub groups: Option<usize>,
    /// Seed of every draw.
    pub seed: u64,
}

impl SimulateRequest {
    /// `poses` measurements of `method` with the command's defaults: 1 mm,
    /// 0.1 degree and 0.1 % errors, the instrument 2 m away, seed 1.
    pub fn new(method: Method, poses: usize) -> SimulateRequest {
        SimulateRequest {
            method,
            poses,
            q_file: None,
            sites: Vec::new(),
            noise: None,
            noise_rot: None,
            levels: ErrorLevels {
                length: 1e-3,
                angle: 0.1f64.to_radians(),
                gear: 1e-3,
            },
            distance: 2.0,
            setup: None,
            noise_px: etalon::defaults::PIXEL_NOISE,
            groups: None,
            seed: 1,
        }
    }
}

/// A simulation's result: the measurement file and the robot it measured.
#[derive(Clone, Debug)]
pub struct Simulated {
    /// The measurement file (CSV), as the command writes it.
    pub csv: String,
    /// The true robot (in the instrument's frame for position and pose).
    pub truth: Model,
    /// How many configurations were measured.
    pub measured: usize,
    /// The position noise the measurements were made with (m): the
    /// instrument's, or the play of a contact or docking; `None` for vision
    /// (its noise is in pixels).
    pub position_noise: Option<f64>,
    /// What the command prints before its summary (a fixed camera placed).
    pub notes: Vec<String>,
    /// What it prints on standard error (configurations left out).
    pub warnings: Vec<String>,
}

fn input(message: impl Into<String>) -> Error {
    Error::Input(message.into())
}

/// The checks on the number of poses and on a plan file, which come before
/// any other (the command makes them before it reads the sites).
pub fn check_counts(method: Method, poses: usize, q_file: bool) -> Result<(), Error> {
    if poses == 0 {
        return Err(input("--poses must be at least 1"));
    }
    if q_file
        && !matches!(
            method,
            Method::Position | Method::Pose | Method::Vision | Method::Ball | Method::Plane
        )
    {
        return Err(input(format!(
            "--q-file measures given configurations with the position, pose, vision, ball and plane methods; {method} chooses its own (common poses)"
        )));
    }
    Ok(())
}

/// Simulates `request` on a true robot drawn from `nominal` (the robot file).
pub fn simulate(nominal: &Model, request: &SimulateRequest) -> Result<Simulated, Error> {
    let a = request;
    check_counts(a.method, a.poses, a.q_file.is_some())?;
    let sites = &a.sites;
    if a.q_file.is_some() && a.method.constraint().is_some() && sites.is_empty() {
        return Err(input(format!(
            "--q-file with method {}: give the sites the plan was made for (--{} ...)",
            a.method,
            a.method.group_column()
        )));
    }
    if a.q_file.is_none() && a.method == Method::Plane && !sites.is_empty() {
        return Err(input(
            "--plane: given planes are touched where a plan says (--q-file from `etalon plan --method plane`)",
        ));
    }
    let levels = &a.levels;
    let tracker = etalon::defaults::tracker_noise();
    let noise = Sigmas {
        pos: a.noise.unwrap_or(tracker.pos),
        rot: a.noise_rot.unwrap_or(tracker.rot),
    };
    if [levels.length, levels.angle, levels.gear, noise.pos, noise.rot]
        .iter()
        .any(|v| !v.is_finite() || *v < 0.0)
    {
        return Err(input("noise and error levels must be finite and not negative"));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(a.seed);
    let (mut notes, mut warnings) = (Vec::new(), Vec::new());
    let mut measured = a.poses;
    let instrument = crate::instrument_frame(a.distance, &mut rng);
    let mut truth = crate::perturb(nominal, levels, &mut rng);
    if a.distance > 0.0 && matches!(a.method, Method::Position | Method::Pose) {
        truth = crate::in_instrument_frame(&truth, &instrument);
    }
    let mut chain = Chain::new(truth.clone());
    let readings = |f: &PathBuf| -> Result<Vec<Vec<f64>>, Error> {
        let q = Table::read(f)?.readings(nominal)?;
        if q.is_empty() {
            return Err(input(format!("{}: no configurations", f.display())));
        }
        Ok(q)
    };
    let mut position_noise = None;
    let csv = if a.method == Method::Vision {
        let path = a.setup.as_ref().ok_or_else(|| {
            input("method vision needs --setup setup.yaml (image, mounting, a board or target points, intrinsics)")
        })?;
        let setup = Setup::read(path, nominal)?;
        let identity_base = nominal.base.values == [0.0; 6];
        if a.q_file.is_some() && setup.mounting == Mounting::Fixed && identity_base {
            return Err(input(
                "--q-file with a fixed camera: the robot file's base must place the camera (camera_T_0), as the plan did; it is the identity",
            ));
        }
        if setup.mounting == Mounting::Fixed && identity_base {
            // A fixed camera must look at the robot: place it 1.2 m away.
            let cam = crate::vision::camera_for(&Chain::new(nominal.clone()), &nominal.xi(), 1.2, &mut rng);
            etalon::frames::set_pose(&mut truth, FrameRef::Base, &cam);
            chain = Chain::new(truth.clone());
            notes.push(
                "the robot file's base is the identity: the simulated camera is placed 1.2 m from the workspace (see the truth file)"
                    .to_string(),
            );
        }
        let data = match &a.q_file {
            Some(f) => {
                let q = readings(f)?;
                let (data, left_out) =
                    crate::vision::simulate_at(&chain, &truth.xi(), &setup, &q, a.noise_px, &mut rng)
                        .map_err(Error::Input)?;
                if !left_out.is_empty() {
                    let rows: Vec<String> = left_out.iter().map(|i| (i + 1).to_string()).collect();
                    warnings.push(format!(
                        "note: {} of {} configurations of {} see fewer than 6 target points on the simulated robot and are left out (rows {})",
                        left_out.len(),
                        q.len(),
                        f.display(),
                        rows.join(", ")
                    ));
                }
                if data.q.is_empty() {
                    return Err(input(format!("{}: no configuration sees 6 target points", f.display())));
                }
                measured = data.q.len();
                data
            }
            None => crate::vision::simulate(&chain, &truth.xi(), &setup, a.poses, a.noise_px, &mut rng)
                .map_err(Error::Input)?,
        };
        data.to_csv(nominal)
    } else if let Some(constraint) = a.method.constraint() {
        // Contacts and dockings: the noise is the seat's play or the
        // docking's repeatability (default 0.01 mm, and 0.002 degree).
        let play = a.noise.unwrap_or(etalon::defaults::CONTACT_PLAY);
        position_noise = Some(play);
        let rot = a.noise_rot.unwrap_or(etalon::defaults::SELF_NOISE_ROT_DEG.to_radians());
        let groups = a.groups.unwrap_or(match constraint {
            Constraint::Same { .. } => (a.poses / 3).max(1),
            _ => 4,
        });
        let per = (a.poses / groups).max(2);
        let xi = truth.xi();
        let data = match constraint {
            _ if a.q_file.is_some() => {
                let f = a.q_file.as_ref().expect("given");
                let plan = Groups::read(f, nominal, a.method.group_column())?;
                if plan.is_empty() {
                    return Err(input(format!("{}: no configurations", f.display())));
                }
                crate::contacts_from_plan(&chain, &xi, &plan, sites, play, &mut rng)
                    .map_err(|e| format!("{}: {e}", f.display()))
            }
            Constraint::Ball if !sites.is_empty() => {
                let centres: Vec<_> = sites
                    .iter()
                    .map(|(_, s)| match s {
                        Site::Ball(c) => *c,
                        _ => unreachable!("balls"),
                    })
                    .collect();
                let per = (a.poses / centres.len()).max(2);
                crate::ball_groups_at(&chain, &xi, &centres, per, play, &mut rng)
            }
            Constraint::Ball => crate::ball_groups(&chain, &xi, groups, per, play, &mut rng).map(|(g, _)| g),
            Constraint::Plane => crate::plane_groups(&chain, &xi, groups, per, play, &mut rng).map(|(g, _)| g),
            Constraint::Same { orientation } => crate::same_pose_groups(
                &chain,
                &xi,
                groups,
                per,
                orientation,
                Sigmas { pos: play, rot },
                &mut rng,
            ),
        }
        .map_err(Error::Input)?;
        if !sites.is_empty() {
            measured = data.len();
        }
        data.to_csv(nominal, a.method.group_column())
    } else {
        let configs = match &a.q_file {
            Some(f) => readings(f)?,
            None => crate::random_configurations(nominal, a.poses, &mut rng),
        };
        measured = configs.len();
        position_noise = Some(noise.pos);
        let obs = crate::measure(&chain, &truth.xi(), &configs, a.method == Method::Pose, noise, &mut rng);
        obs.to_csv(nominal)
    };
    Ok(Simulated {
        csv,
        truth,
        measured,
        position_noise,
        notes,
        warnings,
    })
}
