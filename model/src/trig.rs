//! Sine and cosine that are exact at multiples of a quarter turn.
//!
//! `cos(pi/2)` in floating point is 6.1e-17, not 0. Constants folded into the
//! generated code and the reference chain use these values so that a fixed
//! alpha of 90 degrees is an exact axis permutation in both.

/// `(sin, cos)` of `angle` (radians), exact where `angle` is within a few ulp of
/// a multiple of pi/2.
pub fn sin_cos_exact(angle: f64) -> (f64, f64) {
    let quarter = std::f64::consts::FRAC_PI_2;
    let k = (angle / quarter).round();
    if k.abs() < 1e6 && (angle - k * quarter).abs() <= 4.0 * f64::EPSILON * angle.abs().max(1.0) {
        match (k as i64).rem_euclid(4) {
            0 => (0.0, 1.0),
            1 => (1.0, 0.0),
            2 => (0.0, -1.0),
            _ => (-1.0, 0.0),
        }
    } else {
        angle.sin_cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn quarter_turns_are_exact() {
        let d = std::f64::consts::PI / 180.0;
        assert_eq!(sin_cos_exact(90.0 * d), (1.0, 0.0));
        assert_eq!(sin_cos_exact(-90.0 * d), (-1.0, 0.0));
        assert_eq!(sin_cos_exact(180.0 * d), (0.0, -1.0));
        assert_eq!(sin_cos_exact(0.0), (0.0, 1.0));
        let (s, c) = sin_cos_exact(0.3);
        assert_eq!((s, c), 0.3f64.sin_cos());
        let (s, _) = sin_cos_exact(90.0 * d + 1e-6);
        assert!(s < 1.0);
    }
}
