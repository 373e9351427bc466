//! Perturbed robots and their measurements: Gaussian noise in an
//! instrument frame somewhere in the room, and the contacts a plan makes.
//! The groups of the grouped methods (balls, planes, dockings in one pose)
//! are drawn by the library (`etalon::plan::draw`), with the seat's play.

use etalon::model::FrameRef;
use etalon::nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, UnitSphere};

use etalon::Robot;
use etalon::data::{Groups, Observations};
use etalon::methods::classical::Sigmas;
use etalon::model::{Model, ParamRef, Unit};
use etalon::plan::draw::{gaussian, noisy_point};
use etalon::plan::random_configurations as configurations;
use etalon::pose::{Pose, exp_so3};

/// Standard deviations of the simulated geometric errors (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorLevels {
    /// Link lengths and offsets (d, r, b), metres.
    pub length: f64,
    /// Angles and angular offsets (alpha, theta, beta, gamma), radians.
    pub angle: f64,
    /// Gear ratios, relative.
    pub gear: f64,
}

impl Default for ErrorLevels {
    /// About 1 mm, 0.1 degree and 0.1 %.
    fn default() -> Self {
        ErrorLevels {
            length: 1e-3,
            angle: 0.1f64.to_radians(),
            gear: 1e-3,
        }
    }
}

/// The nominal model with every free parameter perturbed.
pub fn perturb(model: &Model, levels: &ErrorLevels, rng: &mut impl Rng) -> Model {
    let mut m = model.clone();
    let free: Vec<ParamRef> = model.free_params().map(|p| p.at).collect();
    for at in free {
        let v = m.value(at);
        let e = match at.kind().unit() {
            Unit::Length => gaussian(rng, levels.length),
            Unit::Angle => gaussian(rng, levels.angle),
            Unit::Ratio => v * gaussian(rng, levels.gear),
        };
        m.set_value(at, v + e);
    }
    m
}

/// A random instrument frame: uniformly random orientation, origin at
/// `distance` from the robot's world origin in a random direction.
pub fn instrument_frame(distance: f64, rng: &mut impl Rng) -> Pose {
    let axis: [f64; 3] = UnitSphere.sample(rng);
    let angle = rng.random_range(0.0..std::f64::consts::PI);
    let dir: [f64; 3] = UnitSphere.sample(rng);
    let rot = exp_so3(&(Vector3::from(axis) * angle));
    // World-to-instrument: measured p = T p_world; the instrument sits at
    // `distance`, so the world origin is at -R^T ... seen from it.
    Pose::from_parts(rot, Vector3::from(dir) * distance)
}

/// Expresses the model in an instrument frame: base becomes `instrument *
/// base`. Only where all six base parameters are free (otherwise the base
/// is known and the model is returned unchanged).
pub fn in_instrument_frame(model: &Model, instrument: &Pose) -> Model {
    let mut m = model.clone();
    if etalon::frames::free_indices(model, FrameRef::Base).is_none() {
        return m;
    }
    let base = instrument.compose(&Pose::of_frame6(&model.base));
    etalon::frames::set_pose(&mut m, FrameRef::Base, &base);
    m
}

/// Measurements of `robot` at parameters `xi` in `configs`, with Gaussian
/// noise of `noise` on each position coordinate and each orientation
/// component (a random world-frame rotation of the measured orientation).
pub fn measure<R: Robot>(
    robot: &R,
    xi: &[f64],
    configs: &[Vec<f64>],
    orientation: bool,
    noise: Sigmas,
    rng: &mut impl Rng,
) -> Observations {
    let mut obs = Observations::exact(robot, xi, configs, orientation);
    for i in 0..obs.len() {
        obs.pos[i] += Vector3::new(
            gaussian(rng, noise.pos),
            gaussian(rng, noise.pos),
            gaussian(rng, noise.pos),
        );
        if orientation {
            let dw = Vector3::new(
                gaussian(rng, noise.rot),
                gaussian(rng, noise.rot),
                gaussian(rng, noise.rot),
            );
            obs.rot[i] = exp_so3(&dw) * obs.rot[i];
        }
    }
    obs
}

/// Starts near a planned configuration tried where it does not reach its
/// contact.
const RETRIES: usize = 10;

/// The configurations `robot` (the truth) takes when a plan's contacts are
/// made (`plan`: the planned readings with their site's label): from each
/// planned configuration the tool point is brought into the site's ball
/// joint (its centre, scattered by `play`, m per coordinate) or onto its
/// plane (the nearest point of the plane, scattered by `play` along the
/// normal). An error names the planned row no configuration reaches and a
/// label `sites` does not name.
pub fn contacts_from_plan<R: Robot>(
    robot: &R,
    xi: &[f64],
    plan: &Groups,
    sites: &[(String, etalon::plan::Site)],
    play: f64,
    rng: &mut impl Rng,
) -> Result<Groups, String> {
    use etalon::plan::Site;
    let prep = robot.prepare(xi);
    let mut out = Groups {
        labels: plan.labels.clone(),
        ..Groups::default()
    };
    // A nanometre is far below any play: IK against a joint limit may
    // stall a few nanometres off (2.8e-9 m seen) and still be a contact.
    let opts = etalon::ik::Options {
        position_tolerance: 1e-8,
        ..etalon::ik::Options::default()
    };
    for (i, q) in plan.q.iter().enumerate() {
        let label = &plan.labels[plan.group[i]];
        let site = &sites
            .iter()
            .find(|(l, _)| l == label)
            .ok_or_else(|| {
                format!(
                    "planned row {}: site `{label}` is not among those given ({})",
                    i + 1,
                    sites.iter().map(|(l, _)| l.as_str()).collect::<Vec<_>>().join(", ")
                )
            })?
            .1;
        let goal = match site {
            Site::Ball(c) => noisy_point(c, play, rng),
            Site::Plane { point, normal, .. } => {
                let at = robot.pose(&prep, q).pos;
                at - normal * normal.dot(&(at - point)) + normal * gaussian(rng, play)
            }
        };
        let goal = Pose::from_parts(etalon::nalgebra::Matrix3::identity(), goal);
        let solve = |start: &[f64]| etalon::ik::solve(robot, &prep, &goal, start, etalon::ik::Target::Position, &opts);
        // From the planned configuration; where a joint limit stops it
        // there, from up to ten starts within 0.1 rad (m) of it, as a robot
        // is jogged into a socket.
        let mut reached = solve(q);
        for _ in 0..RETRIES {
            if reached.is_ok() {
                break;
            }
            let start: Vec<f64> = q.iter().map(|v| v + rng.random_range(-0.1..0.1)).collect();
            reached = solve(&start).or(reached);
        }
        let reached = reached.map_err(|e| {
            format!(
                "planned row {} (site `{label}`): the robot does not reach it ({e})",
                i + 1
            )
        })?;
        out.group.push(plan.group[i]);
        out.q.push(reached);
        out.lines.push(0);
    }
    Ok(out)
}

/// A simulated classical experiment: the true robot and what was measured.
pub struct Experiment {
    /// The true robot, expressed in the instrument's frame.
    pub truth: Model,
    /// The measured configurations (SI readings).
    pub configs: Vec<Vec<f64>>,
    /// The measurements of the truth at `configs`.
    pub obs: Observations,
}

/// A true robot perturbed from `nominal` by `errors`, seen from an
/// instrument `distance` away ([`instrument_frame`]), measured at `n`
/// configurations within the limits with `noise` (positions, and
/// orientations where `orientation`). Draws from `rng` in that order.
pub fn experiment(
    nominal: &Model,
    errors: &ErrorLevels,
    distance: f64,
    n: usize,
    orientation: bool,
    noise: Sigmas,
    rng: &mut impl Rng,
) -> Experiment {
    let instrument = instrument_frame(distance, rng);
    let truth = in_instrument_frame(&perturb(nominal, errors, rng), &instrument);
    let configs = configurations(nominal, n, rng);
    let obs = measure(
        &etalon::Chain::new(truth.clone()),
        &truth.xi(),
        &configs,
        orientation,
        noise,
        rng,
    );
    Experiment { truth, configs, obs }
}
