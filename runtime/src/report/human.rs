//! Lengths and angles as a person reads them: lengths in mm (um below
//! 0.01 mm), angles in degrees (mrad below 0.1 degree), four significant
//! digits, the unit after the number.
//!
//! ```
//! use etalon::report::human::{angle, length};
//! assert_eq!(length(0.000067), "0.06700 mm");
//! assert_eq!(length(2.105068), "2105 mm");
//! assert_eq!(length(7.6e-6), "7.600 um");
//! assert_eq!(angle(1.0f64.to_radians()), "1.000 deg");
//! assert_eq!(angle(0.000157), "0.1570 mrad");
//! ```

/// `x` to `digits` significant digits (no exponent; integers above).
pub fn significant(x: f64, digits: i32) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let magnitude = x.abs().log10().floor() as i32;
    let decimals = (digits - 1 - magnitude).max(0) as usize;
    // Rounding can carry into the next power of ten (9.9996 -> 10.000).
    let text = format!("{x:.decimals$}");
    let rounded: f64 = text.parse().unwrap_or(x);
    if decimals > 0 && rounded.abs().log10().floor() as i32 > magnitude {
        let decimals = decimals - 1;
        return format!("{x:.decimals$}");
    }
    text
}

/// A length in metres, in mm (um below 0.01 mm), four significant digits.
pub fn length(metres: f64) -> String {
    let mm = metres * 1e3;
    if mm != 0.0 && mm.abs() < 0.01 {
        format!("{} um", significant(mm * 1e3, 4))
    } else {
        format!("{} mm", significant(mm, 4))
    }
}

/// An angle in radians, in degrees (mrad below 0.1 degree), four
/// significant digits.
pub fn angle(radians: f64) -> String {
    let deg = radians.to_degrees();
    if deg != 0.0 && deg.abs() < 0.1 {
        format!("{} mrad", significant(radians * 1e3, 4))
    } else {
        format!("{} deg", significant(deg, 4))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_significant_digits_in_the_unit_a_person_reads() {
        assert_eq!(length(0.0), "0 mm");
        assert_eq!(length(9.99996e-6), "10.00 um");
        assert_eq!(length(0.0999996e-3), "0.1000 mm");
        assert_eq!(length(-0.001349), "-1.349 mm");
        assert_eq!(length(1.2345678), "1235 mm");
        assert_eq!(significant(9.99996, 4), "10.00");
        assert_eq!(significant(0.012345, 3), "0.0123");
        assert_eq!(angle(58.09315f64.to_radians()), "58.09 deg");
        assert_eq!(angle(0.2f64.to_radians()), "0.2000 deg");
        assert_eq!(angle(9.0224e-3f64.to_radians()), "0.1575 mrad");
    }
}
