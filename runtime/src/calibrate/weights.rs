//! The weights of the residual blocks: robust estimates from residuals, how
//! much a new estimate matters to a fit, and weights settled on a linear
//! model before the first fit.

use crate::calibrate::Settings;
use crate::calibrate::regressor::RegressorParts;

/// Measurement standard deviations (SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sigmas {
    /// Of each position coordinate, metres.
    pub pos: f64,
    /// Of each orientation component, radians.
    pub rot: f64,
}

/// How much re-estimated weights differ from those a fit used, as far as
/// the fit is concerned: with the plain loss only the ratio of position to
/// orientation weights moves the estimate (a common factor scales the cost,
/// not its minimum, nor the reported deviations), so one weight never calls
/// for a refit; a robust loss's threshold is in whitened units, so there
/// each weight counts.
pub fn weight_change(used: Sigmas, new: Sigmas, two_weights: bool, plain_loss: bool) -> f64 {
    match (plain_loss, two_weights) {
        (true, false) => 0.0,
        (true, true) => ((new.pos / new.rot) / (used.pos / used.rot)).ln().abs(),
        (false, _) => (new.pos / used.pos).ln().abs().max((new.rot / used.rot).ln().abs()),
    }
}

/// Robust standard deviation: 1.4826 times the median absolute value.
pub fn robust_sigma(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    for x in v.iter_mut() {
        *x = x.abs();
    }
    // The median by selection (linear time), not by sorting.
    let (n, mid) = (v.len(), v.len() / 2);
    let (below, &mut upper, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
    let med = if n.is_multiple_of(2) {
        let lower = below.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    } else {
        upper
    };
    1.4826 * med
}

/// The weights estimated at the solution of the linear model at the
/// regressor's point (`parts`) over the parameters `kept` (`estimate`
/// gives the robust weights of the residuals at a parameter vector), iterated until
/// they reproduce themselves: solution and residuals for given weights cost
/// one small triangular solve and one pose per observation, where a refit
/// costs linearisations. Given weights (`settings`) stay as given. The fit
/// that follows re-estimates the weights at its end (the linear model is
/// not the robot), so a poor linear model costs a pass, not accuracy.
pub fn settle_weights(
    parts: &RegressorParts,
    kept: &[usize],
    start: Sigmas,
    settings: &Settings,
    orientation: bool,
    estimate: impl Fn(&[f64]) -> Sigmas,
) -> Sigmas {
    let mut sigmas = start;
    for _ in 0..10 {
        let (t, _) = parts.first_factor(kept, sigmas);
        let Some(dx) = t.r().solve_upper_triangular(&-t.qtb()) else {
            break;
        };
        let mut xi = parts.xi().to_vec();
        for (k, &c) in kept.iter().enumerate() {
            xi[c] += dx[k];
        }
        if xi.iter().any(|v| !v.is_finite()) {
            break;
        }
        let new = settings.weights_from(estimate(&xi), orientation, sigmas);
        let change = weight_change(sigmas, new, orientation, true);
        sigmas = new;
        if change < 0.01 {
            break;
        }
    }
    sigmas
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The robust scale is 1.4826 times the median absolute value, for odd
    /// and even counts (the mean of the two middle values), whatever the
    /// order of the input.
    #[test]
    fn robust_sigma_is_the_scaled_median_absolute_value() {
        let mut odd = vec![3.0, -1.0, 7.0, -2.0, 5.0];
        assert_eq!(robust_sigma(&mut odd), 1.4826 * 3.0);
        let mut even = vec![-4.0, 1.0, 10.0, -2.0, 3.0, -8.0];
        assert_eq!(robust_sigma(&mut even), 1.4826 * 3.5);
        let mut many: Vec<f64> = (0..1001).map(|i| ((i * 7919) % 1001) as f64 - 500.0).collect();
        assert_eq!(robust_sigma(&mut many), 1.4826 * 250.0);
        assert_eq!(robust_sigma(&mut []), 0.0);
    }
}
