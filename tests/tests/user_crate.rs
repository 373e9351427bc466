//! A crate outside the workspace uses the macro with a path relative to its
//! own Cargo.toml and no nalgebra dependency of its own.

use std::path::PathBuf;
use std::process::Command;

#[test]
fn user_crate_outside_the_workspace_builds_and_runs() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let manifest = root.join("examples/user-crate/Cargo.toml");
    let exe = std::env::current_exe().expect("test binary path");
    let target = exe
        .ancestors()
        .nth(3)
        .expect("target directory")
        .join("user-crate");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["run", "--quiet", "--offline", "--locked", "--manifest-path"])
        .arg(&manifest)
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
}
