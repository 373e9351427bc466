//! Vision: a fixed camera, a camera on the robot with a board, frames in the conditioned form.

use crate::common::{ARM_JOINTS, edited, etalon, fails_with, fails_with_all, text, tmp};

#[test]
fn vision_from_the_command_line() {
    let d = tmp("vision");
    let robot = "name: arm\nunits: { length: m, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-160, 160] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-225, 45] }\n  - { sigma: 0, alpha: 0, d: 0.4318, theta: 0, r: 0.15005, limits: [-45, 225] }\n  - { sigma: 0, alpha: -90, d: 0.0203, theta: 0, r: 0.4318, limits: [-110, 170] }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0, limits: [-100, 100] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-266, 266] }\ntool: { d: 0.05, r: 0.1 }\nfixed: [j3.d]\n";
    std::fs::write(d.join("robot.yaml"), robot).unwrap();
    let mut points = String::new();
    for i in 0..7 {
        for j in 0..5 {
            points.push_str(&format!(
                "  - [{}, {}, 0]\n",
                (i as f64 - 3.0) * 0.05,
                (j as f64 - 2.0) * 0.05
            ));
        }
    }
    let setup = format!(
        "image: {{ width: 1280, height: 1024 }}\nintrinsics: {{ fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02 }}\nmounting: fixed\npoints:\n{points}"
    );
    std::fs::write(d.join("setup.yaml"), &setup).unwrap();
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "setup.yaml",
            "--poses",
            "25",
            "--out",
            "pixels.csv",
            "--truth",
            "t.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        std::fs::read_to_string(d.join("pixels.csv"))
            .unwrap()
            .starts_with("pose,point,u,v,q1")
    );
    // Start from a rough guess of the camera.
    std::fs::write(
        d.join("guess.yaml"),
        setup.replace(
            "fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02",
            "fx: 1040, fy: 970, cx: 650, cy: 500",
        ),
    )
    .unwrap();
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "guess.yaml",
            "--data",
            "pixels.csv",
            "--out",
            "cal.yaml",
            "--setup-out",
            "camera.yaml",
            "--report",
            "r.json",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    for file in ["cal.yaml", "camera.yaml", "r.json"] {
        assert!(text(&o).contains(&format!("wrote {file}")), "{}", text(&o));
    }
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["converged"], true);
    let fx = r["intrinsics"][0]["estimate"].as_f64().unwrap();
    assert!((fx - 1000.0).abs() < 5.0, "fx {fx}");
    assert!(
        std::fs::read_to_string(d.join("camera.yaml"))
            .unwrap()
            .contains("mounting: fixed")
    );
    etalon::Model::from_file(&d.join("cal.yaml")).unwrap();
    // A setup with a misspelt key, and a point that does not exist.
    std::fs::write(d.join("bad.yaml"), setup.replace("mounting: fixed", "mountng: fixed")).unwrap();
    fails_with_all(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "bad.yaml",
            "--data",
            "pixels.csv",
        ],
        &d,
        2,
        &["bad.yaml:", "unknown field `mountng`"],
    );
    let px = std::fs::read_to_string(d.join("pixels.csv")).unwrap();
    std::fs::write(d.join("badpx.csv"), edited(&px, 1, 1, "99")).unwrap();
    fails_with(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "guess.yaml",
            "--data",
            "badpx.csv",
        ],
        &d,
        2,
        "badpx.csv:2: column `point`: point 99 is not in the setup (1..35)",
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--data",
            "pixels.csv",
        ],
        &d,
        2,
        "needs --setup",
    );
}

/// Hand-eye calibration from the command line: a camera on the flange, a
/// checkerboard in front of the robot; the setup gives only the image and
/// the board, the robot file no camera mount. Closed forms start, the
/// bundle ends at the simulated camera and board.
#[test]
fn hand_eye_with_a_board_and_no_guess() {
    let d = tmp("handeye");
    let joints = ARM_JOINTS;
    // The truth's camera: 100 mm out, tilted 20 degrees on the flange.
    std::fs::write(
        d.join("truth.yaml"),
        format!("{joints}tool: {{ alpha: 20, d: 0.03, r: 0.1 }}\n"),
    )
    .unwrap();
    std::fs::write(d.join("robot.yaml"), joints).unwrap();
    let board = "image: { width: 1280, height: 1024 }\nmounting: on-robot\nboard:\n  grid: { cols: 8, rows: 6, spacing: 0.03 }\n";
    std::fs::write(
        d.join("sim.yaml"),
        format!("{board}  pose: [0.35, -0.1, -0.3, 0, 0, 0.3]\nintrinsics: {{ fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02 }}\n"),
    )
    .unwrap();
    std::fs::write(d.join("board.yaml"), board).unwrap();
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "truth.yaml",
            "--method",
            "vision",
            "--setup",
            "sim.yaml",
            "--poses",
            "25",
            "--out",
            "corners.csv",
            "--truth",
            "t.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "board.yaml",
            "--data",
            "corners.csv",
            "--out",
            "cal.yaml",
            "--setup-out",
            "camera.yaml",
            "--report",
            "r.json",
            "--plot",
            "plots",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    for (file, needle) in [
        ("reprojection_per_image.svg", "image"),
        ("reprojection_histogram.svg", "count"),
    ] {
        let svg = std::fs::read_to_string(d.join("plots").join(file)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains(needle) && svg.contains("(px)"),
            "{file}"
        );
    }
    for needle in ["Zhang", "hand-eye", "Board in the world", "board.rz"] {
        assert!(text(&o).contains(needle), "{needle}: {}", text(&o));
    }
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["converged"], true);
    let fx = r["intrinsics"][0]["estimate"].as_f64().unwrap();
    assert!((fx - 1000.0).abs() < 5.0, "fx {fx}");
    // The board's pose comes back where it was simulated.
    let x = r["board"][0]["estimate"].as_f64().unwrap();
    let rz = r["board"][5]["estimate"].as_f64().unwrap();
    assert!(
        (x - 0.35).abs() < 0.005 && (rz - 0.3f64.to_degrees()).abs() < 0.5,
        "board x {x} rz {rz}"
    );
    // The written setup is a setup: the board, its pose, the camera.
    let cam = std::fs::read_to_string(d.join("camera.yaml")).unwrap();
    assert!(
        cam.contains("board:") && cam.contains("  pose: [") && cam.contains("intrinsics:"),
        "{cam}"
    );
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "camera.yaml",
            "--data",
            "corners.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // Whole images held out and cross-validated: predicted from the
    // readings alone, they reproject to the pixel noise (0.2 px), the
    // closed-form start to pixels.
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "board.yaml",
            "--data",
            "corners.csv",
            "--holdout",
            "0.2",
            "--folds",
            "3",
            "--report",
            "h.json",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("Held-out images (5 of 25"), "{}", text(&o));
    let h: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("h.json")).unwrap()).unwrap();
    let (start, after) = (
        h["holdout"]["start"].as_f64().unwrap(),
        h["holdout"]["calibrated"].as_f64().unwrap(),
    );
    let cv = h["cross_validation"]["calibrated"].as_f64().unwrap();
    assert!(
        (0.15..0.3).contains(&after) && start > 1.0,
        "held-out {start} -> {after} px"
    );
    assert!((0.15..0.3).contains(&cv), "cross-validated {cv} px");
    // A board that cannot define a pose.
    std::fs::write(
        d.join("line.yaml"),
        "image: { width: 1280, height: 1024 }\nmounting: on-robot\nboard:\n  points: [[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0]]\n",
    )
    .unwrap();
    fails_with_all(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "line.yaml",
            "--data",
            "corners.csv",
        ],
        &d,
        2,
        &["line.yaml", "board", "one line"],
    );
}

#[test]
fn board_poses_from_a_camera_on_the_robot_calibrate_like_the_poses_they_invert() {
    use etalon::Pose;
    use etalon::nalgebra::Vector3;
    let d = tmp("invert");
    let o = etalon(
        &["simulate", "--robot", "puma560", "--poses", "40", "--out", "d.csv"],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // The same measurements as a camera on the flange would log them: the
    // inverse pose, its rotation as a rotation vector (solvePnP's rvec, tvec).
    let csv = std::fs::read_to_string(d.join("d.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let mut out = String::from("q1,q2,q3,q4,q5,q6,x,y,z,rx,ry,rz\n");
    for l in lines {
        let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
        let g = |n: &str| f[col(n)];
        let p = Pose::from_quaternion(g("qw"), g("qx"), g("qy"), g("qz"), Vector3::new(g("x"), g("y"), g("z")));
        let inv = p.inverse();
        let w = etalon::pose::log_so3(&inv.rot);
        let q: Vec<String> = (1..=6).map(|k| format!("{:?}", g(&format!("q{k}")))).collect();
        out.push_str(&format!(
            "{},{:?},{:?},{:?},{:?},{:?},{:?}\n",
            q.join(","),
            inv.pos.x,
            inv.pos.y,
            inv.pos.z,
            w.x,
            w.y,
            w.z
        ));
    }
    std::fs::write(d.join("camera.csv"), out).unwrap();
    let a = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "pose",
            "--data",
            "d.csv",
            "--out",
            "a.yaml",
        ],
        &d,
    );
    let b = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "pose",
            "--data",
            "camera.csv",
            "--invert-poses",
            "--out",
            "b.yaml",
        ],
        &d,
    );
    assert!(a.status.success() && b.status.success(), "{}{}", text(&a), text(&b));
    let ma = etalon::Model::from_file(&d.join("a.yaml")).unwrap();
    let mb = etalon::Model::from_file(&d.join("b.yaml")).unwrap();
    for (x, y) in ma.xi().iter().zip(mb.xi()) {
        assert!((x - y).abs() < 1e-9 * x.abs().max(1.0), "{x} vs {y}");
    }
    // Not an option of the position method.
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--data",
            "d.csv",
            "--invert-poses",
        ],
        &d,
        2,
        "--invert-poses",
    );
}

/// A fixed camera in front of the robot looking along its x (the robot's x
/// is the optical axis: pitch 90 degrees in the `x .. yaw` form the file's
/// identity base is in): the form is chosen where the hand-eye start places
/// the camera, Khalil's here, and the bundle converges in a few iterations.
#[test]
fn a_camera_facing_the_robot_is_placed_in_khalils_form() {
    let d = tmp("frame_form_vision");
    let joints = ARM_JOINTS;
    std::fs::write(d.join("robot.yaml"), joints).unwrap();
    std::fs::write(
        d.join("truth.yaml"),
        format!("{joints}base: {{ y: 0.3, z: 1.5, roll: 90, pitch: -90 }}\ntool: {{ x: 0.02, z: 0.15, pitch: 10 }}\n"),
    )
    .unwrap();
    let board =
        "image: { width: 1280, height: 1024 }\nmounting: fixed\nboard:\n  grid: { cols: 8, rows: 6, spacing: 0.04 }\n";
    std::fs::write(d.join("board.yaml"), board).unwrap();
    std::fs::write(
        d.join("sim.yaml"),
        format!("{board}intrinsics: {{ fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02 }}\n"),
    )
    .unwrap();
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "truth.yaml",
            "--method",
            "vision",
            "--setup",
            "sim.yaml",
            "--poses",
            "40",
            "--out",
            "c.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "vision",
            "--setup",
            "board.yaml",
            "--data",
            "c.csv",
            "--out",
            "cal.yaml",
            "--report",
            "r.json",
        ],
        &d,
    );
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("the base frame is estimated and written as gamma, b, alpha, d, theta, r"),
        "{out}"
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    assert_eq!(r["converged"], true, "{out}");
    let cal = etalon::Model::from_file(&d.join("cal.yaml")).unwrap();
    assert_eq!(cal.base.form, etalon::model::FrameForm::Khalil);
    // The camera where it was simulated, 1.5 m out, to within 5 mm.
    let base = etalon::Pose::of_frame6(&cal.base);
    assert!(
        (base.pos - etalon::nalgebra::Vector3::new(0.0, 0.3, 1.5)).norm() < 5e-3,
        "{:?}",
        base.pos
    );
}
