//! The command-line tool end to end: outputs, exit statuses, messages.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn etalon(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_etalon"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("etalon-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn fk_prints_the_pose_as_json_in_file_units() {
    let d = tmp("fk");
    let o = etalon(
        &["fk", "--robot", "puma560", "--q", "0,0,0,0,0,0", "--json", "--jacobian"],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["T"][0][3].as_f64().unwrap() - 0.4521).abs() < 1e-12);
    assert!((v["T"][2][3].as_f64().unwrap() + 0.4318).abs() < 1e-12);
    assert_eq!(v["jacobian"].as_array().unwrap().len(), 6);
    // A millimetre robot answers in millimetres; one line per configuration.
    std::fs::write(d.join("q.csv"), "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n10,20,30,40,50,60\n").unwrap();
    let o = etalon(&["fk", "--robot", "meca500", "--q-file", "q.csv", "--json"], &d);
    assert!(o.status.success(), "{}", text(&o));
    let lines: Vec<&str> = std::str::from_utf8(&o.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), 2);
    let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(v["length_unit"], "mm");
    assert!(v["T"][2][3].as_f64().unwrap() > 100.0);
}

#[test]
fn simulate_calibrate_and_recompile_the_result() {
    let d = tmp("cal");
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--method",
            "pose",
            "--poses",
            "60",
            "--seed",
            "3",
            "--out",
            "data.csv",
            "--truth",
            "true.yaml",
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
            "pose",
            "--data",
            "data.csv",
            "--out",
            "cal.yaml",
            "--report",
            "report.json",
            "--plot",
            "plots",
            "--holdout",
            "0.2",
            "--loss",
            "huber",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("held-out poses"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["converged"], true);
    let held = report["holdout"]["calibrated"]["position"]["rms"].as_f64().unwrap();
    assert!(held < 0.2e-3, "held-out RMS {held} m");
    // The calibrated robot is in the same schema: it parses (as the macro
    // would) and reproduces the report's parameters.
    let cal = etalon::Model::from_file(&d.join("cal.yaml")).unwrap();
    let nominal = etalon_robots::model("puma560").unwrap();
    assert_eq!(cal.free_names(), nominal.free_names());
    for f in [
        "position_per_pose.svg",
        "position_histogram.svg",
        "orientation_per_pose.svg",
        "orientation_histogram.svg",
    ] {
        let svg = std::fs::read_to_string(d.join("plots").join(f)).unwrap();
        assert!(svg.starts_with("<svg"), "{f}");
    }
    // JSON on standard output.
    let o = etalon(&["calibrate", "--robot", "puma560", "--data", "data.csv", "--json"], &d);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["identifiability"]["rank"].as_u64().unwrap() > 20);
    // Identify, with and without data.
    let o = etalon(&["identify", "--robot", "puma560", "--method", "position"], &d);
    assert!(
        o.status.success() && text(&o).contains("act only as their sum"),
        "{}",
        text(&o)
    );
    let o = etalon(&["identify", "--robot", "puma560", "--data", "data.csv", "--json"], &d);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["observability"]["O1"].as_f64().unwrap() > 0.0);
}

fn fails_with(args: &[&str], dir: &Path, code: i32, needle: &str) {
    fails_with_all(args, dir, code, &[needle]);
}

/// The command fails with `code`, and its message holds every one of `needles`.
fn fails_with_all(args: &[&str], dir: &Path, code: i32, needles: &[&str]) {
    let o = etalon(args, dir);
    assert_eq!(o.status.code(), Some(code), "{args:?}: {}", text(&o));
    for needle in needles {
        assert!(
            text(&o).contains(needle),
            "{args:?}: expected `{needle}` in:\n{}",
            text(&o)
        );
    }
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
}

/// `csv` with field `field` of line `line` (0 = the header) set to `value`.
fn edited(csv: &str, line: usize, field: usize, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let mut f: Vec<&str> = lines[line].split(',').collect();
    f[field] = value;
    lines[line] = f.join(",");
    lines.join("\n")
}

#[test]
fn bad_input_is_a_clear_error_with_status_2() {
    let d = tmp("bad");
    let o = etalon(
        &["simulate", "--robot", "puma560", "--poses", "30", "--out", "good.csv"],
        &d,
    );
    assert!(o.status.success());
    let good = std::fs::read_to_string(d.join("good.csv")).unwrap();
    // NaN on line 4, text on line 5.
    std::fs::write(d.join("nan.csv"), edited(&good, 3, 2, "NaN")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "nan.csv"],
        &d,
        2,
        "nan.csv:4: column `q2`: `NaN` is not a finite number",
    );
    std::fs::write(d.join("text.csv"), edited(&good, 4, 8, "abc")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "text.csv"],
        &d,
        2,
        "text.csv:5: column `y`: `abc` is not a number",
    );
    // A robot file with several mistakes: every one, each on its own error line.
    std::fs::write(
        d.join("several.yaml"),
        "name: several\njoints:\n  - { sigma: 2, alpha: 0, d: 0, theta: 0, r: 0, gear: 2 }\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\nfixed: [j7.d]\n",
    )
    .unwrap();
    fails_with_all(
        &["fk", "--robot", "several.yaml", "--q", "0"],
        &d,
        2,
        &[
            "etalon: error: several.yaml:3:49: `joints[0].gear`: a fixed frame",
            "\netalon: error: several.yaml:5:9: `fixed[0]`: `j7.d` names no parameter",
        ],
    );
    // Wrong number of joint columns: a 7-axis robot on 6-axis data.
    fails_with(
        &["calibrate", "--robot", "panda", "--data", "good.csv"],
        &d,
        2,
        "column `q7`: missing column",
    );
    // Non-unit quaternion.
    std::fs::write(d.join("quat.csv"), edited(&good, 2, 10, "0.5")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "quat.csv"],
        &d,
        2,
        "quat.csv:3: column `qw,qx,qy,qz`: the quaternion has norm",
    );
    // Too few poses, and identical poses.
    let few: Vec<&str> = good.lines().take(4).collect();
    std::fs::write(d.join("few.csv"), few.join("\n")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "few.csv"],
        &d,
        2,
        "too few poses: 3 poses",
    );
    let same: Vec<&str> = std::iter::once(good.lines().next().unwrap())
        .chain(std::iter::repeat_n(good.lines().nth(1).unwrap(), 40))
        .collect();
    std::fs::write(d.join("same.csv"), same.join("\n")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "same.csv"],
        &d,
        2,
        "40 poses with only 1 distinct configurations",
    );
    // A robot file that does not exist, or has a mistake.
    fails_with(
        &["calibrate", "--robot", "nope.yaml", "--data", "good.csv"],
        &d,
        2,
        "nope.yaml: cannot read the robot file",
    );
    std::fs::write(
        d.join("bad.yaml"),
        "name: x\njoints:\n  - { sigma: 5, alpha: 0, d: 0, theta: 0, r: 0 }\n",
    )
    .unwrap();
    fails_with(
        &["fk", "--robot", "bad.yaml", "--q", "0"],
        &d,
        2,
        "bad.yaml:3:7: `joints[0].sigma`: sigma must be 0",
    );
    fails_with(
        &["fk", "--robot", "puma560", "--q", "0,0"],
        &d,
        2,
        "--q has 2 values; robot `puma560` has 6 readings",
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "sonar",
            "--data",
            "good.csv",
        ],
        &d,
        2,
        "unknown method `sonar`",
    );
    fails_with(&["calibrate", "--robot", "puma560"], &d, 2, "--data");
}

#[test]
fn outputs_are_written_whole_or_not_at_all() {
    let d = tmp("atomic");
    let o = etalon(
        &["simulate", "--robot", "puma560", "--poses", "30", "--out", "good.csv"],
        &d,
    );
    assert!(o.status.success());
    // An output in a folder that does not exist: error, nothing written.
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "good.csv",
            "--out",
            "missing/cal.yaml",
        ],
        &d,
        2,
        "cannot write `missing/cal.yaml`",
    );
    assert!(!d.join("missing").exists());
    // A failed run leaves an existing output untouched.
    std::fs::write(d.join("keep.yaml"), "previous").unwrap();
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "nope.csv",
            "--out",
            "keep.yaml",
        ],
        &d,
        2,
        "nope.csv",
    );
    assert_eq!(std::fs::read_to_string(d.join("keep.yaml")).unwrap(), "previous");
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn a_fit_that_cannot_be_right_exits_1_with_its_report() {
    let d = tmp("units");
    let o = etalon(
        &["simulate", "--robot", "puma560", "--poses", "40", "--out", "m.csv"],
        &d,
    );
    assert!(o.status.success());
    // The same data written in millimetres, read by a robot file in metres.
    let text_m = std::fs::read_to_string(d.join("m.csv")).unwrap();
    let mut out = Vec::new();
    for (i, line) in text_m.lines().enumerate() {
        if i == 0 {
            out.push(line.to_string());
            continue;
        }
        let mut f: Vec<String> = line.split(',').map(str::to_string).collect();
        for v in &mut f[7..10] {
            *v = (v.parse::<f64>().unwrap() * 1000.0).to_string();
        }
        out.push(f.join(","));
    }
    std::fs::write(d.join("mm.csv"), out.join("\n")).unwrap();
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "mm.csv",
            "--report",
            "r.json",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("check the units"), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    // The solver converged, to a robot that is not to be used.
    assert_eq!(r["converged"], true);
    assert_eq!(r["accepted"], false);
    assert!(
        r["warning"].as_str().unwrap().contains("mm against m"),
        "{}",
        r["warning"]
    );
}

#[test]
fn demo_runs_with_no_argument() {
    let o = etalon(&["demo"], &std::env::temp_dir());
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    // The final table: every case calibrated far below its nominal error,
    // to the accuracy its instrument allows, with estimates within a few
    // of their deviations of the truth.
    let table = t
        .split_once("Held-out position error against the truth (mm):")
        .expect("the demo's table")
        .1;
    let rows: Vec<Vec<&str>> = table
        .lines()
        .skip(2)
        .take_while(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().collect())
        .collect();
    let cases: Vec<(&str, &str)> = rows.iter().map(|r| (r[0], r[1])).collect();
    assert_eq!(
        cases,
        [
            ("puma560", "position"),
            ("puma560", "pose"),
            ("panda", "pose"),
            ("stanford", "position"),
            ("puma560", "ball"),
            ("puma560", "plane"),
            ("puma560", "self"),
            ("panda", "self"),
            ("puma560", "vision-f"),
            ("puma560", "vision-r"),
        ],
        "{table}"
    );
    for r in &rows {
        let number = |i: usize| -> f64 { r[i].parse().unwrap_or_else(|_| panic!("column {i} of {r:?}")) };
        let (identified, of) = r[3].split_once('/').expect("identified/of");
        let (identified, of): (usize, usize) = (identified.parse().unwrap(), of.parse().unwrap());
        let (before, after) = (number(4), number(5));
        let worst_z = number(7);
        // Instruments: a tracker 0.05 mm, contacts 0.01 mm, a camera 0.2 px.
        let limit = match r[1] {
            "position" | "pose" => 0.08,
            "ball" | "plane" | "self" => 0.03,
            _ => 1.0,
        };
        assert!(identified > of / 2 && identified <= of, "{r:?}");
        assert!((1.0..30.0).contains(&before), "{r:?}: nominal error {before} mm");
        assert!(after < limit && after < before / 5.0, "{r:?}: calibrated {after} mm");
        assert!(worst_z < 4.5, "{r:?}: an estimate {worst_z} deviations from the truth");
    }
}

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
/// A PUMA-like arm with limits, no base and no tool: the robot file of the
/// hand-eye tests.
const ARM_JOINTS: &str = "name: arm\nunits: { length: m, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-160, 160] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-225, 45] }\n  - { sigma: 0, alpha: 0, d: 0.4318, theta: 0, r: 0.15005, limits: [-45, 225] }\n  - { sigma: 0, alpha: -90, d: 0.0203, theta: 0, r: 0.4318, limits: [-110, 170] }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0, limits: [-100, 100] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-266, 266] }\n";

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

/// A shipped robot, by name or as an identical file, runs on the generated
/// code; any other file on the interpreted chain; both give one answer.
#[test]
fn shipped_robots_calibrate_on_generated_code() {
    let d = tmp("generated");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "pose", "--poses", "40", "--out", "data.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let yaml = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../robots/puma560.yaml")).unwrap();
    std::fs::write(d.join("same.yaml"), &yaml).unwrap();
    std::fs::write(d.join("renamed.yaml"), yaml.replace("name: puma560", "name: my_puma")).unwrap();
    let run = |robot: &str| -> serde_json::Value {
        let o = etalon(
            &[
                "calibrate",
                "--robot",
                robot,
                "--method",
                "pose",
                "--data",
                "data.csv",
                "--json",
            ],
            &d,
        );
        assert!(o.status.success(), "{robot}: {}", text(&o));
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (named, same, renamed) = (run("puma560"), run("same.yaml"), run("renamed.yaml"));
    assert_eq!(named["kinematics"], "generated");
    assert_eq!(same["kinematics"], "generated");
    assert_eq!(renamed["kinematics"], "interpreted");
    for (a, b) in named["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .zip(renamed["parameters"].as_array().unwrap())
    {
        let (x, y) = (a["estimate"].as_f64().unwrap(), b["estimate"].as_f64().unwrap());
        assert!(
            (x - y).abs() <= 1e-9 * x.abs().max(1.0),
            "{}: {x} against {y}",
            a["name"]
        );
    }
}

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

#[test]
fn only_base_and_tool_reregisters_a_calibrated_robot() {
    let d = tmp("only");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--poses", "30", "--seed", "5", "--out", "m.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "m.csv",
            "--only",
            "base,tool",
            "--out",
            "re.yaml",
            "--report",
            "r.json",
        ],
        &d,
    );
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    let names: Vec<&str> = r["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(names.len(), 12, "{names:?}");
    assert!(
        names.iter().all(|n| n.starts_with("base.") || n.starts_with("tool.")),
        "{names:?}"
    );
    // The joints are the table's: the simulated robot's joint errors stay
    // in the residual, which is millimetres, not the tracker's metres.
    let fitted = r["fit"]["calibrated"]["position"]["rms"].as_f64().unwrap();
    assert!(fitted > 1e-4 && fitted < 0.02, "{fitted}");
    let written = std::fs::read_to_string(d.join("re.yaml")).unwrap();
    assert!(!written.contains("fixed:"), "{written}");
    assert!(o.status.code().is_some(), "{}", text(&o));
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "m.csv", "--only", "bse"],
        &d,
        2,
        "`bse` names no free parameter",
    );
}

#[test]
fn lengths_and_angles_take_units_on_the_command_line() {
    let d = tmp("units_on_cli");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--poses", "30", "--noise", "0.05mm", "--out", "m.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let bare = etalon(
        &[
            "simulate", "--robot", "puma560", "--poses", "30", "--noise", "0.00005", "--out", "b.csv",
        ],
        &d,
    );
    assert!(bare.status.success(), "{}", text(&bare));
    assert_eq!(
        std::fs::read(d.join("m.csv")).unwrap(),
        std::fs::read(d.join("b.csv")).unwrap(),
        "0.05mm and 0.00005 (the file's metres) are the same noise"
    );
    let run = |sigma_pos: &str, sigma_rot: &str| {
        let o = etalon(
            &[
                "calibrate",
                "--robot",
                "puma560",
                "--data",
                "m.csv",
                "--sigma-pos",
                sigma_pos,
                "--sigma-rot",
                sigma_rot,
                "--json",
            ],
            &d,
        );
        assert!(o.status.success(), "{}", text(&o));
        let mut r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        r.as_object_mut().unwrap().remove("seconds");
        r
    };
    assert_eq!(run("0.05mm", "0.01deg"), run("0.00005", "0.01"));
    let a = run("50um", "0.17453292519943295mrad");
    assert!((a["weights"]["sigma_orientation_deg"].as_f64().unwrap() - 0.01).abs() < 1e-12);
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "m.csv",
            "--sigma-pos",
            "5 furlongs",
        ],
        &d,
        2,
        "`5 furlongs` is not a length: a number, optionally with a unit (mm, um, cm, in, m)",
    );
}

#[test]
fn simulate_says_what_it_simulated_with() {
    let d = tmp("said");
    for (method, said) in [
        ("ball", "(play 0.00001 m)"),
        ("self", "(play 0.00001 m, 0.002 deg)"),
        ("position", "(noise 0.00005 m)"),
        ("pose", "(noise 0.00005 m, 0.01 deg)"),
    ] {
        let o = etalon(
            &[
                "simulate", "--robot", "puma560", "--method", method, "--poses", "24", "--out", "s.csv",
            ],
            &d,
        );
        assert!(o.status.success(), "{method}: {}", text(&o));
        assert!(text(&o).contains(said), "{method}: expected `{said}` in {}", text(&o));
    }
}

fn json_pose(o: &Output) -> Vec<Vec<f64>> {
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["T"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect()
}

#[test]
fn from_urdf_to_a_calibrated_urdf() {
    let d = tmp("urdf");
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/urdf/panda.urdf");
    let tip = "panda_hand_tcp";
    let o = etalon(&["import", "--urdf", urdf, "--tip", tip, "--out", "panda.yaml"], &d);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("imported 7 joints from link `panda_link0` to link `panda_hand_tcp`"));
    // The URDF works directly as --robot.
    let o = etalon(
        &[
            "simulate", "--robot", urdf, "--tip", tip, "--method", "pose", "--poses", "40", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "panda.yaml",
            "--method",
            "pose",
            "--data",
            "d.csv",
            "--out",
            "cal.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "export",
            "--robot",
            "cal.yaml",
            "--urdf",
            urdf,
            "--tip",
            tip,
            "--out",
            "cal.urdf",
            "--world-link",
            "tracker",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // Gears are free by default: they go to the side file, and it is said.
    assert!(
        text(&o).contains("note: wrote") && d.join("calibration.yaml").exists(),
        "{}",
        text(&o)
    );
    // At zero readings (where gears do not act) the exported URDF, from the
    // tracker's frame, is the calibrated model.
    let q = "0,0,0,0,0,0,0";
    let a = etalon(&["fk", "--robot", "cal.yaml", "--q", q, "--json"], &d);
    let b = etalon(
        &[
            "fk", "--robot", "cal.urdf", "--base", "tracker", "--tip", tip, "--q", q, "--json",
        ],
        &d,
    );
    assert!(a.status.success() && b.status.success(), "{}{}", text(&a), text(&b));
    let (ta, tb) = (json_pose(&a), json_pose(&b));
    for r in 0..3 {
        for c in 0..4 {
            assert!((ta[r][c] - tb[r][c]).abs() < 1e-12, "{ta:?} vs {tb:?}");
        }
    }
    // Mistakes: file and line, status 2.
    std::fs::write(
        d.join("bad.urdf"),
        "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n  <joint name=\"j\" type=\"planar\">\n    <parent link=\"a\"/>\n    <child link=\"b\"/>\n  </joint>\n</robot>\n",
    )
    .unwrap();
    fails_with(
        &["fk", "--robot", "bad.urdf", "--q", "0"],
        &d,
        2,
        "bad.urdf:4: joint `j` is planar",
    );
    fails_with(&["import", "--urdf", urdf, "--out", "x.yaml"], &d, 2, "3 leaves");
    assert!(!d.join("x.yaml").exists());
    fails_with(
        &["fk", "--robot", "panda.yaml", "--tip", tip, "--q", q],
        &d,
        2,
        "not a .urdf file",
    );
    // The robot file records its chain: export needs no --tip again, and
    // writes what it wrote with it.
    let o = etalon(
        &[
            "export",
            "--robot",
            "cal.yaml",
            "--urdf",
            urdf,
            "--out",
            "y.urdf",
            "--world-link",
            "tracker",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read(d.join("y.urdf")).unwrap(),
        std::fs::read(d.join("cal.urdf")).unwrap()
    );
    // A file without the record still needs it.
    let bare: String = std::fs::read_to_string(d.join("cal.yaml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("urdf:"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("bare.yaml"), bare).unwrap();
    fails_with(
        &["export", "--robot", "bare.yaml", "--urdf", urdf, "--out", "z.urdf"],
        &d,
        2,
        "choose the chain's end with --tip",
    );
}

#[test]
fn compensate_a_program_and_mark_what_cannot_be_reached() {
    let d = tmp("compensate");
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--poses",
            "10",
            "--out",
            "d.csv",
            "--truth",
            "real.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(
        d.join("program.csv"),
        "q1,q2,q3,q4,q5,q6\n10,-30,20,15,40,-20\n-40,-50,35,-30,60,10\n60,-20,10,45,-35,30\n",
    )
    .unwrap();
    let o = etalon(
        &[
            "compensate",
            "--robot",
            "real.yaml",
            "--nominal",
            "puma560",
            "--program",
            "program.csv",
            "--out",
            "c.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("compensated 3 targets") && text(&o).contains("3 ok"),
        "{}",
        text(&o)
    );
    let csv = std::fs::read_to_string(d.join("c.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "row,status,q1,q2,q3,q4,q5,q6,x,y,z,qw,qx,qy,qz,error_position,error_orientation,condition,iterations"
    );
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[1], "ok", "{l}");
        assert!(f[15].parse::<f64>().unwrap() < 1e-9, "{l}");
        // The compensated readings differ from the taught ones, by little.
        let q2: f64 = f[3].parse().unwrap();
        assert!(q2 != -30.0 && q2 != -50.0 && q2 != -20.0);
    }
    // A target out of reach: marked, written, exit 1.
    std::fs::write(d.join("t.csv"), "x,y,z\n0.4,0.1,0.3\n10,0,0\n").unwrap();
    let o = etalon(
        &[
            "compensate",
            "--robot",
            "real.yaml",
            "--nominal",
            "puma560",
            "--targets",
            "t.csv",
            "--out",
            "c2.csv",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let csv = std::fs::read_to_string(d.join("c2.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().contains(",ok,"), "{csv}");
    assert!(csv.lines().nth(2).unwrap().contains(",unreachable,"), "{csv}");
    // Bad input: the file and line.
    std::fs::write(d.join("bad.csv"), "x,y,z,qw,qx,qy,qz\n0.4,0.1,0.3,1,1,0,0\n").unwrap();
    fails_with(
        &[
            "compensate",
            "--robot",
            "real.yaml",
            "--nominal",
            "puma560",
            "--targets",
            "bad.csv",
            "--out",
            "c3.csv",
        ],
        &d,
        2,
        "bad.csv:2: column `qw,qx,qy,qz`: the quaternion has norm",
    );
    assert!(!d.join("c3.csv").exists());
}

#[test]
fn simulate_measures_a_given_plan() {
    let d = tmp("qfile");
    std::fs::write(
        d.join("plan.csv"),
        "q1,q2,q3,q4,q5,q6\n10,-30,20,15,40,-20\n-40,-50,35,-30,60,10\n60,-20,10,45,-35,30\n",
    )
    .unwrap();
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--q-file", "plan.csv", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("simulated 3 pose measurements"), "{}", text(&o));
    let csv = std::fs::read_to_string(d.join("d.csv")).unwrap();
    assert_eq!(csv.lines().count(), 4, "{csv}");
    // The readings are the plan's.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let q2 = header.iter().position(|h| *h == "q2").unwrap();
    let row: Vec<&str> = csv.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(row[q2].parse::<f64>().unwrap(), -50.0);
    fails_with(
        &[
            "simulate", "--robot", "puma560", "--method", "self", "--q-file", "plan.csv", "--out", "b.csv",
        ],
        &d,
        2,
        "--q-file measures given configurations",
    );
    std::fs::write(d.join("short.csv"), "q1,q2\n1,2\n").unwrap();
    fails_with(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--q-file",
            "short.csv",
            "--out",
            "s.csv",
        ],
        &d,
        2,
        "q3",
    );
}

#[test]
fn lack_of_fit_is_told_from_noise_when_the_noise_is_stated() {
    let d = tmp("lof");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--poses", "60", "--seed", "4", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let run = |extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "pose",
            "--data",
            "d.csv",
            "--out",
            "c.yaml",
        ];
        args.extend_from_slice(extra);
        let o = etalon(&args, &d);
        text(&o)
    };
    // The model can fit, the noise is the simulated one: nothing unexplained.
    let t = run(&["--sigma-pos", "0.05mm", "--sigma-rot", "0.01deg"]);
    assert!(t.contains("lack of fit: none seen"), "{t}");
    // The joints held at their (millimetres wrong) nominal values: the fit
    // cannot reach the data, and the report says by how much.
    let t = run(&["--sigma-pos", "0.05mm", "--sigma-rot", "0.01deg", "--only", "base,tool"]);
    assert!(t.contains("per coordinate unexplained"), "{t}");
    // Estimated noise: said to be inseparable, and an expected error given.
    let t = run(&["--holdout", "0.2"]);
    assert!(
        t.contains("not separable from noise") && t.contains("held-out, measured"),
        "{t}"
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
        h["nominal"]["position_rms"].as_f64().unwrap(),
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

/// `--select cv`: the cross-validated choice is reported (text and JSON),
/// the held parameters stay at their nominal values, the written file keeps
/// the robot file's `fixed:` list; where nothing is held the result is the
/// default run's, byte for byte.
#[test]
fn select_cv_reports_its_curve_and_holds_what_it_chose() {
    let d = tmp("select");
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "panda",
            "--method",
            "position",
            "--poses",
            "20",
            "--noise",
            "0.5mm",
            "--gear-error",
            "0",
            "--seed",
            "3",
            "--out",
            "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let run = |extra: &[&str], out: &str| {
        let mut args = vec![
            "calibrate",
            "--robot",
            "panda",
            "--method",
            "position",
            "--data",
            "d.csv",
            "--out",
            out,
        ];
        args.extend_from_slice(extra);
        etalon(&args, &d)
    };
    let plain = run(&[], "all.yaml");
    let sel = run(&["--select", "cv", "--report", "r.json"], "cv.yaml");
    assert!(
        plain.status.success() && sel.status.success(),
        "{}{}",
        text(&plain),
        text(&sel)
    );
    let t = text(&sel);
    assert!(
        t.contains("Model selection (5 folds)") && t.contains("<- chosen"),
        "{t}"
    );
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("r.json")).unwrap()).unwrap();
    let s = &json["selection"];
    let order = s["order"].as_array().unwrap().len();
    let held: Vec<&str> = s["held"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(s["steps"].as_array().unwrap().len() >= 2, "{s}");
    assert_eq!(s["chosen_joints"].as_u64().unwrap() as usize + held.len(), order, "{s}");
    let nominal = etalon::Model::from_yaml_str(etalon_robots::yaml("panda").unwrap(), "panda").unwrap();
    let cv = etalon::Model::from_file(&d.join("cv.yaml")).unwrap();
    assert_eq!(
        cv.n_free(),
        nominal.n_free(),
        "the written file keeps the robot file's fixed list"
    );
    if held.is_empty() {
        assert_eq!(
            std::fs::read(d.join("all.yaml")).unwrap(),
            std::fs::read(d.join("cv.yaml")).unwrap()
        );
    } else {
        let names = nominal.free_names();
        for h in &held {
            let k = names.iter().position(|n| n == h).unwrap();
            assert_eq!(cv.xi()[k], nominal.xi()[k], "{h} is held at its nominal value");
        }
        assert!(t.contains("held at their nominal values"), "{t}");
    }
    fails_with(
        &[
            "calibrate",
            "--robot",
            "panda",
            "--method",
            "position",
            "--data",
            "d.csv",
            "--select",
            "cv",
            "--holdout",
            "0.2",
        ],
        &d,
        2,
        "use --folds K, not --holdout",
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "panda",
            "--method",
            "ball",
            "--data",
            "d.csv",
            "--select",
            "cv",
        ],
        &d,
        2,
        "--select is not an option of method ball",
    );
}

/// The calibrated robot puts the tool where the simulated one does, to
/// within the noise, on 50 configurations the fit did not see.
fn assert_same_positions(cal: &etalon::Model, truth: &etalon::Model) {
    use etalon::Robot;
    let (a, b) = (etalon::Chain::new(cal.clone()), etalon::Chain::new(truth.clone()));
    let (pa, pb) = (a.prepare(&cal.xi()), b.prepare(&truth.xi()));
    let mut worst: f64 = 0.0;
    for i in 0..50 {
        let q: Vec<f64> = (0..6).map(|j| ((i * 7 + j * 3) % 11) as f64 * 0.3 - 1.5).collect();
        worst = worst.max((a.pose(&pa, &q).pos - b.pose(&pb, &q).pos).norm());
    }
    assert!(worst < 1e-3, "worst position difference {worst} m");
}

/// A user's file with the base and a tool point in Khalil's form where its
/// z axes are parallel (gamma and theta, b and r one motion; the tool point's
/// sideways offset in polar form): `calibrate` estimates and writes both in
/// the `x .. yaw` form, says so, and the written robot reproduces the
/// simulated one to the noise.
#[test]
fn a_frame_at_khalils_singularity_is_estimated_in_the_other_form() {
    let d = tmp("frame_form");
    let yaml = etalon_robots::yaml("puma560").unwrap();
    let text_of: String = yaml
        .lines()
        .filter(|l| !l.starts_with("tool:") && !l.starts_with("base:"))
        .map(|l| format!("{l}\n"))
        .collect::<String>()
        + "base: { gamma: 0, b: 0.2, alpha: 0, d: 0, theta: 0, r: 0 }\ntool: { d: 0.03, r: 0.1 }\n";
    std::fs::write(d.join("arm.yaml"), &text_of).unwrap();
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "arm.yaml",
            "--poses",
            "60",
            "--seed",
            "9",
            "--out",
            "m.csv",
            "--truth",
            "true.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "arm.yaml",
            "--data",
            "m.csv",
            "--out",
            "cal.yaml",
        ],
        &d,
    );
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    for frame in ["base", "tool"] {
        assert!(
            out.contains(&format!(
                "the {frame} frame is estimated and written as x, y, z, roll, pitch, yaw"
            )),
            "{out}"
        );
    }
    let cal = etalon::Model::from_file(&d.join("cal.yaml")).unwrap();
    assert_eq!(cal.base.form, etalon::model::FrameForm::XyzRpy);
    assert_eq!(cal.tool.form, etalon::model::FrameForm::XyzRpy);
    let truth = etalon::Model::from_file(&d.join("true.yaml")).unwrap();
    // Same robot in the measurement frame: positions agree to the noise on
    // configurations the fit did not see.
    assert_same_positions(&cal, &truth);
}

/// The form is chosen where the start registers the base, not at the file's
/// nominal: a tracker that sees the robot's x along its own z (pitch 90
/// degrees, the `x .. yaw` form's singularity) gets the base in Khalil's
/// form, and the fit converges.
#[test]
fn a_base_registered_at_the_x_yaw_singularity_is_estimated_in_khalils_form() {
    let d = tmp("frame_form_started");
    let yaml = etalon_robots::yaml("puma560").unwrap();
    let without_base: String = yaml
        .lines()
        .filter(|l| !l.starts_with("base:"))
        .map(|l| format!("{l}\n"))
        .collect();
    // The simulated robot's base: x along the world's z.
    std::fs::write(
        d.join("seen.yaml"),
        format!("{without_base}base: {{ b: 0.3, alpha: 90, theta: 90 }}\n"),
    )
    .unwrap();
    std::fs::write(d.join("user.yaml"), &without_base).unwrap();
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "seen.yaml",
            "--poses",
            "60",
            "--seed",
            "4",
            "--distance",
            "0",
            "--out",
            "m.csv",
            "--truth",
            "true.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "user.yaml",
            "--data",
            "m.csv",
            "--out",
            "cal.yaml",
        ],
        &d,
    );
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("the base frame is estimated and written as gamma, b, alpha, d, theta, r"),
        "{out}"
    );
    let cal = etalon::Model::from_file(&d.join("cal.yaml")).unwrap();
    assert_eq!(cal.base.form, etalon::model::FrameForm::Khalil);
    let truth = etalon::Model::from_file(&d.join("true.yaml")).unwrap();
    assert_same_positions(&cal, &truth);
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

/// Output into a closed pipe (`etalon calibrate ... | head -3`) is dropped,
/// not a panic: the command still writes its files and exits with its own
/// status (it panicked with "failed printing to stdout" before writing the
/// calibrated robot).
#[test]
fn a_closed_standard_output_is_not_a_panic() {
    let d = tmp("closed_stdout");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "pose", "--poses", "30", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let mut child = Command::new(env!("CARGO_BIN_EXE_etalon"))
        .args([
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "pose",
            "--data",
            "d.csv",
            "--out",
            "c.yaml",
        ])
        .current_dir(&d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("ends");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("panicked"), "{:?}: {err}", o.status);
    assert!(std::fs::read_to_string(d.join("c.yaml")).unwrap().contains("joints:"));
}

/// `--select prior` is the default for position and pose: few noisy poses
/// of an arm whose true gears are 1 hold the gears (the report says so and
/// the written robot keeps them at 1), 0.1 % gear errors seen through
/// precise poses fit them with the prior; `--select all` fits them freely
/// and reports no prior; other methods take no `--select`.
#[test]
fn the_gear_prior_is_the_default_selection() {
    let d = tmp("gear_prior_default");
    let sim = |gear: &str, noise: &str, out: &str| {
        let o = etalon(
            &[
                "simulate",
                "--robot",
                "panda",
                "--method",
                "position",
                "--poses",
                "20",
                "--noise",
                noise,
                "--gear-error",
                gear,
                "--seed",
                "2",
                "--out",
                out,
            ],
            &d,
        );
        assert!(o.status.success(), "{}", text(&o));
    };
    sim("0", "0.5mm", "noisy.csv");
    sim("0.001", "0.02mm", "precise.csv");
    let run = |data: &str, extra: &[&str]| {
        let mut args = vec!["calibrate", "--robot", "panda", "--method", "position", "--data", data];
        args.extend_from_slice(extra);
        let o = etalon(&args, &d);
        assert!(o.status.success(), "{}", text(&o));
        o
    };
    let o = run("noisy.csv", &["--out", "held.yaml"]);
    let t = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(t.contains("the data show no gear error"), "{t}");
    let held = etalon::Model::from_file(&d.join("held.yaml")).unwrap();
    for p in held.params.iter().filter(|p| p.name.ends_with(".gear")) {
        assert_eq!(held.value(p.at), 1.0, "{}", p.name);
    }
    let json = |o: &Output| -> serde_json::Value { serde_json::from_slice(&o.stdout).unwrap() };
    let j = json(&run("noisy.csv", &["--json"]));
    assert_eq!(
        j["gear_prior"]["held"].as_array().unwrap().len(),
        7,
        "{}",
        j["gear_prior"]
    );
    assert_eq!(j["gear_prior"]["tau"].as_f64(), Some(0.0));
    let j = json(&run("precise.csv", &["--json"]));
    let g = &j["gear_prior"];
    assert!(
        g["tau"].as_f64().unwrap() > 1e-4 && g["p_value"].as_f64().unwrap() < 0.01,
        "{g}"
    );
    assert!(g["held"].as_array().unwrap().is_empty());
    let j = json(&run("noisy.csv", &["--json", "--select", "all", "--out", "free.yaml"]));
    assert!(j.get("gear_prior").is_none());
    let free = etalon::Model::from_file(&d.join("free.yaml")).unwrap();
    assert!(
        free.params
            .iter()
            .filter(|p| p.name.ends_with(".gear"))
            .any(|p| free.value(p.at) != 1.0),
        "--select all fits the gears freely"
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "panda",
            "--method",
            "ball",
            "--data",
            "noisy.csv",
            "--select",
            "prior",
        ],
        &d,
        2,
        "--select",
    );
}
