//! Four configurations at once: [`F64x4`], the value type of the generated
//! batched kinematics (`poses`), and its `sin_cos`, a polynomial evaluated
//! on all four lanes together where the scalar path calls the library's
//! `sin_cos` once per configuration (that call is most of a scalar FK's
//! cost: docs/kinematics.md, "Batches").
//!
//! The arithmetic is plain lane-wise `f64` arithmetic, the same operations
//! in the same order as the scalar code, so a batch differs from the scalar
//! path only through `sin_cos`: within [`SIN_COS_ULP`] units in the last
//! place of the library's values for angles of magnitude up to
//! [`REDUCED_UP_TO`] (beyond, each lane calls the scalar function). The
//! compiler turns the lane loops into vector instructions; no `unsafe`, no
//! target feature is needed.

use core::ops::{Add, Mul, Neg, Sub};

/// Four `f64` lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct F64x4(pub [f64; LANES]);

/// Configurations per lane group.
pub const LANES: usize = 4;

impl F64x4 {
    /// The same value in every lane.
    #[inline(always)]
    pub const fn splat(v: f64) -> F64x4 {
        F64x4([v; LANES])
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> F64x4 {
        let mut o = self.0;
        for v in &mut o {
            *v = f(*v);
        }
        F64x4(o)
    }

    #[inline(always)]
    fn zip(self, o: F64x4, f: impl Fn(f64, f64) -> f64) -> F64x4 {
        let mut r = self.0;
        for (v, w) in r.iter_mut().zip(o.0) {
            *v = f(*v, w);
        }
        F64x4(r)
    }
}

impl From<f64> for F64x4 {
    #[inline(always)]
    fn from(v: f64) -> F64x4 {
        F64x4::splat(v)
    }
}

macro_rules! binary {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: F64x4) -> F64x4 {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $tr<f64> for F64x4 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: f64) -> F64x4 {
                self.map(|a| a $op o)
            }
        }
        impl $tr<F64x4> for f64 {
            type Output = F64x4;
            #[inline(always)]
            fn $f(self, o: F64x4) -> F64x4 {
                o.map(|b| self $op b)
            }
        }
    };
}

binary!(Add, add, +);
binary!(Sub, sub, -);
binary!(Mul, mul, *);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        self.map(|a| -a)
    }
}

/// Largest error of [`sin_cos_with`] against the library's values, in units in
/// the last place of the larger of |sin| and |cos| (measured over 10^6
/// random angles in [-100, 100] and the quarter turns; the test holds it).
pub const SIN_COS_ULP: f64 = 1.0;

/// Angles up to this magnitude are reduced by three-part Cody-Waite
/// (`pi/2` in three pieces of 33 bits, exact products for `|k| < 2^20`);
/// larger ones take the scalar library path lane by lane.
pub const REDUCED_UP_TO: f64 = 100000.0;

// fdlibm's minimax coefficients on [-pi/4, pi/4] (k_sin.c, k_cos.c).
const S1: f64 = -0.16666666666666632;
const S2: f64 = 0.00833333333332249;
const S3: f64 = -0.0001984126982985795;
const S4: f64 = 2.7557313707070068e-06;
const S5: f64 = -2.5050760253406863e-08;
const S6: f64 = 1.58969099521155e-10;
const C1: f64 = 0.0416666666666666;
const C2: f64 = -0.001388888888887411;
const C3: f64 = 2.480158728947673e-05;
const C4: f64 = -2.7557314351390663e-07;
const C5: f64 = 2.087572321298175e-09;
const C6: f64 = -1.1359647557788195e-11;
// pi/2 = P1 + P2 + P3 (+ P3T), each of 33 significant bits (fdlibm's
// pio2_1, pio2_2, pio2_3), so that k * Pi is exact for |k| < 2^20.
const P1: f64 = 1.5707963267341256;
const P2: f64 = 6.077100506303966e-11;
const P3: f64 = 2.0222662487111665e-21;
const P3T: f64 = 8.4784276603689e-32;

/// `(sin x, cos x)` of one lane on [-pi/4, pi/4] (fdlibm's kernels without
/// the tail correction, whose term is below 2^-60 here).
#[inline(always)]
fn kernel(x: f64) -> (f64, f64) {
    let z = x * x;
    let v = z * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let s = x + v * (S1 + z * r);
    let rc = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * rc);
    (s, c)
}

/// 1.5 * 2^52: adding it rounds an `f64` below 2^51 in magnitude to an
/// integer (to nearest, ties to even), which then sits in the low bits.
const ROUNDER: f64 = 6755399441055744.0;

/// Lane-wise `(sin, cos)`: the quadrant `k` by rounding `x 2/pi` (the
/// rounding constant's trick, so that no lane leaves the vector unit), the
/// reduced angle by three-part Cody-Waite, the two kernels, then the swap
/// and the signs of the quadrant by bit selection; without a branch per
/// lane. A lane beyond [`REDUCED_UP_TO`] (or not finite) is done again by
/// `scalar`, out of line.
#[inline(always)]
pub fn sin_cos_with(x: F64x4, scalar: impl Fn(f64) -> (f64, f64)) -> (F64x4, F64x4) {
    let mut s = [0.0; LANES];
    let mut c = [0.0; LANES];
    for l in 0..LANES {
        let a = x.0[l];
        let shifted = a * core::f64::consts::FRAC_2_PI + ROUNDER;
        let k = shifted - ROUNDER;
        let q = shifted.to_bits();
        let r = ((a - k * P1) - k * P2) - k * P3;
        let r = r - k * P3T;
        let (ks, kc) = kernel(r);
        // Odd quadrants swap sin and cos; quadrants 2, 3 negate sin,
        // quadrants 1, 2 negate cos.
        let swap = (q & 1).wrapping_neg();
        let (ksb, kcb) = (ks.to_bits(), kc.to_bits());
        let sb = (kcb & swap) | (ksb & !swap);
        let cb = (ksb & swap) | (kcb & !swap);
        s[l] = f64::from_bits(sb ^ ((q & 2) << 62));
        c[l] = f64::from_bits(cb ^ ((q.wrapping_add(1) & 2) << 62));
    }
    let mut out = (F64x4(s), F64x4(c));
    if x.0.iter().any(|&v| unreduced(v)) {
        beyond(&x, &mut out, scalar);
    }
    out
}

/// Beyond the reduction's range, or not a number.
#[inline(always)]
fn unreduced(v: f64) -> bool {
    !matches!(
        v.abs().partial_cmp(&REDUCED_UP_TO),
        Some(core::cmp::Ordering::Less | core::cmp::Ordering::Equal)
    )
}

/// The lanes [`sin_cos_with`] does not reduce, by the scalar function.
#[cold]
#[inline(never)]
fn beyond(x: &F64x4, out: &mut (F64x4, F64x4), scalar: impl Fn(f64) -> (f64, f64)) {
    for l in 0..LANES {
        if unreduced(x.0[l]) {
            let (sv, cv) = scalar(x.0[l]);
            out.0.0[l] = sv;
            out.1.0[l] = cv;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulp(v: f64) -> f64 {
        let b = v.abs().max(f64::MIN_POSITIVE);
        f64::from_bits(b.to_bits() + 1) - b
    }

    /// The bound [`SIN_COS_ULP`] holds against std over random angles, the
    /// quarter turns and their neighbours, and beyond the reduction's range.
    #[test]
    fn within_the_stated_ulps_of_the_library() {
        let mut worst: f64 = 0.0;
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut angles: Vec<f64> = (0..1_000_000).map(|_| 200.0 * next() - 100.0).collect();
        for k in -400..=400 {
            let q = k as f64 * core::f64::consts::FRAC_PI_2;
            angles.extend([
                q,
                f64::from_bits(q.to_bits() + 1),
                f64::from_bits(q.to_bits().wrapping_sub(1)),
            ]);
        }
        angles.extend([0.0, -0.0, 1e-300, -1e-12, 3.0e5, -7.5e7, 1e300]);
        for chunk in angles.chunks(4) {
            let mut x = [0.0; 4];
            x[..chunk.len()].copy_from_slice(chunk);
            let (s, c) = sin_cos_with(F64x4(x), |v| v.sin_cos());
            for (l, &a) in chunk.iter().enumerate() {
                let (ws, wc) = a.sin_cos();
                let scale = ulp(ws.abs().max(wc.abs()));
                worst = worst.max((s.0[l] - ws).abs() / scale).max((c.0[l] - wc).abs() / scale);
            }
        }
        assert!(worst <= SIN_COS_ULP, "worst {worst} ulp");
        // Not finite: as the library.
        let (s, c) = sin_cos_with(F64x4([f64::NAN, f64::INFINITY, 0.5, 1.0]), |v| v.sin_cos());
        assert!(s.0[0].is_nan() && s.0[1].is_nan() && c.0[1].is_nan());
        assert!(
            (s.0[2] - 0.5f64.sin()).abs() <= 2.0 * ulp(0.5f64.cos()) && (c.0[3] - 1.0f64.cos()).abs() <= 2.0 * ulp(1.0)
        );
    }

    #[test]
    fn arithmetic_is_the_scalar_arithmetic_lane_by_lane() {
        let a = F64x4([1.0, -2.0, 0.5, 3.0]);
        let b = F64x4([0.25, 4.0, -1.0, 2.0]);
        assert_eq!((a * b + 2.0 - b).0, [2.0, -10.0, 2.5, 6.0]);
        assert_eq!((-a * 0.5).0, [-0.5, 1.0, -0.25, -1.5]);
        assert_eq!((1.0 - a).0, [0.0, 3.0, 0.5, -2.0]);
        assert_eq!(F64x4::from(2.0), F64x4::splat(2.0));
    }
}
