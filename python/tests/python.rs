//! Runs the Python package's tests (`tests/test_*.py`, pytest) on the
//! extension module this `cargo test` built, so that the README's one test
//! command covers the bindings too.
//!
//! The interpreter: `ETALON_PYTHON` if set (one with numpy and pytest),
//! else a virtual environment this test makes once in the target directory
//! (`python3 -m venv`, then `pip install numpy pytest`). The module is the
//! cdylib beside this test's binary, copied as `etalon/_etalon.abi3.so` next
//! to the package's Python sources in a temporary folder.

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// An interpreter with numpy and pytest.
fn python(target: &Path) -> PathBuf {
    if let Some(p) = std::env::var_os("ETALON_PYTHON") {
        return PathBuf::from(p);
    }
    let venv = target.join("python-venv");
    let python = venv.join("bin/python");
    let ready = venv.join("ready");
    if !ready.exists() {
        let _ = std::fs::remove_dir_all(&venv);
        run(Command::new("python3").args(["-m", "venv"]).arg(&venv));
        run(Command::new(&python).args(["-m", "pip", "install", "--quiet", "numpy", "pytest"]));
        std::fs::write(&ready, "numpy, pytest\n").unwrap();
    }
    python
}

#[test]
fn the_python_package_passes_its_tests() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let exe = std::env::current_exe().unwrap();
    // target/<profile>/deps/python-<hash>: the extension is in target/<profile>.
    let profile_dir = exe.ancestors().nth(2).unwrap().to_path_buf();
    let target = profile_dir.parent().unwrap().to_path_buf();
    let lib = profile_dir.join("deps/lib_etalon.so");
    assert!(lib.exists(), "no extension module at {}", lib.display());
    let dir = std::env::temp_dir().join(format!("etalon-python-{}", std::process::id()));
    let package = dir.join("etalon");
    std::fs::create_dir_all(&package).unwrap();
    for e in std::fs::read_dir(root.join("python/etalon")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), package.join(e.file_name())).unwrap();
    }
    std::fs::copy(&lib, package.join("_etalon.abi3.so")).unwrap();
    let python = python(&target);
    let workspace = root.parent().unwrap();
    let out = Command::new(&python)
        .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
        .arg(root.join("tests"))
        .env("PYTHONPATH", &dir)
        .env("ETALON_BIN", profile_dir.join("etalon"))
        .env("ETALON_ROOT", workspace)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .expect("run pytest");
    let _ = std::fs::remove_dir_all(&dir);
    // pytest's summary, for `cargo test -- --nocapture`.
    println!("{}", String::from_utf8_lossy(&out.stdout));
    assert!(
        out.status.success(),
        "pytest failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
