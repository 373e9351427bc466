//! Crates outside the workspace use the macro with a path relative to their
//! own Cargo.toml and no nalgebra dependency of their own: a program
//! (`examples/user-crate`) and a `#![no_std]` static library
//! (`examples/no-std-user`).
//!
//! Each example is copied to a temporary folder (so
//! that it is truly outside the workspace), its path dependency pointed at
//! this checkout's runtime, and built offline against the workspace's lock
//! file, so that it uses the versions the workspace was tested with.

use std::path::{Path, PathBuf};
use std::process::Command;

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            if e.file_name() != "target" {
                copy_dir(&e.path(), &target);
            }
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}

/// Copies `examples/<name>` to a temporary folder of its own (`tag`: the
/// tests run at once) outside the workspace, its path dependency pointed at
/// this checkout's runtime, with the workspace's lock file; returns
/// (folder, shared target directory).
fn outside_copy(name: &str, tag: &str) -> (PathBuf, PathBuf) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap();
    let exe = std::env::current_exe().expect("test binary path");
    let target = exe.ancestors().nth(3).expect("target directory").to_path_buf();
    let dir = std::env::temp_dir().join(format!("etalon-{name}-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&root.join("examples").join(name), &dir);
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let runtime = root.join("runtime");
    let manifest = manifest.replace(
        "path = \"../../runtime\"",
        &format!("path = {:?}", runtime.display().to_string()),
    );
    std::fs::write(dir.join("Cargo.toml"), manifest).unwrap();
    std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock")).unwrap();
    // One target directory for both examples: the macro's host build is shared.
    (dir, target.join("user-crate"))
}

/// `cargo <verb>` (run, build) of the crate in `dir`, offline, into `target`.
fn cargo(verb: &str, dir: &Path, target: &Path) -> std::process::Output {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    Command::new(cargo)
        .args([verb, "--quiet", "--offline", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(target)
        .output()
        .expect("run cargo")
}

#[test]
fn user_crate_outside_the_workspace_builds_and_runs() {
    let (dir, target) = outside_copy("user-crate", "run");
    let out = cargo("run", &dir, &target);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "user crate failed:\n{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("P = 28 N = 3"), "{stdout}");
    assert!(
        stdout.contains("position 0.589809629 0.059178356 0.284642445"),
        "{stdout}"
    );
    assert!(stdout.contains("param_jacobian 6 x 28"), "{stdout}");
    assert!(stdout.contains("joint_jacobian 6 x 3"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `#![no_std]` static library with its own panic handler and
/// `panic = "abort"` calls the generated FK and Jacobians: it would fail to
/// build ("found duplicate lang item `panic_impl`") if std were anywhere in
/// its dependency graph (checked by hand with etalon's default features on).
#[test]
fn a_no_std_staticlib_embeds_the_generated_kinematics() {
    let (dir, target) = outside_copy("no-std-user", "build");
    let out = cargo("build", &dir, &target);
    assert!(
        out.status.success(),
        "the no_std crate failed to build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lib = target.join("debug/libetalon_no_std_example.a");
    assert!(lib.exists(), "no static library at {}", lib.display());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A calibrated robot file is a robot file: for several robots (the user
/// crate's arm in mm and degrees, a SCARA, the Stanford arm with its
/// prismatic joint, the PUMA 560) and methods, a calibration of simulated
/// data through the library writes its file, the user crate compiles every
/// one through the macro, and the compiled code's pose and parameter
/// Jacobian equal the interpreted chain of the file as written.
#[test]
fn calibrated_files_recompile_through_the_macro() {
    use etalon::data::Observations;
    use etalon::methods::Method;
    use etalon::workflow::{self, Interpreted, Request};
    use etalon::{Chain, Model};

    let (dir, target) = outside_copy("user-crate", "calibrated");
    // A binary of its own name: the other user-crate test builds into the
    // same target directory at the same time.
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    std::fs::write(
        dir.join("Cargo.toml"),
        manifest.replace("name = \"etalon-user-example\"", "name = \"etalon-user-calibrated\""),
    )
    .unwrap();
    let arm = Model::from_file(&dir.join("robots/arm.yaml")).expect("the arm parses");
    let cases: [(Model, Method, u64); 4] = [
        (arm, Method::Position, 1),
        (etalon_robots::model("scara").unwrap(), Method::Pose, 2),
        (etalon_robots::model("stanford").unwrap(), Method::Pose, 3),
        (etalon_robots::model("puma560").unwrap(), Method::Pose, 4),
    ];
    let mut main = String::from("use etalon::Robot;\n\n");
    let mut body = String::from("fn main() {\n");
    let mut expected = Vec::new();
    for (k, (nominal, method, seed)) in cases.iter().enumerate() {
        let mut r = etalon_tests::rng(*seed);
        let truth = etalon_sim::perturb(nominal, &etalon_sim::ErrorLevels::default(), &mut r);
        let configs = etalon_sim::random_configurations(nominal, 40, &mut r);
        let obs = Observations::exact(
            &Chain::new(truth.clone()),
            &truth.xi(),
            &configs,
            *method == Method::Pose,
        );
        let data = dir.join(format!("data{k}.csv"));
        std::fs::write(&data, obs.to_csv(nominal)).unwrap();
        let outcome = workflow::calibrate(&Interpreted, nominal.clone(), &Request::new(*method, &data))
            .unwrap_or_else(|e| panic!("case {k}: {e}"));
        assert!(outcome.accepted(), "case {k}: {}", outcome.text());
        let yaml = outcome.robot_yaml();
        let file = format!("robots/cal{k}.yaml");
        std::fs::write(dir.join(&file), &yaml).unwrap();
        // The chain of the file as written, which the macro reads.
        let written = Model::from_yaml_str(&yaml, &file).expect("the calibrated file parses");
        let chain = Chain::new(written.clone());
        let xi = written.xi();
        let prep = etalon::Robot::prepare(&chain, &xi);
        let n = written.n_readings();
        main.push_str(&format!("#[etalon::robot({file:?})]\npub struct Cal{k};\n\n"));
        for (c, q) in configs.iter().take(3).enumerate() {
            let mut jac = vec![[0.0; 6]; xi.len()];
            let pose = etalon::Robot::pose_param_jacobian(&chain, &prep, q, &mut jac);
            let mut row: Vec<f64> = pose.pos.iter().chain(pose.rot.iter()).copied().collect();
            row.extend(jac.iter().flatten());
            expected.push((format!("{k} {c}"), row));
            body.push_str(&format!(
                "    {{\n        let q: [f64; {n}] = {q:?};\n        let prep = Cal{k}::prepare(&Cal{k}::NOMINAL);\n        \
                 let mut jac = [[0.0; 6]; Cal{k}::P];\n        let p = prep.pose_param_jacobian(&q, &mut jac);\n        \
                 let v: Vec<f64> = p.pos.iter().chain(p.rot.iter()).copied().chain(jac.iter().flatten().copied()).collect();\n        \
                 println!(\"{k} {c} {{:?}}\", v);\n    }}\n"
            ));
        }
    }
    body.push_str("}\n");
    main.push_str(&body);
    std::fs::write(dir.join("src/main.rs"), main).unwrap();
    let out = cargo("run", &dir, &target);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the calibrated files did not compile:\n{}\n{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), expected.len(), "{stdout}");
    for (line, (key, want)) in lines.iter().zip(&expected) {
        let rest = line
            .strip_prefix(key.as_str())
            .unwrap_or_else(|| panic!("{line} is not case {key}"));
        let got: Vec<f64> = rest
            .trim()
            .trim_matches(['[', ']'])
            .split(", ")
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(got.len(), want.len(), "case {key}");
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(
                (g - w).abs() <= 1e-12 * (1.0 + w.abs()),
                "case {key}, value {i}: generated {g}, chain {w}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
