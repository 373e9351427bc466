//! What a calibrated model's uncertainty means at the tool: the predicted
//! position standard deviation from the parameters' covariance.

use crate::robot::Robot;
use crate::solve;

/// The standard deviation of a calibrated model's predicted tool position
/// (m): the square root of the trace of its 3 x 3 covariance `J C J^T`, at
/// each configuration, from the covariance `cov` of the parameters.
pub fn position_std<R: Robot>(robot: &R, xi: &[f64], cov: &solve::Covariance, configs: &[Vec<f64>]) -> Vec<f64> {
    let prep = robot.prepare(xi);
    let mut cols = vec![[0.0; 6]; xi.len()];
    let k = cov.index.len();
    let mut j = [vec![0.0; k], vec![0.0; k], vec![0.0; k]];
    let c = cov.matrix.as_slice();
    configs
        .iter()
        .map(|q| {
            robot.pose_param_jacobian(&prep, q, &mut cols);
            for (a, ja) in j.iter_mut().enumerate() {
                for (jc, &i) in ja.iter_mut().zip(&cov.index) {
                    *jc = cols[i][a];
                }
            }
            // sum over x, y, z of j^T C j: each column of C is read once
            // for the three rows, in contiguous memory.
            let mut var = 0.0;
            for (r, col) in c.chunks_exact(k).enumerate() {
                let (mut sx, mut sy, mut sz) = (0.0, 0.0, 0.0);
                for (((m, x), y), z) in col.iter().zip(&j[0]).zip(&j[1]).zip(&j[2]) {
                    sx += m * x;
                    sy += m * y;
                    sz += m * z;
                }
                var += j[0][r] * sx + j[1][r] * sy + j[2][r] * sz;
            }
            var.max(0.0).sqrt()
        })
        .collect()
}

/// The predicted position uncertainty over (at most 200, evenly spread of)
/// `configs`: the summary needs no more, and it stays a small part of the
/// run. `cov` covers robot parameters only.
pub fn predict<R: Robot>(robot: &R, xi: &[f64], cov: &solve::Covariance, configs: &[Vec<f64>]) -> Prediction {
    let step = configs.len().div_ceil(200).max(1);
    let sample: Vec<Vec<f64>> = configs.iter().step_by(step).cloned().collect();
    Prediction::of(&position_std(robot, xi, cov, &sample))
}

/// RMS and largest predicted position standard deviation (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Prediction {
    /// RMS over the configurations.
    pub rms: f64,
    /// Largest.
    pub max: f64,
}

impl Prediction {
    /// Of per-configuration standard deviations.
    pub fn of(std: &[f64]) -> Prediction {
        Prediction {
            rms: (std.iter().map(|v| v * v).sum::<f64>() / std.len().max(1) as f64).sqrt(),
            max: std.iter().cloned().fold(0.0, f64::max),
        }
    }
}
