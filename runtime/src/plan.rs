//! Planning an experiment: configurations to measure before any data
//! exist, drawn within the joint limits. The identifiability of a method
//! on such a design (`calibrate::design_identifiability`) and the accuracy
//! to expect from it (`calibrate::RegressorParts::expected_accuracy`) are
//! computed on them; the simulator (`etalon-sim`) measures them.

use rand::Rng;

use crate::model::Model;

/// `n` readings drawn uniformly within the joint limits (SI).
pub fn random_configurations(model: &Model, n: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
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
