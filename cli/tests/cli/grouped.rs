//! Ball, plane and self-calibration from the command line, whole groups held out.

use crate::common::{etalon, fails_with, fails_with_all, text, tmp};

#[test]
fn ball_plane_and_self_calibration_from_the_command_line() {
    let d = tmp("grouped");
    let robot = "name: puma_stylus\nunits: { length: m, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-160, 160] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-225, 45] }\n  - { sigma: 0, alpha: 0, d: 0.4318, theta: 0, r: 0.15005, limits: [-45, 225] }\n  - { sigma: 0, alpha: -90, d: 0.0203, theta: 0, r: 0.4318, limits: [-110, 170] }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0, limits: [-100, 100] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-266, 266] }\ntool: { d: 0.05, r: 0.1 }\nfixed: [j3.d]\n";
    std::fs::write(d.join("robot.yaml"), robot).unwrap();
    for (method, column) in [("ball", "ball"), ("plane", "plane"), ("self", "pair")] {
        let o = etalon(
            &[
                "simulate",
                "--robot",
                "robot.yaml",
                "--method",
                method,
                "--poses",
                "60",
                "--out",
                "g.csv",
                "--truth",
                "t.yaml",
            ],
            &d,
        );
        assert!(o.status.success(), "{method}: {}", text(&o));
        assert!(
            std::fs::read_to_string(d.join("g.csv"))
                .unwrap()
                .starts_with(&format!("{column},q1"))
        );
        let calibrate = [
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            method,
            "--data",
            "g.csv",
        ];
        let o = etalon(
            &[&calibrate[..], &["--out", "cal.yaml", "--report", "r.json"]].concat(),
            &d,
        );
        assert!(o.status.success(), "{method}: {}", text(&o));
        assert!(
            text(&o).contains("no external frame is measured"),
            "{method}: {}",
            text(&o)
        );
        assert!(
            text(&o).contains("wrote cal.yaml") && text(&o).contains("wrote r.json"),
            "{method}: {}",
            text(&o)
        );
        // What the method does not take is an error, not silently ignored.
        for (option, value) in [("--select", "cv"), ("--loss", "huber"), ("--setup", "s.yaml")] {
            fails_with_all(
                &[&calibrate[..], &[option, value]].concat(),
                &d,
                2,
                &[option, &format!("not an option of method {method}")],
            );
        }
        let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
        assert_eq!(r["converged"], true);
        etalon::Model::from_file(&d.join("cal.yaml")).unwrap();
        let o = etalon(&["identify", "--robot", "robot.yaml", "--method", method], &d);
        assert!(
            o.status.success() && text(&o).contains("identifiable"),
            "{method}: {}",
            text(&o)
        );
    }
    // A known ball distance names balls that must exist.
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "robot.yaml",
            "--method",
            "ball",
            "--poses",
            "60",
            "--out",
            "b.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    fails_with(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--ball-distance",
            "1,9,0.3",
        ],
        &d,
        2,
        "no ball `9` in the data",
    );
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--ball-distance",
            "1,2,0.3",
        ],
        &d,
    );
    assert!(
        text(&o).contains("length reference: the distance 0.3 m"),
        "{}",
        text(&o)
    );
    // A ball with a single configuration.
    std::fs::write(
        d.join("one.csv"),
        "ball,q1,q2,q3,q4,q5,q6\na,0,0,0,0,0,0\na,10,0,0,0,0,0\nb,0,10,0,0,0,0\n",
    )
    .unwrap();
    fails_with(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "ball",
            "--data",
            "one.csv",
        ],
        &d,
        2,
        "one.csv:4: column `ball`: ball `b` has a single row",
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "robot.yaml",
            "--method",
            "ball",
            "--data",
            "one.csv",
        ],
        &d,
        2,
        "one.csv:4",
    );
}

#[test]
fn grouped_methods_hold_out_whole_groups() {
    let d = tmp("groups-holdout");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "ball", "--poses", "120", "--groups", "12", "--out", "b.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--holdout",
            "0.25",
            "--folds",
            "3",
            "--json",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let h = &v["holdout"];
    assert_eq!(h["groups"].as_array().unwrap().len(), 3, "{h}");
    assert_eq!(h["measure"], "spread about each ball's centre");
    let (before, after) = (
        h["start"]["position_rms"].as_f64().unwrap(),
        h["calibrated"]["position_rms"].as_f64().unwrap(),
    );
    // Millimetres before, the contact play (0.01 mm) after.
    assert!(before > 1e-3 && after < 5e-5, "{before} -> {after}");
    let cv = v["cross_validation"]["calibrated"]["position_rms"].as_f64().unwrap();
    assert!(cv < 1e-4, "{cv}");
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--holdout",
            "0.25",
            "--plot",
            "plots",
        ],
        &d,
    );
    assert!(text(&o).contains("Held-out groups (3 of 12"), "{}", text(&o));
    // The fitted balls drawn per ball and per contact, in mm.
    for (file, needle) in [("per_group.svg", "ball"), ("histogram.svg", "count")] {
        let svg = std::fs::read_to_string(d.join("plots").join(file)).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains(needle) && svg.contains("(mm)"),
            "{file}"
        );
    }
    // Too few groups to hold one out.
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "ball", "--poses", "20", "--groups", "2", "--out", "two.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--data",
            "two.csv",
            "--holdout",
            "0.3",
        ],
        &d,
        2,
        "at least 3 are needed",
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--folds",
            "13",
        ],
        &d,
        2,
        "number of groups (12)",
    );
    // Several length references, exact or with their uncertainty, in units.
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--ball-distance",
            "1,2,300mm",
            "--ball-distance",
            "3,4,0.3,1mm",
        ],
        &d,
    );
    let t = text(&o);
    assert!(
        t.contains("the distance 0.3 m between the centres of balls 1 and 2, held exactly"),
        "{t}"
    );
    assert!(
        t.contains("the distance 0.3 m (+- 0.001 m) between the centres of balls 3 and 4"),
        "{t}"
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "ball",
            "--data",
            "b.csv",
            "--ball-distance",
            "1,2",
        ],
        &d,
        2,
        "--ball-distance takes A,B,D or A,B,D,SIGMA",
    );
}
