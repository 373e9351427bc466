//! Property tests of the transform algebra.

use etalon::Pose;
use etalon::nalgebra::Vector3;
use etalon::pose::{exp_so3, rotation_angle, skew, vee};
use proptest::prelude::*;

fn angle() -> impl Strategy<Value = f64> {
    -3.1f64..3.1
}
fn len() -> impl Strategy<Value = f64> {
    -2.0f64..2.0
}
fn khalil() -> impl Strategy<Value = Pose> {
    (angle(), len(), angle(), len(), angle(), len()).prop_map(|(g, b, a, d, t, r)| Pose::khalil(g, b, a, d, t, r))
}

fn close(a: &Pose, b: &Pose, tol: f64) -> bool {
    (a.to_matrix4() - b.to_matrix4()).abs().max() <= tol
}

proptest! {
    #[test]
    fn compose_is_associative(a in khalil(), b in khalil(), c in khalil()) {
        prop_assert!(close(&a.compose(&b).compose(&c), &a.compose(&b.compose(&c)), 1e-12));
    }

    #[test]
    fn inverse_cancels(a in khalil()) {
        prop_assert!(close(&a.compose(&a.inverse()), &Pose::identity(), 1e-12));
        prop_assert!(close(&a.inverse().compose(&a), &Pose::identity(), 1e-12));
    }

    #[test]
    fn rotations_stay_orthonormal(a in khalil(), b in khalil()) {
        let r = a.compose(&b).rot;
        prop_assert!((r.transpose() * r - etalon::nalgebra::Matrix3::identity()).abs().max() < 1e-12);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn matrix4_is_a_homomorphism(a in khalil(), b in khalil()) {
        let m = a.to_matrix4() * b.to_matrix4();
        prop_assert!((m - a.compose(&b).to_matrix4()).abs().max() < 1e-12);
    }

    #[test]
    fn khalil_tuple_round_trips(a in khalil()) {
        let k = a.to_khalil();
        prop_assert!(close(&Pose::khalil(k[0], k[1], k[2], k[3], k[4], k[5]), &a, 1e-9));
    }

    #[test]
    fn quaternion_round_trips(a in khalil()) {
        let [w, x, y, z] = a.quaternion();
        prop_assert!(w >= 0.0);
        prop_assert!(close(&Pose::from_quaternion(w, x, y, z, a.pos), &a, 1e-12));
    }

    #[test]
    fn skew_is_the_cross_product(u in (len(), len(), len()), v in (len(), len(), len())) {
        let u = Vector3::new(u.0, u.1, u.2);
        let v = Vector3::new(v.0, v.1, v.2);
        prop_assert!((skew(&u) * v - u.cross(&v)).norm() < 1e-12);
        prop_assert!((vee(&skew(&u)) - u).norm() < 1e-15);
    }

    #[test]
    fn exp_angle_is_the_norm(w in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)) {
        let w = Vector3::new(w.0, w.1, w.2);
        prop_assert!((rotation_angle(&exp_so3(&w)) - w.norm()).abs() < 1e-12);
    }
}
