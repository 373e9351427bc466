//! `etalon calibrate` of position and pose data: reports, files, exit statuses, selection and frame forms.

use crate::common::{assert_same_positions, etalon, fails_with, text, tmp};
use std::path::Path;
use std::process::Output;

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
    // Keyed as every method's held-out report: what is measured, the
    // start (the registered nominal) and the calibrated model.
    assert_eq!(
        report["holdout"]["measure"],
        "position and orientation error of each pose"
    );
    let start = report["holdout"]["start"]["position"]["rms"].as_f64().unwrap();
    assert!(start > 10.0 * held, "start {start} m, calibrated {held} m");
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

/// The cross-validation of a classical fit is keyed as the other methods':
/// the folds, what is measured, the calibrated figure; a report without a
/// holdout has no `holdout` key, as theirs.
#[test]
fn classical_cross_validation_is_keyed_as_every_method() {
    let d = tmp("classical-cv-keys");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "position", "--poses", "30", "--out", "data.csv",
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
            "position",
            "--data",
            "data.csv",
            "--folds",
            "3",
            "--json",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let cv = &v["cross_validation"];
    assert_eq!(cv["folds"], 3, "{cv}");
    assert_eq!(cv["measure"], "position error of each pose");
    let rms = cv["calibrated"]["position"]["rms"].as_f64().unwrap();
    assert!(rms > 0.0 && rms < 1e-3, "{rms}");
    assert!(v.get("holdout").is_none(), "{v}");
}
