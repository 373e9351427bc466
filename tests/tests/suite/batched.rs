//! The batched FK (`poses`, four configurations per lane group) against the
//! scalar one (`pose`) of every shipped robot: the same arithmetic, with a
//! lane-wise `sin_cos` within 1 ulp of the library's, so the poses agree to
//! rounding; any batch length, a short last chunk included.

use etalon::Robot;
use etalon_robots::*;
use etalon_tests::{perturbed_xi, random_readings, rng};

macro_rules! check {
    ($ty:ty, $n:expr) => {{
        let model = <$ty>::robot_model();
        let mut r = rng(9);
        let xi: [f64; <$ty>::P] = perturbed_xi(model, &mut r).try_into().unwrap();
        let prep = <$ty>::prepare(&xi);
        let mut worst: (f64, f64) = (0.0, 0.0);
        for len in [0usize, 1, 3, 4, 5, 1003] {
            let mut qs: Vec<[f64; $n]> = (0..len)
                .map(|_| random_readings(model, &mut r).try_into().unwrap())
                .collect();
            // Angles past several turns take the same path.
            if let Some(q) = qs.first_mut() {
                q[0] += 40.0;
            }
            let mut out = vec![etalon::Pose::identity(); len];
            prep.poses(&qs, &mut out);
            for (q, batched) in qs.iter().zip(&out) {
                let one = prep.pose(q);
                let scale = 1.0 + one.pos.norm();
                worst.0 = worst.0.max((batched.rot - one.rot).amax());
                worst.1 = worst.1.max((batched.pos - one.pos).amax() / scale);
            }
        }
        // A few ulps of the unit entries and of the reach.
        assert!(
            worst.0 <= 2e-15 && worst.1 <= 2e-15,
            "{}: rotation {:e}, position {:e}",
            stringify!($ty),
            worst.0,
            worst.1
        );
        assert_eq!(Robot::n_readings(&<$ty>::default()), $n);
        worst
    }};
}

#[test]
fn batched_poses_equal_the_scalar_ones_to_rounding() {
    let w = [
        check!(Puma560, 6),
        check!(Panda, 7),
        check!(Ur5e, 6),
        check!(Iiwa7, 7),
        check!(Irb120, 6),
        check!(Meca500, 6),
        check!(Rx90, 6),
        check!(Scara, 4),
        check!(Stanford, 6),
        check!(Positioner2Axis, 2),
    ];
    // Not identical: the lane sin_cos is not the library's.
    assert!(w.iter().any(|(r, p)| *r > 0.0 || *p > 0.0));
}
