//! What etalon assumes where it is told nothing, defined once: the noise of
//! a tracker and of a camera and the play of a contact (simulation,
//! planning, the expected accuracy of `identify`), a plan's distance from
//! the joint limits, the weights of an analysis made before any
//! data, and the seed of the random configurations drawn where none are
//! given.

use crate::calibrate::Sigmas;

/// A tracker's position noise: 0.05 mm per coordinate (m).
pub const TRACKER_NOISE_POS: f64 = 0.05e-3;

/// A tracker's orientation noise: 0.01 degree per component (degrees).
pub const TRACKER_NOISE_ROT_DEG: f64 = 0.01;

/// The play of a contact (ball joint, plane, common pose): 0.01 mm (m).
pub const CONTACT_PLAY: f64 = 0.01e-3;

/// The orientation play of a self-calibration's common pose: 0.002 degree
/// (degrees).
pub const SELF_NOISE_ROT_DEG: f64 = 0.002;

/// A camera's pixel noise where none is stated (simulating, planning
/// images): 0.2 px per coordinate.
pub const PIXEL_NOISE: f64 = 0.2;

/// How far a plan keeps from the joint limits: 5 degrees (degrees).
pub const PLAN_MARGIN_DEG: f64 = 5.0;

/// The weights of an identifiability analysis before any data, and a fit's
/// first weights: 1 mm per position coordinate, 1 mrad per orientation
/// component.
pub const ANALYSIS_WEIGHTS: Sigmas = Sigmas { pos: 1e-3, rot: 1e-3 };

/// The seed of the random configurations drawn where the user gives none
/// (the design `identify` analyses, the poses `compensate` registers on).
pub const DESIGN_SEED: u64 = 7;

/// A tracker's noise, position and orientation (SI).
pub fn tracker_noise() -> Sigmas {
    Sigmas {
        pos: TRACKER_NOISE_POS,
        rot: TRACKER_NOISE_ROT_DEG.to_radians(),
    }
}
