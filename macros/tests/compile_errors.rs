//! Every class of mistake in a robot file is a compile error on the path
//! literal that names the file, the key and the line:column; the expected
//! messages are checked in next to each case in `tests/ui`.

use std::path::PathBuf;

/// trybuild compiles the cases in `<target>/tests/trybuild/etalon-tests/`,
/// which is then the `CARGO_MANIFEST_DIR` the macro resolves paths against;
/// link the cases' YAML there so that `ui/yaml/...` is found.
fn link_fixtures() {
    let exe = std::env::current_exe().expect("test binary path");
    // <target>/<profile>/deps/<test binary>
    let target = exe.ancestors().nth(3).expect("target directory").to_path_buf();
    let project = target.join("tests").join("trybuild").join(env!("CARGO_PKG_NAME"));
    std::fs::create_dir_all(&project).expect("trybuild project directory");
    let link = project.join("ui");
    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests").join("ui");
    if std::fs::read_link(&link).ok().as_deref() != Some(source.as_path()) {
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink(&source, &link).expect("link the ui fixtures");
    }
}

#[test]
fn robot_file_mistakes_are_compile_errors() {
    link_fixtures();
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
