//! The simulator: a "true" robot from the nominal one plus seeded random
//! errors, configurations within the joint limits, and measurements with
//! Gaussian noise in an instrument frame somewhere in the room. For tests,
//! demos and for planning an experiment (how many poses, which noise).

use nalgebra::Vector3;
use rand::Rng;
use rand_distr::{Distribution, Normal, UnitSphere};

use crate::data::Observations;
use crate::methods::classical::Sigmas;
use crate::model::{Model, ParamKind, ParamRef, Unit};
use crate::pose::{Pose, exp_so3};
use crate::robot::Robot;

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
    let all_free = ParamKind::FRAME6
        .iter()
        .all(|k| model.free_params().any(|p| p.at == ParamRef::Base(*k)));
    if !all_free {
        return m;
    }
    let b = &model.base;
    let base = instrument.compose(&Pose::khalil(b.gamma, b.b, b.alpha, b.d, b.theta, b.r));
    for (k, v) in ParamKind::FRAME6.iter().zip(base.to_khalil()) {
        m.set_value(ParamRef::Base(*k), v);
    }
    m
}

/// `n` readings drawn uniformly within the joint limits (SI).
pub fn configurations(model: &Model, n: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    let limits = model.reading_limits();
    (0..n)
        .map(|_| {
            limits
                .iter()
                .map(|&(lo, hi)| if hi > lo { rng.random_range(lo..=hi) } else { lo })
                .collect()
        })
        .collect()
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
    let prep = robot.prepare(xi);
    let mut obs = Observations::default();
    for q in configs {
        let t = robot.pose(&prep, q);
        let dp = Vector3::new(gauss(rng, noise.pos), gauss(rng, noise.pos), gauss(rng, noise.pos));
        obs.pos.push(t.pos + dp);
        if orientation {
            let dw = Vector3::new(gauss(rng, noise.rot), gauss(rng, noise.rot), gauss(rng, noise.rot));
            obs.rot.push(exp_so3(&dw) * t.rot);
        }
        obs.q.push(q.clone());
        obs.lines.push(0);
    }
    obs
}
