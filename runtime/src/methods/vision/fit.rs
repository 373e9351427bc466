//! The calibration: the unknowns, the driver's experiment, the result's camera
//! and target.

use crate::calibrate::driver::{Experiment, Finished, Unknowns};
use crate::calibrate::{Calibration, CalibrationError, Settings, robust_sigma};
use crate::methods::classical::Sigmas;
use crate::robot::Robot;
use crate::solve::Problem;
use nalgebra::Vector3;

use super::*;

/// What a vision calibration reports besides the common result.
#[derive(Clone, Debug)]
pub struct VisionFit {
    /// Reprojection RMS (pixels) at the start (after initialisation) and at the end.
    pub reprojection_rms: (f64, f64),
}

/// The estimated intrinsics of a vision calibration ([`INTRINSICS`](crate::camera::INTRINSICS) order).
pub fn intrinsics(cal: &Calibration<VisionFit>) -> [f64; 8] {
    std::array::from_fn(|i| cal.estimate[cal.p + i])
}

/// The estimated target points of a vision calibration (a board's, in its
/// own frame, as given).
pub fn points(cal: &Calibration<VisionFit>) -> Vec<Vector3<f64>> {
    let base = cal.p + 8;
    let n = cal.names.iter().filter(|n| n.starts_with("point[")).count();
    (0..n / 3)
        .map(|j| {
            Vector3::new(
                cal.estimate[base + 3 * j],
                cal.estimate[base + 3 * j + 1],
                cal.estimate[base + 3 * j + 2],
            )
        })
        .collect()
}

/// The estimated pose of the board in the world, `[x, y, z, rx, ry, rz]`
/// (SI, rotation vector), for a board seen by a camera on the robot.
pub fn board_pose(cal: &Calibration<VisionFit>) -> Option<[f64; 6]> {
    let k = cal.names.iter().position(|n| n == "board.x")?;
    Some(std::array::from_fn(|i| cal.estimate[k + i]))
}

/// A vision calibration as the driver sees it.
pub(super) struct VisionExperiment<'a, R: Robot> {
    robot: &'a R,
    data: &'a VisionData,
    setup: &'a Setup,
    unknowns: Unknowns,
}

impl<R: Robot> VisionExperiment<'_, R> {
    /// Reprojection RMS (pixels) at `full`.
    fn rms_px(&self, full: &[f64]) -> f64 {
        rms_at(self.robot, self.data, self.setup, full.to_vec())
    }
}

impl<R: Robot> Experiment for VisionExperiment<'_, R> {
    type Robot = R;
    type Problem<'b>
        = VisionProblem<'b, R>
    where
        Self: 'b;
    type Extra = VisionFit;

    fn robot(&self) -> &R {
        self.robot
    }

    fn unknowns(&self, _settings: &Settings) -> Result<Unknowns, CalibrationError> {
        Ok(self.unknowns.clone())
    }

    fn problem(&self, active: Vec<usize>, full: Vec<f64>, weights: Sigmas) -> VisionProblem<'_, R> {
        VisionProblem {
            robot: self.robot,
            data: self.data,
            mounting: self.setup.mounting,
            active,
            full,
            sigma: weights.pos,
            board_pose: self.setup.board_unknowns(),
        }
    }

    fn has_orientation(&self) -> bool {
        false
    }

    fn default_weights(&self) -> Sigmas {
        Sigmas { pos: 1.0, rot: 1.0 }
    }

    fn estimate_weights(&self, full: &[f64]) -> Sigmas {
        let unit = self.problem(Vec::new(), full.to_vec(), Sigmas { pos: 1.0, rot: 1.0 });
        let mut r = vec![0.0; unit.n_residuals()];
        unit.residuals(&[], &mut r);
        Sigmas {
            pos: robust_sigma(&mut r),
            rot: 1.0,
        }
    }

    fn check_equations(&self, equations: usize, identifiable: usize) -> Result<(), CalibrationError> {
        if equations <= identifiable {
            return Err(CalibrationError::TooFewPixels {
                pixels: equations,
                identifiable,
            });
        }
        Ok(())
    }

    fn implausible_advice(&self) -> &'static str {
        ""
    }

    fn prediction_configs(&self) -> Option<&[Vec<f64>]> {
        // The tool point of a camera on the robot is the camera, which the
        // fit places; a fixed camera sees the target points instead, and the
        // tool frame they hang from is held (the points absorb it).
        (self.setup.mounting == Mounting::OnRobot).then_some(self.data.q.as_slice())
    }

    fn finish(&self, f: &Finished<'_>) -> (VisionFit, Option<String>, Vec<String>) {
        let fit = VisionFit {
            reprojection_rms: (self.rms_px(&self.unknowns.start), self.rms_px(f.estimate)),
        };
        (fit, None, Vec::new())
    }
}

/// Calibrates the robot, the camera and the target from the pixels of
/// `data`, started by the closed forms (`docs/methods.md`, vision).
pub fn calibrate<R: Robot>(
    robot: &R,
    data: &VisionData,
    setup: &Setup,
    settings: &Settings,
) -> Result<Calibration<VisionFit>, CalibrationError> {
    let model = robot.model();
    let mut xi = model.xi();
    let mut notes = Vec::new();
    // Every pose needs a visible point.
    for (i, label) in data.labels.iter().enumerate() {
        if !data.obs.iter().any(|o| o.0 == i) {
            return Err(CalibrationError::NoVisiblePoint { pose: label.clone() });
        }
    }
    let (k0, board) = start(robot, data, setup, &mut xi, &mut notes)?;
    let unknowns = unknowns(model, &xi, setup, k0, board, data.q.len(), notes);
    // Every observation in front of the camera at the start.
    {
        let r = pixel_residuals(robot, data, setup, unknowns.start.clone());
        if let Some(i) = (0..data.obs.len()).find(|&i| r[2 * i] == BEHIND) {
            let o = data.obs[i];
            return Err(CalibrationError::BehindCamera {
                pose: data.labels[o.0].clone(),
                point: o.1 + 1,
                line: o.3,
            });
        }
    }
    let images = VisionExperiment {
        robot,
        data,
        setup,
        unknowns,
    };
    crate::calibrate::calibrate(&images, settings)
}
