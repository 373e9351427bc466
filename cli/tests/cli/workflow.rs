//! The library's workflow is the command: `examples/calibrate-crate`, a
//! crate outside the workspace that compiles the PUMA 560 with the macro
//! and calibrates it through `etalon::workflow`, writes the same calibrated
//! robot, camera and JSON report as `etalon calibrate` on the same robot
//! file and data, byte for byte: pose, position with an unknown marker
//! offset, balls with a known distance, a camera on the robot with a board.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{etalon, text};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            if e.file_name() != "target" {
                copy_dir(&e.path(), &to.join(e.file_name()));
            }
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// Builds the example outside the workspace (a copy laid out as in the
/// checkout: `examples/calibrate-crate` beside `robots/puma560.yaml`), its
/// path dependency on this checkout's runtime, offline against the
/// workspace's lock file; returns its executable.
fn build_example(dir: &Path) -> PathBuf {
    let root = root();
    let krate = dir.join("examples/calibrate-crate");
    copy_dir(&root.join("examples/calibrate-crate"), &krate);
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(root.join("robots/puma560.yaml"), dir.join("robots/puma560.yaml")).unwrap();
    let manifest = std::fs::read_to_string(krate.join("Cargo.toml")).unwrap();
    let manifest = manifest.replace(
        "path = \"../../runtime\"",
        &format!("path = {:?}", root.join("runtime").display().to_string()),
    );
    std::fs::write(krate.join("Cargo.toml"), manifest).unwrap();
    std::fs::copy(root.join("Cargo.lock"), krate.join("Cargo.lock")).unwrap();
    let exe = std::env::current_exe().expect("test binary path");
    // The target directory of the other user-crate examples: the runtime's
    // build is shared.
    let target = exe.ancestors().nth(3).expect("target directory").join("user-crate");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["build", "--quiet", "--offline", "--manifest-path"])
        .arg(krate.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        .output()
        .expect("run cargo");
    assert!(
        out.status.success(),
        "the example failed to build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    target.join("debug/etalon-calibrate-example")
}

#[test]
fn a_user_crate_calibrates_as_the_command_does() {
    let dir = std::env::temp_dir().join(format!("etalon-calibrate-crate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let example = build_example(&dir);
    let work = dir.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let robot = dir.join("robots/puma560.yaml").display().to_string();
    let run = |args: &[&str]| {
        let o = etalon(args, &work);
        assert!(o.status.success(), "{args:?}: {}", text(&o));
    };
    // Balls 1 and 2 at a known distance; a camera on the flange and a board.
    let (b1, b2) = ([0.5, 0.2, 0.1], [0.4f64, -0.3, 0.2]);
    let distance = (0..3).map(|i| (b1[i] - b2[i]).powi(2)).sum::<f64>().sqrt();
    let board = "image: { width: 1280, height: 1024 }\nmounting: on-robot\nboard:\n  grid: { cols: 8, rows: 6, spacing: 0.03 }\n";
    std::fs::write(work.join("board.yaml"), board).unwrap();
    std::fs::write(
        work.join("camera_truth.yaml"),
        format!("{board}  pose: [0.6, 0.1, -0.3, 0, 0, 0.3]\nintrinsics: {{ fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02 }}\n"),
    )
    .unwrap();
    let sim = |method: &str, out: &str, extra: &[&str]| {
        let mut args = vec![
            "simulate", "--robot", "puma560", "--method", method, "--out", out, "--seed", "11",
        ];
        args.extend_from_slice(extra);
        run(&args);
    };
    sim("pose", "pose.csv", &["--poses", "30"]);
    // The marker's offset from the flange is part of the simulated error.
    sim("position", "position.csv", &["--poses", "40"]);
    sim(
        "ball",
        "balls.csv",
        &[
            "--poses",
            "48",
            "--ball",
            "0.5,0.2,0.1",
            "--ball",
            "0.4,-0.3,0.2",
            "--ball",
            "0.3,0.3,-0.2",
        ],
    );
    sim(
        "vision",
        "pixels.csv",
        &["--poses", "15", "--setup", "camera_truth.yaml"],
    );
    let ball_distance = format!("1,2,{distance}");
    for (method, data, options) in [
        ("pose", "pose.csv", vec![]),
        ("position", "position.csv", vec![]),
        ("ball", "balls.csv", vec!["--ball-distance", ball_distance.as_str()]),
        ("vision", "pixels.csv", vec!["--setup", "board.yaml"]),
    ] {
        let vision = method == "vision";
        let mut crate_args = vec![method, data, "crate.yaml", "crate.json"];
        crate_args.extend_from_slice(&options);
        if vision {
            crate_args.extend_from_slice(&["--setup-out", "crate_camera.yaml"]);
        }
        let o = Command::new(&example)
            .args(&crate_args)
            .current_dir(&work)
            .output()
            .expect("run the example");
        assert!(o.status.success(), "{method}: {}", text(&o));
        let mut cli_args = vec![
            "calibrate",
            "--robot",
            &robot,
            "--method",
            method,
            "--data",
            data,
            "--out",
            "cli.yaml",
            "--report",
            "cli.json",
        ];
        cli_args.extend_from_slice(&options);
        if vision {
            cli_args.extend_from_slice(&["--setup-out", "cli_camera.yaml"]);
        }
        let c = etalon(&cli_args, &work);
        assert!(c.status.success(), "{method}: {}", text(&c));
        // The same report on standard output, less the command's list of
        // what it wrote.
        let printed = String::from_utf8_lossy(&c.stdout);
        let report: String = printed
            .lines()
            .filter(|l| !l.starts_with("wrote "))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(
            String::from_utf8_lossy(&o.stdout),
            report,
            "{method}: the printed report"
        );
        let mut pairs = vec![("crate.yaml", "cli.yaml"), ("crate.json", "cli.json")];
        if vision {
            pairs.push(("crate_camera.yaml", "cli_camera.yaml"));
        }
        for (a, b) in pairs {
            let (a, b) = (
                std::fs::read(work.join(a)).unwrap(),
                std::fs::read(work.join(b)).unwrap(),
            );
            assert!(
                a == b,
                "{method}: {} differs from etalon calibrate's",
                String::from_utf8_lossy(&a)
            );
        }
        // Both ran the generated code, and calibrated something.
        let r: serde_json::Value = serde_json::from_slice(&std::fs::read(work.join("cli.json")).unwrap()).unwrap();
        assert_eq!(r["method"], method);
        assert_eq!(r["accepted"], true, "{method}");
        if method == "pose" {
            assert_eq!(r["kinematics"], "generated");
        }
        let yaml = std::fs::read_to_string(work.join("cli.yaml")).unwrap();
        assert!(
            yaml.starts_with(&format!("# Calibrated by etalon from {data}")),
            "{yaml}"
        );
        assert_ne!(
            etalon::Model::from_yaml_str(&yaml, "cli.yaml").unwrap().xi(),
            etalon_robots::model("puma560").unwrap().xi(),
            "{method}: nothing was calibrated"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The README's library calibration ("Calibrate in your crate") is the
/// example's code, which the test above builds and runs: every code line of
/// the block is a line of `examples/calibrate-crate/src/main.rs`, in order.
#[test]
fn the_readme_calibration_is_the_example_s_code() {
    let root = root();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let section = readme
        .split_once("### Calibrate in your crate")
        .expect("the README's section")
        .1;
    let block = section
        .split_once("```rust\n")
        .and_then(|(_, b)| b.split_once("```"))
        .expect("a rust block")
        .0;
    let source = std::fs::read_to_string(root.join("examples/calibrate-crate/src/main.rs")).unwrap();
    let mut lines = source.lines().map(str::trim);
    let code: Vec<&str> = block
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("//"))
        .collect();
    assert!(code.len() >= 10, "{block}");
    for line in code {
        assert!(
            lines.any(|l| l == line),
            "README line `{line}` is not in the example's source (in order)"
        );
    }
}

/// `etalon identify` and `etalon plan` are `workflow::identify` and
/// `workflow::plan`: the library's report and plan, byte for byte, for a
/// classical method on data and without, a grouped method's design, and
/// plans of poses (with the bound) and of ball contacts.
#[test]
fn identify_and_plan_are_the_library_calls() {
    use etalon::methods::Method;
    use etalon::workflow::{self, IdentifyRequest, PlanRequest};
    use etalon_robots::Shipped;

    let d = crate::common::tmp("workflow-identify-plan");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "pose", "--poses", "30", "--out", "pose.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let puma = || etalon_robots::model("puma560").unwrap();
    let panda = || etalon_robots::model("panda").unwrap();
    let stdout = |args: &[&str]| {
        let o = etalon(args, &d);
        assert!(o.status.success(), "{args:?}: {}", text(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    let with_data = IdentifyRequest {
        data: Some(d.join("pose.csv")),
        ..IdentifyRequest::new(Method::Pose)
    };
    let data_arg = d.join("pose.csv").display().to_string();
    let found = workflow::identify(&Shipped, puma(), &with_data).unwrap();
    assert_eq!(
        stdout(&[
            "identify", "--robot", "puma560", "--method", "pose", "--data", &data_arg, "--json"
        ]),
        format!("{}\n", found.json_text())
    );
    assert_eq!(
        stdout(&[
            "identify", "--robot", "puma560", "--method", "pose", "--data", &data_arg
        ]),
        found.text()
    );
    let design = IdentifyRequest {
        poses: 30,
        ..IdentifyRequest::new(Method::Position)
    };
    let found = workflow::identify(&Shipped, puma(), &design).unwrap();
    assert!(found.expected.is_some() && found.source.starts_with("30 random configurations"));
    assert_eq!(
        stdout(&[
            "identify", "--robot", "puma560", "--method", "position", "--poses", "30"
        ]),
        found.text()
    );
    let balls = IdentifyRequest {
        poses: 30,
        ..IdentifyRequest::new(Method::Ball)
    };
    let found = workflow::identify(&Shipped, panda(), &balls).unwrap();
    assert!(found.expected.is_none() && found.identifiability.rank() > 0);
    assert_eq!(
        stdout(&[
            "identify", "--robot", "panda", "--method", "ball", "--poses", "30", "--json"
        ]),
        format!("{}\n", found.json_text())
    );

    let poses = PlanRequest {
        bound: true,
        candidates: Some(400),
        ..PlanRequest::new(Method::Pose, 20)
    };
    let planned = workflow::plan(&Shipped, puma(), &poses).unwrap();
    let printed = stdout(&[
        "plan",
        "--robot",
        "puma560",
        "--method",
        "pose",
        "--poses",
        "20",
        "--candidates",
        "400",
        "--bound",
        "--out",
        "plan.csv",
    ]);
    assert_eq!(printed, format!("{}wrote plan.csv\n", planned.text()));
    assert!(planned.text().contains("no 20 of the candidates predict below"));
    assert_eq!(std::fs::read_to_string(d.join("plan.csv")).unwrap(), planned.csv());
    let contacts = PlanRequest {
        candidates: Some(400),
        sites: vec![
            (
                "1".into(),
                etalon::plan::Site::Ball(etalon::nalgebra::Vector3::new(0.5, 0.2, 0.1)),
            ),
            (
                "2".into(),
                etalon::plan::Site::Ball(etalon::nalgebra::Vector3::new(0.4, -0.3, 0.2)),
            ),
        ],
        ..PlanRequest::new(Method::Ball, 24)
    };
    let planned = workflow::plan(&Shipped, panda(), &contacts).unwrap();
    stdout(&[
        "plan",
        "--robot",
        "panda",
        "--method",
        "ball",
        "--ball",
        "0.5,0.2,0.1",
        "--ball",
        "0.4,-0.3,0.2",
        "--poses",
        "24",
        "--candidates",
        "400",
        "--out",
        "contacts.csv",
    ]);
    let csv = std::fs::read_to_string(d.join("contacts.csv")).unwrap();
    assert_eq!(csv, planned.csv());
    assert!(csv.starts_with("ball,q1") && csv.lines().count() == 25, "{csv}");
    // A plan that cannot be made is an error that says why.
    let too_few = workflow::plan(&Shipped, puma(), &PlanRequest::new(Method::Pose, 3)).unwrap_err();
    assert!(
        too_few.to_string().contains("need at least 6 pose measurements"),
        "{too_few}"
    );
    let no_sites = workflow::plan(&Shipped, puma(), &PlanRequest::new(Method::Plane, 30)).unwrap_err();
    assert!(no_sites.to_string().contains("give each plane"), "{no_sites}");
}
