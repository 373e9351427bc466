//! `etalon identify`: what a method can identify, and the accuracy to expect.

use crate::common::{etalon, fails_with, text, tmp};

/// Planning an experiment: `identify` without data says what accuracy a
/// calibration on that many poses would reach for the planned noise, and
/// four times the poses halves it.
#[test]
fn identify_expects_an_accuracy_that_follows_the_poses_and_the_noise() {
    let d = tmp("expect");
    let expected = |poses: &str, noise: &str| -> f64 {
        let o = etalon(
            &[
                "identify", "--robot", "puma560", "--method", "pose", "--poses", poses, "--noise", noise, "--json",
            ],
            &d,
        );
        assert!(o.status.success(), "{}", text(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        v["expected_position_std"]["rms"]
            .as_f64()
            .expect("an expected accuracy")
    };
    let (a, b) = (expected("50", "5e-5"), expected("200", "5e-5"));
    assert!((b / a - 0.5).abs() < 0.15, "50 poses {a} m, 200 poses {b} m");
    // A tenth of the position noise does less than a tenth: orientation
    // rows still carry their 0.01 degree.
    let c = expected("50", "5e-6");
    assert!(c < a && c > 0.1 * a, "{c} against {a}");
    fails_with(
        &["identify", "--robot", "puma560", "--noise=-1"],
        &d,
        2,
        "--noise and --noise-rot must be positive",
    );
}
