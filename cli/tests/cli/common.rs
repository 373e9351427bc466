//! What the command-line tests share: running the binary, temporary
//! folders, expected failures, small edits of CSV text.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub(crate) fn etalon(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_etalon"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs")
}

pub(crate) fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("etalon-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(crate) fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

pub(crate) fn fails_with(args: &[&str], dir: &Path, code: i32, needle: &str) {
    fails_with_all(args, dir, code, &[needle]);
}

/// The command fails with `code`, and its message holds every one of `needles`.
pub(crate) fn fails_with_all(args: &[&str], dir: &Path, code: i32, needles: &[&str]) {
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
pub(crate) fn edited(csv: &str, line: usize, field: usize, value: &str) -> String {
    let mut lines: Vec<String> = csv.lines().map(str::to_string).collect();
    let mut f: Vec<&str> = lines[line].split(',').collect();
    f[field] = value;
    lines[line] = f.join(",");
    lines.join("\n")
}

/// A PUMA-like arm with limits, no base and no tool: the robot file of the
/// hand-eye tests.
pub(crate) const ARM_JOINTS: &str = "name: arm\nunits: { length: m, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-160, 160] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-225, 45] }\n  - { sigma: 0, alpha: 0, d: 0.4318, theta: 0, r: 0.15005, limits: [-45, 225] }\n  - { sigma: 0, alpha: -90, d: 0.0203, theta: 0, r: 0.4318, limits: [-110, 170] }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0, limits: [-100, 100] }\n  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-266, 266] }\n";

pub(crate) fn json_pose(o: &Output) -> Vec<Vec<f64>> {
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["T"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect()
}

/// The calibrated robot puts the tool where the simulated one does, to
/// within the noise, on 50 configurations the fit did not see.
pub(crate) fn assert_same_positions(cal: &etalon::Model, truth: &etalon::Model) {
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
