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

/// Copies `examples/<name>` to a temporary folder outside the workspace, its
/// path dependency pointed at this checkout's runtime, with the workspace's
/// lock file; returns (folder, shared target directory).
fn outside_copy(name: &str) -> (PathBuf, PathBuf) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap();
    let exe = std::env::current_exe().expect("test binary path");
    let target = exe.ancestors().nth(3).expect("target directory").to_path_buf();
    let dir = std::env::temp_dir().join(format!("etalon-{name}-{}", std::process::id()));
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

#[test]
fn user_crate_outside_the_workspace_builds_and_runs() {
    let (dir, target) = outside_copy("user-crate");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["run", "--quiet", "--offline", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        .output()
        .expect("run cargo");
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
    let (dir, target) = outside_copy("no-std-user");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["build", "--quiet", "--offline", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(&target)
        .output()
        .expect("run cargo");
    assert!(
        out.status.success(),
        "the no_std crate failed to build:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lib = target.join("debug/libetalon_no_std_example.a");
    assert!(lib.exists(), "no static library at {}", lib.display());
    let _ = std::fs::remove_dir_all(&dir);
}
