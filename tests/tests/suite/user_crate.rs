//! A crate outside the workspace uses the macro with a path relative to its
//! own Cargo.toml and no nalgebra dependency of its own.
//!
//! The example in `examples/user-crate` is copied to a temporary folder (so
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

#[test]
fn user_crate_outside_the_workspace_builds_and_runs() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap();
    let exe = std::env::current_exe().expect("test binary path");
    let target = exe.ancestors().nth(3).expect("target directory").to_path_buf();
    let dir = std::env::temp_dir().join(format!("etalon-user-crate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&root.join("examples/user-crate"), &dir);
    let manifest = std::fs::read_to_string(dir.join("Cargo.toml")).unwrap();
    let runtime = root.join("runtime");
    let manifest = manifest.replace(
        "path = \"../../runtime\"",
        &format!("path = {:?}", runtime.display().to_string()),
    );
    std::fs::write(dir.join("Cargo.toml"), manifest).unwrap();
    std::fs::copy(root.join("Cargo.lock"), dir.join("Cargo.lock")).unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["run", "--quiet", "--offline", "--manifest-path"])
        .arg(dir.join("Cargo.toml"))
        .arg("--target-dir")
        .arg(target.join("user-crate"))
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
