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

/// How far past the largest predicted deviation at the measured
/// configurations a new configuration's may go before it is flagged as
/// beyond what the calibration measured.
pub const EXTRAPOLATION: f64 = 2.0;

/// What a calibrated robot file's `uncertainty:` says of new
/// configurations: the predicted position deviation of each, and whether
/// it lies beyond what the calibration measured (docs/methods.md, "Where a
/// calibration extrapolates").
#[derive(Clone, Debug)]
pub struct Forecast {
    cov: solve::Covariance,
    measured: f64,
}

impl Forecast {
    /// The forecast of a robot file that carries its calibration's
    /// uncertainty; `None` for one that does not (a nominal table).
    pub fn of(model: &crate::model::Model) -> Option<Forecast> {
        let u = model.uncertainty.as_ref()?;
        let free = model.free_names();
        let index: Vec<usize> = u
            .parameters
            .iter()
            .filter_map(|n| free.iter().position(|f| f == n))
            .collect();
        if index.len() != u.parameters.len() {
            return None;
        }
        let n = index.len();
        let matrix = nalgebra::DMatrix::from_fn(n, n, |i, j| u.covariance[i][j]);
        Some(Forecast {
            cov: solve::Covariance { index, matrix },
            measured: u.measured,
        })
    }

    /// The largest predicted position deviation at the configurations the
    /// calibration measured (m).
    pub fn measured(&self) -> f64 {
        self.measured
    }

    /// The predicted position deviation (m) at each of `configs` (SI) of
    /// `robot` at its parameters `xi`.
    pub fn std<R: Robot>(&self, robot: &R, xi: &[f64], configs: &[Vec<f64>]) -> Vec<f64> {
        position_std(robot, xi, &self.cov, configs)
    }

    /// Whether a predicted deviation lies beyond what the calibration
    /// measured: more than [`EXTRAPOLATION`] times its largest there.
    pub fn beyond(&self, std: f64) -> bool {
        std > EXTRAPOLATION * self.measured
    }
}

/// The uncertainty a calibrated robot file carries: the covariance of the
/// robot parameters `cov` covers (indices into `names`) and the largest
/// predicted deviation at the measured configurations; `None` without
/// them or past [`crate::model::uncertainty::MAX_PARAMETERS`].
pub fn file_uncertainty(
    cov: Option<&solve::Covariance>,
    names: &[String],
    p: usize,
    predicted: Option<Prediction>,
) -> Option<crate::model::Uncertainty> {
    let cov = cov?.restricted(|k| k < p)?;
    let measured = predicted?.max;
    let n = cov.index.len();
    if n > crate::model::uncertainty::MAX_PARAMETERS || measured.is_nan() || measured <= 0.0 {
        return None;
    }
    Some(crate::model::Uncertainty {
        parameters: cov.index.iter().map(|&k| names[k].clone()).collect(),
        covariance: (0..n).map(|i| (0..n).map(|j| cov.matrix[(i, j)]).collect()).collect(),
        measured,
    })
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

/// What the model cannot explain, against the noise the weights assume: a
/// chi-square test of the weighted residuals, and the error to expect on new
/// poses (docs/methods.md, "Lack of fit").
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LackOfFit {
    /// Residual degrees of freedom: measurement rows minus identified unknowns.
    pub dof: usize,
    /// chi^2 / dof of the weighted residuals (the a posteriori variance factor).
    pub chi2_per_dof: f64,
    /// Probability of a chi^2 at least this large were the model right and the
    /// stated noise true; `None` where the noise was estimated from these
    /// residuals (then the two cannot be told apart).
    pub p_value: Option<f64>,
    /// Position scatter per coordinate beyond the stated noise (m), where the
    /// test finds some (p < 0.01).
    pub unexplained_pos: Option<f64>,
    /// Residual position scatter per coordinate (m): noise and lack of fit.
    pub residual_pos: f64,
    /// Expected RMS (3D) of the position error of a new pose measured with the
    /// same instrument: the residual scatter and the parameter uncertainty (m).
    pub expected_new_pos_rms: f64,
}

impl LackOfFit {
    /// From the variance factor of a fit on `dof` degrees of freedom whose
    /// position weight was `sigma_pos` (m per coordinate), stated by the user
    /// or (`estimated`) taken from the residuals, and its predicted parameter
    /// uncertainty at the tool.
    pub fn new(
        variance_factor: f64,
        dof: usize,
        sigma_pos: f64,
        estimated: bool,
        predicted: Option<Prediction>,
    ) -> Option<LackOfFit> {
        if dof == 0 || !variance_factor.is_finite() {
            return None;
        }
        let p_value = (!estimated).then(|| chi_square_tail(variance_factor * dof as f64, dof as f64));
        let unexplained_pos = match p_value {
            Some(p) if p < 0.01 && variance_factor > 1.0 => Some(sigma_pos * (variance_factor - 1.0).sqrt()),
            _ => None,
        };
        let residual_pos = sigma_pos * variance_factor.sqrt();
        let param = predicted.map_or(0.0, |p| p.rms);
        Some(LackOfFit {
            dof,
            chi2_per_dof: variance_factor,
            p_value,
            unexplained_pos,
            residual_pos,
            expected_new_pos_rms: (3.0 * residual_pos * residual_pos + param * param).sqrt(),
        })
    }
}

/// P(X >= x) for X ~ chi^2(k): Wilson and Hilferty's cube-root normal
/// approximation (good to a few per cent of p down to 1e-6 for k >= 10,
/// which is all a verdict at 1 % needs).
pub fn chi_square_tail(x: f64, k: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let s = 2.0 / (9.0 * k);
    let z = ((x / k).cbrt() - (1.0 - s)) / s.sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// The complementary error function (Abramowitz and Stegun 7.1.26, absolute
/// error below 1.5e-7).
fn erfc(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs());
    let poly =
        t * (0.254_829_592 + t * (-0.284_496_736 + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let e = poly * (-x * x).exp();
    if x >= 0.0 { e } else { 2.0 - e }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi_square_tail_matches_tables() {
        // chi^2(100): P(X >= 124.342) = 0.05, P(X >= 135.807) = 0.01.
        assert!((chi_square_tail(124.342, 100.0) - 0.05).abs() < 0.002);
        assert!((chi_square_tail(135.807, 100.0) - 0.01).abs() < 0.001);
        // The median of chi^2(k) is about k (1 - 2 / (9k))^3.
        assert!((chi_square_tail(99.33, 100.0) - 0.5).abs() < 0.01);
    }

    #[test]
    fn lack_of_fit_is_found_only_beyond_the_noise() {
        // Residuals at the stated noise: nothing unexplained.
        let ok = LackOfFit::new(1.03, 500, 1e-5, false, None).unwrap();
        assert!(ok.unexplained_pos.is_none() && ok.p_value.unwrap() > 0.1);
        // Twice the variance: sigma * sqrt(2 - 1) unexplained.
        let bad = LackOfFit::new(2.0, 500, 1e-5, false, None).unwrap();
        assert!((bad.unexplained_pos.unwrap() - 1e-5).abs() < 1e-12);
        // Estimated noise: no test, but the expected error on new poses.
        let est = LackOfFit::new(1.0, 500, 1e-5, true, Some(Prediction { rms: 4e-6, max: 5e-6 })).unwrap();
        assert!(est.p_value.is_none() && est.unexplained_pos.is_none());
        assert!((est.expected_new_pos_rms - (3e-10f64 + 16e-12).sqrt()).abs() < 1e-12);
    }
}
