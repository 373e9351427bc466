//! Random designs of the grouped methods: configurations holding the tool
//! point in ball joints, on planes, or at one pose reached several ways,
//! drawn within the joint limits. `etalon identify` analyses a method on
//! them before any data exist (noise-free); the simulator (`etalon-sim`)
//! measures a true robot on them, with the seat's play.

use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, Normal, UnitSphere};

use super::random_configurations as configurations;
use crate::calibrate::Sigmas;
use crate::data::Groups;
use crate::methods::constrained::Constraint;
use crate::pose::{Pose, exp_so3, perpendiculars};
use crate::robot::Robot;

/// A zero-mean normal draw of standard deviation `s`; none at all (0, the
/// generator untouched) where `s` is not positive, so that a noise-free
/// design draws the configurations a noisy one of the same seed does.
pub fn gaussian(rng: &mut impl Rng, s: f64) -> f64 {
    if s > 0.0 {
        Normal::new(0.0, s).map_or(0.0, |d| d.sample(rng))
    } else {
        0.0
    }
}

/// `p` moved by [`gaussian`] noise of `sigma` on each coordinate.
pub fn noisy_point(p: &Vector3<f64>, sigma: f64, rng: &mut impl Rng) -> Vector3<f64> {
    p + Vector3::new(gaussian(rng, sigma), gaussian(rng, sigma), gaussian(rng, sigma))
}

/// How hard to look for another configuration.
struct Search {
    target: crate::ik::Target,
    /// Least distance from the configurations already found.
    spread: f64,
    tries: usize,
}

/// Readings reaching `goal` on `robot` from a random start within the
/// limits, at least `spread` (rad or m, Euclidean) away from each of
/// `others`; `None` after `tries` failed attempts.
fn reach<R: Robot>(
    robot: &R,
    prep: &R::Prepared,
    goal: &Pose,
    others: &[Vec<f64>],
    search: &Search,
    rng: &mut impl Rng,
) -> Option<Vec<f64>> {
    let opts = crate::ik::Options::default();
    let Search { target, spread, tries } = *search;
    for _ in 0..tries {
        let q0 = configurations(robot.model(), 1, rng).remove(0);
        if let Ok(q) = crate::ik::solve(robot, prep, goal, &q0, target, &opts) {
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
        target: crate::ik::Target::Position,
        spread: 0.3,
        tries: 60,
    };
    let mut members: Vec<Vec<f64>> = Vec::new();
    while members.len() < n {
        let goal = Pose::from_parts(nalgebra::Matrix3::identity(), noisy_point(centre, play, rng));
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
            let point = centre + s * u + t * v + n * gaussian(rng, play);
            let goal = Pose::from_parts(nalgebra::Matrix3::identity(), point);
            let search = Search {
                target: crate::ik::Target::Position,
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
        crate::ik::Target::Pose
    } else {
        crate::ik::Target::Position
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
            let dw = Vector3::new(
                gaussian(rng, noise.rot),
                gaussian(rng, noise.rot),
                gaussian(rng, noise.rot),
            );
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
