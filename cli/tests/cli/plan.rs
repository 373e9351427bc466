//! `etalon plan`: planned configurations, images and contacts, then measured.

use crate::common::{etalon, fails_with, text, tmp};

#[test]
fn plan_then_measure_the_plan() {
    let d = tmp("plan");
    let o = etalon(
        &[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--poses",
            "20",
            "--candidates",
            "500",
            "--out",
            "plan.csv",
            "--plot",
            "curve.svg",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("20 configurations from 500 candidates")
            && t.contains("random configurations reach")
            && t.contains("wrote curve.svg"),
        "{t}"
    );
    // --bound: how close the plan comes to the best of the candidates.
    let o = etalon(
        &[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--poses",
            "20",
            "--candidates",
            "300",
            "--no-refine",
            "--bound",
            "--out",
            "bound.csv",
        ],
        &d,
    );
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("no 20 of the candidates predict below") && t.contains("% above"),
        "{t}"
    );
    let svg = std::fs::read_to_string(d.join("curve.svg")).unwrap();
    assert!(svg.contains("planned") && svg.contains("random") && svg.contains("(mm)"));
    let plan = std::fs::read_to_string(d.join("plan.csv")).unwrap();
    assert_eq!(plan.lines().count(), 21);
    assert!(plan.starts_with("id,q1,q2,q3,q4,q5,q6\n"));
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "position", "--q-file", "plan.csv", "--out", "d.csv",
        ],
        &d,
    );
    assert!(
        o.status.success() && text(&o).contains("simulated 20 position measurements"),
        "{}",
        text(&o)
    );
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--data",
            "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // Too few poses for what the candidates identify: the minimum is said.
    fails_with(
        &[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--poses",
            "3",
            "--candidates",
            "300",
            "--out",
            "p.csv",
        ],
        &d,
        2,
        "need at least 8 position measurements",
    );
    assert!(!d.join("p.csv").exists());
    fails_with(
        &[
            "plan", "--robot", "puma560", "--method", "self", "--poses", "10", "--out", "p.csv",
        ],
        &d,
        2,
        "not done yet",
    );
}

/// A camera on the robot and a board: plan the images, take them in
/// simulation (`--q-file`), calibrate; what a vision plan needs is asked for.
#[test]
fn plan_images_then_take_them() {
    let d = tmp("plan-vision");
    let board = "image: { width: 1280, height: 1024 }\nintrinsics: { fx: 1000, fy: 1000, cx: 640, cy: 512 }\nmounting: on-robot\nboard:\n  grid: { cols: 8, rows: 6, spacing: 0.03 }\n";
    std::fs::write(
        d.join("board.yaml"),
        format!("{board}  pose: [0.35, -0.1, -0.4, 0, 0, 0.3]\n"),
    )
    .unwrap();
    let plan = |setup: &str, poses: &str| {
        etalon(
            &[
                "plan",
                "--robot",
                "puma560",
                "--method",
                "vision",
                "--setup",
                setup,
                "--poses",
                poses,
                "--candidates",
                "300",
                "--out",
                "plan.csv",
            ],
            &d,
        )
    };
    let o = plan("board.yaml", "12");
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("12 configurations from 300 candidates")
            && t.contains("identifiable unknowns (robot, camera, target)")
            && t.contains("random configurations"),
        "{t}"
    );
    let csv = std::fs::read_to_string(d.join("plan.csv")).unwrap();
    assert_eq!(csv.lines().count(), 13);
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--method",
            "vision",
            "--setup",
            "board.yaml",
            "--q-file",
            "plan.csv",
            "--out",
            "px.csv",
        ],
        &d,
    );
    assert!(
        o.status.success() && text(&o).contains("simulated 12 vision measurements"),
        "{}",
        text(&o)
    );
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "vision",
            "--setup",
            "board.yaml",
            "--data",
            "px.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    std::fs::remove_file(d.join("plan.csv")).unwrap();
    // Too few images for the unknowns, no pose of the board, no intrinsics,
    // no setup: each said, and no plan written.
    let o = plan("board.yaml", "3");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("3 images do not determine the 44 identifiable unknowns"),
        "{}",
        text(&o)
    );
    std::fs::write(d.join("unplaced.yaml"), board).unwrap();
    let o = plan("unplaced.yaml", "12");
    assert!(
        text(&o).contains("give its pose guess (board: pose: in the setup)"),
        "{}",
        text(&o)
    );
    std::fs::write(
        d.join("blind.yaml"),
        board.replace("intrinsics: { fx: 1000, fy: 1000, cx: 640, cy: 512 }\n", "")
            + "  pose: [0.35, -0.1, -0.4, 0, 0, 0.3]\n",
    )
    .unwrap();
    let o = plan("blind.yaml", "12");
    assert!(text(&o).contains("needs the camera's intrinsics"), "{}", text(&o));
    fails_with(
        &[
            "plan", "--robot", "puma560", "--method", "vision", "--poses", "12", "--out", "plan.csv",
        ],
        &d,
        2,
        "method vision needs --setup",
    );
    std::fs::write(d.join("fixed.yaml"), board.replace("on-robot", "fixed")).unwrap();
    let o = plan("fixed.yaml", "12");
    assert!(
        text(&o).contains("the robot file's base is the robot's base seen from the camera"),
        "{}",
        text(&o)
    );
    assert!(!d.join("plan.csv").exists());
}

/// Contacts planned at given ball sockets, made in simulation from the
/// planned configurations, calibrate; the plan names each contact's ball.
/// Unreachable or missing sockets, and sites of the wrong kind, are errors
/// that say so.
#[test]
fn plan_ball_contacts_then_make_them() {
    let d = tmp("plan_ball");
    let balls = [
        "--ball",
        "0.5,0.2,0.1",
        "--ball",
        "400mm,-300mm,200mm",
        "--ball",
        "0.3,0.3,-0.2",
    ];
    let args = |head: &[&'static str]| -> Vec<&'static str> { head.iter().chain(&balls).copied().collect() };
    let o = etalon(
        &args(&[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--poses",
            "24",
            "--candidates",
            "300",
            "--out",
            "plan.csv",
        ]),
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("24 configurations from 300 candidates"),
        "{}",
        text(&o)
    );
    let plan = std::fs::read_to_string(d.join("plan.csv")).unwrap();
    assert!(plan.starts_with("ball,q1,q2,q3,q4,q5,q6\n"), "{plan}");
    // Every socket gets contacts.
    for label in ["1", "2", "3"] {
        assert!(
            plan.lines()
                .skip(1)
                .filter(|l| l.split(',').next() == Some(label))
                .count()
                >= 2,
            "ball {label}: {plan}"
        );
    }
    let o = etalon(
        &args(&[
            "simulate", "--robot", "puma560", "--method", "ball", "--q-file", "plan.csv", "--out", "d.csv",
        ]),
        &d,
    );
    assert!(
        o.status.success() && text(&o).contains("simulated 24 ball measurements"),
        "{}",
        text(&o)
    );
    let o = etalon(
        &["calibrate", "--robot", "puma560", "--method", "ball", "--data", "d.csv"],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    fails_with(
        &[
            "plan", "--robot", "puma560", "--method", "ball", "--ball", "3,0,0", "--poses", "10", "--out", "x.csv",
        ],
        &d,
        2,
        "ball 1 at (3.0000, 0.0000, 0.0000) m: 0 configurations",
    );
    fails_with(
        &[
            "plan", "--robot", "puma560", "--method", "ball", "--poses", "10", "--out", "x.csv",
        ],
        &d,
        2,
        "give each ball (--ball",
    );
    fails_with(
        &[
            "plan", "--robot", "puma560", "--method", "plane", "--ball", "0.5,0,0", "--poses", "10", "--out", "x.csv",
        ],
        &d,
        2,
        "method plane takes planes (--plane), not balls",
    );
    fails_with(
        &[
            "simulate", "--robot", "puma560", "--method", "ball", "--q-file", "plan.csv", "--out", "x.csv",
        ],
        &d,
        2,
        "give the sites the plan was made for",
    );
    assert!(!d.join("x.csv").exists());
}

/// `--instrument`: a plan within a tracker's sight; a malformed position and
/// an instrument nothing reaches are errors that say so.
#[test]
fn plan_within_the_instruments_sight() {
    let d = tmp("plan_sight");
    let o = etalon(
        &[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--poses",
            "12",
            "--candidates",
            "300",
            "--instrument",
            "2000mm,0,0.5",
            "--instrument-range",
            "2.5",
            "--sight-cone",
            "40deg",
            "--out",
            "p.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(d.join("p.csv")).unwrap().lines().count(), 13);
    fails_with(
        &[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--poses",
            "12",
            "--instrument",
            "2,0",
            "--out",
            "x.csv",
        ],
        &d,
        2,
        "--instrument takes three values X,Y,Z, not 2",
    );
    fails_with(
        &[
            "plan",
            "--robot",
            "puma560",
            "--method",
            "position",
            "--poses",
            "12",
            "--instrument",
            "20,0,0",
            "--instrument-range",
            "2",
            "--out",
            "x.csv",
        ],
        &d,
        2,
        "within 2 of the instrument at (20, 0, 0)",
    );
    assert!(!d.join("x.csv").exists());
}
