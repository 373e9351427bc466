//! Perturbed robots and their measurements: Gaussian noise in an
//! instrument frame somewhere in the room, contacts with balls and planes,
//! dockings in one pose.

use etalon::model::FrameRef;
use etalon::nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, Normal, UnitSphere};

use etalon::Robot;
use etalon::data::{Groups, Observations};
use etalon::methods::classical::Sigmas;
use etalon::methods::constrained::Constraint;
use etalon::model::{Model, ParamRef, Unit};
use etalon::plan::random_configurations as configurations;
use etalon::pose::{Pose, exp_so3, perpendiculars};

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

fn gauss(rng: &mut impl Rng, s: f64) -> f64 {
    if s > 0.0 {
        Normal::new(0.0, s).map_or(0.0, |d| d.sample(rng))
    } else {
        0.0
    }
}

/// The nominal model with every free parameter perturbed.
pub fn perturb(model: &Model, levels: &ErrorLevels, rng: &mut impl Rng) -> Model {
    let mut m = model.clone();
    let free: Vec<ParamRef> = model.free_params().map(|p| p.at).collect();
    for at in free {
        let v = m.value(at);
        let e = match at.kind().unit() {
            Unit::Length => gauss(rng, levels.length),
            Unit::Angle => gauss(rng, levels.angle),
            Unit::Ratio => v * gauss(rng, levels.gear),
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
        obs.pos[i] += Vector3::new(gauss(rng, noise.pos), gauss(rng, noise.pos), gauss(rng, noise.pos));
        if orientation {
            let dw = Vector3::new(gauss(rng, noise.rot), gauss(rng, noise.rot), gauss(rng, noise.rot));
            obs.rot[i] = exp_so3(&dw) * obs.rot[i];
        }
    }
    obs
}

/// Readings reaching `goal` on `robot` from a random start within the
/// limits, at least `spread` (rad or m, Euclidean) away from each of
/// `others`; `None` after `tries` failed attempts.
/// How hard to look for another configuration.
struct Search {
    target: etalon::ik::Target,
    /// Least distance from the configurations already found.
    spread: f64,
    tries: usize,
}

fn reach<R: Robot>(
    robot: &R,
    prep: &R::Prepared,
    goal: &Pose,
    others: &[Vec<f64>],
    search: &Search,
    rng: &mut impl Rng,
) -> Option<Vec<f64>> {
    let opts = etalon::ik::Options::default();
    let Search { target, spread, tries } = *search;
    for _ in 0..tries {
        let q0 = configurations(robot.model(), 1, rng).remove(0);
        if let Ok(q) = etalon::ik::solve(robot, prep, goal, &q0, target, &opts) {
            let far = others
                .iter()
                .all(|o| o.iter().zip(&q).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt() > spread);
            if far {
                return Some(q);
            }
        }
    }
    None
}

fn noisy_point(p: &Vector3<f64>, sigma: f64, rng: &mut impl Rng) -> Vector3<f64> {
    p + Vector3::new(gauss(rng, sigma), gauss(rng, sigma), gauss(rng, sigma))
}

/// The true constraint a simulated group was drawn on (what the seat's play
/// scatters the tool around).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Seat {
    /// A ball joint's centre.
    Ball(Vector3<f64>),
    /// A plane through `point` with unit `normal`.
    Plane {
        /// A point of the plane.
        point: Vector3<f64>,
        /// Its unit normal.
        normal: Vector3<f64>,
    },
}

/// Configurations of `robot` (the truth) holding its end effector in
/// `n_groups` ball joints, `per_group` each; the seat of the ball has a
/// play of `play` (m, Gaussian per coordinate).
pub fn ball_groups<R: Robot>(
    robot: &R,
    xi: &[f64],
    n_groups: usize,
    per_group: usize,
    play: f64,
    rng: &mut impl Rng,
) -> Result<(Groups, Vec<Seat>), String> {
    let prep = robot.prepare(xi);
    let mut g = Groups::default();
    let mut seats = Vec::new();
    for b in 0..n_groups {
        // A centre near the edge of the workspace may not have enough
        // distinct configurations: draw another one.
        let mut members: Vec<Vec<f64>> = Vec::new();
        let mut centre = Vector3::zeros();
        for _centre_try in 0..20 {
            centre = robot.pose(&prep, &configurations(robot.model(), 1, rng)[0]).pos;
            members = seat_ball(robot, &prep, &centre, per_group, play, rng);
            if members.len() == per_group {
                break;
            }
        }
        if members.len() < per_group {
            return Err(format!(
                "could not find {per_group} distinct configurations for ball {}",
                b + 1
            ));
        }
        g.push_group((b + 1).to_string(), members);
        seats.push(Seat::Ball(centre));
    }
    Ok((g, seats))
}

/// Configurations of `robot` (the truth) holding its end effector in a ball
/// joint at each of `centres` (a plate of sockets at known spacing),
/// `per_group` each, with a play of `play` (m); an error naming the ball
/// where its centre is out of reach.
pub fn ball_groups_at<R: Robot>(
    robot: &R,
    xi: &[f64],
    centres: &[Vector3<f64>],
    per_group: usize,
    play: f64,
    rng: &mut impl Rng,
) -> Result<Groups, String> {
    let prep = robot.prepare(xi);
    let mut g = Groups::default();
    for (b, centre) in centres.iter().enumerate() {
        let members = seat_ball(robot, &prep, centre, per_group, play, rng);
        if members.len() < per_group {
            return Err(format!(
                "ball {} at {centre:?}: only {} of {per_group} distinct configurations reach it",
                b + 1,
                members.len()
            ));
        }
        g.push_group((b + 1).to_string(), members);
    }
    Ok(g)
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
                at - normal * normal.dot(&(at - point)) + normal * gauss(rng, play)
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

/// Up to `n` distinct configurations seating the end effector at `centre`.
fn seat_ball<R: Robot>(
    robot: &R,
    prep: &R::Prepared,
    centre: &Vector3<f64>,
    n: usize,
    play: f64,
    rng: &mut impl Rng,
) -> Vec<Vec<f64>> {
    let search = Search {
        target: etalon::ik::Target::Position,
        spread: 0.3,
        tries: 60,
    };
    let mut members: Vec<Vec<f64>> = Vec::new();
    while members.len() < n {
        let goal = Pose::from_parts(etalon::nalgebra::Matrix3::identity(), noisy_point(centre, play, rng));
        match reach(robot, prep, &goal, &members, &search, rng) {
            Some(q) => members.push(q),
            None => break,
        }
    }
    members
}

/// Configurations touching `n_groups` planes with the tool tip, `per_group`
/// each, at points within 150 mm of a reachable point; `play` (m) along the
/// normal.
pub fn plane_groups<R: Robot>(
    robot: &R,
    xi: &[f64],
    n_groups: usize,
    per_group: usize,
    play: f64,
    rng: &mut impl Rng,
) -> Result<(Groups, Vec<Seat>), String> {
    let prep = robot.prepare(xi);
    let mut g = Groups::default();
    let mut seats = Vec::new();
    for k in 0..n_groups {
        let centre = robot.pose(&prep, &configurations(robot.model(), 1, rng)[0]).pos;
        let n: [f64; 3] = UnitSphere.sample(rng);
        let n = Vector3::from(n);
        let (u, v) = perpendiculars(&n);
        let mut members: Vec<Vec<f64>> = Vec::new();
        let mut attempts = 0;
        while members.len() < per_group {
            attempts += 1;
            if attempts > 20 * per_group {
                return Err(format!("could not reach {per_group} points of plane {}", k + 1));
            }
            let (s, t) = (rng.random_range(-0.15..0.15), rng.random_range(-0.15..0.15));
            let point = centre + s * u + t * v + n * gauss(rng, play);
            let goal = Pose::from_parts(etalon::nalgebra::Matrix3::identity(), point);
            let search = Search {
                target: etalon::ik::Target::Position,
                spread: 0.05,
                tries: 10,
            };
            if let Some(q) = reach(robot, &prep, &goal, &members, &search, rng) {
                members.push(q);
            }
        }
        g.push_group((k + 1).to_string(), members);
        seats.push(Seat::Plane {
            point: centre,
            normal: n,
        });
    }
    Ok((g, seats))
}

/// Groups of configurations reaching one end-effector pose (or position):
/// other inverse-kinematics branches of a 6-axis arm (elbow, wrist flip),
/// or self-motion of a redundant arm, each at least 0.5 rad from the
/// others; the docking repeats to within `noise` (m, rad).
pub fn same_pose_groups<R: Robot>(
    robot: &R,
    xi: &[f64],
    n_groups: usize,
    per_group: usize,
    orientation: bool,
    noise: Sigmas,
    rng: &mut impl Rng,
) -> Result<Groups, String> {
    let prep = robot.prepare(xi);
    let target = if orientation {
        etalon::ik::Target::Pose
    } else {
        etalon::ik::Target::Position
    };
    let mut g = Groups::default();
    let mut k = 0;
    let mut attempts = 0;
    while k < n_groups {
        attempts += 1;
        if attempts > 10 * n_groups {
            return Err(format!(
                "could not find {n_groups} poses reachable in {per_group} distinct configurations"
            ));
        }
        let qa = configurations(robot.model(), 1, rng).remove(0);
        let pose = robot.pose(&prep, &qa);
        let mut members = vec![qa];
        while members.len() < per_group {
            let dw = Vector3::new(gauss(rng, noise.rot), gauss(rng, noise.rot), gauss(rng, noise.rot));
            let goal = Pose::from_parts(exp_so3(&dw) * pose.rot, noisy_point(&pose.pos, noise.pos, rng));
            match reach(
                robot,
                &prep,
                &goal,
                &members,
                &Search {
                    target,
                    spread: 0.5,
                    tries: 40,
                },
                rng,
            ) {
                Some(q) => members.push(q),
                None => break,
            }
        }
        if members.len() < per_group {
            continue;
        }
        g.push_group((k + 1).to_string(), members);
        k += 1;
    }
    Ok(g)
}
/// Configurations of `robot` (the truth) in `n_groups` groups of
/// `per_group` that share `constraint`: balls or planes with the seat's play
/// `noise.pos`, or common poses docked to within `noise`; with the true
/// seats (none for the same pose).
pub fn grouped<R: Robot>(
    robot: &R,
    xi: &[f64],
    constraint: Constraint,
    n_groups: usize,
    per_group: usize,
    noise: Sigmas,
    rng: &mut impl Rng,
) -> Result<(Groups, Vec<Seat>), String> {
    match constraint {
        Constraint::Ball => ball_groups(robot, xi, n_groups, per_group, noise.pos, rng),
        Constraint::Plane => plane_groups(robot, xi, n_groups, per_group, noise.pos, rng),
        Constraint::Same { orientation } => {
            same_pose_groups(robot, xi, n_groups, per_group, orientation, noise, rng).map(|g| (g, Vec::new()))
        }
    }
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
